//! The implicit method (Rodas4) on stiff circuits: large steps that match closed-form solutions
//! (or Dopri5 at a tight tolerance), far fewer evaluations than Dopri5, explicit RK4 diverging at
//! the same step, and `rnnc run`'s stability warning.
//!
//! `cargo test --test implicit -- --nocapture` prints the work counters compared.

mod common;

use common::{Csv, assert_success, compile, remove_temp, rnnc, write_temp};
use rnnc::exec::jit::Jit;
use rnnc::exec::{Backend, BackendKind, ConstInputs, Engine, EngineOptions, InputSource, Inputs, Interp, SeriesInputs};
use rnnc::exec::{SimError, SimOptions, simulate};
use rnnc::ir::Circuit;
use rnnc::solve::{Method, Rhs, Stats, Stepper};

/// A 1 ms smoothing lag driven by a 1 s oscillator: `s = sin(w t)`, `c = cos(w t)` with
/// w = 2 pi, and `0.001 lag' + lag = s`.
const LAG: &str = "
circuit stiff {
    param w = 6.283185307179586;
    var s(1 / w) = 0.0;
    var c(1 / w) = 1.0;
    var lag(0.001) = 1.0;
    s := 1.0 * s + 1.0 * c;
    c := -1.0 * s + 1.0 * c;
    lag := s;
}
";

const W: f64 = std::f64::consts::TAU;
const EPS_LAG: f64 = 0.001;

/// The closed form of `LAG`'s lag neuron: steady state plus the decaying transient from 1.
fn lag_exact(t: f64) -> f64 {
    let we = W * EPS_LAG;
    let d = 1.0 + we * we;
    let steady = ((W * t).sin() - we * (W * t).cos()) / d;
    let b = -we / d;
    steady + (1.0 - b) * (-t / EPS_LAG).exp()
}

/// A linear system with eps ratio 1e6: `fast` (1 µs) follows `slow`, which relaxes toward
/// `-fast` (eps 1): `1e-6 x' = y - x`, `y' = -x - y` (plus a constant drive 0.5 on x).
const RATIO: &str = "
circuit ratio {
    var x(1e-6) = 1.0;
    var y(1) = 1.0;
    x := y + 0.5;
    y := -x;
}
";

/// The closed form of `RATIO` by the eigenvectors of its 2x2 matrix: z' = A z + g.
fn ratio_exact(t: f64) -> [f64; 2] {
    let e: f64 = 1e-6;
    let a: [[f64; 2]; 2] = [[-1.0 / e, 1.0 / e], [-1.0, -1.0]];
    let g = [0.5 / e, 0.0];
    // Fixed point z* = -A^-1 g.
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let zs = [-(a[1][1] * g[0] - a[0][1] * g[1]) / det, -(-a[1][0] * g[0] + a[0][0] * g[1]) / det];
    let tr = a[0][0] + a[1][1];
    let disc = (tr * tr / 4.0 - det).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
    // Eigenvectors (a01, l - a00).
    let v1 = [a[0][1], l1 - a[0][0]];
    let v2 = [a[0][1], l2 - a[0][0]];
    let r = [1.0 - zs[0], 1.0 - zs[1]];
    let vdet = v1[0] * v2[1] - v2[0] * v1[1];
    let c1 = (r[0] * v2[1] - v2[0] * r[1]) / vdet;
    let c2 = (v1[0] * r[1] - r[0] * v1[1]) / vdet;
    let (e1, e2) = ((l1 * t).exp(), (l2 * t).exp());
    [zs[0] + c1 * v1[0] * e1 + c2 * v2[0] * e2, zs[1] + c1 * v1[1] * e1 + c2 * v2[1] * e2]
}

type Rows = Vec<(f64, Vec<f64>)>;

fn run<B: Backend + ?Sized>(c: &Circuit, b: &mut B, opts: &SimOptions) -> Result<(Rows, Stats), SimError> {
    let mut rows = Vec::new();
    let stats = simulate(c, b, opts, |t, v| {
        rows.push((t, v.to_vec()));
        Ok(())
    })?;
    Ok((rows, stats))
}

