//! Symbolic differentiation in the expression arena.
//!
//! [`Arena::partials`] differentiates one expression with respect to every neuron it reads, in
//! reverse mode: the adjoint of each node (d root / d node) is built as a new expression, from
//! the root down to the leaves, and a neuron's partial is the sum of the adjoints of the nodes
//! that read it. The new nodes reuse the original ones (`d(a*b)/da` is the node `b` itself,
//! `tanh' = 1 - tanh^2` reuses the `tanh` node), so a partial costs a few nodes per operation of
//! the expression, never a copy of it. [`Arena::adjoints`] is the general form: the sweep starts
//! from any seed expression (the adjoint of the root, for a vector–Jacobian product) and can also
//! differentiate with respect to params. [`Arena::tangent`] is forward mode (a Jacobian–vector
//! product): the derivative of a node from the derivatives of its leaves, with the same local
//! rules.
//!
//! Trivial simplifications only: a zero contribution is dropped (`0 + x`, `0 * x`), `1 * x` and
//! `x / 1` are `x`, `--x` is `x`, and operations on two constants are folded. These are new
//! nodes; the circuit's own expressions are never rewritten.
//!
//! Derivatives of the piecewise builtins follow the branch [`Func::apply`] selects (with ties
//! going to the first operand): `abs' = sign` (0 at 0), `step' = 0`, `min`/`max`/`clamp` pass the
//! adjoint to the argument they return. Selection is written with `step`, the language's only
//! comparison, so the partials are ordinary IR expressions that every back-end can evaluate.

use super::{Arena, Circuit, Expr, ExprId, Func, NeuronId, ParamId};
use std::collections::HashMap;

/// Where a reverse sweep ([`Arena::adjoints`]) starts: the adjoint of the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seed {
    /// 1: the sweep gives plain partial derivatives.
    One,
    /// The value of this node: the sweep gives a vector–Jacobian product.
    Node(ExprId),
}

/// The adjoints of an expression's leaves: `d root / d leaf` times the seed, as new nodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Adjoints {
    /// One entry per neuron read (whose adjoint is not the constant 0), sorted by neuron.
    pub neurons: Vec<(NeuronId, ExprId)>,
    /// One entry per param asked for and read, sorted by param.
    pub params: Vec<(ParamId, ExprId)>,
}

impl Arena {
    /// The partial derivatives of `root` with respect to each neuron it reads, sorted by neuron,
    /// as new expressions in this arena. Neurons whose partial simplifies to the constant 0 (for
    /// instance one read only under `step`) are left out.
    pub fn partials(&mut self, root: ExprId) -> Vec<(NeuronId, ExprId)> {
        self.adjoints(root, Seed::One, &|_| false).neurons
    }

