//! Arrays in the language (docs/language.md §20): every `rnn` block of the language reference
//! checks as it says, an array circuit runs exactly like the same circuit written element by
//! element, the stdlib LSTM and GRU agree with Keras 3 (float64 fixtures made by
//! scripts/seed001/keras_fixtures.py) to 1e-12 on every step with both back-ends, and seed
//! 001's models have the paper's parameter counts.

mod common;

use common::{Csv, rnnc, run_both, write_temp};
use std::path::Path;

fn manifest(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p).to_str().expect("utf-8 path").to_string()
}

#[test]
fn every_rnn_block_of_the_language_reference_checks_as_it_says() {
    let doc = std::fs::read_to_string(manifest("docs/language.md")).expect("docs/language.md");
    let mut blocks = 0;
    let mut rest = doc.as_str();
    while let Some(at) = rest.find("```rnn\n") {
        let body = &rest[at + 7..];
        let end = body.find("```").expect("a closed block");
        let src = &body[..end];
        rest = &body[end + 3..];
        blocks += 1;
        let first_comment = src.lines().find(|l| l.trim_start().starts_with("//")).unwrap_or("");
        let path = write_temp(&format!("block{blocks}.rnn"), src);
        let out = rnnc(&["check", path.to_str().expect("utf-8")]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        match first_comment.split("rejected: ").nth(1) {
            Some(code) => {
                let code = code.split_whitespace().next().unwrap_or("");
                assert_eq!(out.status.code(), Some(1), "block {blocks} should be rejected:\n{src}");
                assert!(stderr.contains(code), "block {blocks} should give {code}:\n{src}\n{stderr}");
            }
            None => assert!(out.status.success(), "block {blocks} should pass:\n{src}\n{stderr}"),
        }
    }
    assert!(blocks > 20, "only {blocks} blocks found");
}

#[test]
fn an_array_circuit_runs_like_the_same_circuit_written_element_by_element() {
    let arrays = "circuit a {
    param w[2, 3] = 0;
    input u[3];
    var h[2](0.5) = 1;
    output y[2](0);
    h[i] := sum(j, w[i, j] * u[j]) - 0.5 * h[1 - i];
    y[i] := tanh(h[i]);
}
";
    let scalars = "circuit a {
    param w00 = 0; param w01 = 0; param w02 = 0;
    param w10 = 0; param w11 = 0; param w12 = 0;
    input u0; input u1; input u2;
    var h0(0.5) = 1; var h1(0.5) = 1;
    output y0(0); output y1(0);
    h0 := w00 * u0 + w01 * u1 + w02 * u2 - 0.5 * h1;
    h1 := w10 * u0 + w11 * u1 + w12 * u2 - 0.5 * h0;
    y0 := tanh(h0);
    y1 := tanh(h1);
}
";
    let (a, s) = (write_temp("arrays.rnn", arrays), write_temp("scalars.rnn", scalars));
    let w = [0.3, -1.2, 0.7, 2.0, 0.1, -0.4];
    let u = [1.0, -0.5, 0.25];
    let mut args_a = vec!["run".to_string(), a.to_str().expect("utf-8").to_string()];
    let mut args_s = vec!["run".to_string(), s.to_str().expect("utf-8").to_string()];
    for (k, v) in w.iter().enumerate() {
        args_a.extend(["--set".into(), format!("w[{}][{}]={v}", k / 3, k % 3)]);
        args_s.extend(["--set".into(), format!("w{}{}={v}", k / 3, k % 3)]);
    }
    for (k, v) in u.iter().enumerate() {
        args_a.extend(["--input".into(), format!("u[{k}]={v}")]);
        args_s.extend(["--input".into(), format!("u{k}={v}")]);
    }
    let tail = ["--duration", "3", "--sample", "0.5"];
    let run = |args: &[String]| {
        let args: Vec<&str> = args.iter().map(String::as_str).chain(tail).collect();
        let out = run_both(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        Csv::parse(&String::from_utf8_lossy(&out.stdout))
    };
    let (ca, cs) = (run(&args_a), run(&args_s));
    assert_eq!(ca.header, ["t", "u[0]", "u[1]", "u[2]", "h[0]", "h[1]", "y[0]", "y[1]"]);
    assert_eq!(ca.rows.len(), 7);
    // Same equations, same order of operations: bit for bit.
    assert_eq!(ca.rows, cs.rows);
    assert!(ca.rows.last().expect("rows")[6] != ca.rows[0][6], "the circuit moved");
}

