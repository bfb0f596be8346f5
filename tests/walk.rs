//! Seed 001's walk generator (docs/walk.md): the IK against its forward kinematics on
//! biped12's own legs, the Walk1–3 grid and its split, `rnnc walk --data` written twice with the
//! same bytes, the bad options as diagnostics, and a short walk of the simulated biped12.

mod common;

use common::{rnnc, unwrapped};
use rnnc::robot::model::RobotModel;
use rnnc::robot::urdf;
use rnnc::source::SourceMap;
use rnnc::walk::dataset::{self, ROWS, SEQUENCES, Split, TEST, TRAIN};
use rnnc::walk::drive::{self, Walker};
use rnnc::walk::gait::{self, JOINTS};
use rnnc::walk::ik::{FootPoint, Leg};
use rnnc::walk::params::{Params, WALKS};

fn biped12() -> RobotModel {
    let (file, text) = urdf::builtin("biped12").expect("biped12 is built in");
    let mut map = SourceMap::new();
    let id = map.add(file, text);
    urdf::parse(&map, id).expect("biped12 parses")
}

#[test]
fn the_legs_are_read_from_biped12() {
    let m = biped12();
    for side in ["l", "r"] {
        let leg = Leg::of(&m, side).expect("biped12's leg");
        assert_eq!((leg.thigh, leg.shank), (0.11, 0.11));
    }
    let load = |name: &str| {
        let (file, text) = urdf::builtin(name).expect("built in");
        let mut map = SourceMap::new();
        let id = map.add(file, text);
        urdf::parse(&map, id).expect("parses")
    };
    // HOAP-1's legs are the same chain, 0.1 m a segment; the Bioloid's hip roll sits 5 cm below
    // its yaw and its knee is offset forward: the reader names what differs.
    let hoap = Leg::of(&load("hoap1"), "r").expect("HOAP-1's leg");
    assert_eq!((hoap.thigh, hoap.shank), (0.1, 0.1));
    let problems = Leg::of(&load("bioloid"), "r").unwrap_err();
    assert!(problems.iter().any(|p| p.contains("r_hip_roll") && p.contains("offset")), "{problems:?}");
    assert!(problems.iter().any(|p| p.contains("r_knee") && p.contains("not straight below")), "{problems:?}");
}

#[test]
fn ik_then_fk_returns_the_foot_point_to_1e_9_mm_with_the_sole_level() {
    let m = biped12();
    let leg = Leg::of(&m, "r").unwrap();
    // A grid over the workspace the gait uses, and beyond.
    let mut worst: f64 = 0.0;
    for xi in -10..=10 {
        for yi in -6..=6 {
            for zi in 0..=12 {
                let p = FootPoint { x: xi as f64 * 9.0, y: yi as f64 * 7.0, z: zi as f64 * 10.0 };
                let Ok(q) = leg.ik(p) else { continue };
                let f = leg.fk(&q);
                worst = worst.max((f.x - p.x).abs()).max((f.y - p.y).abs()).max((f.z - p.z).abs());
                let (roll, pitch) = Leg::sole_tilt(&q);
                assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12, "sole tilted at {p:?}");
                assert_eq!(q.hip_yaw, 0.0);
            }
        }
    }
    assert!(worst < 1e-9, "IK/FK round trip off by {worst:e} mm");
    // Every foot point of every sequence of the grid, too.
    for w in WALKS {
        for p in w.grid().iter().step_by(7) {
            for n in 0..ROWS {
                let (r, l) = gait::feet(p, n, gait::Amp::FULL);
                for (side, f) in [(0, r), (1, l)] {
                    let row = gait::angles(&leg, &leg, (r, l)).unwrap();
                    let back = leg.fk(&gait::leg_of(&row, side));
                    assert!((back.x - f.x).abs() < 1e-9 && (back.y - f.y).abs() < 1e-9 && (back.z - f.z).abs() < 1e-9);
                }
            }
        }
    }
}

