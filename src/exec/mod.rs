//! Evaluating the IR: the reference interpreter (and, later, the JIT) behind one interface.
//!
//! A back-end turns a bound [`ir::Circuit`] into something the integrators can call
//! ([`solve::Rhs`]) and that can report every neuron's value ([`Backend::observe`]).

mod inputs;
mod interp;
mod jacobian;
pub mod jit;
mod program;

pub use inputs::{ConstInputs, Inputs, SeriesInputs, SharedInputs};
pub use interp::Interp;
pub use jacobian::{SparseJacobian, WithJacobian};
pub use program::{Program, ProgramBackend, ProgramRunner};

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
}
