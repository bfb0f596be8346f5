//! The gated cells of seed 001 (`circuits/seed001/lstm.rnn`: 12 -> LSTM(100) -> Dense(12), 46,412
//! params; `circuits/seed001/gru.rnn`: 12 -> GRU(100) -> Dense(12), 35,412 params): compile time
//! and the cost of one Euler step at dt = eps = 1, against plain Rust.
//!
//! ```console
//! $ cargo bench --bench cells
//! ```
//!
//! For each model:
//!
//! - `front_end`: parse + check to an `ir::Circuit` (`sema::compile`, stdlib included), from the
//!   source text in a fresh `SourceMap`;
//! - `jit_compile`: `Jit::new` from the checked circuit and a `Bound` (made outside the timed
//!   part: random weights, bound once);
//! - `jit_step`, `interp_step`: one Euler step at dt = 1 through `solve::Stepper` (the JIT takes
//!   its fused step), the weights random, the inputs held constant;
//! - `matvec`: the dense mat-vec products of the same sizes alone, in plain Rust (x . kernel,
//!   h . recurrent_kernel, h . dense kernel; naive loops over weights stored output-major, one f64
//!   accumulator per output, summed in index order as the circuit sums);
//! - `matvec_axpy`: the same products looping over the Keras (input-major) layout, accumulating
//!   into the output vector (a loop the compiler vectorises): what an unfussy Rust mat-vec gets;
//! - `hand_step`: a whole step written by hand: the `matvec` products plus the gate
//!   nonlinearities (Keras formulas, as stdlib/lstm.rnn and stdlib/gru.rnn) and the Dense output.
//!
//! The steps run [`STEPS`] per timed call, from the same state every time; the figures are per
//! step. Before timing, the JIT, the interpreter and the hand-written step are checked to reach
//! the same state after [`STEPS`] steps. At the end a table of medians (and best samples) and the
//! ratios is printed. See docs/performance.md.

mod common;

use common::{SAMPLES, best, median};
use criterion::{BenchmarkId, Criterion, SamplingMode};
use rnnc::exec::jit::Jit;
use rnnc::exec::{Backend, ConstInputs, Interp};
use rnnc::ir::{ArrayKind, Bound, Circuit, Override};
use rnnc::solve::{Method, Stepper};
use rnnc::source::SourceMap;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const IN: usize = 12;
const H: usize = 100;
const OUT: usize = 12;
/// Steps per timed call of the step benchmarks.
const STEPS: usize = 20;
const SEED: u64 = 1;

/// splitmix64: reproducible weights without an RNG API.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-a, a].
    fn uniform(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Cell {
    Lstm,
    Gru,
}

impl Cell {
    fn name(self) -> &'static str {
        match self {
            Cell::Lstm => "lstm",
            Cell::Gru => "gru",
        }
    }
    fn path(self) -> String {
        format!("{}/circuits/seed001/{}.rnn", env!("CARGO_MANIFEST_DIR"), self.name())
    }
    /// Gate blocks: 4 for the LSTM, 3 for the GRU.
    fn gates(self) -> usize {
        match self {
            Cell::Lstm => 4,
            Cell::Gru => 3,
        }
    }
    /// State arrays in the order the hand-written state keeps them.
    fn states(self) -> &'static [&'static str] {
        match self {
            Cell::Lstm => &["lstm.h_prev", "lstm.c_prev"],
            Cell::Gru => &["gru.h_prev"],
        }
    }
}

fn front_end(src: &str) -> Circuit {
    let mut map = SourceMap::new();
    let file = map.add("cell.rnn", src.to_string());
    rnnc::sema::compile(&mut map, file, None).expect("the model checks")
}

/// Random weights for every param array (uniform in [-0.2, 0.2]).
fn random_overrides(circuit: &Circuit, seed: u64) -> Vec<Override> {
    let mut rng = Rng(seed);
    let mut out = Vec::new();
    for a in circuit.arrays.iter().filter(|a| a.kind == ArrayKind::Param) {
        for k in 0..a.len() {
            out.push(Override::Param(a.first + k, rng.uniform(0.2)));
        }
    }
    out
}

/// A param array's bound values, row-major.
fn param_array(circuit: &Circuit, bound: &Bound, name: &str) -> Vec<f64> {
    let a = circuit.array(name).unwrap_or_else(|| panic!("no array {name}"));
    bound.params[a.first..a.first + a.len()].to_vec()
}

/// `[rows, cols]` row-major to `[cols, rows]` row-major.
fn transpose(w: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut t = vec![0.0; w.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = w[r * cols + c];
        }
    }
    t
}

