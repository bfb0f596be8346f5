//! rnnc's side of the work–precision table in docs/performance.md (issue 17): the IVP test set's
//! Robertson, HIRES and Van der Pol (mu = 1000) circuits of `tests/ivp/`, solved by `rodas4`
//! (and `dopri5` where the problem is not stiff) at a sweep of tolerances.
//!
//! ```console
//! $ cargo bench --bench ivp
//! ```
//!
//! A timed iteration is one whole solve from t = 0 to the end time in one `Stepper::advance_auto`
//! call (no intermediate samples, as `solve_ivp` with only `t_span`), with the circuit compiled
//! by the JIT beforehand and a fresh stepper (its sparse LU analysis included). Before timing, one
//! untimed solve gives the largest relative error of a component at the end time against the
//! Test Set's reference, and the work counters. The SciPy side is
//! `benches/ivp/scipy_work_precision.py`, on the same problems and tolerances.

mod common;

use common::{SAMPLES, best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode};
use rnnc::exec::{Backend, BackendKind, ConstInputs, Engine, EngineOptions, InputSource};
use rnnc::ir::Circuit;
use rnnc::solve::{LinearStats, Method, Stats, Stepper};
use rnnc::source::SourceMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// A problem: name, circuit source, end time, atol as a multiple of rtol, stiff, and the Test
/// Set for IVP Solvers' reference solution at the end time (rober.f, hires.f, vdpol.f).
struct Problem {
    name: &'static str,
    src: &'static str,
    t_end: f64,
    atol_factor: f64,
    stiff: bool,
    reference: &'static [f64],
}

// The references with the digits the Test Set publishes.
#[allow(clippy::excessive_precision)]
const PROBLEMS: [Problem; 3] = [
    Problem {
        name: "Robertson",
        src: include_str!("../tests/ivp/robertson.rnn"),
        t_end: 1e11,
        atol_factor: 1e-6,
        stiff: true,
        reference: &[0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050],
    },
    Problem {
        name: "HIRES",
        src: include_str!("../tests/ivp/hires.rnn"),
        t_end: 321.8122,
        atol_factor: 1e-4,
        stiff: false,
        reference: &[
            0.7371312573325668e-3,
            0.1442485726316185e-3,
            0.5888729740967575e-4,
            0.1175651343283149e-2,
            0.2386356198831331e-2,
            0.6238968252742796e-2,
            0.2849998395185769e-2,
            0.2850001604814231e-2,
        ],
    },
    Problem {
        name: "VdP mu=1000",
        src: include_str!("../tests/ivp/vdpol.rnn"),
        t_end: 2.0,
        atol_factor: 1.0,
        stiff: true,
        reference: &[0.1706167732170483e+01, -0.8928097010247975e+00],
    },
];

const RTOLS: [f64; 4] = [1e-4, 1e-6, 1e-8, 1e-10];

fn compile(src: &str) -> Circuit {
    let mut map = SourceMap::new();
    let file = map.add("ivp.rnn", src.to_string());
    rnnc::sema::compile(&mut map, file, None).expect("the IVP circuits compile")
}

/// One solve from the initial state to `t_end`: the end state and the work done.
fn solve<B: Backend + ?Sized>(b: &mut B, method: Method, t_end: f64) -> (Vec<f64>, Stats, Option<LinearStats>) {
    let mut y = b.initial_state();
    let mut stepper = Stepper::new(method, y.len());
    stepper.advance_auto(b, &mut y, 0.0, t_end).expect("the IVP problems solve");
    (y, stepper.stats(), stepper.linear_stats())
}

/// One row of the table.
struct Row {
    problem: &'static str,
    method: &'static str,
    rtol: f64,
    atol: f64,
    error: f64,
    stats: Stats,
    jacobians: u64,
    /// ms per solve, one per criterion sample.
    ms: Vec<f64>,
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(SAMPLES)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .without_plots()
        .configure_from_args();
    let mut rows = Vec::new();
    for p in &PROBLEMS {
        let circuit = compile(p.src);
        let bound = circuit.bind(&[]).expect("the IVP circuits bind");
        let rodas4 = Method::Rodas4 { rtol: 1e-6, atol: 1e-6 };
        let inputs = InputSource::Held(ConstInputs(vec![]));
        let mut engine = Engine::new(&circuit, &bound, inputs, &EngineOptions::new(BackendKind::Jit, rodas4));
        assert!(engine.note().is_none(), "the JIT compiles the IVP circuits");
        let mut group = c.benchmark_group(format!("ivp/{}", p.name));
        group.sampling_mode(SamplingMode::Flat);
        let methods: &[&'static str] = if p.stiff { &["rodas4"] } else { &["rodas4", "dopri5"] };
        for &name in methods {
            for rtol in RTOLS {
                let atol = rtol * p.atol_factor;
                let method = match name {
                    "rodas4" => Method::Rodas4 { rtol, atol },
                    _ => Method::Dopri5 { rtol, atol },
                };
                // The engine gives the JIT the symbolic Jacobian, as `rnnc run` has it.
                engine.set_method(method);
                let sys = &mut engine;
                let (y, stats, linear) = solve(sys, method, p.t_end);
                let error = y.iter().zip(p.reference).map(|(g, w)| ((g - w) / w).abs()).fold(0.0, f64::max);
                let mut ms = Vec::new();
                group.bench_function(BenchmarkId::new(name, format!("{rtol:e}")), |b| {
                    b.iter_custom(|iters| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            black_box(solve(sys, method, p.t_end));
                        }
                        let total = start.elapsed();
                        ms.push(total.as_secs_f64() * 1e3 / iters as f64);
                        total
                    })
                });
                let jacobians = linear.map_or(0, |l| l.jacobians);
                rows.push(Row { problem: p.name, method: name, rtol, atol, error, stats, jacobians, ms });
            }
        }
        group.finish();
    }
    c.final_summary();

    println!("\nWork–precision, rnnc (JIT back-end): error at the end time, work, ms per solve");
    println!(
        "| problem | method | rtol | atol | max rel. error | f evals | Jacobians | steps (rejected) | median ms | best ms |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let ms = |f: fn(&[f64]) -> Option<f64>| f(&r.ms).map_or("-".into(), |v| format!("{v:.2}"));
        println!(
            "| {} | {} | {:.0e} | {:.0e} | {:.1e} | {} | {} | {} ({}) | {} | {} |",
            r.problem,
            r.method,
            r.rtol,
            r.atol,
            r.error,
            r.stats.rhs_evals,
            r.jacobians,
            r.stats.steps,
            r.stats.rejected,
            ms(median),
            ms(best)
        );
    }
}
