//! Derived programs: the adjoint (reverse mode, a vector–Jacobian product) and the tangent
//! (forward mode, a Jacobian–vector product) of a [`Program`], as programs of their own.
//!
//! Both are made symbolically with [`Arena::adjoints`] and [`Arena::tangent`], expression by
//! expression, in a copy of the forward program's arena:
//!
//! - **adjoint**: every output gets a seed slot; the adjoint of each temp is the sum of the
//!   contributions of the expressions that read it, and is materialised as a temp of the
//!   adjoint program before it is propagated into the temp's own expression (temps in reverse
//!   order). The outputs are the adjoints of chosen inputs and params.
//! - **tangent**: chosen inputs and params get seed slots; each temp's tangent is a temp of the
//!   tangent program (temps in order). The outputs are the tangents of chosen outputs.
//!
//! The derived expressions read forward values: the derivative of `tanh` reads the `tanh` node,
//! a weight's adjoint reads the neuron it multiplies. Values that depend only on params and
//! constants are recomputed; inputs of the forward program are given again to the derived one;
//! every other forward value it reads (a temp, or a node inside an expression) is a
//! [`TapeEntry`]: the forward program made by [`with_tape`] outputs them, so a run records
//! exactly what the derived program needs (nothing at all for a linear circuit with constant
//! weights), and the derived program never recomputes the forward pass.

use super::builder::sum;
use crate::exec::Program;
// The shortest sum the JIT makes a table row of: a longer sum's first term gets a slot.
use crate::exec::jit::MIN_ROW_TERMS;
use crate::ir::{Arena, Expr, ExprId, ParamId, Seed};
use std::collections::{BTreeSet, HashMap};

/// A forward value a derived program reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum TapeEntry {
    /// A temp's slot.
    Slot(usize),
    /// An expression node inside a temp or an output.
    Node(ExprId),
}

/// A derived program. Its inputs are its seeds (`0..seeds`), then a copy of the forward
/// program's inputs, then the tape, in [`Derived::tape`] order.
#[derive(Clone, Debug)]
pub(crate) struct Derived {
    pub program: Program,
    pub seeds: usize,
    pub tape: Vec<TapeEntry>,
}

impl Derived {
    /// First slot of the forward inputs.
    pub fn env_base(&self) -> usize {
        self.seeds
    }

    /// First slot of the tape.
    pub fn tape_base(&self) -> usize {
        self.program.inputs - self.tape.len()
    }
}

/// The adjoint of `fwd`: seeds are the adjoints of all its outputs, in order; outputs are the
/// adjoints of the inputs `wrt_inputs`, then of the params `wrt_params`, in the orders given.
pub(crate) fn reverse(fwd: &Program, wrt_inputs: &[usize], wrt_params: &[ParamId]) -> Derived {
    let mut a = fwd.exprs.clone();
    let n_fwd = a.len();
    let base = fwd.slots;
    let seeds = fwd.outputs.len();
    let mut wanted = vec![false; fwd.params];
    for &p in wrt_params {
        wanted[p] = true;
    }
    let wanted = |p: ParamId| wanted.get(p).copied().unwrap_or(false);
    let mut acc: Vec<Vec<ExprId>> = vec![Vec::new(); fwd.slots];
    let mut acc_p: Vec<Vec<ExprId>> = vec![Vec::new(); fwd.params];
    for (o, &root) in fwd.outputs.iter().enumerate() {
        let seed = a.push(Expr::Neuron(base + o));
        let adj = a.adjoints(root, Seed::Node(seed), &wanted);
        collect(adj, &mut acc, &mut acc_p);
    }
    let mut temps: Vec<ExprId> = Vec::new();
    for &(slot, e) in fwd.temps.iter().rev() {
        if acc[slot].is_empty() {
            continue;
        }
        let total = sum(&mut a, &acc[slot]);
        let seed = match a.get(total) {
            Expr::Neuron(_) | Expr::Const(_) => total,
            _ => {
                temps.push(total);
                a.push(Expr::Neuron(base + seeds + temps.len() - 1))
            }
        };
        let adj = a.adjoints(e, Seed::Node(seed), &wanted);
        collect(adj, &mut acc, &mut acc_p);
    }
    let mut outputs = Vec::with_capacity(wrt_inputs.len() + wrt_params.len());
    for &k in wrt_inputs {
        outputs.push(sum(&mut a, &acc[k]));
    }
    for &p in wrt_params {
        outputs.push(sum(&mut a, &acc_p[p]));
    }
    extract(fwd, a, n_fwd, seeds, &temps, &outputs)
}

