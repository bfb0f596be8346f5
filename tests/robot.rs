//! Physics sanity of the simulated robots, and the example circuits on them.
//!
//! Each check is one a wrong model or a wrong sensor would fail: weight on the pads against m·g,
//! the CoP inside the support polygon, the gyro against the measured rate of the torso's pitch,
//! a drop that settles, limits that hold on a limp robot, bit-identical reruns.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rnnc::exec::EngineOptions;
use rnnc::ir::{Bound, Circuit};
use rnnc::robot::metrics::{convex_hull, support_margin};
use rnnc::robot::model::RobotModel;
use rnnc::robot::ports::Ports;
use rnnc::robot::rollout::Rollout;
use rnnc::robot::run::{LoopOptions, Outcome};
use rnnc::robot::sensors::contact;
use rnnc::robot::urdf;
use rnnc::robot::world::{PhysicsOptions, ServoModel, World};
use rnnc::solve::Method;
use rnnc::source::SourceMap;

const ROBOTS: [&str; 3] = ["hoap1", "bioloid", "biped12"];

fn model(name: &str) -> RobotModel {
    let (file, text) = urdf::builtin(name).expect("a built-in robot");
    let mut map = SourceMap::new();
    let id = map.add(file, text);
    urdf::parse(&map, id).unwrap_or_else(|d| panic!("{name} parses: {d:?}"))
}

fn physics(m: &RobotModel) -> PhysicsOptions {
    PhysicsOptions { solver_iterations: m.solver_iterations.unwrap_or(4), ..PhysicsOptions::default() }
}

fn compile(src: &str) -> (Circuit, Bound) {
    let mut map = SourceMap::new();
    let file = map.add("test.rnn", src);
    let circuit = rnnc::sema::compile(&mut map, file, None).unwrap_or_else(|d| panic!("compiles: {d:?}"));
    let bound = circuit.bind(&[]).expect("binds");
    (circuit, bound)
}

fn circuit_file(path: &str) -> String {
    std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).expect("the example circuit")
}

/// The loop as `rnnc run --robot` sets it by default (200 Hz control, 1 ms circuit steps, RK4,
/// exact sensors, every tick recorded), `duration` long.
fn loop_options(duration: f64) -> LoopOptions {
    LoopOptions {
        duration,
        control_dt: 0.005,
        circuit_dt: 1e-3,
        method: Method::Rk4,
        noise: 0.0,
        seed: 0,
        stop_after_fall: None,
        record: true,
        interpolate_goals: false,
    }
}

fn run(src: &str, robot: &str, duration: f64, noise: f64, seed: u64) -> Outcome {
    run_on(src, model(robot), duration, noise, seed)
}

fn run_on(src: &str, m: RobotModel, duration: f64, noise: f64, seed: u64) -> Outcome {
    let p = physics(&m);
    run_with(src, m, p, duration, noise, seed)
}

fn run_with(src: &str, m: RobotModel, p: PhysicsOptions, duration: f64, noise: f64, seed: u64) -> Outcome {
    let (circuit, bound) = compile(src);
    let robot = m.name.clone();
    let mut rollout = Rollout::new(&circuit, &bound, m, &EngineOptions::default())
        .unwrap_or_else(|d| panic!("binds to {robot}: {d:?}"));
    assert!(rollout.note().is_none(), "the JIT compiles it");
    let opts = LoopOptions { noise, seed, ..loop_options(duration) };
    rollout.run(&bound, p, &opts)
}

/// Steps a robot holding its initial posture; returns the mean total pad force over the last 0.2 s.
fn settle(world: &mut World, seconds: f64) -> f64 {
    let n = (seconds / world.options().dt).round() as usize;
    let tail = (0.2 / world.options().dt).round() as usize;
    let mut sum = 0.0;
    for k in 0..n {
        world.step().expect("no blow-up");
        if k + tail >= n {
            sum += world.pad_forces().iter().sum::<f64>();
        }
    }
    sum / tail as f64
}

