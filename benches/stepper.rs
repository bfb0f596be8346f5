//! RK4 step time per neuron: the JIT, the interpreter and a hand-written Rust baseline over CSR
//! arrays, on the generated sparse family of `rnnc::bench_family` (about four reads per neuron).
//!
//! ```console
//! $ cargo bench --bench stepper
//! ```
//!
//! Every benchmark advances the same system from the same state over a fixed number of steps of
//! dt = 1e-3 (fewer steps for larger N, so one iteration is about 2e5 neuron-steps); criterion's
//! throughput is neuron-steps per second. At the end a table of ns per neuron-step (median over
//! criterion's samples, and
//! the best sample) and the ratios is printed. See docs/performance.md.

mod common;

use common::{SAMPLES, best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use rnnc::bench_family::{sparse_family, sparse_family_csr, sparse_family_init};
use rnnc::exec::jit::Jit;
use rnnc::exec::{Backend, ConstInputs, Interp};
use rnnc::solve::{Method, Rhs, Stepper};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 5] = [2, 100, 1_000, 10_000, 100_000];
const SEED: u64 = 1;
const DT: f64 = 1e-3;

/// Steps per timed iteration: about 2e5 neuron-steps, between 2 and 1000 steps.
fn steps_for(n: usize) -> usize {
    (200_000 / n).clamp(2, 1000)
}

/// The baseline: the family as CSR arrays, integrated by a plain RK4 with preallocated buffers.
struct CsrSystem {
    eps: Vec<f64>,
    row_start: Vec<usize>,
    cols: Vec<usize>,
    weights: Vec<f64>,
}

impl CsrSystem {
    /// k_i = (sum_e w_e * y[col_e] - y_i) / eps_i.
    fn derivative(&self, y: &[f64], k: &mut [f64]) {
        for (i, (ki, row)) in k.iter_mut().zip(self.row_start.windows(2)).enumerate() {
            let mut rhs = 0.0;
            for e in row[0]..row[1] {
                rhs += self.weights[e] * y[self.cols[e]];
            }
            *ki = (rhs - y[i]) / self.eps[i];
        }
    }
}

struct CsrRk4 {
    sys: CsrSystem,
    k: [Vec<f64>; 4],
    ytmp: Vec<f64>,
}

impl CsrRk4 {
    fn new(n: usize, seed: u64) -> Self {
        let (eps, row_start, cols, weights) = sparse_family_csr(n, seed);
        CsrRk4 {
            sys: CsrSystem { eps, row_start, cols, weights },
            k: std::array::from_fn(|_| vec![0.0; n]),
            ytmp: vec![0.0; n],
        }
    }

    fn step(&mut self, y: &mut [f64], h: f64) {
        let [k1, k2, k3, k4] = &mut self.k;
        let ytmp = &mut self.ytmp;
        let half = 0.5 * h;
        self.sys.derivative(y, k1);
        for ((t, &yi), &ki) in ytmp.iter_mut().zip(&*y).zip(&*k1) {
            *t = yi + half * ki;
        }
        self.sys.derivative(ytmp, k2);
        for ((t, &yi), &ki) in ytmp.iter_mut().zip(&*y).zip(&*k2) {
            *t = yi + half * ki;
        }
        self.sys.derivative(ytmp, k3);
        for ((t, &yi), &ki) in ytmp.iter_mut().zip(&*y).zip(&*k3) {
            *t = yi + h * ki;
        }
        self.sys.derivative(ytmp, k4);
        let sixth = h / 6.0;
        for ((((yi, &a), &b), &c), &d) in y.iter_mut().zip(&*k1).zip(&*k2).zip(&*k3).zip(&*k4) {
            *yi += sixth * (a + 2.0 * (b + c) + d);
        }
    }

    fn run(&mut self, y: &mut [f64], steps: usize) {
        for _ in 0..steps {
            self.step(y, DT);
        }
    }
}

