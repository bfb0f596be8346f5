//! `rnnc np`: a small search on the biped, its outputs, an interrupted run resumed to the same
//! result, and bad specs as diagnostics.

mod common;

use common::rnnc;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The quick example of docs/np.md, as shipped.
const CIRCUIT: &str = include_str!("../circuits/biped12/grow.rnn");
const SPEC: &str = include_str!("../circuits/biped12/search.toml");

fn setup(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("np").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    std::fs::write(dir.join("grow.rnn"), CIRCUIT).expect("circuit");
    std::fs::write(dir.join("spec.toml"), SPEC).expect("spec");
    dir
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_search_writes_each_order_logs_every_trial_and_prints_a_table() {
    let dir = setup("whole");
    let spec = dir.join("spec.toml");
    let out = rnnc(&["np", spec.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("first") && table.contains("second") && table.contains("d1=") && table.contains("d2="),
        "{table}"
    );
    // The log: one JSON line per rollout, numbered from 0, with every advice of its order.
    let log = read(&dir.join("grown.jsonl"));
    let lines: Vec<serde_json::Value> = log.lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
    assert!(lines.len() <= 13 && lines.len() >= 8, "{} trials", lines.len());
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["trial"], serde_json::json!(k));
        assert!(l["cost"].as_f64().is_some_and(|c| c.is_finite() && c >= 0.0), "{l}");
        if l["order"] == "first" {
            assert!(l["advice"]["neuron:pitch_cost"].as_f64().is_some(), "{l}");
        }
    }
    // Each order's circuit is standalone, checks, and carries the values found.
    for order in ["first", "second"] {
        let path = dir.join(format!("grown_{order}.rnn"));
        let text = read(&path);
        assert!(text.starts_with("// Grown by `rnnc np`"), "{text}");
        let check = rnnc(&["check", path.to_str().expect("utf-8")]);
        assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    }
    let second = read(&dir.join("grown_second.rnn"));
    let first = read(&dir.join("grown_first.rnn"));
    let d1 = |t: &str| t.lines().find(|l| l.trim_start().starts_with("param d1 =")).map(str::to_string);
    assert_eq!(d1(&first), d1(&second), "lower orders stay fixed");
    assert!(second.contains("param d2 = "), "{second}");
    // The grown circuit runs on the robot.
    let run = rnnc(&[
        "run",
        dir.join("grown_second.rnn").to_str().expect("utf-8"),
        "--robot",
        "biped12",
        "--duration",
        "0.5",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn a_killed_search_resumes_to_the_result_of_an_uninterrupted_one() {
    let whole = setup("uninterrupted");
    let out = rnnc(&["np", whole.join("spec.toml").to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let dir = setup("killed");
    let spec = dir.join("spec.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(["np", spec.to_str().expect("utf-8")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start rnnc np");
    // Kill it once it has checkpointed a few rollouts (or whenever it is, if it is quick).
    let ckpt = dir.join("grown.checkpoint.json");
    let start = Instant::now();
    loop {
        let trials = std::fs::read_to_string(&ckpt)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["trials"].as_u64())
            .unwrap_or(0);
        if trials >= 4 || start.elapsed() > Duration::from_secs(120) || child.try_wait().ok().flatten().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let out = rnnc(&["np", spec.to_str().expect("utf-8"), "--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for file in ["grown_first.rnn", "grown_second.rnn", "grown.jsonl"] {
        assert_eq!(read(&dir.join(file)), read(&whole.join(file)), "{file} differs after the resume");
    }
}

#[test]
fn a_genetic_search_spends_exactly_its_budget_and_repeats() {
    let spec = SPEC.replace("seed = 3", "seed = 3\nmethod = \"ga\"\npopulation = 4");
    let mut logs = Vec::new();
    for name in ["ga", "ga_again"] {
        let dir = setup(name);
        std::fs::write(dir.join("spec.toml"), &spec).expect("spec");
        let out = rnnc(&["np", dir.join("spec.toml").to_str().expect("utf-8")]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let log = read(&dir.join("grown.jsonl"));
        // Budgets 7 and 6, not multiples of the population: a generation is cut short.
        assert_eq!(log.lines().filter(|l| l.contains("\"order\":\"first\"")).count(), 7, "{log}");
        assert_eq!(log.lines().filter(|l| l.contains("\"order\":\"second\"")).count(), 6, "{log}");
        let check = rnnc(&["check", dir.join("grown_second.rnn").to_str().expect("utf-8")]);
        assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
        logs.push(log);
    }
    assert_eq!(logs[0], logs[1], "the same seed, the same search");
}

fn spec_error(spec: &str) -> String {
    let dir = setup("bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, spec).expect("spec");
    let out = rnnc(&["np", path.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(1), "{spec}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_specs_get_diagnostics_that_point_into_the_spec() {
    let e = spec_error(&SPEC.replace("params = [\"d1\"]", "params = [\"d9\"]").replace("initial = { d1 = 0.02 }", ""));
    let line = 1 + SPEC.lines().position(|l| l.contains("params = [\"d1\"]")).expect("the shipped spec searches d1");
    assert!(e.contains("no param `d9`") && e.contains(&format!("bad.toml:{line}:")) && e.contains("d1, d2"), "{e}");
    let e = spec_error(&SPEC.replace("kind = \"stability\"", "kind = \"happiness\""));
    assert!(e.contains("unknown advice `happiness`") && e.contains("bad.toml:"), "{e}");
    let e = spec_error(&SPEC.replace("budget = 7", "budget = -3"));
    assert!(e.contains("budget must be at least 1") && e.contains("bad.toml:16:"), "{e}");
    let e = spec_error(&SPEC.replace("robot = \"biped12\"", "robot = \"r2d2\""));
    assert!(e.contains("no robot `r2d2`"), "{e}");
    let e = spec_error(&SPEC.replace("base = \"grow.rnn\"", "base = \"nope.rnn\""));
    assert!(e.contains("does not exist") && e.contains("bad.toml:3:"), "{e}");
    let e = spec_error(&SPEC.replace("name = \"pitch_cost\"", "name = \"pitch_costs\""));
    assert!(e.contains("no neuron `pitch_costs`"), "{e}");
    let e = spec_error(&SPEC.replace("duration = 1.0", "duration = \"long\""));
    assert!(e.contains("not valid") && e.contains("bad.toml:5:"), "{e}");
    let e = spec_error(&SPEC.replace("seed = 3", "seed = 3\ncolour = \"blue\""));
    assert!(e.contains("colour"), "{e}");
    let e = spec_error(&SPEC.replace("workers = 2", "workers = 100000"));
    assert!(e.contains("workers must be 0"), "{e}");
    let e = spec_error(&SPEC.replace("delta = 0.01", "delta = -0.01"));
    assert!(e.contains("delta of `d1` must be positive"), "{e}");
    let e = spec_error(&SPEC.replace("seed = 3", "seed = 3\nmethod = \"genetic\""));
    assert!(e.contains("unknown search method `genetic`") && e.contains("bad.toml:7:") && e.contains("`ga`"), "{e}");
    let e = spec_error(&SPEC.replace("seed = 3", "seed = 3\nmethod = \"ga\"\npopulation = 1"));
    assert!(e.contains("population must be 4 to 1000, not 1") && e.contains("bad.toml:8:"), "{e}");
    let e = spec_error(&SPEC.replace("budget = 7", "budget = 7\nrepeats = 0"));
    assert!(e.contains("repeats must be 1 to 100, not 0") && e.contains("bad.toml:17:"), "{e}");
    let e = spec_error(&SPEC.replace("budget = 7", "budget = 7\nnoise = -1"));
    assert!(e.contains("noise must be 0 or more, not -1") && e.contains("bad.toml:17:"), "{e}");
    let e = spec_error(&SPEC.replace("seed = 3", "seed = 3\nweights = \"nope.npz\""));
    let e = common::unwrapped(e.as_bytes());
    assert!(e.contains("cannot read the weights file") && e.contains("the weights file, named here"), "{e}");
}

#[test]
fn an_order_with_noise_and_repeats_averages_its_rollouts_and_repeats_itself() {
    // Order "first" with the sensors' documented noise, each trial the mean of 3 rollouts.
    let spec = SPEC.replace("budget = 7", "budget = 7\nnoise = 1\nrepeats = 3");
    let mut logs = Vec::new();
    for (name, spec) in
        [("noisy", spec.as_str()), ("noisy_again", spec.as_str()), ("noisy_once", &spec.replace("repeats = 3", ""))]
    {
        let dir = setup(name);
        std::fs::write(dir.join("spec.toml"), spec).expect("spec");
        let out = rnnc(&["np", dir.join("spec.toml").to_str().expect("utf-8")]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        logs.push(read(&dir.join("grown.jsonl")));
        let header = read(&dir.join("grown_first.rnn")).lines().next().unwrap_or_default().to_string();
        let used = if name == "noisy_once" { " rollouts, cost" } else { " trials of 3 rollouts, cost" };
        assert!(header.contains(used), "{header}");
    }
    assert_eq!(logs[0], logs[1], "the same seed, the same noisy search");
    let first =
        |log: &str| log.lines().filter(|l| l.contains("\"order\":\"first\"")).map(String::from).collect::<Vec<_>>();
    // Trial 0 is the same point either way; its mean over three noise seeds is not its first rollout.
    let (mean, once) = (first(&logs[0]), first(&logs[2]));
    assert!(mean.len() <= 7 && once.len() <= 7);
    let cost = |line: &str| -> f64 {
        let v: serde_json::Value = serde_json::from_str(line).expect("a JSON line");
        v["cost"].as_f64().expect("a cost")
    };
    assert!(cost(&mean[0]).is_finite() && cost(&once[0]).is_finite());
    assert_ne!(cost(&mean[0]), cost(&once[0]), "repeats changed nothing");
    // The noise-free order "second" is searched from what "first" decided, with one rollout a trial.
    assert!(logs[0].lines().any(|l| l.contains("\"order\":\"second\"")));
}

/// What [`hoap1_run`] measured: the metrics, and from the trajectory CSV the largest torso yaw
/// (degrees, either way) and how far the base rose above its start (m) at its highest.
struct Run {
    m: serde_json::Value,
    yaw_deg: f64,
    rise_m: f64,
}

/// A committed circuit run on HOAP-1 (flat unless `terrain`), with exact sensor readings.
fn hoap1_run(file: &str, seconds: &str, terrain: &str) -> Run {
    hoap1_run_noisy(file, seconds, terrain, None)
}

/// [`hoap1_run`], with the documented sensor noise drawn from `noise_seed` if one is given.
fn hoap1_run_noisy(file: &str, seconds: &str, terrain: &str, noise_seed: Option<&str>) -> Run {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("np");
    std::fs::create_dir_all(&dir).expect("scratch");
    let stem = format!("{file}.{}.{}", terrain.replace(':', "_"), noise_seed.unwrap_or("exact"));
    let (json, csv) = (dir.join(format!("{stem}.json")), dir.join(format!("{stem}.csv")));
    let path = format!("{}/circuits/hoap1/{file}", env!("CARGO_MANIFEST_DIR"));
    let mut args = vec![
        "run",
        &path,
        "--robot",
        "hoap1",
        "--terrain",
        terrain,
        "--duration",
        seconds,
        "--metrics",
        json.to_str().expect("utf-8"),
        "--out",
        csv.to_str().expect("utf-8"),
    ];
    if let Some(seed) = noise_seed {
        args.extend(["--noise", "1", "--seed", seed]);
    }
    let out = rnnc(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = read(&csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap_or_else(|| panic!("no {name} column"));
    let (yaw, z) = (col("torso_yaw"), col("base_z"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect()).collect();
    let yaw_deg = rows.iter().fold(0.0f64, |m, r| m.max(r[yaw].abs())).to_degrees();
    let z0 = rows.first().map_or(f64::NAN, |r| r[z]);
    let rise_m = rows.iter().fold(f64::NEG_INFINITY, |m, r| m.max(r[z])) - z0;
    Run { m: serde_json::from_str(&read(&json)).expect("metrics JSON"), yaw_deg, rise_m }
}

/// Order 6's stairs (walk.toml): 5 mm risers, 15 cm treads, five up from x = 0.25 m, a landing
/// of three treads, five down; the last riser is at 0.25 + 13 × 0.15 = 2.2 m.
const STAIRS: &str = "stairs:0.005:0.15";

#[test]
fn the_grown_hoap1_circuits_do_what_docs_np_md_reports() {
    // Order 2: the "baby walk": forward, then a fall.
    let m2 = hoap1_run("walk_order2.rnn", "60", "flat").m;
    assert_eq!(m2["fell"], true, "{m2}");
    assert!(m2["distance_m"].as_f64().unwrap_or(0.0) > 0.2, "{m2}");
    // Order 4: a minute without a fall, a steadier torso than order 2, real steps that carry it
    // over a metre (before the servos had armature its feet dragged: 0.21 m), and it keeps its
    // heading (the first order 4, searched without heading advice, turned through 180°).
    let r4 = hoap1_run("walk_order4.rnn", "60", "flat");
    let m4 = &r4.m;
    assert_eq!(m4["fell"], false, "{m4}");
    assert!(m4["steps"].as_u64().unwrap_or(0) >= 40 && m4["distance_m"].as_f64().unwrap_or(0.0) > 1.0, "{m4}");
    for key in ["torso_roll_rms_deg", "torso_pitch_rms_deg"] {
        assert!(m4[key].as_f64() < m2[key].as_f64(), "{key}: order 4 {} vs order 2 {}", m4[key], m2[key]);
    }
    assert!(r4.yaw_deg < 20.0, "order 4 turned by {}°", r4.yaw_deg);
    // Order 6 goes up the five steps (the base rises by about their 2.5 cm) and down again past
    // the last riser in two minutes without a fall; orders 2 and 4 fall on the same stairs, and
    // order 6 still walks the flat.
    let r6 = hoap1_run("walk_order6.rnn", "120", STAIRS);
    assert_eq!(r6.m["fell"], false, "{}", r6.m);
    assert!(r6.m["distance_m"].as_f64().unwrap_or(0.0) > 2.3, "{}", r6.m);
    assert!((0.02..0.04).contains(&r6.rise_m), "order 6 rose by {} m", r6.rise_m);
    for lower in ["walk_order2.rnn", "walk_order4.rnn"] {
        let r = hoap1_run(lower, "120", STAIRS);
        assert_eq!(r.m["fell"], true, "{lower}: {}", r.m);
        assert!(r.m["distance_m"].as_f64().unwrap_or(f64::NAN) < 1.0, "{lower}: {}", r.m);
    }
    let m6 = hoap1_run("walk_order6.rnn", "60", "flat").m;
    assert!(m6["fell"] == false && m6["distance_m"].as_f64().unwrap_or(0.0) > 1.0, "{m6}");
}

#[test]
fn the_robust_order_6_goes_up_and_down_with_sensor_noise() {
    // walk_order6_robust.rnn was refined on the mean of four noisy rollouts. With the documented
    // sensor noise and seeds the search never used, it gets up and down in every run (docs/np.md:
    // 8 of 8 seeds; the noise-free order 6, 3 of 8); three seeds here, run side by side.
    let metrics: Vec<serde_json::Value> = std::thread::scope(|s| {
        let runs: Vec<_> = ["2", "4", "6"]
            .into_iter()
            .map(|seed| s.spawn(move || hoap1_run_noisy("walk_order6_robust.rnn", "120", STAIRS, Some(seed)).m))
            .collect();
        runs.into_iter().map(|r| r.join().expect("a run")).collect()
    });
    for m in metrics {
        assert_eq!(m["fell"], false, "{m}");
        assert!(m["distance_m"].as_f64().unwrap_or(0.0) > 2.2, "{m}");
    }
}

#[test]
fn the_ga_comparison_spent_the_np_budget_and_its_circuit_does_what_docs_np_md_reports() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("circuits/hoap1");
    // The budgets of a spec's orders, up to (not including) the order named `until`.
    let budget = |spec: &str, until: &str| -> usize {
        let text = read(&dir.join(spec));
        let head = text.split(&format!("name = \"{until}\"")).next().unwrap_or_default().to_string();
        head.lines().filter_map(|l| l.strip_prefix("budget = ")?.trim().parse::<usize>().ok()).sum()
    };
    // The comparison is on NP's noise-free orders 2, 4 and 6; the noisy refinement comes after.
    let (np_budget, ga_budget) = (budget("walk.toml", "order6_robust"), budget("walk_ga.toml", "-"));
    assert_eq!(ga_budget, np_budget, "the GA gets the NP search's budget");
    assert_eq!(np_budget, 170);
    let trials = |log: &str| read(&dir.join(log)).lines().count();
    assert_eq!(trials("walk_ga.jsonl"), ga_budget, "the GA spends all of it");
    assert!(trials("walk.jsonl") <= budget("walk.toml", "-"));
    // Its best point walks a minute on the flat, but at under half the pace of NP's order 4
    // (the_grown_hoap1_circuits_do_what_docs_np_md_reports). On order 6's stairs it gets up the
    // flight without a fall, but where NP's order 6 is past the last riser in the two minutes, the
    // GA's is still short of it (x = 2.2 m).
    let m = hoap1_run("walk_ga_ga.rnn", "60", "flat").m;
    assert_eq!(m["fell"], false, "{m}");
    assert!(m["steps"].as_u64().unwrap_or(0) >= 20, "{m}");
    let d = m["distance_m"].as_f64().unwrap_or(f64::NAN);
    assert!((0.5..1.5).contains(&d), "the GA's circuit walked {d} m");
    let r = hoap1_run("walk_ga_ga.rnn", "120", STAIRS);
    assert_eq!(r.m["fell"], false, "{}", r.m);
    assert!(r.rise_m > 0.02, "the GA's circuit rose by {} m", r.rise_m);
    assert!(r.m["distance_m"].as_f64().is_some_and(|d| (1.0..2.2).contains(&d)), "{}", r.m);
}

#[test]
fn a_search_draws_each_orders_final_rollout_when_asked() {
    let dir = setup("pictures");
    let spec = SPEC
        .replace("out = \"grown\"", "out = \"grown\"\npictures = true\nprobes = [\"pitch*\"]")
        .replace("budget = 7", "budget = 2")
        .replace("budget = 6", "budget = 2");
    std::fs::write(dir.join("spec.toml"), &spec).expect("spec");
    let out = rnnc(&["np", dir.join("spec.toml").to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for order in ["first", "second"] {
        let svg = read(&dir.join(format!("grown_{order}.svg")));
        for text in
            [format!("order `{order}`"), "Gait diagram".into(), "Probed neurons (1 of 1)".into(), "pitch_cost".into()]
        {
            assert!(svg.contains(&text), "{order}: no {text:?} in the plot");
        }
        let html = read(&dir.join(format!("grown_{order}.html")));
        assert!(html.contains("\"probes\":[{\"name\":\"pitch_cost\""), "{order}: the replay charts the probe");
        // 1 s at 30 frames a second, both ends: the whole rollout the table measured.
        let times = html.split("\"t\":[").nth(1).and_then(|r| r.split(']').next()).expect("a t array");
        assert_eq!(times.split(',').count(), 31, "{order}");
    }
    let e = spec_error(&SPEC.replace("out = \"grown\"", "out = \"grown\"\nprobes = [\"pitch_cots\"]"));
    assert!(
        e.contains("probe `pitch_cots` matches no neuron")
            && e.contains("did you mean `pitch_cost`")
            && e.contains("bad.toml:9:"),
        "{e}"
    );
}
