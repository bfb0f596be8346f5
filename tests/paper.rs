//! Seed 003, Table 2: the two programs of the paper (`sin`, `pol`), run verbatim from
//! `circuits/paper/`, against their analytic solutions and, for the fixed-step methods, against
//! the exact discrete recurrences computed here.
//!
//! Each test also shows its power: it computes what a plausible *wrong* semantics would print
//! (the equation without the `-V` term, or `eps` in place of `1/eps`) and asserts that the real
//! output is far from it, so that the tolerances used really pin `eps*V' + V = rhs`.

mod common;

use common::{Csv, assert_success, run_both};

fn paper(name: &str) -> String {
    format!("{}/circuits/paper/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// `rnnc run circuits/paper/<name> args...`, parsed.
fn run_paper(name: &str, args: &[&str]) -> Csv {
    let file = paper(name);
    let out = run_both(&[&["run", file.as_str()], args].concat());
    assert_success(&out, &format!("rnnc run {name} {args:?}"));
    Csv::parse(&String::from_utf8(out.stdout).expect("CSV is UTF-8"))
}

/// Checks the sample times 0, S, 2S, ..., T: `n` rows, row k at `k*S` within rounding.
fn assert_times(csv: &Csv, n: usize, s: f64) {
    let t = csv.t();
    assert_eq!(t.len(), n, "row count");
    for (k, &tk) in t.iter().enumerate() {
        assert!((tk - k as f64 * s).abs() <= 1e-12 * (1.0 + tk), "row {k}: t = {tk}");
    }
}

/// Largest |a - b| over all rows.
fn max_dev(a: &[f64], b: impl Fn(usize) -> f64) -> f64 {
    a.iter().enumerate().map(|(k, &v)| (v - b(k)).abs()).fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------------
// sin: eps = 0.1, y1 := y1 + y2, y2 := -y1 + y2  =>  y1' = 10 y2, y2' = -10 y1.
// ---------------------------------------------------------------------------------------------

/// One RK4 step of the paper's `sin`, written as the design defines it: the derivative is
/// `(rhs - V) / eps` with rhs = the equation's right-hand side.
fn rk4_sin_step(y: [f64; 2], h: f64) -> [f64; 2] {
    let eps = 0.1;
    let f = |y: [f64; 2]| [((y[0] + y[1]) - y[0]) / eps, ((-y[0] + y[1]) - y[1]) / eps];
    let add = |y: [f64; 2], a: f64, k: [f64; 2]| [y[0] + a * k[0], y[1] + a * k[1]];
    let k1 = f(y);
    let k2 = f(add(y, 0.5 * h, k1));
    let k3 = f(add(y, 0.5 * h, k2));
    let k4 = f(add(y, h, k3));
    let s = h / 6.0;
    [y[0] + s * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]), y[1] + s * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])]
}

#[test]
fn sin_rk4_is_sin_and_cos_of_10t() {
    let csv = run_paper("sin.rnn", &["--method", "rk4", "--dt", "1e-3", "--duration", "10"]);
    assert_eq!(csv.header, ["t", "y1", "y2"]);
    assert_times(&csv, 10_001, 1e-3);
    let (t, y1, y2) = (csv.t(), csv.col("y1"), csv.col("y2"));
    assert_eq!((y1[0], y2[0]), (0.0, 1.0), "initial values of Table 2");

    // RK4 has a phase error of (h*w)^5/120 per step: at h = 1e-3, w = 10 that is 8.3e-13 per
    // step, 8.3e-9 after the 10^4 steps to t = 10. That truncation error, not a bug, is why
    // 1e-9 against the analytic curve needs a smaller step (next test); here the bound is the
    // predicted error plus 2 %, and the amplitude (error (h w)^6/144 per step) is pinned to 1e-9.
    let phase_err = |tk: f64| tk / 1e-3 * (1e-2f64).powi(5) / 120.0;
    for k in 0..t.len() {
        let bound = 1.02 * phase_err(t[k]) + 1e-13;
        let (e1, e2) = ((y1[k] - (10.0 * t[k]).sin()).abs(), (y2[k] - (10.0 * t[k]).cos()).abs());
        assert!(e1 <= bound && e2 <= bound, "t = {}: y1 off by {e1:e}, y2 off by {e2:e} (bound {bound:e})", t[k]);
        let r2 = y1[k] * y1[k] + y2[k] * y2[k];
        assert!((r2 - 1.0).abs() <= 1e-9, "t = {}: y1^2 + y2^2 = {r2}", t[k]);
    }
    let worst = max_dev(&y1, |k| (10.0 * t[k]).sin()).max(max_dev(&y2, |k| (10.0 * t[k]).cos()));
    assert!(worst < 1e-8, "worst deviation {worst:e}");

    // The exact RK4 recurrence of the circuit: the run is that recurrence up to rounding.
    let mut y = [0.0, 1.0];
    for k in 1..t.len() {
        y = rk4_sin_step(y, 1e-3);
        assert!(
            (y1[k] - y[0]).abs() <= 1e-13 && (y2[k] - y[1]).abs() <= 1e-13,
            "step {k}: rnnc ({}, {}) vs RK4 recurrence ({}, {})",
            y1[k],
            y2[k],
            y[0],
            y[1]
        );
    }

    // Power: wrong semantics give curves nowhere near these rows.
    // (a) without the -V term, eps V' = rhs: y' = 10 (y1 + y2, y2 - y1), y = e^{10t} (sin, cos).
    let no_leak = max_dev(&y1, |k| (10.0 * t[k]).exp() * (10.0 * t[k]).sin());
    // (b) eps instead of 1/eps: V' = eps (rhs - V), y1 = sin(0.1 t).
    let eps_times = max_dev(&y1, |k| (0.1 * t[k]).sin());
    // (c) a sign slip in the cross wire: y1 = sinh-like growth cosh/sinh(10t).
    let sign_slip = max_dev(&y1, |k| (10.0 * t[k]).sinh());
    for (what, d) in [("no -V term", no_leak), ("eps for 1/eps", eps_times), ("sign slip", sign_slip)] {
        assert!(d > 0.5, "a {what} model is only {d} away: the test could not tell it apart");
    }
}

