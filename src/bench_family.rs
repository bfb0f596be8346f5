//! Generated circuit families for the benchmarks (`benches/`, `examples/family.rs`,
//! docs/performance.md).
//!
//! [`sparse_family`] writes the `.rnn` source of a sparse linear circuit of any size: `n / 2`
//! coupled oscillator pairs (the paper's sine pair, seed 003 Table 2), each with its own delay so
//! the frequencies differ, tied together by weak random wires, plus one lag neuron when `n` is
//! odd. Every neuron reads about four neurons, so the work per step grows linearly with `n`.
//! [`sparse_family_csr`] gives the very same system as compressed-sparse-row arrays, for the
//! hand-written Rust baseline the compiled code is measured against, and
//! [`sparse_family_init`] its initial state.
//!
//! Everything is deterministic in `(n, seed)`: a built-in splitmix64 generator makes the choices,
//! and every number is written with a few decimals and read back with the same `str::parse`
//! the lexer uses, so the source and the arrays hold bit-identical constants.

use std::fmt::Write;

/// Random wires into each neuron of an oscillator pair (besides the pair's own two).
const PAIR_COUPLINGS: usize = 2;
/// Wires into the lag neuron.
const LAG_INPUTS: usize = 4;

/// The splitmix64 generator (Steele, Lea and Flood): tiny, fast and good enough to pick wires.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n (n > 0; the modulo bias is irrelevant here).
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    fn sign(&mut self) -> bool {
        self.next_u64() & 1 == 1
    }
}

/// One wire `weight * y[col]`: the weight is `magnitude` (a decimal literal), negated when
/// `negative`.
struct Term {
    col: usize,
    negative: bool,
    magnitude: String,
}

impl Term {
    fn weight(&self) -> f64 {
        let m: f64 = self.magnitude.parse().expect("generated literal");
        if self.negative { -m } else { m }
    }
}

/// The whole family, with every constant as the literal that is written into the source.
struct Family {
    names: Vec<String>,
    eps: Vec<String>,
    init: Vec<String>,
    /// Right-hand side of each neuron, terms in source order.
    rows: Vec<Vec<Term>>,
}

/// Draws `k` distinct neurons of `0..n` outside `exclude` (at most as many as there are).
fn distinct(rng: &mut SplitMix64, n: usize, exclude: &[usize], k: usize) -> Vec<usize> {
    let k = k.min(n - exclude.len());
    let mut picked = Vec::with_capacity(k);
    while picked.len() < k {
        let j = rng.below(n);
        if !exclude.contains(&j) && !picked.contains(&j) {
            picked.push(j);
        }
    }
    picked
}

fn family(n: usize, seed: u64) -> Family {
    assert!(n >= 2, "a sparse family needs at least one oscillator pair (n >= 2), got n = {n}");
    let mut rng = SplitMix64(seed);
    let pairs = n / 2;
    let mut f = Family {
        names: Vec::with_capacity(n),
        eps: Vec::with_capacity(n),
        init: Vec::with_capacity(n),
        rows: Vec::with_capacity(n),
    };
    let unit_term = |col, negative| Term { col, negative, magnitude: "1".to_string() };
    for p in 0..pairs {
        let (a, b) = (2 * p, 2 * p + 1);
        // eps in [0.2, 1.0]: angular frequency 1/eps between 1 and 5 rad/s.
        let eps = format!("{:.3}", 0.2 + 0.8 * rng.unit());
        let phase = std::f64::consts::TAU * rng.unit();
        f.names.push(format!("a_{p}"));
        f.names.push(format!("b_{p}"));
        f.eps.push(eps.clone());
        f.eps.push(eps);
        f.init.push(format!("{:.4}", phase.sin()));
        f.init.push(format!("{:.4}", phase.cos()));
        for (me, negative_a) in [(a, false), (b, true)] {
            // a := a + b + ...;  b := -a + b + ...
            let mut row = vec![unit_term(a, negative_a), unit_term(b, false)];
            for col in distinct(&mut rng, n, &[a, b], PAIR_COUPLINGS) {
                let magnitude = format!("{:.4}", 0.005 + 0.01 * rng.unit());
                row.push(Term { col, negative: rng.sign(), magnitude });
            }
            debug_assert_eq!(f.rows.len(), me);
            f.rows.push(row);
        }
    }
    if n % 2 == 1 {
        // A low-pass filter of a few oscillators: eps * lag' + lag = sum of w * y.
        let me = n - 1;
        f.names.push("lag".to_string());
        f.eps.push(format!("{:.3}", 0.2 + 0.8 * rng.unit()));
        f.init.push("0".to_string());
        let row = distinct(&mut rng, n, &[me], LAG_INPUTS)
            .into_iter()
            .map(|col| Term { col, negative: rng.sign(), magnitude: "0.25".to_string() })
            .collect();
        f.rows.push(row);
    }
    f
}