#[test]
fn a_standing_robot_weighs_m_g_on_its_pads() {
    for name in ROBOTS {
        let m = model(name);
        let mg = m.mass() * 9.81;
        let mut w = World::new(m.clone(), physics(&m));
        let total = settle(&mut w, 1.0);
        assert!((total - mg).abs() < 0.02 * mg, "{name}: pads carry {total:.3} N, m·g = {mg:.3} N");
    }
}

#[test]
fn a_standing_robots_cop_lies_inside_its_support_polygon() {
    for name in ROBOTS {
        let m = model(name);
        let mut w = World::new(m.clone(), physics(&m));
        settle(&mut w, 1.0);
        let c = contact(&w);
        let cop = c.cop.expect("the robot stands on its pads");
        assert_eq!(c.touching, [true, true], "{name}: both feet are in contact");
        assert_eq!(c.support.len(), 8, "{name}: two soles, four corners each");
        let hull = convex_hull(&c.support);
        let margin = support_margin(cop, &hull);
        assert!(margin > 0.01, "{name}: CoP {cop:?} only {margin:.4} m inside the soles");
        // Both soles lie flat side by side: the support polygon is the rectangle around the pads'
        // outer edges, and the margin the CoP's distance to its nearest side (the pads' centres
        // would give 5 mm less).
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (p, pad) in m.pads.iter().enumerate() {
            let at = w.pad_position(p);
            for k in 0..2 {
                lo[k] = lo[k].min(at[k] - pad.size[k] / 2.0);
                hi[k] = hi[k].max(at[k] + pad.size[k] / 2.0);
            }
        }
        let nearest_side = (0..2).map(|k| (cop[k] - lo[k]).min(hi[k] - cop[k])).fold(f64::INFINITY, f64::min);
        assert!((margin - nearest_side).abs() < 5e-4, "{name}: margin {margin:.5} m, nearest side {nearest_side:.5} m");
        // The CoP of a still robot is under its centre of mass.
        let poses = (0..m.links.len()).map(|l| w.link_pose(l)).collect::<Vec<_>>();
        let (mut cx, mut cy) = (0.0, 0.0);
        for (l, link) in m.links.iter().enumerate() {
            let p = poses[l] * Point3::from(link.com);
            cx += link.mass * p.x;
            cy += link.mass * p.y;
        }
        let (cx, cy) = (cx / m.mass(), cy / m.mass());
        assert!(
            (cop[0] - cx).abs() < 0.005 && (cop[1] - cy).abs() < 0.005,
            "{name}: CoP {cop:?}, CoM ({cx:.4}, {cy:.4})"
        );
    }
}

#[test]
fn the_gyro_follows_the_torso_pitch_rate_and_the_accelerometer_reads_g() {
    // The ankles lean HOAP-1 forward by 0.08 rad through two 0.2 s lags; the chest gyro's y rate
    // must match the time derivative of the measured chest pitch, sign and size.
    let src = "circuit lean {
        input chest_pitch; input chest_gyro_y; input chest_acc_z;
        var r1(0.2) = 0; r1 := 1; var r(0.2) = 0; r := r1;
        output l_hip_pitch(0) = -0.25; output r_hip_pitch(0) = -0.25;
        output l_knee(0) = 0.5; output r_knee(0) = 0.5;
        output l_ankle_pitch(0) = -0.25; output r_ankle_pitch(0) = -0.25;
        l_ankle_pitch := -0.25 - 0.08 * r; r_ankle_pitch := -0.25 - 0.08 * r;
    }";
    let out = run(src, "hoap1", 2.0, 0.0, 0);
    assert!(out.error.is_none(), "{:?}", out.error);
    assert!(!out.metrics.fell && out.metrics.torso_tilt_max_deg < 10.0, "{:?}", out.metrics);
    let rec = &out.recording;
    let col = |name: &str| rec.sensors.iter().position(|s| s == name).expect(name);
    let (pitch, gyro, acc) = (col("chest_pitch"), col("chest_gyro_y"), col("chest_acc_z"));
    let f = &rec.frames;
    // Over 0.1 .. 1.0 s, where it moves: compare the rates.
    let (mut num, mut den, mut moved) = (0.0, 0.0, 0.0);
    for k in 21..200 {
        let rate = (f[k + 1].sensors[pitch] - f[k - 1].sensors[pitch]) / (f[k + 1].t - f[k - 1].t);
        num += rate * f[k].sensors[gyro];
        den += rate * rate;
        moved += rate.abs() * (f[k + 1].t - f[k].t);
    }
    let gain = num / den;
    assert!(moved > 0.03, "the torso pitched by only {moved} rad");
    assert!((gain - 1.0).abs() < 0.1, "gyro / d(pitch)/dt = {gain}");
    // Ankle angle down = toes up relative to the shank = shank, and torso, pitched forward.
    assert!(f[300].sensors[pitch] > f[0].sensors[pitch] + 0.03, "the torso leaned forward");
    // At rest at the end, the accelerometer reads +g along its (nearly vertical) z.
    let last = f.last().expect("frames");
    assert!((last.sensors[acc] - 9.81).abs() < 0.15, "acc_z = {}", last.sensors[acc]);
}