#[test]
fn sin_rk4_fine_step_is_within_1e9_of_the_analytic_solution() {
    // At dt = 2.5e-4 the predicted RK4 error is 8.3e-9 / 256 = 3.3e-11: 1e-9 holds with margin.
    let csv = run_paper("sin.rnn", &["--method", "rk4", "--dt", "2.5e-4", "--sample", "1e-3"]);
    assert_times(&csv, 10_001, 1e-3);
    let (t, y1, y2) = (csv.t(), csv.col("y1"), csv.col("y2"));
    for k in 0..t.len() {
        let (e1, e2) = ((y1[k] - (10.0 * t[k]).sin()).abs(), (y2[k] - (10.0 * t[k]).cos()).abs());
        assert!(e1 <= 1e-9 && e2 <= 1e-9, "t = {}: errors {e1:e}, {e2:e}", t[k]);
        let r2 = y1[k] * y1[k] + y2[k] * y2[k];
        assert!((r2 - 1.0).abs() <= 1e-9, "t = {}: y1^2 + y2^2 = {r2}", t[k]);
    }
}

#[test]
fn sin_euler_with_dt_eps_is_the_exact_recurrence() {
    // Euler at h = eps: V[k+1] = rhs[k], i.e. y1 <- y1 + y2, y2 <- -y1 + y2, bit for bit.
    // The paper's start (0, 1) stays on integers (the values are Gaussian integers (1+i)^k),
    // exact in any rounding order, so two starts with non-integer values are run as well.
    // (Whether rnnc copies rhs rather than computing y + (rhs - y) is checked on a delay line in
    // tests/semantics.rs: for this circuit both forms happen to round alike.)
    for (init, duration) in [(["0.0", "1.0"], "10"), (["0.3", "0.7"], "10"), (["-1.1", "0.25"], "5")] {
        let set1 = format!("y1={}", init[0]);
        let set2 = format!("y2={}", init[1]);
        let csv = run_paper(
            "sin.rnn",
            &["--method", "euler", "--dt", "0.1", "--duration", duration, "--set", &set1, "--set", &set2],
        );
        let n: usize = duration.parse::<usize>().unwrap() * 10 + 1;
        assert_times(&csv, n, 0.1);
        let (y1, y2) = (csv.col("y1"), csv.col("y2"));
        let mut y: [f64; 2] = [init[0].parse().unwrap(), init[1].parse().unwrap()];
        for k in 0..n {
            assert_eq!(
                (y1[k].to_bits(), y2[k].to_bits()),
                (y[0].to_bits(), y[1].to_bits()),
                "start {init:?}, step {k}: rnnc ({:?}, {:?}) vs recurrence ({:?}, {:?})",
                y1[k],
                y2[k],
                y[0],
                y[1]
            );
            // Exactly the circuit's operations, `-1.0 * y1` included.
            #[allow(clippy::neg_multiply)]
            let next = [1.0 * y[0] + 1.0 * y[1], -1.0 * y[0] + 1.0 * y[1]];
            y = next;
        }
        // Power: the amplitude grows by sqrt(2) per step, (1+i)^k, unlike the continuous sine.
        let last = y1[n - 1].hypot(y2[n - 1]);
        let first = y1[0].hypot(y2[0]);
        let expect = first * 2f64.sqrt().powi(n as i32 - 1);
        assert!((last / expect - 1.0).abs() < 1e-12, "amplitude {last} vs {expect}");
    }
}