fn interp(c: &Circuit) -> Interp<'_> {
    let b = c.bind(&[]).unwrap();
    Interp::new(c, &b, Box::new(ConstInputs(vec![0.0; c.inputs().len()])))
}

fn rodas4(rtol: f64, atol: f64) -> Method {
    Method::Rodas4 { rtol, atol }
}

#[test]
fn lag_circuit_at_large_steps_matches_closed_form() {
    let c = compile(LAG);
    let lag = c.neuron("lag").unwrap();
    // Samples every 0.05 s (50 lag time constants). RK4 needs steps below 2.785 ms just to be
    // stable, at least 718 steps over 2 s; Rodas4's steps follow the oscillator's accuracy.
    let opts = SimOptions { duration: 2.0, dt: Some(0.05), sample: 0.05, method: rodas4(1e-6, 1e-8) };
    let (rows, stats) = run(&c, &mut interp(&c), &opts).unwrap();
    for (t, v) in &rows {
        let e = (v[lag] - lag_exact(*t)).abs();
        assert!(e < 1e-5, "t = {t}: lag {} vs {}", v[lag], lag_exact(*t));
        assert!((v[0] - (W * t).sin()).abs() < 1e-5, "t = {t}: s");
    }
    println!("lag circuit, T = 2, rtol 1e-6: rodas4 {stats:?}");
    assert!(stats.steps < 250, "{stats:?}");
}

#[test]
fn explicit_rk4_at_the_same_step_diverges() {
    let c = compile(LAG);
    // |R(-50)| = 2.4e5 for RK4's stability polynomial: overflow within 60 steps.
    let opts = SimOptions { duration: 5.0, dt: Some(0.05), sample: 0.05, method: Method::Rk4 };
    match run(&c, &mut interp(&c), &opts) {
        Err(SimError::Diverged { neuron, .. }) => assert_eq!(neuron, "lag"),
        other => panic!("rk4 at dt = 50 eps should diverge: {:?}", other.map(|r| r.1)),
    }
    // ... while at a stable step it is fine (the lag mode is the only problem).
    let opts = SimOptions { duration: 0.2, dt: Some(0.002), sample: 0.05, method: Method::Rk4 };
    let (rows, _) = run(&c, &mut interp(&c), &opts).unwrap();
    let lag = c.neuron("lag").unwrap();
    for (t, v) in &rows {
        assert!((v[lag] - lag_exact(*t)).abs() < 1e-4, "t = {t}");
    }
}

#[test]
fn ratio_1e6_system_matches_closed_form_with_few_evaluations() {
    let c = compile(RATIO);
    let opts = SimOptions { duration: 1.0, dt: Some(1e-3), sample: 0.1, method: rodas4(1e-8, 1e-10) };
    let mut b = interp(&c);
    let mut y = b.initial_state();
    let mut stepper = Stepper::new(opts.method, 2);
    for k in 0..10 {
        let (t0, t1) = (k as f64 * 0.1, (k + 1) as f64 * 0.1);
        stepper.advance(&mut b, &mut y, t0, t1, opts.dt.unwrap()).unwrap();
        let e = ratio_exact(t1);
        assert!((y[0] - e[0]).abs() < 1e-7 && (y[1] - e[1]).abs() < 1e-7, "t = {t1}: {y:?} vs {e:?}");
    }
    let (r, lin) = (stepper.stats(), stepper.linear_stats().unwrap());

    // Dopri5 at the same tolerance: accurate too, but its step is held near 3.3 µs.
    let opts5 = SimOptions { method: Method::Dopri5 { rtol: 1e-8, atol: 1e-10 }, ..opts };
    let (rows, d) = run(&c, &mut interp(&c), &opts5).unwrap();
    let (t, v) = rows.last().unwrap();
    let e = ratio_exact(*t);
    assert!((v[0] - e[0]).abs() < 1e-6 && (v[1] - e[1]).abs() < 1e-6, "dopri5 {v:?} vs {e:?}");

    println!("eps ratio 1e6, T = 1, rtol 1e-8, atol 1e-10:");
    println!(
        "  rodas4: {} steps ({} rejected), {} rhs evaluations, {} Jacobians, {} LU factorisations (Jacobian nnz {}, LU nnz {})",
        r.steps, r.rejected, r.rhs_evals, lin.jacobians, lin.factorizations, lin.jacobian_nnz, lin.lu_nnz
    );
    println!("  dopri5: {} steps ({} rejected), {} rhs evaluations", d.steps, d.rejected, d.rhs_evals);
    assert!(r.rhs_evals + lin.jacobians < d.rhs_evals / 100, "rodas4 {r:?} {lin:?} vs dopri5 {d:?}");
}