fn sigmoid(a: f64) -> f64 {
    1.0 / (1.0 + (-a).exp())
}

/// out[n] = sum_j w[n, j] * x[j], `w` output-major `[out.len(), x.len()]`, one accumulator per
/// output, j ascending.
#[inline(never)]
fn matvec(w: &[f64], x: &[f64], out: &mut [f64]) {
    let m = x.len();
    for (o, row) in out.iter_mut().zip(w.chunks_exact(m)) {
        let mut acc = 0.0;
        for (wj, xj) in row.iter().zip(x) {
            acc += wj * xj;
        }
        *o = acc;
    }
}

/// out = x . w, `w` input-major `[x.len(), out.len()]` (Keras layout), accumulating into `out`.
#[inline(never)]
fn matvec_axpy(w: &[f64], x: &[f64], out: &mut [f64]) {
    let n = out.len();
    out.fill(0.0);
    for (row, &xj) in w.chunks_exact(n).zip(x) {
        for (o, wj) in out.iter_mut().zip(row) {
            *o += wj * xj;
        }
    }
}

/// The hand-written model: weights output-major (transposed from Keras's layout), buffers
/// preallocated.
struct Hand {
    cell: Cell,
    /// `[G*H, IN]`.
    kernel_t: Vec<f64>,
    /// `[G*H, H]`.
    recurrent_t: Vec<f64>,
    /// `[OUT, H]`.
    dense_t: Vec<f64>,
    /// Keras layout: the LSTM's `[4H]`, the GRU's `[2, 3H]`.
    bias: Vec<f64>,
    dense_bias: Vec<f64>,
    /// Keras layout, for the axpy mat-vec.
    kernel: Vec<f64>,
    recurrent: Vec<f64>,
    dense: Vec<f64>,
    zx: Vec<f64>,
    zh: Vec<f64>,
    y: Vec<f64>,
}

impl Hand {
    fn new(cell: Cell, circuit: &Circuit, bound: &Bound) -> Hand {
        let g = cell.gates() * H;
        let p = cell.name();
        let kernel = param_array(circuit, bound, &format!("{p}.kernel"));
        let recurrent = param_array(circuit, bound, &format!("{p}.recurrent_kernel"));
        let dense = param_array(circuit, bound, "dense.kernel");
        Hand {
            cell,
            kernel_t: transpose(&kernel, IN, g),
            recurrent_t: transpose(&recurrent, H, g),
            dense_t: transpose(&dense, H, OUT),
            bias: param_array(circuit, bound, &format!("{p}.bias")),
            dense_bias: param_array(circuit, bound, "dense.bias"),
            kernel,
            recurrent,
            dense,
            zx: vec![0.0; g],
            zh: vec![0.0; g],
            y: vec![0.0; OUT],
        }
    }

    /// The mat-vecs of one step alone (the input to the dense layer is `h`).
    fn matvecs(&mut self, x: &[f64], h: &[f64]) {
        matvec(&self.kernel_t, x, &mut self.zx);
        matvec(&self.recurrent_t, h, &mut self.zh);
        matvec(&self.dense_t, h, &mut self.y);
    }

    fn matvecs_axpy(&mut self, x: &[f64], h: &[f64]) {
        matvec_axpy(&self.kernel, x, &mut self.zx);
        matvec_axpy(&self.recurrent, h, &mut self.zh);
        matvec_axpy(&self.dense, h, &mut self.y);
    }

    /// One step: `state` is `[h_prev | c_prev]` (LSTM) or `h_prev` (GRU), updated in place;
    /// `self.y` is the Dense layer's output of the new `h`.
    fn step(&mut self, x: &[f64], state: &mut [f64]) {
        matvec(&self.kernel_t, x, &mut self.zx);
        matvec(&self.recurrent_t, &state[..H], &mut self.zh);
        let (zx, zh, b) = (&self.zx, &self.zh, &self.bias);
        match self.cell {
            Cell::Lstm => {
                let (h, c) = state.split_at_mut(H);
                for n in 0..H {
                    let z = |k: usize| b[k * H + n] + zx[k * H + n] + zh[k * H + n];
                    let i = sigmoid(z(0));
                    let f = sigmoid(z(1));
                    let g = z(2).tanh();
                    let o = sigmoid(z(3));
                    c[n] = f * c[n] + i * g;
                    h[n] = o * c[n].tanh();
                }
            }
            Cell::Gru => {
                let h = &mut *state;
                let b1 = 3 * H;
                for n in 0..H {
                    let z = sigmoid(zx[n] + b[n] + (zh[n] + b[b1 + n]));
                    let r = sigmoid(zx[H + n] + b[H + n] + (zh[H + n] + b[b1 + H + n]));
                    let hh = (zx[2 * H + n] + b[2 * H + n] + r * (zh[2 * H + n] + b[b1 + 2 * H + n])).tanh();
                    h[n] = z * h[n] + (1.0 - z) * hh;
                }
            }
        }
        matvec(&self.dense_t, &state[..H], &mut self.y);
        for (y, b) in self.y.iter_mut().zip(&self.dense_bias) {
            *y += b;
        }
    }
}

