//! The sparse Jacobian `d drive_i / d y_j` of a circuit's state neurons (the drives
//! `rhs - V` of [`crate::ir::Drive`]), from its symbolic partial derivatives
//! ([`crate::ir::Arena::partials`]), for any back-end.
//!
//! Built once per circuit ([`SparseJacobian::new`]):
//! - every equation's local partials (with respect to the neurons it reads) become one tape that
//!   evaluates each derivative node once: a folded drive is differentiated as it is, so an
//!   integrator's self-weight 1 leaves no `1 - 1` on the diagonal; a [`Drive::Relax`] row is the
//!   rhs's partials with -1 added on the diagonal;
//! - dead neurons are chained through: the total derivative of dead neuron `d` with respect to
//!   the states is `sum over u read by d of (d d / d u) * (total derivative of u)`, where a state
//!   neuron's total derivative is its unit vector and an input's (or a constant dead neuron's)
//!   is zero. Dead neurons are visited in `dead_order`, so each is complete before it is read;
//! - the state-by-state sparsity pattern is the union of those; a state neuron without an
//!   equation holds its value (drive 0): its row is empty.
//!
//! The chain rule is compiled into a flat list of multiply-adds between positions of the
//! derivative buffers, so [`SparseJacobian::eval`] costs one pass over the tape plus one
//! multiply-add per (partial, nonzero of the neuron it reads) pair; there is no dense matrix
//! and no allocation. It reads every neuron's value as [`super::Backend::observe`] reports it,
//! so the [`super::Engine`] gives any back-end a Jacobian.

use crate::ir::{Circuit, Drive, Expr, ExprId, Func, NeuronId, Role};
use crate::solve::Csr;

