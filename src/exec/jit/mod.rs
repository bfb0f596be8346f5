//! The JIT back-end: the circuit's equations compiled to native code with cranelift.
//!
//! [`Jit`] computes exactly what [`super::Interp`] computes, in the same order with the same
//! floating-point operations, so trajectories agree to the last bit (up to the sign of zero from
//! `min`/`max` ties on hosts other than x86-64). The compiled code works on flat f64 buffers:
//!
//! - `values`: every neuron's value by [`NeuronId`], then temp slots used between chunks;
//! - `params`: the bound param values (runtime data: [`Jit::rebind`] never recompiles);
//! - `out`: the right-hand side or the drive (`rhs - V`, [`crate::ir::Drive`]) of every state
//!   neuron.
//!
//! Before each evaluation the Rust side copies the state vector and the input values into
//! `values`, as the interpreter does; the code then computes every dead neuron of
//! [`crate::ir::Circuit::dead_order`] in order and, for [`crate::solve::Rhs::rhs`] or
//! [`crate::solve::Rhs::drive`], writes the state neurons' right-hand sides or drives. The code is cut into functions of about [`CHUNK`]
//! instructions each so that compile time stays linear in the circuit's size. Neuron slots are
//! laid out state neurons first (in state order), then the others in declaration order.
//!
//! # Fused steps and code shapes
//!
//! [`Rhs::fused_step`] advances a whole Euler or RK4 step in one go, bit for bit as
//! `solve::Stepper` would by calling [`Rhs::rhs`] stage by stage. The code takes one of two
//! shapes ([`Shape`]), chosen by the circuit's size unless forced with [`JitOptions::shape`]:
//!
//! - **Straight** (small circuits): one native function per method runs every stage inline, the
//!   whole circuit as straight-line code with constants folded and the state in registers
//!   (`fused.rs`). Its size grows with the circuit, so it is only worth it while it fits the
//!   instruction cache.
//! - **Csr** (large circuits): each drive's (and, for unit delays, each right-hand side's)
//!   leading run of `weight * neuron` terms is a row of CSR tables (weights, `u32` slots, row
//!   starts), summed in the tree's own order by a tight Rust loop that also does the stage's
//!   RK4/Euler arithmetic in the same pass, into double-buffered stage states. A dead neuron's
//!   long sums (at least 8 such terms, `plan::MIN_ROW_TERMS`, anywhere in its equation: a gate's
//!   `W x + U h`) are table rows too, summed into slots of their own before the code that reads
//!   them (`dead.rs`); only the rest of each equation is compiled (`linear.rs` explains why the
//!   sums are bit-exact). So a layer's weights are data, not code: compile time and code size
//!   do not grow with them. Where the CPU has AVX-512, runs of eight rows of one length are
//!   summed eight at a time, each lane with the loop's operations (`slices.rs`).
//!
//! Inputs: before a fused step the Rust side reads the input source at the stage times `t`,
//! `t + h/2` and `t + h`. The stage-by-stage RK4 evaluates its last stage at the grid time the
//! step lands on, which can differ from `t + h` in the last bit, so with time-varying inputs a
//! fused RK4 step can differ from the stage-by-stage one by that rounding of the stage time (far
//! below 1e-12 relative); with constant inputs or none the two are identical.

mod codegen;
mod dead;
mod emit;
mod fused;
mod helper;
mod lanes;
mod linear;
mod lines;
mod plan;
mod products;
mod program;
mod slices;
mod wide;

use super::{Backend, Inputs};
use crate::ir::{Arena, Bound, Circuit, NeuronId};
use crate::solve::{Method, Rhs, StepCoefs};
use codegen::ChunkFn;
use cranelift_jit::JITModule;
use dead::DeadSums;
use fused::{Aux, FusedFn};
use std::mem::ManuallyDrop;

pub(crate) use plan::MIN_ROW_TERMS;
pub use plan::Shape;

/// Whether this CPU runs AVX2 code: the row loops have AVX2 copies, chosen at run time (the
/// build targets plain x86-64). AVX2 alone never fuses a multiply with an add, so both copies
/// round every operation as the interpreter does.
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU runs AVX-512 (F) code: the CSR row slices and the lane kernel have copies
/// for it, chosen at run time; they form no multiply–add either.
pub(crate) fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
pub(crate) use helper::split_each;
pub use program::CompiledProgram;
pub(crate) use wide::Wide;

/// Instructions per compiled function, at most (about: a chunk ends at the first node past it).
pub const CHUNK: usize = 2000;

