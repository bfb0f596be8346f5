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

use super::{JitError, lanes, linear};
use crate::ir::{Circuit, Drive, Expr, ExprId, Func, NeuronId, Role};
use std::collections::{HashMap, HashSet};
use std::ops::Range;

/// A dead neuron's sum of at least this many `weight * neuron` terms becomes a table row
/// ([`DeadRows`]) rather than code: below it the row's loop costs more than the code it saves.
pub(crate) const MIN_ROW_TERMS: usize = 8;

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

/// What a plan is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Purpose {
    /// A circuit's evaluation: right-hand sides and drives; dead neurons' long sums as table
    /// rows in the CSR shape (the straight shape is for small circuits, whose dead neurons the
    /// fused step computes inline anyway).
    Circuit,
    /// A straight-line program (`program.rs`): its outputs are the state neurons' right-hand
    /// sides, never integrated (no drives); long sums are table rows, and outputs that are a
    /// product of two slots (a weight's gradient: a gate's adjoint times an input) are entries
    /// of [`Plan::products`] rather than code.
    Program,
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
    /// The dead neurons' long sums as table rows, and the order of rows and `dead` chunks.
    pub dead_rows: DeadRows,
    /// `out[k] = values[a] * values[b]` for each `(k, a, b)`, computed after `dead` and
    /// independent of `out`'s chunks (which write other slots); [`Purpose::Program`] only.
    pub products: Vec<(u32, u32, u32)>,
}

/// The long linear sums inside dead neurons' equations, each a row summed like a CSR row
/// (`linear.rs`: the same bits as the expression) into a slot of its own after the neurons, where
/// the dead neurons' code reads it. Gated cells' gates are such sums: as code, every weight is
/// an instruction, so compile time and code size grow with the weights; as rows they are data.
#[derive(Clone, Debug, Default)]
pub(crate) struct DeadRows {
    /// Row r is `row_start[r]..row_start[r + 1]`.
    pub row_start: Vec<u32>,
    /// The `values` slot each entry reads.
    pub cols: Vec<u32>,
    /// Each entry's weight.
    pub weights: Vec<linear::Weight>,
    /// The `values` slot each row's sum goes to.
    pub dest: Vec<u32>,
    /// Gates: dead neurons `f(arg)` of a layer (their argument reads a row; `f` one that
    /// [`lanes::handles`]), applied four at a time once the segment's code has left every
    /// argument in its slot (after the rows').
    pub acts: Vec<(Func, lanes::Act)>,
    /// The dead neurons' work in order: each segment's rows, its chunks of `Plan::dead`, then
    /// its gates. A new segment begins where a row reads a dead neuron that the current one
    /// computes, or code reads one of its gates.
    pub segments: Vec<Segment>,
}

/// One step of the dead neurons' work (see [`DeadRows::segments`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Segment {
    /// Rows of [`DeadRows`] to sum first.
    pub rows: Range<usize>,
    /// Then these chunks of `Plan::dead`.
    pub chunks: Range<usize>,
    /// Then these gates of [`DeadRows::acts`].
    pub acts: Range<usize>,
}

