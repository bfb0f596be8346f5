//! The JIT back-end against the reference interpreter: every sample of every neuron of whole
//! simulations (Euler, RK4, Dopri5) must agree to 1e-12 relative, on the paper's circuits, the
//! stdlib, hand-written circuits exercising dead-neuron chains, inputs, builtins and rebinding,
//! large circuits cut into many chunks, and random circuits.

mod common;

use common::compile;
use proptest::prelude::*;
use rnnc::exec::jit::{Jit, JitError, JitOptions, Shape};
use rnnc::exec::{Backend, ConstInputs, Inputs, Interp, SeriesInputs};
use rnnc::exec::{SimOptions, simulate};
use rnnc::ir::{Arena, Bound, Circuit, Expr, Func, Neuron, Override, Role};
use rnnc::solve::{Method, Rhs, Stepper};
use rnnc::source::{SourceMap, Span};

/// What a simulation gave: every sample, or the error's text (both back-ends must fail alike).
type Trace = Result<Vec<(f64, Vec<f64>)>, String>;

fn trace<B: Backend + ?Sized>(c: &Circuit, b: &mut B, opts: &SimOptions) -> Trace {
    let mut rows = Vec::new();
    simulate(c, b, opts, |t, v| {
        rows.push((t, v.to_vec()));
        Ok(())
    })
    .map(|_| rows)
    .map_err(|e| e.to_string())
}

fn close(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[track_caller]
fn assert_agree(interp: &Trace, jit: &Trace, what: &str) {
    match (interp, jit) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.len(), b.len(), "{what}: sample counts differ");
            for ((ta, va), (tb, vb)) in a.iter().zip(b) {
                assert_eq!(ta, tb, "{what}: sample times differ");
                assert_eq!(va.len(), vb.len(), "{what}: row lengths differ");
                for (i, (x, y)) in va.iter().zip(vb).enumerate() {
                    assert!(close(*x, *y), "{what}: t = {ta}, neuron {i}: interp {x:e}, jit {y:e}");
                }
            }
        }
        (a, b) => assert_eq!(a.as_ref().err(), b.as_ref().err(), "{what}: one failed, the other did not"),
    }
}

fn methods() -> [(Method, f64); 3] {
    [(Method::Euler, 0.01), (Method::Rk4, 0.01), (Method::Dopri5 { rtol: 1e-8, atol: 1e-10 }, 0.01)]
}

/// Both code shapes, forced.
const SHAPES: [Shape; 2] = [Shape::Straight, Shape::Csr];

fn jit_shaped<'c>(c: &Circuit, b: &Bound, inputs: Box<dyn Inputs + Send + 'c>, shape: Shape) -> Jit<'c> {
    let jit = Jit::with_options(c, b, inputs, JitOptions { shape: Some(shape), ..JitOptions::default() }).expect("jit");
    assert_eq!(jit.shape(), shape);
    jit
}

/// Simulates `c` bound as `b` with both back-ends (the JIT in both shapes) under every method,
/// inputs from `inputs()`.
fn check_with(c: &Circuit, b: &Bound, duration: f64, inputs: &dyn Fn() -> Box<dyn Inputs + Send>) {
    for (method, dt) in methods() {
        let opts = SimOptions { duration, dt: Some(dt), sample: 0.05, method };
        let mut interp = Interp::new(c, b, inputs());
        let ti = trace(c, &mut interp, &opts);
        for shape in SHAPES {
            let mut jit = jit_shaped(c, b, inputs(), shape);
            let tj = trace(c, &mut jit, &opts);
            assert_agree(&ti, &tj, &format!("{} under {method:?}, {shape:?}", c.name));
        }
    }
}

/// Every input held at a distinct constant.
fn const_inputs(c: &Circuit) -> impl Fn() -> Box<dyn Inputs + Send> + use<> {
    let n = c.inputs().len();
    move || Box::new(ConstInputs((0..n).map(|j| 0.7 - 0.4 * j as f64).collect())) as Box<dyn Inputs + Send>
}

/// Every input a different piecewise-linear wave.
fn series_inputs(c: &Circuit) -> impl Fn() -> Box<dyn Inputs + Send> + use<> {
    let n = c.inputs().len();
    move || {
        let times: Vec<f64> = (0..40).map(|k| k as f64 * 0.13).collect();
        let values = times.iter().map(|t| (0..n).map(|j| (t * (1.0 + j as f64)).sin() * 2.0).collect()).collect();
        let column = (0..n).map(|j| if j == 2 { None } else { Some(j) }).collect();
        Box::new(SeriesInputs::new(times, values, column, vec![0.25; n])) as Box<dyn Inputs + Send>
    }
}

fn check(src: &str, duration: f64) {
    let c = compile(src);
    let b = c.bind(&[]).unwrap();
    check_with(&c, &b, duration, &const_inputs(&c));
    if !c.inputs().is_empty() {
        check_with(&c, &b, duration, &series_inputs(&c));
    }
}

#[test]
fn paper_circuits() {
    for name in ["sin", "pol"] {
        let path = format!("{}/circuits/paper/{name}.rnn", env!("CARGO_MANIFEST_DIR"));
        check(&std::fs::read_to_string(path).unwrap(), 2.0);
    }
}

#[test]
fn stdlib_circuits() {
    assert!(!rnnc::stdlib::FILES.is_empty());
    for f in rnnc::stdlib::FILES {
        let mut map = SourceMap::new();
        let id = map.add(format!("{}.rnn", f.name), f.source);
        let c = rnnc::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("{}: {d:?}", f.name));
        let b = c.bind(&[]).unwrap();
        check_with(&c, &b, 1.0, &const_inputs(&c));
        if !c.inputs().is_empty() {
            check_with(&c, &b, 1.0, &series_inputs(&c));
        }
    }
}

#[test]
fn stdlib_instances_with_arguments() {
    check(
        "circuit top {
            inst osc = sine(omega = 6.283185307179586, amp = 0.5, phase = 1.2);
            inst f = lag(tau = 0.05);
            inst d = differentiator(tau = 0.02);
            inst c = pid(kp = 3, ki = 2, kd = 0.1);
            inst th = threshold(theta = 0.1);
            inst g = switch();
            inst p = play(w = 0.2);
            var plant(1) = 0;
            f.u := osc.y1;
            d.u := f.y;
            c.ref := 1;
            c.x := plant;
            plant := plant + c.u;
            th.u := osc.y2;
            g.s := th.y;
            g.x := d.y;
            p.u := g.y;
        }",
        3.0,
    );
}

#[test]
fn dead_neuron_chains_declared_out_of_order() {
    check(
        "@two_way circuit chain {
            param k = 1.5;
            input u = 0.3;
            output y(0);
            var c(0);
            var b(0);
            var a(0);
            var gain(0) = 2.0;
            var x(0.5) = 1.0;
            var z(1) = -0.5;
            var hold(0.1) = 0.25;
            y := c * gain + b;
            c := b - a * k;
            b := tanh(a) + u;
            a := x * z + 0.5 * u;
            x := -1.0 * z + 0.9 * x + y * 0.1;
            z := x;
        }",
        2.0,
    );
}

