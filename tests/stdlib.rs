//! Every stdlib circuit against its analytic solution (or, for `mathieu`, an independent RK4
//! integration written here), by running the `rnnc` binary on small wrapper circuits.
//!
//! Tolerances: RK4 at dt = 1e-3 has global error O(dt^4); for a mode of rate w over time t it
//! is about t*w*(w*dt)^4/120, i.e. 1e-13..1e-9 for the rates used here. So most checks use
//! 1e-9..1e-8, far below what a wrong semantics would give (dropping the -V term, using eps
//! where 1/eps belongs, a sign error: all of these are O(1) errors).

mod common;

use common::{Csv, assert_success, check, rnnc, run_csv};

/// RK4 at dt = 1e-3, sampled every 0.01 s, for `duration` seconds.
fn rk4_args(duration: &str) -> Vec<&str> {
    vec!["--method", "rk4", "--dt", "1e-3", "--sample", "0.01", "--duration", duration]
}

/// Largest |csv[name](t) - f(t)| over all samples; NaN counts as infinite.
fn max_err(csv: &Csv, name: &str, f: impl Fn(f64) -> f64) -> f64 {
    let errs = csv.t().into_iter().zip(csv.col(name)).map(|(t, y)| (y - f(t)).abs());
    errs.map(|e| if e.is_nan() { f64::INFINITY } else { e }).fold(0.0, f64::max)
}

#[track_caller]
fn assert_close(csv: &Csv, name: &str, tol: f64, f: impl Fn(f64) -> f64) {
    assert!(csv.rows.len() > 10, "too few rows: {}", csv.rows.len());
    let e = max_err(csv, name, f);
    assert!(e <= tol, "{name}: max error {e:e} > tolerance {tol:e}");
}

/// The rows from time `t0` on.
fn after(csv: &Csv, t0: f64) -> Csv {
    let rows = csv.rows.iter().filter(|r| r[csv.index("t")] >= t0).cloned().collect();
    Csv { header: csv.header.clone(), rows }
}

/// Classical RK4 for y' = f(t, y) from t = 0; returns the states at steps 0..=steps.
fn rk4<const N: usize>(f: impl Fn(f64, &[f64; N]) -> [f64; N], y0: [f64; N], h: f64, steps: usize) -> Vec<[f64; N]> {
    let axpy = |y: &[f64; N], a: f64, k: &[f64; N]| -> [f64; N] { std::array::from_fn(|i| y[i] + a * k[i]) };
    let mut out = vec![y0];
    let mut y = y0;
    for n in 0..steps {
        let t = n as f64 * h;
        let k1 = f(t, &y);
        let k2 = f(t + h / 2.0, &axpy(&y, h / 2.0, &k1));
        let k3 = f(t + h / 2.0, &axpy(&y, h / 2.0, &k2));
        let k4 = f(t + h, &axpy(&y, h, &k3));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        out.push(y);
    }
    out
}

/// The response of `tau*z' + z = sin(w t)`, z(0) = 0.
fn lag_of_sin(tau: f64, w: f64, t: f64) -> f64 {
    let wt = w * tau;
    ((w * t).sin() - wt * (w * t).cos() + wt * (-t / tau).exp()) / (1.0 + wt * wt)
}

// ---- the library itself ----------------------------------------------------------------------

#[test]
fn every_stdlib_file_is_embedded_documented_checks_and_runs_alone() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().into_string().ok())
        .filter_map(|n| n.strip_suffix(".rnn").map(str::to_string))
        .collect();
    on_disk.sort();
    let embedded: Vec<&str> = rnnc::stdlib::FILES.iter().map(|f| f.name).collect();
    assert_eq!(on_disk, embedded);
    for f in rnnc::stdlib::FILES {
        let path = dir.join(format!("{}.rnn", f.name));
        let path = path.to_str().unwrap();
        assert!(f.source.starts_with(&format!("// {}:", f.name)), "{} lacks its doc header", f.name);
        // The gated cells multiply the states their gates are computed from: feedback by design.
        let gated = ["lstm", "gru"].contains(&f.name);
        assert_eq!(
            f.source.contains("@two_way"),
            gated,
            "{}: only the gated cells opt out of the one-way rule",
            f.name
        );
        assert_success(&rnnc(&["check", path]), &format!("rnnc check {path}"));
        let out = rnnc(&["run", path, "--duration", "0.1", "--dt", "1e-3"]);
        assert_success(&out, &format!("rnnc run {path}"));
    }
}

