//! Building [`Program`]s: slots, temps, outputs, and copies of a circuit's expressions with their
//! neuron leaves rebound to slots.

use crate::exec::Program;
use crate::ir::{Arena, Expr, ExprId, NeuronId};
use std::collections::HashMap;

/// A program under construction. Inputs must all be made before the first temp.
#[derive(Debug, Default)]
pub(crate) struct Builder {
    /// The program's expressions.
    pub exprs: Arena,
    inputs: usize,
    slots: usize,
    temps: Vec<(usize, ExprId)>,
    outputs: Vec<ExprId>,
    params: usize,
}

impl Builder {
    /// An empty program reading a params buffer of length `params`.
    pub fn new(params: usize) -> Self {
        Builder { params, ..Builder::default() }
    }

    /// A new input slot; returns the leaf reading it.
    pub fn input(&mut self) -> ExprId {
        assert_eq!(self.inputs, self.slots, "inputs are made before temps");
        self.inputs += 1;
        self.slots += 1;
        self.exprs.push(Expr::Neuron(self.slots - 1))
    }

    /// `n` new input slots.
    pub fn inputs(&mut self, n: usize) -> Vec<ExprId> {
        (0..n).map(|_| self.input()).collect()
    }

    /// A new temp slot computing `e`; returns the leaf reading it.
    pub fn temp(&mut self, e: ExprId) -> ExprId {
        self.temps.push((self.slots, e));
        self.slots += 1;
        self.exprs.push(Expr::Neuron(self.slots - 1))
    }

    /// Appends an output.
    pub fn output(&mut self, e: ExprId) {
        self.outputs.push(e);
    }

    /// Pushes a node as it is (no simplification: the arithmetic of a step is written exactly).
    pub fn node(&mut self, e: Expr) -> ExprId {
        self.exprs.push(e)
    }

    /// A constant node.
    pub fn konst(&mut self, c: f64) -> ExprId {
        self.exprs.push(Expr::Const(c))
    }

    /// Copies the expression `root` of `src` into the program, every `Neuron(n)` leaf replaced by
    /// `leaf(n)` (a node of the program) and params kept. `memo` maps nodes of `src` already
    /// copied under the same `leaf`, so shared subexpressions stay shared.
    pub fn copy(
        &mut self,
        src: &Arena,
        root: ExprId,
        leaf: &dyn Fn(NeuronId) -> ExprId,
        memo: &mut HashMap<ExprId, ExprId>,
    ) -> ExprId {
        let mut todo = Vec::new();
        let mut stack = vec![root];
        let mut seen = std::collections::HashSet::new();
        while let Some(id) = stack.pop() {
            if memo.contains_key(&id) || !seen.insert(id) {
                continue;
            }
            todo.push(id);
            stack.extend(src.operands(id));
        }
        todo.sort_unstable();
        for id in todo {
            let m = |x: ExprId| memo[&x];
            let e = match src.get(id) {
                Expr::Neuron(n) => {
                    memo.insert(id, leaf(n));
                    continue;
                }
                e @ (Expr::Const(_) | Expr::Param(_)) => e,
                Expr::Neg(x) => Expr::Neg(m(x)),
                Expr::Add(x, y) => Expr::Add(m(x), m(y)),
                Expr::Sub(x, y) => Expr::Sub(m(x), m(y)),
                Expr::Mul(x, y) => Expr::Mul(m(x), m(y)),
                Expr::Div(x, y) => Expr::Div(m(x), m(y)),
                Expr::Call(f, args) => {
                    let mut a = [0; 3];
                    for (slot, &x) in a.iter_mut().zip(&args).take(f.arity()) {
                        *slot = m(x);
                    }
                    // Unused argument slots point at the first argument (any existing node).
                    let first = a[0];
                    a[f.arity()..].fill(first);
                    Expr::Call(f, a)
                }
            };
            let new = self.exprs.push(e);
            memo.insert(id, new);
        }
        memo[&root]
    }

    /// The finished program.
    pub fn finish(self) -> Program {
        Program {
            exprs: self.exprs,
            inputs: self.inputs,
            slots: self.slots,
            temps: self.temps,
            outputs: self.outputs,
            params: self.params,
        }
    }
}

/// `terms[0] + terms[1] + ...` in `a`, left to right, zeros dropped; 0 when empty.
pub(crate) fn sum(a: &mut Arena, terms: &[ExprId]) -> ExprId {
    let mut acc: Option<ExprId> = None;
    for &t in terms {
        acc = Some(match acc {
            None => t,
            Some(s) => a.add(s, t),
        });
    }
    acc.unwrap_or_else(|| a.konst(0.0))
}
