//! Phase 1 of the JIT: the IR's dead-neuron and right-hand-side equations as straight-line code,
//! cut into chunks of bounded size, each of which becomes one native function.
//!
//! Within a chunk every expression node is computed once (common subexpressions are shared, a
//! neuron or param is loaded once) and constant subtrees are folded with the very functions the
//! interpreter uses ([`Func::apply`] and the f64 operators), so the folded numbers are the ones it
//! would compute. When a chunk reaches the size limit in the middle of an expression, the values
//! the rest of it needs are spilled into temp slots (after the neuron slots of the `values`
//! buffer) and reloaded at the start of the next chunk, so even one huge expression is cut.
//!
//! Every slot index in a plan is checked against the circuit, so the generated code never reads
//! or writes outside its buffers when they have the lengths the plan gives.

use super::{JitError, linear};
use crate::ir::{Circuit, Drive, Expr, ExprId, Func, NeuronId, Role};
use std::collections::HashMap;

/// Index of an earlier instruction of the same chunk (its value).
pub(crate) type Local = u32;

/// One straight-line instruction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Inst {
    /// A constant.
    Const(f64),
    /// `values[k]`.
    Load(u32),
    /// `params[k]`.
    Param(u32),
    /// `-a`
    Neg(Local),
    /// `a + b`
    Add(Local, Local),
    /// `a - b`
    Sub(Local, Local),
    /// `a * b`
    Mul(Local, Local),
    /// `a / b`
    Div(Local, Local),
    /// A builtin; the first `arity` slots are used.
    Call(Func, [Local; 3]),
    /// `out[k]` (a right-hand side's linear part, summed by the CSR pass).
    LoadOut(u32),
    /// `values[k] = a` (no value of its own).
    Store(u32, Local),
    /// `out[k] = a` (no value of its own).
    Out(u32, Local),
}

/// How the state neurons' right-hand sides are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Every equation as straight-line code.
    Straight,
    /// The linear prefix of every equation in CSR tables, the rest as straight-line code.
    Csr,
}

/// The code of one circuit.
#[derive(Clone, Debug)]
pub(crate) struct Plan {
    /// Chunks computing the dead neurons, to run in order.
    pub dead: Vec<Vec<Inst>>,
    /// Chunks writing the state neurons' right-hand sides to `out`, to run after `dead`. In the
    /// CSR shape they only finish the rows with a non-linear remainder, continuing from the
    /// linear part the CSR pass left in `out`.
    pub out: Vec<Vec<Inst>>,
    /// Chunks writing the state neurons' drives (`rhs - V`, self terms folded) to `out`, to run
    /// after `dead`; in the CSR shape only for the rows of `csr_drive` with a remainder.
    pub drive: Vec<Vec<Inst>>,
    /// The slot of every neuron in `values` (state neurons first, in state order).
    pub layout: Vec<u32>,
    /// The CSR tables of the right-hand sides (CSR shape only).
    pub csr: Option<Tables>,
    /// The CSR tables of the drives (CSR shape only).
    pub csr_drive: Option<Tables>,
    /// Length of the `values` buffer: the neurons, then the temp slots.
    pub values_len: usize,
    /// Length of the `params` buffer.
    pub params_len: usize,
    /// Length of the `out` buffer (the number of state neurons).
    pub out_len: usize,
}

/// The linear parts of the state neurons' right-hand sides, row by row.
#[derive(Clone, Debug, Default)]
pub(crate) struct Tables {
    /// Row i (state i) is `row_start[i]..row_start[i + 1]`.
    pub row_start: Vec<u32>,
    /// The `values` slot each entry reads.
    pub cols: Vec<u32>,
    /// Each entry's weight.
    pub weights: Vec<linear::Weight>,
    /// The rows whose right-hand side has a non-linear remainder (finished by `Plan::out`).
    pub impure: Vec<u32>,
}

/// The slot of every neuron: the state neurons first, in state order (so a state vector is one
/// contiguous run of `values`), then the others in declaration order.
pub(crate) fn layout(circuit: &Circuit) -> Result<Vec<u32>, JitError> {
    let n = circuit.neurons.len();
    slot(n)?;
    let mut out = vec![0; n];
    let mut next = 0;
    for pass_states in [true, false] {
        for (i, neuron) in circuit.neurons.iter().enumerate() {
            if (neuron.role == Role::State) == pass_states {
                out[i] = next;
                next += 1;
            }
        }
    }
    Ok(out)
}