/// Circuits whose expressions have at most this many nodes get the [`Shape::Straight`] code when
/// the shape is left to the JIT. Measured on the benchmark's coupled-oscillator circuits (~16
/// nodes per neuron): the fused RK4 step is ~28 bytes of code per node, so at 2,500 nodes (150
/// neurons) it outgrows the 64 KiB instruction cache and the straight step's advantage over the
/// CSR one falls from 2.3x to 1.2x, while its compile time (~0.2 ms per neuron, against ~0.01
/// for the CSR shape) keeps growing.
pub const STRAIGHT_MAX_NODES: usize = 2500;

/// How to compile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JitOptions {
    /// Instructions per compiled function, at most about (at least 1).
    pub chunk_limit: usize,
    /// The code shape; `None` chooses by size ([`STRAIGHT_MAX_NODES`]).
    pub shape: Option<Shape>,
}

impl Default for JitOptions {
    fn default() -> Self {
        JitOptions { chunk_limit: CHUNK, shape: None }
    }
}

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

/// The CSR tables.
struct Tables {
    row_start: Vec<u32>,
    cols: Vec<u32>,
    weights: Vec<f64>,
    /// One more than the largest col (0 without entries): the `values` slots the sums read.
    min_len: usize,
    /// The sums read state slots only and nothing else is computed in a stage (no dead
    /// neurons, inputs or remainders), so a state vector can stand in for `values`.
    states_only: bool,
    impure: Vec<u32>,
    /// The rows eight at a time, where the CPU has AVX-512.
    slices: Option<slices::Slices>,
}

/// The CSR shape's tables and buffers.
struct Csr {
    /// The right-hand sides' rows (Euler's unit delays, [`Rhs::rhs`]).
    t: Tables,
    /// The drives' rows (every other use).
    d: Tables,
    /// Where each weight of `t` and of `d` comes from, to recompute them on [`Jit::rebind`].
    weight_src: [Vec<linear::Weight>; 2],
    /// The expressions the weights are computed from.
    exprs: Arena,
    /// The second stage-state buffer (the first is `Jit::values`).
    values2: Vec<f64>,
    /// RK4's running `k1 + 2 (k2 + k3)`, its `k2`, the remainders' right-hand sides or drives,
    /// and the right-hand sides of an Euler step with unit delays.
    acc: Vec<f64>,
    k2: Vec<f64>,
    rem: Vec<f64>,
    rhs: Vec<f64>,
}

/// A bound circuit compiled to native code.
pub struct Jit<'c> {
    /// Owns the code behind `dead`, `out` and `fused`; freed on drop, after which they are never
    /// called.
    module: ManuallyDrop<JITModule>,
    dead: Vec<ChunkFn>,
    /// The dead neurons' table rows, and how they interleave with `dead`.
    dead_sums: DeadSums,
    out: Vec<ChunkFn>,
    drive: Vec<ChunkFn>,
    /// The fused Euler and RK4 steps of the straight shape.
    fused: Option<(FusedFn, FusedFn)>,
    csr: Option<Csr>,
    shape: Shape,
    /// Length `plan.values_len`: neurons (at `layout` slots), then temps.
    values: Vec<f64>,
    /// The slot of every neuron.
    layout: Vec<u32>,
    /// Length `plan.params_len`.
    params: Vec<f64>,
    n_neurons: usize,
    states: Vec<NeuronId>,
    state_eps: Vec<f64>,
    inputs: Vec<NeuronId>,
    input_values: Vec<f64>,
    source: Box<dyn Inputs + Send + 'c>,
    init: Vec<f64>,
    /// The fused steps' numbers (see [`Aux`]).
    aux: Vec<f64>,
    aux_layout: Aux,
    /// The step the Euler `alpha`s in `aux` were computed for.
    alpha_h: Option<f64>,
    /// RK4's step constants (`solve::StepCoefs`), valid for the step `rk4_h` (copied into
    /// `aux` for the straight shape).
    rk4: StepCoefs,
    rk4_h: Option<f64>,
    /// Whether some, and whether all, of those `alpha`s are 1 (unit delays).
    alpha_unit: (bool, bool),
    /// Whether `values` still holds what the last [`Jit::settle`] computed (the state, the
    /// inputs `settled_inputs` and the dead neurons): a CSR Euler step from that same state
    /// with those same inputs reuses the dead neurons rather than computing them again, as an
    /// observation followed by a step does (every step of a discrete-time cell's run).
    settled: bool,
    settled_inputs: Vec<f64>,
    /// Number of compiled functions and instructions, for reports.
    stats: JitStats,
}

