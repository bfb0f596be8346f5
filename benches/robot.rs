//! Speed of the simulated robots: physics steps per second and the real-time factor at 1 kHz,
//! single-threaded, for each robot standing in its initial posture (the servos holding it), and
//! for the closed loop with its `stand.rnn` circuit (JIT, 200 Hz control, sensors and metrics);
//! for HOAP-1 also with PD servos (`ServoModel::Pd`) at 1 and 2 solver iterations.
//!
//! ```console
//! $ cargo bench --bench robot
//! ```
//!
//! Each criterion sample times a whole 1 s of simulated time (1000 physics steps) from a freshly
//! built world, so every sample does the same work. The table at the end gives the median and
//! the best sample as steps per second and × real time. See docs/performance.md.

mod common;

use common::{best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode};
use rnnc::exec::EngineOptions;
use rnnc::robot::model::RobotModel;
use rnnc::robot::rollout::Rollout;
use rnnc::robot::run::LoopOptions;
use rnnc::robot::urdf;
use rnnc::robot::world::{DEFAULT_SOLVER_ITERATIONS, PhysicsOptions, ServoModel, World};
use rnnc::solve::Method;
use rnnc::source::SourceMap;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const ROBOTS: [&str; 3] = ["hoap1", "bioloid", "biped12"];
const STEPS: usize = 1000;

fn model(name: &str) -> RobotModel {
    let (file, text) = urdf::builtin(name).expect("built-in");
    let mut map = SourceMap::new();
    let id = map.add(file, text);
    urdf::parse(&map, id).expect("parses")
}

/// Seconds per simulated second, by (what, robot, iterations).
type Records = BTreeMap<(&'static str, &'static str, usize), Vec<f64>>;

fn main() {
    let mut c = Criterion::default().sample_size(common::SAMPLES).configure_from_args();
    let mut records = Records::new();
    {
        let mut group = c.benchmark_group("robot");
        group.sampling_mode(SamplingMode::Flat).warm_up_time(Duration::from_secs(1));
        for name in ROBOTS {
            let m = model(name);
            let default = m.solver_iterations.unwrap_or(DEFAULT_SOLVER_ITERATIONS as usize);
            let mut iterations = vec![2, default];
            iterations.dedup();
            let mut cases: Vec<(&'static str, ServoModel, usize)> =
                iterations.iter().map(|&it| ("physics", ServoModel::Motor, it)).collect();
            // PD servos (docs/robots.md §4) need the armature HOAP-1's file gives to be stable.
            if name == "hoap1" {
                cases.extend([("physics pd", ServoModel::Pd, 1), ("physics pd", ServoModel::Pd, 2)]);
            }
            for (what, servo, it) in cases {
                let rec = records.entry((what, name, it)).or_default();
                group.bench_function(bench_id(what, name, it), |b| {
                    b.iter_custom(|iters| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            let mut w = World::new(
                                m.clone(),
                                PhysicsOptions { solver_iterations: it, servo, ..PhysicsOptions::default() },
                            );
                            let start = Instant::now();
                            for _ in 0..STEPS {
                                black_box(w.step()).expect("no blow-up");
                            }
                            total += start.elapsed();
                        }
                        rec.push(total.as_secs_f64() / iters as f64);
                        total
                    })
                });
            }
            // The closed loop with the robot's stand circuit, at the robot's default iterations.
            let src = std::fs::read_to_string(format!("{}/circuits/{name}/stand.rnn", env!("CARGO_MANIFEST_DIR")))
                .expect("stand.rnn");
            let mut map = SourceMap::new();
            let file = map.add("stand.rnn", src);
            let circuit = rnnc::sema::compile(&mut map, file, None).expect("compiles");
            let bound = circuit.bind(&[]).expect("binds");
            let mut rollout =
                Rollout::new(&circuit, &bound, m.clone(), &EngineOptions::default()).expect("binds to the robot");
            let opts = LoopOptions {
                duration: STEPS as f64 * 1e-3,
                control_dt: 0.005,
                circuit_dt: 1e-3,
                method: Method::Rk4,
                noise: 0.0,
                seed: 0,
                stop_after_fall: None,
                record: true,
                interpolate_goals: false,
            };
            let mut loops = vec![("closed loop", ServoModel::Motor, default)];
            if name == "hoap1" {
                loops.push(("closed loop pd", ServoModel::Pd, 1));
            }
            for (what, servo, it) in loops {
                let physics = PhysicsOptions { solver_iterations: it, servo, ..PhysicsOptions::default() };
                let rec = records.entry((what, name, it)).or_default();
                group.bench_function(bench_id(what, name, it), |b| {
                    b.iter_custom(|iters| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            let start = Instant::now();
                            let out = black_box(rollout.run(&bound, physics, &opts));
                            total += start.elapsed();
                            assert!(out.error.is_none());
                        }
                        rec.push(total.as_secs_f64() / iters as f64);
                        total
                    })
                });
            }
        }
        group.finish();
    }
    c.final_summary();
    println!("\nrobot speed at 1 kHz physics, one core (median over samples; best in brackets)");
    println!("{:<15} {:<8} {:>10} {:>16} {:>16}", "what", "robot", "iterations", "steps/s", "× real time");
    for ((what, name, it), v) in &records {
        let (Some(m), Some(b)) = (median(v), best(v)) else { continue };
        println!(
            "{:<15} {:<8} {:>10} {:>9.0} [{:>5.0}] {:>9.1} [{:>4.1}]",
            what,
            name,
            it,
            STEPS as f64 / m,
            STEPS as f64 / b,
            1.0 / m,
            1.0 / b
        );
    }
}

/// Criterion's id of a row: `physics/hoap1`, `physics-pd/hoap1`, `loop/hoap1`, ... by iterations.
fn bench_id(what: &str, robot: &str, iterations: usize) -> BenchmarkId {
    BenchmarkId::new(format!("{}/{robot}", what.replace("closed ", "").replace(' ', "-")), iterations)
}