/// A nonlinear stiff circuit: a 0.1 ms neuron through dead tanh/min/abs neurons, a driven
/// oscillator with a time-varying input. Rodas4 at a loose step must match Dopri5 at a tight
/// tolerance.
const NONLINEAR: &str = "
@two_way
circuit mix {
    input u = 0.0;
    var s(0.2) = 0.0;
    var c(0.2) = 1.0;
    var fast(1e-4) = 0.0;
    var slow(0.5) = 0.3;
    var g(0);
    var h(0);
    g := tanh(2 * s + fast * slow);
    h := min(abs(g), 0.8) + clamp(u, -0.5, 0.5);
    s := 1.0 * s + 1.0 * c;
    c := -1.0 * s + 1.0 * c;
    fast := h - 0.3 * fast * fast;
    slow := sigmoid(fast) + 0.1 * exp(-slow);
}
";

/// u = sin(3 t): the method's time derivative (inputs) matters.
struct Wave;

impl Inputs for Wave {
    fn at(&mut self, t: f64, out: &mut [f64]) {
        out[0] = (3.0 * t).sin();
    }
}

#[test]
fn nonlinear_stiff_circuit_matches_tight_dopri5() {
    let c = compile(NONLINEAR);
    let b = c.bind(&[]).unwrap();
    let base = SimOptions { duration: 2.0, dt: Some(0.01), sample: 0.1, method: Method::Rk4 };
    let opts = SimOptions { method: rodas4(1e-7, 1e-9), ..base };
    let (rows, r) = run(&c, &mut Interp::new(&c, &b, Box::new(Wave)), &opts).unwrap();
    let tight = SimOptions { method: Method::Dopri5 { rtol: 1e-11, atol: 1e-12 }, ..base };
    let (want, d) = run(&c, &mut Interp::new(&c, &b, Box::new(Wave)), &tight).unwrap();
    for ((t, v), (_, w)) in rows.iter().zip(&want) {
        for (i, (a, e)) in v.iter().zip(w).enumerate() {
            assert!((a - e).abs() < 1e-5, "t = {t}, {}: rodas4 {a} vs dopri5 {e}", c.neurons[i].name);
        }
    }
    println!("nonlinear stiff circuit (eps 1e-4 .. 0.5), T = 2:");
    println!("  rodas4 (rtol 1e-7): {} steps, {} rhs evaluations", r.steps, r.rhs_evals);
    println!("  dopri5 (rtol 1e-11): {} steps, {} rhs evaluations", d.steps, d.rhs_evals);
    assert!(r.rhs_evals * 10 < d.rhs_evals, "{r:?} vs {d:?}");
}

#[test]
fn jit_with_symbolic_jacobian_matches_interp() {
    let c = compile(NONLINEAR);
    let b = c.bind(&[]).unwrap();
    let opts = SimOptions { duration: 1.0, dt: Some(0.01), sample: 0.1, method: rodas4(1e-8, 1e-10) };
    let jit = Jit::new(&c, &b, Box::new(Wave)).expect("jit");
    assert!(jit.jacobian_pattern().is_none(), "the JIT grew its own Jacobian: test it directly");
    // The engine gives the JIT the symbolic Jacobian; `u = sin(3 t)` as a fine series for both.
    let times: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
    let wave = SeriesInputs::new(
        times.clone(),
        times.iter().map(|t| vec![(3.0 * t).sin()]).collect(),
        vec![Some(0)],
        vec![0.0],
    );
    let engine =
        |backend| Engine::new(&c, &b, InputSource::Series(wave.clone()), &EngineOptions::new(backend, opts.method));
    let mut with = engine(BackendKind::Jit);
    assert_eq!(with.backend_kind(), BackendKind::Jit);
    let (a, _) = run(&c, &mut with, &opts).unwrap();
    let (e, _) = run(&c, &mut engine(BackendKind::Interp), &opts).unwrap();
    for ((t, v), (_, w)) in a.iter().zip(&e) {
        for (x, y) in v.iter().zip(w) {
            assert!((x - y).abs() <= 1e-10 * (1.0 + y.abs()), "t = {t}: jit {x} vs interp {y}");
        }
    }
}

