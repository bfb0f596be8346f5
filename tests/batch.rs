//! Batched stepping (`exec::Batch`, `rnnc run --sweep`): every lane of a batch must give, bit for
//! bit, what a single run of its bind gives, whether the lanes run side by side in the lane
//! kernel or one by one; errors name the lane.

mod common;

use common::{compile, rnnc, unwrapped, write_temp};
use rnnc::exec::{BackendKind, Batch, Engine, EngineOptions, InputSource, SimOptions};
use rnnc::ir::{Bound, Circuit, Override};
use rnnc::solve::Method;

/// Two sine pairs with non-unit, param-dependent weights and weak couplings between the pairs,
/// of different delays: the lane kernel's kind of circuit.
const PAIRS: &str = "
circuit pairs {
  param w = 1.0; param s = 0.999; param k = 0.01;
  var a0(0.1) = 0.0; var b0(0.1) = 1.0; var a1(0.137) = 0.6; var b1(0.137) = -0.8;
  a0 := s * a0 + w * b0 + k * a1;
  b0 := -w * a0 + s * b0 - 0.003 * b1;
  a1 := 0.998 * a1 + 1.5 * b1 - k * b0;
  b1 := -1.5 * a1 + 0.998 * b1 + 0.002 * a0;
}
";

/// Samples of one run: (t, every neuron's value).
type Rows = Vec<(f64, Vec<f64>)>;

fn single(c: &Circuit, b: &Bound, opts: &EngineOptions, sim: &SimOptions) -> Rows {
    let mut e = Engine::new(c, b, InputSource::defaults(c, b), opts);
    let mut rows = Vec::new();
    e.simulate(sim, |t, v| {
        rows.push((t, v.to_vec()));
        Ok(())
    })
    .map(|_| rows)
    .unwrap_or_else(|e| panic!("single run failed: {e}"))
}

fn batched(c: &Circuit, binds: &[Bound], opts: &EngineOptions, sim: &SimOptions) -> (bool, Vec<Rows>) {
    let mut batch = Batch::new(c, binds, &InputSource::defaults(c, &binds[0]), opts);
    assert_eq!(batch.lanes(), binds.len());
    let mut lanes: Vec<Rows> = vec![Vec::new(); binds.len()];
    batch
        .simulate(sim, |t, lane, v| {
            lanes[lane].push((t, v.to_vec()));
            Ok(())
        })
        .unwrap_or_else(|e| panic!("batch failed in lane {}: {}", e.lane, e.error));
    (batch.is_wide(), lanes)
}

/// Binds of `c`, one per entry of `sets` (param or neuron name, value).
fn binds(c: &Circuit, sets: &[Vec<(&str, f64)>]) -> Vec<Bound> {
    sets.iter()
        .map(|s| {
            let s: Vec<(String, f64)> = s.iter().map(|(n, v)| (n.to_string(), *v)).collect();
            let o: Vec<Override> = rnnc::sema::overrides(c, &s).expect("known names");
            c.bind(&o).expect("binds")
        })
        .collect()
}

#[track_caller]
fn assert_bitwise(lanes: &[Rows], c: &Circuit, b: &[Bound], opts: &EngineOptions, sim: &SimOptions, what: &str) {
    for (lane, (rows, bind)) in lanes.iter().zip(b).enumerate() {
        let alone = single(c, bind, opts, sim);
        assert_eq!(rows.len(), alone.len(), "{what}, lane {lane}: sample counts");
        for ((t, v), (ta, va)) in rows.iter().zip(&alone) {
            assert_eq!(t, ta, "{what}, lane {lane}: sample times");
            for (i, (x, y)) in v.iter().zip(va).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{what}, lane {lane}, t = {t}, neuron {i}: batch {x:e}, alone {y:e}"
                );
            }
        }
    }
}

/// Six lanes (one group of eight, two lanes idle): different weights and initial states.
fn six_lanes(c: &Circuit) -> Vec<Bound> {
    binds(
        c,
        &[
            vec![],
            vec![("w", 0.5)],
            vec![("w", 2.0), ("s", 0.99)],
            vec![("k", -0.05), ("a1", 0.1)],
            vec![("w", 1.25), ("b0", -0.3)],
            vec![("s", 1.0), ("k", 0.0)],
        ],
    )
}