#[test]
fn a_robot_dropped_from_5_cm_settles_upright() {
    for name in ROBOTS {
        let m = model(name);
        let opts = PhysicsOptions { drop_height: 0.05, ..physics(&m) };
        let mut w = World::new(m.clone(), opts);
        let z0 = w.link_pose(m.root).translation.z;
        let total = settle(&mut w, 2.0);
        let root = w.link_pose(m.root);
        let (v, _) = w.link_velocity(m.root);
        let tilt = (root.rotation * Vector3::z()).z.acos().to_degrees();
        assert!(root.translation.z < z0 - 0.045, "{name} fell {} m", z0 - root.translation.z);
        assert!(v.norm() < 0.01, "{name} still moves at {v:?}");
        assert!(tilt < 5.0, "{name} tilted {tilt}°");
        let mg = m.mass() * 9.81;
        assert!((total - mg).abs() < 0.03 * mg, "{name}: {total} N after the drop");
    }
}

/// The worst excursion (rad) of any joint past its limits while `world` runs `steps` steps.
fn worst_limit_excursion(world: &mut World, m: &RobotModel, steps: usize) -> f64 {
    let mut worst = 0.0f64;
    for _ in 0..steps {
        world.step().expect("no blow-up");
        for (k, (_, j)) in m.motors().enumerate() {
            let a = world.motor_angle(k);
            worst = worst.max(j.lower - a).max(a - j.upper);
        }
    }
    worst
}

/// The worst limit excursion of limp arms while the legs sway the robot for 2 s.
fn limp_arms_excursion(name: &str, solver_iterations: usize) -> f64 {
    let mut m = model(name);
    for j in m
        .joints
        .iter_mut()
        .filter(|j| j.name.contains("shoulder") || j.name.contains("elbow") || j.name.contains("arm"))
    {
        j.servo.kp = 0.0;
        j.servo.kd = 0.01;
    }
    let mut w = World::new(m.clone(), PhysicsOptions { solver_iterations, ..physics(&m) });
    let mut worst = 0.0f64;
    for tick in 0..400 {
        let side = 0.06 * (tick as f64 * 0.005 * 2.0 * std::f64::consts::PI).sin();
        let mut goals = w.goals();
        for (k, (_, j)) in m.motors().enumerate() {
            if j.name.ends_with("hip_roll") {
                goals[k] = side;
            } else if j.name.ends_with("ankle_roll") {
                goals[k] = -side;
            }
        }
        w.set_goals(&goals);
        worst = worst.max(worst_limit_excursion(&mut w, &m, 5));
    }
    worst
}

#[test]
fn joint_limits_hold_on_limp_arms_of_a_swaying_robot() {
    // The legs stand under their servos; the arms have no servo torque at all, so gravity and the
    // sway lay them on their limits (HOAP-1's right arm rests on its shoulder-roll stop). rapier's
    // iterative solver lets a loaded limit give a little, less with more iterations: on HOAP-1
    // 1.3 mrad at 4, 0.5 at 8 and 0.3 at 16 (docs/robots.md §9).
    for (iterations, documented) in [(4, 0.0013), (8, 0.0005), (16, 0.0003)] {
        let worst = limp_arms_excursion("hoap1", iterations);
        assert!((worst - documented).abs() < 0.0001, "hoap1, {iterations} iterations: {worst} rad, not {documented}");
    }
    // The Bioloid runs at 8 or more (its file's <rnnc:physics>).
    for (iterations, bound) in [(8, 0.06), (16, 0.01)] {
        let worst = limp_arms_excursion("bioloid", iterations);
        assert!(worst < bound, "bioloid, {iterations} iterations: a joint went {worst} rad past its limit");
    }
}