#[test]
fn every_builtin() {
    check(
        "circuit builtins {
            param lo = -0.25;
            param hi = 0.5;
            input u;
            input v = 1;
            input w;
            var a(0.2) = 0.3;
            var b(0.5) = -0.7;
            var t(1) = 0;
            var f(0);
            f := tanh(a) + sigmoid(b) + abs(b) + exp(a - 1) + sin(3 * a) + cos(b) + step(a - 0.1)
                 + min(a, b) + max(a, u) + clamp(b, lo, hi) + clamp(u, -w, w) + step(-t) + abs(u - v);
            a := 0.5 * a - 0.2 * f + min(u, v) * 0.1;
            b := max(b, -0.5) - clamp(a, lo, hi) + sin(t) * cos(t) - exp(-t) / (1 + abs(b));
            t := t + 1;
        }",
        3.0,
    );
}

#[test]
fn constant_subtrees_are_folded_like_the_interpreter() {
    check(
        "circuit folded {
            param p = 0.3;
            var y(0.1) = 1.0;
            var d(0);
            d := (1 / 3) * y + tanh(0.5) * exp(-1) - sin(2) * cos(2) + step(0) + min(1, 2) + clamp(3, 0, 1);
            y := 0.9 * y + (0.1 + 0.2) * d * (1 / 7) - p * (2 / 3);
        }",
        1.0,
    );
}

#[test]
fn folded_self_terms_of_every_form() {
    // Self terms with unit, constant, negated, divided, several and param weights (folded
    // drives), beside relaxing neurons, non-linear rests and a neuron without an equation; the
    // 0.1 delays make Euler at dt = 0.1 a unit delay for some neurons and not for others.
    check(
        "circuit folds {
            param p = 0.8;
            param q = 1.0;
            input u = 0.5;
            var a(0.1) = 0.3;
            var b(0.2) = -0.2;
            var c(0.1) = 1.0;
            var d(0.35) = 0.5;
            var e(0.1) = 0.1;
            var f(0.3) = 2.0;
            var g(0.5) = 0.7;
            a := a + 0.5 * b - 0.00000000000000001;
            b := 0.9 * b - a / 4 + tanh(c) - b * 0.5 + 2 * b / 4;
            c := -(-c) - p * c + u * a;
            d := q * d + sin(a) - d;
            e := e * 1 + (a + b) * 0.3;
            f := f;
            g := 0.25 * u - g / 2 + p * (g * a);
        }",
        1.0,
    );
}

#[test]
fn rebind_changes_params_eps_and_init_without_recompiling() {
    let c = compile(
        "circuit r {
            param w = 2;
            param e = 0.5;
            param y0 = 1;
            input u = 0.25;
            var y(e) = y0;
            var z(1 / w) = 0;
            var d(0);
            d := w * y + u;
            y := 1.0 * y + 1.0 * z;
            z := -1.0 * y + 1.0 * z + 0.1 * d;
        }",
    );
    let b1 = c.bind(&[]).unwrap();
    let overrides = [
        Override::Param(c.param("w").unwrap(), 5.0),
        Override::Param(c.param("e").unwrap(), 0.1),
        Override::Param(c.param("y0").unwrap(), -2.0),
        Override::Init(c.neuron("u").unwrap(), -0.75),
    ];
    let b2 = c.bind(&overrides).unwrap();
    let inputs = || Box::new(ConstInputs(vec![0.4])) as Box<dyn Inputs + Send>;
    for (shape, method) in SHAPES.into_iter().flat_map(|s| [(s, Method::Rk4), (s, Method::Euler)]) {
        let opts = SimOptions { duration: 2.0, dt: Some(0.01), sample: 0.05, method };
        let mut jit = jit_shaped(&c, &b1, inputs(), shape);
        let before = trace(&c, &mut jit, &opts);
        assert_agree(&trace(&c, &mut Interp::new(&c, &b1, inputs()), &opts), &before, "first bind");
        jit.rebind(&b2);
        assert_eq!(jit.eps(), Interp::new(&c, &b2, inputs()).eps());
        assert_eq!(jit.initial_state(), Interp::new(&c, &b2, inputs()).initial_state());
        let after = trace(&c, &mut jit, &opts);
        assert_agree(&trace(&c, &mut Interp::new(&c, &b2, inputs()), &opts), &after, "after rebind");
        assert_ne!(before, after, "rebind had no effect");
        jit.rebind(&b1);
        assert_eq!(trace(&c, &mut jit, &opts), before, "rebinding back");
    }
}

#[test]
fn a_bound_of_another_circuit_is_an_error() {
    let c = compile("circuit a { param p = 1; var y(1) = p; y := y; }");
    let mut b = c.bind(&[]).unwrap();
    b.params.clear();
    let r = Jit::new(&c, &b, Box::new(ConstInputs(vec![])));
    assert!(matches!(r, Err(JitError::BoundMismatch { what: "params", .. })), "{:?}", r.err());
}

#[test]
fn a_malformed_circuit_is_an_error_not_a_wild_read() {
    let mut c = compile("circuit a { var y(1) = 1; y := 0.5 * y; }");
    let b = c.bind(&[]).unwrap();
    c.neurons[0].rhs = Some(c.exprs.push(Expr::Neuron(7)));
    let r = Jit::new(&c, &b, Box::new(ConstInputs(vec![])));
    assert!(matches!(r, Err(JitError::InvalidCircuit(_))), "{:?}", r.err());
}

#[test]
fn a_circuit_without_states_or_neurons() {
    check("circuit empty { }", 0.5);
    check("circuit only_dead { input u; var d(0); output y(0); d := 2 * u; y := d + 1; }", 0.5);
}

/// A big layered network: `n` state neurons in layers of `width`, each reading the whole layer
/// below, plus dead neurons summing layers (long expressions).
fn big_circuit(n: usize, width: usize) -> String {
    let mut s = String::from("circuit big {\n param g = 0.3;\n input u;\n");
    for i in 0..n {
        s += &format!(" var x{i}({}) = {};\n", [0.1, 0.5, 1.0][i % 3], (i as f64 * 0.37).sin());
    }
    let layers = n / width;
    for l in 0..layers {
        s += &format!(" var s{l}(0);\n");
    }
    for l in 0..layers {
        let terms: Vec<String> =
            (0..width).map(|k| format!("{:.3} * x{}", (k as f64 * 0.7).cos(), l * width + k)).collect();
        s += &format!(" s{l} := {};\n", terms.join(" + "));
    }
    for i in 0..n {
        let l = i / width;
        let below = if l == 0 { "u".to_string() } else { format!("s{}", l - 1) };
        s += &format!(" x{i} := 0.5 * x{i} + g * tanh({below} / {width}) - 0.1 * s{l} / {width};\n");
    }
    s + "}\n"
}

