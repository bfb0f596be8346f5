//! Gradients of circuits (issue 13 §1): the step program against the solver, BPTT against
//! central finite differences on every stdlib circuit, on seeded random circuits with dead
//! neurons, held neurons and cables, and through a delay of τ = 2; the JIT against the
//! interpreter; checkpoints, truncated BPTT and forward sensitivities against full BPTT and
//! against the delayed recurrence written out by hand; and the diagnostics of bad problems.

mod common;

use common::compile;
use rnnc::exec::{Backend, ConstInputs, Interp, ProgramBackend};
use rnnc::ir::{Circuit, NeuronId, Role};
use rnnc::learn::{Bptt, Checkpoints, InputRows, LearnError, Loss, MeanSquared, Problem, Rtrl, Spec, Truncated, Wrt};
use rnnc::solve::{Method, Stepper};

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
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// Every param and every trainable initial value (states and held neurons).
fn all_wrt(c: &Circuit) -> Vec<Wrt> {
    let mut w: Vec<Wrt> = (0..c.params.len()).map(Wrt::Param).collect();
    for (n, neuron) in c.neurons.iter().enumerate() {
        if neuron.role == Role::State || (neuron.role == Role::Dead && neuron.rhs.is_none()) {
            w.push(Wrt::Init(n));
        }
    }
    w
}

/// Every neuron that is not an input port.
fn non_inputs(c: &Circuit) -> Vec<NeuronId> {
    (0..c.neurons.len()).filter(|&n| c.neurons[n].role != Role::Input).collect()
}

/// Smooth input rows: input j at step k is `0.8 sin(0.07 k (j + 1) + j)`.
fn rows(c: &Circuit, steps: usize) -> InputRows {
    let w = c.inputs().len();
    let mut v = Vec::new();
    for k in 0..=steps {
        for j in 0..w {
            v.push(0.8 * (0.07 * k as f64 * (j + 1) as f64 + j as f64).sin());
        }
    }
    InputRows::new(w, v).unwrap()
}

/// Desired values at every `every`-th step, random in [-1, 1].
fn targets(n: usize, steps: usize, every: usize, seed: u64) -> MeanSquared {
    let mut rng = Rng(seed);
    MeanSquared::new((0..=steps).step_by(every).map(|k| (k, (0..n).map(|_| rng.range(-1.0, 1.0)).collect())).collect())
}

fn spec(c: &Circuit, method: Method, h: f64, backend: ProgramBackend) -> Spec {
    Spec { method, h, fixed: vec![], wrt: all_wrt(c), targets: non_inputs(c), backend }
}

/// Central differences of the loss, Richardson-extrapolated (error O(d⁴)), with a step relative
/// to each value (a delay of 1e-3 needs a far smaller step than a weight of 1).
fn finite_differences(
    b: &mut Bptt,
    theta: &[f64],
    inputs: &InputRows,
    steps: usize,
    loss: &mut MeanSquared,
) -> Vec<f64> {
    let mut central = |i: usize, d: f64| {
        let (mut up, mut down) = (theta.to_vec(), theta.to_vec());
        up[i] += d;
        down[i] -= d;
        let (eu, ed) = (b.loss(&up, inputs, steps, loss).unwrap(), b.loss(&down, inputs, steps, loss).unwrap());
        (eu - ed) / (2.0 * d)
    };
    (0..theta.len())
        .map(|i| {
            let d = 1e-4 * theta[i].abs().max(0.1);
            (4.0 * central(i, 0.5 * d) - central(i, d)) / 3.0
        })
        .collect()
}

/// The largest error of `g` against `fd`, relative to each entry, with entries below 1e-3 of the
/// largest measured against that floor.
fn worst_relative(g: &[f64], fd: &[f64]) -> f64 {
    let scale = g.iter().chain(fd).fold(0.0f64, |m, x| m.max(x.abs()));
    g.iter()
        .zip(fd)
        .map(|(a, b)| (a - b).abs() / a.abs().max(b.abs()).max(1e-3 * scale).max(1e-300))
        .fold(0.0, f64::max)
}

