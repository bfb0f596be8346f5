//! Evaluating the IR: the reference interpreter and the JIT behind one interface, and the
//! [`Engine`] through which every front door runs a circuit.
//!
//! A back-end turns a bound [`crate::ir::Circuit`] into something the integrators can call
//! ([`solve::Rhs`]) and that can report every neuron's value ([`Backend::observe`]).

mod batch;
mod engine;
mod inputs;
mod interp;
mod jacobian;
pub mod jit;
mod program;
pub mod sim;

pub use batch::{Batch, LaneError};
pub use engine::{BackendKind, Engine, EngineOptions, InputSource, MAX_STEPS, Note, RunError, check_steps};
pub use inputs::{ConstInputs, Inputs, SeriesInputs};
pub use interp::Interp;
pub use jacobian::SparseJacobian;
pub use program::{Program, ProgramBackend, ProgramRunner};
pub use sim::{SimError, SimOptions, sample_times, simulate};

use crate::solve;

/// A compiled or interpreted circuit, ready to be integrated.
pub trait Backend: solve::Rhs {
    /// The state vector at t = 0 (the initial values of the state neurons).
    fn initial_state(&self) -> Vec<f64>;
    /// Every neuron's value at time `t` and state `y`, in declaration order, into `out`.
    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]);
    /// Number of neurons (the length `observe` fills).
    fn n_neurons(&self) -> usize;
    /// The neuron id behind each state index.
    fn state_neurons(&self) -> &[crate::ir::NeuronId];
    /// Takes the numbers of another bind of the same circuit without recompiling: params, delays,
    /// initial values, as if made anew. The input source is kept.
    fn rebind(&mut self, bound: &crate::ir::Bound);
    /// The input source, whose held values the environment may overwrite between steps.
    fn inputs_mut(&mut self) -> &mut dyn Inputs;
}
