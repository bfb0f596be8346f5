//! The figures of docs/robots.md, measured by the commands the page gives beside them. Each test
//! checks that the page still shows its command and its figures, runs the command (adding
//! `--metrics` and `--out`), and asserts the figures within tolerances a wrong model or a wrong
//! metric would not meet.

mod common;

use common::rnnc;
use std::sync::atomic::{AtomicUsize, Ordering};

const PAGE: &str = include_str!("../docs/robots.md");

/// What a documented command wrote.
struct Run {
    metrics: serde_json::Value,
    header: Vec<String>,
    /// The trajectory; an empty field (no CoP before the feet touch down) is NaN.
    rows: Vec<Vec<f64>>,
}

impl Run {
    fn num(&self, key: &str) -> f64 {
        self.metrics[key].as_f64().unwrap_or_else(|| panic!("no number `{key}` in {}", self.metrics))
    }

    fn column(&self, name: &str) -> Vec<f64> {
        let k = self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column `{name}`"));
        self.rows.iter().map(|r| r[k]).collect()
    }

    /// A column from time `t0` on.
    fn column_from(&self, name: &str, t0: f64) -> Vec<f64> {
        let t = self.column("t");
        self.column(name).into_iter().zip(t).filter(|(_, t)| *t >= t0).map(|(v, _)| v).collect()
    }
}

/// Runs `command`, as docs/robots.md writes it (`rnnc run ...`), and reads its metrics and trajectory.
fn documented(command: &str) -> Run {
    assert!(PAGE.contains(&format!("`{command}`")), "docs/robots.md no longer gives `{command}`");
    static RUNS: AtomicUsize = AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("rnnc_robot_docs_{}_{n}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (json, csv) = (dir.join("m.json"), dir.join("t.csv"));
    let mut args: Vec<&str> = command.strip_prefix("rnnc ").expect("an rnnc command").split_whitespace().collect();
    args.extend(["--metrics", json.to_str().expect("utf-8"), "--out", csv.to_str().expect("utf-8")]);
    let out = rnnc(&args);
    assert!(out.status.success(), "{command}: {}", String::from_utf8_lossy(&out.stderr));
    let read = |p: &std::path::Path| std::fs::read_to_string(p).expect("written by the run");
    let text = read(&csv);
    let mut lines = text.lines();
    let header = lines.next().expect("a header").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|f| f.parse().unwrap_or(f64::NAN)).collect()).collect();
    let run = Run { metrics: serde_json::from_str(&read(&json)).expect("JSON"), header, rows };
    let _ = std::fs::remove_dir_all(&dir);
    run
}

/// Asserts that the run did not fall.
fn upright(r: &Run) {
    assert_eq!(r.metrics["fell"], false, "{}", r.metrics);
}