/// BPTT against finite differences, and the JIT against the interpreter, for one problem.
fn check_gradient(c: &Circuit, method: Method, h: f64, steps: usize, what: &str) -> Vec<f64> {
    let inputs = rows(c, steps);
    let mut grads = Vec::new();
    for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
        let p = Problem::new(c, spec(c, method, h, backend)).unwrap_or_else(|e| panic!("{what}: {e}"));
        let theta = p.theta0();
        let mut loss = targets(p.spec().targets.len(), steps, 3, 7);
        let mut b = Bptt::new(&p).unwrap();
        let ev = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
        let e = b.loss(&theta, &inputs, steps, &mut loss).unwrap();
        assert_eq!(ev.loss.to_bits(), e.to_bits(), "{what}: the gradient's loss is the forward loss");
        if backend == ProgramBackend::Interp {
            let fd = finite_differences(&mut b, &theta, &inputs, steps, &mut loss);
            let worst = worst_relative(&ev.grad, &fd);
            assert!(
                worst <= 1e-6,
                "{what} ({method:?}): worst relative error {worst:e}\n bptt {:?}\n   fd {fd:?}",
                ev.grad
            );
            assert!(ev.grad.iter().any(|g| *g != 0.0), "{what}: the gradient is all zeros");
        }
        grads.push(ev.grad);
    }
    // The JIT computes the interpreter's operations: the gradients are equal (`==`, so up to
    // the sign of a zero, which min/max ties may flip on hosts other than x86-64).
    for (i, (a, b)) in grads[0].iter().zip(&grads[1]).enumerate() {
        assert!(a == b, "{what}: interp and JIT differ at {i}: {a:e} vs {b:e}");
    }
    grads.swap_remove(0)
}

// ---- the step program is the solver's step ----------------------------------------------------

/// Records the observed values at every step.
struct Recorder(Vec<Vec<f64>>);

impl Loss for Recorder {
    fn observes(&self, _k: usize) -> bool {
        true
    }
    fn term(&mut self, _k: usize, values: &[f64], grad: &mut [f64]) -> f64 {
        self.0.push(values.to_vec());
        grad.fill(0.0);
        0.0
    }
}

/// Every neuron after each step, by the interpreter and `Stepper`, with input row k during step k.
fn solver_trajectory(c: &Circuit, method: Method, h: f64, inputs: &InputRows, steps: usize) -> Vec<Vec<f64>> {
    let b = c.bind(&[]).unwrap();
    let mut interp = Interp::new(c, &b, Box::new(ConstInputs(inputs.row(0).to_vec())));
    let mut y = interp.initial_state();
    let mut stepper = Stepper::new(method, y.len());
    let mut out = Vec::new();
    let mut all = vec![0.0; c.neurons.len()];
    for k in 0..=steps {
        interp.inputs_mut().held_mut().copy_from_slice(inputs.row(k));
        interp.observe(k as f64 * h, &y, &mut all);
        out.push(all.clone());
        if k < steps {
            let t0 = k as f64 * h;
            if stepper.advance(&mut interp, &mut y, t0, t0 + h, h).is_err() {
                break;
            }
        }
    }
    out
}

#[test]
fn the_step_program_is_the_solvers_step_bit_for_bit() {
    let mut circuits: Vec<(String, Circuit)> =
        rnnc::stdlib::FILES.iter().map(|f| (f.name.to_string(), compile(f.source))).collect();
    for seed in 1..6 {
        circuits.push((format!("random {seed}"), compile(&random_circuit(seed))));
    }
    for (name, c) in &circuits {
        let all: Vec<NeuronId> = (0..c.neurons.len()).collect();
        for (method, h) in [(Method::Euler, 0.001), (Method::Rk4, 0.002), (Method::Euler, 0.01)] {
            // The delay line at dt = h = 0.001 is exactly the unit-delay case.
            let steps = 60;
            let inputs = rows(c, steps);
            for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
                let p = Problem::new(c, Spec { method, h, fixed: vec![], wrt: vec![], targets: all.clone(), backend })
                    .unwrap();
                let mut b = Bptt::new(&p).unwrap();
                let mut rec = Recorder(Vec::new());
                let r = b.loss(&[], &inputs, steps, &mut rec);
                let want = solver_trajectory(c, method, h, &inputs, steps);
                // Euler at dt = 0.01 is unstable for the fast stdlib circuits: then both must
                // blow up at the same step.
                match r {
                    Ok(_) => assert_eq!(want.len(), steps + 1, "{name}: the solver failed"),
                    Err(LearnError::NonFinite { step, .. }) => assert_eq!(want.len(), step, "{name} {method:?} h={h}"),
                    Err(e) => panic!("{name}: {e}"),
                }
                assert_eq!(rec.0.len(), want.len(), "{name} {method:?} h={h}");
                for (k, (got, want)) in rec.0.iter().zip(&want).enumerate() {
                    let gb: Vec<u64> = got.iter().map(|v| v.to_bits()).collect();
                    let wb: Vec<u64> = want.iter().map(|v| v.to_bits()).collect();
                    assert_eq!(gb, wb, "{name} {method:?} h={h} {backend:?}: step {k}\n got {got:?}\nwant {want:?}");
                }
            }
        }
    }
}

