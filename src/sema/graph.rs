//! Checks on the flat circuit's dependency graph: algebraic loops among dead neurons, two-way
//! cables, and the evaluation order of dead neurons.
//!
//! Edges run from a neuron read in an equation to the neuron the equation defines. All walks are
//! iterative, so a 100,000-neuron chain cannot overflow the stack, and everything is linear in
//! the size of the circuit.

use super::CheckError;
use super::elaborate::SpanTable;
use crate::diag::Diags;
use crate::ir::{Circuit, Expr, ExprId, NeuronId, Role};
use crate::source::Span;
use std::collections::VecDeque;

/// `deps[v]`: the neurons v's equation reads, sorted, each once.
pub(super) fn dependencies(c: &Circuit) -> Vec<Vec<NeuronId>> {
    let (mut nodes, mut stack) = (Vec::new(), Vec::new());
    c.neurons
        .iter()
        .map(|n| n.rhs.map(|r| c.exprs.neurons_in_with(r, &mut nodes, &mut stack)).unwrap_or_default())
        .collect()
}

/// Strongly connected components (Tarjan, iterative) of the graph restricted to `keep`.
/// Returns the component index of every node (usize::MAX for nodes not kept).
fn components(n: usize, deps: &[Vec<NeuronId>], keep: &dyn Fn(NeuronId) -> bool) -> Vec<usize> {
    const NONE: usize = usize::MAX;
    let mut index = vec![NONE; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut comp = vec![NONE; n];
    let mut stack = Vec::new();
    let mut next_index = 0;
    let mut next_comp = 0;
    // Frames: (node, position in its dependency list).
    let mut frames: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if index[root] != NONE || !keep(root) {
            continue;
        }
        frames.push((root, 0));
        index[root] = next_index;
        low[root] = next_index;
        next_index += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut pos)) = frames.last_mut() {
            if let Some(&w) = deps[v].get(*pos) {
                *pos += 1;
                if !keep(w) {
                    continue;
                }
                if index[w] == NONE {
                    index[w] = next_index;
                    low[w] = next_index;
                    next_index += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    frames.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                frames.pop();
                if let Some(&(parent, _)) = frames.last() {
                    low[parent] = low[parent].min(low[v]);
                }
                if low[v] == index[v] {
                    while let Some(w) = stack.pop() {
                        on_stack[w] = false;
                        comp[w] = next_comp;
                        if w == v {
                            break;
                        }
                    }
                    next_comp += 1;
                }
            }
        }
    }
    comp
}

/// A shortest path `from -> ... -> to` following readers (from a neuron to those that read it),
/// staying inside component `comp`.
fn path_within(deps: &[Vec<NeuronId>], comp: &[usize], from: NeuronId, to: NeuronId) -> Vec<NeuronId> {
    let n = deps.len();
    let mut readers: Vec<Vec<NeuronId>> = vec![Vec::new(); n];
    for (v, ds) in deps.iter().enumerate() {
        if comp[v] == comp[from] {
            for &d in ds {
                if comp[d] == comp[from] {
                    readers[d].push(v);
                }
            }
        }
    }
    let mut prev = vec![usize::MAX; n];
    let mut queue = VecDeque::from([from]);
    let mut found = from == to && deps[from].contains(&from);
    while let Some(v) = queue.pop_front() {
        if found {
            break;
        }
        for &w in &readers[v] {
            // `to` may be `from` itself (a loop back to the start), so test it first.
            if w == to && prev[w] == usize::MAX {
                prev[w] = v;
                found = true;
                break;
            }
            if prev[w] == usize::MAX && w != from {
                prev[w] = v;
                queue.push_back(w);
            }
        }
    }
    let mut path = vec![to];
    let mut cur = to;
    while prev[cur] != usize::MAX {
        cur = prev[cur];
        path.push(cur);
        if cur == from {
            break;
        }
    }
    path.reverse();
    path
}

