//! The semantics of the language (docs/language.md), observed through `rnnc run`: dead neurons,
//! holding neurons, params and `--set`, instances, input ports, lags, cables, builtins, the
//! one-way rule, exact unit delays, divergence and the number format of the CSV.
//!
//! Expected values are analytic (or exact recurrences computed here); where it helps, a test
//! also computes what a wrong semantics would give and checks the output is far from it.

mod common;

use common::{Csv, check, remove_temp, rnnc, run_both, run_csv, write_temp};

/// Asserts |a - b| <= tol for every row, naming the column and time of the first failure.
fn assert_close(csv: &Csv, col: &str, exact: impl Fn(f64) -> f64, tol: f64) {
    for (t, v) in csv.t().into_iter().zip(csv.col(col)) {
        let e = exact(t);
        assert!((v - e).abs() <= tol, "{col} at t = {t}: {v} vs exact {e} (diff {:e}, tol {tol:e})", (v - e).abs());
    }
}

/// The exact RK4 solution of the lag `eps V' + V = a` from `v0` at step `h`: each step
/// multiplies `V - a` by the RK4 stability polynomial R(-h/eps). Time t is step round(t/h).
/// RK4's own truncation error for this lag is up to `|v0 - a| (h/eps)^4 / 120 * t/eps` (5e-13
/// at eps = 0.2, h = 1e-3), so rnnc is compared with this recurrence, not the exponential.
fn rk4_lag(a: f64, v0: f64, eps: f64, h: f64) -> impl Fn(f64) -> f64 {
    let z = -h / eps;
    let r = 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
    move |t: f64| a + (v0 - a) * r.powi((t / h).round() as i32)
}

/// Largest |col - f(t)| over all rows.
fn max_dev(csv: &Csv, col: &str, f: impl Fn(f64) -> f64) -> f64 {
    csv.t().into_iter().zip(csv.col(col)).map(|(t, v)| (v - f(t)).abs()).fold(0.0, f64::max)
}

