//! `rnnc nnm`: a training run on a tiny budget and its outputs, the learned networks reloaded
//! and run without learning, a killed run resumed to the result of an uninterrupted one, and bad
//! specs as diagnostics. Trials are a few simulated seconds long, so each test takes seconds.

mod common;

use common::rnnc;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CIRCUIT: &str = include_str!("../circuits/bioloid/walk.rnn");

/// The shipped spec, cut down: 4 trials of at most 3 s, going on after a success.
fn spec_text() -> String {
    let shipped = include_str!("../circuits/bioloid/walk.toml");
    shipped
        .replace("trials = 300", "trials = 4\nstop_at_success = false")
        .replace("trial_time = 300 ", "trial_time = 3.0 ")
        .replace("out = \"walk_nnm\"", "out = \"out/walk\"")
}

fn setup(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("nnm").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    std::fs::write(dir.join("walk.rnn"), CIRCUIT).expect("circuit");
    std::fs::write(dir.join("walk.toml"), spec_text()).expect("spec");
    dir
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The log's trials without their wall times (the only field that may differ between runs).
fn trials(log: &str) -> Vec<serde_json::Value> {
    log.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            v.as_object_mut().expect("an object").remove("wall_s");
            v
        })
        .collect()
}

fn controllers(networks: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(networks).expect("networks JSON");
    v["controllers"].clone()
}

#[test]
fn a_run_writes_its_log_networks_and_plots_and_the_networks_walk_again_without_learning() {
    let dir = setup("whole");
    let out = rnnc(&["nnm", path(&dir.join("walk.toml"))]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("trials              4") && summary.contains("double_support"), "{summary}");

    let log = trials(&read(&dir.join("out/walk.jsonl")));
    assert_eq!(log.len(), 4);
    for (k, t) in log.iter().enumerate() {
        assert_eq!(t["trial"], serde_json::json!(k));
        assert!(t["steps"].as_u64().is_some() && t["neurons"]["double_support"].as_u64().is_some(), "{t}");
    }
    let svg = read(&dir.join("out/walk_steps.svg"));
    assert!(svg.starts_with("<svg"), "{svg}");
    assert!(read(&dir.join("out/walk_neurons.svg")).starts_with("<svg"));
    let networks = read(&dir.join("out/walk.networks.json"));
    let v: serde_json::Value = serde_json::from_str(&networks).expect("networks JSON");
    assert_eq!(v["format"], "rnnc-nnm-networks");
    assert_eq!(v["trials"], 4);
    // Four trials of random moves have learned something.
    let learned: u64 = log[3]["neurons"].as_object().expect("counts").values().filter_map(|n| n.as_u64()).sum();
    assert!(learned > 10, "{learned} neurons");

    // Reloaded and run without learning: the trials run, the networks are not changed.
    let again = dir.join("again");
    let out = rnnc(&[
        "nnm",
        path(&dir.join("walk.toml")),
        "--networks",
        path(&dir.join("out/walk.networks.json")),
        "--no-learn",
        "--trials",
        "2",
        "--out",
        path(&again),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(trials(&read(&dir.join("again.jsonl"))).len(), 2);
    assert_eq!(controllers(&read(&dir.join("again.networks.json"))), controllers(&networks));
    let replayed = trials(&read(&dir.join("again.jsonl")));
    // The reloaded networks act: their predictions, not only random increments, move the robot.
    assert!(replayed[0]["predictions"].as_u64().is_some_and(|n| n > 0), "{}", replayed[0]);

    // A damaged networks file is refused with a diagnostic.
    let bad = dir.join("bad.networks.json");
    std::fs::write(&bad, networks.replacen("\"neurons\":[[0,0,", "\"neurons\":[[0,0,999999", 1)).expect("write");
    let out = rnnc(&["nnm", path(&dir.join("walk.toml")), "--networks", path(&bad), "--out", path(&again)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.networks.json"), "{err}");
}

#[test]
fn a_killed_training_resumes_to_the_result_of_an_uninterrupted_one() {
    let whole = setup("uninterrupted");
    let out = rnnc(&["nnm", path(&whole.join("walk.toml"))]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let dir = setup("killed");
    let spec = dir.join("walk.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(["nnm", path(&spec)])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start rnnc nnm");
    // Kill it once it has checkpointed two trials (or whenever it is, if it is quick).
    let ckpt = dir.join("out/walk.checkpoint.json");
    let start = Instant::now();
    loop {
        let done = std::fs::read_to_string(&ckpt)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["trials"].as_u64())
            .unwrap_or(0);
        if done >= 2 || start.elapsed() > Duration::from_secs(120) || child.try_wait().ok().flatten().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let out = rnnc(&["nnm", path(&spec), "--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(trials(&read(&dir.join("out/walk.jsonl"))), trials(&read(&whole.join("out/walk.jsonl"))));
    assert_eq!(read(&dir.join("out/walk.networks.json")), read(&whole.join("out/walk.networks.json")));
}

#[test]
fn bad_specs_point_at_the_key() {
    let dir = setup("bad");
    let cases = [
        ("trials = 4", "trials = -1", "trials must be"),
        ("\n[walk]\n", "\n[walk]\nspeed = 3\n", "unknown [walk] key `speed`"),
        ("trial_time = 3.0", "trial_time = 1e9", "physics steps"),
        ("\n[preset]\n", "\n[preset]\nwobble = 2\n", "no param `wobble`"),
    ];
    for (from, to, says) in cases {
        let text = spec_text().replacen(from, to, 1);
        assert_ne!(text, spec_text(), "{from}");
        std::fs::write(dir.join("walk.toml"), &text).expect("spec");
        let out = rnnc(&["nnm", path(&dir.join("walk.toml"))]);
        assert_eq!(out.status.code(), Some(1), "{to}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says) && err.contains("walk.toml"), "{to}: {err}");
    }
}
