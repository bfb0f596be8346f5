//! The command line contract (the README's usage; exit codes in `src/cli/mod.rs`): exit codes,
//! `--circuit`, `--out`, `--sample`, `check` over several files, `graph`, `--help`, and the
//! example circuits under `circuits/`.

mod common;

use common::{Csv, remove_temp, rnnc, write_temp};
use std::path::{Path, PathBuf};
use std::process::Output;

const SIN: &str = "circuit sin {\nvar y1(0.1) = 0.0;\nvar y2(0.1) = 1.0;\ny1 := 1.0 * y1 + 1.0 * y2;\ny2 := -1.0 * y1 + 1.0 * y2;\n}\n";

const BAD: &str = "circuit bad {\n  var y(1) = 0;\n  y := z + 1;\n}\n";

const TWO: &str = "
circuit first { var a(0); a := 1; }
circuit second { var b(0); b := 2; }
";

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn code(out: &Output) -> Option<i32> {
    out.status.code()
}

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rnn` file under `dir`, recursively, sorted.
fn rnn_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rnn") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

// ---------------------------------------------------------------------------------------------
// Exit codes
// ---------------------------------------------------------------------------------------------

#[test]
fn check_exit_codes_valid_zero_invalid_one() {
    let good = write_temp("good.rnn", SIN);
    let bad = write_temp("bad.rnn", BAD);
    let out = rnnc(&["check", good.to_str().unwrap()]);
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    let out = rnnc(&["check", bad.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1));
    // file:line:col and the source line with a marker.
    let err = stderr(&out);
    assert!(err.contains(&format!("{}:3:8", bad.display())), "{err}");
    assert!(err.contains("y := z + 1;") && err.contains("`z`"), "{err}");
    // `run` of the bad file is a user-program error too.
    let out = rnnc(&["run", bad.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1));
    assert!(stdout(&out).is_empty(), "no CSV for a bad program");
    remove_temp(&good);
    remove_temp(&bad);
}

#[test]
fn usage_errors_exit_two() {
    let good = write_temp("good.rnn", SIN);
    let f = good.to_str().unwrap();
    let cases: &[&[&str]] = &[
        &[],
        &["run"],
        &["check"],
        &["graph"],
        &["frobnicate", f],
        &["run", f, "--dt", "-1"],
        &["run", f, "--dt=-1"],
        &["run", f, "--dt", "abc"],
        &["run", f, "--dt", "0"],
        &["run", f, "--duration", "abc"],
        &["run", f, "--sample", "x"],
        &["run", f, "--method", "leapfrog"],
        &["run", f, "--bogus"],
        &["run", f, "--set", "novalue"],
        &["run", f, "--set", "y1=abc"],
        &["run", f, "--input", "novalue"],
        &["check", f, "--bogus"],
    ];
    for args in cases {
        let out = rnnc(args);
        assert_eq!(code(&out), Some(2), "rnnc {args:?}: {}", stderr(&out));
        assert!(stdout(&out).is_empty(), "rnnc {args:?} printed to stdout");
        assert!(!stderr(&out).is_empty(), "rnnc {args:?} gave no message");
    }
    remove_temp(&good);
}

#[test]
fn missing_file_is_exit_one_with_a_message() {
    let missing = std::env::temp_dir().join("rnnc-no-such-dir/none.rnn");
    let m = missing.to_str().unwrap();
    for cmd in ["run", "check", "graph"] {
        let out = rnnc(&[cmd, m]);
        assert_eq!(code(&out), Some(1), "rnnc {cmd}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains("none.rnn"), "rnnc {cmd}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // A missing --inputs file likewise.
    let good = write_temp("good.rnn", SIN);
    let out = rnnc(&["run", good.to_str().unwrap(), "--inputs", m]);
    assert_eq!(code(&out), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("none.rnn"));
    remove_temp(&good);
}

#[test]
fn help_exits_zero() {
    for args in [&["--help"][..], &["-h"], &["run", "--help"], &["check", "--help"], &["graph", "--help"], &["help"]] {
        let out = rnnc(args);
        assert_eq!(code(&out), Some(0), "rnnc {args:?}");
        assert!(stdout(&out).contains("Usage"), "rnnc {args:?}: {}", stdout(&out));
    }
    let top = stdout(&rnnc(&["--help"]));
    for cmd in ["check", "run", "graph"] {
        assert!(top.contains(cmd), "{top}");
    }
    let run = stdout(&rnnc(&["run", "--help"]));
    for flag in ["--circuit", "--duration", "--dt", "--method", "--sample", "--set", "--out", "--input", "--inputs"] {
        assert!(run.contains(flag), "run --help lacks {flag}");
    }
}

// ---------------------------------------------------------------------------------------------
// run: --circuit, --out, --sample
// ---------------------------------------------------------------------------------------------

#[test]
fn circuit_flag_picks_a_circuit_and_the_default_is_the_last() {
    let path = write_temp("two.rnn", TWO);
    let f = path.to_str().unwrap();
    let default = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "1"])));
    assert_eq!(default.header, ["t", "b"]);
    assert!(default.col("b").iter().all(|&v| v == 2.0));
    let first = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "1", "--circuit", "first"])));
    assert_eq!(first.header, ["t", "a"]);
    assert!(first.col("a").iter().all(|&v| v == 1.0));
    let second = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "1", "--circuit", "second"])));
    assert_eq!(second, default);

    let out = rnnc(&["run", f, "--circuit", "third"]);
    assert_eq!(code(&out), Some(1));
    let err = stderr(&out);
    assert!(err.contains("third") && err.contains("first") && err.contains("second"), "{err}");
    remove_temp(&path);
}

#[test]
fn out_writes_the_same_csv_as_stdout() {
    let path = write_temp("sin.rnn", SIN);
    let f = path.to_str().unwrap();
    let args = ["run", f, "--duration", "2", "--sample", "0.01"];
    let plain = rnnc(&args);
    assert_eq!(code(&plain), Some(0));
    let target = path.with_file_name("result.csv");
    let t = target.to_str().unwrap();
    let out = rnnc(&[&args[..], &["--out", t]].concat());
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    assert!(out.stdout.is_empty(), "--out must keep stdout clean");
    let written = std::fs::read_to_string(&target).unwrap();
    assert_eq!(written, stdout(&plain));
    assert_eq!(Csv::parse(&written).rows.len(), 201);

    // Overwrites an existing file; leaves no temporary behind.
    let out = rnnc(&["run", f, "--duration", "0", "--out", t]);
    assert_eq!(code(&out), Some(0));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "t,y1,y2\n0.0,0.0,1.0\n");
    let names: Vec<_> = std::fs::read_dir(path.parent().unwrap()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "stray files: {names:?}");

    // A failing run (divergence) does not replace the file: the write is atomic.
    let boom = path.with_file_name("boom.rnn");
    std::fs::write(&boom, "circuit b { var x(0.1) = 1; x := 100 * x; }").unwrap();
    let out = rnnc(&["run", boom.to_str().unwrap(), "--out", t]);
    assert_eq!(code(&out), Some(1));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "t,y1,y2\n0.0,0.0,1.0\n");
    let fresh = path.with_file_name("fresh.csv");
    let out = rnnc(&["run", boom.to_str().unwrap(), "--out", fresh.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1));
    assert!(!fresh.exists(), "a failed run left {}", fresh.display());

    // An unwritable destination is a user error, not a crash.
    let nowhere = path.with_file_name("no/such/dir/x.csv");
    let out = rnnc(&["run", f, "--out", nowhere.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1), "{}", stderr(&out));
    remove_temp(&path);
}

#[test]
fn sample_thins_the_rows() {
    let path = write_temp("sin.rnn", SIN);
    let f = path.to_str().unwrap();
    // T = 10, S = 0.1: rows at 0, 0.1, ..., 10, i.e. T/S + 1 = 101.
    let thin = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "10", "--sample", "0.1"])));
    assert_eq!(thin.rows.len(), 101);
    for (k, t) in thin.t().into_iter().enumerate() {
        assert!((t - k as f64 * 0.1).abs() < 1e-12, "row {k}: t = {t}");
    }
    assert_eq!(*thin.t().last().unwrap(), 10.0);
    // Default S = dt: 10001 rows at dt = 1e-3; the thinned rows are every 100th of them,
    // bit for bit (the same steps are taken; the circuit is autonomous).
    let full = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "10", "--dt", "1e-3"])));
    assert_eq!(full.rows.len(), 10_001);
    for k in 0..101 {
        let (a, b) = (&thin.rows[k], &full.rows[100 * k]);
        assert_eq!(a[1..], b[1..], "row {k}: {a:?} vs {b:?}");
    }
    // An S that does not divide T: 0, 0.3, 0.6, 0.9 and a final row at T = 1 itself
    // (docs/language.md), which continues the same solution.
    let odd = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "1", "--sample", "0.3"])));
    assert_eq!(odd.rows.len(), 5);
    assert!((odd.t()[3] - 0.9).abs() < 1e-12);
    assert_eq!(odd.t()[4], 1.0);
    let y1 = odd.col("y1");
    assert!((y1[4] - 10f64.sin()).abs() < 1e-8, "y1(1) = {}", y1[4]);
    // T = 0: the initial row only.
    let zero = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "0"])));
    assert_eq!(zero.rows, [[0.0, 0.0, 1.0]]);
    // Coarser dt with the default sample: rows follow dt.
    let coarse = Csv::parse(&stdout(&rnnc(&["run", f, "--duration", "1", "--dt", "0.05"])));
    assert_eq!(coarse.rows.len(), 21);
    remove_temp(&path);
}

// ---------------------------------------------------------------------------------------------
// check over several files
// ---------------------------------------------------------------------------------------------

#[test]
fn check_several_files_names_the_bad_one() {
    let good = write_temp("good.rnn", SIN);
    let bad = write_temp("broken.rnn", BAD);
    let (g, b) = (good.to_str().unwrap(), bad.to_str().unwrap());
    let out = rnnc(&["check", g, g]);
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    for args in [["check", g, b], ["check", b, g]] {
        let out = rnnc(&args);
        assert_eq!(code(&out), Some(1));
        let err = stderr(&out);
        assert!(err.contains(&format!("{b}:3:8")), "{err}");
        assert!(!err.contains("good.rnn"), "the good file is not to blame: {err}");
    }
    // Two bad files: both reported in one run.
    let bad2 = write_temp("worse.rnn", "circuit w {\n  var q(1) = 0;\n  q := q +;\n}\n");
    let out = rnnc(&["check", b, g, bad2.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1));
    let err = stderr(&out);
    assert!(err.contains("broken.rnn") && err.contains("worse.rnn"), "{err}");
    // A missing file among good ones.
    let out = rnnc(&["check", g, "/nonexistent/gone.rnn"]);
    assert_eq!(code(&out), Some(1));
    assert!(stderr(&out).contains("gone.rnn"));
    for p in [good, bad, bad2] {
        remove_temp(&p);
    }
}

// ---------------------------------------------------------------------------------------------
// graph
// ---------------------------------------------------------------------------------------------

const CABLE: &str = "
circuit cab {
  var m(1) = 0;
  var y(0.5) = 1;
  var x(0);
  m := 1;
  y := 1.0 * y;
  x := (1.0 + 0.5 * m) * y;
}
";

/// The DOT of `rnnc graph src args...`, checked for success and basic shape.
fn graph(src: &str, args: &[&str]) -> String {
    let path = write_temp("g.rnn", src);
    let out = rnnc(&[&["graph", path.to_str().unwrap()], args].concat());
    remove_temp(&path);
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    let dot = stdout(&out);
    assert!(dot.trim_start().starts_with("digraph"), "{dot}");
    assert!(dot.trim_end().ends_with('}'), "{dot}");
    assert_eq!(dot.matches('{').count(), dot.matches('}').count(), "{dot}");
    dot
}

/// Node id -> label of every `id [ ... label="..." ...]` line.
fn nodes(dot: &str) -> Vec<(String, String)> {
    dot.lines()
        .filter_map(|l| {
            let l = l.trim();
            let (id, rest) = l.split_once(" [")?;
            if id.contains("->") {
                return None;
            }
            let label = rest.split_once("label=\"")?.1;
            let end = label.find("\"]").or_else(|| label.find("\","))?;
            Some((id.to_string(), label[..end].to_string()))
        })
        .collect()
}

/// The id of the node whose label starts with neuron `name`.
fn node_of(dot: &str, name: &str) -> String {
    nodes(dot)
        .into_iter()
        .find(|(_, label)| label == name || label.starts_with(&format!("{name}\\")))
        .unwrap_or_else(|| panic!("no node for {name} in\n{dot}"))
        .0
}

#[test]
fn graph_prints_dot_with_every_neuron() {
    let dot = graph(SIN, &[]);
    let (y1, y2) = (node_of(&dot, "y1"), node_of(&dot, "y2"));
    for (a, b) in [(&y1, &y1), (&y2, &y1), (&y1, &y2), (&y2, &y2)] {
        assert!(dot.contains(&format!("{a} -> {b} ")), "no wire {a} -> {b} in\n{dot}");
    }
    // With instances and --circuit.
    let src = "circuit child { input u; var y(0); y := 2 * u; }\n\
               circuit top { inst osc = sine(omega = 3); inst c = child(); c.u := osc.y1; var out(0.1) = 0; out := c.y; }";
    let dot = graph(src, &[]);
    for n in ["osc.y1", "osc.y2", "c.u", "c.y", "out"] {
        node_of(&dot, n);
    }
    let dot = graph(src, &["--circuit", "child"]);
    for n in ["u", "y"] {
        node_of(&dot, n);
    }
    assert!(!dot.contains("osc"), "{dot}");
}

#[test]
fn graph_draws_a_cable_dashed() {
    let dot = graph(CABLE, &[]);
    for n in ["m", "y", "x"] {
        node_of(&dot, n);
    }
    let dashed_edges: Vec<&str> = dot.lines().filter(|l| l.contains("->") && l.contains("style=dashed")).collect();
    assert_eq!(dashed_edges.len(), 1, "one cable in\n{dot}");
    // A circuit without products has no cable.
    let dot = graph(SIN, &[]);
    assert!(!dot.lines().any(|l| l.contains("->") && l.contains("style=dashed")), "{dot}");
}

#[test]
fn graph_cable_comes_from_the_modulating_neuron() {
    let dot = graph(CABLE, &[]);
    let (m, y) = (node_of(&dot, "m"), node_of(&dot, "y"));
    let dashed: Vec<&str> = dot.lines().filter(|l| l.contains("->") && l.contains("style=dashed")).collect();
    assert!(dashed.iter().all(|l| l.trim().starts_with(&format!("{m} -> "))), "cable not from m ({m}):\n{dot}");
    assert!(!dashed.iter().any(|l| l.trim().starts_with(&format!("{y} -> "))), "y ({y}) drawn as the cable:\n{dot}");
}

#[test]
fn graph_labels_break_lines_with_a_single_backslash_n() {
    let dot = graph(SIN, &[]);
    for (_, label) in nodes(&dot) {
        assert!(!label.contains("\\\\"), "doubly escaped label {label:?}");
    }
}

#[test]
fn graph_of_a_bad_file_is_exit_one() {
    let bad = write_temp("bad.rnn", BAD);
    let out = rnnc(&["graph", bad.to_str().unwrap()]);
    assert_eq!(code(&out), Some(1));
    assert!(stderr(&out).contains("bad.rnn"));
    assert!(out.stdout.is_empty());
    remove_temp(&bad);
}

// ---------------------------------------------------------------------------------------------
// The circuits shipped in circuits/
// ---------------------------------------------------------------------------------------------

#[test]
fn every_shipped_circuit_checks() {
    let files = rnn_files(&manifest().join("circuits"));
    assert!(files.iter().any(|p| p.ends_with("paper/sin.rnn")), "{files:?}");
    assert!(files.iter().any(|p| p.ends_with("examples/coupled.rnn")), "{files:?}");
    let names: Vec<&str> = files.iter().map(|p| p.to_str().unwrap()).collect();
    let out = rnnc(&[&["check"], &names[..]].concat());
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    // One by one too, so that a failure names its file.
    for f in &names {
        let out = rnnc(&["check", f]);
        assert_eq!(code(&out), Some(0), "{f}: {}", stderr(&out));
    }
}

#[test]
fn every_example_runs() {
    for file in rnn_files(&manifest().join("circuits/examples")) {
        let f = file.to_str().unwrap();
        let out = rnnc(&["run", f, "--sample", "0.1"]);
        assert_eq!(code(&out), Some(0), "{f}: {}", stderr(&out));
        let csv = Csv::parse(&stdout(&out));
        assert_eq!(csv.rows.len(), 101, "{f}");
        // Documented with // comments: the file opens with a description.
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with("//"), "{f} has no header comment");
        assert!(text.contains("Run:"), "{f} does not say how to run it");
    }
}

/// Runs an example file from circuits/examples with args.
fn run_example(name: &str, args: &[&str]) -> Csv {
    let file = manifest().join("circuits/examples").join(name);
    let out = rnnc(&[&["run", file.to_str().unwrap()], args].concat());
    assert_eq!(code(&out), Some(0), "{name}: {}", stderr(&out));
    Csv::parse(&stdout(&out))
}

fn assert_close(csv: &Csv, col: &str, exact: impl Fn(f64) -> f64, tol: f64) {
    for (t, v) in csv.t().into_iter().zip(csv.col(col)) {
        let e = exact(t);
        assert!((v - e).abs() <= tol, "{col} at t = {t}: {v} vs {e}");
    }
}

#[test]
fn coupled_example_is_amplitude_modulation() {
    let csv = run_example("coupled.rnn", &["--duration", "2", "--sample", "0.01"]);
    assert_eq!(csv.header, ["t", "slow.y1", "slow.y2", "fast.y1", "fast.y2", "am", "motor"]);
    assert_close(&csv, "slow.y1", f64::sin, 1e-12);
    assert_close(&csv, "fast.y1", |t| (10.0 * t).sin(), 2e-9);
    assert_close(&csv, "am", |t| (1.0 + 0.5 * t.sin()) * (10.0 * t).sin(), 3e-9);
    // depth = 0 turns the cable off.
    let off = run_example("coupled.rnn", &["--duration", "2", "--sample", "0.01", "--set", "depth=0"]);
    assert_eq!(off.col("am"), off.col("fast.y1"));
}

#[test]
fn lag_chain_example_is_an_erlang_step_response() {
    let csv = run_example("lag_chain.rnn", &["--sample", "0.01"]);
    let s = |t: f64| t / 0.5;
    assert_close(&csv, "x1", |t| 1.0 - (-s(t)).exp(), 1e-12);
    assert_close(&csv, "x2", |t| 1.0 - (-s(t)).exp() * (1.0 + s(t)), 1e-12);
    assert_close(&csv, "x3", |t| 1.0 - (-s(t)).exp() * (1.0 + s(t) + s(t) * s(t) / 2.0), 1e-12);
}

#[test]
fn pd_servo_example_tracks_its_target() {
    // P control (kd = 0): angle = 1 - 2 e^{-2t} + e^{-4t} (see the file).
    let csv = run_example("pd_servo.rnn", &["--sample", "0.01", "--set", "kd=0"]);
    assert_close(&csv, "angle", |t| 1.0 - 2.0 * (-2.0 * t).exp() + (-4.0 * t).exp(), 1e-11);
    // With the default kd and another target it still settles on the target.
    let csv = run_example("pd_servo.rnn", &["--sample", "0.01", "--set", "target=0.5"]);
    let angle = csv.col("angle");
    assert!((angle.last().unwrap() - 0.5).abs() < 1e-8, "{}", angle.last().unwrap());
    assert!(angle.iter().all(|&a| (-1e-12..=0.5 + 1e-9).contains(&a)), "no overshoot from a smooth reference");
}
