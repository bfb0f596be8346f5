//! Every front door runs circuits through the one engine: one matrix of method × back-end goes
//! through `rnnc run`, the REPL, a robot rollout and `rnnc np`, and the defects a new user hit at
//! those doors stay fixed (each test here failed before its fix).

mod common;

use common::{Csv, remove_temp, rnnc, write_temp};
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const METHODS: [&str; 4] = ["euler", "rk4", "dopri5", "rodas4"];
const BACKENDS: [&str; 2] = ["jit", "interp"];

/// A robot trajectory CSV's column (an empty field, the CoP of an unloaded robot, reads as NaN).
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column `{name}`"));
    lines.map(|l| l.split(',').nth(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)).collect()
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// `0.5 y' + y = u` with u = 1 held: y = 1 - exp(-2 t) from 0.
const LAG: &str = "circuit lag { input u = 1; var y(0.5) = 0; y := u; }";

fn lag_exact(t: f64) -> f64 {
    1.0 - (-2.0 * t).exp()
}

// ---- the matrix --------------------------------------------------------------------------------

#[test]
fn every_method_and_backend_through_rnnc_run() {
    let f = write_temp("lag.rnn", LAG);
    let p = f.to_str().unwrap();
    for method in METHODS {
        let mut finals = Vec::new();
        for backend in BACKENDS {
            let out = rnnc(&["run", p, "--duration", "1", "--sample", "0.5", "--method", method, "--backend", backend]);
            let (stdout, stderr) = text(&out);
            assert!(out.status.success(), "{method}/{backend}: {stderr}");
            assert!(stderr.is_empty(), "{method}/{backend} warned: {stderr}");
            let csv = Csv::parse(&stdout);
            let y = *csv.col("y").last().unwrap();
            let tol = if method == "euler" { 1e-3 } else { 1e-6 };
            assert!((y - lag_exact(1.0)).abs() < tol, "{method}/{backend}: {y}");
            finals.push(y);
        }
        assert_eq!(finals[0].to_bits(), finals[1].to_bits(), "{method}: the back-ends differ");
    }
    remove_temp(&f);
}