// ---- finite differences --------------------------------------------------------------------------

/// A stdlib circuit inside a harness: each of its input ports is fed by a lag neuron (so the
/// lags' initial values are trained through the circuit's inputs too) from an input of the
/// harness.
fn harness(name: &str, source: &str) -> String {
    // Every input port, array elements one by one (`x[0]`, `x[1]`, ...).
    let alone = compile(source);
    let names: Vec<String> = alone.inputs().iter().map(|&n| alone.neurons[n].name.clone()).collect();
    let ports: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut s = String::from("circuit harness {\n");
    for (j, port) in ports.iter().enumerate() {
        s += &format!(" input u{j};\n var a{j}(0.3) = {};\n a{j} := u{j};\n", 0.2 - 0.15 * j as f64);
        let _ = port;
    }
    s += &format!(" inst c = {name}();\n");
    for (j, port) in ports.iter().enumerate() {
        s += &format!(" c.{port} := a{j};\n");
    }
    s + "}\n"
}

#[test]
fn every_stdlib_circuit_matches_finite_differences() {
    for f in rnnc::stdlib::FILES {
        let c = compile(&harness(f.name, f.source));
        let min_eps = {
            let b = c.bind(&[]).unwrap();
            c.states().iter().map(|&n| b.eps[n]).fold(f64::INFINITY, f64::min)
        };
        let h = (min_eps / 4.0).min(0.05);
        for method in [Method::Rk4, Method::Euler] {
            check_gradient(&c, method, h, 80, f.name);
        }
    }
}

/// Sums of at least 8 terms (which the JIT's programs sum from tables, as it does the gated
/// cells' gates) in dead neurons and in states, forward and in the adjoint.
#[test]
fn long_sums_match_finite_differences_and_the_jit_bit_for_bit() {
    let c = compile(
        "@two_way
        circuit wide {
            param w[8, 8] = 0.1;
            param b[8] = -0.05;
            input x[8];
            var a[8](0);
            var s[8](0.5) = 0.2;
            a[n] := tanh(b[n] + sum(j, w[j, n] * x[j]) + sum(j, w[n, j] * s[j]));
            s[n] := sum(j, w[j, n] * a[j]) - sum(j, 0.3 * a[j] * s[j]);
        }",
    );
    for method in [Method::Rk4, Method::Euler] {
        check_gradient(&c, method, 0.05, 40, "wide");
    }
}

/// A gated recurrence as a discrete-time cell (a GRU's update gate and its `z * h_prev` path,
/// whose adjoint mixes a product of two values with a layer's `weight * adjoint` terms).
#[test]
fn adjoints_that_start_with_a_product_match_finite_differences_and_the_jit_bit_for_bit() {
    let c = compile(
        "@two_way
        circuit gated {
            param U[12, 24] = 0.05;
            input x[12];
            var h_prev[12](1) = 0.1;
            var z[12](0);
            var hh[12](0);
            output h[12](0);
            z[n] := sigmoid(0.3 * x[n] + sum(j, U[j, n] * h_prev[j]));
            hh[n] := tanh(0.5 * x[n] + sum(j, U[j, 12 + n] * h_prev[j]));
            h[n] := z[n] * h_prev[n] + (1 - z[n]) * hh[n];
            h_prev[n] := h[n];
        }",
    );
    check_gradient(&c, Method::Euler, 1.0, 10, "gated");
}

