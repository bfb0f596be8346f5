//! Compile time of the generated sparse family (`rnnc::bench_family`): parse + check alone
//! (`sema::compile`), and the whole way to native code (`sema::compile` + `bind` + `Jit::new`).
//! The `dense` rows are the 10,000-neuron family plus one neuron whose equation sums all of it
//! (`bench_family::dense_layer`): a flat sum of 10,000 terms (`cargo bench --bench compile -- dense`).
//!
//! ```console
//! $ cargo bench --bench compile
//! ```
//!
//! Each iteration starts from the source text in a fresh `SourceMap` (made outside the timed
//! part; the results are dropped outside it too). At the end a table of milliseconds (median over
//! criterion's samples, and the best sample) is printed. See docs/performance.md.

mod common;

use common::{SAMPLES, best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode};
use rnnc::bench_family::{dense_layer, sparse_family};
use rnnc::exec::ConstInputs;
use rnnc::exec::jit::Jit;
use rnnc::source::{FileId, SourceMap};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [100, 1_000, 10_000, 100_000];
/// The family size of the dense-layer case.
const DENSE: usize = 10_000;
const SEED: u64 = 1;

fn parse_check(map: &mut SourceMap, file: FileId) -> rnnc::ir::Circuit {
    rnnc::sema::compile(map, file, None).expect("the family compiles")
}

fn full(map: &mut SourceMap, file: FileId) -> (rnnc::ir::Circuit, Jit<'static>) {
    let circuit = parse_check(map, file);
    let bound = circuit.bind(&[]).expect("the family binds");
    let jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(vec![]))).expect("the JIT compiles the family");
    (circuit, jit)
}

/// ms of each criterion sample (per iteration), by (what, N).
type Records = BTreeMap<(&'static str, usize), Vec<f64>>;

fn bench<T>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    records: &mut Records,
    name: &'static str,
    n: usize,
    src: &str,
    work: fn(&mut SourceMap, FileId) -> T,
) {
    let rec = records.entry((name, n)).or_default();
    group.bench_function(BenchmarkId::new(name, n), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let mut map = SourceMap::new();
                let file = map.add("family.rnn", src.to_string());
                let start = Instant::now();
                let out = black_box(work(&mut map, file));
                total += start.elapsed();
                drop(out);
            }
            rec.push(total.as_secs_f64() * 1e3 / iters as f64);
            total
        })
    });
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(SAMPLES)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .without_plots()
        .configure_from_args();
    let mut records = Records::new();
    for n in SIZES {
        let src = sparse_family(n, SEED);
        let mut group = c.benchmark_group("compile");
        group.sampling_mode(SamplingMode::Flat);
        bench(&mut group, &mut records, "parse_check", n, &src, parse_check);
        bench(&mut group, &mut records, "parse_check_bind_jit", n, &src, full);
        group.finish();
    }
    let src = dense_layer(DENSE, SEED);
    let mut group = c.benchmark_group("compile_dense");
    group.sampling_mode(SamplingMode::Flat);
    bench(&mut group, &mut records, "dense_parse_check", DENSE, &src, parse_check);
    bench(&mut group, &mut records, "dense_parse_check_bind_jit", DENSE, &src, full);
    group.finish();
    c.final_summary();

    print_table(&records, "median", median);
    print_table(&records, "best", best);
}

fn print_table(records: &Records, what: &str, stat: fn(&[f64]) -> Option<f64>) {
    let cell = |name, n| records.get(&(name, n)).and_then(|v| stat(v)).map_or("-".into(), |v| format!("{v:.2}"));
    println!("\nCompile time, ms ({what} of {SAMPLES} samples)");
    println!("| N | parse + check | parse + check + bind + JIT |");
    println!("|---:|---:|---:|");
    for n in SIZES {
        println!("| {n} | {} | {} |", cell("parse_check", n), cell("parse_check_bind_jit", n));
    }
    println!(
        "| {DENSE} + dense | {} | {} |",
        cell("dense_parse_check", DENSE),
        cell("dense_parse_check_bind_jit", DENSE)
    );
}