/// Asserts that the page states `text` and that the measured `value` is within `tol` of `documented`.
fn figure(text: &str, value: f64, documented: f64, tol: f64) {
    assert!(PAGE.contains(text), "docs/robots.md no longer says \"{text}\"");
    assert!((value - documented).abs() <= tol, "\"{text}\": measured {value}, documented {documented} ± {tol}");
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn hoap1_stands() {
    let r = documented("rnnc run circuits/hoap1/stand.rnn --robot hoap1 --duration 20");
    upright(&r);
    figure("tilt ≤ 0.39°", r.num("torso_tilt_max_deg"), 0.39, 0.01);
    figure("CoP ≥ 2.9 cm inside the soles (5th percentile 3.9 cm)", r.num("cop_margin_min_m"), 0.029, 0.0005);
    figure("(5th percentile 3.9 cm)", r.num("cop_margin_p5_m"), 0.039, 0.0005);
}

#[test]
fn bioloid_stands() {
    let r = documented("rnnc run circuits/bioloid/stand.rnn --robot bioloid --duration 20");
    upright(&r);
    figure("tilt ≤ 1.85°", r.num("torso_tilt_max_deg"), 1.85, 0.01);
    figure("CoP 4.3 cm inside the soles at the 5th percentile", r.num("cop_margin_p5_m"), 0.043, 0.0005);
    figure("0.50 cm at the worst step", r.num("cop_margin_min_m"), 0.0050, 0.0001);
}

#[test]
fn biped12_stands() {
    let r = documented("rnnc run circuits/biped12/stand.rnn --robot biped12 --duration 20");
    upright(&r);
    figure("tilt ≤ 2.12°", r.num("torso_tilt_max_deg"), 2.12, 0.01);
    figure("CoP ≥ 1.7 cm inside the soles (5th percentile 4.5 cm)", r.num("cop_margin_min_m"), 0.017, 0.0005);
    figure("(5th percentile 4.5 cm)", r.num("cop_margin_p5_m"), 0.045, 0.0005);
}

#[test]
fn hoap1_sways_between_its_feet() {
    let r = documented("rnnc run circuits/hoap1/sway.rnn --robot hoap1 --duration 20");
    upright(&r);
    let cop_y = r.column("cop_world_y");
    figure("the CoP swings between −2.8 and +3.0 cm", min(&cop_y), -0.028, 0.0005);
    figure("the CoP swings between −2.8 and +3.0 cm", max(&cop_y), 0.030, 0.0005);
    // After the landing: the feet are placed 0.5 mm above the ground.
    let (l, r_) = (r.column_from("l_force", 1.0), r.column_from("r_force", 1.0));
    let least = min(&l).min(min(&r_));
    figure("each foot unloading to 19.6 N", least, 19.6, 0.1);
    let weight: Vec<f64> = l.iter().zip(&r_).map(|(a, b)| a + b).collect();
    figure("of the 58.8 N", weight.iter().sum::<f64>() / weight.len() as f64, 58.8, 0.1);
    figure("upright (tilt ≤ 0.39°)", r.num("torso_tilt_max_deg"), 0.39, 0.01);
}

#[test]
fn hoap1_steps_forward() {
    let r = documented("rnnc run circuits/hoap1/steps.rnn --robot hoap1 --duration 10");
    upright(&r);
    figure("10 touch-downs", r.num("steps"), 10.0, 0.0);
    figure("0.195 m forward in 10 s", r.num("distance_m"), 0.195, 0.001);
}

#[test]
fn hoap1_walks_a_minute_within_5_degrees_of_its_heading_riding_its_sole_edges() {
    let r = documented("rnnc run circuits/hoap1/walk_order4.rnn --robot hoap1 --duration 60");
    upright(&r);
    let yaw = r.column("torso_yaw");
    let turned = max(&yaw).max(-min(&yaw)).to_degrees();
    figure("stays within 5° of its heading for a minute", turned, 5.0, 0.5);
    figure("2.39 m in the minute", r.num("distance_m"), 2.39, 0.005);
    // Single support on one edge of the sole: the CoP sits half a pad from the edge.
    figure("a walk's margin is 0.50 cm", r.num("cop_margin_min_m"), 0.0050, 0.0001);
    figure("at the 5th percentile too", r.num("cop_margin_p5_m"), 0.0050, 0.0001);
}

#[test]
fn the_bioloid_needs_its_8_solver_iterations() {
    let r = documented("rnnc run circuits/bioloid/stand.rnn --robot bioloid --duration 20 --solver-iterations 4");
    assert_eq!(r.metrics["fell"], true, "{}", r.metrics);
    figure("falls at 2.9 s", r.num("time_to_fall_s"), 2.9, 0.05);
}

#[test]
fn hoap1_stands_on_one_foot() {
    let r = documented("rnnc run circuits/hoap1/one_foot.rnn --robot hoap1 --duration 6");
    upright(&r);
    // Once the left leg has folded (from 3 s, through a 0.3 s lag).
    figure("the left foot carries 0 N", max(&r.column_from("l_force", 4.5)), 0.0, 0.0);
}

#[test]
fn the_bioloids_ankle_reflex_falls_and_its_probes_show_why() {
    let r = documented(
        "rnnc run circuits/bioloid/reflex.rnn --robot bioloid --duration 6 --probe reflex.fix --probe reflex.cop",
    );
    assert_eq!(r.metrics["fell"], true, "{}", r.metrics);
    let fall = r.num("time_to_fall_s");
    figure("falls backwards at 4.1 s", fall, 4.1, 0.05);
    let (fix, cop) = (r.column("probe:reflex.fix"), r.column("probe:reflex.cop"));
    // `fix` is dead: -k * cop at every tick, k = 15.
    assert!(fix.iter().zip(&cop).all(|(f, c)| (f + 15.0 * c).abs() <= 1e-12 * f.abs().max(1e-300)));
    let t = r.column("t");
    let before: Vec<f64> = fix.iter().zip(&t).filter(|(_, t)| **t <= fall).map(|(f, _)| *f).collect();
    figure("`reflex.fix` reaching −1.27 rad", min(&before), -1.27, 0.01);
    let r = documented("rnnc run circuits/bioloid/reflex.rnn --robot bioloid --duration 6 --set reflex_k=4");
    upright(&r);
}