/// Adds the contributions of one sweep to the slots' and params' adjoints.
fn collect(adj: crate::ir::Adjoints, acc: &mut [Vec<ExprId>], acc_p: &mut [Vec<ExprId>]) {
    for (k, e) in adj.neurons {
        acc[k].push(e);
    }
    for (p, e) in adj.params {
        acc_p[p].push(e);
    }
}

/// The tangent of `fwd`: seeds are the tangents of the inputs `seeded_inputs`, then of the params
/// `seeded_params`; outputs are the tangents of the outputs `outputs` (indices), in order.
pub(crate) fn tangent(fwd: &Program, seeded_inputs: &[usize], seeded_params: &[ParamId], outputs: &[usize]) -> Derived {
    let mut a = fwd.exprs.clone();
    let n_fwd = a.len();
    let base = fwd.slots;
    let seeds = seeded_inputs.len() + seeded_params.len();
    let mut slot_tan: Vec<Option<ExprId>> = vec![None; fwd.slots];
    let mut param_tan: Vec<Option<ExprId>> = vec![None; fwd.params];
    for (j, &k) in seeded_inputs.iter().enumerate() {
        slot_tan[k] = Some(a.push(Expr::Neuron(base + j)));
    }
    for (j, &p) in seeded_params.iter().enumerate() {
        param_tan[p] = Some(a.push(Expr::Neuron(base + seeded_inputs.len() + j)));
    }
    let mut memo = HashMap::new();
    let mut temps: Vec<ExprId> = Vec::new();
    for &(slot, e) in &fwd.temps {
        let t = a.tangent(e, &mut |leaf| leaf_tangent(leaf, &slot_tan, &param_tan), &mut memo);
        slot_tan[slot] = t.map(|t| match a.get(t) {
            Expr::Neuron(_) | Expr::Const(_) => t,
            _ => {
                temps.push(t);
                a.push(Expr::Neuron(base + seeds + temps.len() - 1))
            }
        });
    }
    let outs: Vec<ExprId> = outputs
        .iter()
        .map(|&o| {
            let t = a.tangent(fwd.outputs[o], &mut |leaf| leaf_tangent(leaf, &slot_tan, &param_tan), &mut memo);
            t.unwrap_or_else(|| a.konst(0.0))
        })
        .collect();
    extract(fwd, a, n_fwd, seeds, &temps, &outs)
}

fn leaf_tangent(leaf: Expr, slots: &[Option<ExprId>], params: &[Option<ExprId>]) -> Option<ExprId> {
    match leaf {
        Expr::Neuron(k) => slots.get(k).copied().flatten(),
        Expr::Param(p) => params.get(p).copied().flatten(),
        _ => None,
    }
}

/// What a node of the working arena becomes in the derived program.
#[derive(Clone, Copy)]
enum Role {
    /// Copied (with its operands mapped).
    Copy,
    /// A forward input: read from the derived program's copy of the inputs.
    Env(usize),
    /// Read from the tape.
    Tape(TapeEntry),
    /// A seed or derived temp (placeholder slot, counted from the forward program's slot count).
    Placeholder(usize),
}