impl Plan {
    /// Plans `circuit` in `shape` with chunks of about `limit` instructions (at least 1).
    pub(crate) fn new(circuit: &Circuit, limit: usize, shape: Shape) -> Result<Plan, JitError> {
        let folded = fold(circuit)?;
        let n_neurons = circuit.neurons.len();
        let layout = layout(circuit)?;
        let mut p = Planner::new(circuit, &folded, &layout, limit.max(1));
        for &d in &circuit.dead_order {
            let Some(n) = circuit.neurons.get(d) else {
                return Err(JitError::InvalidCircuit(format!("dead_order names neuron {d}, which does not exist")));
            };
            if let Some(r) = n.rhs {
                p.task(r, Dest::Value(d), None, None)?;
            }
        }
        let dead = p.finish();
        let states = circuit.states();
        let (mut csr, mut csr_drive) = (None, None);
        let free = match shape {
            Shape::Straight => Vec::new(),
            Shape::Csr => linear::neuron_free(&circuit.exprs),
        };
        match shape {
            Shape::Straight => {
                for (i, &s) in states.iter().enumerate() {
                    match circuit.neurons[s].rhs {
                        Some(r) => p.task(r, Dest::Out(slot(i)?), None, None)?,
                        None => {
                            let v = p.neuron(s)?;
                            p.push(Inst::Out(slot(i)?, v));
                        }
                    }
                }
            }
            Shape::Csr => csr = Some(csr_rows(&mut p, circuit, &free, &layout, &states, Rows::Rhs)?),
        }
        let out = p.finish();
        match shape {
            Shape::Straight => {
                for (i, &s) in states.iter().enumerate() {
                    let k = slot(i)?;
                    match (circuit.drive(i), circuit.neurons[s].rhs) {
                        (Drive::Folded(d), _) => p.task(d, Dest::Out(k), None, None)?,
                        (Drive::Relax, Some(r)) => p.task(r, Dest::Out(k), None, Some(s))?,
                        (Drive::Relax, None) => {
                            let v = p.neuron(s)?;
                            let d = p.push(Inst::Sub(v, v));
                            p.push(Inst::Out(k, d));
                        }
                    }
                }
            }
            Shape::Csr => csr_drive = Some(csr_rows(&mut p, circuit, &free, &layout, &states, Rows::Drive)?),
        }
        let drive = p.finish();
        let values_len = n_neurons + p.max_temps;
        let params_len = circuit.params.len();
        // Offsets are i32 immediates in the generated code.
        for len in [values_len, params_len, states.len()] {
            if len.checked_mul(8).is_none_or(|b| b > i32::MAX as usize) {
                return Err(JitError::TooLarge(len));
            }
        }
        Ok(Plan { dead, out, drive, layout, csr, csr_drive, values_len, params_len, out_len: states.len() })
    }
}

/// Which quantity CSR rows compute.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Rows {
    Rhs,
    Drive,
}

/// The CSR tables of every state's right-hand side or drive, the remainders planned into `p`.
///
/// A relaxing drive (`rhs - V`) is the rhs's row with the term `-1 * V` appended (`acc + (-V)`
/// is `acc - V` exactly), or, when the row has a remainder, the remainder's code followed by the
/// subtraction: either way the interpreter's operations.
fn csr_rows(
    p: &mut Planner,
    circuit: &Circuit,
    free: &[bool],
    layout: &[u32],
    states: &[NeuronId],
    rows: Rows,
) -> Result<Tables, JitError> {
    let n_neurons = circuit.neurons.len();
    let mut t = Tables { row_start: vec![0], ..Tables::default() };
    for (i, &s) in states.iter().enumerate() {
        let (root, minus) = match (rows, circuit.drive(i)) {
            (Rows::Drive, Drive::Folded(d)) => (Some(d), None),
            (Rows::Drive, Drive::Relax) => (circuit.neurons[s].rhs, Some(s)),
            (Rows::Rhs, _) => (circuit.neurons[s].rhs, None),
        };
        let mut split = match root {
            Some(r) => linear::split(&circuit.exprs, free, r),
            None => linear::Split::neuron(s),
        };
        if let (Some(m), None) = (minus, split.remainder) {
            split.terms.push(linear::Term { neuron: m, weight: linear::Weight { negate: true, coef: None } });
        }
        for term in &split.terms {
            if term.neuron >= n_neurons {
                return Err(JitError::InvalidCircuit(format!(
                    "an expression reads neuron {}, which does not exist",
                    term.neuron
                )));
            }
            t.cols.push(layout[term.neuron]);
            t.weights.push(term.weight);
        }
        t.row_start.push(slot(t.cols.len())?);
        if let Some(rest) = split.remainder {
            let k = slot(i)?;
            t.impure.push(k);
            p.task(rest.root, Dest::Out(k), rest.prefix.map(|node| (node, k)), minus)?;
        }
    }
    Ok(t)
}