#[test]
fn joint_limits_hold_when_a_limp_robot_collapses_given_enough_iterations() {
    // A robot with no servo torque anywhere, dropped: its whole weight lands on the joint limits.
    // rapier's iterative solver needs many iterations for that: at the default 4 a limit gives way
    // for a moment by 0.05 rad on HOAP-1, 0.27 on the Bioloid and 0.11 on biped12, at 64 by at
    // most 0.012 (docs/robots.md §9).
    for (name, at_4) in [("hoap1", 0.046), ("bioloid", 0.27), ("biped12", 0.113)] {
        let mut m = model(name);
        for j in &mut m.joints {
            j.servo.kp = 0.0;
            j.servo.kd = 0.02;
        }
        let worst = |iterations: usize| {
            let opts = PhysicsOptions { drop_height: 0.05, solver_iterations: iterations, ..physics(&m) };
            let mut w = World::new(m.clone(), opts);
            worst_limit_excursion(&mut w, &m, 1000)
        };
        let (few, many) = (worst(4), worst(64));
        assert!((few - at_4).abs() < 0.1 * at_4, "{name}, 4 iterations: a joint went {few} rad past its limit");
        assert!(many < 0.013, "{name}, 64 iterations: a joint went {many} rad past its limit");
    }
}

#[test]
fn goals_are_clamped_and_quantised_like_the_servos_registers() {
    let m = model("bioloid");
    let mut w = World::new(m.clone(), physics(&m));
    let n = w.n_motors();
    let mut goals = vec![0.1234; n];
    goals[0] = 100.0;
    w.set_goals(&goals);
    let g = w.goals();
    let (_, j0) = m.motors().next().expect("a motor");
    let q = j0.servo.quantum;
    // Clamped to the limit, then to a whole count that does not pass it.
    assert!((g[0] - (j0.upper / q).floor() * q).abs() < 1e-12, "{} vs limit {}", g[0], j0.upper);
    assert!(q > 0.005 && q < 0.0052, "AX-12 count {q}");
    for v in &g[1..] {
        assert!(((v / q) - (v / q).round()).abs() < 1e-9, "{v} is a whole number of counts");
        assert!((v - 0.1234).abs() <= q / 2.0 + 1e-12);
    }
}

#[test]
fn runs_with_the_same_seed_are_bit_identical() {
    let src = circuit_file("circuits/hoap1/sway.rnn");
    let a = run(&src, "hoap1", 2.0, 1.0, 7);
    let b = run(&src, "hoap1", 2.0, 1.0, 7);
    let c = run(&src, "hoap1", 2.0, 1.0, 8);
    assert_eq!(a.recording, b.recording);
    assert_eq!(a.metrics, b.metrics);
    assert_ne!(a.recording.frames, c.recording.frames, "another seed, other noise");
}

#[test]
fn every_robot_stands_20_s_under_its_stand_circuit() {
    for name in ROBOTS {
        let src = circuit_file(&format!("circuits/{name}/stand.rnn"));
        let out = run(&src, name, 20.0, 0.0, 0);
        assert!(out.error.is_none(), "{name}: {:?}", out.error);
        let m = &out.metrics;
        assert!(!m.fell, "{name} fell at {:?}", m.time_to_fall_s);
        assert!(m.torso_tilt_max_deg < 5.0, "{name}: tilt {}", m.torso_tilt_max_deg);
        assert!(m.distance_m.abs() < 0.02 && m.lateral_drift_m.abs() < 0.02, "{name} wandered: {m:?}");
        assert_eq!(m.steps, 0, "{name} stepped while standing");
    }
}