/// Builds the derived program from the working arena `a` (the forward nodes `0..n_fwd`, then the
/// derived ones): `temps[t]` is computed into placeholder `seeds + t`, `outputs` are its outputs.
fn extract(fwd: &Program, a: Arena, n_fwd: usize, seeds: usize, temps: &[ExprId], outputs: &[ExprId]) -> Derived {
    // Which forward nodes depend on a slot (so are worth recording rather than recomputing).
    let mut dep = vec![false; n_fwd];
    for id in 0..n_fwd as ExprId {
        dep[id as usize] = match a.get(id) {
            Expr::Neuron(_) => true,
            _ => a.operands(id).any(|o| dep[o as usize]),
        };
    }
    let role = |id: ExprId| -> Role {
        let e = a.get(id);
        if (id as usize) < n_fwd {
            match e {
                Expr::Neuron(k) if k < fwd.inputs => Role::Env(k),
                Expr::Neuron(k) => Role::Tape(TapeEntry::Slot(k)),
                _ if dep[id as usize] => Role::Tape(TapeEntry::Node(id)),
                _ => Role::Copy,
            }
        } else {
            match e {
                Expr::Neuron(k) => Role::Placeholder(k - fwd.slots),
                _ => Role::Copy,
            }
        }
    };
    // The nodes reached from the roots, stopping at leaves of the derived program.
    let mut reached = BTreeSet::new();
    let mut tape = BTreeSet::new();
    let mut stack: Vec<ExprId> = temps.iter().chain(outputs).copied().collect();
    while let Some(id) = stack.pop() {
        if !reached.insert(id) {
            continue;
        }
        match role(id) {
            Role::Copy => stack.extend(a.operands(id)),
            Role::Tape(t) => {
                tape.insert(t);
            }
            Role::Env(_) | Role::Placeholder(_) => {}
        }
    }
    let tape: Vec<TapeEntry> = tape.into_iter().collect();
    let tape_index: HashMap<TapeEntry, usize> = tape.iter().enumerate().map(|(i, &t)| (t, i)).collect();
    let env_base = seeds;
    let tape_base = env_base + fwd.inputs;
    let temp_base = tape_base + tape.len();
    let shared = shared_nodes(&a, &reached, temps, outputs, |id| matches!(role(id), Role::Copy));
    let shared_slot: HashMap<ExprId, usize> =
        shared.iter().enumerate().map(|(i, &id)| (id, temp_base + temps.len() + i)).collect();
    // A shared node's own expression, computed into its slot (`map` gives its users the slot).
    let mut shared_expr: HashMap<ExprId, ExprId> = HashMap::new();
    let mut b = Arena::default();
    let mut map: HashMap<ExprId, ExprId> = HashMap::new();
    for &id in &reached {
        let new = match role(id) {
            Role::Env(k) => Expr::Neuron(env_base + k),
            Role::Tape(t) => Expr::Neuron(tape_base + tape_index[&t]),
            Role::Placeholder(j) if j < seeds => Expr::Neuron(j),
            Role::Placeholder(j) => Expr::Neuron(temp_base + (j - seeds)),
            Role::Copy => {
                let m = |x: ExprId| map[&x];
                match a.get(id) {
                    e @ (Expr::Const(_) | Expr::Param(_) | Expr::Neuron(_)) => e,
                    Expr::Neg(x) => Expr::Neg(m(x)),
                    Expr::Add(x, y) => Expr::Add(m(x), m(y)),
                    Expr::Sub(x, y) => Expr::Sub(m(x), m(y)),
                    Expr::Mul(x, y) => Expr::Mul(m(x), m(y)),
                    Expr::Div(x, y) => Expr::Div(m(x), m(y)),
                    Expr::Call(f, args) => {
                        let mut out = [0; 3];
                        for (slot, &x) in out.iter_mut().zip(&args).take(f.arity()) {
                            *slot = m(x);
                        }
                        let first = out[0];
                        out[f.arity()..].fill(first);
                        Expr::Call(f, out)
                    }
                }
            }
        };
        let node = b.push(new);
        match shared_slot.get(&id) {
            Some(&k) => {
                shared_expr.insert(id, node);
                map.insert(id, b.push(Expr::Neuron(k)));
            }
            None => {
                map.insert(id, node);
            }
        }
    }
    // Each shared node is computed just before the first temp (or the outputs) that reads it,
    // after the shared nodes it reads itself (lower ids: operands come first).
    let is_copy = |id: ExprId| matches!(role(id), Role::Copy);
    let mut placed: std::collections::HashSet<ExprId> = std::collections::HashSet::new();
    let mut program_temps = Vec::with_capacity(temps.len() + shared.len());
    let mut place = |roots: &[ExprId], program_temps: &mut Vec<(usize, ExprId)>| {
        let mut found = Vec::new();
        let mut stack: Vec<ExprId> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if !is_copy(id) || !placed.insert(id) {
                continue;
            }
            if shared_slot.contains_key(&id) {
                found.push(id);
            }
            stack.extend(a.operands(id));
        }
        found.sort_unstable();
        for id in found {
            program_temps.push((shared_slot[&id], shared_expr[&id]));
        }
    };
    for (t, e) in temps.iter().enumerate() {
        place(std::slice::from_ref(e), &mut program_temps);
        program_temps.push((temp_base + t, map[e]));
    }
    place(outputs, &mut program_temps);
    let program = Program {
        exprs: b,
        inputs: temp_base,
        slots: temp_base + temps.len() + shared.len(),
        temps: program_temps,
        outputs: outputs.iter().map(|e| map[e]).collect(),
        params: fwd.params,
    };
    Derived { program, seeds, tape }
}