/// Size of the compiled code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JitStats {
    /// Compiled functions (chunks and fused steps).
    pub functions: usize,
    /// Straight-line instructions over all chunks (before cranelift's optimisations; the fused
    /// steps are not counted).
    pub instructions: usize,
    /// Entries of the CSR tables, right-hand sides, drives and dead neurons' rows together (0 in
    /// the straight shape).
    pub csr_entries: usize,
    /// `sigmoid` and `tanh` applied four lanes at a time after the code that computes their
    /// arguments (a layer's gates, and a cell's `tanh(c)`: `lanes.rs`), not as calls.
    pub gates: usize,
}

impl<'c> Jit<'c> {
    /// Compiles `circuit` and binds it with the numbers of `bound`, with inputs from `inputs`.
    pub fn new(circuit: &Circuit, bound: &Bound, inputs: Box<dyn Inputs + Send + 'c>) -> Result<Jit<'c>, JitError> {
        Self::with_options(circuit, bound, inputs, JitOptions::default())
    }

    /// [`Jit::new`] with functions of about `limit` instructions (at least 1) rather than
    /// [`CHUNK`]: for tests of the chunking, and for trading compile time against call overhead.
    pub fn with_chunk_limit(
        circuit: &Circuit,
        bound: &Bound,
        inputs: Box<dyn Inputs + Send + 'c>,
        limit: usize,
    ) -> Result<Jit<'c>, JitError> {
        Self::with_options(circuit, bound, inputs, JitOptions { chunk_limit: limit, ..JitOptions::default() })
    }