#[test]
fn stdlib_files_run_at_top_level_with_inputs_from_the_command_line() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/stdlib");
    let lag = format!("{dir}/lag.rnn");
    let mut args = vec!["run", &lag, "--input", "u=1", "--set", "tau=0.5"];
    args.extend(rk4_args("2"));
    let out = rnnc(&args);
    assert_success(&out, "rnnc run stdlib/lag.rnn");
    let csv = Csv::parse(&String::from_utf8(out.stdout).unwrap());
    assert_close(&csv, "y", 1e-9, |t| 1.0 - (-t / 0.5).exp());
}

// ---- sine ------------------------------------------------------------------------------------

#[test]
fn paper_table2_sin_circuit_is_sin_10t() {
    let src = "circuit sin { var y1(0.1) = 0.0; var y2(0.1) = 1.0;
               y1 := 1.0 * y1 + 1.0 * y2; y2 := -1.0 * y1 + 1.0 * y2; }";
    let csv = run_csv(src, &rk4_args("2"));
    // w = 10, w*dt = 0.01: phase error ~ 2*10*1e-8/120 = 1.7e-9.
    assert_close(&csv, "y1", 1e-8, |t| (10.0 * t).sin());
    assert_close(&csv, "y2", 1e-8, |t| (10.0 * t).cos());
}

#[test]
fn sine_omega_amp_phase_params() {
    // Phases beyond 2*pi and negative ones exercise the in-param sin/cos of the phase.
    for (w, amp, ph) in [(1.0, 1.0, 0.0), (3.0, 2.0, 0.7), (1.0, 0.5, -2.5), (2.0, 1.0, 7.0), (5.0, 1.5, -20.0)] {
        let src = format!("circuit t {{ inst s = sine(omega = {w}, amp = {amp}, phase = {ph}); }}");
        let csv = run_csv(&src, &rk4_args("3"));
        assert_close(&csv, "s.y1", 1e-9, |t| amp * (w * t + ph).sin());
        assert_close(&csv, "s.y2", 1e-9, |t| amp * (w * t + ph).cos());
    }
}

#[test]
fn sine_params_set_from_the_command_line() {
    let mut args = rk4_args("3");
    args.extend(["--set", "s.omega=4", "--set", "s.amp=3", "--set", "s.phase=1.2"]);
    let csv = run_csv("circuit t { inst s = sine(); }", &args);
    assert_close(&csv, "s.y1", 1e-9, |t| 3.0 * (4.0 * t + 1.2).sin());
    assert_close(&csv, "s.y2", 1e-9, |t| 3.0 * (4.0 * t + 1.2).cos());
}

#[test]
fn solver_orders_seen_through_the_sine_circuit() {
    let src = "circuit t { inst s = sine(omega = 10); }";
    let err_at = |method: &str, dt: &str| {
        let csv = run_csv(src, &["--method", method, "--dt", dt, "--sample", "0.1", "--duration", "1"]);
        max_err(&csv, "s.y1", |t| (10.0 * t).sin())
    };
    // Halving dt divides the error by 2^4 for RK4 and by 2 for Euler.
    let rk4_ratio = err_at("rk4", "0.02") / err_at("rk4", "0.01");
    assert!((13.0..19.0).contains(&rk4_ratio), "rk4 error ratio {rk4_ratio}");
    let euler_ratio = err_at("euler", "0.002") / err_at("euler", "0.001");
    assert!((1.7..2.4).contains(&euler_ratio), "euler error ratio {euler_ratio}");
}