#[test]
fn hoap1_sways_its_weight_from_foot_to_foot() {
    let out = run(&circuit_file("circuits/hoap1/sway.rnn"), "hoap1", 20.0, 0.0, 0);
    assert!(out.error.is_none(), "{:?}", out.error);
    assert!(!out.metrics.fell, "{:?}", out.metrics);
    let rec = &out.recording;
    let col = |name: &str| rec.sensors.iter().position(|s| s == name).expect(name);
    let (l, r) = (col("l_force"), col("r_force"));
    // After the ramp: the world CoP swings past ±2 cm (the feet are at ±3.9 cm), and the load
    // goes from one foot to the other and back, once per 1.25 s period.
    let mut crossings = 0;
    let mut side = 0i32;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for f in rec.frames.iter().filter(|f| f.t > 3.0) {
        let Some([_, y]) = f.cop else { continue };
        lo = lo.min(y);
        hi = hi.max(y);
        let s = if y > 0.02 {
            1
        } else if y < -0.02 {
            -1
        } else {
            0
        };
        if s != 0 && s != side {
            if side != 0 {
                crossings += 1;
            }
            side = s;
        }
        assert!(f.sensors[l] + f.sensors[r] > 30.0, "the feet carry the robot at t = {}", f.t);
    }
    assert!(lo < -0.025 && hi > 0.025, "CoP y range {lo} .. {hi}");
    // 17 s at 0.8 Hz: about 27 crossings of the midline region.
    assert!((24..=30).contains(&crossings), "{crossings} crossings");
    assert!(out.metrics.torso_roll_rms_deg < 2.0 && out.metrics.torso_tilt_max_deg < 5.0, "{:?}", out.metrics);
}

#[test]
fn hoap1_stands_on_one_foot_and_the_other_leaves_the_ground() {
    // The lifted foot carries nothing and the torso stays within 5° of upright.
    let out = run(&circuit_file("circuits/hoap1/one_foot.rnn"), "hoap1", 6.0, 0.0, 0);
    assert!(out.error.is_none() && !out.metrics.fell, "{:?} {:?}", out.error, out.metrics);
    let rec = &out.recording;
    let col = |name: &str| rec.sensors.iter().position(|s| s == name).expect(name);
    let (l, r) = (col("l_force"), col("r_force"));
    let late: Vec<_> = rec.frames.iter().filter(|f| f.t > 4.5).collect();
    assert!(!late.is_empty());
    for f in &late {
        assert!(f.sensors[l] < 0.5 && f.sensors[r] > 55.0, "t = {}: {} N and {} N", f.t, f.sensors[l], f.sensors[r]);
        assert!(f.torso_rpy[0].abs() < 5f64.to_radians(), "t = {}: roll {}", f.t, f.torso_rpy[0]);
    }
    // In single support the support polygon is the stance sole alone: every late CoP lies inside
    // the right sole (its pads' outline, placed by the recorded foot pose), and the run's
    // smallest margin is no larger than the closest of them comes to that sole's edge.
    let m = model("hoap1");
    let foot = m.link("r_foot").expect("r_foot");
    let pads: Vec<_> = m.pads.iter().filter(|p| p.link == foot).collect();
    let lo = |k: usize| pads.iter().map(|p| p.xyz[k] - p.size[k] / 2.0).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| pads.iter().map(|p| p.xyz[k] + p.size[k] / 2.0).fold(f64::NEG_INFINITY, f64::max);
    let mut closest = f64::INFINITY;
    for f in &late {
        let [x, y, z, qw, qx, qy, qz] = f.links[foot];
        let pose = Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::new_normalize(Quaternion::new(qw, qx, qy, qz)),
        );
        let cop = f.cop.expect("the stance foot is loaded");
        let sole_z = (pose * Point3::from(pads[0].xyz)).z;
        let at = pose.inverse_transform_point(&Point3::new(cop[0], cop[1], sole_z));
        let inside = (0..2).map(|k| (at[k] - lo(k)).min(hi(k) - at[k])).fold(f64::INFINITY, f64::min);
        assert!(inside > 0.004, "t = {}: the CoP is {inside} m inside the right sole", f.t);
        closest = closest.min(inside);
    }
    let margin = out.metrics.cop_margin_min_m.expect("a margin");
    assert!(margin > 0.004 && margin <= closest + 1e-3, "margin {margin} m, late CoP at least {closest} m inside");
    // The stance hip holds 0.046 rad past its goal: 2.7 N·m at kp 60, what the statics need.
    let joint = |name: &str| rec.joints.iter().position(|j| j == name).expect(name);
    let hip = joint("r_hip_roll");
    let past = |f: &&rnnc::robot::record::Frame| f.angles[hip] - f.targets[hip];
    for f in &late {
        assert!((past(f) - 0.046).abs() < 0.002, "t = {}: the stance hip is {} rad past its goal", f.t, past(f));
    }
    // Without the servos' armature the solver cannot hold the stance hip (docs/robots.md §9): it
    // gives way by 0.18 rad, the torso rolls 11° onto the lifted side and that foot keeps 9 N.
    let mut soft = model("hoap1");
    for j in &mut soft.joints {
        j.servo.armature = 0.0;
    }
    let out = run_on(&circuit_file("circuits/hoap1/one_foot.rnn"), soft, 6.0, 0.0, 0);
    for f in out.recording.frames.iter().filter(|f| f.t > 4.5) {
        assert!((past(&f) - 0.18).abs() < 0.01, "t = {}: the soft hip is {} rad past its goal", f.t, past(&f));
        let roll = f.torso_rpy[0].to_degrees();
        assert!((roll + 11.5).abs() < 0.5, "t = {}: the torso rolled {roll}°", f.t);
        assert!((8.0..10.0).contains(&f.sensors[l]), "t = {}: the lifted foot carries {} N", f.t, f.sensors[l]);
    }
}

