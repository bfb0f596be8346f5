//! Training circuits: exact gradients of any circuit's trajectory, and the optimisers that use
//! them (issue 13 §1–§2; docs/learn.md).
//!
//! A [`Problem`] names a checked circuit, the values to train ([`Wrt`]: params and initial
//! values), the fixed-step method (Euler or RK4) and step, the neurons a loss observes, and who
//! runs the derived code ([`crate::exec::ProgramBackend`]: the interpreter, the reference, or the
//! JIT). From the circuit's expressions it writes one step of the method as a straight-line
//! [`crate::exec::Program`] (`step.rs`, the only place the stage formulas are written), and
//! derives from that, symbolically, the step's adjoint and tangent (`derive.rs`). So the
//! gradients are those of the *discrete* trajectory the method computes, dead neurons in every
//! stage included, and both back-ends run the same expressions in the same order.
//!
//! - [`Bptt`]: backpropagation through time, with checkpoints when the records of a long
//!   trajectory would not fit in memory.
//! - [`Truncated`]: truncated BPTT over a window of steps, online or over a sequence.
//! - [`Rtrl`]: forward sensitivities, the Jacobian of the observed values step by step.
//! - [`optim`]: Adam, SGD, L2, and the global and node-decoupled extended Kalman filters.
//! - [`data`]: what they train on: CSV series, `.gcd` gait cycles, seed 000's data and circuits.
//!
//! A [`Loss`] is a sum of terms over observed steps ([`MeanSquared`]: seed 000's error). Trained
//! values reach the run through [`crate::ir::Circuit::bind`] (`chain.rs`): the gradient follows
//! params whose defaults read trained params, and initial values and delays that read them.

mod bptt;
mod builder;
mod chain;
pub mod data;
mod derive;
mod engine;
mod error;
mod loss;
pub mod optim;
mod problem;
mod rtrl;
mod simulate;
mod step;
mod truncated;

pub use bptt::{Bptt, Checkpoints, Evaluation};
pub use chain::Wrt;
pub use error::LearnError;
pub use loss::{Loss, MeanSquared};
pub use problem::{InputRows, Problem, Spec};
pub use rtrl::Rtrl;
pub use step::StepMethod;
pub use truncated::Truncated;