#[test]
fn a_thousand_neurons_in_many_chunks() {
    let c = compile(&big_circuit(1000, 50));
    let b = c.bind(&[]).unwrap();
    let jit = Jit::new(&c, &b, Box::new(ConstInputs(vec![0.5]))).unwrap();
    assert!(jit.stats().functions > 2, "{:?}", jit.stats());
    for (method, dt) in [(Method::Euler, 0.01), (Method::Rk4, 0.02)] {
        let opts = SimOptions { duration: 0.4, dt: Some(dt), sample: 0.1, method };
        let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![0.5])));
        let mut jit = Jit::new(&c, &b, Box::new(ConstInputs(vec![0.5]))).unwrap();
        assert_agree(&trace(&c, &mut interp, &opts), &trace(&c, &mut jit, &opts), "big");
    }
}

/// `(a + b) + (c + d)`...: a sum of many terms within the front end's nesting limit.
fn balanced_sum(terms: &[String]) -> String {
    match terms.len() {
        0 => "0".into(),
        1 => terms[0].clone(),
        n => format!("({} + {})", balanced_sum(&terms[..n / 2]), balanced_sum(&terms[n / 2..])),
    }
}

#[test]
fn one_huge_expression_is_split_across_chunks() {
    // 3,000 terms in one dead neuron and one rhs: far past one chunk.
    let n = 3000;
    let mut s = String::from("circuit huge {\n");
    for i in 0..n {
        s += &format!(" var x{i}(1) = {};\n", (i as f64).cos());
    }
    s += " var total(0);\n";
    let terms: Vec<String> = (0..n).map(|i| format!("tanh(x{i}) * {:.4}", 1.0 / (1.0 + i as f64))).collect();
    s += &format!(" total := {};\n", balanced_sum(&terms));
    for i in 0..n {
        s += &format!(" x{i} := 0.9 * x{i} - 0.001 * total;\n");
    }
    s += "}\n";
    let c = compile(&s);
    let b = c.bind(&[]).unwrap();
    let opts = SimOptions { duration: 0.1, dt: Some(0.05), sample: 0.05, method: Method::Rk4 };
    let mut jit = Jit::new(&c, &b, Box::new(ConstInputs(vec![]))).unwrap();
    assert!(jit.stats().functions >= 4, "{:?}", jit.stats());
    let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![])));
    assert_agree(&trace(&c, &mut interp, &opts), &trace(&c, &mut jit, &opts), "huge");
}

#[test]
fn tiny_chunks_give_the_same_results() {
    let src = big_circuit(60, 12);
    let c = compile(&src);
    let b = c.bind(&[]).unwrap();
    let opts = SimOptions { duration: 0.5, dt: Some(0.01), sample: 0.05, method: Method::Rk4 };
    let reference = trace(&c, &mut Interp::new(&c, &b, Box::new(ConstInputs(vec![0.5]))), &opts);
    for limit in [1, 2, 3, 5, 8, 13, 100] {
        let mut jit = Jit::with_chunk_limit(&c, &b, Box::new(ConstInputs(vec![0.5])), limit).unwrap();
        assert_agree(&reference, &trace(&c, &mut jit, &opts), &format!("chunk limit {limit}"));
    }
}

/// A hand-built circuit: inputs a, b, c; one state neuron per expression, rhs = that expression.
fn special_values_circuit(exprs: &[fn(&mut Arena, [u32; 3]) -> u32]) -> Circuit {
    let span = Span::default();
    let mut c = Circuit { name: "special".into(), ..Default::default() };
    let zero = c.exprs.push(Expr::Const(0.0));
    let one = c.exprs.push(Expr::Const(1.0));
    for name in ["a", "b", "c"] {
        c.neurons.push(Neuron {
            name: name.into(),
            role: Role::Input,
            output: false,
            eps: zero,
            init: zero,
            rhs: None,
            span,
            eq_span: None,
        });
    }
    let ins = [c.exprs.push(Expr::Neuron(0)), c.exprs.push(Expr::Neuron(1)), c.exprs.push(Expr::Neuron(2))];
    for (k, e) in exprs.iter().enumerate() {
        let r = e(&mut c.exprs, ins);
        c.neurons.push(Neuron {
            name: format!("y{k}"),
            role: Role::State,
            output: false,
            eps: one,
            init: zero,
            rhs: Some(r),
            span,
            eq_span: None,
        });
    }
    c
}

#[test]
fn nan_infinity_and_signed_zero_follow_rust_semantics_bit_for_bit() {
    let exprs: Vec<fn(&mut Arena, [u32; 3]) -> u32> = vec![
        |a, x| a.push(Expr::Call(Func::Min, x)),
        |a, x| a.push(Expr::Call(Func::Max, x)),
        |a, x| a.push(Expr::Call(Func::Clamp, x)),
        |a, x| a.push(Expr::Call(Func::Clamp, [x[1], x[0], x[2]])),
        |a, x| a.push(Expr::Call(Func::Min, [x[1], x[0], 0])),
        |a, x| a.push(Expr::Call(Func::Max, [x[1], x[0], 0])),
        |a, x| a.push(Expr::Call(Func::Step, x)),
        |a, x| a.push(Expr::Call(Func::Abs, x)),
        |a, x| a.push(Expr::Call(Func::Tanh, x)),
        |a, x| a.push(Expr::Call(Func::Sigmoid, x)),
        |a, x| a.push(Expr::Call(Func::Exp, x)),
        |a, x| a.push(Expr::Call(Func::Sin, x)),
        |a, x| a.push(Expr::Call(Func::Cos, x)),
        |a, x| a.push(Expr::Neg(x[0])),
        |a, x| a.push(Expr::Div(x[0], x[1])),
        |a, x| a.push(Expr::Sub(x[0], x[1])),
        |a, x| a.push(Expr::Mul(x[0], x[2])),
        |a, x| a.push(Expr::Add(x[1], x[2])),
    ];
    let c = special_values_circuit(&exprs);
    let b = c.bind(&[]).unwrap();
    let specials = [0.0, -0.0, 1.0, -1.0, 0.5, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-310, 800.0];
    let n = exprs.len();
    let y = vec![0.0; n];
    let minus_zero = vec![-0.0; n];
    let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![0.0; 3])));
    let mut jit = Jit::new(&c, &b, Box::new(ConstInputs(vec![0.0; 3]))).unwrap();
    let (mut oi, mut oj) = (vec![0.0; n], vec![0.0; n]);
    for &x in &specials {
        for &yv in &specials {
            for &z in &specials {
                // The inputs' held values, set between calls as a robot's readings are.
                interp.inputs_mut().held_mut().copy_from_slice(&[x, yv, z]);
                jit.inputs_mut().held_mut().copy_from_slice(&[x, yv, z]);
                for (state, drive) in [(&y, false), (&y, true), (&minus_zero, true)] {
                    if drive {
                        interp.drive(0.0, state, &mut oi);
                        jit.drive(0.0, state, &mut oj);
                    } else {
                        interp.rhs(0.0, state, &mut oi);
                        jit.rhs(0.0, state, &mut oj);
                    }
                    for k in 0..n {
                        let same = oi[k].to_bits() == oj[k].to_bits() || (oi[k].is_nan() && oj[k].is_nan());
                        assert!(
                            same,
                            "expr {k} at ({x:e}, {yv:e}, {z:e}), drive {drive}: interp {:e}, jit {:e}",
                            oi[k], oj[k]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn observe_fills_every_neuron_like_the_interpreter() {
    let c = compile("circuit o { input u = 2; var k(0) = 3; var d(0); var y(0.5) = 1; d := y * k + u; y := 0.5 * d; }");
    let b = c.bind(&[]).unwrap();
    let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![-1.0])));
    let mut jit = Jit::new(&c, &b, Box::new(ConstInputs(vec![-1.0]))).unwrap();
    let (mut a, mut j) = (vec![0.0; 4], vec![0.0; 4]);
    for y in [0.0, 1.5, -3.25] {
        interp.observe(0.0, &[y], &mut a);
        jit.observe(0.0, &[y], &mut j);
        assert_eq!(a, j);
    }
    assert_eq!(jit.n_neurons(), 4);
    assert_eq!(jit.state_neurons(), interp.state_neurons());
}

// ---- random circuits ---------------------------------------------------------------------------

/// A random expression over `leaves` (neuron and param names), as source text.
fn expr(leaves: Vec<String>) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        3 => proptest::sample::select(leaves),
        1 => (-20i32..20).prop_map(|k| format!("{:.2}", k as f64 / 10.0)),
    ];
    leaf.prop_recursive(4, 24, 3, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} / (1.5 + abs({b})))")),
            inner.clone().prop_map(|a| format!("(-{a})")),
            (proptest::sample::select(vec!["tanh", "sigmoid", "abs", "exp", "sin", "cos", "step"]), inner.clone())
                .prop_map(|(f, a)| format!("{f}({a})")),
            (proptest::sample::select(vec!["min", "max"]), inner.clone(), inner.clone())
                .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            (inner.clone(), inner.clone(), inner).prop_map(|(a, b, c)| format!("clamp({a}, {b}, {c})")),
        ]
    })
}

