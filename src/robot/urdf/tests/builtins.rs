//! The shipped robots: their figures as documented, their conventions, and an initial posture
//! that stands on flat soles without self-contact.

use super::super::inertia::{inertia_matrix, physical_inertia};
use super::super::weld::{Frame, frame_of};
use super::{BUILTIN, builtin, builtin_model, close};
use crate::robot::model::{Geometry, JointKind, Pad, RobotModel, Shape};
use nalgebra::{Matrix3, Point3, Rotation3, Unit, Vector3};

#[test]
fn builtins_parse() {
    for name in BUILTIN {
        let m = builtin_model(name);
        assert_eq!(m.name, name);
        assert!(builtin(name).is_some_and(|(file, _)| file == format!("robots/{name}.urdf")));
    }
    assert!(builtin("asimo").is_none());
}

fn leg_names(side: &str) -> Vec<String> {
    ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"]
        .iter()
        .map(|j| format!("{side}_{j}"))
        .collect()
}

fn motor_names(m: &RobotModel) -> Vec<String> {
    m.motors().map(|(_, j)| j.name.clone()).collect()
}

#[test]
fn hoap1_figures() {
    let m = builtin_model("hoap1");
    assert!(close(m.mass(), 6.0, 1e-9), "mass {}", m.mass());
    assert_eq!(m.motors().count(), 20);
    assert_eq!(m.joints.len(), 20);
    let mut want = leg_names("l");
    want.extend(leg_names("r"));
    for side in ["l", "r"] {
        want.extend(["shoulder_pitch", "shoulder_roll", "arm_yaw", "elbow"].iter().map(|j| format!("{side}_{j}")));
    }
    assert_eq!(motor_names(&m), want);
    assert_eq!(m.links.get(m.root).map(|l| l.name.as_str()), Some("torso"));
    assert_eq!(m.imus.len(), 1);
    assert_eq!(m.imus.first().map(|i| (i.name.as_str(), i.link)), Some(("chest", m.root)));
    assert_eq!(m.pads.len(), 8);
    assert_eq!(m.feet(), vec!["l".to_string(), "r".to_string()]);
    for j in &m.joints {
        assert_eq!((j.effort, j.velocity), (9.0, 5.0), "{}", j.name);
        assert_eq!((j.servo.kp, j.servo.kd, j.servo.quantum, j.servo.deadband), (60.0, 0.6, 0.0, 0.0));
    }
    let origin = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.origin.xyz).expect(n);
    assert!(close(origin("l_knee")[2], -0.1, 1e-12) && close(origin("l_ankle_pitch")[2], -0.1, 1e-12));
    assert!(close(origin("l_hip_yaw")[1] - origin("r_hip_yaw")[1], 0.078, 1e-12));
    // 48 cm from the soles to the top of the head, standing straight.
    let sole = m.pads.iter().map(|p| p.xyz[2]).fold(f64::INFINITY, f64::min)
        + origin("l_knee")[2] * 2.0
        + origin("l_hip_yaw")[2];
    let top = m.links.get(m.root).map_or(0.0, |l| top_of(&l.collisions));
    assert!(close(top - sole, 0.48, 1e-9), "height {}", top - sole);
    // The sole plate is 0.094 x 0.062.
    let (dx, dy) = pad_extent(&m, "l");
    assert!(close(dx, 0.094, 1e-9) && close(dy, 0.062, 1e-9), "sole {dx} x {dy}");
}