#[test]
fn lanes_run_side_by_side_and_match_their_single_runs_bit_for_bit() {
    let c = compile(PAIRS);
    let b = six_lanes(&c);
    // A sample interval that is not a whole number of steps: every sample ends on a shortened
    // landing step, which the kernel must take like the single stepper.
    for method in [Method::Rk4, Method::Euler] {
        let sim = SimOptions { duration: 2.0, dt: Some(1e-3), sample: 0.0125, method };
        let opts = EngineOptions::new(BackendKind::Jit, method);
        let (wide, lanes) = batched(&c, &b, &opts, &sim);
        assert!(wide, "{method:?}: the circuit is pure table rows, so the lane kernel runs it");
        assert_bitwise(&lanes, &c, &b, &opts, &sim, &format!("{method:?}"));
        // Three lanes: one narrow group of four, one lane idle.
        let (wide, narrow) = batched(&c, &b[..3], &opts, &sim);
        assert!(wide);
        assert_bitwise(&narrow, &c, &b[..3], &opts, &sim, &format!("{method:?}, 3 lanes"));
        // And against the reference interpreter (the JIT's contract).
        let interp = EngineOptions::new(BackendKind::Interp, method);
        assert_bitwise(&lanes, &c, &b, &interp, &sim, &format!("{method:?} against the interpreter"));
    }
    // The lanes moved apart: a kernel that ran lane 0 everywhere would fail the above, but so
    // check it plainly.
    let sim = SimOptions { duration: 1.0, dt: Some(1e-3), sample: 1.0, method: Method::Rk4 };
    let (_, lanes) = batched(&c, &b, &EngineOptions::default(), &sim);
    let ends: Vec<f64> = lanes.iter().map(|r| r.last().map_or(f64::NAN, |(_, v)| v[0])).collect();
    for i in 0..ends.len() {
        for j in 0..i {
            assert_ne!(ends[i], ends[j], "lanes {i} and {j} ended alike: {ends:?}");
        }
    }
}

#[test]
fn the_benchmark_family_batched_matches_its_single_runs() {
    let c = compile(&rnnc::bench_family::sparse_family(100, 3));
    let inits: Vec<Vec<(&str, f64)>> = ["a_0", "b_3", "a_10", "b_49", "a_7", "a_20", "b_1", "a_33", "b_2"]
        .iter()
        .enumerate()
        .map(|(k, &n)| vec![(n, 0.1 * k as f64 - 0.4)])
        .collect();
    let b = binds(&c, &inits);
    let sim = SimOptions { duration: 0.5, dt: Some(1e-3), sample: 0.05, method: Method::Rk4 };
    let opts = EngineOptions::default();
    let (wide, lanes) = batched(&c, &b, &opts, &sim);
    assert!(wide);
    assert_bitwise(&lanes, &c, &b, &opts, &sim, "sparse_family(100)");
}

#[test]
fn a_held_neuron_reads_its_own_lanes_initial_value() {
    // A dead neuron without an equation keeps its initial value: the kernel's lanes observe it
    // from their binds.
    let src = "
circuit held {
  var h(0) = 0.5;
  var a(0.2) = 0.0; var b(0.2) = 1.0;
  a := 0.99 * a + b;
  b := -a + 0.99 * b;
}
";
    let c = compile(src);
    let b = binds(&c, &[vec![], vec![("h", -2.0)], vec![("h", 7.0), ("a", 0.3)]]);
    let sim = SimOptions { duration: 1.0, dt: Some(1e-3), sample: 0.1, method: Method::Rk4 };
    let opts = EngineOptions::default();
    let (wide, lanes) = batched(&c, &b, &opts, &sim);
    assert!(wide);
    assert_bitwise(&lanes, &c, &b, &opts, &sim, "held neuron");
    let h = c.neuron("h").expect("h");
    assert_eq!(lanes[2].last().map(|(_, v)| v[h]), Some(7.0));
}

