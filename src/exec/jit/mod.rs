//! The JIT back-end: the circuit's equations compiled to native code with cranelift.
//!
//! [`Jit`] computes exactly what [`super::Interp`] computes, in the same order with the same
//! floating-point operations, so trajectories agree to the last bit (up to the sign of zero from
//! `min`/`max` ties on hosts other than x86-64). The compiled code works on flat f64 buffers:
//!
//! - `values`: every neuron's value by [`NeuronId`], then temp slots used between chunks;
//! - `params`: the bound param values (runtime data: [`Jit::rebind`] never recompiles);
//! - `out`: the right-hand side of every state neuron.
//!
//! Before each evaluation the Rust side copies the state vector and the input values into
//! `values`, as the interpreter does; the code then computes every dead neuron of
//! [`crate::ir::Circuit::dead_order`] in order and, for [`crate::solve::Rhs::rhs`], writes the
//! state neurons' right-hand sides. The code is cut into functions of about [`CHUNK`]
//! instructions each so that compile time stays linear in the circuit's size.

mod codegen;
mod plan;

use super::{Backend, Inputs};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::solve::Rhs;
use codegen::ChunkFn;
use cranelift_jit::JITModule;
use std::mem::ManuallyDrop;

/// Instructions per compiled function, at most (about: a chunk ends at the first node past it).
pub const CHUNK: usize = 2000;

/// Why a circuit could not be compiled.
#[derive(Debug, thiserror::Error)]
pub enum JitError {
    /// Cranelift does not support the host, or rejected a setting.
    #[error("the JIT cannot target this machine: {0}")]
    Isa(String),
    /// Cranelift failed to compile or link the code.
    #[error("the JIT failed: {0}")]
    Module(#[source] Box<cranelift_module::ModuleError>),
    /// Cranelift panicked while compiling (a bug in it or in the code generator).
    #[error("the JIT failed internally: {0}")]
    Internal(String),
    /// The bound values do not fit the circuit.
    #[error("the bound values do not fit the circuit: {what} has length {got}, the circuit needs {expected}")]
    BoundMismatch {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length the circuit needs.
        expected: usize,
    },
    /// The circuit breaks an IR invariant (an index out of range).
    #[error("the circuit is malformed: {0}")]
    InvalidCircuit(String),
    /// A buffer is too large to address with the JIT's 32-bit offsets.
    #[error("the circuit is too large for the JIT ({0} slots)")]
    TooLarge(usize),
}

impl From<cranelift_module::ModuleError> for JitError {
    fn from(e: cranelift_module::ModuleError) -> Self {
        JitError::Module(Box::new(e))
    }
}

/// A bound circuit compiled to native code.
pub struct Jit<'c> {
    /// Owns the code behind `dead` and `out`; freed on drop, after which they are never called.
    module: ManuallyDrop<JITModule>,
    dead: Vec<ChunkFn>,
    out: Vec<ChunkFn>,
    /// Length `plan.values_len`: neurons, then temps.
    values: Vec<f64>,
    /// Length `plan.params_len`.
    params: Vec<f64>,
    n_neurons: usize,
    states: Vec<NeuronId>,
    state_eps: Vec<f64>,
    inputs: Vec<NeuronId>,
    input_values: Vec<f64>,
    source: Box<dyn Inputs + 'c>,
    init: Vec<f64>,
    /// Number of compiled functions and instructions, for reports.
    stats: JitStats,
}

/// Size of the compiled code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JitStats {
    /// Compiled functions (chunks).
    pub functions: usize,
    /// Straight-line instructions over all functions (before cranelift's optimisations).
    pub instructions: usize,
}

impl<'c> Jit<'c> {
    /// Compiles `circuit` and binds it with the numbers of `bound`, with inputs from `inputs`.
    pub fn new(circuit: &Circuit, bound: &Bound, inputs: Box<dyn Inputs + 'c>) -> Result<Jit<'c>, JitError> {
        Self::with_chunk_limit(circuit, bound, inputs, CHUNK)
    }

    /// [`Jit::new`] with functions of about `limit` instructions (at least 1) rather than
    /// [`CHUNK`]: for tests of the chunking, and for trading compile time against call overhead.
    pub fn with_chunk_limit(
        circuit: &Circuit,
        bound: &Bound,
        inputs: Box<dyn Inputs + 'c>,
        limit: usize,
    ) -> Result<Jit<'c>, JitError> {
        check_bound(circuit, bound)?;
        let plan = plan::Plan::new(circuit, limit)?;
        let compiled = codegen::compile(&plan)?;
        let states = circuit.states();
        let circuit_inputs = circuit.inputs();
        debug_assert_eq!(plan.out_len, states.len());
        debug_assert_eq!(plan.params_len, bound.params.len());
        let mut values = vec![0.0; plan.values_len];
        values[..circuit.neurons.len()].copy_from_slice(&bound.init);
        let chunks = plan.dead.iter().chain(&plan.out);
        let stats = JitStats { functions: chunks.clone().count(), instructions: chunks.map(Vec::len).sum() };
        Ok(Jit {
            module: ManuallyDrop::new(compiled.module),
            dead: compiled.dead,
            out: compiled.out,
            values,
            params: bound.params.clone(),
            n_neurons: circuit.neurons.len(),
            state_eps: states.iter().map(|&n| bound.eps[n]).collect(),
            input_values: circuit_inputs.iter().map(|&n| bound.init[n]).collect(),
            states,
            inputs: circuit_inputs,
            source: inputs,
            init: bound.init.clone(),
            stats,
        })
    }