/// One node of the derivative tape; operands are tape slots.
#[derive(Clone, Copy, Debug)]
enum Op {
    Const(f64),
    Param(usize),
    Neuron(usize),
    Neg(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Call(Func, [u32; 3]),
}

/// `out[dst] += slot[slot] * src`, where `src` is a dead neuron's total-derivative entry, or 1.
#[derive(Clone, Copy, Debug)]
struct Fma {
    dst: usize,
    slot: usize,
    /// Index into the dead-neuron derivative buffer, or [`UNIT`].
    src: usize,
}

const UNIT: usize = usize::MAX;

/// A circuit's state Jacobian, ready to be evaluated at any point.
#[derive(Clone, Debug)]
pub struct SparseJacobian {
    tape: Vec<Op>,
    slots: Vec<f64>,
    /// Total derivatives of the dead neurons with equations, rows concatenated.
    dead: Vec<f64>,
    dead_fma: Vec<Fma>,
    state_fma: Vec<Fma>,
    /// Positions in `vals` that start at -1: the diagonals of [`Drive::Relax`] rows (`- V`).
    minus_ones: Vec<usize>,
    pattern: Csr,
}

impl SparseJacobian {
    /// Differentiates every equation of `circuit` and lays out the state Jacobian's pattern.
    pub fn new(circuit: &Circuit) -> Self {
        let mut arena = circuit.exprs.clone();
        let n_neurons = circuit.neurons.len();
        let states = circuit.states();
        let mut state_index = vec![usize::MAX; n_neurons];
        for (i, &n) in states.iter().enumerate() {
            state_index[n] = i;
        }

        // Local partials of every equation that matters: dead neurons in order, then states.
        let mut local: Vec<Vec<(NeuronId, ExprId)>> = vec![Vec::new(); n_neurons];
        for &d in &circuit.dead_order {
            if let Some(r) = circuit.neurons[d].rhs {
                local[d] = arena.partials(r);
            }
        }
        // Differentiated: the folded drive, or the rhs of a relaxing one.
        let differentiated = |i: usize| match (circuit.drive(i), circuit.neurons[states[i]].rhs) {
            (Drive::Folded(d), _) => Some(d),
            (Drive::Relax, r) => r,
        };
        for (i, &s) in states.iter().enumerate() {
            if let Some(r) = differentiated(i) {
                local[s] = arena.partials(r);
            }
        }

        // The tape: the union of the partials' subtrees, in id order (operands first).
        // One traversal for all roots, so shared subexpressions are visited once.
        let mut seen = vec![false; arena.len()];
        let mut stack: Vec<ExprId> = local.iter().flatten().map(|&(_, e)| e).collect();
        while let Some(id) = stack.pop() {
            if !seen[id as usize] {
                seen[id as usize] = true;
                stack.extend(arena.operands(id));
            }
        }
        let ids: Vec<ExprId> = (0..arena.len() as ExprId).filter(|&id| seen[id as usize]).collect();
        let slot_of = |id: ExprId| ids.binary_search(&id).expect("tape node") as u32;
        let tape: Vec<Op> = ids
            .iter()
            .map(|&id| match arena.get(id) {
                Expr::Const(c) => Op::Const(c),
                Expr::Param(p) => Op::Param(p),
                Expr::Neuron(n) => Op::Neuron(n),
                Expr::Neg(a) => Op::Neg(slot_of(a)),
                Expr::Add(a, b) => Op::Add(slot_of(a), slot_of(b)),
                Expr::Sub(a, b) => Op::Sub(slot_of(a), slot_of(b)),
                Expr::Mul(a, b) => Op::Mul(slot_of(a), slot_of(b)),
                Expr::Div(a, b) => Op::Div(slot_of(a), slot_of(b)),
                Expr::Call(f, args) => {
                    let mut s = [0u32; 3];
                    for (k, &a) in args.iter().enumerate().take(f.arity()) {
                        s[k] = slot_of(a);
                    }
                    Op::Call(f, s)
                }
            })
            .collect();

        // Total-derivative patterns of the dead neurons, in dependency order.
        let is_dead_eq = |u: NeuronId| circuit.neurons[u].role == Role::Dead && circuit.neurons[u].rhs.is_some();
        let mut dead_cols: Vec<Vec<usize>> = vec![Vec::new(); n_neurons];
        let mut dead_base = vec![0usize; n_neurons];
        let mut dead_len = 0;
        // Columns (state indices) a read of neuron u contributes to.
        let reach = |u: NeuronId, dead_cols: &[Vec<usize>]| -> Vec<usize> {
            if state_index[u] != usize::MAX {
                vec![state_index[u]]
            } else if is_dead_eq(u) {
                dead_cols[u].clone()
            } else {
                Vec::new()
            }
        };
        let row_pattern = |parts: &[(NeuronId, ExprId)], dead_cols: &[Vec<usize>]| -> Vec<usize> {
            let mut cols: Vec<usize> = parts.iter().flat_map(|&(u, _)| reach(u, dead_cols)).collect();
            cols.sort_unstable();
            cols.dedup();
            cols
        };
        let mut dead_fma = Vec::new();
        for &d in &circuit.dead_order {
            if circuit.neurons[d].rhs.is_none() {
                continue;
            }
            let cols = row_pattern(&local[d], &dead_cols);
            dead_base[d] = dead_len;
            dead_len += cols.len();
            push_fmas(
                &mut dead_fma,
                &local[d],
                &cols,
                dead_base[d],
                &state_index,
                &dead_cols,
                &dead_base,
                &is_dead_eq,
                &slot_of,
            );
            dead_cols[d] = cols;
        }

        // The state rows.
        let mut row_start = vec![0usize];
        let mut all_cols = Vec::new();
        let mut state_fma = Vec::new();
        let mut minus_ones = Vec::new();
        for (i, &s) in states.iter().enumerate() {
            let base = all_cols.len();
            if differentiated(i).is_some() {
                let mut cols = row_pattern(&local[s], &dead_cols);
                let relax = circuit.drive(i) == Drive::Relax;
                if relax && cols.binary_search(&i).is_err() {
                    cols.push(i);
                    cols.sort_unstable();
                }
                if relax {
                    minus_ones.push(base + cols.binary_search(&i).unwrap_or_default());
                }
                push_fmas(
                    &mut state_fma,
                    &local[s],
                    &cols,
                    base,
                    &state_index,
                    &dead_cols,
                    &dead_base,
                    &is_dead_eq,
                    &slot_of,
                );
                all_cols.extend(cols);
            }
            row_start.push(all_cols.len());
        }
        let nnz = all_cols.len();
        SparseJacobian {
            slots: vec![0.0; tape.len()],
            tape,
            dead: vec![0.0; dead_len],
            dead_fma,
            state_fma,
            minus_ones,
            pattern: Csr { n: states.len(), row_start, cols: all_cols, vals: vec![0.0; nnz] },
        }
    }