/// ns per neuron-step of each criterion sample, by (back-end, N).
type Records = BTreeMap<(&'static str, usize), Vec<f64>>;

/// Benchmarks `run` (one call = `neuron_steps` neuron-steps), recording ns per neuron-step.
fn bench(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    records: &mut Records,
    name: &'static str,
    n: usize,
    neuron_steps: usize,
    mut run: impl FnMut(),
) {
    group.throughput(Throughput::Elements(neuron_steps as u64));
    let rec = records.entry((name, n)).or_default();
    group.bench_function(BenchmarkId::new(name, n), |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                run();
            }
            let elapsed = start.elapsed();
            rec.push(elapsed.as_nanos() as f64 / (iters as f64 * neuron_steps as f64));
            elapsed
        })
    });
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(SAMPLES)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .without_plots()
        .configure_from_args();
    let mut records = Records::new();
    for n in SIZES {
        let steps = steps_for(n);
        let span = steps as f64 * DT;
        let src = sparse_family(n, SEED);
        let mut map = rnnc::source::SourceMap::new();
        let file = map.add("family.rnn", src);
        let circuit = rnnc::sema::compile(&mut map, file, None).expect("the family compiles");
        let bound = circuit.bind(&[]).expect("the family binds");
        let y0 = sparse_family_init(n, SEED);
        let mut jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(vec![]))).expect("the JIT compiles the family");
        let mut interp = Interp::new(&circuit, &bound, Box::new(ConstInputs(vec![])));
        let mut csr = CsrRk4::new(n, SEED);
        assert_eq!(jit.initial_state(), y0);
        assert_eq!(jit.len(), n);

        // The three compute the same trajectory (checked once, over one iteration's steps).
        let mut stepper = Stepper::new(Method::Rk4, n);
        let mut y_jit = y0.clone();
        stepper.advance(&mut jit, &mut y_jit, 0.0, span, DT).unwrap();
        assert_eq!(stepper.stats().steps, steps as u64, "one iteration is {steps} steps");
        let mut y_int = y0.clone();
        Stepper::new(Method::Rk4, n).advance(&mut interp, &mut y_int, 0.0, span, DT).unwrap();
        let mut y_csr = y0.clone();
        csr.run(&mut y_csr, steps);
        assert!(max_diff(&y_jit, &y_int) <= 1e-12, "N = {n}: JIT and interpreter differ");
        assert!(max_diff(&y_jit, &y_csr) <= 1e-9, "N = {n}: JIT and CSR baseline differ");

        let mut group = c.benchmark_group("rk4_step");
        group.sampling_mode(SamplingMode::Flat);
        let neuron_steps = n * steps;
        let mut y = y0.clone();
        // Each iteration restarts from y0, so long runs stay on the same (bounded) trajectory.
        bench(&mut group, &mut records, "jit", n, neuron_steps, || {
            y.copy_from_slice(&y0);
            stepper.advance(&mut jit, black_box(&mut y), 0.0, span, DT).unwrap();
        });
        let mut stepper = Stepper::new(Method::Rk4, n);
        bench(&mut group, &mut records, "interp", n, neuron_steps, || {
            y.copy_from_slice(&y0);
            stepper.advance(&mut interp, black_box(&mut y), 0.0, span, DT).unwrap();
        });
        bench(&mut group, &mut records, "csr", n, neuron_steps, || {
            y.copy_from_slice(&y0);
            csr.run(black_box(&mut y), steps);
        });
        group.finish();
    }
    c.final_summary();

    // The median is the usual figure; the best sample is less sensitive to other work on the
    // machine (it can only be slowed down by it).
    print_table(&records, "median", median);
    print_table(&records, "best", best);
}

fn print_table(records: &Records, what: &str, stat: fn(&[f64]) -> Option<f64>) {
    let get = |name, n| records.get(&(name, n)).and_then(|v| stat(v));
    let cell = |v: Option<f64>, prec: usize| v.map_or("-".to_string(), |v| format!("{v:.prec$}"));
    let ratio = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a / b);
    println!("\nRK4, dt = {DT}: ns per neuron-step = time per step / N ({what} of {SAMPLES} samples)");
    println!("| N | steps/iter | JIT | interp | CSR | JIT vs CSR (CSR/JIT) | JIT vs interp (interp/JIT) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for n in SIZES {
        let (j, i, c) = (get("jit", n), get("interp", n), get("csr", n));
        println!(
            "| {n} | {} | {} | {} | {} | {}x | {}x |",
            steps_for(n),
            cell(j, 2),
            cell(i, 2),
            cell(c, 2),
            cell(ratio(c, j), 2),
            cell(ratio(i, j), 1)
        );
    }
}