/// Source of a random circuit: states (some with a param as their delay), dead neurons reading
/// states, earlier dead neurons, held neurons, the input and params, products of neurons
/// (cables) and smooth builtins.
fn random_circuit(seed: u64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let ns = 2 + rng.below(4);
    let nd = 1 + rng.below(3);
    let nh = rng.below(2) + 1;
    let mut s = String::from(
        "@two_way\ncircuit random {\n param p = 0.7;\n param q = p * 2 - 1.5;\n param r = 0.4;\n input u;\n",
    );
    for k in 0..nh {
        s += &format!(" var g{k}(0) = {:.3};\n", rng.range(-1.0, 1.0));
    }
    for i in 0..ns {
        let eps = if i == 0 { "r".to_string() } else { format!("{:.2}", rng.range(0.3, 1.2)) };
        s += &format!(" var s{i}({eps}) = {:.3};\n", rng.range(-1.0, 1.0));
    }
    for j in 0..nd {
        s += &format!(" var d{j}(0);\n");
    }
    let mut leaves: Vec<String> = (0..ns).map(|i| format!("s{i}")).chain((0..nh).map(|k| format!("g{k}"))).collect();
    leaves.extend(["u".into(), "p".into(), "q".into()]);
    for j in 0..nd {
        let e = random_expr(&mut rng, &leaves, 3);
        s += &format!(" d{j} := {e};\n");
        leaves.push(format!("d{j}"));
    }
    for i in 0..ns {
        let e = random_expr(&mut rng, &leaves, 3);
        s += &format!(" s{i} := 0.5 * s{i} + {e};\n");
    }
    s + "}\n"
}

fn random_expr(rng: &mut Rng, leaves: &[String], depth: u32) -> String {
    if depth == 0 || rng.next() < 0.25 {
        return if rng.next() < 0.2 {
            format!("{:.2}", rng.range(-1.0, 1.0))
        } else {
            leaves[rng.below(leaves.len())].clone()
        };
    }
    let a = random_expr(rng, leaves, depth - 1);
    let b = random_expr(rng, leaves, depth - 1);
    match rng.below(9) {
        0 => format!("({a} + {b})"),
        1 => format!("({a} - {b})"),
        2 => format!("({a} * {b})"),
        3 => format!("{:.2} * {a}", rng.range(-1.0, 1.0)),
        4 => format!("tanh({a})"),
        5 => format!("sigmoid({a} - {b})"),
        6 => format!("sin({a})"),
        7 => format!("({a} / (1.5 + {b} * {b}))"),
        _ => format!("-({a})"),
    }
}

#[test]
fn random_circuits_with_dead_neurons_and_cables_match_finite_differences() {
    for seed in 1..=12 {
        let src = random_circuit(seed);
        let c = compile(&src);
        assert!(!c.dead_order.is_empty());
        for (method, h) in [(Method::Rk4, 0.05), (Method::Euler, 0.02)] {
            check_gradient(&c, method, h, 60, &format!("seed {seed}\n{src}"));
        }
    }
}

// ---- a delay of τ = 2 ------------------------------------------------------------------------------

/// Seed 000 eq. 1 for one neuron with τ = 2, f = g = tanh, as a discrete-time circuit (eps = h,
/// Euler): S(t+1) = S(t) + c tanh(S(t)) + d tanh(S(t−2)) + J + b u(t). The delay is a chain of
/// two unit-delay neurons.
const DELAYED: &str = "circuit delayed {
    param c = -0.4;
    param d = 0.3;
    param j = 0.05;
    param b = 0.5;
    input u;
    var s(0.1) = 0.2;
    var d1(0.1) = 0;
    var d2(0.1) = 0;
    s := s + c * tanh(s) + d * tanh(d2) + j + b * u;
    d1 := s;
    d2 := d1;
}";

/// The same recurrence written out with an explicit buffer of past states: its loss, and its
/// gradient with respect to (c, d, j, b, S(0)) by hand-written BPTT, truncated to `window`
/// transitions back from each observed step when `window` is given.
fn delayed_by_hand(
    theta: [f64; 5],
    u: &[f64],
    steps: usize,
    loss: &MeanSquared,
    window: Option<usize>,
) -> (f64, [f64; 5]) {
    let [c, d, j, b, s0] = theta;
    let tau = 2;
    // s[t] for t = -2..=steps, with s[t] = 0 before 0 (the delay neurons start at 0).
    let at = |s: &Vec<f64>, t: isize| if t < 0 { 0.0 } else { s[t as usize] };
    let mut s = vec![s0];
    for t in 0..steps {
        let st = s[t];
        let sd = at(&s, t as isize - tau as isize);
        s.push(st + c * st.tanh() + d * sd.tanh() + j + b * u[t]);
    }
    let mut e = 0.0;
    let mut g = [0.0; 5];
    let n = loss.len() as f64;
    for (k, want) in loss.samples() {
        let k = *k;
        let r = s[k] - want[0];
        e += 0.5 * r * r / n;
        // Adjoints of s[t] for the transitions back from k.
        let first = window.map_or(0, |w| k.saturating_sub(w));
        let mut adj = vec![0.0; k + 1];
        adj[k] = r / n;
        for t in (first..k).rev() {
            // s[t+1] = s[t] + c tanh(s[t]) + d tanh(s[t-2]) + j + b u[t]
            let a = adj[t + 1];
            let st = s[t];
            let sd = at(&s, t as isize - 2);
            g[0] += a * st.tanh();
            g[1] += a * sd.tanh();
            g[2] += a;
            g[3] += a * u[t];
            adj[t] += a * (1.0 + c * (1.0 - st.tanh().powi(2)));
            if t >= 2 && t - 2 >= first {
                adj[t - 2] += a * d * (1.0 - sd.tanh().powi(2));
            }
        }
        if first == 0 {
            g[4] += adj[0];
        }
    }
    (e, g)
}