/// Source of a random valid circuit: states s_i (eps in {0.1, 0.5, 1}), dead neurons d_j reading
/// states, the input and earlier dead neurons (declared last first, so the order must be sorted
/// out), and state equations reading anything.
fn random_circuit() -> impl Strategy<Value = String> {
    (1usize..6, 0usize..4).prop_flat_map(|(ns, nd)| {
        let eps = proptest::collection::vec(proptest::sample::select(vec!["0.1", "0.5", "1"]), ns);
        let init = proptest::collection::vec(-10i32..10, ns);
        let states: Vec<String> = (0..ns).map(|i| format!("s{i}")).collect();
        let base: Vec<String> = states.iter().cloned().chain(["u".into(), "p".into(), "q".into()]).collect();
        let dead: Vec<_> = (0..nd)
            .map(|j| expr(base.iter().cloned().chain((0..j).map(|k| format!("d{k}"))).collect()).boxed())
            .collect();
        let all: Vec<String> = base.iter().cloned().chain((0..nd).map(|k| format!("d{k}"))).collect();
        let rhs = proptest::collection::vec(expr(all), ns);
        (eps, init, dead, rhs).prop_map(move |(eps, init, dead, rhs)| {
            let mut s = String::from("@two_way\ncircuit random {\n param p = 0.7;\n param q = p * 2 - 3;\n input u;\n");
            for j in (0..dead.len()).rev() {
                s += &format!(" var d{j}(0);\n");
            }
            for i in 0..eps.len() {
                s += &format!(" var s{i}({}) = {};\n", eps[i], init[i] as f64 / 5.0);
            }
            for (j, e) in dead.iter().enumerate().rev() {
                s += &format!(" d{j} := {e};\n");
            }
            for (i, e) in rhs.iter().enumerate() {
                s += &format!(" s{i} := {e};\n");
            }
            s + "}\n"
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_circuits_agree(src in random_circuit(), u in -2.0f64..2.0) {
        let c = compile(&src);
        let b = c.bind(&[]).unwrap();
        for (method, dt) in [(Method::Euler, 0.01), (Method::Rk4, 0.01)] {
            let opts = SimOptions { duration: 1.0, dt: Some(dt), sample: 0.05, method };
            let inputs = || Box::new(ConstInputs(vec![u])) as Box<dyn Inputs + Send>;
            let ti = trace(&c, &mut Interp::new(&c, &b, inputs()), &opts);
            for shape in SHAPES {
                let tj = trace(&c, &mut jit_shaped(&c, &b, inputs(), shape), &opts);
                assert_agree(&ti, &tj, &format!("{method:?}, {shape:?}\n{src}"));
                // A fused step is bit for bit the stage-by-stage one.
                let tf = trace(&c, &mut Staged(jit_shaped(&c, &b, inputs(), shape)), &opts);
                prop_assert_eq!(bits(&tj), bits(&tf), "{:?}, {:?}\n{}", method, shape, src);
            }
        }
    }
}

/// A dead neuron's equation built around long linear sums (which the JIT's CSR shape sums from
/// tables), as `±w * x` terms over `leaves`, with the forms around them that must stay code:
/// a sum under a builtin, a sum after a non-linear first term, two sums in one expression, a
/// sum times another.
fn long_sum(leaves: Vec<String>) -> impl Strategy<Value = String> {
    let coef = proptest::sample::select(vec!["0.3", "-1.25", "p", "q", "(p * q)", "(-p)", "(2 + q)"]);
    let term = (coef, proptest::sample::select(leaves.clone()), 0..4u8).prop_map(|(c, x, form)| match form {
        0 => format!("{c} * {x}"),
        1 => format!("{x} * {c}"),
        2 => format!("-{x}"),
        _ => x,
    });
    let sum = |len: std::ops::Range<usize>| {
        proptest::collection::vec((term.clone(), any::<bool>()), len).prop_map(|ts| {
            let mut s = String::new();
            for (k, (t, minus)) in ts.iter().enumerate() {
                match (k, minus) {
                    (0, _) => s += t,
                    (_, true) => s += &format!(" - {t}"),
                    (_, false) => s += &format!(" + {t}"),
                }
            }
            s
        })
    };
    let leaf = proptest::sample::select(leaves);
    (sum(1..24), sum(1..12), leaf, 0..7u8).prop_map(|(a, b, x, form)| match form {
        0 => a,
        1 => format!("tanh({a})"),
        2 => format!("sin({x}) + ({a})"),
        6 => format!("sin({x}) + {a}"),
        3 => format!("{a} + sin({x}) + {b}"),
        4 => format!("sigmoid(p + ({a}) + ({b}))"),
        _ => format!("({a}) * tanh({b})"),
    })
}

/// A circuit whose dead neurons are long sums over states, the input and earlier dead neurons
/// (so the sums come in several segments), and whose states read them.
fn long_sums_circuit() -> impl Strategy<Value = String> {
    (1usize..5, 1usize..7).prop_flat_map(|(ns, nd)| {
        let eps = proptest::collection::vec(proptest::sample::select(vec!["0.1", "0.5", "1"]), ns);
        let init = proptest::collection::vec(-10i32..10, ns);
        let base: Vec<String> = (0..ns).map(|i| format!("s{i}")).chain(["u".into()]).collect();
        let dead: Vec<_> = (0..nd)
            .map(|j| long_sum(base.iter().cloned().chain((0..j).map(|k| format!("d{k}"))).collect()).boxed())
            .collect();
        let all: Vec<String> = base.iter().cloned().chain((0..nd).map(|k| format!("d{k}"))).collect();
        let rhs = proptest::collection::vec(long_sum(all), ns);
        (eps, init, dead, rhs).prop_map(move |(eps, init, dead, rhs)| {
            let mut s = String::from("@two_way\ncircuit sums {\n param p = 0.7;\n param q = p * 2 - 3;\n input u;\n");
            for j in 0..dead.len() {
                s += &format!(" var d{j}(0);\n");
            }
            for i in 0..eps.len() {
                s += &format!(" var s{i}({}) = {};\n", eps[i], init[i] as f64 / 5.0);
            }
            for (j, e) in dead.iter().enumerate() {
                s += &format!(" d{j} := {e};\n");
            }
            for (i, e) in rhs.iter().enumerate() {
                // Bounded, so long runs stay finite and comparable.
                s += &format!(" s{i} := tanh({e});\n");
            }
            s + "}\n"
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The CSR shape sums dead neurons' long sums from tables; they must give the interpreter's
    /// bits, in every neuron, through rebinding too.
    #[test]
    fn dead_neurons_long_sums_agree_bit_for_bit(src in long_sums_circuit(), u in -2.0f64..2.0, p in -1.0f64..1.0) {
        let c = compile(&src);
        let b = c.bind(&[]).unwrap();
        let b2 = c.bind(&[Override::Param(c.param("p").unwrap(), p)]).unwrap();
        for (method, dt) in [(Method::Euler, 0.01), (Method::Euler, 0.1), (Method::Rk4, 0.01)] {
            let opts = SimOptions { duration: 0.5, dt: Some(dt), sample: 0.05, method };
            let inputs = || Box::new(ConstInputs(vec![u])) as Box<dyn Inputs + Send>;
            let mut jit = jit_shaped(&c, &b, inputs(), Shape::Csr);
            for bound in [&b, &b2] {
                let ti = trace(&c, &mut Interp::new(&c, bound, inputs()), &opts);
                jit.rebind(bound);
                let tj = trace(&c, &mut jit, &opts);
                prop_assert_eq!(bits(&ti), bits(&tj), "{:?}\n{}", method, src);
                let ts = trace(&c, &mut Staged(jit_shaped(&c, bound, inputs(), Shape::Csr)), &opts);
                prop_assert_eq!(bits(&ti), bits(&ts), "staged {:?}\n{}", method, src);
            }
        }
    }
}

/// Every element of `c`'s param arrays, uniform in `[-scale, scale]` from the xorshift `seed`.
fn random_weights(c: &Circuit, seed: &mut u64, scale: f64) -> Vec<Override> {
    let mut out = Vec::new();
    for a in c.arrays.iter().filter(|a| a.kind == rnnc::ir::ArrayKind::Param) {
        for k in 0..a.len() {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            let u = (*seed >> 11) as f64 / (1u64 << 53) as f64;
            out.push(Override::Param(a.first + k, scale * (2.0 * u - 1.0)));
        }
    }
    out
}

/// `jit` rebound to each of `binds` in turn traces the interpreter's trajectory bit for bit,
/// and the trajectory is not trivially small.
fn rebinds_agree_bit_for_bit(
    c: &Circuit,
    jit: &mut Jit<'_>,
    binds: &[&Bound],
    inputs: &dyn Fn() -> Box<dyn Inputs + Send>,
    opts: &SimOptions,
) {
    for b in binds {
        jit.rebind(b);
        let want = trace(c, &mut Interp::new(c, b, inputs()), opts);
        let got = trace(c, jit, opts);
        assert_eq!(bits(&want), bits(&got));
        assert!(want.as_ref().unwrap().iter().any(|(_, v)| v.iter().any(|x| x.abs() > 1e-3)));
    }
}

/// The stdlib's gated cells and dense layer in the CSR shape, where their gates' sums are table
/// rows summed eight at a time and their activations are applied in lanes: bit for bit the
/// interpreter, with random weights, through rebinding to other weights.
#[test]
fn gated_cells_table_rows_agree_bit_for_bit() {
    let src = "circuit cells {
        input x[12];
        inst lstm = lstm(IN = 12, H = 17);
        inst gru = gru(IN = 12, H = 9);
        inst dense = dense(IN = 17, OUT = 10);
        lstm.x[j] := x[j];
        gru.x[j] := x[j];
        dense.x[j] := lstm.h[j];
        output y[10](0);
        y[m] := dense.y[m] + gru.h[0];
    }";
    let c = compile(src);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let (b1, b2) =
        (c.bind(&random_weights(&c, &mut seed, 0.3)).unwrap(), c.bind(&random_weights(&c, &mut seed, 0.6)).unwrap());
    let inputs = series_inputs(&c);
    let opts = SimOptions { duration: 20.0, dt: Some(1.0), sample: 1.0, method: Method::Euler };
    let mut jit = jit_shaped(&c, &b1, inputs(), Shape::Csr);
    // The gates' and the dense layer's sums are rows: 4 * 17 * (12 + 17) + 3 * 9 * (12 + 9) + 17 * 10.
    assert!(jit.stats().csr_entries >= 4 * 17 * 29 + 3 * 9 * 21 + 170, "{:?}", jit.stats());
    // The LSTM's four gates and tanh(c) per unit, the GRU's three gates per unit.
    assert_eq!(jit.stats().gates, 5 * 17 + 3 * 9, "{:?}", jit.stats());
    rebinds_agree_bit_for_bit(&c, &mut jit, &[&b1, &b2], &inputs, &opts);
}

/// Seed 001's layer size: the 400 gate rows of 112 weights are one segment, large enough to be
/// shared with the helper core (`exec/jit/helper.rs`), as are the re-weighing on rebind and the
/// dense read-out; whoever sums which piece, the bits are the interpreter's.
#[test]
fn a_layer_large_enough_for_the_helper_core_agrees_bit_for_bit() {
    let src = "circuit walker {
        input x[12];
        inst lstm = lstm(IN = 12, H = 100);
        inst dense = dense(IN = 100, OUT = 12);
        lstm.x[j] := x[j];
        dense.x[j] := lstm.h[j];
        output y[12](0);
        y[m] := dense.y[m];
    }";
    let c = compile(src);
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let (b1, b2) =
        (c.bind(&random_weights(&c, &mut seed, 0.2)).unwrap(), c.bind(&random_weights(&c, &mut seed, 0.4)).unwrap());
    let inputs = series_inputs(&c);
    let opts = SimOptions { duration: 6.0, dt: Some(1.0), sample: 1.0, method: Method::Euler };
    let mut jit = jit_shaped(&c, &b1, inputs(), Shape::Csr);
    assert!(jit.stats().csr_entries >= 400 * 112 + 12 * 100, "{:?}", jit.stats());
    assert_eq!(jit.stats().gates, 500, "{:?}", jit.stats());
    rebinds_agree_bit_for_bit(&c, &mut jit, &[&b1, &b2, &b1], &inputs, &opts);
}

// ---- fused steps and code shapes ---------------------------------------------------------------

/// A back-end with its fused steps hidden, so the stepper drives it stage by stage.
struct Staged<B>(B);

impl<B: Backend> Rhs for Staged<B> {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn eps(&self) -> &[f64] {
        self.0.eps()
    }
    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.0.rhs(t, y, out)
    }
    fn drive(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.0.drive(t, y, out)
    }
}

impl<B: Backend> Backend for Staged<B> {
    fn initial_state(&self) -> Vec<f64> {
        self.0.initial_state()
    }
    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.0.observe(t, y, out)
    }
    fn n_neurons(&self) -> usize {
        self.0.n_neurons()
    }
    fn state_neurons(&self) -> &[rnnc::ir::NeuronId] {
        self.0.state_neurons()
    }
    fn rebind(&mut self, bound: &Bound) {
        self.0.rebind(bound)
    }
    fn inputs_mut(&mut self) -> &mut dyn Inputs {
        self.0.inputs_mut()
    }
}

/// A trace's bits (every NaN alike), for exact comparisons.
fn bits(t: &Trace) -> Result<Vec<(u64, Vec<u64>)>, String> {
    let b = |x: f64| if x.is_nan() { f64::NAN.to_bits() } else { x.to_bits() };
    t.clone().map(|rows| rows.into_iter().map(|(t, v)| (b(t), v.into_iter().map(b).collect())).collect())
}

/// Coupled oscillator pairs plus weak random couplings, ~4 terms per equation, like the
/// benchmark circuits; `w` weights the pairs (a param, so rebinding changes the CSR weights) and
/// the terms come in every form the CSR shape recognises.
fn oscillators(n: usize) -> String {
    let mut seed = 0x2545_f491_4f6c_dd1du64 ^ n as u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut s = String::from("circuit osc {\n param w = 1.25;\n param c = 0.01;\n");
    for i in 0..n {
        let eps = [0.1, 0.25, 0.5, 1.0][(next() % 4) as usize];
        s += &format!(" var x{i}({eps}) = {};\n", (i as f64 * 0.71).sin());
    }
    for i in 0..n {
        let (a, b) = (i & !1, (i | 1).min(n - 1));
        let (r1, r2) = ((next() % n as u64) as usize, (next() % n as u64) as usize);
        let k = (next() % 100) as f64 / 1000.0;
        let pair = if i == a { format!("x{a} + w * x{b}") } else { format!("-w * x{a} + x{b}") };
        s += &match i % 4 {
            0 => format!(" x{i} := {pair} + {k} * x{r1} - c * x{r2};\n"),
            1 => format!(" x{i} := {pair} - x{r1} * {k} + -(c * x{r2});\n"),
            2 => format!(" x{i} := {pair} + (2 * c) * -x{r1} - {k} * x{r2};\n"),
            _ => format!(" x{i} := {pair} + c * x{r1} + {k} * x{r2};\n"),
        };
    }
    s + "}\n"
}

/// Simulates `c` under `method` with the interpreter, the JIT stage by stage and the JIT's fused
/// steps, in both shapes: the JIT's two paths must agree bit for bit, and with the interpreter
/// bit for bit when `exact`, else to 1e-12.
fn check_fused(c: &Circuit, b: &Bound, opts: &SimOptions, inputs: &dyn Fn() -> Box<dyn Inputs + Send>, exact: bool) {
    let ti = trace(c, &mut Interp::new(c, b, inputs()), opts);
    assert!(ti.is_ok(), "{}: {ti:?}", c.name);
    for shape in SHAPES {
        let what = format!("{} under {:?}, {shape:?}", c.name, opts.method);
        let mut jit = jit_shaped(c, b, inputs(), shape);
        let mut y = jit.initial_state();
        assert!(jit.fused_step(opts.method, 0.0, &mut y, opts.dt.unwrap()), "{what}: no fused step");
        let fused = trace(c, &mut jit_shaped(c, b, inputs(), shape), opts);
        let staged = trace(c, &mut Staged(jit_shaped(c, b, inputs(), shape)), opts);
        assert_eq!(bits(&fused), bits(&staged), "{what}: fused and stage-by-stage differ");
        if exact {
            assert_eq!(bits(&fused), bits(&ti), "{what}: fused and interpreter differ");
        } else {
            assert_agree(&ti, &fused, &what);
        }
    }
}

#[test]
fn fused_steps_match_the_interpreter_bit_for_bit_in_both_shapes() {
    // 203: slices of eight rows (AVX-512's row sums) and a tail of three summed row by row.
    for n in [1, 2, 7, 64, 203] {
        let c = compile(&oscillators(n));
        let b = c.bind(&[]).unwrap();
        for method in [Method::Euler, Method::Rk4] {
            let opts = SimOptions { duration: 1.0, dt: Some(1e-3), sample: 0.1, method };
            check_fused(&c, &b, &opts, &|| Box::new(ConstInputs(vec![])), true);
        }
    }
}

#[test]
fn fused_steps_with_dead_neurons_builtins_and_inputs() {
    let chain = "@two_way circuit chain {
        param k = 1.5;
        input u = 0.3;
        output y(0);
        var c(0);
        var b(0);
        var a(0);
        var gain(0) = 2.0;
        var x(0.5) = 1.0;
        var z(1) = -0.5;
        var hold(0.1) = 0.25;
        var lin(0.2) = 0.1;
        y := c * gain + b;
        c := b - a * k;
        b := tanh(a) + u;
        a := x * z + 0.5 * u;
        x := -1.0 * z + 0.9 * x + y * 0.1;
        z := x;
        lin := 0.5 * x - k * z + a + gain * y - u + tanh(lin) * 0.3 + 0.1 * lin;
    }";
    let mixed = "circuit mixed {
        param lo = -0.25;
        input u;
        var a(0.2) = 0.3;
        var b(0.5) = -0.7;
        var t(1) = 0;
        var f(0);
        f := tanh(a) + sigmoid(b) + min(a, u) + clamp(b, lo, 0.5) + step(a - 0.1);
        a := 0.5 * a - 0.2 * f + min(u, b) * 0.1;
        b := f;
        t := t + 1 + b / 3;
    }";
    for src in [chain, mixed] {
        let c = compile(src);
        let b = c.bind(&[]).unwrap();
        for method in [Method::Euler, Method::Rk4] {
            let opts = SimOptions { duration: 2.0, dt: Some(0.01), sample: 0.05, method };
            // Constant inputs: exact. Time-varying ones: the last RK4 stage is read at t + h,
            // not the grid time, so within rounding of the time.
            check_fused(&c, &b, &opts, &const_inputs(&c), false);
            check_fused(&c, &b, &SimOptions { method, ..opts }, &series_inputs(&c), false);
        }
    }
}

#[test]
fn fused_euler_with_dt_equal_eps_is_an_exact_unit_delay() {
    let c = compile(
        "@two_way circuit delay {
            param g = 0.7;
            var a(0.1) = 0.3;
            var b(0.1) = -0.2;
            var s(0.35) = 0.5;
            var d(0);
            d := a * b + 0.25;
            a := 0.9 * b + g * a - 0.3 * s;
            b := tanh(a * 1.3) + 0.2 * d;
            s := 0.7 * a - 0.2 * s + d;
        }",
    );
    let b = c.bind(&[]).unwrap();
    let dt = 0.1;
    for shape in SHAPES {
        let mut jit = jit_shaped(&c, &b, Box::new(ConstInputs(vec![])), shape);
        let mut interp = Interp::new(&c, &b, Box::new(ConstInputs(vec![])));
        let mut stepper = Stepper::new(Method::Euler, 3);
        let mut y = jit.initial_state();
        let mut hand = y.clone();
        let (mut u, mut drive) = (vec![0.0; 3], vec![0.0; 3]);
        for k in 0..300u32 {
            let (t0, t1) = (f64::from(k) * dt, f64::from(k + 1) * dt);
            stepper.advance(&mut jit, &mut y, t0, t1, dt).unwrap();
            // a and b are unit delays (their rhs); s moves by its drive (its self term folded).
            interp.rhs(t0, &hand, &mut u);
            interp.drive(t0, &hand, &mut drive);
            let alpha = dt / 0.35;
            hand = vec![u[0], u[1], hand[2] + alpha * drive[2]];
            assert_eq!(
                y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                hand.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{shape:?}, step {k}"
            );
        }
        assert_eq!(stepper.stats().steps, 300);
    }
}

#[test]
fn fused_steps_follow_rebinding_without_recompiling() {
    let c = compile(&oscillators(30));
    let b1 = c.bind(&[]).unwrap();
    let b2 =
        c.bind(&[Override::Param(c.param("w").unwrap(), -3.5), Override::Param(c.param("c").unwrap(), 0.2)]).unwrap();
    let none = || Box::new(ConstInputs(vec![])) as Box<dyn Inputs + Send>;
    for shape in SHAPES {
        for method in [Method::Euler, Method::Rk4] {
            let opts = SimOptions { duration: 0.5, dt: Some(1e-3), sample: 0.1, method };
            let mut jit = jit_shaped(&c, &b1, none(), shape);
            let before = trace(&c, &mut jit, &opts);
            assert_eq!(bits(&before), bits(&trace(&c, &mut Interp::new(&c, &b1, none()), &opts)));
            jit.rebind(&b2);
            let after = trace(&c, &mut jit, &opts);
            assert_eq!(bits(&after), bits(&trace(&c, &mut Interp::new(&c, &b2, none()), &opts)), "{shape:?}");
            assert_ne!(bits(&before), bits(&after));
            // A step of another size after rebinding (the Euler alphas are recomputed).
            let other = SimOptions { dt: Some(2e-3), ..opts };
            assert_eq!(bits(&trace(&c, &mut jit, &other)), bits(&trace(&c, &mut Interp::new(&c, &b2, none()), &other)));
        }
    }
}

#[test]
fn the_shape_is_chosen_by_size_and_csr_code_does_not_grow() {
    let small = compile(&oscillators(20));
    let b = small.bind(&[]).unwrap();
    let jit = Jit::new(&small, &b, Box::new(ConstInputs(vec![]))).unwrap();
    assert_eq!(jit.shape(), Shape::Straight);
    assert_eq!(jit.stats().csr_entries, 0);
    let large = compile(&oscillators(2000));
    let b = large.bind(&[]).unwrap();
    let jit = Jit::new(&large, &b, Box::new(ConstInputs(vec![]))).unwrap();
    assert_eq!(jit.shape(), Shape::Csr);
    // Every equation is linear: all in the tables, no compiled code at all. Four terms per
    // right-hand side, three per drive (the self-weight 1 folds away).
    assert_eq!(jit.stats().csr_entries, 2000 * (4 + 3));
    assert_eq!(jit.stats().instructions, 0, "{:?}", jit.stats());
    let mut y = jit_shaped(&large, &b, Box::new(ConstInputs(vec![])), Shape::Csr).initial_state();
    let mut j = jit;
    assert!(!j.fused_step(Method::Dopri5 { rtol: 1e-6, atol: 1e-6 }, 0.0, &mut y, 0.01));
    let opts = SimOptions { duration: 0.05, dt: Some(1e-3), sample: 0.01, method: Method::Rk4 };
    let none = || Box::new(ConstInputs(vec![])) as Box<dyn Inputs + Send>;
    assert_eq!(bits(&trace(&large, &mut j, &opts)), bits(&trace(&large, &mut Interp::new(&large, &b, none()), &opts)));
}

/// A layer of dead neurons whose long sums read the same slots in the same order (summed side
/// by side as one group of table rows) with weights of every source: params, a param times a
/// param, constants, negated and bare terms. Under new params (every weight a different
/// value) the JIT's re-weighed rows still give the interpreter's numbers, in both shapes.
#[test]
fn a_layer_of_rows_with_weights_of_every_source_follows_a_rebind() {
    let c = compile(
        "circuit layer {
            param w[10, 16] = 0.1;
            param g = 0.5;
            input x[10];
            var h[16](0);
            var s[16](0.3) = 0.1;
            h[n] := tanh(sum(j, w[j, n] * x[j]) + g * x[0] - 0.25 * x[1] + x[2] - (g * w[0, n]) * x[3] - x[4] - w[1, n] * x[5]);
            s[n] := 1.0 * h[n] - 0.5 * s[n];
        }",
    );
    let b1 = c.bind(&[]).unwrap();
    let overrides: Vec<Override> =
        (0..c.params.len()).map(|p| Override::Param(p, ((p * 37) % 23) as f64 / 11.0 - 1.0)).collect();
    let b2 = c.bind(&overrides).unwrap();
    let inputs = const_inputs(&c);
    for (shape, method) in SHAPES.into_iter().flat_map(|s| [(s, Method::Rk4), (s, Method::Euler)]) {
        let opts = SimOptions { duration: 1.0, dt: Some(0.01), sample: 0.05, method };
        let mut jit = jit_shaped(&c, &b1, inputs(), shape);
        let before = trace(&c, &mut jit, &opts);
        assert_agree(&trace(&c, &mut Interp::new(&c, &b1, inputs()), &opts), &before, "first bind");
        jit.rebind(&b2);
        let after = trace(&c, &mut jit, &opts);
        assert_agree(&trace(&c, &mut Interp::new(&c, &b2, inputs()), &opts), &after, "after rebind");
        assert_ne!(before, after, "rebind had no effect");
    }
}

