//! rnnc: a compiler and runtime for Nagashima's RNN circuits.
//!
//! Data flows one way: [`syntax`] (text to AST) → [`sema`] (names, instances, checks; produces
//! the flat [`ir`]) → [`exec`] (evaluating the IR) → [`solve`] (integrators) → consumers such as
//! [`cli`]. See docs/architecture.md for the map.

pub mod atomic;
pub mod bench_family;
pub mod chart;
pub mod cli;
pub mod diag;
pub mod exec;
#[cfg(test)]
mod fuzz;
pub mod glob;
pub mod interrupt;
pub mod ir;
pub mod job;
pub mod learn;
pub mod nnm;
pub mod np;
pub mod repl;
pub mod robot;
pub mod sema;

pub mod solve;
pub mod source;
pub mod stdlib;
pub mod suggest;
pub mod syntax;
pub mod train;
pub mod walk;
pub mod weights;