fn delayed_problem(c: &Circuit, backend: ProgramBackend) -> Problem<'_> {
    let wrt = vec![Wrt::Param(0), Wrt::Param(1), Wrt::Param(2), Wrt::Param(3), Wrt::Init(c.neuron("s").unwrap())];
    Problem::new(
        c,
        Spec { method: Method::Euler, h: 0.1, fixed: vec![], wrt, targets: vec![c.neuron("s").unwrap()], backend },
    )
    .unwrap()
}

#[test]
fn a_delay_of_two_steps_is_differentiated_through_both_paths() {
    let c = compile(DELAYED);
    let steps = 40;
    let inputs = rows(&c, steps);
    let u: Vec<f64> = (0..=steps).map(|k| inputs.row(k)[0]).collect();
    let mut loss = targets(1, steps, 1, 3);
    for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
        let p = delayed_problem(&c, backend);
        let theta = p.theta0();
        let mut b = Bptt::new(&p).unwrap();
        let ev = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
        let (e, g) = delayed_by_hand([theta[0], theta[1], theta[2], theta[3], theta[4]], &u, steps, &loss, None);
        assert!((ev.loss - e).abs() <= 1e-13 * e, "loss {} vs {e}", ev.loss);
        for (i, (a, b)) in ev.grad.iter().zip(&g).enumerate() {
            assert!((a - b).abs() <= 1e-11 * b.abs().max(1e-3), "{i}: {a} vs {b}");
        }
        // The d path matters: without it the gradient of d is 0.
        assert!(g[1].abs() > 1e-3);
        let fd = finite_differences(&mut b, &theta, &inputs, steps, &mut loss);
        assert!(worst_relative(&ev.grad, &fd) <= 1e-6, "{:?} vs {fd:?}", ev.grad);
        // Truncated: the window keeps the taps it reaches.
        for window in [0, 1, 2, 3, 5, 9] {
            let mut t = Truncated::new(&p, window).unwrap();
            let ev = t.gradient(&theta, &inputs, steps, &mut loss).unwrap();
            let (_, g) =
                delayed_by_hand([theta[0], theta[1], theta[2], theta[3], theta[4]], &u, steps, &loss, Some(window));
            for (i, (a, b)) in ev.grad.iter().zip(&g).enumerate() {
                assert!((a - b).abs() <= 1e-11 * b.abs().max(1e-3), "window {window}, {i}: {a} vs {b}");
            }
        }
    }
}

// ---- checkpoints, truncation, forward sensitivities -----------------------------------------------

#[test]
fn checkpoints_give_the_same_bits() {
    let c = compile(&random_circuit(4));
    let steps = 47;
    let inputs = rows(&c, steps);
    for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
        let p = Problem::new(&c, spec(&c, Method::Rk4, 0.05, backend)).unwrap();
        let theta = p.theta0();
        let mut loss = targets(p.spec().targets.len(), steps, 4, 11);
        let mut b = Bptt::new(&p).unwrap();
        let full = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
        assert_eq!(b.segment(), 45, "the last observed step is 44");
        for cp in
            [Checkpoints::Every(1), Checkpoints::Every(7), Checkpoints::Every(45), Checkpoints::Auto { max_bytes: 64 }]
        {
            b.set_checkpoints(cp);
            let ev = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
            assert!(b.segment() < 45 || cp == Checkpoints::Every(45), "{cp:?}");
            assert_eq!(ev, full, "{cp:?}");
        }
    }
}