    /// Reverse mode from `root` with adjoint `seed`: for every neuron, and every param for which
    /// `params` is true, that `root` reads, `seed * d root / d leaf` as a new expression (the
    /// partials themselves with [`Seed::One`]). Leaves whose adjoint simplifies to the constant 0
    /// are left out.
    pub fn adjoints(&mut self, root: ExprId, seed: Seed, params: &dyn Fn(ParamId) -> bool) -> Adjoints {
        let nodes = self.subtree(root);
        let pos = |id: ExprId| nodes.binary_search(&id).expect("operand outside the subtree");
        // Whether a node depends on a leaf asked for: only those receive adjoints.
        let mut live = vec![false; nodes.len()];
        for (p, &id) in nodes.iter().enumerate() {
            live[p] = match self.get(id) {
                Expr::Neuron(_) => true,
                Expr::Param(q) => params(q),
                _ => self.operands(id).any(|o| live[pos(o)]),
            };
        }
        let mut adjoint: Vec<Option<ExprId>> = vec![None; nodes.len()];
        let mut out: Vec<(NeuronId, ExprId)> = Vec::new();
        let mut out_params: Vec<(ParamId, ExprId)> = Vec::new();
        // Where each leaf's adjoint is in `out` / `out_params`.
        let mut slot: HashMap<NeuronId, usize> = HashMap::new();
        let mut param_slot: HashMap<ParamId, usize> = HashMap::new();
        if !live[nodes.len() - 1] {
            return Adjoints::default();
        }
        adjoint[nodes.len() - 1] = Some(match seed {
            Seed::One => self.konst(1.0),
            Seed::Node(s) => s,
        });
        // Users have larger ids than their operands: walking down, each adjoint is complete
        // before it is read.
        for p in (0..nodes.len()).rev() {
            let Some(a) = adjoint[p] else { continue };
            let id = nodes[p];
            let is_live = |o: ExprId| live[pos(o)];
            // Contributions (operand, d root / d operand along this node), built only for live
            // operands.
            let mut contrib: [(ExprId, ExprId); 3] = [(0, 0); 3];
            let mut nc = 0;
            let mut push = |o: ExprId, d: ExprId| {
                contrib[nc] = (o, d);
                nc += 1;
            };
            match self.get(id) {
                Expr::Const(_) => {}
                Expr::Param(q) => match param_slot.get(&q) {
                    Some(&k) => out_params[k].1 = self.add(out_params[k].1, a),
                    None => {
                        param_slot.insert(q, out_params.len());
                        out_params.push((q, a));
                    }
                },
                Expr::Neuron(n) => match slot.get(&n) {
                    Some(&k) => out[k].1 = self.add(out[k].1, a),
                    None => {
                        slot.insert(n, out.len());
                        out.push((n, a));
                    }
                },
                Expr::Neg(x) => {
                    let d = self.neg(a);
                    push(x, d);
                }
                Expr::Add(x, y) => {
                    if is_live(x) {
                        push(x, a);
                    }
                    if is_live(y) {
                        push(y, a);
                    }
                }
                Expr::Sub(x, y) => {
                    if is_live(x) {
                        push(x, a);
                    }
                    if is_live(y) {
                        let d = self.neg(a);
                        push(y, d);
                    }
                }
                Expr::Mul(x, y) => {
                    if is_live(x) {
                        let d = self.mul(a, y);
                        push(x, d);
                    }
                    if is_live(y) {
                        let d = self.mul(a, x);
                        push(y, d);
                    }
                }
                Expr::Div(x, y) => {
                    if is_live(x) {
                        let d = self.div(a, y);
                        push(x, d);
                    }
                    if is_live(y) {
                        // d(x/y)/dy = -(x/y)/y, reusing the quotient node.
                        let q = self.div(id, y);
                        let m = self.mul(a, q);
                        let d = self.neg(m);
                        push(y, d);
                    }
                }
                Expr::Call(f, [x, y, z]) => match f {
                    Func::Tanh => {
                        let sq = self.mul(id, id);
                        let one = self.konst(1.0);
                        let local = self.sub(one, sq);
                        let d = self.mul(a, local);
                        push(x, d);
                    }
                    Func::Sigmoid => {
                        let one = self.konst(1.0);
                        let rest = self.sub(one, id);
                        let local = self.mul(id, rest);
                        let d = self.mul(a, local);
                        push(x, d);
                    }
                    Func::Abs => {
                        // sign(x) = step(x) - step(-x): 1, -1, or 0 at 0.
                        let pos_part = self.call1(Func::Step, x);
                        let nx = self.neg(x);
                        let neg_part = self.call1(Func::Step, nx);
                        let local = self.sub(pos_part, neg_part);
                        let d = self.mul(a, local);
                        push(x, d);
                    }
                    Func::Exp => {
                        let d = self.mul(a, id);
                        push(x, d);
                    }
                    Func::Sin => {
                        let local = self.call1(Func::Cos, x);
                        let d = self.mul(a, local);
                        push(x, d);
                    }
                    Func::Cos => {
                        let s = self.call1(Func::Sin, x);
                        let m = self.mul(a, s);
                        let d = self.neg(m);
                        push(x, d);
                    }
                    Func::Step => {}
                    // min(x, y) is x when x <= y; max(x, y) is x when x >= y.
                    Func::Min | Func::Max => {
                        let diff = if f == Func::Min { self.sub(y, x) } else { self.sub(x, y) };
                        let first = self.call1(Func::Step, diff);
                        if is_live(x) {
                            let d = self.mul(a, first);
                            push(x, d);
                        }
                        if is_live(y) {
                            let one = self.konst(1.0);
                            let second = self.sub(one, first);
                            let d = self.mul(a, second);
                            push(y, d);
                        }
                    }
                    // clamp(x, lo, hi) = min(max(x, lo), hi).
                    Func::Clamp => {
                        let m = self.push(Expr::Call(Func::Max, [x, y, 0]));
                        let below_hi = self.sub(z, m);
                        let takes_m = self.call1(Func::Step, below_hi);
                        let above_lo = self.sub(x, y);
                        let takes_x = self.call1(Func::Step, above_lo);
                        let one = self.konst(1.0);
                        if is_live(x) {
                            let local = self.mul(takes_m, takes_x);
                            let d = self.mul(a, local);
                            push(x, d);
                        }
                        if is_live(y) {
                            let not_x = self.sub(one, takes_x);
                            let local = self.mul(takes_m, not_x);
                            let d = self.mul(a, local);
                            push(y, d);
                        }
                        if is_live(z) {
                            let local = self.sub(one, takes_m);
                            let d = self.mul(a, local);
                            push(z, d);
                        }
                    }
                },
            }
            for &(o, d) in &contrib[..nc] {
                if self.konst_value(d) == Some(0.0) {
                    continue;
                }
                let q = pos(o);
                adjoint[q] = Some(match adjoint[q] {
                    Some(prev) => self.add(prev, d),
                    None => d,
                });
            }
        }
        out.retain(|&(_, d)| self.konst_value(d) != Some(0.0));
        out.sort_unstable_by_key(|&(n, _)| n);
        out_params.retain(|&(_, d)| self.konst_value(d) != Some(0.0));
        out_params.sort_unstable_by_key(|&(q, _)| q);
        Adjoints { neurons: out, params: out_params }
    }