/// The `.rnn` source of a deterministic sparse circuit of `n` neurons (n >= 2), circuit name
/// `family`.
///
/// Neurons `a_0, b_0, a_1, b_1, ...` (in that declaration order, so state index = CSV column):
/// pair `p` is the paper's sine pair with its own delay `eps_p` in [0.2, 1.0] and a random phase,
///
/// ```text
/// a_p := a_p + b_p + w * y_j + w' * y_k;
/// b_p := -a_p + b_p + ...;
/// ```
///
/// plus two weak wires (|w| in [0.005, 0.015], random sign) from random neurons outside the pair,
/// so every neuron reads four neurons (fewer when n < 6). For odd `n` the last neuron is `lag`, a
/// first-order lag (`lag := 0.25 * y_i - 0.25 * y_j ...`, no self-wire) reading four random
/// neurons. `n = 2` is a single uncoupled pair. The same `(n, seed)` always gives the same text.
///
/// # Panics
///
/// If `n < 2`.
pub fn sparse_family(n: usize, seed: u64) -> String {
    let f = family(n, seed);
    let mut s = String::with_capacity(64 * n + 256);
    let pairs = n / 2;
    let _ = writeln!(
        s,
        "// Generated by rnnc::bench_family::sparse_family(n = {n}, seed = {seed}): {pairs} coupled \
         oscillator pair(s){}.",
        if n % 2 == 1 { " and one lag neuron" } else { "" }
    );
    s.push_str("circuit family {\n");
    for (i, row) in f.rows.iter().enumerate() {
        let _ = writeln!(s, "var {}({}) = {};", f.names[i], f.eps[i], f.init[i]);
        let _ = write!(s, "{} :=", f.names[i]);
        for (k, t) in row.iter().enumerate() {
            let op = match (k, t.negative) {
                (0, false) => " ",
                (0, true) => " -",
                (_, false) => " + ",
                (_, true) => " - ",
            };
            s.push_str(op);
            if t.magnitude != "1" {
                let _ = write!(s, "{} * ", t.magnitude);
            }
            s.push_str(&f.names[t.col]);
        }
        s.push_str(";\n");
    }
    s.push_str("}\n");
    s
}

/// [`sparse_family`] with one more neuron, a dense layer: `dense`, read by nothing, whose one
/// equation sums every neuron of the family with its own weight,
///
/// ```text
/// var dense(0.5) = 0;
/// dense := 0.0003 * a_0 - 0.0007 * b_0 + ... ;   // n terms on one line
/// ```
///
/// with |w| in [0.0001, 0.001] and a random sign. The family's neurons are unchanged, so its
/// trajectories are those of [`sparse_family`]; the step's work grows by `n` terms (the family
/// has about `4 n`), all in one flat sum: the case of a fully connected layer.
///
/// # Panics
///
/// If `n < 2`.
pub fn dense_layer(n: usize, seed: u64) -> String {
    let f = family(n, seed);
    let mut src = sparse_family(n, seed);
    // Its own generator, so that the family's choices stay those of `sparse_family`.
    let mut rng = SplitMix64(seed ^ 0xde45e);
    src.truncate(src.len() - "}\n".len());
    src.push_str("var dense(0.5) = 0;\ndense :=");
    for (k, name) in f.names.iter().enumerate() {
        let negative = rng.sign();
        let magnitude = format!("{:.4}", 0.0001 + 0.0009 * rng.unit());
        let op = match (k, negative) {
            (0, false) => " ",
            (0, true) => " -",
            (_, false) => " + ",
            (_, true) => " - ",
        };
        let _ = write!(src, "{op}{magnitude} * {name}");
    }
    src.push_str(";\n}\n");
    src
}

/// The circuit of [`sparse_family`] as arrays `(eps, row_start, cols, weights)`: state neuron `i`
/// obeys `eps[i] * y_i' + y_i = rhs_i` with `rhs_i = sum of weights[e] * y[cols[e]]` over
/// `e in row_start[i]..row_start[i + 1]` (the self-weights 1 included).
///
/// A row's entries are in the order of the terms in the source (not sorted by column), so summing
/// them from 0 in order rounds exactly as the circuit's expression does.
///
/// # Panics
///
/// If `n < 2`.
pub fn sparse_family_csr(n: usize, seed: u64) -> (Vec<f64>, Vec<usize>, Vec<usize>, Vec<f64>) {
    let f = family(n, seed);
    let eps = f.eps.iter().map(|e| e.parse().expect("generated literal")).collect();
    let mut row_start = Vec::with_capacity(n + 1);
    let mut cols = Vec::with_capacity(5 * n);
    let mut weights = Vec::with_capacity(5 * n);
    row_start.push(0);
    for row in &f.rows {
        for t in row {
            cols.push(t.col);
            weights.push(t.weight());
        }
        row_start.push(cols.len());
    }
    (eps, row_start, cols, weights)
}

/// The initial state of [`sparse_family`] (the `= INIT` values, in state order).
///
/// # Panics
///
/// If `n < 2`.
pub fn sparse_family_init(n: usize, seed: u64) -> Vec<f64> {
    family(n, seed).init.iter().map(|v| v.parse().expect("generated literal")).collect()
}

