//! Truncated backpropagation through time: the gradient of the loss at a step, carried back
//! through at most `window` steps.
//!
//! The records of the last `window + 1` steps stay in a ring. A delay of τ steps is a chain of τ
//! unit-delay neurons, which are state neurons: the value a delay tap reads at any step of the
//! window is in that step's record, and the tap's adjoint travels back along the chain inside the
//! window like any other. So the window keeps every delay tap it reaches, and the result is the
//! delayed recurrence's own truncated gradient (`tests/learn.rs` checks it against the recurrence
//! written out with an explicit buffer of τ + window past states).
//!
//! [`Truncated::advance`] and [`Truncated::backprop`] run online, step by step (the trained
//! values may change between steps, as in EKF training); [`Truncated::gradient`] adds up the
//! truncated gradients of every observed step of a sequence.

use super::bptt::Evaluation;
use super::chain::Jacobian;
use super::engine::{Adjoint, Forward, Sizes};
use super::{InputRows, LearnError, Loss, Problem};

/// Truncated BPTT over a window of steps.
pub struct Truncated<'p, 'c> {
    problem: &'p Problem<'c>,
    fwd: Forward,
    adj: Adjoint,
    z: Sizes,
    window: usize,
    rec: usize,
    /// Ring of `window + 1` records `y_k ++ u_k ++ tape_k`.
    ring: Vec<f64>,
    /// Steps advanced so far (the next step's index).
    k: usize,
    y: Vec<f64>,
    jac: Jacobian,
    lambda: Vec<f64>,
    /// The adjoints of the held values, then of the followed params, summed over a window.
    sums: Vec<f64>,
}

impl<'p, 'c> Truncated<'p, 'c> {
    /// Compiles the step and its adjoint for `problem`; gradients go back `window` steps.
    pub fn new(problem: &'p Problem<'c>, window: usize) -> Result<Self, LearnError> {
        let backend = problem.spec().backend;
        let adj = Adjoint::new(problem, backend)?;
        let fwd = Forward::new(problem, adj.tape(), backend)?;
        let z = Sizes::of(problem);
        let rec = z.states + z.inputs + adj.tape().len();
        let ring_len =
            (window.checked_add(1).and_then(|w| w.checked_mul(rec))).ok_or(LearnError::TooLong { steps: window })?;
        Ok(Truncated {
            problem,
            fwd,
            adj,
            z,
            window,
            rec,
            ring: vec![0.0; ring_len],
            k: 0,
            y: vec![0.0; z.states],
            jac: Jacobian::default(),
            lambda: vec![0.0; z.states],
            sums: vec![0.0; z.held + z.params],
        })
    }

    /// Starts a sequence from the initial state of the bind of `theta`.
    pub fn start(&mut self, theta: &[f64]) -> Result<(), LearnError> {
        let bound = self.set_theta(theta)?;
        self.y = self.problem.y0(&bound);
        self.k = 0;
        Ok(())
    }

    /// Takes new trained values in the middle of a sequence (the state is kept; the adjoint
    /// uses the new values from now on, also for the steps already recorded).
    pub fn set_theta(&mut self, theta: &[f64]) -> Result<crate::ir::Bound, LearnError> {
        let p = self.problem;
        let bound = p.bind(theta)?;
        let held = p.held(&bound);
        self.fwd.bind(&bound, &held);
        self.adj.bind(&bound, &held);
        self.jac = p.jacobian(&bound).into_owned();
        Ok(bound)
    }

    /// Steps taken since [`Truncated::start`].
    pub fn steps(&self) -> usize {
        self.k
    }

    /// Runs step `k` with inputs `u`: returns the observed values at its start (after `k`
    /// steps), records it, and moves the state on.
    pub fn advance(&mut self, u: &[f64]) -> Result<&[f64], LearnError> {
        let z = self.z;
        if u.len() != z.inputs {
            return Err(LearnError::InputWidth { got: u.len(), expected: z.inputs });
        }
        // The state is checked when it is used, so a blow-up after the last step is no error.
        if self.k > 0 {
            self.problem.check_finite(&self.y, self.k)?;
        }
        self.fwd.run(&self.y, u);
        let slot = self.k % (self.window + 1);
        let r = &mut self.ring[slot * self.rec..(slot + 1) * self.rec];
        r[..z.states].copy_from_slice(&self.y);
        r[z.states..z.states + z.inputs].copy_from_slice(u);
        r[z.states + z.inputs..].copy_from_slice(self.fwd.tape());
        self.y.copy_from_slice(self.fwd.next());
        self.k += 1;
        Ok(self.fwd.observed())
    }

    /// Adds to `grad` the gradient of a loss term at the last advanced step, whose gradient with
    /// respect to the observed values there is `seeds`, carried back `window` steps. Initial
    /// values get their share only when the window reaches step 0.
    pub fn backprop(&mut self, seeds: &[f64], grad: &mut [f64]) -> Result<(), LearnError> {
        let z = self.z;
        if seeds.len() != z.obs {
            return Err(LearnError::LossWidth { got: seeds.len(), expected: z.obs });
        }
        if grad.len() != self.problem.spec().wrt.len() {
            return Err(LearnError::Theta { got: grad.len(), expected: self.problem.spec().wrt.len() });
        }
        let Some(last) = self.k.checked_sub(1) else { return Ok(()) };
        // Sums left by a window that failed part way are dropped.
        self.adj.take_sums(&mut self.sums);
        let first = last.saturating_sub(self.window);
        for j in (first..=last).rev() {
            let slot = j % (self.window + 1);
            let r = &self.ring[slot * self.rec..(slot + 1) * self.rec];
            let (y, rest) = r.split_at(z.states);
            let (u, tape) = rest.split_at(z.inputs);
            if j == last {
                self.adj.run(None, Some(seeds), y, u, tape);
            } else {
                self.adj.run(Some(&self.lambda), None, y, u, tape);
            }
            self.lambda.copy_from_slice(self.adj.state());
            self.adj.add_to_sums();
        }
        self.adj.take_sums(&mut self.sums);
        if first > 0 {
            self.lambda.fill(0.0);
        }
        let (dheld, dparams) = self.sums.split_at(z.held);
        let g = self.problem.gradient(&self.jac, dparams, dheld, &self.lambda);
        add(grad, &g);
        Ok(())
    }

    /// The sum over the observed steps of a sequence of each loss term's truncated gradient.
    pub fn gradient(
        &mut self,
        theta: &[f64],
        inputs: &InputRows,
        steps: usize,
        loss: &mut dyn Loss,
    ) -> Result<Evaluation, LearnError> {
        self.problem.check_inputs(inputs)?;
        self.start(theta)?;
        let mut grad = vec![0.0; theta.len()];
        let mut seeds = vec![0.0; self.z.obs];
        let mut e = 0.0;
        for k in 0..=steps {
            let observed = self.advance(inputs.row(k))?;
            if loss.observes(k) {
                e += loss.term(k, observed, &mut seeds);
                self.backprop(&seeds, &mut grad)?;
            }
        }
        Ok(Evaluation { loss: e, grad })
    }
}

fn add(acc: &mut [f64], v: &[f64]) {
    for (a, &x) in acc.iter_mut().zip(v) {
        *a += x;
    }
}
