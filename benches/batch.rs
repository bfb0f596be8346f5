//! Batched stepping (issue 18): B copies of one circuit advanced by one [`Batch`] against the
//! same B copies advanced one after another by their own [`Engine`]s, RK4 at dt = 1e-3.
//!
//! ```console
//! $ cargo bench --bench batch
//! ```
//!
//! The circuit is `compare.sh`'s kind (see [`circuit`]): 100 neurons, four non-unit weights
//! each. Two kinds of batch: copies that differ in their initial state (a sweep of
//! `--set NEURON=...`: every lane has the same weights), and copies that differ in a param that
//! weighs every equation (`gain`: each lane its own weights). Each timed iteration advances
//! every copy by 100 steps. At the end a table gives ns per neuron-step per copy (median and best
//! of criterion's samples) and the batch's throughput over the separate runs'. See
//! docs/performance.md.

mod common;

use common::{SAMPLES, best, median};
use criterion::{Bencher, BenchmarkId, Criterion, SamplingMode, Throughput};
use rnnc::exec::{Batch, Engine, EngineOptions, InputSource};
use rnnc::ir::{Bound, Circuit, Override};
use rnnc::solve::Stepper;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

const N: usize = 100;
const STEPS: usize = 100;
const DT: f64 = 1e-3;
const LANES: [usize; 3] = [4, 8, 16];

/// The benchmark's circuit: `N / 2` sine pairs of delays in [0.05, 0.5], each neuron with two
/// weak random couplings to neurons of other pairs (weights k/10000, |k| <= 100) and a self
/// weight `1 - d` that keeps the symmetric part of `C - I` negative semi-definite, so it stays
/// bounded however long it runs (the construction of `../shared/bench/gen_circuit.py`). Every
/// weight is multiplied by the param `gain` (1 by default; at most 1 keeps the bound).
fn circuit() -> Circuit {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move |m: u64| {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) % m
    };
    let mut eps = vec![0.0; N];
    let mut terms: Vec<Vec<(usize, i64)>> = vec![Vec::new(); N];
    let mut abs = vec![0i64; N];
    for p in 0..N / 2 {
        let e = (50 + next(451)) as f64 / 1000.0;
        eps[2 * p] = e;
        eps[2 * p + 1] = e;
    }
    for (i, row) in terms.iter_mut().enumerate() {
        while row.len() < 2 {
            let j = next(N as u64) as usize;
            let k = next(201) as i64 - 100;
            if j / 2 == i / 2 || k == 0 || row.iter().any(|&(c, _)| c == j) {
                continue;
            }
            row.push((j, k));
            abs[i] += k.abs();
            abs[j] += k.abs();
        }
    }
    let mut src = String::from("circuit bench {\nparam gain = 1.0;\n");
    for (i, e) in eps.iter().enumerate() {
        let init = if i % 2 == 0 { 0.0 } else { 1.0 };
        src.push_str(&format!("var n{i}({e}) = {init:?};\n"));
    }
    for (i, row) in terms.iter().enumerate() {
        let (a, b) = (i - i % 2, i - i % 2 + 1);
        let self_w = 1.0 - 0.5 * abs[i] as f64 / 10_000.0;
        let pair = if i == a { format!("gain * 1.0 * n{b}") } else { format!("gain * -1.0 * n{a}") };
        src.push_str(&format!("n{i} := gain * {self_w:?} * n{i} + {pair}"));
        for &(j, k) in row {
            src.push_str(&format!(" + gain * {:?} * n{j}", k as f64 / 10_000.0));
        }
        src.push_str(";\n");
    }
    src.push_str("}\n");
    let mut map = rnnc::source::SourceMap::new();
    let id = map.add("bench.rnn", &src);
    rnnc::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("{d:?}\n{src}"))
}