/// The `.rnn` source of a trainable recurrent network of `n` neurons `x_0 .. x_(n-1)` (n >= 2),
/// circuit name `rnn`, for the learning benchmarks (`benches/learn.rs`, `examples/learn_memory.rs`):
/// every neuron relaxes, with its own delay in [0.5, 1], toward `tanh` of a weighted sum of
/// `fan_in` random other neurons plus a bias, and every weight and bias is a param (`w_i_k`,
/// `b_i`), so a gradient with respect to all params has `n * (fan_in + 1)` entries. Weights are
/// ±[0.5, 1.5] / sqrt(fan_in), biases in [-0.2, 0.2], initial values in [-1, 1]. The same
/// `(n, fan_in, seed)` always gives the same text.
///
/// # Panics
///
/// If `n < 2`.
pub fn rnn_family(n: usize, fan_in: usize, seed: u64) -> String {
    assert!(n >= 2, "an rnn family needs at least two neurons, got n = {n}");
    let mut rng = SplitMix64(seed);
    let mut s = String::with_capacity(128 * n * (fan_in + 1));
    let _ = writeln!(s, "// Generated by rnnc::bench_family::rnn_family(n = {n}, fan_in = {fan_in}, seed = {seed}).");
    s.push_str("circuit rnn {\n");
    let scale = 1.0 / (fan_in.max(1) as f64).sqrt();
    for i in 0..n {
        let reads = distinct(&mut rng, n, &[i], fan_in);
        for k in 0..reads.len() {
            let w = (0.5 + rng.unit()) * scale * if rng.sign() { -1.0 } else { 1.0 };
            let _ = writeln!(s, "param w_{i}_{k} = {w:.4};");
        }
        let _ = writeln!(s, "param b_{i} = {:.4};", 0.4 * rng.unit() - 0.2);
        let _ = writeln!(s, "var x_{i}({:.3}) = {:.4};", 0.5 + 0.5 * rng.unit(), 2.0 * rng.unit() - 1.0);
        let _ = write!(s, "x_{i} := tanh(");
        for (k, j) in reads.iter().enumerate() {
            let _ = write!(s, "w_{i}_{k} * x_{j} + ");
        }
        let _ = writeln!(s, "b_{i});");
    }
    s.push_str("}\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::{Backend, ConstInputs, Interp};
    use crate::solve::Rhs;
    use crate::source::SourceMap;

    fn csr_rhs(row_start: &[usize], cols: &[usize], weights: &[f64], y: &[f64]) -> Vec<f64> {
        (0..row_start.len() - 1)
            .map(|i| (row_start[i]..row_start[i + 1]).map(|e| weights[e] * y[cols[e]]).sum())
            .collect()
    }

    #[test]
    fn circuit_compiles_and_matches_the_csr_arrays() {
        for (n, seed) in [(2, 1), (3, 2), (4, 3), (7, 4), (100, 5), (1001, 6)] {
            let src = sparse_family(n, seed);
            let mut map = SourceMap::new();
            let file = map.add("family.rnn", src.clone());
            let circuit = crate::sema::compile(&mut map, file, None).unwrap_or_else(|d| panic!("n = {n}: {d:?}"));
            let bound = circuit.bind(&[]).unwrap();
            let mut interp = Interp::new(&circuit, &bound, Box::new(ConstInputs(vec![])));
            assert_eq!(interp.len(), n);
            assert_eq!(interp.n_neurons(), n);

            let (eps, row_start, cols, weights) = sparse_family_csr(n, seed);
            assert_eq!(row_start.len(), n + 1);
            assert_eq!(interp.eps(), &eps[..], "n = {n}");
            assert_eq!(interp.initial_state(), sparse_family_init(n, seed), "n = {n}");
            assert!(eps.iter().all(|&e| (0.2..=1.0).contains(&e)));
            // About four reads per neuron, never more.
            let reads = |i: usize| row_start[i + 1] - row_start[i];
            assert!((0..n).all(|i| reads(i) <= 4), "n = {n}");
            if n >= 6 {
                assert!((0..n).all(|i| reads(i) == 4), "n = {n}");
            }

            let mut rng = SplitMix64(seed ^ 0xabcdef);
            let y: Vec<f64> = (0..n).map(|_| 4.0 * rng.unit() - 2.0).collect();
            let mut out = vec![0.0; n];
            interp.rhs(0.0, &y, &mut out);
            let want = csr_rhs(&row_start, &cols, &weights, &y);
            for i in 0..n {
                assert!((out[i] - want[i]).abs() <= 1e-12, "n = {n}, neuron {i}: {} vs {}", out[i], want[i]);
            }
        }
    }

    #[test]
    fn deterministic_and_seed_dependent() {
        assert_eq!(sparse_family(50, 7), sparse_family(50, 7));
        assert_ne!(sparse_family(50, 7), sparse_family(50, 8));
        let two = sparse_family(2, 9);
        assert!(two.contains("a_0 := a_0 + b_0;"), "{two}");
        assert!(two.contains("b_0 := -a_0 + b_0;"), "{two}");
    }
}