impl DeadRows {
    /// Number of rows.
    pub(crate) fn len(&self) -> usize {
        self.dest.len()
    }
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
    /// Plans `circuit` in `shape` for `purpose` with chunks of about `limit` instructions (at
    /// least 1).
    pub(crate) fn new(circuit: &Circuit, limit: usize, shape: Shape, purpose: Purpose) -> Result<Plan, JitError> {
        let folded = fold(circuit)?;
        let n_neurons = circuit.neurons.len();
        let layout = layout(circuit)?;
        let program = purpose == Purpose::Program;
        let dead_rows = program || shape == Shape::Csr;
        // In a program, the outputs' long sums are rows too (a gradient's sums over a layer),
        // summed in a last segment after every temp.
        let states = circuit.states();
        let jobs: Vec<NeuronId> = match purpose {
            Purpose::Program => circuit.dead_order.iter().chain(&states).copied().collect(),
            Purpose::Circuit => circuit.dead_order.clone(),
        };
        let found = if dead_rows { find_rows(circuit, &folded, &jobs)? } else { Vec::new() };
        let mut p = Planner::new(circuit, &folded, &layout, limit.max(1));
        let mut rows = DeadRows { row_start: vec![0], ..DeadRows::default() };
        for (_, here) in &found {
            for (node, terms) in here {
                let k = slot(n_neurons + rows.len())?;
                p.rows.insert(*node, k);
                rows.dest.push(k);
                for t in terms {
                    rows.cols.push(layout[t.neuron]);
                    rows.weights.push(t.weight);
                }
                rows.row_start.push(slot(rows.cols.len())?);
            }
        }
        // The gates: dead neurons that are `f(arg)` with a row in `arg` (so never a bare neuron,
        // as below); each argument gets a slot.
        let row_nodes: HashSet<ExprId> = found.iter().flat_map(|(_, h)| h.iter().map(|(node, _)| *node)).collect();
        // The walks below do not go into a row (its terms are neurons times weights, and a row is
        // a leaf of the code), so they cost the code's size, not the weights'.
        let is_row = |id: ExprId| row_nodes.contains(&id);
        let gates: HashMap<NeuronId, (Func, ExprId, u32)> = {
            let mut gates = HashMap::new();
            for &d in &circuit.dead_order {
                let Some(r) = circuit.neurons.get(d).and_then(|n| n.rhs) else { continue };
                if (r as usize) < circuit.exprs.len()
                    && let Expr::Call(f, [arg, ..]) = circuit.exprs.get(r)
                    && lanes::handles(f)
                    && reaches(&circuit.exprs, arg, is_row, is_row)
                {
                    let k = slot(n_neurons + rows.len() + gates.len())?;
                    gates.insert(d, (f, arg, k));
                }
            }
            gates
        };
        // In a layered circuit, also `f(n)` inside an equation, for a dead neuron `n` (a cell's
        // `tanh(c)`): applied with the gates of the segment that computes `n`, then a leaf.
        let mut of_neuron: HashMap<NeuronId, Vec<(Func, ExprId, u32)>> = HashMap::new();
        if !gates.is_empty() {
            // Those the loop below computes (a dead neuron without an equation is an input).
            let dead: HashSet<NeuronId> = circuit
                .dead_order
                .iter()
                .copied()
                .filter(|&d| circuit.neurons.get(d).is_some_and(|n| n.rhs.is_some()))
                .collect();
            let mut taken: HashSet<ExprId> = HashSet::new();
            let mut next = n_neurons + rows.len() + gates.len();
            for &d in &circuit.dead_order {
                let Some(r) = circuit.neurons.get(d).and_then(|n| n.rhs) else { continue };
                if (r as usize) >= circuit.exprs.len() {
                    continue;
                }
                let mut calls = Vec::new();
                reaches(
                    &circuit.exprs,
                    r,
                    |id| {
                        if let Expr::Call(f, [x, ..]) = circuit.exprs.get(id)
                            && lanes::handles(f)
                            && let Expr::Neuron(n) = circuit.exprs.get(x)
                            && dead.contains(&n)
                        {
                            calls.push((f, id, n));
                        }
                        false
                    },
                    is_row,
                );
                for (f, id, n) in calls {
                    if taken.insert(id) {
                        let k = slot(next)?;
                        next += 1;
                        p.rows.insert(id, k);
                        of_neuron.entry(n).or_default().push((f, id, k));
                    }
                }
            }
        }
        p.temp_base = n_neurons + rows.len() + gates.len() + of_neuron.values().map(Vec::len).sum::<usize>();
        let mut by_neuron: HashMap<NeuronId, &[(ExprId, Vec<linear::Term>)]> = HashMap::new();
        for (d, here) in &found {
            by_neuron.insert(*d, here);
        }
        // The dead neurons computed by the current segment so far, and its gates among them
        // (whose values exist only once the segment has run).
        let mut computed: HashSet<NeuronId> = HashSet::new();
        let mut pending: HashSet<NeuronId> = HashSet::new();
        let mut pending_nodes: HashSet<ExprId> = HashSet::new();
        let (mut next_row, mut seg_rows, mut seg_chunks, mut seg_acts) = (0, 0, 0, 0);
        for &d in &circuit.dead_order {
            let Some(n) = circuit.neurons.get(d) else {
                return Err(JitError::InvalidCircuit(format!("dead_order names neuron {d}, which does not exist")));
            };
            let Some(r) = n.rhs else { continue };
            let here = by_neuron.get(&d);
            let rows_read_segment =
                here.is_some_and(|h| h.iter().flat_map(|(_, ts)| ts).any(|t| computed.contains(&t.neuron)));
            let code_reads_gate = (!pending.is_empty() || !pending_nodes.is_empty())
                && reaches(
                    &circuit.exprs,
                    r,
                    |id| {
                        pending_nodes.contains(&id)
                            || matches!(circuit.exprs.get(id), Expr::Neuron(n) if pending.contains(&n))
                    },
                    is_row,
                );
            if rows_read_segment || code_reads_gate {
                p.cut();
                let chunks = p.chunks.len();
                rows.segments.push(Segment {
                    rows: seg_rows..next_row,
                    chunks: seg_chunks..chunks,
                    acts: seg_acts..rows.acts.len(),
                });
                (seg_rows, seg_chunks, seg_acts) = (next_row, chunks, rows.acts.len());
                computed.clear();
                pending.clear();
                pending_nodes.clear();
            }
            if let Some(h) = here {
                next_row += h.len();
            }
            match gates.get(&d) {
                Some(&(f, arg, k)) => {
                    p.task(arg, Dest::Slot(k), None, None)?;
                    rows.acts.push((f, lanes::Act { from: k, to: layout[d] }));
                    pending.insert(d);
                }
                None => p.task(r, Dest::Value(d), None, None)?,
            }
            for &(f, id, k) in of_neuron.get(&d).into_iter().flatten() {
                rows.acts.push((f, lanes::Act { from: layout[d], to: k }));
                pending_nodes.insert(id);
            }
            computed.insert(d);
        }
        let dead = p.finish();
        let n_acts = rows.acts.len();
        rows.segments.push(Segment {
            rows: seg_rows..next_row,
            chunks: seg_chunks..dead.len(),
            acts: seg_acts..n_acts,
        });
        if next_row < rows.len() {
            // The outputs' rows, read only by the outputs' code.
            rows.segments.push(Segment {
                rows: next_row..rows.len(),
                chunks: dead.len()..dead.len(),
                acts: n_acts..n_acts,
            });
        }
        let (mut csr, mut csr_drive) = (None, None);
        let mut products = Vec::new();
        let free = match shape {
            Shape::Straight => Vec::new(),
            Shape::Csr => circuit.exprs.neuron_free(),
        };
        match shape {
            Shape::Straight => {
                for (i, &s) in states.iter().enumerate() {
                    match circuit.neurons[s].rhs {
                        Some(r) if program && let Some((x, y)) = product(circuit, &folded, r)? => {
                            products.push((slot(i)?, layout[x], layout[y]));
                        }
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
            Shape::Straight if program => {}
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
        let values_len = p.temp_base + p.max_temps;
        let params_len = circuit.params.len();
        // Offsets are i32 immediates in the generated code.
        for len in [values_len, params_len, states.len()] {
            if len.checked_mul(8).is_none_or(|b| b > i32::MAX as usize) {
                return Err(JitError::TooLarge(len));
            }
        }
        Ok(Plan {
            dead,
            out,
            drive,
            layout,
            csr,
            csr_drive,
            values_len,
            params_len,
            out_len: states.len(),
            dead_rows: rows,
            products,
        })
    }
}

/// Whether a node reachable from `root` (itself included) is `hit`, without going into the
/// operands of a node that is `stop`. Ids outside the arena are not followed (planning reports
/// them).
fn reaches(
    exprs: &crate::ir::Arena,
    root: ExprId,
    mut hit: impl FnMut(ExprId) -> bool,
    stop: impl Fn(ExprId) -> bool,
) -> bool {
    let mut seen: HashSet<ExprId> = HashSet::new();
    let mut stack = vec![root];
    while let Some(id) = stack.pop() {
        if (id as usize) >= exprs.len() || !seen.insert(id) {
            continue;
        }
        if hit(id) {
            return true;
        }
        if !stop(id) {
            stack.extend(exprs.operands(id));
        }
    }
    false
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

/// The long sums (at least [`MIN_ROW_TERMS`] linear terms) in the equations of the neurons
/// `jobs`, in that order: for each neuron, the nodes whose values become rows, with their terms. A node shared by
/// several equations is a row once, listed with the first.
///
/// Each `+`/`-` spine is walked once: the sum it starts with is the only candidate on it (a node
/// lower on the same spine starts with the same terms and has fewer), and the operands off the
/// spine are searched in turn, so the search is linear in the expressions' size.
#[allow(clippy::type_complexity)]
fn find_rows(
    circuit: &Circuit,
    folded: &[Option<f64>],
    jobs: &[NeuronId],
) -> Result<Vec<(NeuronId, Vec<(ExprId, Vec<linear::Term>)>)>, JitError> {
    let exprs = &circuit.exprs;
    let free = exprs.neuron_free();
    let mut seen: HashSet<ExprId> = HashSet::new();
    let mut registered: HashSet<ExprId> = HashSet::new();
    let mut out = Vec::new();
    for &d in jobs {
        let Some(root) = circuit.neurons.get(d).and_then(|n| n.rhs) else { continue };
        let mut here = Vec::new();
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if id as usize >= exprs.len() {
                return Err(JitError::InvalidCircuit(format!("expression {id} does not exist")));
            }
            if folded[id as usize].is_some() || !seen.insert(id) {
                continue;
            }
            if !matches!(exprs.get(id), Expr::Add(..) | Expr::Sub(..)) {
                stack.extend(exprs.operands(id));
                continue;
            }
            let split = linear::split(exprs, &free, id);
            // The node the row stands for: the prefix's own spine node.
            let row = match split.remainder {
                _ if split.terms.len() < MIN_ROW_TERMS => None,
                None => Some(id),
                Some(rest) => rest.prefix,
            };
            if let Some(node) = row
                && registered.insert(node)
            {
                for t in &split.terms {
                    if t.neuron >= circuit.neurons.len() {
                        return Err(JitError::InvalidCircuit(format!(
                            "an expression reads neuron {}, which does not exist",
                            t.neuron
                        )));
                    }
                }
                seen.insert(node);
                here.push((node, split.terms));
            }
            // Down the spine to the row (or to its first operand that is no `+`/`-`), searching
            // the operands off it.
            let mut node = id;
            loop {
                match exprs.get(node) {
                    Expr::Add(a, b) | Expr::Sub(a, b) if Some(node) != row => {
                        seen.insert(node);
                        stack.push(b);
                        node = a;
                    }
                    _ => break,
                }
            }
            if Some(node) != row {
                stack.push(node);
            }
        }
        if !here.is_empty() {
            out.push((d, here));
        }
    }
    Ok(out)
}

/// `root` as `x * y` of two neurons, if it is that.
fn product(circuit: &Circuit, folded: &[Option<f64>], root: ExprId) -> Result<Option<(NeuronId, NeuronId)>, JitError> {
    let exprs = &circuit.exprs;
    let neuron = |id: ExprId| match exprs.get(id) {
        Expr::Neuron(n) if folded[id as usize].is_none() => Some(n),
        _ => None,
    };
    let Expr::Mul(a, b) = exprs.get(root) else { return Ok(None) };
    let (Some(x), Some(y)) = (neuron(a), neuron(b)) else { return Ok(None) };
    if x.max(y) >= circuit.neurons.len() {
        return Err(JitError::InvalidCircuit(format!("an expression reads neuron {}, which does not exist", x.max(y))));
    }
    Ok(Some((x, y)))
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
    /// `values[k]`: a gate's argument.
    Slot(u32),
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
    /// Nodes whose value a dead row leaves in a `values` slot: leaves for the code.
    rows: HashMap<ExprId, u32>,
    /// Row values loaded in the current chunk.
    row_loads: HashMap<ExprId, Local>,
    /// The first temp slot (after the neurons and the rows' slots).
    temp_base: usize,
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
            rows: HashMap::new(),
            row_loads: HashMap::new(),
            temp_base: circuit.neurons.len(),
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
        self.row_loads.clear();
        self.progress = false;
    }

    /// The chunks planned so far; the planner starts afresh.
    fn finish(&mut self) -> Vec<Vec<Inst>> {
        self.cut();
        std::mem::take(&mut self.chunks)
    }

    fn is_leaf(&self, id: ExprId) -> bool {
        self.folded[id as usize].is_some()
            || matches!(self.circuit.exprs.get(id), Expr::Neuron(_) | Expr::Param(_))
            || self.rows.contains_key(&id)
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
        if let Some(&k) = self.rows.get(&id) {
            if let Some(&l) = self.row_loads.get(&id) {
                return Ok(l);
            }
            let l = self.push(Inst::Load(k));
            self.row_loads.insert(id, l);
            return Ok(l);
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
        let base = self.temp_base;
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
            Dest::Slot(k) => {
                self.push(Inst::Store(k, v));
            }
            Dest::Out(k) => {
                self.push(Inst::Out(k, v));
            }
        }
        Ok(())
    }
}