    /// [`Jit::new`] with explicit options (chunk size, code shape).
    pub fn with_options(
        circuit: &Circuit,
        bound: &Bound,
        inputs: Box<dyn Inputs + Send + 'c>,
        options: JitOptions,
    ) -> Result<Jit<'c>, JitError> {
        check_bound(circuit, bound)?;
        let shape = options.shape.unwrap_or(if circuit.exprs.len() <= STRAIGHT_MAX_NODES {
            Shape::Straight
        } else {
            Shape::Csr
        });
        let mut plan = plan::Plan::new(circuit, options.chunk_limit, shape, plan::Purpose::Circuit)?;
        let states = circuit.states();
        let circuit_inputs = circuit.inputs();
        let mut aux_layout = Aux { states: states.len(), inputs: circuit_inputs.len(), consts: 0 };
        let folded = plan::fold(circuit)?;
        let fused_spec = match shape {
            Shape::Straight => {
                let f = fused::Fused::new(circuit, &folded, &plan.layout, aux_layout);
                aux_layout = f.aux;
                Some(f)
            }
            Shape::Csr => None,
        };
        let rows = std::mem::take(&mut plan.dead_rows);
        let mut dead_sums = DeadSums::new(rows, &circuit.exprs, &folded, plan.values_len, plan.dead.len())?;
        let compiled = codegen::compile(&plan, fused_spec.as_ref())?;
        debug_assert_eq!(plan.out_len, states.len());
        debug_assert_eq!(plan.params_len, bound.params.len());
        let scratch = if fused_spec.is_some() { fused::scratch_len(states.len()) } else { 0 };
        let mut values = vec![0.0; plan.values_len + scratch];
        for (n, &v) in bound.init.iter().enumerate() {
            values[plan.layout[n] as usize] = v;
        }
        let chunks = plan.dead.iter().chain(&plan.out);
        dead_sums.reweigh(&bound.params);
        let mut stats = JitStats {
            functions: chunks.clone().count() + if compiled.fused.is_some() { 2 } else { 0 },
            instructions: chunks.map(Vec::len).sum(),
            csr_entries: dead_sums.entries(),
            gates: dead_sums.gates(),
        };
        let csr = match (plan.csr, plan.csr_drive) {
            (Some(t), Some(d)) => {
                stats.csr_entries += t.cols.len() + d.cols.len();
                let n = states.len();
                let pure_stage = plan.dead.is_empty() && dead_sums.is_empty() && circuit_inputs.is_empty();
                let (t, t_src) = tables(t, n, values.len(), pure_stage)?;
                let (d, d_src) = tables(d, n, values.len(), pure_stage)?;
                let mut c = Csr {
                    t,
                    d,
                    weight_src: [t_src, d_src],
                    exprs: circuit.exprs.clone(),
                    values2: values.clone(),
                    acc: vec![0.0; n],
                    k2: vec![0.0; n],
                    rem: vec![0.0; n],
                    rhs: vec![0.0; n],
                };
                c.reweigh(&bound.params);
                Some(c)
            }
            _ => None,
        };
        let state_eps: Vec<f64> = states.iter().map(|&n| bound.eps[n]).collect();
        let mut jit = Jit {
            module: ManuallyDrop::new(compiled.module),
            dead: compiled.dead,
            dead_sums,
            out: compiled.out,
            drive: compiled.drive,
            fused: compiled.fused,
            csr,
            shape,
            values,
            layout: plan.layout.clone(),
            params: bound.params.clone(),
            n_neurons: circuit.neurons.len(),
            state_eps,
            input_values: circuit_inputs.iter().map(|&n| bound.init[n]).collect(),
            states,
            inputs: circuit_inputs,
            source: inputs,
            init: bound.init.clone(),
            aux: vec![0.0; aux_layout.len()],
            aux_layout,
            alpha_h: None,
            alpha_unit: (false, false),
            rk4: StepCoefs::default(),
            rk4_h: None,
            settled: false,
            settled_inputs: Vec::new(),
            stats,
        };
        if let Some(f) = &fused_spec {
            for (k, &c) in f.consts.iter().enumerate() {
                jit.aux[aux_layout.constant(k)] = c;
            }
        }
        jit.load_eps();
        Ok(jit)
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
        self.settled = false;
        self.params.copy_from_slice(&bound.params);
        for (e, &n) in self.state_eps.iter_mut().zip(&self.states) {
            *e = bound.eps[n];
        }
        for (v, &n) in self.input_values.iter_mut().zip(&self.inputs) {
            *v = bound.init[n];
        }
        for (n, &v) in bound.init.iter().enumerate() {
            self.values[self.layout[n] as usize] = v;
        }
        self.init.copy_from_slice(&bound.init);
        self.dead_sums.reweigh(&bound.params);
        if let Some(c) = &mut self.csr {
            c.values2.copy_from_slice(&self.values);
            c.reweigh(&bound.params);
        }
        self.load_eps();
    }

    /// The size of the compiled code.
    pub fn stats(&self) -> JitStats {
        self.stats
    }

    /// The code shape in use.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Forgets the step constants made from the delays (Euler's `alpha`s, RK4's `c`s).
    fn load_eps(&mut self) {
        self.alpha_h = None;
        self.rk4_h = None;
    }

    /// Loads state and inputs into `values` and computes the dead neurons.
    fn settle(&mut self, t: f64, y: &[f64]) {
        assert!(y.len() >= self.states.len(), "state vector too short");
        let n = self.states.len();
        self.values[..n].copy_from_slice(&y[..n]);
        if !self.inputs.is_empty() {
            self.source.at(t, &mut self.input_values);
            put_inputs(&mut self.values, &self.layout, &self.inputs, &self.input_values);
        }
        self.dead_sums.run(&self.dead, &mut self.values, &self.params);
        self.settled = true;
        self.settled_inputs.clone_from(&self.input_values);
    }

    /// Whether `values` holds the dead neurons of state `y` under the inputs `input_values`
    /// (see [`Jit::settled`]); forgets it either way, since the caller is about to write
    /// `values`.
    fn take_settled(&mut self, y: &[f64]) -> bool {
        let n = self.states.len();
        let same =
            |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let reuse = self.settled && same(&self.values[..n], y) && same(&self.settled_inputs, &self.input_values);
        self.settled = false;
        reuse
    }

    /// The straight shape's fused step.
    /// `steps` (at least 1) fused steps of size `h` from `t`, stopping after the first that
    /// leaves a state non-finite: how many were taken. More than one only without inputs (the
    /// code reads them once, at the first step's stage times).
    fn fused_straight(&mut self, f: FusedFn, method: Method, t: f64, y: &mut [f64], h: f64, steps: u64) -> u64 {
        debug_assert!(steps >= 1 && (steps == 1 || self.inputs.is_empty()));
        self.settled = false;
        let half = 0.5 * h;
        if !self.inputs.is_empty() {
            let times = [t, t + half, t + h];
            let stages = if method == Method::Euler { 1 } else { 3 };
            for (k, &tk) in times.iter().enumerate().take(stages) {
                self.source.at(tk, &mut self.input_values);
                for (j, &v) in self.input_values.iter().enumerate() {
                    self.aux[self.aux_layout.input(k, j)] = v;
                }
            }
        }
        if method == Method::Euler {
            self.set_alpha(h);
        } else if self.set_rk4(h) {
            let c = &self.rk4;
            for (k, v) in [&c.c1, &c.c3, &c.c4].into_iter().enumerate() {
                for (i, &x) in v.iter().enumerate() {
                    self.aux[self.aux_layout.rk4(k, i)] = x;
                }
            }
        }
        // SAFETY: `y` holds exactly the state vector (checked by the caller), `values`,
        // `params` and `aux` have the lengths the code was compiled for (fixed at construction),
        // `steps >= 1` (the callers'); the module owning the code is alive.
        unsafe { f(y.as_mut_ptr(), self.values.as_mut_ptr(), self.params.as_ptr(), self.aux.as_ptr(), steps.max(1)) }
    }

    /// Makes the Euler `alpha = h / eps` of every state current for step `h`.
    fn set_alpha(&mut self, h: f64) {
        if self.alpha_h.is_some_and(|a| a.to_bits() == h.to_bits()) {
            return;
        }
        let (mut any, mut all) = (false, true);
        for (i, &e) in self.state_eps.iter().enumerate() {
            let a = h / e;
            self.aux[self.aux_layout.alpha(i)] = a;
            any |= a == 1.0;
            all &= a == 1.0;
        }
        self.alpha_h = Some(h);
        self.alpha_unit = (any, all);
    }

    /// The drive tables (row starts, cols, weights) when they are the whole of every stage (the
    /// CSR shape with `states_only` tables): what the lane kernel [`Wide`] runs.
    fn pure_drive_tables(&self) -> Option<(&[u32], &[u32], &[f64])> {
        let c = self.csr.as_ref()?;
        c.d.states_only.then_some((&c.d.row_start[..], &c.d.cols[..], &c.d.weights[..]))
    }

    /// Makes RK4's step constants current for step `h`; true if they were recomputed.
    fn set_rk4(&mut self, h: f64) -> bool {
        if self.rk4_h.is_some_and(|a| a.to_bits() == h.to_bits()) {
            return false;
        }
        self.rk4.fill(h, &self.state_eps);
        self.rk4_h = Some(h);
        true
    }

    /// Reads the inputs at `t` into `input_values`.
    fn read_inputs(&mut self, t: f64) {
        if !self.inputs.is_empty() {
            self.source.at(t, &mut self.input_values);
        }
    }

    /// The CSR shape's fused Euler step: `y + alpha * drive`, or the rhs where `alpha == 1`.
    fn csr_euler(&mut self, t: f64, y: &mut [f64], h: f64) {
        self.set_alpha(h);
        self.read_inputs(t);
        let settled = self.take_settled(y);
        let n = self.states.len();
        let (unit_any, unit_all) = self.alpha_unit;
        let Some(c) = &mut self.csr else { return };
        self.values[..n].copy_from_slice(y);
        let alpha = &self.aux[self.aux_layout.alpha(0)..][..n];
        let ins = (&self.layout[..], &self.inputs[..], &self.input_values[..]);
        if unit_any {
            let code = ((&self.dead_sums, &self.dead[..]), &self.out[..], &self.params[..]);
            let rhs = &mut c.rhs;
            let r = &mut c.rem;
            stage(&c.t, &mut self.values, r, code, ins, !settled, |lo, r, _| rhs[lo..][..r.len()].copy_from_slice(r));
            if unit_all {
                y.copy_from_slice(&c.rhs);
                return;
            }
        }
        // Where no alpha is 1, `c.rhs` is stale and never read. After the rhs's stage the dead
        // neurons are current: no code but theirs writes a neuron's slot.
        let code = ((&self.dead_sums, &self.dead[..]), &self.drive[..], &self.params[..]);
        let rhs = &c.rhs;
        stage(&c.d, &mut self.values, &mut c.rem, code, ins, !settled && !unit_any, |lo, r, _| {
            let m = r.len();
            for (((y, &d), &a), &u) in y[lo..][..m].iter_mut().zip(r).zip(&alpha[lo..]).zip(&rhs[lo..]) {
                *y = if a == 1.0 { u } else { *y + a * d };
            }
        });
    }

    /// The CSR shape's fused RK4 step, the operations of `solve::rk4` in their order.
    fn csr_rk4(&mut self, t: f64, y: &mut [f64], h: f64) {
        self.settled = false;
        let n = self.states.len();
        let tmid = t + 0.5 * h;
        self.set_rk4(h);
        let code = ((&self.dead_sums, &self.dead[..]), &self.drive[..], &self.params[..]);
        let StepCoefs { c1, c3, c4, .. } = &self.rk4;
        let Some(c) = &mut self.csr else { return };
        let tables = &c.d;
        let (v0, v1) = (&mut self.values, &mut c.values2);
        let (acc, k2, rem) = (&mut c.acc[..], &mut c.k2[..], &mut c.rem[..]);
        let (layout, inputs) = (&self.layout[..], &self.inputs[..]);
        let (source, input_values) = (&mut self.source, &mut self.input_values);
        let mut read = |t: f64, values: &mut Vec<f64>| {
            if !inputs.is_empty() {
                source.at(t, values);
            }
        };
        read(t, input_values);
        // The first stage's state is `y` itself (so `cur` is `y` here).
        let first: &mut [f64] = if tables.states_only {
            y
        } else {
            v0[..n].copy_from_slice(y);
            v0
        };
        stage(tables, first, rem, code, (layout, inputs, input_values), true, |lo, d, cur| {
            let m = d.len();
            let out = acc[lo..][..m].iter_mut().zip(&mut v1[lo..][..m]);
            for ((((acc, next), &d), &cur), &c) in out.zip(d).zip(cur).zip(&c1[lo..]) {
                *acc = d;
                *next = cur + c * d;
            }
        });
        read(tmid, input_values);
        stage(tables, v1, rem, code, (layout, inputs, input_values), true, |lo, d, _| {
            let m = d.len();
            let out = k2[lo..][..m].iter_mut().zip(&mut v0[lo..][..m]);
            for ((((k2, next), &d), &c), &y) in out.zip(d).zip(&c1[lo..]).zip(&y[lo..]) {
                *k2 = d;
                *next = y + c * d;
            }
        });
        stage(tables, v0, rem, code, (layout, inputs, input_values), true, |lo, d, _| {
            let m = d.len();
            let out = acc[lo..][..m].iter_mut().zip(&mut v1[lo..][..m]);
            let ins = d.iter().zip(&c3[lo..]).zip(&y[lo..]).zip(&k2[lo..]);
            for ((acc, next), (((&d, &c), &y), &k2)) in out.zip(ins) {
                *acc += 2.0 * (k2 + d);
                *next = y + c * d;
            }
        });
        read(t + h, input_values);
        stage(tables, v1, rem, code, (layout, inputs, input_values), true, |lo, d, _| {
            let m = d.len();
            for (((y, &d), &c), &acc) in y[lo..][..m].iter_mut().zip(d).zip(&c4[lo..]).zip(&acc[lo..]) {
                *y += c * (acc + d);
            }
        });
    }

    /// The right-hand sides (`drive == false`) or the drives of every state into `out`.
    fn evaluate(&mut self, t: f64, y: &[f64], out: &mut [f64], drive: bool) {
        self.settled = false;
        let n = self.states.len();
        assert!(out.len() >= n, "output buffer too short");
        assert!(y.len() >= n, "state vector too short");
        match &mut self.csr {
            None => {
                self.settle(t, y);
                let chunks = if drive { &self.drive } else { &self.out };
                run(chunks, &mut self.values, &self.params, out);
            }
            Some(c) => {
                let chunks = if drive { &self.drive } else { &self.out };
                self.values[..n].copy_from_slice(&y[..n]);
                if !self.inputs.is_empty() {
                    self.source.at(t, &mut self.input_values);
                }
                let tables = if drive { &c.d } else { &c.t };
                let code = ((&self.dead_sums, &self.dead[..]), &chunks[..], &self.params[..]);
                let ins = (&self.layout[..], &self.inputs[..], &self.input_values[..]);
                stage(tables, &mut self.values, &mut c.rem, code, ins, true, |lo, r, _| {
                    out[lo..][..r.len()].copy_from_slice(r)
                });
            }
        }
    }
}

