//! `rnnc train`: a small CSV training that lowers the loss with every method, bad specs as
//! diagnostics that point into the spec, a run cut short (between epochs, in the middle of one,
//! or killed) and resumed to the bytes of an uninterrupted run, and a trained circuit that
//! re-parses and reproduces the logged test loss through `rnnc run`.

mod common;

use common::{Csv, rnnc, unwrapped};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A one-state linear recurrence, `s(t+1) = a s(t) + w u(t)`, read out as `y`.
const CIRCUIT: &str = "circuit tiny {
    input u;
    param a = 0.1;
    param w = 0.1;
    var s(1) = 0;
    s := a * s + w * u;
    output y(0);
    y := s;
}
";

/// Trains `a` and `w` of [`CIRCUIT`] on [`series`] with Adam.
const SPEC: &str = r#"circuit = "tiny.rnn"
out = "out"
seed = 1
dt = 1
method = "adam"
epochs = 12
batch = 2

[adam]
lr = 0.1

[trainable]
params = ["a", "w"]
init = { w = { uniform = 0.2 } }

[data]
csv = ["a.csv", "b.csv", "c.csv", "d.csv"]
test_csv = "test.csv"
window = 40
warmup = 1
inputs = { u = "u" }
targets = { y = "y" }
"#;

/// `rows` rows of a drive `u` and the response `y(t+1) = 0.8 y(t) + 0.5 u(t)` (from `y = 0`).
fn series(rows: usize, phase: f64) -> String {
    let mut out = String::from("t,u,y\n");
    let mut y = 0.0f64;
    for k in 0..rows {
        let t = k as f64;
        let u = (0.3 * t + phase).sin() + 0.5 * (0.07 * t).sin();
        out.push_str(&format!("{k},{u:?},{y:?}\n"));
        y = 0.8 * y + 0.5 * u;
    }
    out
}