/// A node read this many times or more is computed into a slot of its own (see
/// [`shared_nodes`]). Fewer uses are left to the code's own sharing within a chunk: a slot's
/// store and loads cost more than recomputing a node read twice (the benchmark family's linear
/// adjoints slowed by a third when every node read twice had a slot).
const MIN_SHARED_USES: u32 = 8;

/// The interior nodes (among `reached`, those `copied` into the derived program) that at least
/// [`MIN_SHARED_USES`] nodes or roots read: computed once into a slot of their own rather than once in every
/// chunk of code that reads them (a root among them is then a copy of that slot). A gate's adjoint, which every weight
/// of the gate's row multiplies, is one: recomputed, it costs more than the weights' products.
fn shared_nodes(
    a: &Arena,
    reached: &BTreeSet<ExprId>,
    temps: &[ExprId],
    outputs: &[ExprId],
    copied: impl Fn(ExprId) -> bool,
) -> Vec<ExprId> {
    let mut uses: HashMap<ExprId, u32> = HashMap::new();
    for &id in reached.iter().filter(|&&id| copied(id)) {
        for op in a.operands(id) {
            *uses.entry(op).or_default() += 1;
        }
    }
    for r in temps.iter().chain(outputs) {
        *uses.entry(*r).or_default() += 1;
    }
    let interior = |id: ExprId| copied(id) && !matches!(a.get(id), Expr::Const(_) | Expr::Param(_) | Expr::Neuron(_));
    let mut out: Vec<ExprId> = reached
        .iter()
        .copied()
        .filter(|&id| interior(id) && uses.get(&id).is_some_and(|&n| n >= MIN_SHARED_USES))
        .collect();
    // The first term of a root's long sum, when it is no leaf: an adjoint whose first
    // contribution is a product of two values (a GRU's `z * h_prev` path) and the rest a
    // layer's `weight * adjoint` terms. In a slot of its own it is a term like the others, so
    // the JIT's planner sums the whole spine as one table row, in the same order.
    for &r in temps.iter().chain(outputs) {
        let (mut node, mut terms) = (r, 1);
        while copied(node)
            && let Expr::Add(x, _) | Expr::Sub(x, _) = a.get(node)
        {
            node = x;
            terms += 1;
        }
        // A `weight * x` head is a row's term already.
        let weighted = |x: ExprId, y: ExprId| {
            matches!(a.get(x), Expr::Const(_) | Expr::Param(_)) || matches!(a.get(y), Expr::Const(_) | Expr::Param(_))
        };
        let linear = match a.get(node) {
            Expr::Mul(x, y) => weighted(x, y),
            Expr::Neg(_) => true,
            _ => false,
        };
        if terms > MIN_ROW_TERMS && interior(node) && !linear {
            out.push(node);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// `fwd` with the values of `tape` as extra outputs after its own. A node's value becomes a temp
/// right after the first temp computing it, so that it is computed once.
pub(crate) fn with_tape(fwd: &Program, tape: &[TapeEntry]) -> Program {
    let mut p = fwd.clone();
    let mut slot_of: HashMap<ExprId, usize> = HashMap::new();
    for t in tape {
        if let TapeEntry::Node(id) = *t {
            let s = p.slots + slot_of.len();
            slot_of.entry(id).or_insert(s);
        }
    }
    p.slots += slot_of.len();
    let mut placed = vec![false; p.slots];
    let mut temps = Vec::with_capacity(fwd.temps.len() + slot_of.len());
    for &(slot, e) in &fwd.temps {
        temps.push((slot, e));
        if slot_of.is_empty() {
            continue;
        }
        for id in fwd.exprs.subtree(e) {
            if let Some(&s) = slot_of.get(&id)
                && !placed[s]
            {
                placed[s] = true;
                temps.push((s, id));
            }
        }
    }
    let mut rest: Vec<(usize, ExprId)> =
        slot_of.iter().filter(|(_, s)| !placed[**s]).map(|(&id, &s)| (s, id)).collect();
    rest.sort_unstable();
    temps.extend(rest);
    p.temps = temps;
    for t in tape {
        let k = match *t {
            TapeEntry::Slot(k) => k,
            TapeEntry::Node(id) => slot_of[&id],
        };
        let leaf = p.exprs.push(Expr::Neuron(k));
        p.outputs.push(leaf);
    }
    p
}