#[test]
fn without_a_tape_the_forward_sweep_is_a_plain_simulation_with_the_same_numbers() {
    // Constant weights and trained initial values: the adjoint reads no forward value, so with
    // the JIT the forward sweeps are the circuit JIT's fused steps.
    let src = "circuit lin {
        input u;
        var a(0.5) = 0.3;
        var b(0.7) = -0.2;
        var d(0);
        d := 0.5 * a - 0.25 * b + u;
        a := a + b + 0.1 * d;
        b := -a + b;
    }";
    let c = compile(src);
    let steps = 50;
    let inputs = rows(&c, steps);
    let wrt = vec![Wrt::Init(c.neuron("a").unwrap()), Wrt::Init(c.neuron("b").unwrap())];
    let targets = vec![c.neuron("a").unwrap(), c.neuron("d").unwrap()];
    let mut results = Vec::new();
    for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
        for method in [Method::Euler, Method::Rk4] {
            let spec = Spec { method, h: 0.05, fixed: vec![], wrt: wrt.clone(), targets: targets.clone(), backend };
            let p = Problem::new(&c, spec).unwrap();
            let theta = p.theta0();
            let mut b = Bptt::new(&p).unwrap();
            assert_eq!(b.record_len(), 2, "only the states are recorded");
            let mut loss = targets_loss(2, steps);
            let ev = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
            let fd = finite_differences(&mut b, &theta, &inputs, steps, &mut loss);
            assert!(worst_relative(&ev.grad, &fd) <= 1e-6, "{:?} vs {fd:?}", ev.grad);
            b.set_checkpoints(Checkpoints::Every(4));
            assert_eq!(b.gradient(&theta, &inputs, steps, &mut loss).unwrap(), ev);
            results.push(ev);
        }
    }
    // Interp (the step program) and JIT (the fused simulation) agree.
    assert_eq!(results[0], results[2]);
    assert_eq!(results[1], results[3]);
}

fn targets_loss(n: usize, steps: usize) -> MeanSquared {
    targets(n, steps, 2, 13)
}

#[test]
fn truncation_to_the_whole_sequence_and_forward_sensitivities_are_bptt() {
    for seed in [2, 5, 9] {
        let c = compile(&random_circuit(seed));
        let steps = 30;
        let inputs = rows(&c, steps);
        for backend in [ProgramBackend::Interp, ProgramBackend::Jit] {
            let p = Problem::new(&c, spec(&c, Method::Rk4, 0.05, backend)).unwrap();
            let theta = p.theta0();
            let mut loss = targets(p.spec().targets.len(), steps, 2, 5);
            let full = Bptt::new(&p).unwrap().gradient(&theta, &inputs, steps, &mut loss).unwrap();
            let trunc = Truncated::new(&p, steps).unwrap().gradient(&theta, &inputs, steps, &mut loss).unwrap();
            let rtrl = Rtrl::new(&p).unwrap().gradient(&theta, &inputs, steps, &mut loss).unwrap();
            for (name, ev) in [("truncated", &trunc), ("rtrl", &rtrl)] {
                assert!((ev.loss - full.loss).abs() <= 1e-14 * full.loss, "{name}: loss");
                let worst = worst_relative(&ev.grad, &full.grad);
                assert!(worst <= 1e-10, "seed {seed} {name} {backend:?}: {worst:e}");
            }
        }
    }
}

#[test]
fn forward_sensitivities_match_finite_differences_of_the_outputs() {
    let c = compile(&random_circuit(3));
    let p = Problem::new(&c, spec(&c, Method::Euler, 0.05, ProgramBackend::Jit)).unwrap();
    let theta = p.theta0();
    let inputs = rows(&c, 20);
    let mut r = Rtrl::new(&p).unwrap();
    let observe = |r: &mut Rtrl, theta: &[f64], k: usize| -> Vec<f64> {
        r.start(theta).unwrap();
        for i in 0..k {
            r.advance(inputs.row(i)).unwrap();
        }
        r.advance(inputs.row(k)).unwrap();
        r.observed().to_vec()
    };
    let k = 17;
    observe(&mut r, &theta, k);
    let h = r.jacobian().to_vec();
    let (no, nw) = (p.spec().targets.len(), theta.len());
    for w in 0..nw {
        let d = 1e-5 * theta[w].abs().max(1.0);
        let (mut up, mut down) = (theta.clone(), theta.clone());
        up[w] += d;
        down[w] -= d;
        let (a, b) = (observe(&mut r, &up, k), observe(&mut r, &down, k));
        for o in 0..no {
            let fd = (a[o] - b[o]) / (2.0 * d);
            let an = h[o * nw + w];
            assert!(
                (an - fd).abs() <= 1e-6 * an.abs().max(fd.abs()).max(1e-4),
                "d obs {o} / d theta {w}: {an} vs {fd}"
            );
        }
    }
}

