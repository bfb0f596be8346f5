//! The REPL's responsiveness (docs/repl.md): on a 100-neuron circuit, redefine one neuron at the
//! prompt, which checks the session's circuits again, then `:run 10` at dt = 1 ms, which
//! simulates 10,000 rk4 steps and keeps all 10,001 samples. The goal is under 100 ms for the pair.
//!
//! - A new equation changes the code: the run compiles the JIT anew (the slow case).
//! - A new declaration (another eps or initial value) changes only runtime data: the run
//!   rebinds the compiled code.
//! - `:set` changes a value and re-runs without checking or recompiling anything.
//! - The check alone.
//!
//! ```console
//! $ cargo bench --bench repl
//! ```

use criterion::{Criterion, criterion_group, criterion_main};
use rnnc::repl::{Session, Status};
use std::hint::black_box;
use std::time::Duration;

const N: usize = 100;

/// A session with the 100-neuron benchmark circuit loaded and run once, two versions of the
/// declaration of its first neuron (another initial value) and two of its equation (another
/// term) to alternate between, and the neuron's name.
fn setup() -> (Session, [String; 2], [String; 2], String) {
    let src = rnnc::bench_family::sparse_family(N, 1);
    let path = std::env::temp_dir().join(format!("rnnc-bench-repl-{}.rnn", std::process::id()));
    std::fs::write(&path, &src).expect("cannot write the benchmark circuit");
    let mut s = Session::new(false);
    let out = s.eval_line(&format!(":load {}", path.display()));
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    let _ = std::fs::remove_file(&path);
    let decl = src.lines().find(|l| l.starts_with("var ")).expect("a neuron").to_string();
    let (head, _) = decl.split_once(" = ").expect("var NAME(EPS) = INIT;");
    let name = head.trim_start_matches("var ").split('(').next().expect("a name").to_string();
    let eq = src.lines().find(|l| l.starts_with(&format!("{name} :="))).expect("its equation").to_string();
    let other_eq = format!("{} + 0.001 * {name};", eq.trim_end_matches(';'));
    let out = s.eval_line(":run 10");
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    assert_eq!(s.result().map(|t| (t.rows(), t.names.len())), Some((10_001, N)));
    (s, [format!("{head} = 0.25;"), decl], [other_eq, eq], name)
}

fn ok(out: rnnc::repl::Output) {
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    black_box(out);
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("repl");
    g.sample_size(30).measurement_time(Duration::from_secs(8));

    let mut k = 0;
    let (mut s, _, eqs, _) = setup();
    g.bench_function("new equation + rerun 10 s (JIT recompiled)", |b| {
        b.iter(|| {
            k += 1;
            ok(s.eval_line(&eqs[k % 2]));
            ok(s.eval_line(":run 10"));
        })
    });

    let (mut s, decls, _, _) = setup();
    g.bench_function("new declaration + rerun 10 s (JIT rebound)", |b| {
        b.iter(|| {
            k += 1;
            ok(s.eval_line(&decls[k % 2]));
            ok(s.eval_line(":run 10"));
        })
    });

    let (mut s, _, _, name) = setup();
    let sets = [format!(":set {name}=0.25"), format!(":set {name}=-0.5")];
    g.bench_function(":set + rerun 10 s (no check, no recompile)", |b| {
        b.iter(|| {
            k += 1;
            ok(s.eval_line(&sets[k % 2]));
        })
    });

    let (mut s, _, eqs, _) = setup();
    g.bench_function("new equation, check only", |b| {
        b.iter(|| {
            k += 1;
            ok(s.eval_line(&eqs[k % 2]));
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