/// Keras's outputs for one cell, read from its fixture.
struct Fixture {
    csv: Csv,
}

impl Fixture {
    fn read(kind: &str) -> Fixture {
        let text =
            std::fs::read_to_string(manifest(&format!("tests/fixtures/seed001/{kind}_io.csv"))).expect("fixture");
        Fixture { csv: Csv::parse(&text) }
    }
}

/// Runs seed 001's `kind` model with 8 units on the fixture's inputs and weights, with both
/// back-ends, and compares y, h (and c) with Keras's on every step.
fn agrees_with_keras(kind: &str, states: &[&str]) {
    let fx = Fixture::read(kind);
    let model = std::fs::read_to_string(manifest(&format!("circuits/seed001/{kind}.rnn"))).expect("model");
    assert!(model.contains("param H = 100;"), "the shipped model has 100 units");
    let model = write_temp(&format!("{kind}8.rnn"), &model.replace("param H = 100;", "param H = 8;"));
    let mut x = String::from("t");
    for j in 0..12 {
        x.push_str(&format!(",x[{j}]"));
    }
    x.push('\n');
    for (t, row) in fx.csv.rows.iter().enumerate() {
        x.push_str(&t.to_string());
        for j in 0..12 {
            x.push_str(&format!(",{:?}", row[fx.csv.index(&format!("x[{j}]"))]));
        }
        x.push('\n');
    }
    let inputs = write_temp("x.csv", &x);
    let steps = fx.csv.rows.len();
    let out = run_both(&[
        "run",
        model.to_str().expect("utf-8"),
        "--weights",
        &manifest(&format!("tests/fixtures/seed001/{kind}_weights.npz")),
        "--inputs",
        inputs.to_str().expect("utf-8"),
        "--method",
        "euler",
        "--dt",
        "1",
        "--duration",
        &(steps - 1).to_string(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let got = Csv::parse(&String::from_utf8_lossy(&out.stdout));
    assert_eq!(got.rows.len(), steps);
    let mut worst = 0.0f64;
    for t in 0..steps {
        let mut cols: Vec<(String, String)> = (0..12).map(|m| (format!("y[{m}]"), format!("y[{m}]"))).collect();
        for s in states {
            cols.extend((0..8).map(|n| (format!("{s}[{n}]"), format!("{kind}.{s}[{n}]"))));
        }
        for (want, have) in cols {
            let (w, g) = (fx.csv.rows[t][fx.csv.index(&want)], got.rows[t][got.index(&have)]);
            assert!((w - g).abs() <= 1e-12, "{kind} step {t} {want}: Keras {w}, rnnc {g}");
            worst = worst.max((w - g).abs());
        }
    }
    // The fixture is not trivial: the outputs move by far more than the tolerance.
    let y0 = fx.csv.col("y[0]");
    assert!(y0.iter().any(|v| (v - y0[0]).abs() > 0.1), "{kind}: a flat fixture");
    eprintln!("{kind}: worst difference from Keras {worst:e}");
}

#[test]
fn the_stdlib_lstm_agrees_with_keras_on_every_step() {
    agrees_with_keras("lstm", &["h", "c"]);
}

#[test]
fn the_stdlib_gru_agrees_with_keras_on_every_step() {
    agrees_with_keras("gru", &["h"]);
}

/// The weights of a shipped circuit: the elements of its param arrays.
fn trainable_params(path: &str) -> usize {
    let mut map = rnnc::source::SourceMap::new();
    let text = std::fs::read_to_string(manifest(path)).expect("circuit");
    let id = map.add(path, text);
    let c = rnnc::sema::compile(&mut map, id, None).unwrap_or_else(|_| panic!("{path} checks"));
    c.arrays.iter().filter(|a| a.kind == rnnc::ir::ArrayKind::Param).map(|a| a.len()).sum()
}

#[test]
fn seed_001s_models_have_the_papers_parameter_counts() {
    assert_eq!(trainable_params("circuits/seed001/lstm.rnn"), 46_412);
    assert_eq!(trainable_params("circuits/seed001/gru.rnn"), 35_412);
    let out = rnnc(&["check", "--info", &manifest("circuits/seed001/lstm.rnn"), &manifest("circuits/seed001/gru.rnn")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let info = String::from_utf8_lossy(&out.stdout);
    assert!(info.contains("`seed001_lstm`: 46,412 params in arrays, 1 scalar param (and 5 size params)"), "{info}");
    assert!(info.contains("`seed001_gru`: 35,412 params in arrays, 1 scalar param (and 5 size params)"), "{info}");
    assert!(info.contains("lstm.recurrent_kernel  [100, 400]     40,000"), "{info}");
    // The free-running robot models have the same weights, so trained.npz fits them.
    for kind in ["lstm", "gru"] {
        let robot = format!("circuits/seed001/{kind}_robot.rnn");
        assert_eq!(trainable_params(&robot), trainable_params(&format!("circuits/seed001/{kind}.rnn")), "{robot}");
    }
}

#[test]
fn the_robot_circuits_hand_over_from_the_walker_to_the_free_running_cell() {
    // Seed 001's robot circuits with 8 units and the Keras fixture's weights, without a robot:
    // until the handover the goals are the walker's inputs exactly; from the tick nearest to it
    // on, the goals are the cell's outputs, and the cell reads its own last goal.
    for kind in ["lstm", "gru"] {
        let text = std::fs::read_to_string(manifest(&format!("circuits/seed001/{kind}_robot.rnn"))).expect("model");
        let model = write_temp(&format!("{kind}8_robot.rnn"), &text.replace("param H = 100;", "param H = 8;"));
        let mut x = String::from("t");
        for j in 0..12 {
            x.push_str(&format!(",walker[{j}]"));
        }
        x.push('\n');
        for k in 0..=50 {
            x.push_str(&format!("{}", k as f64 * 0.06));
            for j in 0..12 {
                x.push_str(&format!(",{}", 0.3 * ((k as f64) * 0.4 + j as f64).sin()));
            }
            x.push('\n');
        }
        let inputs = write_temp(&format!("{kind}_walker.csv"), &x);
        let out = run_both(&[
            "run",
            model.to_str().expect("utf-8"),
            "--weights",
            &manifest(&format!("tests/fixtures/seed001/{kind}_weights.npz")),
            "--inputs",
            inputs.to_str().expect("utf-8"),
            "--set",
            "handover=1.2",
            "--method",
            "euler",
            "--dt",
            "0.06",
            "--duration",
            "3",
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let got = Csv::parse(&String::from_utf8_lossy(&out.stdout));
        assert_eq!(got.rows.len(), 51);
        let (goal, walker, y) = (got.index("r_knee"), got.index("walker[3]"), got.index("y[3]"));
        let x3 = got.index(&format!("{kind}.x[3]"));
        for n in 0..51 {
            let r = &got.rows[n];
            if n < 20 {
                assert_eq!(r[goal], r[walker], "{kind} step {n}: the walker's goal");
            } else {
                assert_eq!(r[goal], r[y], "{kind} step {n}: the cell's goal");
                assert!((r[goal] - r[walker]).abs() > 1e-6 || n > 40, "{kind} step {n}: not the walker's");
            }
            if n > 0 {
                assert_eq!(r[x3], got.rows[n - 1][goal], "{kind} step {n}: the cell reads the last goal");
            }
        }
    }
}