/// The standard deviation of the torso's pitch over a run (degrees): how much it rocks, apart
/// from the steady lean that the pitch RMS also counts.
fn pitch_sd_deg(out: &Outcome) -> f64 {
    let p: Vec<f64> = out.recording.frames.iter().map(|f| f.torso_rpy[1].to_degrees()).collect();
    let mean = p.iter().sum::<f64>() / p.len() as f64;
    (p.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / p.len() as f64).sqrt()
}

#[test]
fn hoap1_with_pd_servos_at_one_iteration_stands_as_steadily_and_holds_one_foot() {
    // PD servos are as stiff as kp at any iteration count, so HOAP-1 can run at one (2.6× faster closed loop
    // than at its default 4; docs/robots.md §9). Measured: stand.rnn's torso pitch RMS 0.259°
    // (0.250° with motors at 4 iterations: the lean is 0.009° deeper) and its rocking, the
    // pitch's standard deviation, 0.032° (0.035°); one_foot.rnn's stance hip 0.044 rad past its
    // goal (0.046 with motors at 4, which are 17 % softer than kp).
    let m = model("hoap1");
    let pd = PhysicsOptions { solver_iterations: 1, servo: ServoModel::Pd, ..physics(&m) };
    let stand = circuit_file("circuits/hoap1/stand.rnn");
    let out = run_with(&stand, m.clone(), pd, 20.0, 0.0, 0);
    assert!(out.error.is_none() && !out.metrics.fell, "{:?} {:?}", out.error, out.metrics);
    let pitch = out.metrics.torso_pitch_rms_deg;
    assert!((pitch - 0.259).abs() < 0.003, "pitch RMS {pitch}°");
    assert!(out.metrics.torso_tilt_max_deg < 0.41, "tilt {}°", out.metrics.torso_tilt_max_deg);
    let motor = run(&stand, "hoap1", 20.0, 0.0, 0);
    let (sd_pd, sd_motor) = (pitch_sd_deg(&out), pitch_sd_deg(&motor));
    assert!((sd_motor - 0.035).abs() < 0.002 && sd_pd < sd_motor - 0.002, "rocking {sd_pd}° vs {sd_motor}°");
    let out = run_with(&circuit_file("circuits/hoap1/one_foot.rnn"), m, pd, 6.0, 0.0, 0);
    assert!(out.error.is_none() && !out.metrics.fell, "{:?} {:?}", out.error, out.metrics);
    let rec = &out.recording;
    let l = rec.sensors.iter().position(|s| s == "l_force").expect("l_force");
    let hip = rec.joints.iter().position(|j| j == "r_hip_roll").expect("r_hip_roll");
    for f in rec.frames.iter().filter(|f| f.t > 4.5) {
        assert!(f.sensors[l] < 0.5, "t = {}: the lifted foot carries {} N", f.t, f.sensors[l]);
        let past = f.angles[hip] - f.targets[hip];
        assert!((past - 0.044).abs() < 0.002, "t = {}: the stance hip is {past} rad past its goal", f.t);
    }
}