#[test]
fn circuits_outside_the_kernel_run_lane_by_lane_with_the_same_results() {
    // A product (a cable), a builtin, a dead neuron and an input: none of them table rows.
    let src = "
@two_way circuit gated {
  param g = 1.0;
  input u = 0.5;
  var x(0.2) = 0.1; var y(0.3) = 0.0;
  var z(0) = 0;
  z := tanh(g * x) * u;
  x := x + 0.5 * y - z * y;
  y := -x + 0.9 * y;
}
";
    let c = compile(src);
    let b = binds(&c, &[vec![], vec![("g", 3.0)], vec![("x", -1.0)]]);
    for (backend, method) in [
        (BackendKind::Jit, Method::Rk4),
        (BackendKind::Jit, Method::Euler),
        (BackendKind::Interp, Method::Rk4),
        (BackendKind::Jit, Method::Dopri5 { rtol: 1e-8, atol: 1e-10 }),
    ] {
        let sim = SimOptions { duration: 1.0, dt: Some(0.01), sample: 0.05, method };
        let opts = EngineOptions::new(backend, method);
        let (wide, lanes) = batched(&c, &b, &opts, &sim);
        assert!(!wide, "{method:?}: not a circuit of table rows");
        assert_bitwise(&lanes, &c, &b, &opts, &sim, &format!("{backend:?} {method:?}"));
    }
    // The kernel runs pure circuits only on the fixed-step methods.
    let c = compile(PAIRS);
    let b = six_lanes(&c);
    let m = Method::Dopri5 { rtol: 1e-8, atol: 1e-10 };
    let sim = SimOptions { duration: 0.5, dt: Some(0.01), sample: 0.1, method: m };
    let opts = EngineOptions::new(BackendKind::Jit, m);
    let (wide, lanes) = batched(&c, &b, &opts, &sim);
    assert!(!wide);
    assert_bitwise(&lanes, &c, &b, &opts, &sim, "dopri5");
}

#[test]
fn euler_onto_a_unit_delay_matches_its_single_run() {
    // dt = eps: Euler's unit delay takes the right-hand side exactly, which the kernel leaves
    // to the lanes' own engines; the other lane (eps 0.137) is stepped by them too then.
    let c = compile(PAIRS);
    let b = six_lanes(&c);
    let sim = SimOptions { duration: 3.0, dt: Some(0.1), sample: 0.3, method: Method::Euler };
    let opts = EngineOptions::new(BackendKind::Jit, Method::Euler);
    let (wide, lanes) = batched(&c, &b, &opts, &sim);
    assert!(wide);
    assert_bitwise(&lanes, &c, &b, &opts, &sim, "Euler at dt = eps");
}

#[test]
fn a_diverging_lane_is_named() {
    let c = compile(PAIRS);
    // Lane 2's self weight 3 makes its first pair grow as e^(20 t): past f64 within 40 s.
    let b = binds(&c, &[vec![], vec![("w", 0.5)], vec![("s", 3.0)], vec![]]);
    let sim = SimOptions { duration: 60.0, dt: Some(1e-3), sample: 1.0, method: Method::Rk4 };
    let mut batch = Batch::new(&c, &b, &InputSource::defaults(&c, &b[0]), &EngineOptions::default());
    assert!(batch.is_wide());
    let err = batch.simulate(&sim, |_, _, _| Ok(())).expect_err("lane 2 diverges");
    assert_eq!(err.lane, 2);
    let msg = err.error.to_string();
    assert!(msg.contains("a0") || msg.contains("b0"), "names the neuron: {msg}");
}

#[test]
fn a_diverging_lane_among_many_is_named_with_its_single_runs_error() {
    let c = compile(PAIRS);
    // 11 lanes: two groups of eight, the second padded; lane 9 diverges, in the second group.
    let mut sets: Vec<Vec<(&str, f64)>> = (0..11).map(|l| vec![("w", 1.0 + 0.01 * l as f64)]).collect();
    sets[9] = vec![("s", 3.0)];
    let b = binds(&c, &sets);
    let sim = SimOptions { duration: 60.0, dt: Some(1e-3), sample: 60.0, method: Method::Rk4 };
    let mut batch = Batch::new(&c, &b, &InputSource::defaults(&c, &b[0]), &EngineOptions::default());
    assert!(batch.is_wide());
    let err = batch.simulate(&sim, |_, _, _| Ok(())).expect_err("lane 9 diverges");
    assert_eq!(err.lane, 9);
    let mut alone = Engine::new(&c, &b[9], InputSource::defaults(&c, &b[9]), &EngineOptions::default());
    let single = alone.simulate(&sim, |_, _| Ok(())).expect_err("alone, it diverges too");
    assert_eq!(err.error.to_string(), single.to_string());
}

