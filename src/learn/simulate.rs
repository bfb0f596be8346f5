//! The forward sweep as a plain simulation: the circuit JIT's fused step through
//! `solve::Stepper`, standing in for the step program when the adjoint reads no tape.
//!
//! The step program computes the solver's numbers bit for bit (`tests/learn.rs`), and the JIT's
//! fused steps are the stage-by-stage ones bit for bit (`tests/jit.rs`), so this gives the very
//! same trajectory, only faster: one native function per step with the state in registers or
//! SIMD pairs. Inputs are held through all the stages of a step, as the step program holds them.
//! It runs through `exec::Engine`, the one way every front door runs a circuit: should the JIT
//! refuse the circuit, the interpreter gives the same numbers.

use super::engine::Sizes;
use super::step::{Place, StepMethod};
use super::{LearnError, Problem};
use crate::exec::{Backend, BackendKind, ConstInputs, Engine, EngineOptions, InputSource};
use crate::ir::Bound;
use crate::solve::{Method, SolveError, Stepper};

/// A compiled simulation of a problem's circuit.
pub(crate) struct Simulation<'c> {
    engine: Engine<'c>,
    stepper: Stepper,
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
        let method = match p.method() {
            StepMethod::Euler => Method::Euler,
            StepMethod::Rk4 => Method::Rk4,
        };
        let inputs = InputSource::Held(ConstInputs(vec![0.0; z.inputs]));
        let engine = Engine::new(c, bound, inputs, &EngineOptions::new(BackendKind::Jit, method));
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
            engine,
            stepper: Stepper::new(method, z.states),
            h: p.spec().h,
            observed,
            all: vec![0.0; c.neurons.len()],
            values: vec![0.0; z.obs],
        })
    }

    /// Takes the numbers of another bind of the circuit.
    pub fn bind(&mut self, bound: &Bound) {
        self.engine.rebind(bound);
    }

    /// Sets the inputs of step `k`.
    pub fn set_inputs(&mut self, u: &[f64]) {
        self.engine.held_inputs().copy_from_slice(u);
    }

    /// The observed values at state `y` (with the inputs last set).
    pub fn observe(&mut self, k: usize, y: &[f64]) -> &[f64] {
        if self.observed.iter().any(|s| matches!(s, Source::Neuron(_))) {
            self.engine.observe(k as f64 * self.h, y, &mut self.all);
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
        match self.stepper.advance(&mut self.engine, y, t0, t0 + self.h, self.h) {
            Ok(()) | Err(SolveError::NonFinite { .. }) => Ok(()),
            // Times so large that the step no longer resolves them (a fixed-step method takes
            // no adaptive steps to count).
            Err(SolveError::StepTooSmall { .. } | SolveError::TooManySteps { .. }) => Err(LearnError::Step(self.h)),
        }
    }
}