// ---- poly ------------------------------------------------------------------------------------

#[test]
fn poly_is_rate_t_to_the_k_over_k_factorial() {
    let csv = run_csv("circuit t { inst p = poly(rate = 1.5); }", &rk4_args("2"));
    let mut fact = 1.0;
    for k in 0..=6 {
        if k > 0 {
            fact *= k as f64;
        }
        assert_close(&csv, &format!("p.p{k}"), 1e-9, |t| (1.5 * t).powi(k) / fact);
    }
}

#[test]
fn poly_weighted_sum_gives_a_trajectory() {
    // The usage example of poly.rnn: 0.1*p1 - 0.05*p2 at rate 2 is 0.2 t - 0.1 t^2.
    let src = "circuit t { inst p = poly(rate = 2); var q(0); q := 0.1 * p.p1 - 0.05 * p.p2; }";
    let csv = run_csv(src, &rk4_args("2"));
    assert_close(&csv, "q", 1e-10, |t| 0.2 * t - 0.1 * t * t);
}

#[test]
fn paper_table2_pol_circuit() {
    let src = "circuit pol { var y1(0.1) = 1.0; var y2(0.1) = 0.0; var y3(0.1) = 0.0;
               y1 := 1.0 * y1; y2 := 1.0 * y2 + 1.0 * y1; y3 := 1.0 * y3 + 1.0 * y2; }";
    let csv = run_csv(src, &rk4_args("2"));
    // RK4 is exact for polynomial solutions of degree <= 4: only rounding is left.
    assert_close(&csv, "y1", 1e-12, |_| 1.0);
    assert_close(&csv, "y2", 1e-10, |t| 10.0 * t);
    assert_close(&csv, "y3", 1e-9, |t| 50.0 * t * t);
}

// ---- lag, integrator, differentiator ---------------------------------------------------------

#[test]
fn lag_step_response() {
    let csv = run_csv("circuit t { inst l = lag(tau = 0.5); l.u := 1.0; }", &rk4_args("3"));
    assert_close(&csv, "l.y", 1e-9, |t| 1.0 - (-t / 0.5).exp());
    let csv = run_csv("circuit t { inst l = lag(tau = 0.5, y0 = 2); l.u := 1.0; }", &rk4_args("3"));
    assert_close(&csv, "l.y", 1e-9, |t| 1.0 + (-t / 0.5).exp());
}

#[test]
fn lag_of_a_sine() {
    let src = "circuit t { inst s = sine(omega = 3); inst l = lag(tau = 0.2); l.u := s.y1; }";
    let csv = run_csv(src, &rk4_args("4"));
    assert_close(&csv, "l.y", 1e-9, |t| lag_of_sin(0.2, 3.0, t));
}

#[test]
fn lag_with_tau_zero_is_a_wire() {
    let src = "circuit t { inst s = sine(omega = 3); inst l = lag(tau = 0); l.u := s.y1; }";
    let csv = run_csv(src, &rk4_args("2"));
    assert_close(&csv, "l.y", 1e-9, |t| (3.0 * t).sin());
}

#[test]
fn integrator_of_constant_and_cosine() {
    let csv = run_csv("circuit t { inst i = integrator(k = 2, y0 = 1); i.u := 1; }", &rk4_args("3"));
    assert_close(&csv, "i.y", 1e-10, |t| 1.0 + 2.0 * t);
    let src = "circuit t { inst s = sine(omega = 3); inst i = integrator(k = 2, y0 = 1); i.u := s.y2; }";
    let csv = run_csv(src, &rk4_args("3"));
    assert_close(&csv, "i.y", 1e-9, |t| 1.0 + 2.0 * (3.0 * t).sin() / 3.0);
}

