//! The memory case of issue 13: the gradient over 10⁵ RK4 steps of a 1,000-neuron circuit, with
//! respect to all of its 5,000 params, by BPTT with checkpoints (docs/learn.md,
//! docs/performance.md). Measure its peak memory with
//!
//! ```console
//! $ cargo build --release --example learn_memory
//! $ /usr/bin/time -v target/release/examples/learn_memory
//! ```
//!
//! and read "Maximum resident set size". Arguments `N STEPS` change the size (default 1000
//! 100000); a third argument `full` keeps every record instead (only for small runs).

use rnnc::bench_family::rnn_family;
use rnnc::exec::ProgramBackend;
use rnnc::learn::{Bptt, Checkpoints, InputRows, MeanSquared, Problem, Spec, Wrt};
use rnnc::solve::Method;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let steps: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let full = args.get(3).is_some_and(|a| a == "full");
    let t0 = Instant::now();
    let src = rnn_family(n, 4, 1);
    let mut map = rnnc::source::SourceMap::new();
    let file = map.add("rnn.rnn", src);
    let circuit = match rnnc::sema::compile(&mut map, file, None) {
        Ok(c) => c,
        Err(d) => {
            eprintln!("{d:?}");
            std::process::exit(1);
        }
    };
    let states = circuit.states();
    // Ten neurons observed every 100th step.
    let targets: Vec<usize> = states.iter().copied().step_by((n / 10).max(1)).take(10).collect();
    let spec = Spec {
        method: Method::Rk4,
        h: 0.01,
        fixed: vec![],
        wrt: (0..circuit.params.len()).map(Wrt::Param).collect(),
        targets: targets.clone(),
        backend: ProgramBackend::Jit,
    };
    let problem = match Problem::new(&circuit, spec) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let mut bptt = match Bptt::new(&problem) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let compiled = t0.elapsed();
    if full {
        bptt.set_checkpoints(Checkpoints::Auto { max_bytes: usize::MAX });
    }
    let mut loss = MeanSquared::new(
        (0..=steps).step_by(100).map(|k| (k, vec![0.5 * (k as f64 * 1e-3).sin(); targets.len()])).collect(),
    );
    let theta = problem.theta0();
    let t1 = Instant::now();
    match bptt.gradient(&theta, &InputRows::none(), steps, &mut loss) {
        Ok(ev) => {
            let norm = ev.grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            println!("n = {n}, steps = {steps}, params = {}, loss = {:.6e}, |grad| = {norm:.6e}", theta.len(), ev.loss);
            let rec = bptt.record_len();
            let seg = bptt.segment();
            let segments = steps.div_ceil(seg.max(1));
            println!(
                "record {rec} numbers per step; segment {seg} steps: {} checkpoints ({:.1} MiB) + one segment ({:.1} MiB); \
                 all records would be {:.1} MiB",
                if seg > steps { 0 } else { segments },
                (segments * states.len() * 8) as f64 / (1 << 20) as f64,
                (seg.min(steps + 1) * rec * 8) as f64 / (1 << 20) as f64,
                ((steps + 1) * rec * 8) as f64 / (1 << 20) as f64
            );
            println!("compile {:.2} s, gradient {:.2} s", compiled.as_secs_f64(), t1.elapsed().as_secs_f64());
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
