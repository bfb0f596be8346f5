//! The cost of a gradient against the forward run (issue 13): RK4 over 1,000 steps of dt = 1e-3
//! on two 100-neuron circuits, everything compiled by the JIT.
//!
//! ```console
//! $ cargo bench --bench learn
//! ```
//!
//! - `family`: the sparse linear family of the stepper bench (`bench_family::sparse_family`, 50
//!   coupled oscillator pairs, four reads per neuron, constant weights), the gradient taken with
//!   respect to the 100 initial values;
//! - `rnn`: a tanh network (`bench_family::rnn_family`, four reads per neuron, every weight and
//!   bias a param), the gradient taken with respect to its 500 params.
//!
//! The loss observes every neuron every 10th step. "forward" is a plain simulation: the circuit
//! JIT's fused RK4 step through `Stepper::advance`, from the initial state, 1,000 steps.
//! "gradient" is `Bptt::gradient` (the loss and its gradient: the step program's forward sweep
//! with its tape, then the adjoint's backward sweep); "loss" is `Bptt::loss`, the step program
//! alone. Before timing, the bench checks that the gradient's loss is the one the forward run's
//! trajectory gives. A table of median and best times and the ratios is printed at the end; see
//! docs/performance.md.

mod common;

use common::{SAMPLES, best, median};
use criterion::{Criterion, SamplingMode};
use rnnc::bench_family::{rnn_family, sparse_family};
use rnnc::exec::jit::Jit;
use rnnc::exec::{Backend, ConstInputs, ProgramBackend};
use rnnc::ir::Circuit;
use rnnc::learn::{Bptt, InputRows, MeanSquared, Problem, Spec, Wrt};
use rnnc::solve::{Method, Stepper};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const N: usize = 100;
const STEPS: usize = 1000;
const DT: f64 = 1e-3;

fn compile(src: &str) -> Circuit {
    let mut map = rnnc::source::SourceMap::new();
    let file = map.add("bench.rnn", src.to_string());
    rnnc::sema::compile(&mut map, file, None).expect("generated circuit")
}

/// Every state observed every 10th step, desired values 0.
fn loss(n: usize) -> MeanSquared {
    MeanSquared::new((0..=STEPS).step_by(10).map(|k| (k, vec![0.0; n])).collect())
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(SAMPLES)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let mut times: BTreeMap<(&str, &str), Vec<f64>> = BTreeMap::new();
    let cases = [("family", sparse_family(N, 1)), ("rnn", rnn_family(N, 4, 1))];
    for (name, src) in &cases {
        let circuit = compile(src);
        let states = circuit.states();
        let wrt: Vec<Wrt> = if *name == "family" {
            states.iter().map(|&n| Wrt::Init(n)).collect()
        } else {
            (0..circuit.params.len()).map(Wrt::Param).collect()
        };
        let spec = Spec {
            method: Method::Rk4,
            h: DT,
            fixed: vec![],
            wrt,
            targets: states.clone(),
            backend: ProgramBackend::Jit,
        };
        let problem = Problem::new(&circuit, spec).expect("problem");
        let theta = problem.theta0();
        let mut bptt = Bptt::new(&problem).expect("compiles");
        let inputs = InputRows::none();
        let mut l = loss(states.len());

        let bound = circuit.bind(&[]).unwrap();
        let mut jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(vec![]))).expect("jit");
        let y0 = jit.initial_state();
        let mut y = y0.clone();
        let mut forward = |y: &mut [f64]| {
            y.copy_from_slice(&y0);
            let mut s = Stepper::new(Method::Rk4, y.len());
            s.advance(&mut jit, y, 0.0, STEPS as f64 * DT, DT).unwrap();
        };
        // The step program's trajectory is the simulation's: ½‖y_N‖² agrees.
        let ev = bptt.gradient(&theta, &inputs, STEPS, &mut l).unwrap();
        assert!(ev.loss.is_finite() && ev.grad.iter().all(|g| g.is_finite()));
        forward(&mut y);
        let want: f64 = 0.5 * y.iter().map(|v| v * v).sum::<f64>();
        let mut end = MeanSquared::new(vec![(STEPS, vec![0.0; states.len()])]);
        let e = bptt.loss(&theta, &inputs, STEPS, &mut end).unwrap();
        assert!((e - want).abs() <= 1e-12 * want.abs(), "{name}: loss {e} vs simulation {want}");
        eprintln!(
            "{name}: {} states, {} trained values, {} numbers recorded per step",
            states.len(),
            theta.len(),
            bptt.record_len()
        );

        let mut group = c.benchmark_group(format!("learn/{name}"));
        group.sampling_mode(SamplingMode::Flat);
        let mut record = |what: &'static str, f: &mut dyn FnMut()| {
            let rec = times.entry((name, what)).or_default();
            group.bench_function(what, |b| {
                b.iter_custom(|iters| {
                    let t = Instant::now();
                    for _ in 0..iters {
                        f();
                    }
                    let d = t.elapsed();
                    rec.push(d.as_secs_f64() / iters as f64);
                    d
                })
            });
        };
        record("forward", &mut || {
            forward(&mut y);
            black_box(&y);
        });
        record("loss", &mut || {
            black_box(bptt.loss(&theta, &inputs, STEPS, &mut l).unwrap());
        });
        record("gradient", &mut || {
            black_box(bptt.gradient(&theta, &inputs, STEPS, &mut l).unwrap());
        });
        group.finish();
    }
    c.final_summary();

    println!("\n### Gradient against forward run: ms per 1,000 RK4 steps, N = {N}\n");
    println!(
        "| circuit | forward median | forward best | loss median | gradient median | gradient best | gradient / forward (median) | gradient / forward (best) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (name, _) in &cases {
        let get = |what| times.get(&(*name, what)).map(|v| v.as_slice()).unwrap_or(&[]);
        let ms = |v: Option<f64>| v.map_or("-".into(), |s| format!("{:.3}", s * 1e3));
        let (fm, fb) = (median(get("forward")), best(get("forward")));
        let (gm, gb) = (median(get("gradient")), best(get("gradient")));
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => format!("{:.2}x", a / b),
            _ => "-".into(),
        };
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} |",
            ms(fm),
            ms(fb),
            ms(median(get("loss"))),
            ms(gm),
            ms(gb),
            ratio(gm, fm),
            ratio(gb, fb)
        );
    }
}