/// The span of the first reference to neuron `n` inside expression `root`.
fn reference_span(c: &Circuit, spans: &SpanTable, root: ExprId, n: NeuronId) -> Option<Span> {
    c.exprs.subtree(root).into_iter().find(|&id| c.exprs.get(id) == Expr::Neuron(n)).map(|id| spans.get(id))
}

/// Reports algebraic loops and returns the dead neurons with equations in dependency order.
/// `deps` is [`dependencies`]`(c)`.
pub(super) fn dead_order(c: &Circuit, deps: &[Vec<NeuronId>], errors: &mut Diags) -> Vec<NeuronId> {
    let n = c.neurons.len();
    let is_dead = |v: NeuronId| c.neurons[v].role == Role::Dead && c.neurons[v].rhs.is_some();
    let comp = components(n, deps, &is_dead);
    let mut size = vec![0usize; n];
    for &k in comp.iter().filter(|&&k| k != usize::MAX) {
        size[k] += 1;
    }
    let mut reported = vec![false; n];
    for v in 0..n {
        let k = comp[v];
        if k == usize::MAX || reported[k] {
            continue;
        }
        if size[k] > 1 || deps[v].contains(&v) {
            reported[k] = true;
            // Walk the loop backwards through dependencies: v is computed from w, ...
            let mut cycle = vec![v];
            let mut in_cycle = std::collections::HashSet::from([v]);
            let mut cur = v;
            loop {
                let next = deps[cur].iter().copied().find(|&w| comp[w] == k && (w == v || !in_cycle.contains(&w)));
                match next {
                    Some(w) if w == v => break,
                    Some(w) => {
                        cycle.push(w);
                        in_cycle.insert(w);
                        cur = w;
                    }
                    // Dead end inside the component: close the loop with the path back to v.
                    None => break,
                }
            }
            // Make sure the last one really reads the first; otherwise use a shortest path.
            if !deps[*cycle.last().unwrap_or(&v)].contains(&v) {
                let p = path_within(deps, &comp, v, v);
                cycle = p.into_iter().rev().collect();
                cycle.pop();
            }
            let spans = cycle.iter().map(|&x| c.neurons[x].eq_span.unwrap_or(c.neurons[x].span)).collect();
            let mut names: Vec<String> = cycle.iter().map(|&x| c.neurons[x].name.clone()).collect();
            names.push(c.neurons[v].name.clone());
            errors.push(CheckError::AlgebraicLoop { cycle: names, spans }.to_diag());
        }
    }
    // Kahn's algorithm over dead neurons: each after the dead neurons it reads.
    let mut pending = vec![0usize; n];
    let mut readers: Vec<Vec<NeuronId>> = vec![Vec::new(); n];
    for v in (0..n).filter(|&v| is_dead(v)) {
        for &d in deps[v].iter().filter(|&&d| is_dead(d) && d != v) {
            pending[v] += 1;
            readers[d].push(v);
        }
    }
    let mut queue: VecDeque<NeuronId> = (0..n).filter(|&v| is_dead(v) && pending[v] == 0).collect();
    let mut order = Vec::new();
    while let Some(v) = queue.pop_front() {
        order.push(v);
        for &r in &readers[v] {
            pending[r] -= 1;
            if pending[r] == 0 {
                queue.push_back(r);
            }
        }
    }
    order
}

/// The factors of the product rooted at `id` (through `*`, `/` and unary minus), and the
/// operator nodes of the chain itself.
fn factors(c: &Circuit, id: ExprId, out: &mut Vec<ExprId>, chain: &mut Vec<ExprId>, stack: &mut Vec<ExprId>) {
    stack.push(id);
    while let Some(e) = stack.pop() {
        match c.exprs.get(e) {
            Expr::Mul(a, b) | Expr::Div(a, b) => {
                chain.push(e);
                stack.push(b);
                stack.push(a);
            }
            Expr::Neg(a) => {
                chain.push(e);
                stack.push(a);
            }
            _ => out.push(e),
        }
    }
}

