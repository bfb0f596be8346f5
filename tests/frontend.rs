//! The front end on inputs a new user meets: a file saved with a byte-order mark, flat sums of
//! thousands of terms (a dense layer written out), and every walk after the parser on a sum of
//! 100,000 terms, on a stack far smaller than such a sum would need if any walk recursed on it.

use rnnc::exec::jit::Jit;
use rnnc::exec::{Backend, ConstInputs, Interp};
use rnnc::ir::Circuit;
use rnnc::solve::{Csr, Rhs};
use rnnc::source::SourceMap;
use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh directory for test `name`.
fn dir_for(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("frontend").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("cannot create the test directory");
    dir
}

fn rnnc_in(dir: &PathBuf, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("cannot start the rnnc binary")
}

fn stdout_ok(out: &Output, what: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{what}: exit {}; stderr:\n{stderr}", out.status);
    String::from_utf8(out.stdout.clone()).expect("CSV is UTF-8")
}

/// The CSV's rows as numbers (the header dropped).
fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().expect("a number")).collect()).collect()
}

fn compile(src: &str) -> Circuit {
    let mut map = SourceMap::new();
    let id = map.add("x.rnn", src);
    rnnc::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("does not compile: {d:?}"))
}

const SINE: &str = "circuit sin {\n    var y1(0.1) = 0.0;\n    var y2(0.1) = 1.0;\n    \
                    y1 := 1.0 * y1 + 1.0 * y2;\n    y2 := -1.0 * y1 + 1.0 * y2;\n}\n";

#[test]
fn a_file_with_a_byte_order_mark_checks_and_runs_as_without() {
    let dir = dir_for("bom");
    std::fs::write(dir.join("plain.rnn"), SINE).unwrap();
    std::fs::write(dir.join("bom.rnn"), format!("\u{feff}{SINE}")).unwrap();
    let check = rnnc_in(&dir, &["check", "bom.rnn"]);
    assert_eq!(check.status.code(), Some(0), "{}", String::from_utf8_lossy(&check.stderr));
    let args = ["--duration", "1", "--dt", "0.001", "--sample", "0.25"];
    let plain = stdout_ok(&rnnc_in(&dir, &[&["run", "plain.rnn"][..], &args].concat()), "plain");
    let bom = stdout_ok(&rnnc_in(&dir, &[&["run", "bom.rnn"][..], &args].concat()), "bom");
    assert_eq!(plain, bom);
    // And it is the sine: y1 = sin(10 t) at t = 1.
    let last = rows(&bom).pop().unwrap();
    assert!((last[1] - 10f64.sin()).abs() < 1e-6, "{last:?}");
}

#[test]
fn a_byte_order_mark_in_the_middle_is_still_an_error() {
    let dir = dir_for("bom_middle");
    std::fs::write(dir.join("mid.rnn"), "circuit a {\n    var x(0.1) = 0;\u{feff}\n}\n").unwrap();
    let out = rnnc_in(&dir, &["check", "mid.rnn"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("rnnc::syntax::char") && stderr.contains("mid.rnn:2:20"), "{stderr}");
}

/// `s := 0.0005 * y1 + 0.0005 * y1 + ...` with `n` terms, on one line.
fn flat_sum(n: usize) -> String {
    let terms = vec!["0.0005 * y1"; n].join(" + ");
    format!("circuit wide {{\n    var y1(0.1) = 1.0;\n    var s(0) = 0;\n    y1 := 0.0;\n    s := {terms};\n}}\n")
}

#[test]
fn a_flat_sum_of_2000_terms_checks_and_runs() {
    // 2,000 terms of 0.0005 * y1 are y1 itself (to rounding), and y1 = exp(-10 t).
    let dir = dir_for("flat_sum");
    std::fs::write(dir.join("wide.rnn"), flat_sum(2000)).unwrap();
    let check = rnnc_in(&dir, &["check", "wide.rnn"]);
    assert_eq!(check.status.code(), Some(0), "{}", String::from_utf8_lossy(&check.stderr));
    let mut runs = Vec::new();
    for backend in ["jit", "interp"] {
        let out = rnnc_in(
            &dir,
            &["run", "wide.rnn", "--duration", "1", "--dt", "0.001", "--sample", "0.1", "--backend", backend],
        );
        runs.push(rows(&stdout_ok(&out, backend)));
    }
    assert_eq!(runs[0], runs[1], "the JIT and the interpreter differ");
    assert_eq!(runs[0].len(), 11);
    for row in &runs[0] {
        let (t, y1, s) = (row[0], row[1], row[2]);
        assert!((y1 - (-10.0 * t).exp()).abs() < 1e-8, "t = {t}: y1 = {y1}");
        assert!((s - y1).abs() <= 1e-12, "t = {t}: s = {s}, y1 = {y1}");
    }
}

/// A sum of `n` terms alternating `+ w * y` and `- w * z`, a product chain of 1,000 factors and
/// a long difference, over two oscillating neurons: every shape of long chain the grammar makes.
fn long_chains(n: usize) -> String {
    let mut sum = String::from("0.00001 * y");
    for i in 1..n {
        sum.push_str(if i % 2 == 0 { " + 0.00001 * y" } else { " - 0.00001 * z" });
    }
    let product = vec!["1.0001"; 1000].join(" * ");
    let difference = vec!["0.0001 * z"; 1000].join(" - ");
    format!(
        "circuit chains {{\n    var y(0.5) = 0.0;\n    var z(0.5) = 1.0;\n    var x(0.2) = 0.0;\n    \
         var p(0) = 0;\n    var d(0) = 0;\n    y := 1.0 * y + 1.0 * z;\n    z := -1.0 * y + 1.0 * z;\n    \
         x := {sum};\n    p := {product} * y;\n    d := {difference};\n}}\n"
    )
}

/// Runs `work` on a thread with a stack of `mib` MiB.
fn on_small_stack<T: Send + 'static>(mib: usize, work: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(mib << 20)
        .spawn(work)
        .expect("cannot start a thread")
        .join()
        .expect("the work overflowed its stack or panicked")
}

