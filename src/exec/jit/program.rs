//! A [`Program`] compiled to native code with the circuit JIT's own planner and code generator.
//!
//! The program is handed to [`Plan`] as a circuit made for the purpose: one state neuron per
//! output (its right-hand side the output's expression), then one neuron per slot, the temps
//! being dead neurons in evaluation order and the inputs dead neurons without equations. The
//! planner lays state neurons out first, so slot `k` lives at `values[outputs + k]`. The code is
//! the straight-line shape's chunks (no fused step, no drives): the temps' table rows and
//! chunks run first, then the outputs' chunks and products write the output buffer. Like the circuit JIT, it computes exactly what the
//! interpreter computes, operation for operation.

use super::codegen::{self, ChunkFn};
use super::dead::DeadSums;
use super::plan::{Plan, Purpose, Shape};
use super::products::{Products, Summed};
use super::{CHUNK, JitError, plan, run};
use crate::exec::program::Program;
use crate::ir::{Arena, Circuit, Expr, ExprId, Neuron, Param, Role};
use cranelift_jit::JITModule;
use std::mem::ManuallyDrop;
use std::ops::Range;

/// A compiled program and its buffers.
pub struct CompiledProgram {
    /// Owns the code behind `temps` and `outs`; freed on drop, after which they are never called.
    module: ManuallyDrop<JITModule>,
    temps: Vec<ChunkFn>,
    /// The temps' table rows, ordered with `temps`.
    sums: DeadSums,
    /// Outputs that are products of two slots.
    products: Products,
    /// Whether the params changed since the rows' weights were computed.
    stale: bool,
    outs: Vec<ChunkFn>,
    /// The outputs' (unused) slots, the program's slots from `base`, then the planner's temps.
    values: Vec<f64>,
    base: usize,
    inputs: usize,
    params: Vec<f64>,
    out: Vec<f64>,
    /// The outputs read only as sums over runs, once [`CompiledProgram::sum_outputs`] is called.
    summed: Option<Sums>,
}

/// The running sums of a range of outputs.
struct Sums {
    range: Range<usize>,
    sums: Vec<f64>,
    /// The outputs of the range that the code writes (relative to it): added run by run.
    direct: Vec<usize>,
    /// The range's products: their factors kept run by run, summed in blocks.
    products: Summed,
}

impl CompiledProgram {
    /// Compiles `program` (which should have passed [`Program::validate`]). Params start at 0.
    pub fn new(program: &Program) -> Result<Self, JitError> {
        let circuit = as_circuit(program);
        let mut plan = Plan::new(&circuit, CHUNK, Shape::Straight, Purpose::Program)?;
        let base = program.outputs.len();
        // The layout puts the output neurons first, then the slots in order.
        if plan.layout.iter().enumerate().any(|(n, &s)| s as usize != n) {
            return Err(JitError::InvalidCircuit("unexpected slot layout".into()));
        }
        let folded = plan::fold(&circuit)?;
        let sums = DeadSums::new(
            std::mem::take(&mut plan.dead_rows),
            &circuit.exprs,
            &folded,
            plan.values_len,
            plan.dead.len(),
        )?;
        let products = Products::new(std::mem::take(&mut plan.products), plan.out_len, plan.values_len)?;
        let compiled = codegen::compile(&plan, None)?;
        Ok(CompiledProgram {
            products,
            module: ManuallyDrop::new(compiled.module),
            sums,
            stale: true,
            temps: compiled.dead,
            outs: compiled.out,
            values: vec![0.0; plan.values_len],
            base,
            inputs: program.inputs,
            params: vec![0.0; plan.params_len],
            out: vec![0.0; plan.out_len],
            summed: None,
        })
    }

    /// The input slots.
    pub fn inputs_mut(&mut self) -> &mut [f64] {
        &mut self.values[self.base..self.base + self.inputs]
    }

    /// The params buffer.
    pub fn params_mut(&mut self) -> &mut [f64] {
        self.stale = true;
        &mut self.params
    }