// ---- problems that cannot be differentiated ----------------------------------------------------------

#[test]
fn bad_problems_are_diagnostics() {
    let c = compile(rnnc::stdlib::get("delay").unwrap().source);
    let h = c.param("h").unwrap();
    let base = Spec {
        method: Method::Euler,
        h: 0.001,
        fixed: vec![],
        wrt: vec![Wrt::Param(h)],
        targets: vec![c.neuron("d3").unwrap()],
        backend: ProgramBackend::Interp,
    };
    let err = |s: Spec| match Problem::new(&c, s) {
        Ok(_) => panic!("accepted"),
        Err(e) => e,
    };
    // Euler at dt = eps makes the stages exact unit delays: their delay cannot be trained.
    let e = err(base.clone());
    assert!(matches!(e, LearnError::UnitDelay { .. }), "{e}");
    let d = e.to_diag(&c);
    assert_eq!(d.code, "rnnc::learn");
    assert!(d.primary().is_some() && d.help.is_some());
    // With RK4 the delay is an ordinary lag and trains.
    assert!(Problem::new(&c, Spec { method: Method::Rk4, ..base.clone() }).is_ok());
    let u = c.neuron("u").unwrap();
    assert!(matches!(err(Spec { wrt: vec![Wrt::Init(u)], ..base.clone() }), LearnError::InitUnused { .. }));
    assert!(matches!(
        err(Spec { wrt: vec![Wrt::Param(h), Wrt::Param(h)], method: Method::Rk4, ..base.clone() }),
        LearnError::Duplicate(_)
    ));
    assert!(matches!(
        err(Spec { method: Method::Dopri5 { rtol: 1e-6, atol: 1e-9 }, ..base.clone() }),
        LearnError::Method(_)
    ));
    assert!(matches!(err(Spec { h: f64::NAN, ..base.clone() }), LearnError::Step(_)));
    assert!(matches!(err(Spec { wrt: vec![Wrt::Param(99)], ..base.clone() }), LearnError::NoParam(99)));
    assert!(matches!(err(Spec { targets: vec![999], ..base.clone() }), LearnError::NoNeuron(999)));
    // Input rows that do not fit, and trained values of the wrong length.
    let p = Problem::new(&c, Spec { wrt: vec![], ..base }).unwrap();
    let mut b = Bptt::new(&p).unwrap();
    let mut loss = MeanSquared::new(vec![(3, vec![0.0])]);
    let two = InputRows::new(2, vec![0.0; 4]).unwrap();
    assert!(matches!(b.gradient(&[], &two, 5, &mut loss), Err(LearnError::InputWidth { got: 2, expected: 1 })));
    assert!(matches!(b.gradient(&[], &InputRows::none(), 5, &mut loss), Err(LearnError::InputWidth { .. })));
    assert!(matches!(b.gradient(&[1.0], &rows(&c, 5), 5, &mut loss), Err(LearnError::Theta { got: 1, expected: 0 })));
    assert!(InputRows::new(2, vec![0.0; 3]).is_err());
    // A blow-up is reported with the neuron and the step.
    let c = compile("circuit boom { param w = 3; var x(0.1) = 1; x := exp(w * x); }");
    let p = Problem::new(
        &c,
        Spec {
            method: Method::Euler,
            h: 0.1,
            fixed: vec![],
            wrt: vec![Wrt::Param(0)],
            targets: vec![0],
            backend: ProgramBackend::Interp,
        },
    )
    .unwrap();
    let mut b = Bptt::new(&p).unwrap();
    let mut loss = MeanSquared::new(vec![(30, vec![0.0])]);
    let e = b.gradient(&[3.0], &InputRows::none(), 30, &mut loss).unwrap_err();
    assert!(matches!(e, LearnError::NonFinite { neuron: 0, .. }), "{e}");
    assert!(e.to_diag(&c).primary().is_some());
}