/// `b` binds: lane k sets `name` (a neuron's initial value or `gain`) to a value of its own.
fn binds(c: &Circuit, b: usize, by_param: bool) -> Vec<Bound> {
    (0..b)
        .map(|k| {
            let set = if by_param {
                ("gain".to_string(), 1.0 - 0.001 * k as f64)
            } else {
                (c.neurons[0].name.clone(), 0.1 * k as f64)
            };
            let o: Vec<Override> = rnnc::sema::overrides(c, &[set]).expect("known name");
            c.bind(&o).expect("binds")
        })
        .collect()
}

fn main() {
    let c = circuit();
    let opts = EngineOptions::default();
    let mut crit = Criterion::default().configure_from_args().sample_size(SAMPLES).warm_up_time(Duration::from_secs(1));
    let mut ns: BTreeMap<(String, usize), Vec<f64>> = BTreeMap::new();
    let mut group = crit.benchmark_group("batch");
    group.sampling_mode(SamplingMode::Flat).measurement_time(Duration::from_secs(3));
    for by_param in [false, true] {
        let kind = if by_param { "param" } else { "init" };
        for &b in &LANES {
            let bounds = binds(&c, b, by_param);
            group.throughput(Throughput::Elements((N * STEPS * b) as u64));
            let mut batch = Batch::new(&c, &bounds, &InputSource::defaults(&c, &bounds[0]), &opts);
            assert!(batch.is_wide(), "the family is table rows only");
            let rec = ns.entry((format!("{kind}/batch"), b)).or_default();
            group.bench_function(BenchmarkId::new(format!("{kind}/batch"), b), |bench| {
                timed(bench, rec, b, |t, t1| batch.advance(t, t1, Some(DT)).expect("finite"))
            });
            let mut engines: Vec<Engine> =
                bounds.iter().map(|bd| Engine::new(&c, bd, InputSource::defaults(&c, bd), &opts)).collect();
            let mut steppers: Vec<Stepper> = engines.iter().map(Engine::stepper).collect();
            let mut ys: Vec<Vec<f64>> = engines.iter().map(rnnc::exec::Backend::initial_state).collect();
            let rec = ns.entry((format!("{kind}/separate"), b)).or_default();
            group.bench_function(BenchmarkId::new(format!("{kind}/separate"), b), |bench| {
                timed(bench, rec, b, |t, t1| {
                    for ((e, s), y) in engines.iter_mut().zip(&mut steppers).zip(&mut ys) {
                        e.advance(s, y, t, t1, DT).expect("finite");
                    }
                })
            });
        }
    }
    group.finish();
    println!("\nns per neuron-step per copy (N = {N}, RK4): median [best]; throughput = separate / batch");
    println!("{:>6} {:>6} {:>18} {:>18} {:>11}", "copies", "differ", "batch", "separate", "throughput");
    for kind in ["init", "param"] {
        for &b in &LANES {
            let get = |w: &str| ns.get(&(format!("{kind}/{w}"), b)).map(|v| (median(v), best(v)));
            if let (Some((Some(bm), Some(bb))), Some((Some(sm), Some(sb)))) = (get("batch"), get("separate")) {
                println!("{b:>6} {kind:>6} {bm:>9.2} [{bb:>5.2}] {sm:>9.2} [{sb:>5.2}] {:>10.2}x", sm / bm);
            }
        }
    }
}

/// Times `advance(t, t + STEPS * DT)` over criterion's iterations, time running on from one
/// iteration to the next, and records ns per neuron-step per copy (`copies` of them) in `rec`.
fn timed(bench: &mut Bencher, rec: &mut Vec<f64>, copies: usize, mut advance: impl FnMut(f64, f64)) {
    let mut t = 0.0;
    bench.iter_custom(|iters| {
        let start = Instant::now();
        for _ in 0..iters {
            let t1 = t + STEPS as f64 * DT;
            advance(t, t1);
            t = t1;
        }
        let e = start.elapsed();
        rec.push(e.as_secs_f64() * 1e9 / (iters as f64 * (N * STEPS * copies) as f64));
        e
    });
}