#[test]
fn sin_dopri5_matches_within_1e7() {
    let csv = run_paper("sin.rnn", &["--method", "dopri5", "--rtol", "1e-10", "--sample", "0.01"]);
    assert_times(&csv, 1001, 0.01);
    let (t, y1, y2) = (csv.t(), csv.col("y1"), csv.col("y2"));
    for k in 0..t.len() {
        let (e1, e2) = ((y1[k] - (10.0 * t[k]).sin()).abs(), (y2[k] - (10.0 * t[k]).cos()).abs());
        assert!(e1 <= 1e-7 && e2 <= 1e-7, "t = {}: errors {e1:e}, {e2:e}", t[k]);
    }
    // Sampled every dt the adaptive stepper is capped at 1e-3 and far more accurate.
    let fine = run_paper("sin.rnn", &["--method", "dopri5", "--rtol", "1e-10"]);
    let (t, y1) = (fine.t(), fine.col("y1"));
    assert_eq!(t.len(), 10_001);
    assert!(max_dev(&y1, |k| (10.0 * t[k]).sin()) <= 1e-9);
    // Power: a model with eps for 1/eps would be sin(0.1 t).
    assert!(max_dev(&y1, |k| (0.1 * t[k]).sin()) > 0.5);
}

// ---------------------------------------------------------------------------------------------
// pol: eps = 0.1, a chain of integrators: y1 = 1, y2 = 10 t, y3 = 50 t^2.
// ---------------------------------------------------------------------------------------------

/// Asserts |v - exact| <= rel * |exact|, and v == exact bit for bit where exact == 0.
fn assert_rel(what: &str, t: &[f64], v: &[f64], exact: impl Fn(f64) -> f64, rel: f64) {
    for k in 0..t.len() {
        let e = exact(t[k]);
        if e == 0.0 {
            assert_eq!(v[k], 0.0, "{what} at t = {}", t[k]);
        } else {
            let r = ((v[k] - e) / e).abs();
            assert!(r <= rel, "{what} at t = {}: {} vs {e}, relative error {r:e}", t[k], v[k]);
        }
    }
}

#[test]
fn pol_rk4_is_exact_to_rounding() {
    // RK4 integrates polynomials of degree <= 4 exactly: only rounding remains.
    let csv = run_paper("pol.rnn", &["--method", "rk4", "--dt", "1e-3"]);
    assert_eq!(csv.header, ["t", "y1", "y2", "y3"]);
    assert_times(&csv, 10_001, 1e-3);
    let t = csv.t();
    let (y1, y2, y3) = (csv.col("y1"), csv.col("y2"), csv.col("y3"));
    assert!(y1.iter().all(|&v| v == 1.0), "y1 holds 1 exactly");
    assert_rel("y2", &t, &y2, |t| 10.0 * t, 1e-12);
    assert_rel("y3", &t, &y3, |t| 50.0 * t * t, 1e-12);

    // Power: without the -V term y1 = e^{10t}; with eps for 1/eps y2 = 0.1 t.
    let last = t.len() - 1;
    assert!(y1[last] < 1.0 + 1e-12, "y1 = {} (no -V term gives e^100)", y1[last]);
    assert!((y2[last] - 0.1 * t[last]).abs() > 99.0, "y2 = {} (eps for 1/eps gives 1)", y2[last]);
    assert!((y3[last] - 0.005 * t[last] * t[last]).abs() > 4999.0);
}

#[test]
fn pol_other_methods_agree() {
    // Euler at h = eps is the discrete chain y2[k] = k, y3[k] = k(k-1)/2: exact integers.
    let csv = run_paper("pol.rnn", &["--method", "euler", "--dt", "0.1"]);
    assert_times(&csv, 101, 0.1);
    let (y2, y3) = (csv.col("y2"), csv.col("y3"));
    for k in 0..101 {
        let kf = k as f64;
        assert_eq!((y2[k], y3[k]), (kf, kf * (kf - 1.0) / 2.0), "step {k}");
    }
    // dopri5 (5th order) is exact for the quadratic as well, up to rounding.
    let csv = run_paper("pol.rnn", &["--method", "dopri5", "--rtol", "1e-10", "--sample", "0.1"]);
    let t = csv.t();
    assert_rel("y2", &t, &csv.col("y2"), |t| 10.0 * t, 1e-12);
    assert_rel("y3", &t, &csv.col("y3"), |t| 50.0 * t * t, 1e-12);
}
