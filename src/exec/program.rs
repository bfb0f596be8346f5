//! Straight-line programs over a buffer of slots, and their reference interpreter.
//!
//! A [`Program`] is what derived computations are compiled as: a training step with its record
//! of intermediate values, the step's adjoint (a vector–Jacobian product), its tangent (a
//! Jacobian–vector product). It is made of IR expressions in an [`Arena`] of its own, where
//! `Expr::Neuron(k)` reads slot `k` and `Expr::Param(p)` the params buffer:
//!
//! - slots `0..inputs` are written by the caller before a run;
//! - `temps` are computed in order, each into its slot, from inputs and earlier temps;
//! - then `outputs` are computed into the output buffer.
//!
//! [`ProgramRunner`] runs a program with either back-end: [`ProgramBackend::Interp`] evaluates
//! each expression node by node with the operations of [`Arena::eval`] (the reference),
//! [`ProgramBackend::Jit`] compiles it with cranelift ([`super::jit::CompiledProgram`]) into code
//! that gives the same bits.

use super::jit::{CompiledProgram, JitError};
use crate::ir::{Arena, Expr, ExprId};

/// A straight-line program (see the module docs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    /// The expressions; operands come before their users.
    pub exprs: Arena,
    /// Slots `0..inputs` are the caller's.
    pub inputs: usize,
    /// Number of slots, inputs and temps.
    pub slots: usize,
    /// Computed slots in evaluation order: `(slot, expression)`.
    pub temps: Vec<(usize, ExprId)>,
    /// The output expressions.
    pub outputs: Vec<ExprId>,
    /// Length of the params buffer.
    pub params: usize,
}

impl Program {
    /// Checks the invariants the evaluators rely on: every expression's operands come before it,
    /// every slot and param read exists, temps write distinct computed slots and read only
    /// inputs and earlier temps.
    pub fn validate(&self) -> Result<(), String> {
        let a = &self.exprs;
        for id in 0..a.len() as ExprId {
            for op in a.operands(id) {
                if op >= id {
                    return Err(format!("expression {id} uses the later expression {op}"));
                }
            }
            match a.get(id) {
                Expr::Neuron(k) if k >= self.slots => {
                    return Err(format!("expression {id} reads slot {k} of {}", self.slots));
                }
                Expr::Param(p) if p >= self.params => {
                    return Err(format!("expression {id} reads param {p} of {}", self.params));
                }
                _ => {}
            }
        }
        let mut written = vec![false; self.slots];
        written[..self.inputs.min(self.slots)].fill(true);
        let check_reads = |root: ExprId, written: &[bool]| -> Result<(), String> {
            if root as usize >= a.len() {
                return Err(format!("expression {root} does not exist"));
            }
            for id in a.subtree(root) {
                if let Expr::Neuron(k) = a.get(id)
                    && !written[k]
                {
                    return Err(format!("slot {k} is read before it is computed"));
                }
            }
            Ok(())
        };
        for &(slot, e) in &self.temps {
            if slot < self.inputs || slot >= self.slots || written[slot] {
                return Err(format!("temp slot {slot} is an input, out of range or written twice"));
            }
            check_reads(e, &written)?;
            written[slot] = true;
        }
        for &e in &self.outputs {
            check_reads(e, &written)?;
        }
        Ok(())
    }
}

/// Which evaluator runs a [`Program`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProgramBackend {
    /// The reference interpreter.
    Interp,
    /// Native code from cranelift.
    Jit,
}

/// A program ready to run, with its slot, param and output buffers.
pub struct ProgramRunner {
    inner: Inner,
}

enum Inner {
    Interp(Box<InterpProgram>),
    Jit(Box<CompiledProgram>),
}

impl ProgramRunner {
    /// Prepares `program` for `backend` (compiling it for the JIT). Params start at 0.
    pub fn new(program: &Program, backend: ProgramBackend) -> Result<Self, JitError> {
        program.validate().map_err(JitError::InvalidCircuit)?;
        let inner = match backend {
            ProgramBackend::Interp => Inner::Interp(Box::new(InterpProgram::new(program))),
            ProgramBackend::Jit => Inner::Jit(Box::new(CompiledProgram::new(program)?)),
        };
        Ok(ProgramRunner { inner })
    }