/// Checks a plan's CSR tables (the pass indexes without bounds checks) and makes them runnable,
/// with the weights' sources. `pure_stage`: a stage computes no dead neurons and reads no inputs.
fn tables(
    t: plan::Tables,
    n: usize,
    values_len: usize,
    pure_stage: bool,
) -> Result<(Tables, Vec<linear::Weight>), JitError> {
    let ok = t.row_start.len() == n + 1
        && t.row_start.windows(2).all(|w| w[0] <= w[1])
        && t.row_start.last().is_some_and(|&e| e as usize == t.cols.len())
        && t.cols.iter().all(|&c| (c as usize) < values_len)
        && t.impure.iter().all(|&i| (i as usize) < n);
    if !ok {
        return Err(JitError::InvalidCircuit("inconsistent CSR tables".into()));
    }
    let min_len = t.cols.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let tables = Tables {
        slices: slices::Slices::new(&t.row_start, &t.cols, min_len, true),
        min_len,
        states_only: t.impure.is_empty() && pure_stage && t.cols.iter().all(|&c| (c as usize) < n),
        row_start: t.row_start,
        cols: t.cols,
        weights: Vec::new(),
        impure: t.impure,
    };
    Ok((tables, t.weights))
}

impl Csr {
    /// Evaluates every weight of both tables under `params`.
    fn reweigh(&mut self, params: &[f64]) {
        let mut cache = std::collections::HashMap::new();
        let exprs = &self.exprs;
        let mut weigh = |src: &[linear::Weight]| -> Vec<f64> {
            src.iter()
                .map(|w| {
                    let v = match w.coef.map(|c| (c, exprs.get(c))) {
                        None => 1.0,
                        // A number needs no evaluation, and no cache entry (most weights are one).
                        Some((_, crate::ir::Expr::Const(v))) => v,
                        Some((c, _)) => *cache.entry(c).or_insert_with(|| exprs.eval(c, &[], params)),
                    };
                    if w.negate { -v } else { v }
                })
                .collect()
        };
        self.t.weights = weigh(&self.weight_src[0]);
        self.d.weights = weigh(&self.weight_src[1]);
        for t in [&mut self.t, &mut self.d] {
            if let Some(s) = &mut t.slices {
                s.reweigh(&t.row_start, &t.weights);
            }
        }
    }
}