#[test]
fn differentiator_of_ramp_and_sine() {
    // A ramp r = t from a unit-delay integrator of 1.
    let src = "circuit t { var r(1) = 0; r := r + 1; inst d = differentiator(tau = 0.05); d.u := r; }";
    let csv = run_csv(src, &rk4_args("1"));
    assert_close(&csv, "d.y", 1e-8, |t| 1.0 - (-t / 0.05).exp());
    // Exactly z' = (u - z)/tau, with z the lag of u.
    let src = "circuit t { inst s = sine(omega = 2); inst d = differentiator(tau = 0.05); d.u := s.y1; }";
    let csv = run_csv(src, &rk4_args("3"));
    assert_close(&csv, "d.y", 1e-8, |t| ((2.0 * t).sin() - lag_of_sin(0.05, 2.0, t)) / 0.05);
}

#[test]
fn differentiator_approaches_the_derivative_for_small_tau() {
    let src = "circuit t { inst s = sine(omega = 2); inst d = differentiator(tau = 0.002); d.u := s.y1; }";
    let csv = run_csv(src, &["--dt", "1e-4", "--sample", "0.01", "--duration", "2"]);
    // Y = s/(1 + tau s) U: after the start-up transient (~tau) the error is about w^2*tau = 0.008.
    assert_close(&after(&csv, 0.05), "d.y", 0.02, |t| 2.0 * (2.0 * t).cos());
}

// ---- delay -----------------------------------------------------------------------------------

/// A counter c[n] = n (Euler with dt = eps adds exactly 1 per step) drives an integer sequence
/// into the delay line.
fn delay_src(h: &str) -> String {
    format!(
        "circuit t {{ var c({h}) = 0; c := c + 1;
         inst dl = delay(h = {h}); dl.u := (c - 4) * (c - 4) - 2 * c; }}"
    )
}

#[test]
fn delay_line_is_bit_exact_under_euler_with_dt_h() {
    let csv = run_csv(&delay_src("0.125"), &["--method", "euler", "--dt", "0.125", "--duration", "5"]);
    assert_eq!(csv.rows.len(), 41);
    let (c, u) = (csv.col("c"), csv.col("dl.u"));
    for n in 0..c.len() {
        assert_eq!(c[n], n as f64);
        assert_eq!(u[n], (n as f64 - 4.0).powi(2) - 2.0 * n as f64);
    }
    for k in 1..=8 {
        let d = csv.col(&format!("dl.d{k}"));
        for n in 0..d.len() {
            let want = if n >= k { u[n - k] } else { 0.0 };
            assert_eq!(d[n], want, "d{k}[{n}]");
        }
    }
}

#[test]
fn delay_line_with_a_non_dyadic_step() {
    // dt = h = 0.01 is not a power of two: each stage is a shift up to a rounding or two.
    let csv = run_csv(&delay_src("0.01"), &["--method", "euler", "--dt", "0.01", "--duration", "0.4"]);
    let u = csv.col("dl.u");
    for k in 1..=8 {
        let d = csv.col(&format!("dl.d{k}"));
        for n in k..d.len() {
            assert!((d[n] - u[n - k]).abs() <= 1e-12 * u[n - k].abs().max(1.0), "d{k}[{n}]");
        }
    }
}

// ---- controllers -----------------------------------------------------------------------------

/// pd/pid driven open loop: ref = t, x = 0.5, so e = t - 0.5.
fn controller_open_loop(inst: &str) -> Csv {
    let src = format!("circuit t {{ var r(1) = 0; r := r + 1; inst c = {inst}; c.ref := r; c.x := 0.5; }}");
    run_csv(&src, &rk4_args("2"))
}

/// de/dt through the filter, (e - z)/tau, for e = a + b t and z(0) = 0: a/tau at t = 0.
fn filtered_derivative(a: f64, b: f64, tau: f64, t: f64) -> f64 {
    b + (a / tau - b) * (-t / tau).exp()
}

#[test]
fn pd_open_loop_on_a_ramp_error() {
    let csv = controller_open_loop("pd(kp = 2, kd = 0.3, tau = 0.05)");
    assert_close(&csv, "c.u", 1e-8, |t| 2.0 * (t - 0.5) + 0.3 * filtered_derivative(-0.5, 1.0, 0.05, t));
}