    /// The input slots, to be written before [`ProgramRunner::run`].
    pub fn inputs_mut(&mut self) -> &mut [f64] {
        match &mut self.inner {
            Inner::Interp(p) => &mut p.slots[..p.inputs],
            Inner::Jit(p) => p.inputs_mut(),
        }
    }

    /// The params buffer.
    pub fn params_mut(&mut self) -> &mut [f64] {
        match &mut self.inner {
            Inner::Interp(p) => &mut p.params,
            Inner::Jit(p) => p.params_mut(),
        }
    }

    /// Every slot's value after the last run (inputs, then temps).
    pub fn slot(&self, k: usize) -> f64 {
        match &self.inner {
            Inner::Interp(p) => p.slots[k],
            Inner::Jit(p) => p.slot(k),
        }
    }

    /// Computes the temps and the outputs.
    pub fn run(&mut self) {
        match &mut self.inner {
            Inner::Interp(p) => p.run(),
            Inner::Jit(p) => p.run(),
        }
    }

    /// The outputs of the last run.
    pub fn outputs(&self) -> &[f64] {
        match &self.inner {
            Inner::Interp(p) => &p.out,
            Inner::Jit(p) => p.outputs(),
        }
    }

    /// Declares that the outputs `range` are read only as their sums over runs (a gradient's
    /// sum over the steps of a sequence), through [`ProgramRunner::add_to_sums`] and
    /// [`ProgramRunner::take_sums`]; [`ProgramRunner::outputs`] is then unspecified in that
    /// range. The JIT keeps the factors of the products there and sums them a block of runs at
    /// a time, with the bits of adding each run's outputs in turn. Only the first call counts.
    pub fn sum_outputs(&mut self, range: std::ops::Range<usize>) {
        match &mut self.inner {
            Inner::Interp(p) => {
                if p.sums.is_none() {
                    let range = range.start.min(p.out.len())..range.end.min(p.out.len());
                    p.sums = Some((vec![0.0; range.len()], range));
                }
            }
            Inner::Jit(p) => p.sum_outputs(range),
        }
    }

    /// Adds the last run's summed outputs to their sums (`sum += output`, run after run).
    pub fn add_to_sums(&mut self) {
        match &mut self.inner {
            Inner::Interp(p) => {
                if let Some((sums, range)) = &mut p.sums {
                    for (s, &o) in sums.iter_mut().zip(&p.out[range.clone()]) {
                        *s += o;
                    }
                }
            }
            Inner::Jit(p) => p.add_to_sums(),
        }
    }

    /// Writes the sums since the last call into `into` (as long as the summed range; all 0 if
    /// none was declared) and starts them again at 0.
    pub fn take_sums(&mut self, into: &mut [f64]) {
        match &mut self.inner {
            Inner::Interp(p) => match &mut p.sums {
                Some((sums, _)) => {
                    into.copy_from_slice(sums);
                    sums.fill(0.0);
                }
                None => into.fill(0.0),
            },
            Inner::Jit(p) => p.take_sums(into),
        }
    }
}

/// The interpreter's form of a program: for every temp and output, the nodes of its expression
/// in evaluation order (operands first), each computed once per run.
struct InterpProgram {
    exprs: Arena,
    inputs: usize,
    /// `(slot or output index, the nodes to evaluate)`; temps first, in order.
    temps: Vec<(usize, Vec<ExprId>)>,
    outputs: Vec<Vec<ExprId>>,
    slots: Vec<f64>,
    params: Vec<f64>,
    out: Vec<f64>,
    /// A node's value, valid while the expression containing it is evaluated.
    node: Vec<f64>,
    /// The running sums of the outputs in the range ([`ProgramRunner::sum_outputs`]).
    sums: Option<(Vec<f64>, std::ops::Range<usize>)>,
}

impl InterpProgram {
    fn new(p: &Program) -> Self {
        InterpProgram {
            exprs: p.exprs.clone(),
            inputs: p.inputs,
            temps: p.temps.iter().map(|&(s, e)| (s, p.exprs.subtree(e))).collect(),
            outputs: p.outputs.iter().map(|&e| p.exprs.subtree(e)).collect(),
            slots: vec![0.0; p.slots],
            params: vec![0.0; p.params],
            out: vec![0.0; p.outputs.len()],
            node: vec![0.0; p.exprs.len()],
            sums: None,
        }
    }