    /// Forward mode: the derivative of `root` along one direction, given the derivatives of its
    /// leaves, as a new expression (`None` when it is 0). `leaf(node)` gives the derivative of a
    /// `Neuron` or `Param` leaf as an existing node (`None` for 0). `memo` holds the derivatives
    /// of the nodes already done; keep it across the roots of one direction to share their work.
    /// The local rules are those of [`Arena::adjoints`], piecewise builtins included.
    pub fn tangent(
        &mut self,
        root: ExprId,
        leaf: &mut dyn FnMut(Expr) -> Option<ExprId>,
        memo: &mut HashMap<ExprId, Option<ExprId>>,
    ) -> Option<ExprId> {
        // The nodes below `root` not done yet, operands before users.
        let mut todo = Vec::new();
        let mut stack = vec![root];
        let mut seen = std::collections::HashSet::new();
        while let Some(id) = stack.pop() {
            if memo.contains_key(&id) || !seen.insert(id) {
                continue;
            }
            todo.push(id);
            stack.extend(self.operands(id));
        }
        todo.sort_unstable();
        for id in todo {
            let t = match self.get(id) {
                Expr::Const(_) => None,
                e @ (Expr::Param(_) | Expr::Neuron(_)) => leaf(e),
                Expr::Neg(x) => memo[&x].map(|dx| self.neg(dx)),
                Expr::Add(x, y) => self.opt_sum(memo[&x], memo[&y]),
                Expr::Sub(x, y) => match (memo[&x], memo[&y]) {
                    (dx, None) => dx,
                    (None, Some(dy)) => Some(self.neg(dy)),
                    (Some(dx), Some(dy)) => Some(self.sub(dx, dy)),
                },
                Expr::Mul(x, y) => {
                    let a = memo[&x].map(|dx| self.mul(dx, y));
                    let b = memo[&y].map(|dy| self.mul(dy, x));
                    self.opt_sum(a, b)
                }
                Expr::Div(x, y) => {
                    let a = memo[&x].map(|dx| self.div(dx, y));
                    // d(x/y)/dy = -(x/y)/y, reusing the quotient node.
                    let b = memo[&y].map(|dy| {
                        let q = self.div(id, y);
                        self.mul(dy, q)
                    });
                    match (a, b) {
                        (a, None) => a,
                        (None, Some(b)) => Some(self.neg(b)),
                        (Some(a), Some(b)) => Some(self.sub(a, b)),
                    }
                }
                Expr::Call(f, [x, y, z]) => {
                    let (dx, dy, dz) = (
                        memo.get(&x).copied().flatten(),
                        memo.get(&y).copied().flatten(),
                        memo.get(&z).copied().flatten(),
                    );
                    self.tangent_call(id, f, [x, y, z], [dx, dy, dz])
                }
            };
            let t = t.filter(|&e| self.konst_value(e) != Some(0.0));
            memo.insert(id, t);
        }
        memo[&root]
    }