#[test]
fn pid_open_loop_on_a_ramp_error() {
    let csv = controller_open_loop("pid(kp = 2, ki = 1.5, kd = 0.3, tau = 0.05)");
    assert_close(&csv, "c.u", 1e-8, |t| {
        2.0 * (t - 0.5) + 1.5 * (t * t / 2.0 - 0.5 * t) + 0.3 * filtered_derivative(-0.5, 1.0, 0.05, t)
    });
}

/// pid closed around the plant x' = u, unit step reference.
fn pid_loop(args: &str) -> Csv {
    let src = format!("circuit t {{ inst c = pid({args}); var x(1) = 0; x := x + c.u; c.ref := 1; c.x := x; }}");
    run_csv(&src, &rk4_args("5"))
}

#[test]
fn pi_closed_loop_on_an_integrator_plant() {
    // e'' + 3 e' + 2 e = 0, e(0) = 1, e'(0) = -3: e = 2 exp(-2t) - exp(-t).
    let csv = pid_loop("kp = 3, ki = 2");
    assert_close(&csv, "x", 1e-9, |t| 1.0 - 2.0 * (-2.0 * t).exp() + (-t).exp());
}

#[test]
fn pid_closed_loop_matches_a_direct_integration() {
    let (kp, ki, kd, tau) = (3.0, 2.0, 0.5, 0.05);
    let csv = pid_loop("kp = 3, ki = 2, kd = 0.5, tau = 0.05");
    // State [x, integral of e, derivative filter z].
    let h = 1e-4;
    let reference = rk4(
        |_, &[x, ie, z]: &[f64; 3]| {
            let e = 1.0 - x;
            [kp * e + ki * ie + kd * (e - z) / tau, e, (e - z) / tau]
        },
        [0.0; 3],
        h,
        50_000,
    );
    assert_close(&csv, "x", 1e-8, |t| reference[(t / h).round() as usize][0]);
}

// ---- threshold, play, switch -----------------------------------------------------------------

#[test]
fn threshold_switches_when_the_ramp_crosses_theta() {
    // theta between two samples (dt = sample = 1e-3), so rounding of the ramp cannot matter.
    let src = "circuit t { var r(1) = 0; r := r + 1; inst th = threshold(theta = 0.7005); th.u := r; }";
    let csv = run_csv(src, &["--method", "rk4", "--dt", "1e-3", "--duration", "1.5"]);
    for (t, y) in csv.t().into_iter().zip(csv.col("th.y")) {
        assert_eq!(y, if t < 0.7005 { 0.0 } else { 1.0 }, "t = {t}");
    }
    // step(0) = 1: the threshold is reached at equality.
    let csv = run_csv("circuit t { inst th = threshold(theta = 0.5); th.u := 0.5; }", &rk4_args("0.1"));
    assert!(csv.col("th.y").iter().all(|&y| y == 1.0));
}

#[test]
fn play_is_a_dead_zone() {
    let src = "circuit t { inst s = sine(amp = 2); inst p = play(w = 0.5); p.u := s.y1; }";
    let csv = run_csv(src, &rk4_args("7"));
    assert_close(&csv, "p.y", 1e-9, |t| {
        let u = 2.0 * t.sin();
        u - u.clamp(-0.5, 0.5)
    });
    for (u, y) in csv.col("p.u").into_iter().zip(csv.col("p.y")) {
        if u.abs() <= 0.5 {
            assert_eq!(y, 0.0, "inside the play, u = {u}");
        }
    }
}

#[test]
fn switch_gates_and_scales_a_wire() {
    let src = "circuit t {
        var r(1) = 0; r := r + 1;
        inst osc = sine(omega = 2);
        inst on = threshold(theta = 1.0005); on.u := r;
        inst g = switch(); g.s := on.y; g.x := osc.y1;
        inst m = switch(); m.s := r; m.x := osc.y1;
    }";
    let csv = run_csv(src, &rk4_args("3"));
    assert_close(&csv, "g.y", 1e-9, |t| if t < 1.0005 { 0.0 } else { (2.0 * t).sin() });
    // A variable coefficient: y = t*sin(2t).
    assert_close(&csv, "m.y", 1e-9, |t| t * (2.0 * t).sin());
}