    /// Takes the numbers of another bind of the same circuit, without recompiling: params,
    /// delays, initial values and input defaults, as if the back-end were made anew (every
    /// neuron holds its initial value again). The input source is kept.
    ///
    /// # Panics
    ///
    /// If `bound` has other lengths than the bound this back-end was made with (a bind of
    /// another circuit).
    pub fn rebind(&mut self, bound: &Bound) {
        assert_eq!(bound.params.len(), self.params.len(), "rebind: params of another circuit");
        assert_eq!(bound.eps.len(), self.n_neurons, "rebind: eps of another circuit");
        assert_eq!(bound.init.len(), self.n_neurons, "rebind: init of another circuit");
        self.params.copy_from_slice(&bound.params);
        for (e, &n) in self.state_eps.iter_mut().zip(&self.states) {
            *e = bound.eps[n];
        }
        for (v, &n) in self.input_values.iter_mut().zip(&self.inputs) {
            *v = bound.init[n];
        }
        self.values[..self.n_neurons].copy_from_slice(&bound.init);
        self.init.copy_from_slice(&bound.init);
    }

    /// The size of the compiled code.
    pub fn stats(&self) -> JitStats {
        self.stats
    }

    /// Loads state and inputs into `values` and computes the dead neurons.
    fn settle(&mut self, t: f64, y: &[f64]) {
        assert!(y.len() >= self.states.len(), "state vector too short");
        for (i, &n) in self.states.iter().enumerate() {
            self.values[n] = y[i];
        }
        if !self.inputs.is_empty() {
            self.source.at(t, &mut self.input_values);
            for (j, &n) in self.inputs.iter().enumerate() {
                self.values[n] = self.input_values[j];
            }
        }
        let mut nothing = [0.0; 0];
        for f in &self.dead {
            // SAFETY: `values` and `params` have the lengths the plan was made for (fixed at
            // construction; `rebind` keeps them) and dead chunks never write `out`; the module
            // owning the code is alive (it is only freed on drop).
            unsafe { f(self.values.as_mut_ptr(), self.params.as_ptr(), nothing.as_mut_ptr()) };
        }
    }
}

/// Checks that `bound` is a bind of `circuit`.
fn check_bound(circuit: &Circuit, bound: &Bound) -> Result<(), JitError> {
    let n = circuit.neurons.len();
    for (what, got, expected) in [
        ("params", bound.params.len(), circuit.params.len()),
        ("eps", bound.eps.len(), n),
        ("init", bound.init.len(), n),
    ] {
        if got != expected {
            return Err(JitError::BoundMismatch { what, got, expected });
        }
    }
    Ok(())
}

impl Rhs for Jit<'_> {
    fn len(&self) -> usize {
        self.states.len()
    }

    fn eps(&self) -> &[f64] {
        &self.state_eps
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        assert!(out.len() >= self.states.len(), "rhs buffer too short");
        self.settle(t, y);
        for f in &self.out {
            // SAFETY: as in `settle`; `out` holds at least one slot per state neuron (checked
            // above), which is all the plan writes.
            unsafe { f(self.values.as_mut_ptr(), self.params.as_ptr(), out.as_mut_ptr()) };
        }
    }
}

impl Backend for Jit<'_> {
    fn initial_state(&self) -> Vec<f64> {
        self.states.iter().map(|&n| self.init[n]).collect()
    }

    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.settle(t, y);
        out.copy_from_slice(&self.values[..self.n_neurons]);
    }

    fn n_neurons(&self) -> usize {
        self.n_neurons
    }

    fn state_neurons(&self) -> &[NeuronId] {
        &self.states
    }
}

impl Drop for Jit<'_> {
    fn drop(&mut self) {
        self.dead.clear();
        self.out.clear();
        // SAFETY: the module is taken once, here; the function pointers into it are gone and
        // no call can be running (drop has `&mut self`).
        unsafe { ManuallyDrop::take(&mut self.module).free_memory() };
    }
}