fn setup(name: &str, spec: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    std::fs::write(dir.join("tiny.rnn"), CIRCUIT).expect("circuit");
    for (k, name) in ["a", "b", "c", "d"].iter().enumerate() {
        std::fs::write(dir.join(format!("{name}.csv")), series(40, k as f64)).expect("train data");
    }
    std::fs::write(dir.join("test.csv"), series(40, 0.5)).expect("test data");
    std::fs::write(dir.join("spec.toml"), spec).expect("spec");
    dir
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn train(dir: &Path, extra: &[&str]) -> std::process::Output {
    let spec = dir.join("spec.toml");
    let mut args = vec!["train", spec.to_str().expect("utf-8")];
    args.extend_from_slice(extra);
    rnnc(&args)
}

/// The log's lines as JSON.
fn log(dir: &Path) -> Vec<serde_json::Value> {
    read(&dir.join("out/train.jsonl")).lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect()
}

const OUTPUTS: [&str; 5] = ["trained.rnn", "train.jsonl", "checkpoint.json", "loss.svg", "fit.svg"];

fn assert_same_outputs(a: &Path, b: &Path) {
    for f in OUTPUTS {
        assert!(read(&a.join("out").join(f)) == read(&b.join("out").join(f)), "{f} differs after the resume");
    }
}

#[test]
fn every_method_lowers_the_loss_and_writes_its_files() {
    for (method, section) in
        [("adam", "[adam]\nlr = 0.1"), ("sgd", "[sgd]\nlr = 0.1\nmomentum = 0.5"), ("ekf", ""), ("dekf", "")]
    {
        let mut spec = SPEC
            .replace("epochs = 12", "epochs = 40")
            .replace("method = \"adam\"", &format!("method = \"{method}\""))
            .replace("[adam]\nlr = 0.1", section);
        if !method.starts_with("adam") && !method.starts_with("sgd") {
            spec = spec.replace("batch = 2\n", "");
        }
        let dir = setup(&format!("lower_{method}"), &spec);
        let out = train(&dir, &[]);
        assert!(out.status.success(), "{method}: {}", String::from_utf8_lossy(&out.stderr));
        let table = String::from_utf8_lossy(&out.stdout);
        assert!(table.contains("after 40 epochs") && table.contains("persistence"), "{table}");
        assert!(table.contains("updates per epoch (wall, evaluations excluded): median"), "{table}");
        assert!(table.contains("over 40 epochs"), "{table}");
        let lines = log(&dir);
        assert_eq!(lines.len(), 41, "{method}: epoch 0 and 40 epochs");
        for (k, l) in lines.iter().enumerate() {
            assert_eq!(l["epoch"], serde_json::json!(k));
        }
        let e = |k: usize, key: &str| lines[k][key].as_f64().expect("a number");
        assert!(e(40, "train") < 0.1 * e(0, "train"), "{method}: {} -> {}", e(0, "train"), e(40, "train"));
        assert!(e(40, "test") < 0.1 * e(0, "test"), "{method}: {} -> {}", e(0, "test"), e(40, "test"));
        for f in OUTPUTS {
            assert!(dir.join("out").join(f).is_file(), "{method}: no {f}");
        }
        for svg in ["loss.svg", "fit.svg"] {
            assert!(read(&dir.join("out").join(svg)).starts_with("<svg"), "{svg}");
        }
        // The learned values approach the data's 0.8 and 0.5.
        let trained = read(&dir.join("out/trained.rnn"));
        let value = |name: &str| -> f64 {
            let line = trained.lines().find(|l| l.trim_start().starts_with(&format!("param {name} ="))).expect(name);
            line.split('=').nth(1).and_then(|v| v.trim().trim_end_matches(';').parse().ok()).expect("a number")
        };
        assert!((value("a") - 0.8).abs() < 0.15 && (value("w") - 0.5).abs() < 0.15, "{method}: {trained}");
    }
}

#[test]
fn the_trained_circuit_reparses_and_reproduces_the_logged_test_loss() {
    // One window per file, scored from row 1, so `rnnc run` over the test file is the test set.
    let spec = SPEC.replace("window = 40\n", "");
    let dir = setup("reproduce", &spec);
    let out = train(&dir, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let trained = dir.join("out/trained.rnn");
    assert!(read(&trained).starts_with("// Trained by `rnnc train`"));
    let check = rnnc(&["check", trained.to_str().expect("utf-8")]);
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    // The test file's inputs alone, run through the trained circuit.
    let test = Csv::parse(&read(&dir.join("test.csv")));
    let (u, d) = (test.col("u"), test.col("y"));
    let inputs: String =
        std::iter::once("t,u\n".to_string()).chain(u.iter().enumerate().map(|(k, u)| format!("{k},{u:?}\n"))).collect();
    std::fs::write(dir.join("u.csv"), inputs).expect("inputs");
    let run = rnnc(&[
        "run",
        trained.to_str().expect("utf-8"),
        "--method",
        "euler",
        "--dt",
        "1",
        "--duration",
        &(u.len() - 1).to_string(),
        "--inputs",
        dir.join("u.csv").to_str().expect("utf-8"),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let y = Csv::parse(&String::from_utf8_lossy(&run.stdout)).col("y");
    assert_eq!(y.len(), d.len());
    let e: f64 = (1..d.len()).map(|k| 0.5 * (y[k] - d[k]).powi(2)).sum::<f64>() / (d.len() - 1) as f64;
    let logged = log(&dir).last().and_then(|l| l["test"].as_f64()).expect("a test E");
    assert!((e - logged).abs() <= 1e-12 * logged.abs(), "run: {e}, log: {logged}");
}

#[test]
fn a_run_stopped_and_resumed_equals_an_uninterrupted_one() {
    let whole = setup("whole", SPEC);
    let out = train(&whole, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    // Stopped in the middle of epoch 3 (2 updates of 2 windows an epoch), then resumed.
    let cut = setup("cut", SPEC);
    let out = train(&cut, &["--stop-after", "5"]);
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let err = unwrapped(&out.stderr);
    assert!(err.contains("interrupted in epoch 3") && err.contains("--resume"), "{err}");
    let ck: serde_json::Value = serde_json::from_str(&read(&cut.join("out/checkpoint.json"))).expect("json");
    assert_eq!((ck["epoch"].as_u64(), ck["position"].as_u64()), (Some(2), Some(2)), "{ck}");
    // Stopped again, twice, and finished.
    for stop in ["3", "7"] {
        let out = train(&cut, &["--resume", "--stop-after", stop]);
        assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let out = train(&cut, &["--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_outputs(&whole, &cut);
    // Its timings are of the epochs that the last part ran from their start: 5 + 3 + 7 updates
    // came before, so it finished epoch 8 and ran epochs 9 to 12.
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("median") && table.contains("over 4 epochs"), "{table}");

    // Trained for fewer epochs, then resumed with the spec's `epochs` raised.
    let short = setup("short", &SPEC.replace("epochs = 12", "epochs = 5"));
    assert!(train(&short, &[]).status.success());
    std::fs::write(short.join("spec.toml"), SPEC).expect("spec");
    let out = train(&short, &["--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_outputs(&whole, &short);

    // Any other change to the spec makes the checkpoint foreign.
    std::fs::write(short.join("spec.toml"), SPEC.replace("lr = 0.1", "lr = 0.2")).expect("spec");
    let out = train(&short, &["--resume"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(unwrapped(&out.stderr).contains("belongs to another"), "{out:?}");

    // A damaged checkpoint is an error, not a panic.
    std::fs::write(short.join("spec.toml"), SPEC).expect("spec");
    let ckpt = short.join("out/checkpoint.json");
    let mut ck: serde_json::Value = serde_json::from_str(&read(&ckpt)).expect("json");
    ck["position"] = serde_json::json!(99);
    std::fs::write(&ckpt, ck.to_string()).expect("checkpoint");
    let out = train(&short, &["--resume"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(unwrapped(&out.stderr).contains("does not add up"), "{out:?}");
    std::fs::write(&ckpt, "{\"epoch\": ").expect("checkpoint");
    let out = train(&short, &["--resume"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(unwrapped(&out.stderr).contains("is damaged"), "{out:?}");
}

#[test]
fn a_killed_run_resumes_to_the_result_of_an_uninterrupted_one() {
    let spec = SPEC.replace("epochs = 12", "epochs = 150").replace("batch = 2", "batch = 1");
    let whole = setup("kill_whole", &spec);
    let out = train(&whole, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let dir = setup("killed", &spec);
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(["train", dir.join("spec.toml").to_str().expect("utf-8")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start rnnc train");
    let ckpt = dir.join("out/checkpoint.json");
    let start = Instant::now();
    loop {
        let epoch = std::fs::read_to_string(&ckpt)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["epoch"].as_u64())
            .unwrap_or(0);
        if epoch >= 3 || start.elapsed() > Duration::from_secs(60) || child.try_wait().ok().flatten().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    let _ = child.wait();
    let out = train(&dir, &["--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_outputs(&whole, &dir);
}

/// The stderr of a spec that fails, with the spec written as `bad.toml`.
fn spec_error(spec: &str) -> String {
    let dir = setup("bad", SPEC);
    let path = dir.join("bad.toml");
    std::fs::write(&path, spec).expect("spec");
    let out = rnnc(&["train", path.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(1), "{spec}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The 1-based line of the spec's first line containing `what`.
fn line_of(spec: &str, what: &str) -> usize {
    1 + spec.lines().position(|l| l.contains(what)).unwrap_or_else(|| panic!("no `{what}` in the spec"))
}

#[test]
fn bad_specs_get_diagnostics_that_point_into_the_spec() {
    let check = |spec: String, at: &str, words: &[&str]| {
        let e = spec_error(&spec);
        let line = line_of(&spec, at);
        assert!(e.contains(&format!("bad.toml:{line}:")), "want bad.toml:{line}: in\n{e}");
        for w in words {
            assert!(e.contains(w), "want `{w}` in\n{e}");
        }
    };
    check(
        SPEC.replace("method = \"adam\"", "method = \"lbfgs\""),
        "lbfgs",
        &["unknown training method `lbfgs`", "`dekf`"],
    );
    check(
        SPEC.replace("params = [\"a\", \"w\"]", "params = [\"a\", \"ww\"]"),
        "params",
        &["`ww` is not a param", "a, w"],
    );
    check(SPEC.replace("params = [\"a\", \"w\"]", "params = [\"c_*\"]"), "params", &["`c_*` matches no param", "a, w"]);
    check(SPEC.replace("epochs = 12", "epochs = 0"), "epochs", &["epochs must be 1 to"]);
    check(SPEC.replace("epochs = 12", "epochs = \"many\""), "epochs", &["not valid"]);
    check(SPEC.replace("seed = 1", "seed = 1\ncolour = \"blue\""), "colour", &["colour"]);
    check(SPEC.replace("lr = 0.1", "lr = -1"), "lr = -1", &["lr must lie in (0"]);
    check(SPEC.replace("dt = 1", "dt = 0"), "dt = 0", &["dt must lie in (0"]);
    check(SPEC.replace("u = \"u\"", "u = \"v\""), "inputs", &["the circuit has no neuron `v`", "u"]);
    check(
        SPEC.replace("targets = { y = \"y\" }", "targets = { z = \"y\" }"),
        "targets",
        &["has no column `z`", "u, y"],
    );
    check(
        SPEC.replace("test_csv = \"test.csv\"", "test_csv = \"nope.csv\""),
        "nope.csv",
        &["cannot read", "relative to the spec"],
    );
    check(SPEC.replace("circuit = \"tiny.rnn\"", "circuit = \"nope.rnn\""), "nope.rnn", &["does not exist"]);
    check(SPEC.replace("[adam]", "[sgd]"), "[sgd]", &["the spec sets [sgd] but the method is `adam`"]);
    check(
        SPEC.replace("method = \"adam\"", "method = \"ekf\"").replace("[adam]\nlr = 0.1\n", ""),
        "batch",
        &["`batch` applies to the gradient methods"],
    );
    check(
        SPEC.replace("init = { w = { uniform = 0.2 } }", "init = { q = 1.0 }"),
        "init",
        &["`q` in [trainable.init] names no trained param"],
    );
    check(
        SPEC.replace("init = { w = { uniform = 0.2 } }", "init = { w = { uniform = -1 } }"),
        "init",
        &["starting value of `w` is not usable"],
    );
    check(SPEC.replace("warmup = 1", "warmup = 40"), "window", &["scores nothing"]);
    check(
        SPEC.replace("csv = [\"a.csv\", \"b.csv\", \"c.csv\", \"d.csv\"]", "gait = \"seed001\""),
        "seed001",
        &["unknown gait data `seed001`"],
    );
    // A CSV whose rows are not one step apart points at the row in the data file.
    let dir = setup("bad_rows", SPEC);
    std::fs::write(dir.join("test.csv"), "t,u,y\n0,1,2\n1,1,2\n3,1,2\n").expect("data");
    let out = train(&dir, &[]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("row 3 is at t = 3") && e.contains("test.csv:4:"), "{e}");
}

#[test]
fn the_help_documents_the_spec() {
    let out = rnnc(&["train", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for key in [
        "circuit",
        "trainable",
        "params",
        "init",
        "csv",
        "gait",
        "inputs",
        "targets",
        "window",
        "warmup",
        "method",
        "epochs",
        "seed",
        "--resume",
        "ekf",
        "dekf",
    ] {
        assert!(help.contains(key), "no `{key}` in\n{help}");
    }
    assert!(!help.contains("stop-after"), "the test hook is hidden");
}

#[test]
fn every_seed000_spec_parses_and_names_its_rows_circuit() {
    use rnnc::learn::data::seed000::TABLE1;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("circuits/seed000");
    for arch in &TABLE1 {
        let path = dir.join(format!("{}.toml", arch.name));
        let mut map = rnnc::source::SourceMap::new();
        let file = map.add(path.display().to_string(), read(&path));
        let spec = rnnc::train::spec::parse(&map, file).unwrap_or_else(|d| panic!("{}: {d:?}", path.display()));
        assert_eq!(spec.circuit, format!("{}.rnn", arch.name));
        assert_eq!(spec.method.name(), if arch.name == "rnn_ekf" { "ekf" } else { "adam" }, "{}", arch.name);
        assert_eq!((spec.dt, spec.warmup, spec.source.clone()), (1.0, 2, rnnc::train::spec::Source::Seed000));
        let cfile = map.add(arch.name.to_string(), read(&dir.join(&spec.circuit)));
        let circuit = rnnc::sema::compile(&mut map, cfile, None).unwrap_or_else(|d| panic!("{}: {d:?}", arch.name));
        assert_eq!(spec.inputs.len(), circuit.inputs().len(), "{}", arch.name);
        for (_, neuron, _) in &spec.targets {
            assert!(circuit.neuron(neuron).is_some(), "{}: no {neuron}", arch.name);
        }
    }
}

/// The worked example shipped in `circuits/train/` (docs/learn.md §14) is this file's circuit
/// and data, and trains as the docs say. `RNNC_BLESS=1` rewrites the shipped circuit and CSVs.
#[test]
fn the_shipped_worked_example_is_this_tests_and_trains() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("circuits/train");
    let mut want = vec![("tiny.rnn".to_string(), CIRCUIT.to_string())];
    for (k, name) in ["a", "b", "c", "d"].iter().enumerate() {
        want.push((format!("{name}.csv"), series(40, k as f64)));
    }
    want.push(("test.csv".to_string(), series(40, 0.5)));
    let bless = std::env::var_os("RNNC_BLESS").is_some();
    for (name, text) in &want {
        let path = dir.join(name);
        if bless {
            std::fs::write(&path, text).expect("bless");
        }
        let got = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(&got == text, "{} differs from tests/train.rs's; rerun with RNNC_BLESS=1", path.display());
    }
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/train/tiny");
    let _ = std::fs::remove_dir_all(&out);
    let spec = dir.join("spec.toml");
    let o = rnnc(&["train", spec.to_str().expect("utf-8 path")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trained = std::fs::read_to_string(out.join("trained.rnn")).expect("trained.rnn");
    let value = |p: &str| -> f64 {
        let line = trained.lines().find(|l| l.trim_start().starts_with(&format!("param {p} ="))).expect("param line");
        line.split('=').nth(1).expect("value").trim().trim_end_matches(';').parse().expect("number")
    };
    // docs/learn.md: Adam reaches a = 0.79, w = 0.51 in 40 epochs (the data's 0.8 and 0.5).
    assert!((value("a") - 0.8).abs() < 0.02 && (value("w") - 0.5).abs() < 0.02, "{trained}");
}

/// `weights = "w.npz"`: the file's values start the trained params (an `init` rule still wins)
/// and hold the others; the same as writing them into the circuit and `init`.
#[test]
fn a_weights_file_gives_start_values_and_fixed_params() {
    use rnnc::weights::{Tensor, write_npz};
    let scalar = |name: &str, v: f64| Tensor { name: name.into(), shape: vec![], data: vec![v] };
    let base = SPEC.replace("epochs = 12", "epochs = 2");
    let with = |name: &str, params: &str, init: &str, weights: Option<&[Tensor]>, circuit: Option<&str>| {
        let mut spec =
            base.replace("params = [\"a\", \"w\"]", params).replace("init = { w = { uniform = 0.2 } }", init);
        if weights.is_some() {
            spec = format!("weights = \"w.npz\"\n{spec}");
        }
        let dir = setup(name, &spec);
        if let Some(ts) = weights {
            std::fs::write(dir.join("w.npz"), write_npz(ts).unwrap()).unwrap();
        }
        if let Some(c) = circuit {
            std::fs::write(dir.join("tiny.rnn"), c).unwrap();
        }
        let out = train(&dir, &[]);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        read(&dir.join("out/train.jsonl"))
    };
    let both = "params = [\"a\", \"w\"]";
    let reference = with("weights_ref", both, "init = { a = 0.7, w = 0.3 }", None, None);
    let file = [scalar("a", 0.7), scalar("w", 0.3)];
    assert_eq!(with("weights_start", both, "", Some(&file), None), reference, "start values from the file");
    let other = [scalar("a", 0.7), scalar("w", 9.0)];
    assert_eq!(with("weights_init_wins", both, "init = { w = 0.3 }", Some(&other), None), reference, "init wins");
    // `w` not trained: the file's value holds it, as the circuit's own value would.
    let only_a = "params = [\"a\"]";
    let fixed = CIRCUIT.replace("param w = 0.1;", "param w = 0.3;");
    let held = with("weights_held_ref", only_a, "init = { a = 0.7 }", None, Some(&fixed));
    assert_eq!(with("weights_held", only_a, "", Some(&file), None), held, "a fixed param from the file");
    // No param arrays: no trained.npz.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train/weights_held/out");
    assert!(dir.join("trained.rnn").exists() && !dir.join("trained.npz").exists());
    // A bad file is a diagnostic that points at the spec's `weights`.
    let spec = format!("weights = \"nope.npz\"\n{base}");
    let dir = setup("weights_missing", &spec);
    let out = train(&dir, &[]);
    assert_eq!(out.status.code(), Some(1));
    let err = unwrapped(&out.stderr);
    assert!(err.contains("cannot read the weights file") && err.contains("the weights file, named here"), "{err}");
}

/// Seed 001's spec (circuits/seed001/*.toml) cut down: `units` units, the Walk1 sequences
/// `walk1_00?` of a fresh `rnnc walk --data`, a few epochs.
fn small_cell_spec(kind: &str, dir: &Path, epochs: usize) -> String {
    let shipped = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("circuits/seed001/{kind}.toml")));
    let data = dir.join("data");
    let mut spec = String::new();
    for line in shipped.lines() {
        let line = match line.split(" = ").next() {
            Some("out") => "out = \"out\"".to_string(),
            Some("epochs") => format!("epochs = {epochs}"),
            Some("csv") => format!("csv = \"{}/train/walk1_00*.csv\"", data.display()),
            Some("test_csv") => format!("test_csv = \"{}/test/walk1_0*.csv\"", data.display()),
            Some("lr") => "lr = 0.01".to_string(),
            _ => line.to_string(),
        };
        spec.push_str(&line);
        spec.push('\n');
    }
    spec
}

#[test]
fn small_gated_cells_learn_the_walkers_next_step() {
    for kind in ["lstm", "gru"] {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train").join(format!("cell_{kind}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let made = rnnc(&["walk", "--data", dir.join("data").to_str().expect("utf-8")]);
        assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
        let model = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("circuits/seed001/{kind}.rnn")));
        std::fs::write(dir.join(format!("{kind}.rnn")), model.replace("param H = 100;", "param H = 6;"))
            .expect("model");
        std::fs::write(dir.join("spec.toml"), small_cell_spec(kind, &dir, 6)).expect("spec");
        let out = train(&dir, &[]);
        assert!(out.status.success(), "{kind}: {}", String::from_utf8_lossy(&out.stderr));
        let lines = log(&dir);
        let first = lines.first().and_then(|l| l["train"].as_f64()).expect("a first loss");
        let last = lines.last().and_then(|l| l["train"].as_f64()).expect("a last loss");
        let test = lines.last().and_then(|l| l["test"].as_f64()).expect("a test loss");
        assert!(last < 0.2 * first, "{kind}: the loss fell only from {first} to {last}");
        assert!(test.is_finite() && test < first, "{kind}: test loss {test} (start {first})");
        // The trained weights come out as a weights file that `rnnc run` takes back.
        let npz = dir.join("out/trained.npz");
        let check = rnnc(&[
            "run",
            dir.join(format!("{kind}.rnn")).to_str().expect("utf-8"),
            "--weights",
            npz.to_str().expect("utf-8"),
            "--method",
            "euler",
            "--dt",
            "1",
            "--duration",
            "3",
        ]);
        assert!(check.status.success(), "{kind}: {}", String::from_utf8_lossy(&check.stderr));
    }
}

#[test]
fn an_orthogonal_start_gives_a_recurrent_kernel_orthonormal_rows() {
    // Keras starts an LSTM's or GRU's recurrent kernel (H, 3H) orthogonal. One epoch at a
    // learning rate of 1e-12 leaves the start in trained.npz to within 1e-9.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train").join("orthogonal");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let made = rnnc(&["walk", "--data", dir.join("data").to_str().expect("utf-8")]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let model = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("circuits/seed001/gru.rnn"));
    std::fs::write(dir.join("gru.rnn"), model.replace("param H = 100;", "param H = 5;")).expect("model");
    let spec = small_cell_spec("gru", &dir, 1).replace("lr = 0.01", "lr = 1e-12");
    let spec = spec.replace(
        "\"gru.recurrent_kernel\" = { uniform = 0.122474 }",
        "\"gru.recurrent_kernel\" = { orthogonal = 1.5 }",
    );
    assert!(spec.contains("orthogonal = 1.5"), "the shipped spec's init changed:\n{spec}");
    std::fs::write(dir.join("spec.toml"), &spec).expect("spec");
    let out = train(&dir, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let tensors = rnnc::weights::read(&dir.join("out/trained.npz")).expect("trained.npz");
    let k = tensors.iter().find(|t| t.name == "gru/recurrent_kernel").expect("the recurrent kernel");
    assert_eq!(k.shape, vec![5, 15]);
    for a in 0..5 {
        for b in 0..5 {
            let dot: f64 = (0..15).map(|j| k.data[a * 15 + j] * k.data[b * 15 + j]).sum();
            let want = if a == b { 2.25 } else { 0.0 };
            assert!((dot - want).abs() < 1e-6, "rows {a}, {b}: {dot}");
        }
    }
    // Not a matrix: a diagnostic on the rule.
    let bad = spec.replace("\"dense.bias\" = 0", "\"dense.bias\" = { orthogonal = 1.0 }");
    assert!(bad != spec);
    std::fs::write(dir.join("spec.toml"), bad).expect("spec");
    let out = train(&dir, &[]);
    assert_eq!(out.status.code(), Some(1));
    let e = unwrapped(&out.stderr);
    assert_eq!(
        e.matches("cannot start orthogonal").count(),
        1,
        "one diagnostic for the rule, not one per element: {e}"
    );
}

/// `l2_params` names the trained params the L2 penalty covers: all of them is the default, one
/// of them penalises only that one (so the other trains as without a penalty), and a name
/// that is not trained is a diagnostic.
#[test]
fn l2_params_chooses_what_the_penalty_covers() {
    let with = |name: &str, l2: &str| {
        let spec = SPEC.replace("batch = 2\n", &format!("batch = 2\n{l2}\n"));
        let dir = setup(name, &spec);
        let out = train(&dir, &[]);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        read(&dir.join("out/trained.rnn"))
    };
    let none = with("l2_none", "");
    let all = with("l2_all", "l2 = 0.5");
    assert_eq!(with("l2_listed", "l2 = 0.5\nl2_params = [\"a\", \"w\"]"), all, "listing every trained param");
    let only_w = with("l2_only_w", "l2 = 0.5\nl2_params = [\"w\"]");
    assert!(only_w != all && only_w != none, "a penalty on `w` alone is neither none nor both");
    let value = |text: &str, p: &str| -> f64 {
        let line = text.lines().find(|l| l.trim_start().starts_with(&format!("param {p} ="))).expect("the param");
        line.split('=').nth(1).expect("a value").trim().trim_end_matches(';').parse().expect("a number")
    };
    // The penalty pulls `w` toward 0.
    assert!(value(&only_w, "w").abs() < value(&none, "w").abs(), "{only_w}\n{none}");

    let dir = setup("l2_unknown", &SPEC.replace("batch = 2\n", "batch = 2\nl2 = 0.5\nl2_params = [\"v\"]\n"));
    let out = train(&dir, &[]);
    assert_eq!(out.status.code(), Some(1));
    let err = unwrapped(&out.stderr);
    assert!(err.contains("`v` in l2_params names no trained param"), "{err}");
    assert!(err.contains("spec.toml:"), "{err}");
}