/// Runs compiled chunks on the buffers.
fn run(chunks: &[ChunkFn], values: &mut [f64], params: &[f64], out: &mut [f64]) {
    for f in chunks {
        // SAFETY: `values` and `params` have the lengths the plan was made for (fixed at
        // construction; `rebind` keeps them); `out` holds one slot per state neuron when chunks
        // writing it are run (dead chunks never touch it); the module owning the code is alive
        // (it is only freed on drop).
        unsafe { f(values.as_mut_ptr(), params.as_ptr(), out.as_mut_ptr()) };
    }
}

/// Writes the input values into their slots.
fn put_inputs(values: &mut [f64], layout: &[u32], inputs: &[NeuronId], input_values: &[f64]) {
    for (j, &n) in inputs.iter().enumerate() {
        values[layout[n] as usize] = input_values[j];
    }
}

/// Rows per block of the CSR pass: the sums of a block are finished while they are in L1.
const BLOCK: usize = 256;
// The slices of eight rows never straddle a block.
const _: () = assert!(BLOCK.is_multiple_of(slices::WIDTH));

/// One CSR-shape stage on the stage state in `v` (its first slots): the inputs and dead neurons
/// into `v`, the right-hand sides into `r`, and `fin(lo, &r[lo..hi], &v[lo..hi])` for blocks of
/// states covering them all (in loops the compiler vectorises: two divisions per instruction).
#[inline(always)]
fn stage(
    t: &Tables,
    v: &mut [f64],
    r: &mut [f64],
    ((rows, dead), out, params): ((&DeadSums, &[ChunkFn]), &[ChunkFn], &[f64]),
    (layout, inputs, input_values): (&[u32], &[NeuronId], &[f64]),
    settle: bool,
    mut fin: impl FnMut(usize, &[f64], &[f64]),
) {
    // Without `settle`, `v` already holds these inputs and the dead neurons of its state.
    if settle {
        put_inputs(v, layout, inputs, input_values);
        rows.run(dead, v, params);
    }
    let n = t.row_start.len() - 1;
    if t.impure.is_empty() {
        let mut lo = 0;
        while lo < n {
            let hi = (lo + BLOCK).min(n);
            sums(t, v, &mut r[lo..hi], lo);
            fin(lo, &r[lo..hi], &v[lo..hi]);
            lo = hi;
        }
    } else {
        // The remainders need every row's prefix and write rows in their own order.
        sums(t, v, &mut r[..n], 0);
        run(out, v, params, r);
        fin(0, &r[..n], &v[..n]);
    }
}