#[test]
fn a_sum_of_100000_terms_goes_through_every_phase_without_recursion() {
    // A recursive walk down a left-leaning chain of 100,000 `+` needs a frame per term: some
    // megabytes even in a release build. Every phase must get through on 8 MiB in a debug build.
    on_small_stack(8, || {
        let n = 100_000;
        let src = long_chains(n);
        let circuit = compile(&src);
        let bound = circuit.bind(&[]).expect("binds");
        let states = circuit.states();
        assert_eq!(states.len(), 3);
        let x = circuit.neuron("x").unwrap();
        let rhs = circuit.neurons[x].rhs.unwrap();

        // Printing: the whole sum, once per term.
        let text = circuit.expr_to_string(rhs);
        assert_eq!(text.matches(" * ").count(), n);
        assert!(text.starts_with("0.00001 * y - 0.00001 * z + 0.00001 * y"), "{}", &text[..60]);
        let dot = rnnc::ir::to_dot(&circuit);
        assert!(dot.contains("digraph"));

        // The interpreter and the JIT at a point: x's right-hand side is
        // 0.00001 * (50,000 y - 50,000 z) = 0.5 (y - z), to rounding; the JIT's bit for bit.
        let y0 = [0.3, -0.7, 0.1];
        let mut interp = Interp::new(&circuit, &bound, Box::new(ConstInputs(vec![])));
        let mut jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(vec![]))).expect("the JIT compiles it");
        let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 3]);
        interp.rhs(0.0, &y0, &mut a);
        jit.rhs(0.0, &y0, &mut b);
        assert_eq!(a, b, "interpreter and JIT differ");
        assert!((a[2] - 0.5 * (0.3 + 0.7)).abs() < 1e-9, "{a:?}");
        let (mut va, mut vb) = (vec![0.0; 5], vec![0.0; 5]);
        interp.observe(0.0, &y0, &mut va);
        jit.observe(0.0, &y0, &mut vb);
        assert_eq!(va, vb);
        // p = 1.0001^1000 * y, d = 0.0001 z - 999 * 0.0001 z.
        assert!((va[3] - 1.0001f64.powi(1000) * 0.3).abs() < 1e-9, "{va:?}");
        assert!((va[4] - (0.0001 - 0.0999) * -0.7).abs() < 1e-9, "{va:?}");

        // The symbolic Jacobian (rodas4's): d rhs_x / dy = 0.5, d rhs_x / dz = -0.5.
        let pattern: Csr = interp.jacobian_pattern().expect("a pattern");
        let mut jac = pattern.clone();
        interp.jacobian(0.0, &y0, &mut jac);
        let entry = |row: usize, col: usize| {
            (jac.row_start[row]..jac.row_start[row + 1]).find(|&e| jac.cols[e] == col).map(|e| jac.vals[e])
        };
        assert!((entry(2, 0).unwrap() - 0.5).abs() < 1e-9, "{jac:?}");
        assert!((entry(2, 1).unwrap() + 0.5).abs() < 1e-9, "{jac:?}");
    });
}

#[test]
fn a_dense_layer_of_10000_terms_runs_the_same_on_the_jit_and_the_interpreter() {
    let src = rnnc::bench_family::dense_layer(10_000, 1);
    let circuit = compile(&src);
    let dense = circuit.neuron("dense").expect("the dense neuron");
    let rhs = circuit.neurons[dense].rhs.unwrap();
    assert_eq!(circuit.exprs.neurons_in(rhs).len(), 10_000);
    let bound = circuit.bind(&[]).unwrap();
    let mut interp = Interp::new(&circuit, &bound, Box::new(ConstInputs(vec![])));
    let mut jit = Jit::new(&circuit, &bound, Box::new(ConstInputs(vec![]))).expect("compiles");
    let y = interp.initial_state();
    let (mut a, mut b) = (vec![0.0; y.len()], vec![0.0; y.len()]);
    interp.rhs(0.0, &y, &mut a);
    jit.rhs(0.0, &y, &mut b);
    assert_eq!(a, b);
    // Independently: read `dense := w * name +- w * name ...;` from the source and sum it.
    let line = src.lines().find(|l| l.starts_with("dense :=")).unwrap();
    let tokens: Vec<&str> = line.trim_start_matches("dense :=").trim_end_matches(';').split_whitespace().collect();
    let mut sum = 0.0;
    let mut sign = 1.0;
    let mut k = 0;
    while k < tokens.len() {
        match tokens[k] {
            "+" => sign = 1.0,
            "-" => sign = -1.0,
            w => {
                let (w, name) = (w.parse::<f64>().unwrap(), tokens[k + 2]);
                assert_eq!(tokens[k + 1], "*");
                sum += sign * w * y[circuit.neuron(name).unwrap()];
                k += 2;
            }
        }
        k += 1;
    }
    let state = circuit.states().iter().position(|&n| n == dense).unwrap();
    // eps * dense' + dense = sum: the right-hand side is the sum.
    assert!((a[state] - sum).abs() <= 1e-12, "{} vs {sum}", a[state]);
}