    /// The state-by-state sparsity pattern, with zero values.
    pub fn pattern(&self) -> Csr {
        self.pattern.clone()
    }

    /// Number of structural nonzeros.
    pub fn nnz(&self) -> usize {
        self.pattern.cols.len()
    }

    /// Number of derivative nodes evaluated per call.
    pub fn tape_len(&self) -> usize {
        self.tape.len()
    }

    /// Fills `jac.vals` (laid out as [`SparseJacobian::pattern`]) with `d drive_i / d y_j`, given
    /// every neuron's value (`values`, as [`Backend::observe`] gives them: states, inputs and
    /// the dead neurons computed from them) and the param values.
    ///
    /// # Panics
    ///
    /// If `jac` does not have this Jacobian's number of nonzeros (a caller bug).
    pub fn eval(&mut self, values: &[f64], params: &[f64], jac: &mut Csr) {
        assert_eq!(jac.vals.len(), self.pattern.cols.len(), "Jacobian laid out with another pattern");
        let s = &mut self.slots;
        for (k, op) in self.tape.iter().enumerate() {
            let v = match *op {
                Op::Const(c) => c,
                Op::Param(p) => params[p],
                Op::Neuron(n) => values[n],
                Op::Neg(a) => -s[a as usize],
                Op::Add(a, b) => s[a as usize] + s[b as usize],
                Op::Sub(a, b) => s[a as usize] - s[b as usize],
                Op::Mul(a, b) => s[a as usize] * s[b as usize],
                Op::Div(a, b) => s[a as usize] / s[b as usize],
                Op::Call(f, [a, b, c]) => {
                    let get = |i: u32, used: bool| if used { s[i as usize] } else { 0.0 };
                    let n = f.arity();
                    f.apply([get(a, true), get(b, n > 1), get(c, n > 2)])
                }
            };
            s[k] = v;
        }
        self.dead.fill(0.0);
        for f in &self.dead_fma {
            let src = if f.src == UNIT { 1.0 } else { self.dead[f.src] };
            self.dead[f.dst] += s[f.slot] * src;
        }
        jac.vals.fill(0.0);
        for &k in &self.minus_ones {
            jac.vals[k] = -1.0;
        }
        for f in &self.state_fma {
            let src = if f.src == UNIT { 1.0 } else { self.dead[f.src] };
            jac.vals[f.dst] += s[f.slot] * src;
        }
    }
}

/// The multiply-adds of one row: for each local partial `(u, e)`, add `e` times u's total
/// derivative into the row's entries (`base + position of the column in cols`).
#[allow(clippy::too_many_arguments)]
fn push_fmas(
    out: &mut Vec<Fma>,
    parts: &[(NeuronId, ExprId)],
    cols: &[usize],
    base: usize,
    state_index: &[usize],
    dead_cols: &[Vec<usize>],
    dead_base: &[usize],
    is_dead_eq: &dyn Fn(NeuronId) -> bool,
    slot_of: &dyn Fn(ExprId) -> u32,
) {
    let at = |c: usize| base + cols.binary_search(&c).expect("column in the row's pattern");
    for &(u, e) in parts {
        let slot = slot_of(e) as usize;
        if state_index[u] != usize::MAX {
            out.push(Fma { dst: at(state_index[u]), slot, src: UNIT });
        } else if is_dead_eq(u) {
            for (k, &c) in dead_cols[u].iter().enumerate() {
                out.push(Fma { dst: at(c), slot, src: dead_base[u] + k });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::{BackendKind, ConstInputs, Engine, EngineOptions, InputSource, Interp};
    use crate::solve::{Method, Rhs};
    use crate::source::SourceMap;

    fn compile(src: &str) -> Circuit {
        let mut map = SourceMap::new();
        let id = map.add("x.rnn", src);
        crate::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("{d:?}"))
    }

    /// Every entry of `d drive / d y` against central differences of `Interp::drive`, and every
    /// entry outside the pattern is zero.
    fn check(src: &str, points: &[Vec<f64>]) {
        let c = compile(src);
        let b = c.bind(&[]).unwrap();
        let n_inputs = c.inputs().len();
        let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![0.3; n_inputs])));
        let mut jac = interp.jacobian_pattern().expect("the interpreter has Jacobians");
        let n = interp.len();
        assert_eq!(jac.n, n);
        assert_eq!(jac.row_start.len(), n + 1);
        for y in points {
            interp.jacobian(0.0, y, &mut jac);
            let mut up = vec![0.0; n];
            let mut down = vec![0.0; n];
            for j in 0..n {
                let h = 1e-6 * (1.0 + y[j].abs());
                let (mut yu, mut yd) = (y.clone(), y.clone());
                yu[j] += h;
                yd[j] -= h;
                interp.drive(0.0, &yu, &mut up);
                interp.drive(0.0, &yd, &mut down);
                for i in 0..n {
                    let fd = (up[i] - down[i]) / (2.0 * h);
                    let row = &jac.cols[jac.row_start[i]..jac.row_start[i + 1]];
                    let sym = match row.iter().position(|&c| c == j) {
                        Some(k) => jac.vals[jac.row_start[i] + k],
                        None => 0.0,
                    };
                    assert!(
                        (fd - sym).abs() <= 1e-6 * (1.0 + fd.abs()),
                        "d drive{i}/d y{j} at {y:?}: {sym} vs {fd}\n{src}"
                    );
                }
            }
        }
    }

