//! Each state neuron's *drive* `rhs - V`: what the integrators advance (`eps dV/dt = drive`),
//! derived symbolically so that the neuron's own value cancels exactly rather than in rounding.
//!
//! The paper's integrator is a neuron with self-weight 1, `y := y + x`, so that `eps y' = x`.
//! Formed as `(y + x) - y`, every `x` below the rounding of `y` is lost (`1 + 1e-17 == 1`).
//! [`Circuit::derive_drives`] flattens the top-level sum of each equation (`+`, `-` and unary
//! `-`, any nesting) into signed terms. A *self term* is the neuron itself times a neuron-free
//! weight: a constant or an expression over params, on either side of `*`, as a divisor of `/`,
//! negated, or several such factors. The self terms' weights add up to one coefficient `c`, and
//! the drive is `(c - 1) * V + rest`, the other terms in their order. Constant weights are summed
//! with `-1` by compensated (Neumaier) summation, so `c - 1` is the correctly rounded value of the
//! weights' exact sum minus 1, and when it is 0 the self part is left out: `y := y + x` drives
//! with `x` itself. Param weights stay an expression (`(-1 + p) * V`), evaluated per bind.
//!
//! An equation without a self term keeps [`Drive::Relax`]: the back-ends form `rhs - V` after
//! the rhs, the same operations as before drives existed. A state neuron without an equation
//! holds its value: its drive is the constant 0.
//!
//! The rhs itself is untouched: Euler at `dt = eps` still takes `V = rhs` (an exact unit delay).

use super::{Arena, Circuit, Expr, ExprId, NeuronId};

/// How a state neuron's drive `rhs - V` is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Drive {
    /// No self term to fold: `rhs - V`, the rhs formed first.
    Relax,
    /// This expression, self terms folded (or the constant 0 for a neuron without an equation).
    Folded(ExprId),
}

impl Circuit {
    /// Derives the drive of every state neuron into [`Circuit::drives`] (state order), adding the
    /// folded expressions to the arena. `sema` calls it once per circuit; a circuit whose
    /// equations are edited afterwards must call it again.
    pub fn derive_drives(&mut self) {
        let flags = Flags::of(&self.exprs);
        let states = self.states();
        let mut drives = Vec::with_capacity(states.len());
        let mut scratch = Scratch::default();
        for &s in &states {
            let d = match self.neurons[s].rhs {
                None => Drive::Folded(self.exprs.push(Expr::Const(0.0))),
                Some(r) => fold_self_terms(&mut self.exprs, &flags, r, s, &mut scratch),
            };
            drives.push(d);
        }
        self.drives = drives;
    }

    /// The drive of state `i` (an index into [`Circuit::states`]); [`Drive::Relax`] when the
    /// drives were never derived (a circuit built by hand).
    pub fn drive(&self, i: usize) -> Drive {
        self.drives.get(i).copied().unwrap_or(Drive::Relax)
    }
}

/// Per node: whether it reads no neuron, and whether it reads nothing at all (a constant).
struct Flags {
    free: Vec<bool>,
    constant: Vec<bool>,
}

impl Flags {
    fn of(exprs: &Arena) -> Flags {
        let n = exprs.len();
        let (mut free, mut constant) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for id in 0..n as ExprId {
            let (f, c) = match exprs.get(id) {
                Expr::Neuron(_) => (false, false),
                Expr::Param(_) => (true, false),
                Expr::Const(_) => (true, true),
                // Operands come first (an IR invariant); a malformed one counts as a neuron.
                _ => exprs.operands(id).fold((true, true), |(f, c), op| {
                    let ok = op < id;
                    (f && ok && free[op as usize], c && ok && constant[op as usize])
                }),
            };
            free.push(f);
            constant.push(c);
        }
        Flags { free, constant }
    }
}

/// The buffers [`fold_self_terms`] reuses from neuron to neuron (a large circuit has hundreds
/// of thousands).
#[derive(Default)]
struct Scratch {
    terms: Vec<(ExprId, bool)>,
    stack: Vec<(ExprId, bool)>,
    factors: Vec<(ExprId, bool)>,
    constant_weights: Vec<f64>,
    rest: Vec<(ExprId, bool)>,
}

