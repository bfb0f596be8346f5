//! Graphviz DOT in the notation of seed 003, Fig. 11: neurons (with delay and initial value),
//! wires (a neuron feeding another, labelled with the weight) and cables (a neuron modulating a
//! wire, drawn dashed onto a small junction on that wire).

use super::{Circuit, Expr, ExprId, NeuronId, Role};
use std::fmt::Write;

/// One term of a right-hand side: a coefficient, the wire's source and the cables on it.
struct Term {
    weight: String,
    wire: Option<NeuronId>,
    cables: Vec<NeuronId>,
}

/// Splits `rhs` into its top-level sum of terms.
fn terms(c: &Circuit, rhs: ExprId, target: NeuronId) -> Vec<Term> {
    let mut out = Vec::new();
    let mut stack = vec![(rhs, false)];
    while let Some((e, negated)) = stack.pop() {
        match c.exprs.get(e) {
            Expr::Add(a, b) => {
                stack.push((b, negated));
                stack.push((a, negated));
            }
            Expr::Sub(a, b) => {
                stack.push((b, !negated));
                stack.push((a, negated));
            }
            _ => out.push(term(c, e, negated, target)),
        }
    }
    out
}

fn term(c: &Circuit, e: ExprId, negated: bool, target: NeuronId) -> Term {
    // Flatten the product; a factor that is a bare neuron can carry the wire, any other factor
    // that reads neurons (`1.0 + 0.5 * m`) is a cable on it.
    let mut bare = Vec::new();
    let mut complex = Vec::new();
    let mut stack = vec![e];
    while let Some(x) = stack.pop() {
        match c.exprs.get(x) {
            Expr::Mul(a, b) => {
                stack.push(b);
                stack.push(a);
            }
            Expr::Neg(a) => stack.push(a),
            Expr::Neuron(n) => bare.push(n),
            Expr::Const(_) | Expr::Param(_) => {}
            _ => complex.push(x),
        }
    }
    let weight = format!("{}{}", if negated { "-" } else { "" }, c.expr_to_string(e));
    // The wire is the target itself when it feeds back, else the first bare neuron.
    let wire_pos = bare.iter().position(|&n| n == target).unwrap_or(0);
    let wire = bare.get(wire_pos).copied();
    let mut cables: Vec<NeuronId> = bare.iter().enumerate().filter(|(i, _)| *i != wire_pos).map(|(_, &n)| n).collect();
    for x in complex {
        cables.extend(c.exprs.neurons_in(x));
    }
    match wire {
        Some(w) => Term { weight, wire: Some(w), cables },
        // No bare neuron (`tanh(x)`, `(a + b) * 2`): a wire from the first neuron read.
        None => {
            let mut cables = cables.into_iter();
            Term { weight, wire: cables.next(), cables: cables.collect() }
        }
    }
}

/// A DOT string literal; labels use DOT's own `\n` escape for line breaks, so only quotes are escaped.
fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\\\""))
}

/// The circuit as a DOT digraph.
pub fn to_dot(c: &Circuit) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "digraph {} {{", quote(&c.name));
    let _ =
        writeln!(s, "  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=10];");
    // Show delays and initial values as the numbers the defaults give (`(0.1) = 0.0`, as in the
    // paper's figures); fall back to their expressions if the defaults cannot be bound.
    let bound = c.bind(&[]).ok();
    for (i, n) in c.neurons.iter().enumerate() {
        let (eps, init) = match &bound {
            Some(b) => (super::format_number(b.eps[i]), super::format_number(b.init[i])),
            None => (c.expr_to_string(n.eps), c.expr_to_string(n.init)),
        };
        let (shape, label) = match n.role {
            Role::Input => ("invhouse", format!("{}\\nsensor", n.name)),
            Role::Dead => ("circle", format!("{}\\n(0)", n.name)),
            Role::State => ("circle", format!("{}\\n({eps}) = {init}", n.name)),
        };
        let shape = if n.output { "house" } else { shape };
        let style = if n.role == Role::Dead { ", style=dashed" } else { "" };
        let _ = writeln!(s, "  n{i} [shape={shape}, label={}{style}];", quote(&label));
    }
    let mut junction = 0;
    for (v, n) in c.neurons.iter().enumerate() {
        let Some(rhs) = n.rhs else { continue };
        for t in terms(c, rhs, v) {
            match (t.wire, t.cables.is_empty()) {
                (None, _) => {
                    let _ = writeln!(s, "  b{v}_{junction} [shape=plaintext, label={}];", quote(&t.weight));
                    let _ = writeln!(s, "  b{v}_{junction} -> n{v} [style=dotted];");
                    junction += 1;
                }
                (Some(w), true) => {
                    let _ = writeln!(s, "  n{w} -> n{v} [label={}];", quote(&t.weight));
                }
                (Some(w), false) => {
                    let j = format!("j{junction}");
                    junction += 1;
                    let _ = writeln!(s, "  {j} [shape=point, width=0.08];");
                    let _ = writeln!(s, "  n{w} -> {j} [arrowhead=none, label={}];", quote(&t.weight));
                    let _ = writeln!(s, "  {j} -> n{v};");
                    for cab in t.cables {
                        let _ = writeln!(s, "  n{cab} -> {j} [style=dashed, color=blue, arrowhead=odot];");
                    }
                }
            }
        }
    }
    s.push_str("}\n");
    s
}