    /// The derivative of the call node `id = f(x, y, z)` from its arguments' derivatives.
    fn tangent_call(
        &mut self,
        id: ExprId,
        f: Func,
        [x, y, z]: [ExprId; 3],
        [dx, dy, dz]: [Option<ExprId>; 3],
    ) -> Option<ExprId> {
        let scaled = |s: &mut Self, d: Option<ExprId>, local: &mut dyn FnMut(&mut Self) -> ExprId| {
            d.map(|d| {
                let l = local(s);
                s.mul(d, l)
            })
        };
        match f {
            Func::Tanh => scaled(self, dx, &mut |s| {
                let sq = s.mul(id, id);
                let one = s.konst(1.0);
                s.sub(one, sq)
            }),
            Func::Sigmoid => scaled(self, dx, &mut |s| {
                let one = s.konst(1.0);
                let rest = s.sub(one, id);
                s.mul(id, rest)
            }),
            Func::Abs => scaled(self, dx, &mut |s| {
                let pos_part = s.call1(Func::Step, x);
                let nx = s.neg(x);
                let neg_part = s.call1(Func::Step, nx);
                s.sub(pos_part, neg_part)
            }),
            Func::Exp => scaled(self, dx, &mut |_| id),
            Func::Sin => scaled(self, dx, &mut |s| s.call1(Func::Cos, x)),
            Func::Cos => scaled(self, dx, &mut |s| s.call1(Func::Sin, x)).map(|m| self.neg(m)),
            Func::Step => None,
            Func::Min | Func::Max => {
                if dx.is_none() && dy.is_none() {
                    return None;
                }
                let diff = if f == Func::Min { self.sub(y, x) } else { self.sub(x, y) };
                let first = self.call1(Func::Step, diff);
                let a = dx.map(|d| self.mul(d, first));
                let b = dy.map(|d| {
                    let one = self.konst(1.0);
                    let second = self.sub(one, first);
                    self.mul(d, second)
                });
                self.opt_sum(a, b)
            }
            Func::Clamp => {
                if dx.is_none() && dy.is_none() && dz.is_none() {
                    return None;
                }
                let m = self.push(Expr::Call(Func::Max, [x, y, 0]));
                let below_hi = self.sub(z, m);
                let takes_m = self.call1(Func::Step, below_hi);
                let above_lo = self.sub(x, y);
                let takes_x = self.call1(Func::Step, above_lo);
                let one = self.konst(1.0);
                let a = dx.map(|d| {
                    let local = self.mul(takes_m, takes_x);
                    self.mul(d, local)
                });
                let b = dy.map(|d| {
                    let not_x = self.sub(one, takes_x);
                    let local = self.mul(takes_m, not_x);
                    self.mul(d, local)
                });
                let c = dz.map(|d| {
                    let local = self.sub(one, takes_m);
                    self.mul(d, local)
                });
                let ab = self.opt_sum(a, b);
                self.opt_sum(ab, c)
            }
        }
    }

    /// `a + b` where `None` is 0.
    fn opt_sum(&mut self, a: Option<ExprId>, b: Option<ExprId>) -> Option<ExprId> {
        match (a, b) {
            (a, None) => a,
            (None, b) => b,
            (Some(a), Some(b)) => Some(self.add(a, b)),
        }
    }

    pub(crate) fn konst(&mut self, v: f64) -> ExprId {
        self.push(Expr::Const(v))
    }

    pub(crate) fn konst_value(&self, id: ExprId) -> Option<f64> {
        match self.get(id) {
            Expr::Const(c) => Some(c),
            _ => None,
        }
    }