/// Runs `rnnc run <src> args...` expecting failure; returns (exit code, stderr).
fn run_fail(src: &str, args: &[&str]) -> (Option<i32>, String) {
    let path = write_temp("fail.rnn", src);
    let out = run_both(&[&["run", path.to_str().unwrap()], args].concat());
    remove_temp(&path);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

// ---------------------------------------------------------------------------------------------
// Dead neurons
// ---------------------------------------------------------------------------------------------

/// A chain of dead neurons declared in the reverse of their dependency order, fed by a state
/// neuron s = 2 e^{-t}, and a state neuron z driven by the chain.
const DEAD_CHAIN: &str = "
circuit c {
  var d(0);
  var b(0);
  var a(0);
  var s(1) = 2;
  var z(0.5) = 0;
  d := b + 1;
  b := a * 2;
  a := s + 3;
  s := 0;
  z := a;
}
";

#[test]
fn dead_neurons_are_computed_in_dependency_order() {
    let csv = run_csv(DEAD_CHAIN, &["--duration", "3", "--dt", "1e-3", "--sample", "0.01"]);
    assert_eq!(csv.header, ["t", "d", "b", "a", "s", "z"]);
    // At t = 0 already: a = 5, b = 10, d = 11. Evaluating in declaration order with the
    // defaults (0) would give d = 1, b = 0.
    assert_eq!(csv.rows[0], [0.0, 11.0, 10.0, 5.0, 2.0, 0.0]);
    let (d, b, a, s) = (csv.col("d"), csv.col("b"), csv.col("a"), csv.col("s"));
    for k in 0..csv.rows.len() {
        // The same operations on the printed s: bit for bit.
        assert_eq!(a[k], s[k] + 3.0, "row {k}");
        assert_eq!(b[k], a[k] * 2.0, "row {k}");
        assert_eq!(d[k], b[k] + 1.0, "row {k}");
    }
    assert_close(&csv, "s", |t| 2.0 * (-t).exp(), 1e-12);
    assert_close(&csv, "d", |t| 2.0 * (2.0 * (-t).exp() + 3.0) + 1.0, 1e-11);
}

#[test]
fn a_dead_neuron_driven_by_a_state_neuron_drives_another_state_neuron() {
    // 0.5 z' + z = a = 3 + 2 e^{-t}, z(0) = 0  =>  z = 3 + 4 e^{-t} - 7 e^{-2t}.
    let csv = run_csv(DEAD_CHAIN, &["--duration", "5", "--dt", "1e-3", "--sample", "0.01"]);
    let z = |t: f64| 3.0 + 4.0 * (-t).exp() - 7.0 * (-2.0 * t).exp();
    assert_close(&csv, "z", z, 1e-11);
    // Power: if z saw a frozen a(0) = 5, z would be 5 (1 - e^{-2t}).
    assert!(max_dev(&csv, "z", |t| 5.0 * (1.0 - (-2.0 * t).exp())) > 0.5);
}

#[test]
fn a_cycle_of_dead_neurons_is_an_algebraic_loop() {
    let out = check("circuit l {\n  var a(0);\n  var b(0);\n  a := b + 1;\n  b := 2 * a;\n}\n");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("loop") && err.contains("`a`") && err.contains("`b`"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Holding, params, --set
// ---------------------------------------------------------------------------------------------

const PARAMS: &str = "
circuit p {
  param a = 2;
  param b = a * 3;
  param tau = 0.5;
  var y(tau) = a;
  var q(0);
  var k(0) = 2.5;
  var h(0.3) = 4.5;
  q := b + a;
  y := b;
}
";

#[test]
fn a_neuron_without_an_equation_holds_its_value() {
    for method in ["euler", "rk4", "dopri5"] {
        let csv = run_csv(PARAMS, &["--method", method, "--dt", "0.01"]);
        assert_eq!(csv.rows.len(), 1001, "{method}");
        assert!(csv.col("h").iter().all(|&v| v == 4.5), "{method}: h moved");
        assert!(csv.col("k").iter().all(|&v| v == 2.5), "{method}: dead k moved");
    }
    let csv = run_csv(PARAMS, &["--set", "h=-1.25", "--set", "k=3", "--duration", "1"]);
    assert!(csv.col("h").iter().all(|&v| v == -1.25));
    assert!(csv.col("k").iter().all(|&v| v == 3.0));
}

#[test]
fn params_and_set() {
    let args = ["--duration", "3", "--dt", "1e-3", "--sample", "0.01"];
    // Defaults: b = 6, q = 8, 0.5 y' + y = 6 from y(0) = 2.
    let csv = run_csv(PARAMS, &args);
    assert!(csv.col("q").iter().all(|&v| v == 8.0));
    assert_close(&csv, "y", rk4_lag(6.0, 2.0, 0.5, 1e-3), 1e-13);
    assert_close(&csv, "y", |t| 6.0 - 4.0 * (-2.0 * t).exp(), 1e-12);

    // --set a=4: the derived param b = 12 and the initial value y(0) = a follow.
    let csv = run_csv(PARAMS, &[&args[..], &["--set", "a=4"]].concat());
    assert!(csv.col("q").iter().all(|&v| v == 16.0));
    assert_close(&csv, "y", rk4_lag(12.0, 4.0, 0.5, 1e-3), 1e-13);

    // --set tau: the delay is a param too.
    let csv = run_csv(PARAMS, &[&args[..], &["--set", "tau=0.25"]].concat());
    assert_close(&csv, "y", rk4_lag(6.0, 2.0, 0.25, 1e-3), 1e-13);
    assert_close(&csv, "y", |t| 6.0 - 4.0 * (-4.0 * t).exp(), 4e-12);

    // --set NEURON=VALUE sets its initial value only.
    let csv = run_csv(PARAMS, &[&args[..], &["--set", "y=1"]].concat());
    assert_eq!(csv.col("y")[0], 1.0);
    assert_close(&csv, "y", rk4_lag(6.0, 1.0, 0.5, 1e-3), 1e-13);

    // An unknown name is a user error (exit 1) that lists the params.
    let (code, err) = run_fail(PARAMS, &["--set", "nope=1"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("nope") && err.contains("`tau`"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Instances
// ---------------------------------------------------------------------------------------------

const INSTANCES: &str = "
circuit child {
  param k = 1;
  input u;
  var y(0);
  var z(1) = 0;
  y := k * u;
  z := y;
}
circuit top {
  param g = 2;
  var a(0) = 0;
  inst c = child(k = 3 * g);
  var b(0);
  inst osc = sine(omega = 10, amp = 2);
  a := 1;
  c.u := a + 1;
  b := c.y + c.z;
}
";

#[test]
fn instances_with_params_and_dotted_names() {
    let args = ["--duration", "1", "--dt", "1e-3", "--sample", "0.01"];
    let csv = run_csv(INSTANCES, &args);
    // Declaration order, instance members dotted at the inst's position.
    assert_eq!(csv.header, ["t", "a", "c.u", "c.y", "c.z", "b", "osc.y1", "osc.y2"]);
    // c.u = a + 1 = 2, c.y = k u with k = 3 g = 6, c.z' = c.y - c.z.
    assert!(csv.col("c.u").iter().all(|&v| v == 2.0));
    assert!(csv.col("c.y").iter().all(|&v| v == 12.0));
    assert_close(&csv, "c.z", |t| 12.0 * (1.0 - (-t).exp()), 1e-12);
    assert_close(&csv, "b", |t| 12.0 + 12.0 * (1.0 - (-t).exp()), 1e-12);
    // stdlib sine with params: 2 sin(10 t); rk4 at h = 1e-3 has phase error 8.3e-10 by t = 1.
    assert_close(&csv, "osc.y1", |t| 2.0 * (10.0 * t).sin(), 2e-9);
    assert_close(&csv, "osc.y2", |t| 2.0 * (10.0 * t).cos(), 2e-9);

    // The outer param reaches the instance's argument; a dotted --set reaches its param.
    let csv = run_csv(INSTANCES, &[&args[..], &["--set", "g=0.5"]].concat());
    assert!(csv.col("c.y").iter().all(|&v| v == 3.0));
    let csv = run_csv(INSTANCES, &[&args[..], &["--set", "c.k=10", "--set", "c.z=4"]].concat());
    assert!(csv.col("c.y").iter().all(|&v| v == 20.0));
    assert_close(&csv, "c.z", |t| 20.0 - 16.0 * (-t).exp(), 1e-12);

    // The child alone, with its input port from the command line.
    let csv = run_csv(INSTANCES, &[&args[..], &["--circuit", "child", "--input", "u=0.5"]].concat());
    assert_eq!(csv.header, ["t", "u", "y", "z"]);
    assert!(csv.col("y").iter().all(|&v| v == 0.5));
}

// ---------------------------------------------------------------------------------------------
// Input ports
// ---------------------------------------------------------------------------------------------

const PORTS: &str = "
circuit c {
  input u = 5;
  input w;
  var y(0);
  y := u + 10 * w;
}
";

#[test]
fn input_ports_from_input_flags_and_defaults() {
    let csv = run_csv(PORTS, &["--duration", "1", "--sample", "0.1"]);
    assert_eq!(csv.header, ["t", "u", "w", "y"]);
    assert!(csv.rows.iter().all(|r| r[1..] == [5.0, 0.0, 5.0]), "defaults: u = 5, w = 0");
    let csv = run_csv(PORTS, &["--duration", "1", "--sample", "0.1", "--input", "w=0.25", "--input", "u=-1"]);
    assert!(csv.rows.iter().all(|r| r[1..] == [-1.0, 0.25, 1.5]), "{:?}", csv.rows);
    // A port that does not exist is a user error.
    let (code, err) = run_fail(PORTS, &["--input", "zz=1"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("zz"), "{err}");
}

#[test]
fn input_ports_from_a_csv_interpolate_linearly_and_hold_beyond_the_ends() {
    let series = write_temp("in.csv", "t,u,w\n0.5,0,2\n1.5,10,1\n3.5,0,-1\n");
    let file = series.to_str().unwrap();
    let csv = run_csv(PORTS, &["--duration", "5", "--sample", "0.25", "--inputs", file]);
    remove_temp(&series);
    let u = |t: f64| match t {
        t if t <= 0.5 => 0.0,
        t if t <= 1.5 => 10.0 * (t - 0.5),
        t if t <= 3.5 => 10.0 - 5.0 * (t - 1.5),
        _ => 0.0,
    };
    let w = |t: f64| match t {
        t if t <= 0.5 => 2.0,
        t if t <= 1.5 => 2.0 - (t - 0.5),
        t if t <= 3.5 => 1.0 - (t - 1.5),
        _ => -1.0,
    };
    assert_eq!(csv.rows.len(), 21);
    assert_close(&csv, "u", u, 1e-12);
    assert_close(&csv, "w", w, 1e-12);
    assert_close(&csv, "y", |t| u(t) + 10.0 * w(t), 1e-11);
    // Spot values: before the first row, between rows, at a row, after the last.
    let at = |t: f64| csv.rows.iter().find(|r| (r[0] - t).abs() < 1e-9).unwrap().clone();
    assert_eq!(at(0.25)[1..3], [0.0, 2.0]);
    assert_eq!(at(1.0)[1..3], [5.0, 1.5]);
    assert_eq!(at(1.5)[1..3], [10.0, 1.0]);
    assert_eq!(at(2.5)[1..3], [5.0, 0.0]);
    assert_eq!(at(5.0)[1..3], [0.0, -1.0]);

    // A port missing from the CSV keeps its default; an unknown column is an error.
    let series = write_temp("in.csv", "t,w\n0,1\n");
    let csv = run_csv(PORTS, &["--duration", "1", "--inputs", series.to_str().unwrap()]);
    remove_temp(&series);
    assert!(csv.col("u").iter().all(|&v| v == 5.0));
    let series = write_temp("in.csv", "t,zz\n0,1\n");
    let (code, err) = run_fail(PORTS, &["--inputs", series.to_str().unwrap()]);
    remove_temp(&series);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("zz"), "{err}");
}

#[test]
fn an_input_driven_lag_integrates_the_interpolated_input() {
    // u ramps from 0 to 1 over [0, 1] and then holds: y(0.5) follows u through 1/(1 + s/2).
    let series = write_temp("ramp.csv", "t,u\n0,0\n1,1\n");
    let src = "circuit r { input u; var y(0.5) = 0; y := u; }";
    let csv =
        run_csv(src, &["--duration", "3", "--dt", "1e-3", "--sample", "0.01", "--inputs", series.to_str().unwrap()]);
    remove_temp(&series);
    // Ramp response: y = t - 0.5 (1 - e^{-2t}) up to t = 1, then relaxes to 1.
    let y1 = 1.0 - 0.5 * (1.0 - (-2.0f64).exp());
    let y = |t: f64| {
        if t <= 1.0 { t - 0.5 * (1.0 - (-2.0 * t).exp()) } else { 1.0 + (y1 - 1.0) * (-2.0 * (t - 1.0)).exp() }
    };
    // The ramp's kink at t = 1 falls on a step boundary, so RK4 stays accurate.
    assert_close(&csv, "y", y, 1e-10);
}

// ---------------------------------------------------------------------------------------------
// Lags and cables
// ---------------------------------------------------------------------------------------------

#[test]
fn first_order_lag_matches_one_minus_exp() {
    let src = "circuit lag { var y(0.5) = 0; input u = 1; var v(0.2) = 0; y := 1; v := u; }";
    let csv = run_csv(src, &["--method", "rk4", "--dt", "1e-3", "--sample", "0.01", "--input", "u=2"]);
    assert_close(&csv, "y", |t| 1.0 - (-t / 0.5).exp(), 1e-13);
    // Against the exponential: RK4's bound 2 (h/eps)^4/120 max(t/eps e^{-t/eps}) = 3.8e-12.
    assert_close(&csv, "v", |t| 2.0 * (1.0 - (-t / 0.2).exp()), 4e-12);
    assert_close(&csv, "y", rk4_lag(1.0, 0.0, 0.5, 1e-3), 1e-13);
    assert_close(&csv, "v", rk4_lag(2.0, 0.0, 0.2, 1e-3), 1e-13);
    // Power: with eps in place of 1/eps, y = 1 - e^{-0.5 t}; without the -V term y = 2t.
    assert!(max_dev(&csv, "y", |t| 1.0 - (-0.5 * t).exp()) > 0.3);
    assert!(max_dev(&csv, "y", |t| 2.0 * t) > 1.0);
}

/// m = 1 - e^{-t} modulates y's self-wire: 0.5 y' + y = (1 + 0.5 m) y, so y' = m y and
/// y = exp(t - 1 + e^{-t}); x reads the same modulated wire instantly (a dead neuron).
const CABLE: &str = "
circuit cab {
  var m(1) = 0;
  var y(0.5) = 1;
  var x(0);
  m := 1;
  y := (1.0 + 0.5 * m) * y;
  x := (1.0 + 0.5 * m) * y;
}
";

#[test]
fn cable_modulation_matches_the_analytic_solution() {
    let csv = run_csv(CABLE, &["--duration", "4", "--dt", "1e-3", "--sample", "0.01"]);
    let y = |t: f64| (t - 1.0 + (-t).exp()).exp();
    let x = |t: f64| (1.0 + 0.5 * (1.0 - (-t).exp())) * y(t);
    for (k, t) in csv.t().into_iter().enumerate() {
        let (yv, xv) = (csv.col("y")[k], csv.col("x")[k]);
        assert!((yv / y(t) - 1.0).abs() <= 1e-11, "y at t = {t}: {yv} vs {}", y(t));
        assert!((xv / x(t) - 1.0).abs() <= 1e-11, "x at t = {t}: {xv} vs {}", x(t));
    }
    // Power: a constant coefficient (the cable ignored, m = 0) would hold y = 1.
    assert!(max_dev(&csv, "y", |_| 1.0) > 10.0);
}

#[test]
fn two_way_attribute_lifts_the_cable_check() {
    let body = "circuit g {\n  var x(1) = 1;\n  var m(1) = 0.5;\n  x := m * x;\n  m := x;\n}\n";
    let out = check(body);
    assert_eq!(out.status.code(), Some(1), "two-way product must be rejected");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`m`") && err.contains("`x`") && err.contains("two_way"), "{err}");
    // The diagnostic points at the source (file:line:col).
    assert!(err.contains(":4:"), "{err}");

    let lifted = format!("@two_way\n{body}");
    let out = check(&lifted);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // And it runs: x' = m x - x, m' = x - m from (1, 0.5); x + ... compare with a fine Euler.
    let csv = run_csv(&lifted, &["--duration", "1", "--dt", "1e-3", "--sample", "0.5"]);
    let (mut x, mut m) = (1.0f64, 0.5f64);
    let h = 1e-5;
    for _ in 0..100_000 {
        (x, m) = (x + h * (m * x - x), m + h * (x - m));
    }
    let last = csv.rows.last().unwrap();
    assert!((last[1] - x).abs() < 1e-4 && (last[2] - m).abs() < 1e-4, "{last:?} vs ({x}, {m})");
}

// ---------------------------------------------------------------------------------------------
// Builtins
// ---------------------------------------------------------------------------------------------

const BUILTINS: &str = "
circuit b {
  input x;
  var a(0); var s(0); var ab(0); var e(0); var st(0); var mn(0); var mx(0); var cl(0);
  a := tanh(x);
  s := sigmoid(x);
  ab := abs(x);
  e := exp(x);
  st := step(x);
  mn := min(x, 0.5);
  mx := max(x, 0.5);
  cl := clamp(x, -1, 1);
}
";

#[test]
fn builtins_through_dead_neurons() {
    let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1e-300);
    for x in [-3.0, -2.0, -1.0, -0.5, 0.0, 0.25, 0.5, 0.7, 1.0, 2.5] {
        let set = format!("x={x}");
        let csv = run_csv(BUILTINS, &["--duration", "0", "--input", &set]);
        let r = &csv.rows[0];
        assert_eq!(csv.header, ["t", "x", "a", "s", "ab", "e", "st", "mn", "mx", "cl"]);
        assert_eq!(r[1], x);
        assert!(close(r[2], x.tanh()), "tanh({x}) = {}", r[2]);
        assert!(close(r[3], 1.0 / (1.0 + (-x).exp())), "sigmoid({x}) = {}", r[3]);
        assert_eq!(r[4], x.abs(), "abs({x})");
        assert!(close(r[5], x.exp()), "exp({x}) = {}", r[5]);
        assert_eq!(r[6], if x >= 0.0 { 1.0 } else { 0.0 }, "step({x})");
        assert_eq!(r[7], x.min(0.5), "min({x}, 0.5)");
        assert_eq!(r[8], x.max(0.5), "max({x}, 0.5)");
        assert_eq!(r[9], x.clamp(-1.0, 1.0), "clamp({x}, -1, 1)");
    }
}

#[test]
fn builtins_follow_a_time_varying_input() {
    // x sweeps -2..2 over [0, 4]; every sample must track the builtins of the interpolated x.
    let series = write_temp("sweep.csv", "t,x\n0,-2\n4,2\n");
    let csv = run_csv(BUILTINS, &["--duration", "4", "--sample", "0.125", "--inputs", series.to_str().unwrap()]);
    remove_temp(&series);
    for r in &csv.rows {
        let x = r[1];
        assert!((x - (r[0] - 2.0)).abs() < 1e-12, "x at t = {}", r[0]);
        assert_eq!(r[6], if x >= 0.0 { 1.0 } else { 0.0 });
        assert_eq!(r[9], x.clamp(-1.0, 1.0));
        assert!((r[2] - x.tanh()).abs() < 1e-15);
    }
}

// ---------------------------------------------------------------------------------------------
// Discrete time: Euler with dt = eps is an exact unit delay
// ---------------------------------------------------------------------------------------------

#[test]
fn a_three_neuron_delay_line_shifts_its_input_by_exactly_one_two_three_steps() {
    let src = "
circuit dl {
  param h = 0.1;
  input u;
  var d1(h) = 0;
  var d2(h) = 0;
  var d3(h) = 0;
  d1 := u;
  d2 := d1;
  d3 := d2;
}
";
    // Irregular, non-integer samples at the grid times k*h (written as the f64 the run uses).
    let n = 40;
    let v: Vec<f64> = (0..n).map(|k| 3.1 * (1.7 * k as f64).sin() + 0.013 * k as f64).collect();
    let mut text = String::from("t,u\n");
    for (k, vk) in v.iter().enumerate() {
        text.push_str(&format!("{:?},{vk:?}\n", k as f64 * 0.1));
    }
    let series = write_temp("seq.csv", &text);
    let duration = format!("{:?}", (n - 1) as f64 * 0.1);
    let csv = run_csv(
        src,
        &["--method", "euler", "--dt", "0.1", "--duration", &duration, "--inputs", series.to_str().unwrap()],
    );
    remove_temp(&series);
    assert_eq!(csv.rows.len(), n);
    let (u, d) = (csv.col("u"), [csv.col("d1"), csv.col("d2"), csv.col("d3")]);
    for k in 0..n {
        assert_eq!(u[k].to_bits(), v[k].to_bits(), "u at step {k}: {} vs {}", u[k], v[k]);
        for (j, dj) in d.iter().enumerate() {
            let lag = j + 1;
            let want = if k >= lag { v[k - lag] } else { 0.0 };
            assert_eq!(dj[k].to_bits(), want.to_bits(), "d{lag} at step {k}: {} vs {want}", dj[k]);
        }
    }
    // Power: the relaxation form d + (u - d) rounds differently on these values, so the bit
    // comparison above tells an exact copy from it.
    let mut naive = [0.0f64; 3];
    let mut differs = false;
    for &vk in &v[..n - 1] {
        let rhs = [vk, naive[0], naive[1]];
        for (d, r) in naive.iter_mut().zip(rhs) {
            *d += r - *d;
        }
        differs |= naive[0] != vk;
    }
    assert!(differs, "the input sequence does not exercise rounding");
}

#[test]
fn stdlib_delay_is_a_unit_delay_chain_too() {
    let src = "circuit top { var clock(1) = 0; clock := clock + 1; inst dl = delay(h = 0.01); dl.u := clock; }";
    let csv = run_csv(src, &["--method", "euler", "--dt", "0.01", "--duration", "1"]);
    // clock' = 1 exactly on the grid (clock[k] = k*0.01 up to rounding of the sum).
    let (c, d3, d8) = (csv.col("clock"), csv.col("dl.d3"), csv.col("dl.d8"));
    for k in 0..c.len() {
        assert_eq!(d3[k], if k >= 3 { c[k - 3] } else { 0.0 }, "step {k}");
        assert_eq!(d8[k], if k >= 8 { c[k - 8] } else { 0.0 }, "step {k}");
    }
}

// ---------------------------------------------------------------------------------------------
// Divergence
// ---------------------------------------------------------------------------------------------

/// Parses the number after "at t = " in a diagnostic.
fn time_in(err: &str) -> f64 {
    let at = err.find("at t = ").unwrap_or_else(|| panic!("no time in {err}")) + "at t = ".len();
    let num: String =
        err[at..].chars().take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+')).collect();
    num.trim_end_matches('.').parse().unwrap_or_else(|e| panic!("bad time {num:?} in {err}: {e}"))
}

#[test]
fn divergence_names_the_neuron_and_the_time() {
    // boom' = 990 boom: exp(990 t) overflows (> 1.8e308) at t = 709.78/990 = 0.717.
    let src = "circuit d {\n  var calm(1) = 0;\n  var boom(0.1) = 1;\n  boom := 100 * boom;\n}\n";
    for (method, lo, hi) in [("rk4", 0.70, 0.72), ("dopri5", 0.70, 0.72), ("euler", 1.02, 1.035)] {
        // Euler: boom[k] = 1.99^k, whose rhs 100*boom overflows at k = 1025 (t = 1.026) and
        // the state itself by k = 1032.
        let (code, err) = run_fail(src, &["--method", method, "--dt", "1e-3"]);
        assert_eq!(code, Some(1), "{method}: {err}");
        assert!(err.contains("`boom`") && err.contains("diverged"), "{method}: {err}");
        assert!(!err.contains("`calm`"), "{method}: {err}");
        let t = time_in(&err);
        assert!((lo..=hi).contains(&t), "{method}: diverged at t = {t}, expected in [{lo}, {hi}]");
    }
    // A dead neuron can diverge by itself: exp(boom) overflows once boom > 709.78, t ~ 0.0066.
    let src = "circuit d {\n  var boom(0.1) = 1;\n  var dd(0);\n  dd := exp(boom);\n  boom := 100 * boom;\n}\n";
    let (code, err) = run_fail(src, &["--dt", "1e-3"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("`dd`"), "{err}");
    let t = time_in(&err);
    assert!((0.006..=0.008).contains(&t), "t = {t}: {err}");
}

#[test]
fn divergence_reports_a_non_finite_value() {
    // The contract says the run stops on a non-finite value; the message should say which.
    let src = "circuit d {\n  var boom(0.1) = 1;\n  boom := 100 * boom;\n}\n";
    for method in ["euler", "rk4", "dopri5"] {
        let (_, err) = run_fail(src, &["--method", method, "--dt", "1e-3"]);
        assert!(err.contains("became inf") || err.contains("became NaN"), "{method}: {err}");
    }
}

// ---------------------------------------------------------------------------------------------
// Numbers read back exactly
// ---------------------------------------------------------------------------------------------

#[test]
fn every_csv_number_is_in_shortest_round_trip_form() {
    // Growth to ~1e8, decay through the subnormals to 0, a sine, thirds and tiny steps in t.
    let src = "
circuit nums {
  var g(1) = 1;
  var f(0.01) = 1;
  var third(0) = 0;
  var y1(0.1) = 0;
  var y2(0.1) = 1;
  g := 3 * g;
  f := 0;
  third := g / 3 + 1 / 3;
  y1 := 1.0 * y1 + 1.0 * y2;
  y2 := -1.0 * y1 + 1.0 * y2;
}
";
    let path = write_temp("nums.rnn", src);
    let out = rnnc(&["run", path.to_str().unwrap(), "--dt", "1e-3", "--sample", "3e-3"]);
    remove_temp(&path);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut fields = 0;
    let mut subnormal = false;
    for line in text.lines().skip(1) {
        for field in line.split(',') {
            let v: f64 = field.parse().unwrap_or_else(|e| panic!("{field:?}: {e}"));
            let shortest = ryu::Buffer::new().format_finite(v).to_string();
            assert!(
                field == shortest || field == format!("{v:?}"),
                "{field:?} is not the shortest round-trip form of {v:?} ({shortest})"
            );
            assert_eq!(shortest.parse::<f64>().unwrap().to_bits(), v.to_bits());
            subnormal |= v != 0.0 && v.abs() < f64::MIN_POSITIVE;
            fields += 1;
        }
    }
    assert!(fields > 10_000, "{fields}");
    assert!(subnormal, "the decay should pass through subnormal numbers");
}
