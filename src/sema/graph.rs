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
fn dependencies(c: &Circuit) -> Vec<Vec<NeuronId>> {
    c.neurons.iter().map(|n| n.rhs.map(|r| c.exprs.neurons_in(r)).unwrap_or_default()).collect()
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
pub(super) fn dead_order(c: &Circuit, errors: &mut Diags) -> Vec<NeuronId> {
    let deps = dependencies(c);
    let n = c.neurons.len();
    let is_dead = |v: NeuronId| c.neurons[v].role == Role::Dead && c.neurons[v].rhs.is_some();
    let comp = components(n, &deps, &is_dead);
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
                let p = path_within(&deps, &comp, v, v);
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
fn factors(c: &Circuit, id: ExprId, out: &mut Vec<ExprId>, chain: &mut Vec<ExprId>) {
    let mut stack = vec![id];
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

/// Reports cables whose coefficient neuron depends on the neuron they modulate.
pub(super) fn two_way_cables(c: &Circuit, spans: &SpanTable, two_way: &[bool], errors: &mut Diags) {
    let deps = dependencies(c);
    let n = c.neurons.len();
    let has_eq = |v: NeuronId| c.neurons[v].rhs.is_some();
    let comp = components(n, &deps, &has_eq);
    // Within one equation, u depends on v exactly when u and v share a component: u is read by v,
    // so a path v -> ... -> u closes a cycle.
    let depends = |u: NeuronId, v: NeuronId| comp[u] != usize::MAX && comp[u] == comp[v];
    for (v, &allowed) in two_way.iter().enumerate() {
        let Some(rhs) = c.neurons[v].rhs else { continue };
        if allowed {
            continue;
        }
        let subtree = c.exprs.subtree(rhs);
        let mut covered = std::collections::HashSet::new();
        // Outermost products first (operands have smaller ids, so walk from the top); products
        // nested inside a factor, say in `tanh(m * x)`, are then checked on their own.
        for &id in subtree.iter().rev() {
            if covered.contains(&id) || !matches!(c.exprs.get(id), Expr::Mul(..) | Expr::Div(..)) {
                continue;
            }
            let (mut fs, mut chain) = (Vec::new(), Vec::new());
            factors(c, id, &mut fs, &mut chain);
            covered.extend(chain);
            let dependent: Vec<(ExprId, NeuronId)> = fs
                .iter()
                .filter_map(|&f| c.exprs.neurons_in(f).into_iter().find(|&u| depends(u, v)).map(|u| (f, u)))
                .collect();
            if dependent.len() >= 2 {
                // The wire is the factor that reads the target itself (else the first); any
                // other dependent factor is the offending cable.
                let wire = dependent.iter().position(|&(f, _)| c.exprs.neurons_in(f).contains(&v)).unwrap_or(0);
                let (wire_factor, _) = dependent[wire];
                let (cable_factor, u) = dependent[if wire == 0 { 1 } else { 0 }];
                // The path costs a walk of the whole graph: work it out only for the errors shown
                // (see `limits::MAX_ERRORS`); the others say just `target -> cable`.
                let path = if errors.is_full() { vec![v, u] } else { path_within(&deps, &comp, v, u) };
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
    }
}