/// A buffer index as an instruction operand.
fn slot(k: usize) -> Result<u32, JitError> {
    u32::try_from(k).map_err(|_| JitError::TooLarge(k))
}

/// The value of every constant subtree (reads no neuron and no param), checking operand order.
pub(crate) fn fold(circuit: &Circuit) -> Result<Vec<Option<f64>>, JitError> {
    let a = &circuit.exprs;
    let mut out: Vec<Option<f64>> = Vec::with_capacity(a.len());
    for id in 0..a.len() as ExprId {
        let mut ops = [0.0; 3];
        let mut all_const = true;
        for (k, op) in a.operands(id).enumerate() {
            if op >= id {
                return Err(JitError::InvalidCircuit(format!("expression {id} uses the later expression {op}")));
            }
            match out[op as usize] {
                Some(c) => ops[k] = c,
                None => all_const = false,
            }
        }
        let [x, y, _] = ops;
        let v = match a.get(id) {
            Expr::Const(c) => Some(c),
            Expr::Param(_) | Expr::Neuron(_) => None,
            _ if !all_const => None,
            Expr::Neg(_) => Some(-x),
            Expr::Add(..) => Some(x + y),
            Expr::Sub(..) => Some(x - y),
            Expr::Mul(..) => Some(x * y),
            Expr::Div(..) => Some(x / y),
            Expr::Call(f, _) => Some(f.apply(ops)),
        };
        out.push(v);
    }
    Ok(out)
}

/// Where a task's value goes.
#[derive(Clone, Copy)]
enum Dest {
    /// The slot of this (dead) neuron.
    Value(NeuronId),
    Out(u32),
}

struct Planner<'a> {
    circuit: &'a Circuit,
    folded: &'a [Option<f64>],
    layout: &'a [u32],
    limit: usize,
    chunks: Vec<Vec<Inst>>,
    cur: Vec<Inst>,
    /// Interior (non-leaf) nodes computed in the current chunk.
    memo: HashMap<ExprId, Local>,
    /// Neurons loaded or stored in the current chunk.
    neurons: HashMap<NeuronId, Local>,
    /// Params loaded in the current chunk.
    params: HashMap<usize, Local>,
    /// Whether an interior node was computed since the chunk began (so a split makes progress).
    progress: bool,
    max_temps: usize,
}

impl<'a> Planner<'a> {
    fn new(circuit: &'a Circuit, folded: &'a [Option<f64>], layout: &'a [u32], limit: usize) -> Self {
        Planner {
            circuit,
            folded,
            layout,
            limit,
            chunks: Vec::new(),
            cur: Vec::new(),
            memo: HashMap::new(),
            neurons: HashMap::new(),
            params: HashMap::new(),
            progress: false,
            max_temps: 0,
        }
    }

    fn push(&mut self, inst: Inst) -> Local {
        self.cur.push(inst);
        (self.cur.len() - 1) as Local
    }

    /// Ends the current chunk (if it has code) and forgets its values.
    fn cut(&mut self) {
        if !self.cur.is_empty() {
            self.chunks.push(std::mem::take(&mut self.cur));
        }
        self.memo.clear();
        self.neurons.clear();
        self.params.clear();
        self.progress = false;
    }

    /// The chunks planned so far; the planner starts afresh.
    fn finish(&mut self) -> Vec<Vec<Inst>> {
        self.cut();
        std::mem::take(&mut self.chunks)
    }

    fn is_leaf(&self, id: ExprId) -> bool {
        self.folded[id as usize].is_some() || matches!(self.circuit.exprs.get(id), Expr::Neuron(_) | Expr::Param(_))
    }

    /// The value of neuron `n`, loaded once per chunk.
    fn neuron(&mut self, n: NeuronId) -> Result<Local, JitError> {
        if n >= self.circuit.neurons.len() {
            return Err(JitError::InvalidCircuit(format!("an expression reads neuron {n}, which does not exist")));
        }
        if let Some(&l) = self.neurons.get(&n) {
            return Ok(l);
        }
        let l = self.push(Inst::Load(self.layout[n]));
        self.neurons.insert(n, l);
        Ok(l)
    }