/// Per node: whether some product in its subtree has two factors (through `*`, `/` and unary
/// minus, as [`factors`] flattens them) that read neurons. Only such a product can be a two-way
/// cable; one linear pass, operands before users.
fn products_of_neurons(c: &Circuit) -> Vec<bool> {
    // Per node, in one byte: for a chain node, how many of its chain's factors read neurons (at
    // most 2 counted), and the answer.
    const RISKY: u8 = 4;
    let free = c.exprs.neuron_free();
    let chain = |e: Expr| matches!(e, Expr::Mul(..) | Expr::Div(..) | Expr::Neg(_));
    let mut node = vec![0u8; c.exprs.len()];
    for id in 0..c.exprs.len() as ExprId {
        let e = c.exprs.get(id);
        let ops = || c.exprs.operands(id).filter(|&o| o < id).map(|o| o as usize);
        let mut b = 0;
        if chain(e) {
            let factor = |o: usize| if chain(c.exprs.get(o as ExprId)) { node[o] & 3 } else { !free[o] as u8 };
            b = ops().map(factor).sum::<u8>().min(2);
        }
        let own = matches!(e, Expr::Mul(..) | Expr::Div(..)) && b >= 2;
        if own || ops().any(|o| node[o] & RISKY != 0) {
            b |= RISKY;
        }
        node[id as usize] = b;
    }
    node.into_iter().map(|b| b & RISKY != 0).collect()
}