/// `r[i - lo]` = the CSR sum of row i, for the rows `lo..lo + r.len()`.
#[inline(always)]
fn sums(t: &Tables, v: &[f64], r: &mut [f64], lo: usize) {
    assert!(v.len() >= t.min_len, "stage state too short");
    match &t.slices {
        Some(s) => s.sums(v, r, lo, |lo, r| row_sums(t, v, r, lo)),
        None => row_sums(t, v, r, lo),
    }
}

/// [`sums`] row by row.
#[inline(always)]
fn row_sums(t: &Tables, v: &[f64], r: &mut [f64], lo: usize) {
    let rows = &t.row_start[lo..lo + r.len() + 1];
    // The rows of a sparse circuit mostly share one short length: those are summed by code
    // specialised to it (no inner loop), the others by the loop. The block's first row picks it.
    match rows.get(1).map_or(0, |&end| (end - rows[0]) as usize) {
        1 => sums_k::<1>(t, v, r, rows),
        2 => sums_k::<2>(t, v, r, rows),
        3 => sums_k::<3>(t, v, r, rows),
        4 => sums_k::<4>(t, v, r, rows),
        5 => sums_k::<5>(t, v, r, rows),
        6 => sums_k::<6>(t, v, r, rows),
        7 => sums_k::<7>(t, v, r, rows),
        8 => sums_k::<8>(t, v, r, rows),
        _ => sums_k::<0>(t, v, r, rows),
    }
}