fn top_of(shapes: &[Shape]) -> f64 {
    shapes
        .iter()
        .map(|s| match s.geometry {
            Geometry::Box { size } => s.origin.xyz[2] + size[2] / 2.0,
            Geometry::Sphere { radius } => s.origin.xyz[2] + radius,
            Geometry::Cylinder { length, .. } => s.origin.xyz[2] + length / 2.0,
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The outer size of one foot's pad layout (x and y).
fn pad_extent(m: &RobotModel, foot: &str) -> (f64, f64) {
    let pads: Vec<&Pad> = m.pads.iter().filter(|p| p.foot == foot).collect();
    let lo = |k: usize| pads.iter().map(|p| p.xyz[k] - p.size[k] / 2.0).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| pads.iter().map(|p| p.xyz[k] + p.size[k] / 2.0).fold(f64::NEG_INFINITY, f64::max);
    (hi(0) - lo(0), hi(1) - lo(1))
}

#[test]
fn bioloid_figures() {
    let m = builtin_model("bioloid");
    assert_eq!(m.motors().count(), 18);
    let mut want = leg_names("l");
    want.extend(leg_names("r"));
    for side in ["l", "r"] {
        want.extend(["shoulder_pitch", "shoulder_roll", "elbow"].iter().map(|j| format!("{side}_{j}")));
    }
    assert_eq!(motor_names(&m), want);
    assert!(close(m.mass(), 1.7, 1e-9), "mass {}", m.mass());
    let count = (300.0_f64).to_radians() / 1023.0;
    for j in &m.joints {
        assert_eq!((j.effort, j.velocity), (1.5, 6.2), "{}", j.name);
        assert!(close(j.servo.quantum, count, 1e-15) && close(j.servo.deadband, count, 1e-15));
        // The torque saturates at about 0.1 rad of error.
        assert!(close(j.effort / j.servo.kp, 0.1, 1e-12));
        assert!(j.servo.kd > 0.0 && j.servo.kd < 0.05 * j.servo.kp);
        // Inside the AX-12's 300° of travel.
        assert!(j.lower >= -150f64.to_radians() && j.upper <= 150f64.to_radians(), "{}", j.name);
    }
    assert_eq!(m.links.get(m.root).map(|l| l.name.as_str()), Some("torso"));
    assert_eq!(m.imus.first().map(|i| i.name.as_str()), Some("torso"));
    assert_eq!(m.pads.len(), 8);
    let (dx, dy) = pad_extent(&m, "r");
    assert!(close(dx, 0.101, 1e-9) && close(dy, 0.061, 1e-9), "sole {dx} x {dy}");
}

#[test]
fn biped12_figures() {
    let m = builtin_model("biped12");
    assert_eq!(m.motors().count(), 12);
    let mut want = leg_names("l");
    want.extend(leg_names("r"));
    assert_eq!(motor_names(&m), want);
    assert!(close(m.mass(), 1.744, 1e-3), "mass {}", m.mass());
    // The torso box is welded onto the waist: no fixed joint and no `body` link remain.
    assert!(m.joints.iter().all(|j| j.kind == JointKind::Revolute));
    assert_eq!(m.links.len(), 13);
    assert!(m.link("body").is_none());
    let root = m.links.get(m.root).expect("root");
    assert_eq!(root.name, "waist");
    assert!(close(root.mass, 0.916, 1e-12));
    assert!(close(root.com[2], 0.8 * 0.092 / 0.916, 1e-12));
    assert_eq!(
        m.imus.first().map(|i| (i.name.as_str(), i.link, i.origin.xyz)),
        Some(("torso", m.root, [0.0, 0.0, 0.092]))
    );
    let origin = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.origin.xyz).expect(n);
    let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    for side in ["l", "r"] {
        assert!(close(len(origin(&format!("{side}_knee"))), 0.110, 1e-12), "thigh");
        assert!(close(len(origin(&format!("{side}_ankle_pitch"))), 0.110, 1e-12), "shank");
    }
    assert!(close(origin("l_hip_yaw")[1] - origin("r_hip_yaw")[1], 0.0705, 1e-12));
    for j in &m.joints {
        assert_eq!((j.effort, j.velocity), (2.0, 10.0), "{}", j.name);
    }
}

#[test]
fn axes_follow_the_convention() {
    for name in BUILTIN {
        let m = builtin_model(name);
        for j in &m.joints {
            let want = if j.name.ends_with("yaw") {
                [0.0, 0.0, 1.0]
            } else if j.name.ends_with("roll") {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0] // pitch, knee, elbow
            };
            assert_eq!(j.axis, want, "{name}: {}", j.name);
            assert_eq!(j.origin.rpy, [0.0; 3], "{name}: {}", j.name);
        }
        // Left leg, right leg, then the arms.
        let names = motor_names(&m);
        assert!(
            names.iter().take(6).all(|n| n.starts_with("l_"))
                && names.iter().skip(6).take(6).all(|n| n.starts_with("r_"))
        );
    }
}

#[test]
fn every_link_is_a_plausible_body() {
    for name in BUILTIN {
        let m = builtin_model(name);
        for l in &m.links {
            assert!(l.mass > 0.0, "{name}: {}", l.name);
            let [ixx, iyy, izz, ..] = l.inertia;
            assert!(ixx > 0.0 && iyy > 0.0 && izz > 0.0, "{name}: {}", l.name);
            assert!(physical_inertia(&inertia_matrix(&l.inertia)), "{name}: {}", l.name);
            assert!(!l.visuals.is_empty(), "{name}: {} is not drawn", l.name);
            // A centre of mass within 0.15 m of the link frame.
            assert!(l.com.iter().all(|c| c.abs() < 0.15), "{name}: {}", l.name);
        }
    }
}

#[test]
fn pads_sit_two_millimetres_below_their_sole() {
    for name in BUILTIN {
        let m = builtin_model(name);
        let names: Vec<&str> = m.pads.iter().map(|p| p.name.as_str()).collect();
        let want: Vec<String> =
            ["l", "r"].iter().flat_map(|s| ["fl", "fr", "rl", "rr"].map(|c| format!("{s}_pad_{c}"))).collect();
        assert_eq!(names, want, "{name}");
        for p in &m.pads {
            let link = m.links.get(p.link).expect("pad link");
            assert_eq!(link.name, format!("{}_foot", p.foot), "{name}: {}", p.name);
            assert_eq!(p.size, [0.01, 0.01, 0.004]);
            // The sole is the lowest collision box of the foot.
            let sole = link
                .collisions
                .iter()
                .filter_map(|s| match s.geometry {
                    Geometry::Box { size } => Some((s.origin.xyz, size)),
                    _ => None,
                })
                .min_by(|a, b| (a.0[2] - a.1[2] / 2.0).total_cmp(&(b.0[2] - b.1[2] / 2.0)))
                .expect("a sole box");
            let bottom = sole.0[2] - sole.1[2] / 2.0;
            assert!(close(p.xyz[2], bottom - 0.002, 1e-12), "{name}: {} at {} vs sole {bottom}", p.name, p.xyz[2]);
            // Inside the sole's outline, at its corners.
            for k in 0..2 {
                let (c, half) = (sole.0[k], sole.1[k] / 2.0);
                assert!(p.xyz[k] - p.size[k] / 2.0 >= c - half - 1e-12, "{name}: {}", p.name);
                assert!(p.xyz[k] + p.size[k] / 2.0 <= c + half + 1e-12, "{name}: {}", p.name);
                assert!(
                    close((p.xyz[k] - c).abs(), half - p.size[k] / 2.0, 1e-12),
                    "{name}: {} not at a corner",
                    p.name
                );
            }
            let fl = p.name.ends_with("fl") || p.name.ends_with("fr");
            let left = p.name.ends_with("fl") || p.name.ends_with("rl");
            assert_eq!(p.xyz[0] > sole.0[0], fl, "{name}: {}", p.name);
            assert_eq!(p.xyz[1] > sole.0[1], left, "{name}: {}", p.name);
        }
    }
}

/// Every link's frame in the root frame, at the given joint angles.
fn forward(m: &RobotModel, angles: &[f64]) -> Vec<Frame> {
    let mut frames: Vec<Option<Frame>> = vec![None; m.links.len()];
    frames[m.root] = Some(Frame::identity());
    for _ in 0..m.links.len() {
        for (j, a) in m.joints.iter().zip(angles) {
            if let (Some(p), None) = (frames[j.parent], frames[j.child]) {
                let turn = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::from(j.axis)), *a);
                frames[j.child] = Some(p * frame_of(&j.origin) * turn);
            }
        }
    }
    frames.into_iter().map(|f| f.expect("every link reached")).collect()
}