    #[test]
    fn chain_through_dead_neurons_matches_differences() {
        let src = "@two_way circuit c {
            input u = 0.3;
            var a(0.1) = 0.2;
            var b(0.01) = -0.4;
            var h(1) = 0.5;
            var k(0.5) = 0.1;      // no equation: rhs = y
            var g(0) = 1.5;        // a constant dead neuron
            var d1(0);
            var d2(0);
            var d3(0);
            d1 := tanh(2 * a - b) + u;
            d2 := d1 * d1 + sigmoid(h) * g;
            d3 := min(d2, abs(a)) + max(b, 0.1) + clamp(h, -0.2, 0.4);
            a := 1.0 * a + d3 * b - exp(h) / (1 + d1 * d1);
            b := -3 * d2 + sin(a) * cos(h) + step(a);
            h := d1 * k;
        }";
        check(src, &[vec![0.2, -0.4, 0.5, 0.1], vec![-0.7, 0.3, 0.15, -1.2], vec![1.1, 0.9, -0.3, 0.6]]);
    }

    #[test]
    fn pattern_is_sparse_and_exact() {
        // A chain: y_i reads y_{i-1} through a dead neuron; y0 reads nothing. The drives:
        // 0.5 - y0 and tanh(y0) - y1 relax (-1 on the diagonal); y2's self term folds away,
        // leaving m = 2 y1.
        let c = compile(
            "circuit chain {
                var y0(1) = 1;
                var y1(1);
                var y2(1);
                var m(0);
                m := 2 * y1;
                y0 := 0.5;
                y1 := tanh(y0);
                y2 := m + y2;
            }",
        );
        let j = SparseJacobian::new(&c);
        let p = j.pattern();
        assert_eq!(p.n, 3);
        assert_eq!(p.row_start, vec![0, 1, 3, 4]);
        assert_eq!(p.cols, vec![0, 0, 1, 1]);
        assert_eq!(j.nnz(), 4);
    }

    #[test]
    fn the_engine_gives_the_jit_the_interpreters_jacobian() {
        let src = "@two_way circuit c {
            var a(0.1) = 0.2;
            var b(0.01) = -0.4;
            var d(0);
            d := a * b;
            a := tanh(d) + b;
            b := d - a;
        }";
        let c = compile(src);
        let bound = c.bind(&[]).unwrap();
        let mut i1 = Interp::new(&c, &bound, Box::new(ConstInputs(vec![])));
        let opts = EngineOptions::new(BackendKind::Jit, Method::Rodas4 { rtol: 1e-6, atol: 1e-9 });
        let mut w = Engine::new(&c, &bound, InputSource::defaults(&c, &bound), &opts);
        assert_eq!(w.backend_kind(), BackendKind::Jit);
        let mut j1 = i1.jacobian_pattern().unwrap();
        let mut j2 = w.jacobian_pattern().unwrap();
        assert_eq!(j1, j2);
        let y = [0.7, -0.3];
        i1.jacobian(0.0, &y, &mut j1);
        w.jacobian(0.0, &y, &mut j2);
        assert_eq!(j1, j2);
        assert!(j1.vals.iter().any(|&v| v != 0.0));
    }
}