#[test]
fn rnnc_run_sweep_writes_a_row_per_copy_and_sample() {
    let path = write_temp("sweep_pairs.rnn", PAIRS);
    let p = path.to_str().expect("utf-8 path");
    let out =
        rnnc(&["run", p, "--duration", "0.1", "--sample", "0.05", "--sweep", "w=0.5:1.5:3", "--sweep", "a1=0:1:2"]);
    assert!(out.status.success(), "{}", unwrapped(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,w,a1(0),a0,b0,a1,b1", "{text}");
    // 3 samples times 6 copies, the first sweep slowest.
    assert_eq!(lines.len(), 1 + 3 * 6, "{text}");
    let lead: Vec<(&str, &str, &str)> = lines[1..7]
        .iter()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0], f[1], f[2])
        })
        .collect();
    assert_eq!(
        lead,
        [
            ("0.0", "0.5", "0.0"),
            ("0.0", "0.5", "1.0"),
            ("0.0", "1.0", "0.0"),
            ("0.0", "1.0", "1.0"),
            ("0.0", "1.5", "0.0"),
            ("0.0", "1.5", "1.0")
        ]
    );
    // Each row is that copy's single run (`--set`), to the digit.
    for (k, (w, a1)) in [("0.5", "0.0"), ("1.0", "1.0"), ("1.5", "1.0")].iter().enumerate() {
        let alone = rnnc(&[
            "run",
            p,
            "--duration",
            "0.1",
            "--sample",
            "0.05",
            "--set",
            &format!("w={w}"),
            "--set",
            &format!("a1={a1}"),
        ]);
        assert!(alone.status.success());
        let alone = String::from_utf8_lossy(&alone.stdout).to_string();
        let last = alone.lines().last().expect("rows");
        let copy = [0, 3, 5][k];
        let row = lines[1 + 2 * 6 + copy];
        let (t, rest) = last.split_once(',').expect("t");
        assert_eq!(row, format!("{t},{w},{a1},{rest}"), "copy {copy}");
    }
    common::remove_temp(&path);
}

#[test]
fn bad_sweeps_are_diagnosed() {
    let path = write_temp("sweep_bad.rnn", PAIRS);
    let p = path.to_str().expect("utf-8 path");
    for (args, says) in [
        (vec!["--sweep", "w=0:1"], "expected NAME=A:B:N"),
        (vec!["--sweep", "w=0:1:0"], "N must be a whole number from 1 to"),
        (vec!["--sweep", "w=0:x:3"], "`x` is not a number"),
        (vec!["--sweep", "ww=0:1:3"], "ww"),
        (vec!["--sweep", "w=0:1:1000", "--sweep", "s=0:1:101"], "more than 100000 copies"),
        (vec!["--sweep", "w=0:1:100001"], "N must be a whole number from 1 to 100000"),
        (vec!["--sweep", "w=0:1:2", "--robot", "hoap1"], "cannot be used with"),
    ] {
        let mut a = vec!["run", p, "--duration", "0.01"];
        a.extend(&args);
        let out = rnnc(&a);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(matches!(out.status.code(), Some(1) | Some(2)), "{args:?}: {:?}", out.status);
        let err = unwrapped(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    common::remove_temp(&path);
    // A copy whose bind fails (a delay swept to 0 would make the neuron dead) is the bind's
    // diagnostic, pointing at the declaration.
    let path = write_temp("sweep_bind.rnn", "circuit lag { param tau = 0.1; var y(tau) = 0.0; y := 1.0; }\n");
    let out = rnnc(&["run", path.to_str().expect("utf-8 path"), "--sweep", "tau=0:0.2:3"]);
    assert_eq!(out.status.code(), Some(1));
    let err = unwrapped(&out.stderr);
    assert!(err.contains("rnnc::bind") && err.contains("sweep_bind.rnn:1:"), "{err}");
    assert!(err.contains("in the sweep's copy 0, tau = 0.0"), "{err}");
    common::remove_temp(&path);
}