#[test]
fn initial_posture_stands_on_flat_soles() {
    for name in BUILTIN {
        let m = builtin_model(name);
        assert_eq!(m.initial.len(), m.joints.len());
        let at = |n: &str| m.joint(n).and_then(|i| m.initial.get(i).copied()).expect(n);
        for side in ["l", "r"] {
            let a = -at(&format!("{side}_hip_pitch"));
            assert!((0.2..=0.3).contains(&a), "{name}: crouch {a}");
            assert!(close(at(&format!("{side}_knee")), 2.0 * a, 1e-12));
            assert!(close(at(&format!("{side}_ankle_pitch")), -a, 1e-12));
        }
        for (j, a) in m.joints.iter().zip(&m.initial) {
            assert!(j.lower <= *a && *a <= j.upper, "{name}: {}", j.name);
        }
        let frames = forward(&m, &m.initial);
        // Both feet level and all eight pads at one height.
        for p in &m.pads {
            let tilt = (frames[p.link].rotation.matrix() - Matrix3::identity()).abs().max();
            assert!(tilt < 1e-12, "{name}: {} is tilted", p.name);
        }
        let pads: Vec<Point3<f64>> = m.pads.iter().map(|p| frames[p.link] * Point3::from(p.xyz)).collect();
        let ground = pads.first().expect("pads")[2];
        assert!(pads.iter().all(|p| close(p[2], ground, 1e-12)), "{name}: pads not level");
        // The centre of mass is above the support rectangle, with a margin.
        let mass = m.mass();
        let com = m
            .links
            .iter()
            .zip(&frames)
            .fold(Vector3::zeros(), |acc, (l, f)| acc + (f * Point3::from(l.com)).coords * (l.mass / mass));
        let (lo_x, hi_x) = pads.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        let (lo_y, hi_y) = pads.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
        assert!(com[0] > lo_x + 0.01 && com[0] < hi_x - 0.01, "{name}: com x {} outside [{lo_x}, {hi_x}]", com[0]);
        assert!(com[1].abs() < 1e-9 && lo_y < -0.02 && hi_y > 0.02, "{name}: com y {}", com[1]);
        println!(
            "{name}: root frame {:.4} m above the ground; com {:.4} above the ground, x {:.4}",
            -ground,
            com[2] - ground,
            com[0]
        );
    }
}