#[test]
fn the_grid_is_864_sequences_of_64_by_12_with_zero_hip_yaw() {
    let leg = Leg::of(&biped12(), "r").unwrap();
    let seqs = dataset::build(&leg, 0).unwrap();
    assert_eq!(seqs.len(), SEQUENCES);
    assert_eq!(SEQUENCES, 864);
    let per_walk: Vec<usize> =
        ["walk1", "walk2", "walk3"].iter().map(|w| seqs.iter().filter(|q| q.walk == *w).count()).collect();
    assert_eq!(per_walk, [108, 108, 648]);
    let yaw: Vec<usize> = JOINTS.iter().enumerate().filter(|(_, j)| j.ends_with("hip_yaw")).map(|(k, _)| k).collect();
    assert_eq!(yaw, [0, 6]);
    for q in &seqs {
        assert_eq!(q.rows.len(), 64);
        for row in &q.rows {
            assert_eq!(row.len(), 12);
            assert!(row.iter().all(|v| v.is_finite()));
            assert_eq!((row[0], row[6]), (0.0, 0.0), "hip yaw columns are 0");
            // Every other column moves.
        }
        for k in (0..12).filter(|k| !yaw.contains(k)) {
            let (lo, hi) = q.rows.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r[k]), b.max(r[k])));
            assert!(hi - lo > 1e-3, "{} column {k} is constant", q.file_name());
        }
        // Two gait cycles of the steady walk: the second repeats the first.
        assert_eq!(q.rows[..32], q.rows[32..]);
    }
    // Different parameters give different sequences (Walk2's sets recur in Walk3, with
    // sway_foot 0 and damping 0).
    assert_ne!(seqs[0].rows, seqs[1].rows);
}

#[test]
fn the_split_is_734_train_and_130_test_seeded() {
    let a = dataset::split(0);
    assert_eq!(a.iter().filter(|s| **s == Split::Train).count(), TRAIN);
    assert_eq!(a.iter().filter(|s| **s == Split::Test).count(), TEST);
    assert_eq!((TRAIN, TEST), (734, 130));
    assert_eq!(a, dataset::split(0));
    assert_ne!(a, dataset::split(7));
}

fn read_tree(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for part in ["train", "test"] {
        let mut names: Vec<_> = std::fs::read_dir(dir.join(part)).unwrap().map(|e| e.unwrap().path()).collect();
        names.sort();
        for p in names {
            out.push((format!("{part}/{}", p.file_name().unwrap().to_string_lossy()), std::fs::read(&p).unwrap()));
        }
    }
    out.push(("index.csv".into(), std::fs::read(dir.join("index.csv")).unwrap()));
    out
}

