//! The linear part of an equation, for the CSR shape.
//!
//! The interpreter evaluates `a + b - c + ...` as written: left to right down the left spine of
//! `+` and `-`. The longest run of leading terms of the form `w * x` (a neuron `x` times a
//! neuron-free weight `w`: a constant or an expression over params, on either side, possibly
//! negated; or a bare `x`, weight 1) is their sum in that order, which a CSR row reproduces bit
//! for bit when it accumulates `acc = -0.0; acc += w_j * x_j` in the same order:
//!
//! - `-0.0 + v == v` for every `v` (signed zeros and NaN included), so the start value is exact;
//! - IEEE multiplication commutes and rounds symmetrically, so `x * w == w * x`,
//!   `-(w * x) == (-w) * x`, `w * (-x) == (-w) * x` and `1 * x == x`;
//! - `a - b == a + (-b)`, so a subtracted term is an added term of negated weight.
//!
//! The weights are evaluated by [`crate::ir::Arena::eval`], as the interpreter would, when the
//! circuit is bound. Whatever follows the run (from the first non-linear term on) stays an
//! expression, computed by straight-line code starting from the row's sum (only NaN payloads
//! could differ, and every NaN is a NaN).

use crate::ir::{Arena, Expr, ExprId, NeuronId};

/// Where a CSR weight comes from: `±1`, or `±` a neuron-free expression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Weight {
    /// Negate the value.
    pub negate: bool,
    /// The expression; `None` is 1.
    pub coef: Option<ExprId>,
}

/// One term `weight * neuron` of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Term {
    /// The neuron read.
    pub neuron: NeuronId,
    /// Its weight.
    pub weight: Weight,
}

/// What is left of an equation after its linear prefix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Remainder {
    /// The whole equation.
    pub root: ExprId,
    /// The spine node whose value is the prefix's sum, when the prefix is not empty.
    pub prefix: Option<ExprId>,
}

/// An equation cut into its linear prefix and the rest.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Split {
    /// The prefix's terms, in evaluation order.
    pub terms: Vec<Term>,
    /// `None` when the prefix is the whole equation.
    pub remainder: Option<Remainder>,
}

impl Split {
    /// The equation of a state neuron without one: it holds its value (`rhs = x`).
    pub(crate) fn neuron(n: NeuronId) -> Split {
        Split { terms: vec![Term { neuron: n, weight: Weight { negate: false, coef: None } }], remainder: None }
    }
}

/// `x` or `-x` (any number of negations): the neuron and whether the sign flips.
fn unit(exprs: &Arena, mut id: ExprId) -> Option<(NeuronId, bool)> {
    let mut negate = false;
    loop {
        match exprs.get(id) {
            Expr::Neuron(n) => return Some((n, negate)),
            Expr::Neg(a) => {
                negate = !negate;
                id = a;
            }
            _ => return None,
        }
    }
}

/// `id` as `±w * x`, if it has that form.
fn term(exprs: &Arena, free: &[bool], mut id: ExprId) -> Option<Term> {
    let mut negate = false;
    loop {
        match exprs.get(id) {
            Expr::Neuron(n) => return Some(Term { neuron: n, weight: Weight { negate, coef: None } }),
            Expr::Neg(a) => {
                negate = !negate;
                id = a;
            }
            Expr::Mul(a, b) => {
                let (coef, x) = if free[a as usize] {
                    (a, b)
                } else if free[b as usize] {
                    (b, a)
                } else {
                    return None;
                };
                let (n, flip) = unit(exprs, x)?;
                return Some(Term { neuron: n, weight: Weight { negate: negate != flip, coef: Some(coef) } });
            }
            _ => return None,
        }
    }
}

/// Cuts the equation `root` into its linear prefix and the rest.
pub(crate) fn split(exprs: &Arena, free: &[bool], root: ExprId) -> Split {
    // The left spine: (term, subtracted, spine node it completes), last term first.
    let mut rights = Vec::new();
    let mut node = root;
    loop {
        let (a, b, subtracted) = match exprs.get(node) {
            Expr::Add(a, b) => (a, b, false),
            Expr::Sub(a, b) => (a, b, true),
            _ => break,
        };
        rights.push((b, subtracted, node));
        node = a;
    }
    let mut terms = Vec::new();
    let Some(first) = term(exprs, free, node) else {
        return Split { terms, remainder: Some(Remainder { root, prefix: None }) };
    };
    terms.push(first);
    let mut prefix = node;
    for &(b, subtracted, spine) in rights.iter().rev() {
        match term(exprs, free, b) {
            Some(mut t) => {
                t.weight.negate ^= subtracted;
                terms.push(t);
                prefix = spine;
            }
            None => return Split { terms, remainder: Some(Remainder { root, prefix: Some(prefix) }) },
        }
    }
    Split { terms, remainder: None }
}