// ---- mathieu ---------------------------------------------------------------------------------

/// Direct RK4 of th'' = -w0^2 (1 + h cos(2 w0 t)) th, th(0) = 1, th'(0) = 0, step 1e-4.
fn mathieu_reference(w0: f64, h: f64, duration: f64) -> (f64, Vec<[f64; 2]>) {
    let dt = 1e-4;
    let f = |t: f64, &[th, dth]: &[f64; 2]| [dth, -w0 * w0 * (1.0 + h * (2.0 * w0 * t).cos()) * th];
    (dt, rk4(f, [1.0, 0.0], dt, (duration / dt).round() as usize))
}

#[test]
fn mathieu_matches_an_independent_integration() {
    let (w0, h) = (2.0, 0.3);
    let csv = run_csv("circuit t { inst m = mathieu(w0 = 2, h = 0.3); }", &rk4_args("10"));
    let (dt, reference) = mathieu_reference(w0, h, 10.0);
    let at = |t: f64| reference[(t / dt).round() as usize];
    // th grows to ~4.5 by t = 10; the circuit's RK4 error is ~1e-10 of that.
    assert_close(&csv, "m.th", 1e-7, |t| at(t)[0]);
    assert_close(&csv, "m.v", 1e-7, |t| at(t)[1] / w0);
    assert_close(&csv, "m.pc", 1e-9, |t| (2.0 * w0 * t).cos());
}

#[test]
fn mathieu_pump_fed_back_from_the_swing_is_a_two_way_cable() {
    // Why the pump is a separate upper layer: let it read th and the cable pc depends on v.
    let src = rnnc::stdlib::get("mathieu").unwrap().source.replace("pc := -1.0 * ps", "pc := -1.0 * ps + th");
    let out = check(&src);
    assert!(!out.status.success(), "a fed-back pump must be rejected");
    assert!(String::from_utf8_lossy(&out.stderr).contains("two-way"));
    let out = check(&src.replace("circuit mathieu", "@two_way circuit mathieu"));
    assert_success(&out, "rnnc check on the @two_way variant");
}

#[test]
fn mathieu_without_pump_is_a_cosine() {
    let csv = run_csv("circuit t { inst m = mathieu(w0 = 3, h = 0); }", &rk4_args("5"));
    assert_close(&csv, "m.th", 1e-9, |t| (3.0 * t).cos());
    assert_close(&csv, "m.v", 1e-9, |t| -(3.0 * t).sin());
}

#[test]
fn mathieu_grows_in_the_first_resonance_tongue() {
    // Pumping at 2*w0: Floquet exponent h*w0/4 (0.0999 exactly for w0 = 2, h = 0.2).
    let (w0, h, duration) = (2.0, 0.2, 40.0);
    let csv = run_csv("circuit t { inst m = mathieu(w0 = 2, h = 0.2); }", &rk4_args("40"));
    let (t, th) = (csv.t(), csv.col("m.th"));
    // |th| is exp(mu t) times a function of period pi/w0; compare maxima over such windows.
    let window = std::f64::consts::PI / w0;
    let peak = |from: f64| {
        t.iter().zip(&th).filter(|(t, _)| (from..=from + window).contains(*t)).map(|(_, y)| y.abs()).fold(0.0, f64::max)
    };
    let (early, late) = (10.0, duration - window);
    let mu = (peak(late) / peak(early)).ln() / (late - early);
    let theory = h * w0 / 4.0;
    assert!((mu - theory).abs() < 0.1 * theory, "growth rate {mu}, theory {theory}");
    assert!(peak(late) > 20.0, "th only reached {}", peak(late));
}