    /// Slot `k`'s value.
    pub fn slot(&self, k: usize) -> f64 {
        self.values[self.base + k]
    }

    /// Computes the temps and the outputs.
    pub fn run(&mut self) {
        if self.stale {
            self.sums.reweigh(&self.params);
            self.stale = false;
        }
        self.sums.run(&self.temps, &mut self.values, &self.params);
        run(&self.outs, &mut self.values, &self.params, &mut self.out);
        self.products.run(&self.values, &mut self.out);
    }

    /// The outputs of the last run.
    pub fn outputs(&self) -> &[f64] {
        &self.out
    }

    /// Declares that the outputs `range` (cut to the outputs) are read only as their sums over
    /// runs, through [`CompiledProgram::add_to_sums`] and [`CompiledProgram::take_sums`]; the
    /// products among them are then no longer written to [`CompiledProgram::outputs`]. Only the
    /// first call has an effect.
    pub fn sum_outputs(&mut self, range: Range<usize>) {
        if self.summed.is_some() {
            return;
        }
        let range = range.start.min(self.out.len())..range.end.min(self.out.len());
        let products = self.products.take_summed(range.clone());
        let mut direct = vec![true; range.len()];
        for o in products.outputs() {
            direct[o] = false;
        }
        let direct = direct.iter().enumerate().filter(|&(_, &d)| d).map(|(o, _)| o).collect();
        self.summed = Some(Sums { sums: vec![0.0; range.len()], range, direct, products });
    }

    /// Adds the last run's summed outputs to their sums.
    pub fn add_to_sums(&mut self) {
        let Some(s) = &mut self.summed else { return };
        let out = &self.out[s.range.clone()];
        for &o in &s.direct {
            s.sums[o] += out[o];
        }
        if !s.products.is_empty() {
            s.products.keep(&self.values, &mut s.sums);
        }
    }

    /// Writes the sums since the last call (0 for every output if none was declared) into
    /// `into`, which is as long as the summed range, and starts them again at 0.
    pub fn take_sums(&mut self, into: &mut [f64]) {
        let Some(s) = &mut self.summed else {
            into.fill(0.0);
            return;
        };
        s.products.flush(&mut s.sums);
        into.copy_from_slice(&s.sums);
        s.sums.fill(0.0);
    }
}

impl Drop for CompiledProgram {
    fn drop(&mut self) {
        self.temps.clear();
        self.outs.clear();
        // SAFETY: the module is taken once, here; the function pointers into it are gone and no
        // call can be running (drop has `&mut self`).
        unsafe { ManuallyDrop::take(&mut self.module).free_memory() };
    }
}

/// The program as a circuit for the planner (see the module docs).
fn as_circuit(p: &Program) -> Circuit {
    let base = p.outputs.len();
    let mut exprs = Arena::default();
    for id in 0..p.exprs.len() as ExprId {
        exprs.push(match p.exprs.get(id) {
            Expr::Neuron(k) => Expr::Neuron(base + k),
            e => e,
        });
    }
    let zero = exprs.push(Expr::Const(0.0));
    let neuron = |role, rhs| Neuron {
        name: String::new(),
        role,
        output: false,
        eps: zero,
        init: zero,
        rhs,
        span: Default::default(),
        eq_span: None,
    };
    let mut rhs = vec![None; p.slots];
    for &(slot, e) in &p.temps {
        rhs[slot] = Some(e);
    }
    let mut neurons: Vec<Neuron> = p.outputs.iter().map(|&e| neuron(Role::State, Some(e))).collect();
    neurons.extend(rhs.into_iter().map(|r| neuron(Role::Dead, r)));
    Circuit {
        name: String::new(),
        neurons,
        params: (0..p.params).map(|_| Param { name: String::new(), value: zero, span: Default::default() }).collect(),
        exprs,
        dead_order: p.temps.iter().map(|&(slot, _)| base + slot).collect(),
        // The outputs are read as right-hand sides, never integrated: no drives.
        drives: Vec::new(),
        arrays: Vec::new(),
        fixed_params: Vec::new(),
    }
}
