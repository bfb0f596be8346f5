//! Throughput of the NP search: HOAP-1 rollouts per second, as `rnnc np` runs them (a batch in
//! parallel on a rayon pool, JIT, 200 Hz control, 1 kHz physics), on 1 and on 2 worker threads.
//!
//! ```console
//! $ cargo bench --bench np
//! ```
//!
//! Each criterion sample runs one batch of [`BATCH`] rollouts of `circuits/hoap1/walk_order2.rnn`
//! for 10 s each (the order-2 rollout of `circuits/hoap1/walk.toml`; that gait stays up for the
//! whole 10 s, so every rollout does the same work). The table at the end gives rollouts per
//! second and simulated seconds per wall second, median and best. See docs/performance.md.

mod common;

use common::{best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode};
use rayon::prelude::*;
use rnnc::exec::EngineOptions;
use rnnc::robot::rollout::Rollout;
use rnnc::robot::run::LoopOptions;
use rnnc::robot::urdf;
use rnnc::robot::world::{DEFAULT_SOLVER_ITERATIONS, PhysicsOptions};
use rnnc::solve::Method;
use rnnc::source::SourceMap;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Rollouts per criterion sample (a multiple of every worker count measured).
const BATCH: usize = 4;
/// Simulated seconds per rollout.
const SECONDS: f64 = 10.0;

fn main() {
    let mut c = Criterion::default().sample_size(common::SAMPLES).configure_from_args();
    let (file, text) = urdf::builtin("hoap1").expect("built-in");
    let mut map = SourceMap::new();
    let id = map.add(file, text);
    let model = urdf::parse(&map, id).expect("parses");
    let path = format!("{}/circuits/hoap1/walk_order2.rnn", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).expect("walk_order2.rnn");
    let file = map.add(path, src);
    let circuit = rnnc::sema::compile(&mut map, file, None).expect("compiles");
    let bound = circuit.bind(&[]).expect("binds");
    // One compiled rollout per worker, rebound for every run (as `rnnc np` does).
    let rollouts: Mutex<Vec<Rollout>> = Mutex::new(Vec::new());
    let make = || Rollout::new(&circuit, &bound, model.clone(), &EngineOptions::default()).expect("binds to HOAP-1");
    let physics = PhysicsOptions { solver_iterations: DEFAULT_SOLVER_ITERATIONS as usize, ..PhysicsOptions::default() };
    let opts = LoopOptions {
        duration: SECONDS,
        control_dt: 0.005,
        circuit_dt: 1e-3,
        method: Method::Rk4,
        noise: 0.0,
        seed: 1,
        stop_after_fall: Some(0.5),
        record: true,
        interpolate_goals: false,
    };
    // Seconds per batch, by worker count.
    let mut records: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
    {
        let mut group = c.benchmark_group("np");
        group.sampling_mode(SamplingMode::Flat).warm_up_time(Duration::from_secs(1));
        for workers in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(workers).build().expect("a thread pool");
            let rec = records.entry(workers).or_default();
            group.bench_function(BenchmarkId::new("hoap1_rollouts", workers), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let start = Instant::now();
                        let fell: usize = pool.install(|| {
                            (0..BATCH as u64)
                                .into_par_iter()
                                .map(|k| {
                                    let o = LoopOptions { seed: opts.seed + k, ..opts };
                                    let spare = rollouts.lock().expect("pool").pop();
                                    let mut r = spare.unwrap_or_else(make);
                                    let out = black_box(r.run(&bound, physics, &o));
                                    rollouts.lock().expect("pool").push(r);
                                    usize::from(out.metrics.fell)
                                })
                                .sum()
                        });
                        total += start.elapsed();
                        assert_eq!(fell, 0, "walk_order2 stays up for its 10 s");
                    }
                    rec.push(total.as_secs_f64() / iters as f64);
                    total
                })
            });
        }
        group.finish();
    }
    c.final_summary();
    println!("\nNP rollouts, HOAP-1, {SECONDS} s each, batches of {BATCH} (median over samples; best in brackets)");
    println!("{:>8} {:>18} {:>22}", "workers", "rollouts/s", "simulated s per s");
    for (workers, v) in &records {
        let (Some(m), Some(b)) = (median(v), best(v)) else { continue };
        println!(
            "{:>8} {:>9.2} [{:>5.2}] {:>13.1} [{:>5.1}]",
            workers,
            BATCH as f64 / m,
            BATCH as f64 / b,
            BATCH as f64 * SECONDS / m,
            BATCH as f64 * SECONDS / b
        );
    }
}