#[test]
fn every_method_and_backend_through_the_repl() {
    let f = write_temp("lag.rnn", LAG);
    let mut script = format!(":load {}\n", f.display());
    for method in METHODS {
        for backend in BACKENDS {
            script.push_str(&format!(
                ":run 1 0.001 0.5 method={method} backend={backend}\n:csv {}.{method}.{backend}.csv y\n",
                f.display()
            ));
        }
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .arg("repl")
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rnnc repl");
    child.stdin.take().unwrap().write_all(script.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    for method in METHODS {
        let mut finals = Vec::new();
        for backend in BACKENDS {
            let csv =
                std::fs::read_to_string(format!("{}.{method}.{backend}.csv", f.display())).expect("the :csv file");
            let y = *Csv::parse(&csv).col("y").last().unwrap();
            let tol = if method == "euler" { 1e-3 } else { 1e-6 };
            assert!((y - lag_exact(1.0)).abs() < tol, "{method}/{backend}: {y}");
            finals.push(y);
        }
        assert_eq!(finals[0].to_bits(), finals[1].to_bits(), "{method}: the back-ends differ in the REPL");
    }
    remove_temp(&f);
}

/// HOAP-1 standing for a quarter second under each method and back-end: the back-ends agree bit for
/// bit, and every method keeps it up.
#[test]
fn every_method_and_backend_through_a_robot_rollout() {
    let stand = format!("{}/circuits/hoap1/stand.rnn", env!("CARGO_MANIFEST_DIR"));
    let dir = write_temp("x", "");
    for method in METHODS {
        let mut trajectories = Vec::new();
        for backend in BACKENDS {
            let csv = dir.with_file_name(format!("{method}.{backend}.csv"));
            let out = rnnc(&[
                "run",
                &stand,
                "--robot",
                "hoap1",
                "--duration",
                "0.25",
                "--method",
                method,
                "--backend",
                backend,
                "--out",
                csv.to_str().unwrap(),
            ]);
            let (_, stderr) = text(&out);
            assert!(out.status.success(), "{method}/{backend}: {stderr}");
            trajectories.push(std::fs::read_to_string(&csv).expect("trajectory"));
        }
        assert_eq!(trajectories[0], trajectories[1], "{method}: the back-ends differ on the robot");
        let z = column(&trajectories[0], "base_z");
        assert!(z.last().unwrap() > &0.2, "{method}: the robot fell ({:?})", z.last());
    }
    remove_temp(&dir);
}

/// A tiny search under each integrator and back-end: it runs, and the two back-ends write the
/// same log, trial for trial.
#[test]
fn every_method_and_backend_through_np() {
    let circuit = include_str!("../circuits/biped12/grow.rnn");
    for method in METHODS {
        let mut logs = Vec::new();
        for backend in BACKENDS {
            let spec = format!(
                "base = \"grow.rnn\"\nrobot = \"biped12\"\nduration = 0.3\nout = \"out/g\"\nintegrator = \"{method}\"\nbackend = \"{backend}\"\nworkers = 1\n\n[[order]]\nname = \"one\"\nparams = [\"d1\"]\ndelta = 0.01\nstep = 0.02\nbudget = 3\nadvice = [{{ kind = \"stability\", weight = 1 }}]\n"
            );
            let f = write_temp("spec.toml", &spec);
            std::fs::write(f.with_file_name("grow.rnn"), circuit).unwrap();
            let out = rnnc(&["np", f.to_str().unwrap()]);
            let (_, stderr) = text(&out);
            assert!(out.status.success(), "{method}/{backend}: {stderr}");
            // `out/` did not exist: it was made.
            logs.push(std::fs::read_to_string(f.with_file_name("out/g.jsonl")).expect("the log"));
            remove_temp(&f);
        }
        assert!(logs[0].lines().count() >= 1, "{}", logs[0]);
        assert_eq!(logs[0], logs[1], "{method}: the back-ends' searches differ");
    }
}

// ---- defects -----------------------------------------------------------------------------------

/// A circuit with an input the robot does not drive, and one it does.
const MIXED: &str = "circuit m {
    input chest_pitch;
    input gain = 0;
    output l_knee(0.01) = 0;
    l_knee := gain + 0 * chest_pitch;
}";

#[test]
fn input_options_set_the_inputs_a_robot_does_not_drive() {
    let f = write_temp("mixed.rnn", MIXED);
    let p = f.to_str().unwrap();
    let csv = f.with_file_name("run.csv");
    // `gain` is not a sensor: --input sets it, and the knee follows.
    let out = rnnc(&[
        "run",
        p,
        "--robot",
        "hoap1",
        "--duration",
        "0.5",
        "--input",
        "gain=0.3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let knee = column(&std::fs::read_to_string(&csv).unwrap(), "l_knee_target");
    assert!((knee.last().unwrap() - 0.3).abs() < 2e-3, "{:?}", knee.last());
    // Without it, `gain` is no sensor of the robot: refused as before, with the sensors named.
    let out = rnnc(&["run", p, "--robot", "hoap1", "--duration", "0.1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out).1.contains("no sensor `gain`"), "{}", text(&out).1);
    // A name that is no input at all: the same error as without a robot.
    let out = rnnc(&["run", p, "--robot", "hoap1", "--duration", "0.1", "--input", "gain=1", "--input", "gian=1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out).1.contains("`gian` is not an input port"), "{}", text(&out).1);
    // An input the robot drives cannot be set as well: a usage error.
    let out =
        rnnc(&["run", p, "--robot", "hoap1", "--duration", "0.1", "--input", "gain=1", "--input", "chest_pitch=0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out).1.contains("hoap1 drives these inputs"), "{}", text(&out).1);
    // --inputs likewise, through a CSV column.
    let series = f.with_file_name("gain.csv");
    std::fs::write(&series, "t,gain\n0,0.1\n1,0.2\n").unwrap();
    let out = rnnc(&[
        "run",
        p,
        "--robot",
        "hoap1",
        "--duration",
        "0.5",
        "--inputs",
        series.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let knee = column(&std::fs::read_to_string(&csv).unwrap(), "l_knee_target");
    assert!((knee.last().unwrap() - 0.15).abs() < 3e-3, "{:?}", knee.last());
    remove_temp(&f);
}

#[test]
fn option_errors_exit_2() {
    let stand = format!("{}/circuits/hoap1/stand.rnn", env!("CARGO_MANIFEST_DIR"));
    for (args, says) in [
        (vec!["--control-rate", "300"], "not a whole multiple"),
        (vec!["--dt", "0.01"], "longer than a control tick"),
        (vec!["--duration", "1e7"], "physics steps"),
    ] {
        let out = rnnc(&[&["run", stand.as_str(), "--robot", "hoap1"], &args[..]].concat());
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out).1);
        assert!(text(&out).1.contains(says), "{args:?}: {}", text(&out).1);
    }
    // rodas4 is no longer refused on a robot (every method at every front door).
    let out = rnnc(&["run", &stand, "--robot", "hoap1", "--duration", "0.05", "--method", "rodas4"]);
    assert!(out.status.success(), "{}", text(&out).1);
    // Too many steps without a robot is an option error too.
    let f = write_temp("lag.rnn", LAG);
    let out = rnnc(&["run", f.to_str().unwrap(), "--duration", "1e12"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out).1);
    remove_temp(&f);
}

#[test]
fn a_negative_number_gets_the_real_message() {
    let f = write_temp("lag.rnn", LAG);
    let out = rnnc(&["run", f.to_str().unwrap(), "--duration", "-1"]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr.contains("must be 0 or more"), "{stderr}");
    assert!(!stderr.contains("'-- -1'"), "{stderr}");
    remove_temp(&f);
}

#[test]
fn a_replay_or_plot_named_for_another_format_is_refused() {
    let stand = format!("{}/circuits/hoap1/stand.rnn", env!("CARGO_MANIFEST_DIR"));
    for (flag, name) in [("--replay", "r.svg"), ("--plot", "p.html")] {
        let out = rnnc(&["run", &stand, "--robot", "hoap1", "--duration", "0.05", flag, name]);
        assert_eq!(out.status.code(), Some(2), "{flag} {name}");
        assert!(text(&out).1.contains("but the name ends in"), "{}", text(&out).1);
        assert!(!Path::new(name).exists());
    }
}

#[test]
fn a_circuit_driving_no_motor_is_warned_about() {
    let f = write_temp("idle.rnn", "circuit idle { var y(1) = 0; y := 1; }");
    let out = rnnc(&["run", f.to_str().unwrap(), "--robot", "hoap1", "--duration", "0.05"]);
    assert!(out.status.success());
    assert!(text(&out).1.contains("drives none of hoap1's motors"), "{}", text(&out).1);
    remove_temp(&f);
}

/// With `--inputs` in discrete time a row is taken exactly at its time: at t = 35 · 0.01 the
/// circuit sees the row's 0.663, not 0.6629999999999935.
#[test]
fn a_csv_row_is_taken_exactly_at_its_time() {
    let f = write_temp("delay.rnn", "circuit d { input u = 0; var z(0.01) = 0; z := u; }");
    let mut series = String::from("t,u\n");
    for k in 0..=100 {
        series.push_str(&format!("{},{}\n", k as f64 / 100.0, 0.313 + 0.01 * k as f64));
    }
    let s = f.with_file_name("u.csv");
    std::fs::write(&s, &series).unwrap();
    let out = rnnc(&[
        "run",
        f.to_str().unwrap(),
        "--method",
        "euler",
        "--dt",
        "0.01",
        "--duration",
        "1",
        "--inputs",
        s.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let csv = Csv::parse(&text(&out).0);
    let u = csv.col("u");
    let z = csv.col("z");
    for k in 0..=100 {
        let row: f64 = format!("{}", 0.313 + 0.01 * k as f64).parse().unwrap();
        assert_eq!(u[k], row, "u at row {k}");
        if k > 0 {
            // A unit delay: z[k] = u[k - 1] exactly.
            assert_eq!(z[k], u[k - 1], "z at row {k}");
        }
    }
    remove_temp(&f);
}

// ---- Ctrl-C ------------------------------------------------------------------------------------

/// Starts `rnnc ARGS`, waits until `ready` holds (or `after`), sends SIGINT, and returns the output.
fn interrupt(args: &[&str], after: Duration, ready: &dyn Fn() -> bool) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(args)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rnnc");
    let start = Instant::now();
    while start.elapsed() < after && !ready() {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(sent.success());
    let mut stdout = Vec::new();
    let mut stderr = Vec::new();
    child.stdout.take().unwrap().read_to_end(&mut stdout).unwrap();
    child.stderr.take().unwrap().read_to_end(&mut stderr).unwrap();
    let status = child.wait().unwrap();
    Output { status, stdout, stderr }
}

#[test]
fn ctrl_c_on_a_robot_run_writes_what_was_recorded() {
    let stand = format!("{}/circuits/hoap1/stand.rnn", env!("CARGO_MANIFEST_DIR"));
    let dir = write_temp("x", "");
    let (csv, metrics, replay, plot) = (
        dir.with_file_name("t.csv"),
        dir.with_file_name("m.json"),
        dir.with_file_name("r.html"),
        dir.with_file_name("p.svg"),
    );
    let out = interrupt(
        &[
            "run",
            &stand,
            "--robot",
            "hoap1",
            "--duration",
            "3000",
            "--out",
            csv.to_str().unwrap(),
            "--metrics",
            metrics.to_str().unwrap(),
            "--replay",
            replay.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ],
        Duration::from_secs(2),
        &|| false,
    );
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted at t ="), "{stderr}");
    assert!(stdout.contains("distance"), "the metrics table is printed: {stdout}");
    for p in [&csv, &metrics, &replay, &plot] {
        assert!(p.exists(), "{} was not written", p.display());
    }
    let rows = column(&std::fs::read_to_string(&csv).unwrap(), "t").len();
    assert!(rows > 10, "{rows} rows");
    remove_temp(&dir);
}

#[test]
fn ctrl_c_on_a_plain_run_keeps_the_rows_made() {
    let f = write_temp("lag.rnn", LAG);
    let csv = f.with_file_name("out.csv");
    let out = interrupt(
        &[
            "run",
            f.to_str().unwrap(),
            "--duration",
            "1e7",
            "--dt",
            "1e-3",
            "--sample",
            "1",
            "--out",
            csv.to_str().unwrap(),
        ],
        Duration::from_secs(1),
        &|| false,
    );
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted at t ="), "{stderr}");
    let rows = Csv::parse(&std::fs::read_to_string(&csv).expect("the rows up to Ctrl-C"));
    assert!(!rows.rows.is_empty());
    remove_temp(&f);
}

#[test]
fn ctrl_c_on_np_says_resume_goes_on() {
    let circuit = include_str!("../circuits/biped12/grow.rnn");
    let spec = include_str!("../circuits/biped12/search.toml")
        .replace("budget = 7", "budget = 400")
        .replace("duration = 1.0", "duration = 2.0");
    let f = write_temp("spec.toml", &spec);
    std::fs::write(f.with_file_name("grow.rnn"), circuit).unwrap();
    let ckpt = f.with_file_name("grown.checkpoint.json");
    let out = interrupt(&["np", f.to_str().unwrap()], Duration::from_secs(60), &|| ckpt.exists());
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("--resume` goes on"), "{stderr}");
    // What the checkpoint holds is kept (tests/np.rs resumes such a search to the same result).
    assert!(ckpt.exists());
    let log = std::fs::read_to_string(f.with_file_name("grown.jsonl")).unwrap();
    assert!(log.lines().count() > 0);
    remove_temp(&f);
}