#[test]
fn cli_rodas4_matches_closed_form_on_both_backends() {
    let path = write_temp("stiff.rnn", LAG);
    let p = path.to_str().unwrap();
    for backend in ["jit", "interp"] {
        let out = rnnc(&[
            "run",
            p,
            "--method",
            "rodas4",
            "--dt",
            "0.05",
            "--duration",
            "1",
            "--sample",
            "0.1",
            "--rtol",
            "1e-8",
            "--atol",
            "1e-10",
            "--backend",
            backend,
        ]);
        assert_success(&out, "rnnc run --method rodas4");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("rnnc::stiff"), "no warning for the implicit method:\n{stderr}");
        let csv = Csv::parse(&String::from_utf8_lossy(&out.stdout));
        for (t, l) in csv.t().iter().zip(csv.col("lag")) {
            assert!((l - lag_exact(*t)).abs() < 1e-6, "{backend}, t = {t}: {l}");
        }
    }
    remove_temp(&path);
}

#[test]
fn cli_warns_when_explicit_step_is_unstable_and_goes_on() {
    let path = write_temp("stiff.rnn", LAG);
    let p = path.to_str().unwrap();
    // Five steps of rk4 at dt = 10 eps: the lag grows ~300x per step but stays finite.
    let out = rnnc(&["run", p, "--dt", "0.01", "--duration", "0.05"]);
    assert_success(&out, "rnnc run with rk4");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("rnnc::stiff"), "{stderr}");
    assert!(stderr.contains("`lag`") && stderr.contains("var lag(0.001)"), "points at the neuron:\n{stderr}");
    assert!(stderr.contains("use --method rodas4 or --dt <= 0.00278"), "{stderr}");
    assert_eq!(Csv::parse(&String::from_utf8_lossy(&out.stdout)).rows.len(), 6);

    // Euler's bound is 2 eps: no warning at dt = 2 eps, one just above.
    let out = rnnc(&["run", p, "--method", "euler", "--dt", "0.002", "--duration", "0.01"]);
    assert_success(&out, "euler at 2 eps");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("rnnc::stiff"));
    let out = rnnc(&["run", p, "--method", "euler", "--dt", "0.0021", "--duration", "0.01"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dt <= 0.002"));
    // A stable rk4 step: silent.
    let out = rnnc(&["run", p, "--dt", "0.0025", "--duration", "0.01"]);
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    remove_temp(&path);

    // A unit-delay circuit run with dt = eps is the exact discrete-time RNN: no warning.
    let path = write_temp(
        "rnn.rnn",
        "circuit rnn {\n    var a(0.1) = 1.0;\n    var b(0.1) = 0.0;\n    a := tanh(0.5 * b + 0.2);\n    b := a;\n}\n",
    );
    let out = rnnc(&["run", path.to_str().unwrap(), "--method", "euler", "--dt", "0.1", "--duration", "1"]);
    assert_success(&out, "unit delays");
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    remove_temp(&path);
}

#[test]
fn cli_dopri5_on_a_stiff_ratio_suggests_rodas4() {
    let path = write_temp("ratio.rnn", RATIO);
    let out = rnnc(&["run", path.to_str().unwrap(), "--method", "dopri5", "--duration", "0.001", "--sample", "0.001"]);
    assert_success(&out, "dopri5 on the ratio circuit");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("rnnc::stiff") && stderr.contains("the circuit is stiff"), "{stderr}");
    assert!(stderr.contains("--method rodas4"), "{stderr}");
    remove_temp(&path);
}