    fn run(&mut self) {
        for (slot, nodes) in &self.temps {
            self.slots[*slot] = eval(&self.exprs, nodes, &self.slots, &self.params, &mut self.node);
        }
        for (o, nodes) in self.out.iter_mut().zip(&self.outputs) {
            *o = eval(&self.exprs, nodes, &self.slots, &self.params, &mut self.node);
        }
    }
}

/// The value of the last of `nodes` (an expression's subtree in id order), computing each node
/// once with the operations of [`Arena::eval`].
fn eval(a: &Arena, nodes: &[ExprId], slots: &[f64], params: &[f64], node: &mut [f64]) -> f64 {
    let mut last = 0.0;
    for &id in nodes {
        let v = |k: ExprId| node[k as usize];
        last = match a.get(id) {
            Expr::Const(c) => c,
            Expr::Param(p) => params[p],
            Expr::Neuron(k) => slots[k],
            Expr::Neg(x) => -v(x),
            Expr::Add(x, y) => v(x) + v(y),
            Expr::Sub(x, y) => v(x) - v(y),
            Expr::Mul(x, y) => v(x) * v(y),
            Expr::Div(x, y) => v(x) / v(y),
            Expr::Call(f, args) => {
                let mut vals = [0.0; 3];
                for (slot, &x) in vals.iter_mut().zip(&args).take(f.arity()) {
                    *slot = v(x);
                }
                f.apply(vals)
            }
        };
        node[id as usize] = last;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Func;

    /// slots 0, 1 inputs; slot 2 = tanh(s0 * p0) + s1; out = [s2 / (1 + s2 * s2), s2 - s0].
    fn sample() -> Program {
        let mut a = Arena::default();
        let s0 = a.push(Expr::Neuron(0));
        let s1 = a.push(Expr::Neuron(1));
        let p = a.push(Expr::Param(0));
        let m = a.push(Expr::Mul(s0, p));
        let t = a.push(Expr::Call(Func::Tanh, [m, m, m]));
        let e = a.push(Expr::Add(t, s1));
        let s2 = a.push(Expr::Neuron(2));
        let sq = a.push(Expr::Mul(s2, s2));
        let one = a.push(Expr::Const(1.0));
        let den = a.push(Expr::Add(one, sq));
        let o1 = a.push(Expr::Div(s2, den));
        let o2 = a.push(Expr::Sub(s2, s0));
        Program { exprs: a, inputs: 2, slots: 3, temps: vec![(2, e)], outputs: vec![o1, o2], params: 1 }
    }

    #[test]
    fn both_back_ends_compute_the_expressions_bit_for_bit() {
        let p = sample();
        p.validate().unwrap();
        let mut runs: Vec<ProgramRunner> =
            [ProgramBackend::Interp, ProgramBackend::Jit].iter().map(|&b| ProgramRunner::new(&p, b).unwrap()).collect();
        for (x, y, w) in [(0.3, -1.2, 0.7), (2.0, 0.5, -3.0), (-0.1, 0.0, 10.0)] {
            let mut outs = Vec::new();
            for r in &mut runs {
                r.inputs_mut().copy_from_slice(&[x, y]);
                r.params_mut()[0] = w;
                r.run();
                outs.push((r.outputs().to_vec(), r.slot(2)));
            }
            let s2 = (x * w).tanh() + y;
            let want = [s2 / (1.0 + s2 * s2), s2 - x];
            assert_eq!(outs[0].0, want);
            assert_eq!(outs[0].1, s2);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&outs[0].0), bits(&outs[1].0));
            assert_eq!(outs[0].1.to_bits(), outs[1].1.to_bits());
        }
    }

    #[test]
    fn malformed_programs_are_refused() {
        let ok = sample();
        let bad = |f: &dyn Fn(&mut Program)| {
            let mut p = ok.clone();
            f(&mut p);
            assert!(p.validate().is_err());
            assert!(ProgramRunner::new(&p, ProgramBackend::Jit).is_err());
        };
        bad(&|p| p.slots = 2);
        bad(&|p| p.params = 0);
        bad(&|p| p.temps.push((2, 0)));
        bad(&|p| p.temps[0].0 = 1);
        bad(&|p| p.outputs.push(999));
        // A temp reading a later temp (node 6 reads slot 2).
        bad(&|p| {
            p.slots = 4;
            p.temps.insert(0, (3, 6));
        });
    }
}