/// Inputs that move on at every read, as a robot's sensors do between an observation and the
/// step after it (at the same time `t`).
struct Drifting(f64);

impl Inputs for Drifting {
    fn at(&mut self, t: f64, out: &mut [f64]) {
        self.0 += 0.125;
        for (j, o) in out.iter_mut().enumerate() {
            *o = (self.0 + t).sin() + 0.5 * j as f64;
        }
    }
}

/// An observation settles the dead neurons, and a CSR Euler step from the same state with the
/// same inputs reuses them: the steps must give the interpreter's bits whether or not an
/// observation came first, and inputs that changed since (or a rebind) must be read afresh.
#[test]
fn a_step_after_an_observation_reuses_only_what_still_holds() {
    let c = compile(
        "circuit cell {
            param w[10, 12] = 0.3;
            input x[10];
            var h[12](0);
            var s[12](0.2) = 0.1;
            h[n] := tanh(sum(j, w[j, n] * x[j]) + 0.5 * s[n]);
            s[n] := 1.0 * h[n] - 0.25 * s[n];
        }",
    );
    let b1 = c.bind(&[]).unwrap();
    let other: Vec<Override> = (0..c.params.len()).map(|p| Override::Param(p, 0.01 * p as f64 - 0.6)).collect();
    let b2 = c.bind(&other).unwrap();
    let n_obs = c.neurons.len();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let step = |b: &mut dyn Backend, t: f64, y: &mut Vec<f64>, dt: f64| {
        Stepper::new(Method::Euler, y.len()).advance(b, y, t, t + dt, dt).unwrap();
    };
    // dt = 0.2 is every s's eps: the Euler step's unit-delay path.
    for (dt, observe_first) in [(0.01, true), (0.01, false), (0.2, true)] {
        let run = |b: &mut dyn Backend| {
            let (mut y, mut seen, mut obs) = (b.initial_state(), Vec::new(), vec![0.0; n_obs]);
            for k in 0..30 {
                let t = k as f64 * dt;
                if observe_first {
                    b.observe(t, &y, &mut obs);
                    seen.extend(bits(&obs));
                }
                step(b, t, &mut y, dt);
                seen.extend(bits(&y));
            }
            seen
        };
        for drifting in [false, true] {
            let source = || -> Box<dyn Inputs + Send> {
                if drifting {
                    Box::new(Drifting(0.0))
                } else {
                    Box::new(ConstInputs((0..10).map(|j| 0.1 * j as f64).collect()))
                }
            };
            let what = format!("dt {dt}, observe first {observe_first}, drifting inputs {drifting}");
            let want = run(&mut Interp::new(&c, &b1, source()));
            let got = run(&mut jit_shaped(&c, &b1, source(), Shape::Csr));
            assert!(want == got, "{what}: the JIT's steps differ from the interpreter's");
            // A rebind between an observation and a step: the step uses the new params.
            let mut interp = Interp::new(&c, &b2, source());
            let mut jit = jit_shaped(&c, &b1, source(), Shape::Csr);
            let mut obs = vec![0.0; n_obs];
            let (mut yi, mut yj) = (jit.initial_state(), jit.initial_state());
            jit.observe(0.0, &yj, &mut obs);
            jit.rebind(&b2);
            // The interpreter's source is read as often as the JIT's.
            interp.observe(0.0, &yi, &mut obs);
            step(&mut interp, 0.0, &mut yi, dt);
            step(&mut jit, 0.0, &mut yj, dt);
            assert_eq!(bits(&yi), bits(&yj), "{what}: after a rebind");
        }
    }
}