    /// The value of node `id`: a leaf is emitted on first use in the chunk, an interior node must
    /// have been computed (or reloaded) in it.
    fn operand(&mut self, id: ExprId) -> Result<Local, JitError> {
        if let Some(c) = self.folded[id as usize] {
            // Constants are immediates: cheaper to repeat than to share.
            return Ok(self.push(Inst::Const(c)));
        }
        match self.circuit.exprs.get(id) {
            Expr::Neuron(n) => self.neuron(n),
            Expr::Param(p) => {
                if p >= self.circuit.params.len() {
                    return Err(JitError::InvalidCircuit(format!(
                        "an expression reads param {p}, which does not exist"
                    )));
                }
                if let Some(&l) = self.params.get(&p) {
                    return Ok(l);
                }
                let l = self.push(Inst::Param(slot(p)?));
                self.params.insert(p, l);
                Ok(l)
            }
            _ => Ok(self.memo[&id]),
        }
    }

    /// The interior nodes of `root` not yet computed in this chunk, operands before users.
    fn pending(&self, root: ExprId) -> Vec<ExprId> {
        let mut out = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if self.is_leaf(id) || self.memo.contains_key(&id) || !seen.insert(id) {
                continue;
            }
            out.push(id);
            stack.extend(self.circuit.exprs.operands(id));
        }
        out.sort_unstable();
        out
    }

    /// Ends the chunk in the middle of an expression: the computed values that the nodes still
    /// to do read are spilled to temp slots and reloaded at the start of the next chunk.
    fn split(&mut self, rest: &[ExprId]) -> Result<(), JitError> {
        let mut live: Vec<ExprId> = rest
            .iter()
            .flat_map(|&id| self.circuit.exprs.operands(id))
            .filter(|op| self.memo.contains_key(op))
            .collect();
        live.sort_unstable();
        live.dedup();
        let base = self.circuit.neurons.len();
        slot(base + live.len())?;
        for (j, &id) in live.iter().enumerate() {
            let v = self.memo[&id];
            self.push(Inst::Store((base + j) as u32, v));
        }
        self.cut();
        for (j, &id) in live.iter().enumerate() {
            let l = self.push(Inst::Load((base + j) as u32));
            self.memo.insert(id, l);
        }
        self.max_temps = self.max_temps.max(live.len());
        Ok(())
    }

    /// Computes expression `root` (minus neuron `minus`, when given) and stores it at `dest`.
    /// With `preset = Some((node, k))` the interior node `node` is not computed but read from
    /// `out[k]` (where the CSR pass left it).
    fn task(
        &mut self,
        root: ExprId,
        dest: Dest,
        preset: Option<(ExprId, u32)>,
        minus: Option<NeuronId>,
    ) -> Result<(), JitError> {
        if self.cur.len() >= self.limit {
            self.cut();
        }
        if let Some((node, k)) = preset
            && !self.is_leaf(node)
            && !self.memo.contains_key(&node)
        {
            let l = self.push(Inst::LoadOut(k));
            self.memo.insert(node, l);
        }
        let nodes = self.pending(root);
        for (k, &id) in nodes.iter().enumerate() {
            if self.cur.len() >= self.limit && self.progress {
                self.split(&nodes[k..])?;
            }
            let inst = match self.circuit.exprs.get(id) {
                Expr::Neg(a) => Inst::Neg(self.operand(a)?),
                Expr::Add(a, b) => Inst::Add(self.operand(a)?, self.operand(b)?),
                Expr::Sub(a, b) => Inst::Sub(self.operand(a)?, self.operand(b)?),
                Expr::Mul(a, b) => Inst::Mul(self.operand(a)?, self.operand(b)?),
                Expr::Div(a, b) => Inst::Div(self.operand(a)?, self.operand(b)?),
                Expr::Call(f, args) => {
                    let mut ls = [0; 3];
                    for (slot, &a) in ls.iter_mut().zip(&args).take(f.arity()) {
                        *slot = self.operand(a)?;
                    }
                    Inst::Call(f, ls)
                }
                Expr::Const(_) | Expr::Param(_) | Expr::Neuron(_) => unreachable!("leaves are not pending"),
            };
            let l = self.push(inst);
            self.memo.insert(id, l);
            self.progress = true;
        }
        let mut v = self.operand(root)?;
        if let Some(n) = minus {
            let x = self.neuron(n)?;
            v = self.push(Inst::Sub(v, x));
        }
        match dest {
            Dest::Value(n) => {
                self.push(Inst::Store(self.layout[n], v));
                self.neurons.insert(n, v);
            }
            Dest::Out(k) => {
                self.push(Inst::Out(k, v));
            }
        }
        Ok(())
    }
}