/// Per-record figures of each criterion sample (ms for compiles, µs per step for steps), by
/// (what, cell).
type Records = BTreeMap<(&'static str, Cell), Vec<f64>>;

fn bench_call(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    records: &mut Records,
    name: &'static str,
    cell: Cell,
    unit_ns: f64,
    per_call: usize,
    mut run: impl FnMut(),
) {
    let rec = records.entry((name, cell)).or_default();
    group.bench_function(BenchmarkId::new(name, cell.name()), |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                run();
            }
            let elapsed = start.elapsed();
            rec.push(elapsed.as_nanos() as f64 / (iters as f64 * per_call as f64) / unit_ns);
            elapsed
        })
    });
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn run_cell(c: &mut Criterion, records: &mut Records, cell: Cell) {
    let src = std::fs::read_to_string(cell.path()).expect("the model's source");
    let circuit = front_end(&src);
    let overrides = random_overrides(&circuit, SEED);
    let bound = circuit.bind(&overrides).expect("the model binds");
    let mut rng = Rng(SEED + 100);
    let x: Vec<f64> = (0..IN).map(|_| rng.uniform(1.0)).collect();
    assert_eq!(circuit.inputs().len(), IN);

    // Compile times.
    let mut group = c.benchmark_group("cells_compile");
    group.sampling_mode(SamplingMode::Flat);
    let rec = records.entry(("front_end", cell)).or_default();
    group.bench_function(BenchmarkId::new("front_end", cell.name()), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let mut map = SourceMap::new();
                let file = map.add("cell.rnn", src.clone());
                let start = Instant::now();
                let out = black_box(rnnc::sema::compile(&mut map, file, None).expect("the model checks"));
                total += start.elapsed();
                drop(out);
            }
            rec.push(total.as_secs_f64() * 1e3 / iters as f64);
            total
        })
    });
    let rec = records.entry(("jit_compile", cell)).or_default();
    group.bench_function(BenchmarkId::new("jit_compile", cell.name()), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                let jit =
                    black_box(Jit::new(&circuit, &bound, Box::new(ConstInputs(x.clone()))).expect("the JIT compiles"));
                total += start.elapsed();
                drop(jit);
            }
            rec.push(total.as_secs_f64() * 1e3 / iters as f64);
            total
        })
    });
    group.finish();

    // The runners, and a check that they agree.
    let mut jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(x.clone()))).expect("the JIT compiles");
    let mut interp = Interp::new(&circuit, &bound, Box::new(ConstInputs(x.clone())));
    let mut hand = Hand::new(cell, &circuit, &bound);
    let states = circuit.states();
    let n = states.len();
    // Where each hand-written state element sits in the solver's state vector.
    let mut where_ = Vec::new();
    for name in cell.states() {
        let a = circuit.array(name).unwrap_or_else(|| panic!("no array {name}"));
        for k in 0..a.len() {
            where_.push(states.iter().position(|&s| s == a.first + k).expect("a state neuron"));
        }
    }
    assert_eq!(where_.len(), n, "the hand-written state covers the circuit's");
    let y0 = jit.initial_state();
    let span = STEPS as f64;
    let mut jit_stepper = Stepper::new(Method::Euler, n);
    let mut y_jit = y0.clone();
    jit_stepper.advance(&mut jit, &mut y_jit, 0.0, span, 1.0).unwrap();
    assert_eq!(jit_stepper.stats().steps, STEPS as u64);
    let mut int_stepper = Stepper::new(Method::Euler, n);
    let mut y_int = y0.clone();
    int_stepper.advance(&mut interp, &mut y_int, 0.0, span, 1.0).unwrap();
    let s0: Vec<f64> = where_.iter().map(|&i| y0[i]).collect();
    let mut s_hand = s0.clone();
    for _ in 0..STEPS {
        hand.step(&x, &mut s_hand);
    }
    let y_hand: Vec<f64> = {
        let mut v = vec![0.0; n];
        for (k, &i) in where_.iter().enumerate() {
            v[i] = s_hand[k];
        }
        v
    };
    assert!(max_diff(&y_jit, &y_int) <= 1e-12, "{}: JIT and interpreter differ", cell.name());
    assert!(max_diff(&y_jit, &y_hand) <= 1e-9, "{}: JIT and hand-written step differ", cell.name());
    assert!(y_jit.iter().any(|v| v.abs() > 1e-3), "{}: the state moves", cell.name());
    eprintln!(
        "{}: {} neurons, {} states, {} expression nodes, JIT shape {:?}, {:?}",
        cell.name(),
        circuit.neurons.len(),
        n,
        circuit.exprs.len(),
        jit.shape(),
        jit.stats()
    );

    // Step times, µs per step.
    let mut group = c.benchmark_group("cells_step");
    group.sampling_mode(SamplingMode::Flat);
    let mut y = y0.clone();
    bench_call(&mut group, records, "jit_step", cell, 1e3, STEPS, || {
        y.copy_from_slice(&y0);
        jit_stepper.advance(&mut jit, black_box(&mut y), 0.0, span, 1.0).unwrap();
    });
    bench_call(&mut group, records, "interp_step", cell, 1e3, STEPS, || {
        y.copy_from_slice(&y0);
        int_stepper.advance(&mut interp, black_box(&mut y), 0.0, span, 1.0).unwrap();
    });
    let mut s = s0.clone();
    bench_call(&mut group, records, "hand_step", cell, 1e3, STEPS, || {
        s.copy_from_slice(&s0);
        for _ in 0..STEPS {
            hand.step(black_box(&x), black_box(&mut s));
        }
    });
    let h: Vec<f64> = s_hand[..H].to_vec();
    bench_call(&mut group, records, "matvec", cell, 1e3, STEPS, || {
        for _ in 0..STEPS {
            hand.matvecs(black_box(&x), black_box(&h));
        }
        black_box(&hand.zh);
    });
    bench_call(&mut group, records, "matvec_axpy", cell, 1e3, STEPS, || {
        for _ in 0..STEPS {
            hand.matvecs_axpy(black_box(&x), black_box(&h));
        }
        black_box(&hand.zh);
    });
    group.finish();
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(SAMPLES)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .without_plots()
        .configure_from_args();
    let mut records = Records::new();
    for cell in [Cell::Lstm, Cell::Gru] {
        run_cell(&mut c, &mut records, cell);
    }
    c.final_summary();
    print_table(&records, "median", median);
    print_table(&records, "best", best);
}