#[test]
fn only_neighbours_touch_in_the_initial_posture() {
    // Collision boxes of links that no joint connects stay apart (checked with their world
    // bounding boxes, which over-approximate), so a simulation that ignores contacts between
    // a joint's two links sees no self-contact at rest.
    for name in BUILTIN {
        let m = builtin_model(name);
        let frames = forward(&m, &m.initial);
        let boxes: Vec<(usize, Vector3<f64>, Vector3<f64>)> = m
            .links
            .iter()
            .enumerate()
            .flat_map(|(l, link)| {
                let f = frames[l];
                link.collisions.iter().filter_map(move |s| {
                    let Geometry::Box { size } = s.geometry else { return None };
                    let g = f * frame_of(&s.origin);
                    let half = g.rotation.matrix().abs() * Vector3::from(size) / 2.0;
                    Some((l, g.translation.vector - half, g.translation.vector + half))
                })
            })
            .collect();
        let joined = |a: usize, b: usize| {
            m.joints.iter().any(|j| (j.parent, j.child) == (a, b) || (j.parent, j.child) == (b, a))
        };
        for (i, (la, lo_a, hi_a)) in boxes.iter().enumerate() {
            for (lb, lo_b, hi_b) in boxes.iter().skip(i + 1) {
                if la == lb || joined(*la, *lb) {
                    continue;
                }
                let overlap = (0..3).all(|k| lo_a[k] < hi_b[k] - 1e-9 && lo_b[k] < hi_a[k] - 1e-9);
                assert!(!overlap, "{name}: {} and {} overlap", m.links[*la].name, m.links[*lb].name);
            }
        }
    }
}