    pub(crate) fn call1(&mut self, f: Func, x: ExprId) -> ExprId {
        match self.konst_value(x) {
            Some(c) => self.konst(f.apply([c, 0.0, 0.0])),
            None => self.push(Expr::Call(f, [x, 0, 0])),
        }
    }

    pub(crate) fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.konst_value(a), self.konst_value(b)) {
            (Some(0.0), _) => b,
            (_, Some(0.0)) => a,
            (Some(x), Some(y)) => self.konst(x + y),
            _ => self.push(Expr::Add(a, b)),
        }
    }

    pub(crate) fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.konst_value(a), self.konst_value(b)) {
            (_, Some(0.0)) => a,
            (Some(0.0), _) => self.neg(b),
            (Some(x), Some(y)) => self.konst(x - y),
            _ => self.push(Expr::Sub(a, b)),
        }
    }

    pub(crate) fn neg(&mut self, a: ExprId) -> ExprId {
        match self.get(a) {
            Expr::Const(c) => self.konst(-c),
            Expr::Neg(inner) => inner,
            _ => self.push(Expr::Neg(a)),
        }
    }

    pub(crate) fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        // Float patterns compare with ==, so -0.0 counts as 0.
        match (self.konst_value(a), self.konst_value(b)) {
            (Some(0.0), _) | (_, Some(0.0)) => self.konst(0.0),
            (Some(1.0), _) => b,
            (_, Some(1.0)) => a,
            (Some(x), Some(y)) => self.konst(x * y),
            (Some(-1.0), _) => self.neg(b),
            (_, Some(-1.0)) => self.neg(a),
            _ => self.push(Expr::Mul(a, b)),
        }
    }

    pub(crate) fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        match (self.konst_value(a), self.konst_value(b)) {
            (Some(0.0), _) => self.konst(0.0),
            (_, Some(1.0)) => a,
            (Some(x), Some(y)) => self.konst(x / y),
            _ => self.push(Expr::Div(a, b)),
        }
    }
}

