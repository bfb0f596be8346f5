//! Problems of the Test Set for IVP Solvers (F. Mazzia and F. Iavernaro, University of Bari,
//! release 2.4; the problems of Hairer & Wanner, "Solving Ordinary Differential Equations II",
//! §IV.10) written as circuits (`tests/ivp/*.rnn`) and run through the `rnnc` binary, both
//! back-ends, against the Test Set's published reference solutions; and the integrator whose
//! increment is far below its state's rounding (issue 17). Also the guards of adaptive runs:
//! no step-count limit, an automatic first step, and a typed error when the steps never end.
//!
//! The references are the `solut`/`hiressol` routines of the Test Set's `rober.f`, `hires.f` and
//! `vdpol.f`: "computed using double precision RADAU" (Robertson, Van der Pol: on an Alphaserver
//! DS20E; HIRES: RADAU5 on a Cray C90) with `uround = 1.01e-19` and `rtol = atol = h0 = 1.1e-18`.

mod common;

use common::{Csv, rnnc, run_both};

fn circuit(name: &str) -> String {
    format!("{}/tests/ivp/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// The last CSV row of `rnnc run FILE ARGS...` (both back-ends, which must agree), without `t`.
fn end_state(file: &str, args: &[&str]) -> Vec<f64> {
    let path = circuit(file);
    let out = run_both(&[&["run", path.as_str()], args].concat());
    assert!(out.status.success(), "{file} {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let csv = Csv::parse(&String::from_utf8_lossy(&out.stdout));
    csv.rows.last().expect("at least one row")[1..].to_vec()
}

/// The largest error of `got` against `want` relative to each component's size.
fn max_rel_error(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter().zip(want).map(|(g, w)| ((g - w) / w).abs()).fold(0.0, f64::max)
}

/// Robertson at t = 1e11 (Test Set, rober.f), digits as published.
#[allow(clippy::excessive_precision)]
const ROBERTSON: [f64; 3] = [0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050];

/// HIRES at t = 321.8122 (Test Set, hires.f).
const HIRES: [f64; 8] = [
    0.7371312573325668e-3,
    0.1442485726316185e-3,
    0.5888729740967575e-4,
    0.1175651343283149e-2,
    0.2386356198831331e-2,
    0.6238968252742796e-2,
    0.2849998395185769e-2,
    0.2850001604814231e-2,
];

/// Van der Pol, eps = 1e-6 (mu = 1000), at t = 2 (Test Set, vdpol.f).
const VDPOL: [f64; 2] = [0.1706167732170483e+01, -0.8928097010247975e+00];

#[test]
fn robertson_keeps_its_mass_to_1e11() {
    // rtol 1e-8, atol 1e-14, no --dt: the first step is chosen automatically. Evaluated as
    // (rhs - y) / eps, y3 := y3 + 3e7 y2^2 lost its increments and mass: y3 came out
    // 0.99999970238 (2.8e-7 short).
    let y = end_state(
        "robertson.rnn",
        &["--method", "rodas4", "--rtol", "1e-8", "--atol", "1e-14", "--duration", "1e11", "--sample", "1e11"],
    );
    assert!((y[2] - ROBERTSON[2]).abs() <= 1e-8, "y3 = {} vs {}", y[2], ROBERTSON[2]);
    let mass = y[0] + y[1] + y[2];
    assert!((mass - 1.0).abs() <= 1e-13, "y1 + y2 + y3 = {mass:e}, off by {:e}", mass - 1.0);
    // The small species too, relative to their size (measured: 2.4e-8 for both).
    assert!(((y[0] - ROBERTSON[0]) / ROBERTSON[0]).abs() <= 1e-6, "y1 = {:e}", y[0]);
    assert!(((y[1] - ROBERTSON[1]) / ROBERTSON[1]).abs() <= 1e-6, "y2 = {:e}", y[1]);
}

#[test]
fn hires_matches_the_reference() {
    let args = ["--rtol", "1e-10", "--atol", "1e-14", "--duration", "321.8122", "--sample", "321.8122"];
    // Measured: 5.9e-13 (rodas4) and 4.6e-11 (dopri5).
    for (method, tol) in [("rodas4", 1e-10), ("dopri5", 1e-9)] {
        let y = end_state("hires.rnn", &[&["--method", method], &args[..]].concat());
        let e = max_rel_error(&y, &HIRES);
        assert!(e <= tol, "{method}: largest relative error {e:e}\n{y:?}");
    }
}

#[test]
fn van_der_pol_at_mu_1000_matches_the_reference() {
    // Stiff (eps = 1e-6 on y2): rodas4 only.
    let y = end_state(
        "vdpol.rnn",
        &["--method", "rodas4", "--rtol", "1e-9", "--atol", "1e-9", "--duration", "2", "--sample", "2"],
    );
    let e = max_rel_error(&y, &VDPOL);
    // Measured: 4.5e-11.
    assert!(e <= 1e-8, "largest relative error {e:e}: {y:?}");
}

#[test]
fn an_increment_below_the_rounding_of_the_state_is_kept() {
    // eps y' = 1e-17 from y = 1: y(1e6) = 1 + 1e-11 = 1.00000000001.
    for method in ["rodas4", "dopri5"] {
        let y = end_state("tiny.rnn", &["--method", method, "--duration", "1e6", "--sample", "1e6"]);
        assert!((y[0] - 1.00000000001).abs() <= 1e-15, "{method}: y = {} ({:e} off)", y[0], y[0] - 1.00000000001);
    }
}

#[test]
fn euler_at_dt_equal_to_eps_is_still_an_exact_unit_delay() {
    // The rhs itself is the next value: 1 + 1e-17 rounds to 1 (a discrete-time integrator of
    // that increment really does not move), and `z := x` copies x without `z + (x - z)` rounding.
    let y = end_state("tiny.rnn", &["--method", "euler", "--dt", "1", "--duration", "100", "--sample", "100"]);
    assert_eq!(y, [1.0]);
    let path = common::write_temp(
        "delay.rnn",
        "circuit delay { var x(0.5) = 0.1; var z(0.5) = 0.7; x := 1.1 * x + 0.3; z := x; }",
    );
    let out = run_both(&["run", path.to_str().unwrap(), "--method", "euler", "--dt", "0.5", "--duration", "5"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = Csv::parse(&String::from_utf8_lossy(&out.stdout));
    let (mut x, mut z) = (0.1f64, 0.7f64);
    for row in &csv.rows {
        assert_eq!((row[1].to_bits(), row[2].to_bits()), (x.to_bits(), z.to_bits()), "t = {}", row[0]);
        (x, z) = (1.1 * x + 0.3, x);
    }
    assert_eq!(csv.rows.len(), 11);
    common::remove_temp(&path);
}

#[test]
fn adaptive_runs_are_not_refused_for_their_length() {
    // No --dt and no --sample: the first step is automatic and about 10,000 rows are printed.
    let path = circuit("tiny.rnn");
    let out = rnnc(&["run", &path, "--method", "rodas4", "--duration", "1e11"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = Csv::parse(&String::from_utf8_lossy(&out.stdout));
    assert_eq!(csv.rows.len(), 10_001);
    let last = csv.rows.last().unwrap();
    assert_eq!(last[0], 1e11);
    // Some 10,000 steps, each rounded to the state: within 1e-11 (a lost increment is 1e-6).
    assert!((last[1] - (1.0 + 1e-6)).abs() <= 1e-11, "y(1e11) = {}", last[1]);
    // A fixed-step method over the same span would take 1e14 steps: refused.
    let out = rnnc(&["run", &path, "--method", "rk4", "--duration", "1e11"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("rnnc::too_long"));
    // Rows are still bounded for adaptive methods.
    let out = rnnc(&["run", &path, "--method", "dopri5", "--duration", "1e11", "--sample", "1e-3"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("rnnc::too_long") && err.contains("rows"), "{err}");
}

#[test]
fn an_explicit_method_on_a_stiff_problem_stops_with_a_diagnostic() {
    // dopri5 on Robertson is held at its stability limit (steps of about 1e-3 over 1e11): it
    // would never finish. It stops after a million steps between two samples and says why.
    let path = circuit("robertson.rnn");
    let out = rnnc(&["run", &path, "--method", "dopri5", "--duration", "1e11", "--sample", "1e11"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("1000000 steps between two samples"), "{err}");
    assert!(err.contains("rodas4"), "{err}");
}
