//! Forward sensitivities (real-time recurrent learning): the Jacobian of the observed values
//! with respect to the trained values, step by step, as the extended Kalman filter needs it.
//!
//! Alongside the state `y_k` it carries `Z_k = d y_k / d theta`, one column per trained value.
//! Each step runs the step program once (with the tape its tangent reads), then the step's
//! tangent once per trained value `w`, seeded with column `w` of `Z_k` and with `d / d theta_w`
//! of the held values and followed params; the tangent gives column `w` of `Z_{k+1}` and of
//! `H_k = d (observed values at step k) / d theta`. The cost per step is that of one tangent
//! run per trained value.

use super::bptt::Evaluation;
use super::chain::Jacobian;
use super::engine::{Forward, Sizes, Tangent};
use super::{InputRows, LearnError, Loss, Problem};

/// Forward sensitivities of a problem.
pub struct Rtrl<'p, 'c> {
    problem: &'p Problem<'c>,
    fwd: Forward,
    tan: Tangent,
    z: Sizes,
    w: usize,
    y: Vec<f64>,
    /// `Z`, column by column: `z[w * states + i] = d y_i / d theta_w`.
    sens: Vec<f64>,
    next: Vec<f64>,
    /// `H`, row by row: `h[o * w + j] = d obs_o / d theta_j`.
    h: Vec<f64>,
    observed: Vec<f64>,
    jac: Jacobian,
    /// For each direction, the seeds of the held values and followed params: `(seed slot, value)`.
    seeds: Vec<Vec<(usize, f64)>>,
    k: usize,
}

impl<'p, 'c> Rtrl<'p, 'c> {
    /// Compiles the step and its tangent for `problem`.
    pub fn new(problem: &'p Problem<'c>) -> Result<Self, LearnError> {
        let backend = problem.spec().backend;
        let tan = Tangent::new(problem, backend)?;
        let fwd = Forward::new(problem, tan.tape(), backend)?;
        let z = Sizes::of(problem);
        let w = problem.spec().wrt.len();
        Ok(Rtrl {
            problem,
            fwd,
            tan,
            z,
            w,
            y: vec![0.0; z.states],
            sens: vec![0.0; w * z.states],
            next: vec![0.0; w * z.states],
            h: vec![0.0; z.obs * w],
            observed: vec![0.0; z.obs],
            jac: Jacobian::default(),
            seeds: vec![Vec::new(); w],
            k: 0,
        })
    }

    /// Starts a sequence from the initial state of the bind of `theta` and its sensitivities.
    pub fn start(&mut self, theta: &[f64]) -> Result<(), LearnError> {
        let bound = self.set_theta(theta)?;
        self.y = self.problem.y0(&bound);
        self.sens.fill(0.0);
        let s = self.z.states;
        for (i, &n) in self.problem.layout().states.iter().enumerate() {
            for &(w, d) in &self.jac.init[n] {
                self.sens[w * s + i] = d;
            }
        }
        self.k = 0;
        Ok(())
    }

    /// Takes new trained values in the middle of a sequence; the state and its sensitivities are
    /// kept (the usual approximation of online training).
    pub fn set_theta(&mut self, theta: &[f64]) -> Result<crate::ir::Bound, LearnError> {
        let p = self.problem;
        let bound = p.bind(theta)?;
        let held = p.held(&bound);
        self.fwd.bind(&bound, &held);
        self.tan.bind(&bound, &held);
        self.jac = p.jacobian(&bound).into_owned();
        for s in &mut self.seeds {
            s.clear();
        }
        let base = self.z.states;
        for (h, &n) in p.layout().held.iter().enumerate() {
            for &(w, d) in &self.jac.init[n] {
                self.seeds[w].push((base + h, d));
            }
        }
        let base = self.z.states + self.z.held;
        for (j, &q) in p.chain().params.iter().enumerate() {
            for &(w, d) in &self.jac.params[q] {
                self.seeds[w].push((base + j, d));
            }
        }
        Ok(bound)
    }

    /// Runs step `k` with inputs `u`: the observed values at its start and their Jacobian
    /// [`Rtrl::jacobian`] become available, and the state and its sensitivities move on.
    pub fn advance(&mut self, u: &[f64]) -> Result<(), LearnError> {
        let z = self.z;
        if u.len() != z.inputs {
            return Err(LearnError::InputWidth { got: u.len(), expected: z.inputs });
        }
        if self.k > 0 {
            self.problem.check_finite(&self.y, self.k)?;
        }
        self.fwd.run(&self.y, u);
        self.observed.copy_from_slice(self.fwd.observed());
        self.tan.load(&self.y, u, self.fwd.tape());
        let s = z.states;
        for w in 0..self.w {
            let seeds = self.tan.seeds_mut();
            seeds[..s].copy_from_slice(&self.sens[w * s..(w + 1) * s]);
            seeds[s..].fill(0.0);
            for &(slot, d) in &self.seeds[w] {
                seeds[slot] = d;
            }
            self.tan.run();
            self.next[w * s..(w + 1) * s].copy_from_slice(self.tan.next());
            for (o, &d) in self.tan.observed().iter().enumerate() {
                self.h[o * self.w + w] = d;
            }
        }
        std::mem::swap(&mut self.sens, &mut self.next);
        self.y.copy_from_slice(self.fwd.next());
        self.k += 1;
        Ok(())
    }

    /// The observed values at the start of the last advanced step.
    pub fn observed(&self) -> &[f64] {
        &self.observed
    }

    /// Their Jacobian `H` with respect to the trained values, row by row (`obs × theta`).
    pub fn jacobian(&self) -> &[f64] {
        &self.h
    }

    /// The state's sensitivities `d y / d theta` after the steps taken, column by column.
    pub fn sensitivities(&self) -> &[f64] {
        &self.sens
    }

    /// The loss over a sequence and its gradient, `Σ_k (d term_k / d obs) · H_k`: the exact
    /// gradient, as BPTT gives it, at the cost of forward mode.
    pub fn gradient(
        &mut self,
        theta: &[f64],
        inputs: &InputRows,
        steps: usize,
        loss: &mut dyn Loss,
    ) -> Result<Evaluation, LearnError> {
        self.problem.check_inputs(inputs)?;
        self.start(theta)?;
        let mut grad = vec![0.0; self.w];
        let mut g = vec![0.0; self.z.obs];
        let mut e = 0.0;
        for k in 0..=steps {
            self.advance(inputs.row(k))?;
            if loss.observes(k) {
                e += loss.term(k, &self.observed, &mut g);
                for (o, &go) in g.iter().enumerate() {
                    for (gw, &hw) in grad.iter_mut().zip(&self.h[o * self.w..(o + 1) * self.w]) {
                        *gw += go * hw;
                    }
                }
            }
        }
        Ok(Evaluation { loss: e, grad })
    }
}