fn print_table(records: &Records, what: &str, stat: fn(&[f64]) -> Option<f64>) {
    let get = |name, cell| records.get(&(name, cell)).and_then(|v| stat(v));
    let cell_text = |v: Option<f64>, prec: usize| v.map_or("-".to_string(), |v| format!("{v:.prec$}"));
    let ratio = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a / b);
    println!("\nSeed 001's cells ({what} of {SAMPLES} samples): compile in ms, one Euler step (dt = 1) in µs");
    println!(
        "| model | front end (ms) | JIT compile (ms) | JIT step (µs) | interp step (µs) | hand-written step (µs) | mat-vec (µs) | mat-vec, axpy (µs) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for cell in [Cell::Lstm, Cell::Gru] {
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            cell.name(),
            cell_text(get("front_end", cell), 1),
            cell_text(get("jit_compile", cell), 1),
            cell_text(get("jit_step", cell), 1),
            cell_text(get("interp_step", cell), 1),
            cell_text(get("hand_step", cell), 1),
            cell_text(get("matvec", cell), 1),
            cell_text(get("matvec_axpy", cell), 1),
        );
    }
    println!(
        "\n| model | JIT step / mat-vec | JIT step / mat-vec (axpy) | JIT step / hand-written step | interp / JIT | JIT compile / 100 ms | front end + JIT compile / 100 ms |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for cell in [Cell::Lstm, Cell::Gru] {
        let j = get("jit_step", cell);
        let compile = get("jit_compile", cell);
        let both = compile.zip(get("front_end", cell)).map(|(a, b)| a + b);
        println!(
            "| {} | {}x | {}x | {}x | {}x | {}x | {}x |",
            cell.name(),
            cell_text(ratio(j, get("matvec", cell)), 2),
            cell_text(ratio(j, get("matvec_axpy", cell)), 2),
            cell_text(ratio(j, get("hand_step", cell)), 2),
            cell_text(ratio(get("interp_step", cell), j), 1),
            cell_text(compile.map(|v| v / 100.0), 2),
            cell_text(both.map(|v| v / 100.0), 2),
        );
    }
}