/// [`sums`] with rows of exactly `K` terms (`K > 0`) unrolled. The additions and their order
/// are the loop's, so the bits are the same.
#[inline(always)]
fn sums_k<const K: usize>(t: &Tables, v: &[f64], r: &mut [f64], rows: &[u32]) {
    for (ri, w) in r.iter_mut().zip(rows.windows(2)) {
        let (a, b) = (w[0] as usize, w[1] as usize);
        // SAFETY: `Jit::with_options` checked that `row_start` ascends to `cols.len()` (==
        // `weights.len()`) and that every col is below `t.min_len` (<= `v.len()`, asserted by
        // `sums`).
        unsafe {
            let term = |j: usize| t.weights.get_unchecked(j) * v.get_unchecked(*t.cols.get_unchecked(j) as usize);
            *ri = if K > 0 && b - a == K {
                row_sum::<K>(&term, a)
            } else {
                let mut acc = -0.0;
                for j in a..b {
                    acc += term(j);
                }
                acc
            };
        }
    }
}

/// `-0.0 + term(a) + ... + term(a + K - 1)`, in that order; `K` is known, so it compiles to
/// straight-line code.
#[inline(always)]
fn row_sum<const K: usize>(term: &impl Fn(usize) -> f64, a: usize) -> f64 {
    let mut acc = -0.0;
    for k in 0..K {
        acc += term(a + k);
    }
    acc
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
        self.evaluate(t, y, out, false);
    }

    fn drive(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.evaluate(t, y, out, true);
    }

    fn fused_step(&mut self, method: Method, t: f64, y: &mut [f64], h: f64) -> bool {
        if y.len() != self.states.len() {
            return false;
        }
        match (method, self.fused) {
            (Method::Euler, Some((euler, _))) => _ = self.fused_straight(euler, method, t, y, h, 1),
            (Method::Rk4, Some((_, rk4))) => _ = self.fused_straight(rk4, method, t, y, h, 1),
            (Method::Euler, None) if self.csr.is_some() => self.csr_euler(t, y, h),
            (Method::Rk4, None) if self.csr.is_some() => self.csr_rk4(t, y, h),
            _ => return false,
        }
        true
    }

    fn fused_steps(&mut self, method: Method, t: f64, y: &mut [f64], h: f64, steps: u64) -> Option<u64> {
        // Inputs are read at each step's stage times, on this side: one step per call then.
        if y.len() != self.states.len() || !self.inputs.is_empty() || steps == 0 {
            return None;
        }
        match (method, self.fused) {
            (Method::Euler, Some((euler, _))) => Some(self.fused_straight(euler, method, t, y, h, steps)),
            (Method::Rk4, Some((_, rk4))) => Some(self.fused_straight(rk4, method, t, y, h, steps)),
            _ => None,
        }
    }
}

impl Backend for Jit<'_> {
    fn initial_state(&self) -> Vec<f64> {
        self.states.iter().map(|&n| self.init[n]).collect()
    }

    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.settle(t, y);
        for (o, &s) in out.iter_mut().zip(&self.layout) {
            *o = self.values[s as usize];
        }
    }

    fn n_neurons(&self) -> usize {
        self.n_neurons
    }

    fn state_neurons(&self) -> &[NeuronId] {
        &self.states
    }

    fn rebind(&mut self, bound: &Bound) {
        Jit::rebind(self, bound);
    }

    fn inputs_mut(&mut self) -> &mut dyn Inputs {
        self.source.as_mut()
    }
}

impl Drop for Jit<'_> {
    fn drop(&mut self) {
        self.dead.clear();
        self.out.clear();
        self.drive.clear();
        self.fused = None;
        // SAFETY: the module is taken once, here; the function pointers into it are gone and
        // no call can be running (drop has `&mut self`).
        unsafe { ManuallyDrop::take(&mut self.module).free_memory() };
    }
}