#[test]
fn a_circuit_naming_ports_the_robot_lacks_is_rejected_with_the_valid_names() {
    let (circuit, bound) = compile("circuit c { input chest_pich; output l_knees(0) = 0; output l_knee(0) = 0; }");
    let Err(diags) = Rollout::new(&circuit, &bound, model("hoap1"), &EngineOptions::default()) else {
        panic!("bound a bad circuit")
    };
    assert_eq!(diags.len(), 2, "{diags:?}");
    assert!(diags[0].message.contains("no sensor `chest_pich`"), "{}", diags[0].message);
    let help = diags[0].help.as_deref().unwrap_or("");
    assert!(help.contains("did you mean `chest_pitch`") && help.contains("l_pad_fl"), "{help}");
    assert!(diags[1].message.contains("no joint `l_knees`"), "{}", diags[1].message);
    let help = diags[1].help.as_deref().unwrap_or("");
    assert!(help.contains("did you mean `l_knee`") && help.contains("r_elbow"), "{help}");
    // Every port of the robot is a name the binding accepts.
    let ports = Ports::of(&model("hoap1"));
    assert_eq!(ports.motors.len(), 20);
    assert!(ports.sensors.iter().any(|p| p.name == "cop_y"));
}

#[test]
fn a_physics_blow_up_ends_the_run_and_keeps_the_record() {
    let m = model("biped12");
    let mut w = World::new(m.clone(), physics(&m));
    for _ in 0..10 {
        w.step().expect("fine so far");
    }
    w.set_link_angvel(m.root, Vector3::new(1e4, 0.0, 0.0));
    let e = w.step().expect_err("a runaway spin is a blow-up");
    assert!(e.to_string().contains("spins at"), "{e}");
}

#[test]
fn a_diverging_circuit_stops_the_run_with_what_was_recorded() {
    let src = "circuit boom { var x(0.01) = 1; x := 3 * x; output l_knee(0) = 0.5; l_knee := 0.5 + 0 * x; }";
    let out = run(src, "biped12", 5.0, 0.0, 0);
    let e = out.error.as_ref().expect("it diverges");
    assert!(e.to_string().contains("`x`"), "{e}");
    let frames = out.recording.frames.len();
    assert!(frames > 10 && frames < 1000, "{frames} frames kept");
}

#[test]
fn hoap1_steps_forward_with_the_hand_tuned_cpg() {
    let out = run(&circuit_file("circuits/hoap1/steps.rnn"), "hoap1", 10.0, 0.0, 0);
    assert!(out.error.is_none(), "{:?}", out.error);
    let m = &out.metrics;
    assert!(!m.fell, "{m:?}");
    assert!(m.steps >= 4, "{} touch-downs", m.steps);
    assert!(m.distance_m > 0.04, "{} m forward", m.distance_m);
    assert!(m.lateral_drift_m.abs() < 0.1, "{} m sideways", m.lateral_drift_m);
    // The CoP stays inside the stance sole: measured by four corner pads it cannot come closer to
    // the edge than half a pad (5 mm), and the 5th percentile sits further in. (Measured against
    // the loaded pads' own hull, as once, the margin was 0 in every single support.)
    let (min, p5) = (m.cop_margin_min_m.expect("a margin"), m.cop_margin_p5_m.expect("a percentile"));
    assert!(min > 0.004 && min < 0.031, "CoP margin min {min} m");
    assert!(p5 >= min && p5 < 0.031, "CoP margin 5th percentile {p5} m, min {min} m");
}