/// Reports cables whose coefficient neuron depends on the neuron they modulate.
/// `deps` is [`dependencies`]`(c)`.
pub(super) fn two_way_cables(
    c: &Circuit,
    deps: &[Vec<NeuronId>],
    spans: &SpanTable,
    two_way: &[bool],
    errors: &mut Diags,
) {
    let may_cable = products_of_neurons(c);
    let checked = |v: NeuronId| {
        !two_way.get(v).copied().unwrap_or(true) && c.neurons[v].rhs.is_some_and(|r| may_cable[r as usize])
    };
    // Most circuits have no product of two neuron-reading factors at all (`w * x`): nothing to check.
    if !(0..c.neurons.len()).any(checked) {
        return;
    }
    let n = c.neurons.len();
    let has_eq = |v: NeuronId| c.neurons[v].rhs.is_some();
    let comp = components(n, deps, &has_eq);
    // Within one equation, u depends on v exactly when u and v share a component: u is read by v,
    // so a path v -> ... -> u closes a cycle.
    let depends = |u: NeuronId, v: NeuronId| comp[u] != usize::MAX && comp[u] == comp[v];
    // A factor's first neuron that depends on `v`; a number or a neuron needs no walk (most
    // factors of a large circuit are one of the two: `w * x`).
    let dependent_in = |f: ExprId, v: NeuronId| match c.exprs.get(f) {
        Expr::Const(_) | Expr::Param(_) => None,
        Expr::Neuron(u) => depends(u, v).then_some(u),
        _ => c.exprs.neurons_in(f).into_iter().find(|&u| depends(u, v)),
    };
    // The buffers every product reuses: the check is linear in the circuit, without an
    // allocation per product.
    let mut covered = vec![false; c.exprs.len()];
    let (mut fs, mut chain, mut stack, mut subtree) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for v in 0..two_way.len() {
        let Some(rhs) = c.neurons[v].rhs.filter(|_| checked(v)) else { continue };
        c.exprs.subtree_into(rhs, &mut subtree, &mut stack);
        // Outermost products first (operands have smaller ids, so walk from the top); products
        // nested inside a factor, say in `tanh(m * x)`, are then checked on their own.
        for &id in subtree.iter().rev() {
            if covered[id as usize] || !matches!(c.exprs.get(id), Expr::Mul(..) | Expr::Div(..)) {
                continue;
            }
            fs.clear();
            chain.clear();
            factors(c, id, &mut fs, &mut chain, &mut stack);
            for &e in &chain {
                covered[e as usize] = true;
            }
            let dependent: Vec<(ExprId, NeuronId)> =
                fs.iter().filter_map(|&f| dependent_in(f, v).map(|u| (f, u))).collect();
            if dependent.len() >= 2 {
                // The wire is the factor that reads the target itself (else the first); any
                // other dependent factor is the offending cable.
                let wire = dependent.iter().position(|&(f, _)| c.exprs.neurons_in(f).contains(&v)).unwrap_or(0);
                let (wire_factor, _) = dependent[wire];
                let (cable_factor, u) = dependent[if wire == 0 { 1 } else { 0 }];
                // The path costs a walk of the whole graph: work it out only for the errors shown
                // (see `limits::MAX_ERRORS`); the others say just `target -> cable`.
                let path = if errors.is_full() { vec![v, u] } else { path_within(deps, &comp, v, u) };
                let back_span = if path.len() >= 2 {
                    let prev = path[path.len() - 2];
                    c.neurons[u].rhs.and_then(|r| reference_span(c, spans, r, prev)).unwrap_or(c.neurons[u].span)
                } else {
                    spans.get(wire_factor)
                };
                errors.push(
                    CheckError::TwoWayCable {
                        target: c.neurons[v].name.clone(),
                        cable: c.neurons[u].name.clone(),
                        cable_span: spans.get(cable_factor),
                        back_span,
                        path: path.iter().map(|&x| c.neurons[x].name.clone()).collect(),
                    }
                    .to_diag(),
                );
            }
        }
        // The chains marked are inside this subtree (nodes are shared between equations).
        for &id in &subtree {
            covered[id as usize] = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Func;

    /// `products_of_neurons` of the root of each expression, built over neurons `m` and `x`.
    #[test]
    fn only_products_of_two_neuron_reading_factors_may_be_cables() {
        type Build = fn(&mut crate::ir::Arena, ExprId, ExprId) -> ExprId;
        let cases: [(&str, Build, bool); 9] = [
            ("m * x", |a, m, x| a.push(Expr::Mul(m, x)), true),
            (
                "2 * x",
                |a, _, x| {
                    let k = a.push(Expr::Const(2.0));
                    a.push(Expr::Mul(k, x))
                },
                false,
            ),
            (
                "-(m) * (3 * x)",
                |a, m, x| {
                    let (n, k) = (a.push(Expr::Neg(m)), a.push(Expr::Const(3.0)));
                    let kx = a.push(Expr::Mul(k, x));
                    a.push(Expr::Mul(n, kx))
                },
                true,
            ),
            ("x / m", |a, m, x| a.push(Expr::Div(x, m)), true),
            (
                "tanh(m * x)",
                |a, m, x| {
                    let p = a.push(Expr::Mul(m, x));
                    a.push(Expr::Call(Func::Tanh, [p, 0, 0]))
                },
                true,
            ),
            (
                "tanh(m) * 2",
                |a, m, _| {
                    let (t, k) = (a.push(Expr::Call(Func::Tanh, [m, 0, 0])), a.push(Expr::Const(2.0)));
                    a.push(Expr::Mul(t, k))
                },
                false,
            ),
            (
                "tanh(m) * x",
                |a, m, x| {
                    let t = a.push(Expr::Call(Func::Tanh, [m, 0, 0]));
                    a.push(Expr::Mul(t, x))
                },
                true,
            ),
            ("m + x", |a, m, x| a.push(Expr::Add(m, x)), false),
            (
                "(m + x) * 2 + 3 * m",
                |a, m, x| {
                    let (s, k) = (a.push(Expr::Add(m, x)), a.push(Expr::Const(2.0)));
                    let l = a.push(Expr::Mul(s, k));
                    let r = a.push(Expr::Mul(k, m));
                    a.push(Expr::Add(l, r))
                },
                false,
            ),
        ];
        for (text, build, want) in cases {
            let mut c = Circuit::default();
            let (m, x) = (c.exprs.push(Expr::Neuron(0)), c.exprs.push(Expr::Neuron(1)));
            let root = build(&mut c.exprs, m, x);
            assert_eq!(products_of_neurons(&c)[root as usize], want, "{text}");
        }
    }
}