/// The height from the soles to the top of the highest shape, standing straight (all angles 0).
fn standing_height(m: &RobotModel) -> f64 {
    let frames = forward(m, &vec![0.0; m.joints.len()]);
    let top = m.links.iter().zip(&frames).map(|(l, f)| f.translation.z + top_of(&l.collisions));
    let soles = m.pads.iter().map(|p| (frames[p.link] * Point3::from(p.xyz)).z);
    top.fold(f64::NEG_INFINITY, f64::max) - soles.fold(f64::INFINITY, f64::min)
}

/// The length of a joint's offset from its parent: a thigh or a shank for the knee and ankle.
fn offset(m: &RobotModel, joint: &str) -> f64 {
    m.joint(joint).and_then(|i| m.joints.get(i)).map(|j| Vector3::from(j.origin.xyz).norm()).expect(joint)
}

#[test]
fn the_table_of_docs_robots_md_section_1() {
    // Heights, segment lengths, hip spacing, soles, servos and solver iterations as the table
    // gives them (to its printed precision); mass, joints, IMUs and pads are checked above.
    let figures = [
        // robot, height, thigh, shank, hips apart, sole x, sole y, kp, kd, iterations
        ("hoap1", 0.48, 0.100, 0.100, 0.078, 0.094, 0.062, 60.0, 0.6, None),
        ("bioloid", 0.35, 0.076, 0.072, 0.077, 0.101, 0.061, 15.0, 0.24, Some(8)),
        ("biped12", 0.47, 0.110, 0.110, 0.0705, 0.10, 0.05, 20.0, 0.5, None),
    ];
    for (name, height, thigh, shank, hips, sole_x, sole_y, kp, kd, iterations) in figures {
        let m = builtin_model(name);
        let h = standing_height(&m);
        assert!(close(h, height, 0.005), "{name}: height {h}");
        assert!(close(offset(&m, "l_knee"), thigh, 0.0005), "{name}: thigh {}", offset(&m, "l_knee"));
        assert!(close(offset(&m, "l_ankle_pitch"), shank, 0.0005), "{name}: shank {}", offset(&m, "l_ankle_pitch"));
        let y = |j: &str| m.joint(j).and_then(|i| m.joints.get(i)).map(|j| j.origin.xyz[1]).expect(j);
        assert!(close(y("l_hip_yaw") - y("r_hip_yaw"), hips, 1e-9), "{name}: hips");
        let (dx, dy) = pad_extent(&m, "l");
        assert!(close(dx, sole_x, 1e-9) && close(dy, sole_y, 1e-9), "{name}: sole {dx} x {dy}");
        assert!(m.joints.iter().all(|j| j.servo.kp == kp && close(j.servo.kd, kd, 1e-12)), "{name}: servo");
        assert_eq!(m.solver_iterations, iterations, "{name}");
    }
    // §9: HOAP-1's light hip-yaw links between a heavy torso and the hip-roll block.
    let m = builtin_model("hoap1");
    let link = |n: &str| m.link(n).and_then(|i| m.links.get(i)).expect(n);
    let yaw = link("l_hip_yaw_link");
    assert!(close(yaw.mass, 0.033, 0.0005), "hip-yaw link {} kg", yaw.mass);
    assert!(yaw.inertia[..3].iter().all(|&i| close(i, 5e-6, 1e-6)), "hip-yaw inertia {:?}", yaw.inertia);
    assert!(close(link("torso").mass, 2.5, 0.05) && close(link("l_hip_roll_link").mass, 0.37, 0.005));
    // §9: the Bioloid's brackets (10–30 g) against its 0.53 kg torso.
    let m = builtin_model("bioloid");
    let light: Vec<f64> = m.links.iter().map(|l| l.mass).filter(|&w| w <= 0.03 + 1e-12).collect();
    assert!(light.len() >= 4 && light.iter().all(|&w| w >= 0.01 - 1e-12), "brackets {light:?}");
    assert!(m.link("torso").and_then(|i| m.links.get(i)).is_some_and(|t| close(t.mass, 0.53, 0.005)));
    // §9: biped12's 30 g hip links.
    let m = builtin_model("biped12");
    assert!(m.link("l_hip_yaw_link").and_then(|i| m.links.get(i)).is_some_and(|l| close(l.mass, 0.03, 1e-9)));
}