/// The terms of the top-level sum of `root` into `out`, left to right, each with whether it is
/// subtracted; `stack` is the walk's.
fn terms(exprs: &Arena, root: ExprId, out: &mut Vec<(ExprId, bool)>, stack: &mut Vec<(ExprId, bool)>) {
    out.clear();
    stack.clear();
    stack.push((root, false));
    while let Some((id, neg)) = stack.pop() {
        match exprs.get(id) {
            Expr::Add(a, b) => stack.extend([(b, neg), (a, neg)]),
            Expr::Sub(a, b) => stack.extend([(b, !neg), (a, neg)]),
            Expr::Neg(a) => stack.push((a, !neg)),
            _ => out.push((id, neg)),
        }
    }
}

/// A self term's weight: the factors met from the outside in (`true`: a divisor) into
/// `factors`, and whether the term is negated. `None` when `id` is not neuron `v` times
/// neuron-free factors.
fn self_weight(
    exprs: &Arena,
    flags: &Flags,
    mut id: ExprId,
    v: NeuronId,
    factors: &mut Vec<(ExprId, bool)>,
) -> Option<bool> {
    let free = |e: ExprId| flags.free.get(e as usize).copied().unwrap_or(false);
    factors.clear();
    let mut neg = false;
    loop {
        match exprs.get(id) {
            Expr::Neuron(n) if n == v => return Some(neg),
            Expr::Neg(a) => {
                neg = !neg;
                id = a;
            }
            Expr::Mul(a, b) if free(a) => {
                factors.push((a, false));
                id = b;
            }
            Expr::Mul(a, b) if free(b) => {
                factors.push((b, false));
                id = a;
            }
            Expr::Div(a, b) if free(b) => {
                factors.push((b, true));
                id = a;
            }
            _ => return None,
        }
    }
}

/// Neumaier's compensated sum: the rounding error of each addition is carried on the side.
fn compensated_sum(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut sum, mut carry) = (0.0f64, 0.0f64);
    for v in values {
        let t = sum + v;
        carry += if sum.abs() >= v.abs() { (sum - t) + v } else { (v - t) + sum };
        sum = t;
    }
    sum + carry
}

