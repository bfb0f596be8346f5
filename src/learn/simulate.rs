//! The forward sweep as a plain simulation: the circuit JIT's fused step through
//! `solve::Stepper`, standing in for the step program when the adjoint reads no tape.
//!
//! The step program computes the solver's numbers bit for bit (`tests/learn.rs`), and the JIT's
//! fused steps are the stage-by-stage ones bit for bit (`tests/jit.rs`), so this gives the very
//! same trajectory, only faster: one native function per step with the state in registers or
//! SIMD pairs. Inputs are held through all the stages of a step, as the step program holds them.

use super::engine::Sizes;
use super::step::{Place, StepMethod};
use super::{LearnError, Problem};
use crate::exec::jit::Jit;
use crate::exec::{Backend, SharedInputs};
use crate::ir::Bound;
use crate::solve::{Method, SolveError, Stepper};

/// A compiled simulation of a problem's circuit.
pub(crate) struct Simulation<'c> {
    jit: Jit<'c>,
    stepper: Stepper,
    inputs: SharedInputs,
    h: f64,
    /// Where each observed value comes from: a state index, or a neuron of `all`.
    observed: Vec<Source>,
    all: Vec<f64>,
    values: Vec<f64>,
}

#[derive(Clone, Copy)]
enum Source {
    State(usize),
    Neuron(usize),
}

impl<'c> Simulation<'c> {
    /// The simulation of `p` bound as `bound`.
    pub fn new(p: &Problem<'c>, bound: &Bound) -> Result<Self, LearnError> {
        let c = p.circuit();
        let z = Sizes::of(p);
        let inputs = SharedInputs::new(vec![0.0; z.inputs]);
        let jit = Jit::new(c, bound, Box::new(inputs.clone()))?;
        let method = match p.method() {
            StepMethod::Euler => Method::Euler,
            StepMethod::Rk4 => Method::Rk4,
        };
        let observed = p
            .spec()
            .targets
            .iter()
            .map(|&t| match p.layout().place[t] {
                Place::State(i) => Source::State(i),
                _ => Source::Neuron(t),
            })
            .collect();
        Ok(Simulation {
            jit,
            stepper: Stepper::new(method, z.states),
            inputs,
            h: p.spec().h,
            observed,
            all: vec![0.0; c.neurons.len()],
            values: vec![0.0; z.obs],
        })
    }

    /// Takes the numbers of another bind of the circuit.
    pub fn bind(&mut self, bound: &Bound) {
        self.jit.rebind(bound);
    }

    /// Sets the inputs of step `k`.
    pub fn set_inputs(&mut self, u: &[f64]) {
        self.inputs.0.borrow_mut().copy_from_slice(u);
    }

    /// The observed values at state `y` (with the inputs last set).
    pub fn observe(&mut self, k: usize, y: &[f64]) -> &[f64] {
        if self.observed.iter().any(|s| matches!(s, Source::Neuron(_))) {
            self.jit.observe(k as f64 * self.h, y, &mut self.all);
        }
        for (v, s) in self.values.iter_mut().zip(&self.observed) {
            *v = match *s {
                Source::State(i) => y[i],
                Source::Neuron(n) => self.all[n],
            };
        }
        &self.values
    }

    /// One step of `y` (step `k`, with the inputs last set). A non-finite result is left in `y`
    /// for the caller's check.
    pub fn step(&mut self, k: usize, y: &mut [f64]) -> Result<(), LearnError> {
        let t0 = k as f64 * self.h;
        match self.stepper.advance(&mut self.jit, y, t0, t0 + self.h, self.h) {
            Ok(()) | Err(SolveError::NonFinite { .. }) => Ok(()),
            // Times so large that the step no longer resolves them.
            Err(SolveError::StepTooSmall { .. }) => Err(LearnError::Step(self.h)),
        }
    }
}