#[test]
fn walk_data_writes_the_grid_and_the_same_seed_gives_the_same_bytes() {
    let base = std::env::temp_dir().join(format!("rnnc-walk-data-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let (a, b) = (base.join("a"), base.join("b"));
    for d in [&a, &b] {
        let out = rnnc(&["walk", "--data", d.to_str().unwrap(), "--seed", "3"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stdout).contains("734 in train/, 130 in test/"));
    }
    let (ta, tb) = (read_tree(&a), read_tree(&b));
    assert_eq!(ta.len(), 864 + 1);
    assert_eq!(ta.iter().filter(|(n, _)| n.starts_with("train/")).count(), 734);
    assert!(ta == tb, "same seed, same bytes");
    // One file: the header and 64 rows of t and 12 numbers that read back.
    let (name, bytes) = &ta[0];
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), format!("t,{}", JOINTS.join(",")), "{name}");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 64);
    assert!(rows[63].starts_with("63,"));
    // The index agrees with the folders.
    let index = String::from_utf8_lossy(&ta.last().unwrap().1).into_owned();
    assert_eq!(index.lines().count(), 865);
    for line in index.lines().skip(1) {
        let file = line.split(',').nth(3).unwrap();
        assert!(a.join(file).exists(), "{file}");
    }
    // Another seed moves files between the parts and leaves no stale copy behind.
    let out = rnnc(&["walk", "--data", a.to_str().unwrap(), "--seed", "4"]);
    assert!(out.status.success());
    let tc = read_tree(&a);
    assert_eq!(tc.len(), 865);
    assert_ne!(ta, tc);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn bad_options_are_diagnostics() {
    let cases: [(&[&str], &str); 5] = [
        (&["walk", "--robot", "biped12", "--set", "stried=90"], "did you mean `stride`?"),
        (&["walk", "--robot", "biped12", "--set", "sway_shift=2.5"], "whole number"),
        (&["walk", "--robot", "biped12", "--set", "sway_shift=9"], "must not exceed body_move_point"),
        (&["walk", "--robot", "biped12", "--set", "stride=400"], "outside the leg's reach"),
        (&["walk", "--robot", "bioloid"], "the walk generator cannot drive bioloid"),
    ];
    for (args, needle) in cases {
        let out = rnnc(args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let e = unwrapped(&out.stderr);
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    let file = std::env::temp_dir().join(format!("rnnc-walk-file-{}", std::process::id()));
    std::fs::write(&file, "x").unwrap();
    let out = rnnc(&["walk", "--data", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(unwrapped(&out.stderr).contains("is a file, not a folder"));
    let _ = std::fs::remove_file(&file);
    // Neither --robot nor --data, or both: clap's usage errors.
    assert_eq!(rnnc(&["walk"]).status.code(), Some(2));
    assert_eq!(rnnc(&["walk", "--robot", "biped12", "--data", "x"]).status.code(), Some(2));
}

#[test]
fn biped12_walks_forward_under_the_generator_without_falling() {
    // A few seconds of the default walk through the same loop as `rnnc walk --robot biped12
    // --armature 0.001`: without armature the stance hip gives way (docs/walk.md §6).
    let mut model = biped12();
    for j in &mut model.joints {
        j.servo.armature = 0.001;
    }
    let walker = Walker::new(&model, Params::ROBOT).expect("biped12 walks");
    let mut map = SourceMap::new();
    let circuit = drive::circuit(&mut map).expect("the empty circuit");
    let settings = rnnc::robot::settings::LoopSettings { duration: 8.0, ..Default::default() };
    let (opts, dt) = settings.check().unwrap();
    let physics = rnnc::robot::world::PhysicsOptions { dt, ..Default::default() };
    let out = drive::run(&circuit, model, &walker, physics, &opts).expect("runs");
    assert!(out.error.is_none(), "{:?}", out.error);
    let m = &out.metrics;
    assert!(!m.fell, "fell at {:?}", m.time_to_fall_s);
    // 8 s is the settle (1 s), a cycle of sway (1.92 s) and most of the ramp of the steps:
    // 0.29 m forward and 4 touch-downs when measured (docs/walk.md §6).
    assert!(m.distance_m > 0.15, "only {} m forward in 8 s", m.distance_m);
    assert!(m.steps >= 3, "{} steps", m.steps);
}

#[test]
fn walk_goals_are_the_servo_goals_the_walker_gives_its_robot() {
    // `rnnc walk --goals` against the goals the walk's own hook set on a simulated biped12, at
    // every gait sample of the settle and the ramp-up.
    let path = std::env::temp_dir().join(format!("rnnc-walk-goals-{}.csv", std::process::id()));
    let out = rnnc(&["walk", "--goals", path.to_str().unwrap(), "--duration", "3", "--set", "stride=80"]);
    assert!(out.status.success(), "{}", unwrapped(&out.stderr));
    let text = std::fs::read_to_string(&path).expect("the goals file");
    let _ = std::fs::remove_file(&path);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    assert_eq!(header.len(), 13);
    assert_eq!(header[0], "t");
    assert_eq!(header[1], "walker[0]");
    assert_eq!(header[12], "walker[11]");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect()).collect();
    assert_eq!(rows.len(), 51, "3 s of 0.06 s samples, both ends included");

    let model = biped12();
    let mut p = Params::ROBOT;
    p.set("stride", 80.0).expect("a Table I value");
    let walker = Walker::new(&model, p).expect("biped12 walks");
    let motors: Vec<String> = model.motors().map(|(_, j)| j.name.clone()).collect();
    let mut map = SourceMap::new();
    let circuit = drive::circuit(&mut map).expect("the empty circuit");
    let settings = rnnc::robot::settings::LoopSettings { duration: 3.0, ..Default::default() };
    let (opts, dt) = settings.check().unwrap();
    let physics = rnnc::robot::world::PhysicsOptions { dt, ..Default::default() };
    let run = drive::run(&circuit, model, &walker, physics, &opts).expect("runs");
    let frames = &run.recording.frames;
    let mut moved = 0.0f64;
    for (k, row) in rows.iter().enumerate() {
        // Control ticks are 5 ms apart: sample k is tick 12 k.
        let f = &frames[12 * k];
        assert!((f.t - row[0]).abs() < 1e-9, "sample {k} at {} s, tick at {} s", row[0], f.t);
        for (j, name) in JOINTS.iter().enumerate() {
            let m = motors.iter().position(|n| n == name).expect("a motor");
            assert!(
                (f.targets[m] - row[j + 1]).abs() < 1e-12,
                "{name} at {} s: {} against {}",
                f.t,
                f.targets[m],
                row[j + 1]
            );
            moved = moved.max((row[j + 1] - rows[0][j + 1]).abs());
        }
    }
    assert!(moved > 0.1, "the goals move: {moved}");
    // Without --robot, --goals is the only thing asked; with --data it is a usage error.
    assert_eq!(rnnc(&["walk", "--goals", "x.csv", "--data", "y"]).status.code(), Some(2));
}