/// The drive of state neuron `v` with equation `root`.
fn fold_self_terms(exprs: &mut Arena, flags: &Flags, root: ExprId, v: NeuronId, scratch: &mut Scratch) -> Drive {
    let Scratch { terms: all, stack, factors, constant_weights, rest } = scratch;
    constant_weights.clear();
    rest.clear();
    // Weights that read params: (constant factor, the other factors, negated).
    let mut param_weights = Vec::new();
    let mut any_self = false;
    terms(exprs, root, all, stack);
    for &(term, subtracted) in all.iter() {
        let Some(negated) = self_weight(exprs, flags, term, v, factors) else {
            rest.push((term, subtracted));
            continue;
        };
        any_self = true;
        let sign = subtracted != negated;
        // The constant factors fold into one number; the others stay nodes.
        let mut k = 1.0;
        let mut nodes = Vec::new();
        for &(f, divisor) in factors.iter() {
            if flags.constant[f as usize] {
                let c = exprs.eval(f, &[], &[]);
                k = if divisor { k / c } else { k * c };
            } else {
                nodes.push((f, divisor));
            }
        }
        if nodes.is_empty() {
            constant_weights.push(if sign { -k } else { k });
        } else {
            param_weights.push((k, nodes, sign));
        }
    }
    if !any_self {
        return Drive::Relax;
    }
    // c - 1: the constant part first, then every param weight.
    let constant = compensated_sum(constant_weights.drain(..).chain([-1.0]));
    let mut coef = (constant != 0.0).then(|| exprs.push(Expr::Const(constant)));
    for (k, nodes, sign) in param_weights {
        let mut w = None;
        for (f, divisor) in nodes {
            w = Some(match (w, divisor) {
                (None, false) => f,
                (None, true) => {
                    let one = exprs.push(Expr::Const(1.0));
                    exprs.push(Expr::Div(one, f))
                }
                (Some(w), false) => exprs.push(Expr::Mul(w, f)),
                (Some(w), true) => exprs.push(Expr::Div(w, f)),
            });
        }
        let Some(mut w) = w else { continue };
        if k != 1.0 {
            let k = exprs.push(Expr::Const(k));
            w = exprs.push(Expr::Mul(k, w));
        }
        coef = Some(match (coef, sign) {
            (None, false) => w,
            (None, true) => exprs.push(Expr::Neg(w)),
            (Some(c), false) => exprs.push(Expr::Add(c, w)),
            (Some(c), true) => exprs.push(Expr::Sub(c, w)),
        });
    }
    let mut acc = coef.map(|c| {
        let x = exprs.push(Expr::Neuron(v));
        exprs.push(Expr::Mul(c, x))
    });
    for &(term, subtracted) in rest.iter() {
        acc = Some(match (acc, subtracted) {
            (None, false) => term,
            (None, true) => exprs.push(Expr::Neg(term)),
            (Some(a), false) => exprs.push(Expr::Add(a, term)),
            (Some(a), true) => exprs.push(Expr::Sub(a, term)),
        });
    }
    Drive::Folded(acc.unwrap_or_else(|| exprs.push(Expr::Const(0.0))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Neuron, Param, Role};
    use crate::source::Span;

    /// A circuit with state neurons `y` (equation from `build`) and `x` (none), and param
    /// `p = 0.7`; `build` gets the arena and the nodes `y`, `x` and `p`.
    fn circuit(build: impl FnOnce(&mut Arena, [ExprId; 3]) -> ExprId) -> Circuit {
        let mut c = Circuit { name: "c".into(), ..Default::default() };
        let one = c.exprs.push(Expr::Const(1.0));
        let value = c.exprs.push(Expr::Const(0.7));
        c.params.push(Param { name: "p".into(), value, span: Span::default() });
        let leaves = [Expr::Neuron(0), Expr::Neuron(1), Expr::Param(0)].map(|e| c.exprs.push(e));
        let rhs = build(&mut c.exprs, leaves);
        for (name, rhs) in [("y", Some(rhs)), ("x", None)] {
            c.neurons.push(Neuron {
                name: name.into(),
                role: Role::State,
                output: false,
                eps: one,
                init: one,
                rhs,
                span: Span::default(),
                eq_span: None,
            });
        }
        c.derive_drives();
        c
    }

    /// `y`'s drive as source text ("relax" for [`Drive::Relax`]).
    fn drive_text(build: impl FnOnce(&mut Arena, [ExprId; 3]) -> ExprId) -> String {
        let c = circuit(build);
        assert_eq!(c.drives.len(), 2);
        assert_eq!(c.drive(1), c.drives[1]);
        match c.drive(0) {
            Drive::Relax => "relax".into(),
            Drive::Folded(d) => c.expr_to_string(d),
        }
    }

    fn konst(a: &mut Arena, v: f64) -> ExprId {
        a.push(Expr::Const(v))
    }

    #[test]
    fn a_unit_self_weight_vanishes_wherever_it_is() {
        // y + x, x + y, x - -y, -(-y - x), 1 * y + x.
        assert_eq!(drive_text(|a, [y, x, _]| a.push(Expr::Add(y, x))), "x");
        assert_eq!(drive_text(|a, [y, x, _]| a.push(Expr::Add(x, y))), "x");
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let ny = a.push(Expr::Neg(y));
                a.push(Expr::Sub(x, ny))
            }),
            "x"
        );
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let ny = a.push(Expr::Neg(y));
                let s = a.push(Expr::Sub(ny, x));
                a.push(Expr::Neg(s))
            }),
            "x"
        );
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let one = konst(a, 1.0);
                let t = a.push(Expr::Mul(one, y));
                a.push(Expr::Add(t, x))
            }),
            "x"
        );
        // Subtracted rest terms keep their sign, in order: y - x + 2 -> -x + 2.
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let s = a.push(Expr::Sub(y, x));
                let two = konst(a, 2.0);
                a.push(Expr::Add(s, two))
            }),
            "-x + 2.0"
        );
        // y alone holds: the drive is 0.
        assert_eq!(drive_text(|_, [y, _, _]| y), "0.0");
    }

    #[test]
    fn several_self_terms_add_up_exactly() {
        // y - 0.04 * y + x: c - 1 = -0.04 exactly (1 - 0.04 - 1 in f64 is -0.04000000000000004).
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let w = konst(a, 0.04);
                let t = a.push(Expr::Mul(w, y));
                let s = a.push(Expr::Sub(y, t));
                a.push(Expr::Add(s, x))
            }),
            "-0.04 * y + x"
        );
        // x + (y * 2) / 4 + y / 2 - 0.5 * y: weights 0.5 + 0.5 - 0.5, so c - 1 = -0.5.
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let (two, four, half) = (konst(a, 2.0), konst(a, 4.0), konst(a, 0.5));
                let y2 = a.push(Expr::Mul(y, two));
                let t1 = a.push(Expr::Div(y2, four));
                let t2 = a.push(Expr::Div(y, two));
                let t3 = a.push(Expr::Mul(half, y));
                let s = a.push(Expr::Add(x, t1));
                let s = a.push(Expr::Add(s, t2));
                a.push(Expr::Sub(s, t3))
            }),
            "-0.5 * y + x"
        );
        // Self terms that cancel to a self-weight of 0: the drive is -y.
        assert_eq!(
            drive_text(|a, [y, _, _]| {
                let s = a.push(Expr::Sub(y, y));
                a.push(Expr::Sub(s, y))
            }),
            "-2.0 * y"
        );
    }

    #[test]
    fn a_param_weight_stays_an_expression() {
        let c = circuit(|a, [y, x, p]| {
            let t = a.push(Expr::Mul(p, y));
            a.push(Expr::Add(t, x))
        });
        let Drive::Folded(d) = c.drive(0) else { panic!("not folded") };
        assert_eq!(c.expr_to_string(d), "(-1.0 + p) * y + x");
        // p = 1 makes the self part exactly 0 * y.
        for (p, want) in [(1.0, 0.25), (0.7, 0.25 - 0.3 * 2.0)] {
            let v = c.exprs.eval(d, &[2.0, 0.25], &[p]);
            assert!((v - want).abs() < 1e-15, "p = {p}: {v}");
        }
        // -p * y / 2 - y: weight -p/2 - 1.
        assert_eq!(
            drive_text(|a, [y, _, p]| {
                let two = konst(a, 2.0);
                let t = a.push(Expr::Mul(p, y));
                let t = a.push(Expr::Neg(t));
                let t = a.push(Expr::Div(t, two));
                a.push(Expr::Sub(t, y))
            }),
            "(-2.0 - 0.5 * p) * y"
        );
    }

    #[test]
    fn terms_that_are_not_self_terms_relax() {
        // tanh(y), y * x (x is a neuron), 2 * (y + x) (a sum inside a product), x.
        assert_eq!(drive_text(|a, [y, _, _]| a.push(Expr::Call(crate::ir::Func::Tanh, [y, 0, 0]))), "relax");
        assert_eq!(drive_text(|a, [y, x, _]| a.push(Expr::Mul(y, x))), "relax");
        assert_eq!(
            drive_text(|a, [y, x, _]| {
                let two = konst(a, 2.0);
                let s = a.push(Expr::Add(y, x));
                a.push(Expr::Mul(two, s))
            }),
            "relax"
        );
        assert_eq!(drive_text(|_, [_, x, _]| x), "relax");
        // A self term beside a non-linear one in the same neuron still folds.
        assert_eq!(
            drive_text(|a, [y, _, _]| {
                let t = a.push(Expr::Call(crate::ir::Func::Tanh, [y, 0, 0]));
                a.push(Expr::Add(y, t))
            }),
            "tanh(y)"
        );
    }

    #[test]
    fn a_neuron_without_an_equation_has_drive_zero() {
        let c = circuit(|_, [y, _, _]| y);
        let Drive::Folded(d) = c.drive(1) else { panic!("not folded") };
        assert_eq!(c.exprs.get(d), Expr::Const(0.0));
        // Never derived: every drive relaxes.
        let mut raw = c.clone();
        raw.drives.clear();
        assert_eq!(raw.drive(0), Drive::Relax);
    }

    #[test]
    fn the_tiny_increment_survives() {
        // y + 1e-17 at y = 1: the rhs rounds to 1, the drive is the increment itself.
        let c = circuit(|a, [y, _, _]| {
            let tiny = konst(a, 1e-17);
            a.push(Expr::Add(y, tiny))
        });
        let Drive::Folded(d) = c.drive(0) else { panic!("not folded") };
        let rhs = c.neurons[0].rhs.unwrap();
        assert_eq!(c.exprs.eval(rhs, &[1.0, 0.0], &[0.7]) - 1.0, 0.0);
        assert_eq!(c.exprs.eval(d, &[1.0, 0.0], &[0.7]), 1e-17);
    }

    #[test]
    fn compensated_sum_rounds_once() {
        assert_eq!(compensated_sum([1.0, -0.04, -1.0]), -0.04);
        assert_eq!(compensated_sum([0.1, 0.2, -0.3]), 2.7755575615628914e-17);
        assert_eq!(compensated_sum([1e100, 1.0, -1e100]), 1.0);
        assert_eq!(compensated_sum([]), 0.0);
    }
}