impl Circuit {
    /// The local partial derivatives of the expression `rhs` (usually a neuron's right-hand
    /// side) with respect to each neuron it reads, added to the circuit's arena (see
    /// [`Arena::partials`]). Dead neurons count as neurons here: chaining through them is the
    /// caller's job (see `exec::SparseJacobian`).
    pub fn partials(&mut self, rhs: ExprId) -> Vec<(NeuronId, ExprId)> {
        self.exprs.partials(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small xorshift generator: deterministic, no dependency.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// Builds expressions over neurons 0..3 and param 0 from a tiny builder language.
    struct B(Arena);

    impl B {
        fn n(&mut self, i: usize) -> ExprId {
            self.0.push(Expr::Neuron(i))
        }
        fn c(&mut self, v: f64) -> ExprId {
            self.0.push(Expr::Const(v))
        }
        fn p(&mut self) -> ExprId {
            self.0.push(Expr::Param(0))
        }
        fn op(&mut self, e: Expr) -> ExprId {
            self.0.push(e)
        }
        fn f(&mut self, f: Func, args: &[ExprId]) -> ExprId {
            let mut a = [0; 3];
            a[..args.len()].copy_from_slice(args);
            self.0.push(Expr::Call(f, a))
        }
    }

    /// One expression per builtin and operator, each mixing several neurons.
    fn cases() -> (Arena, Vec<ExprId>) {
        let mut b = B(Arena::default());
        let mut roots = Vec::new();
        let (x, y, z) = (b.n(0), b.n(1), b.n(2));
        let p = b.p();
        let two = b.c(2.0);
        // 2*x*y - z/x + p*y
        let xy = b.op(Expr::Mul(x, y));
        let t1 = b.op(Expr::Mul(two, xy));
        let t2 = b.op(Expr::Div(z, x));
        let t3 = b.op(Expr::Mul(p, y));
        let s = b.op(Expr::Sub(t1, t2));
        roots.push(b.op(Expr::Add(s, t3)));
        // -(x / (y*y + 1))
        let yy = b.op(Expr::Mul(y, y));
        let one = b.c(1.0);
        let den = b.op(Expr::Add(yy, one));
        let q = b.op(Expr::Div(x, den));
        roots.push(b.op(Expr::Neg(q)));
        for f in [Func::Tanh, Func::Sigmoid, Func::Abs, Func::Exp, Func::Sin, Func::Cos, Func::Step] {
            // f(x*y + z) * x: exercises the chain rule and a neuron read twice.
            let xy = b.op(Expr::Mul(x, y));
            let arg = b.op(Expr::Add(xy, z));
            let fx = b.f(f, &[arg]);
            roots.push(b.op(Expr::Mul(fx, x)));
        }
        for f in [Func::Min, Func::Max] {
            let xx = b.op(Expr::Mul(x, x));
            let yz = b.op(Expr::Sub(y, z));
            roots.push(b.f(f, &[xx, yz]));
            // One constant argument.
            let half = b.c(0.5);
            roots.push(b.f(f, &[half, y]));
        }
        // clamp(x + y, z - 1, p) and clamp(tanh(x), -0.5, 0.5)
        let xy = b.op(Expr::Add(x, y));
        let lo = b.op(Expr::Sub(z, one));
        roots.push(b.f(Func::Clamp, &[xy, lo, p]));
        let tx = b.f(Func::Tanh, &[x]);
        let mhalf = b.c(-0.5);
        let half = b.c(0.5);
        roots.push(b.f(Func::Clamp, &[tx, mhalf, half]));
        // clamp(0.2, x, y): only the bounds are live.
        let c02 = b.c(0.2);
        roots.push(b.f(Func::Clamp, &[c02, x, y]));
        (b.0, roots)
    }

    #[test]
    fn partials_match_central_differences() {
        let (mut arena, roots) = cases();
        let params = [0.7];
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for &root in &roots {
            let reads = arena.neurons_in(root);
            let parts = arena.partials(root);
            for (n, _) in &parts {
                assert!(reads.contains(n), "partial w.r.t. {n}, which root {root} does not read");
            }
            for _ in 0..200 {
                let v = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)];
                for &n in &reads {
                    let h = 1e-6;
                    let (mut up, mut down) = (v, v);
                    up[n] += h;
                    down[n] -= h;
                    let fd = (arena.eval(root, &up, &params) - arena.eval(root, &down, &params)) / (2.0 * h);
                    let sym = parts.iter().find(|p| p.0 == n).map_or(0.0, |p| arena.eval(p.1, &v, &params));
                    // A kink (abs at 0, a step edge, a min/max tie) within h of the point would
                    // fool the difference; at random points that is vanishingly rare, and a
                    // step edge shows as a huge difference rather than a small mismatch.
                    assert!(
                        (fd - sym).abs() <= 1e-6 * (1.0 + fd.abs()),
                        "root {root}, d/d{n} at {v:?}: symbolic {sym}, finite difference {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn seeded_adjoints_and_tangents_match_central_differences() {
        // Neurons 0..3 are the variables, param 0 too; neuron 3 holds the seed, neurons 4..7 the
        // tangents of neurons 0..3 and of the param.
        let (mut arena, roots) = cases();
        let seed = arena.push(Expr::Neuron(3));
        let dirs: Vec<ExprId> = (4..8).map(|k| arena.push(Expr::Neuron(k))).collect();
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for &root in &roots {
            let adj = arena.adjoints(root, Seed::Node(seed), &|p| p == 0);
            let mut memo = HashMap::new();
            let tan = arena.tangent(
                root,
                &mut |leaf| match leaf {
                    Expr::Neuron(k) if k < 3 => Some(dirs[k]),
                    Expr::Param(0) => Some(dirs[3]),
                    _ => None,
                },
                &mut memo,
            );
            for _ in 0..100 {
                let mut v = [0.0; 8];
                for x in v.iter_mut() {
                    *x = rng.range(-2.0, 2.0);
                }
                let p = [rng.range(-2.0, 2.0)];
                let f = |v: &[f64; 8], p: &[f64; 1]| arena.eval(root, v, p);
                let h = 1e-6;
                let mut grad = [0.0; 4];
                for (k, g) in grad.iter_mut().enumerate() {
                    let (mut vu, mut vd, mut pu, mut pd) = (v, v, p, p);
                    if k < 3 {
                        vu[k] += h;
                        vd[k] -= h;
                    } else {
                        pu[0] += h;
                        pd[0] -= h;
                    }
                    *g = (f(&vu, &pu) - f(&vd, &pd)) / (2.0 * h);
                }
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * (1.0 + b.abs());
                for (k, &gk) in grad.iter().enumerate().take(3) {
                    let got = adj.neurons.iter().find(|e| e.0 == k).map_or(0.0, |e| arena.eval(e.1, &v, &p));
                    assert!(close(got, v[3] * gk), "root {root}, neuron {k}: {got} vs {}", v[3] * gk);
                }
                let got = adj.params.iter().find(|e| e.0 == 0).map_or(0.0, |e| arena.eval(e.1, &v, &p));
                assert!(close(got, v[3] * grad[3]), "root {root}, param: {got} vs {}", v[3] * grad[3]);
                let want: f64 = (0..4).map(|k| grad[k] * v[4 + k]).sum();
                let got = tan.map_or(0.0, |t| arena.eval(t, &v, &p));
                assert!(close(got, want), "root {root}, tangent: {got} vs {want}");
            }
        }
    }

    #[test]
    fn trivial_simplifications_leave_few_nodes() {
        // d(3*x + 2)/dx is the constant node 3 itself: only the seed 1 is added.
        let mut b = B(Arena::default());
        let x = b.n(0);
        let three = b.c(3.0);
        let m = b.op(Expr::Mul(three, x));
        let two = b.c(2.0);
        let root = b.op(Expr::Add(m, two));
        let mut arena = b.0;
        let before = arena.len();
        let parts = arena.partials(root);
        assert_eq!(parts, vec![(0, three)]);
        assert_eq!(arena.len(), before + 1);

        // Constants only, or a neuron only under step: no partials.
        let mut b = B(arena);
        let c = b.c(1.5);
        let y = b.n(1);
        let s = b.f(Func::Step, &[y]);
        let root = b.op(Expr::Add(c, s));
        let mut arena = b.0;
        assert_eq!(arena.partials(c), vec![]);
        assert_eq!(arena.partials(root), vec![]);

        // x alone: d/dx = 1.
        let parts = arena.partials(x);
        assert_eq!(parts.len(), 1);
        assert_eq!(arena.get(parts[0].1), Expr::Const(1.0));
    }

    #[test]
    fn piecewise_selection_matches_apply() {
        // At a point on each side of every kink the derivative is the selected branch's.
        let mut b = B(Arena::default());
        let x = b.n(0);
        let y = b.n(1);
        let abs = b.f(Func::Abs, &[x]);
        let min = b.f(Func::Min, &[x, y]);
        let max = b.f(Func::Max, &[x, y]);
        let lo = b.c(-1.0);
        let hi = b.c(1.0);
        let clamp = b.f(Func::Clamp, &[x, lo, hi]);
        let mut arena = b.0;
        let d = |arena: &mut Arena, root: ExprId, v: [f64; 2]| -> [f64; 2] {
            let parts = arena.partials(root);
            let mut out = [0.0; 2];
            for (n, e) in parts {
                out[n] = arena.eval(e, &v, &[]);
            }
            out
        };
        assert_eq!(d(&mut arena, abs, [-0.3, 0.0]), [-1.0, 0.0]);
        assert_eq!(d(&mut arena, abs, [0.3, 0.0]), [1.0, 0.0]);
        assert_eq!(d(&mut arena, abs, [0.0, 0.0]), [0.0, 0.0]);
        assert_eq!(d(&mut arena, min, [0.1, 0.2]), [1.0, 0.0]);
        assert_eq!(d(&mut arena, min, [0.3, 0.2]), [0.0, 1.0]);
        assert_eq!(d(&mut arena, max, [0.1, 0.2]), [0.0, 1.0]);
        assert_eq!(d(&mut arena, max, [0.3, 0.2]), [1.0, 0.0]);
        assert_eq!(d(&mut arena, clamp, [0.5, 0.0]), [1.0, 0.0]);
        assert_eq!(d(&mut arena, clamp, [1.5, 0.0]), [0.0, 0.0]);
        assert_eq!(d(&mut arena, clamp, [-1.5, 0.0]), [0.0, 0.0]);
    }
}