/// A controller beside the circuit sees every tick's readings, can move a joint and can end the run.
#[test]
fn a_tick_hook_moves_a_joint_and_can_end_the_run() {
    use rnnc::robot::run::{TickHook, TickView};
    struct Bend {
        knee: usize,
        ticks: usize,
        saw_readings: bool,
    }
    impl TickHook for Bend {
        fn tick(&mut self, view: &TickView<'_>, goals: &mut [f64]) -> bool {
            self.ticks += 1;
            self.saw_readings |= view.readings.iter().any(|r| *r != 0.0);
            goals[self.knee] = 0.5;
            view.t < 0.5
        }
    }
    let m = model("hoap1");
    let ports = Ports::of(&m);
    let knee = ports.motors.iter().position(|p| p.name.contains("knee")).expect("hoap1 has a knee");
    let (circuit, bound) = compile(&circuit_file("circuits/hoap1/stand.rnn"));
    let p = physics(&m);
    let mut rollout = Rollout::new(&circuit, &bound, m, &EngineOptions::default()).expect("binds");
    let opts = loop_options(2.0);
    let mut hook = Bend { knee, ticks: 0, saw_readings: false };
    let out = rollout.run_with(&bound, p, &opts, Some(&mut hook));
    let last = out.recording.frames.last().expect("frames");
    assert!((last.t - 0.5).abs() < 1e-9, "the hook ended the run at t = {}", last.t);
    assert_eq!(hook.ticks, 101);
    assert!(hook.saw_readings);
    assert_eq!(last.targets[knee], 0.5);
    assert!(last.angles[knee] > 0.2, "the knee bent toward the hook's goal: {}", last.angles[knee]);
}

#[test]
fn interpolated_goals_move_linearly_over_the_tick_and_arrive_at_its_end() {
    // biped12's right knee gets a step of 0.4 rad at the tick of t = 0.5 s; ticks are 0.5 s
    // (500 physics steps) apart. Held, the servo sees the whole step at once; interpolated, it
    // follows a ramp that reaches the new goal at t = 1 s, so the recorded goal lags by a tick.
    let m = model("biped12");
    let knee = Ports::of(&m).motors.iter().position(|p| p.name == "r_knee").expect("biped12 has r_knee");
    let joint = m.joints.iter().position(|j| j.name == "r_knee").expect("a joint");
    let k0 = m.initial.get(joint).copied().unwrap_or(0.0);
    let src = format!(
        "circuit knee {{ var clock(1) = 0; clock := clock + 1; output r_knee(0); r_knee := {k0:?} + 0.4 * step(clock - 0.25); }}"
    );
    let (circuit, bound) = compile(&src);
    let run = |interpolate_goals: bool| {
        let mut rollout = Rollout::new(&circuit, &bound, m.clone(), &EngineOptions::default()).expect("binds");
        let opts = LoopOptions { control_dt: 0.5, interpolate_goals, ..loop_options(1.5) };
        let out = rollout.run(&bound, physics(&m), &opts);
        assert!(out.error.is_none(), "{:?}", out.error);
        out
    };
    let (held, ramped) = (run(false), run(true));
    let (hf, rf) = (&held.recording.frames, &ramped.recording.frames);
    assert_eq!((hf.len(), rf.len()), (4, 4));
    // Held: the goal is the tick's own. Interpolated: the goal the servo has reached, the last tick's.
    assert_eq!((hf[1].targets[knee], hf[2].targets[knee]), (k0 + 0.4, k0 + 0.4));
    assert_eq!((rf[1].targets[knee], rf[2].targets[knee]), (k0, k0 + 0.4));
    for f in [hf, rf] {
        assert!((f[3].angles[knee] - k0 - 0.4).abs() < 0.05, "the knee gets there: {}", f[3].angles[knee]);
    }
    // At t = 1 s the held servo has had half a second to get there; the ramping one has just
    // been given its last goal, and lags it by its tracking error (0.906 and 0.878 rad when
    // measured).
    assert!(rf[2].angles[knee] < hf[2].angles[knee] - 0.01, "{} against {}", rf[2].angles[knee], hf[2].angles[knee]);
}