#[test]
fn a_run_of_fused_steps_stops_at_the_first_non_finite_state_as_the_interpreter_does() {
    // Grows as e^(20 t) or so, to infinity after some 35 s; one sample at the end, so the
    // whole run is one call of the stepper and the JIT takes it in runs of steps.
    let c = compile(
        "circuit boom { var x(0.1) = 1.0; var y(0.1) = 0.5; var z(0.2) = 0.1;
           x := 3.0 * x + y; y := x; z := 1.0 * z - x; }",
    );
    let b = c.bind(&[]).unwrap();
    let none = || Box::new(ConstInputs(vec![])) as Box<dyn Inputs + Send>;
    for (method, dt) in [(Method::Euler, 1e-3), (Method::Rk4, 1e-3), (Method::Rk4, 0.01)] {
        let opts = SimOptions { duration: 100.0, dt: Some(dt), sample: 100.0, method };
        let ti = trace(&c, &mut Interp::new(&c, &b, none()), &opts);
        let err = ti.as_ref().expect_err("the circuit blows up");
        assert!(err.contains("diverged"), "{err}");
        // The stepper's own error (state, time and value) and the state it leaves.
        let stepped = |rhs: &mut dyn Rhs| {
            let mut y: Vec<f64> = c.states().iter().map(|&n| b.init[n]).collect();
            let r = Stepper::new(method, y.len()).advance(rhs, &mut y, 0.0, 100.0, dt);
            (format!("{r:?}"), y.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        };
        let want = stepped(&mut Interp::new(&c, &b, none()));
        assert!(want.0.contains("NonFinite"), "{}", want.0);
        for shape in SHAPES {
            let tj = trace(&c, &mut jit_shaped(&c, &b, none(), shape), &opts);
            assert_eq!(tj.as_ref().err(), Some(err), "{method:?} at dt {dt}, {shape:?}");
            assert_eq!(stepped(&mut jit_shaped(&c, &b, none(), shape)), want, "{method:?} at dt {dt}, {shape:?}");
        }
    }
}

#[test]
fn unit_weights_fold_away_without_changing_a_bit() {
    // `1 * x`, `x * -1`, `x / 1` and `x / -1` are no multiplications in the straight shape's
    // code (a negation at most); states start at a negative zero, a subnormal and a tiny value.
    let c = compile(
        "circuit units {
           var a(0.5) = -0.0; var b(0.25) = 1e-310; var c(1.0) = -2.5e-300; var d(0.1) = 0.75;
           a := 1.0 * b + d * -1.0;
           b := -1.0 * a + c / 1.0;
           c := b / -1.0 + 1 * d;
           d := -1 * c - a / 1 + 1.0 * d;
         }",
    );
    let b = c.bind(&[]).unwrap();
    for method in [Method::Euler, Method::Rk4] {
        let opts = SimOptions { duration: 0.5, dt: Some(1e-3), sample: 0.01, method };
        check_fused(&c, &b, &opts, &|| Box::new(ConstInputs(vec![])), true);
    }
}
