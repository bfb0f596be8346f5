//! Welding fixed joints (mass, centre of mass, inertia, shapes, pads and IMUs moved into the
//! body's frame) and the servo defaults.

use super::super::code;
use super::super::parse;
use super::{INERTIAL, base, close, errors, load, the, with};
use crate::robot::model::Servo;
use nalgebra::{Rotation3, Unit, Vector3};

const WELDED: &str = r#"<robot name="w" xmlns:rnnc="https://rnnc.dev/urdf">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.02" izz="0.03"/></inertial></link>
  <link name="plate">
<inertial><origin xyz="0 0 0.1"/><mass value="3"/><inertia ixx="0.004" iyy="0.004" izz="0.004"/></inertial>
<collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
  </link>
  <link name="marker"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="base"/><child link="plate"/><origin xyz="0.2 0 0" rpy="WELD_RPY"/></joint>
  <joint name="mark" type="fixed"><parent link="plate"/><child link="marker"/><origin xyz="0 0 0.3"/></joint>
  <joint name="j" type="revolute"><parent link="marker"/><child link="arm"/><origin xyz="0 0 0.5"/>
<axis xyz="0 2 0"/><limit lower="-1" upper="1" effort="2" velocity="3"/></joint>
  <rnnc:pad name="p" foot="f" link="plate" xyz="0.01 0.02 -0.03" size="0.01 0.02 0.004"/>
  <rnnc:imu name="i" link="marker"><origin xyz="0 0 0.05"/></rnnc:imu>
</robot>"#;

#[test]
fn fixed_joints_merge_mass_com_and_inertia() {
    let text = WELDED.replace("WELD_RPY", "0 0 0");
    let (map, file) = load(&text);
    let m = parse(&map, file).expect("parses");
    // base + plate (+ the massless marker) are one body; arm is the other.
    assert_eq!(m.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "arm"]);
    assert!(close(m.mass(), 5.0, 1e-12));
    let b = m.links.first().expect("base");
    assert!(close(b.mass, 4.0, 1e-12));
    // Hand-computed: com = (1·(0,0,0) + 3·(0.2,0,0.1)) / 4.
    assert!(close(b.com[0], 0.15, 1e-12) && close(b.com[1], 0.0, 1e-12) && close(b.com[2], 0.075, 1e-12));
    // Parallel axes: base d = (-0.15, 0, -0.075), plate d = (0.05, 0, 0.025).
    let want = [0.0215, 0.0615, 0.064, 0.0, -0.015, 0.0];
    for (got, want) in b.inertia.iter().zip(want) {
        assert!(close(*got, want, 1e-12), "inertia {:?}", b.inertia);
    }
    let j = m.joints.first().expect("joint");
    assert_eq!((j.parent, j.child, j.name.as_str()), (0, 1, "j"));
    assert!(close(j.origin.xyz[0], 0.2, 1e-12) && close(j.origin.xyz[2], 0.8, 1e-12));
    assert_eq!(j.axis, [0.0, 1.0, 0.0]);
    let p = m.pads.first().expect("pad");
    assert_eq!(p.link, 0);
    assert!(close(p.xyz[0], 0.21, 1e-12) && close(p.xyz[1], 0.02, 1e-12) && close(p.xyz[2], -0.03, 1e-12));
    let i = m.imus.first().expect("imu");
    assert_eq!(i.link, 0);
    assert!(close(i.origin.xyz[0], 0.2, 1e-12) && close(i.origin.xyz[2], 0.35, 1e-12));
    let s = b.collisions.first().expect("shape");
    assert!(close(s.origin.xyz[0], 0.2, 1e-12) && close(s.origin.xyz[2], 0.1, 1e-12));
    assert_eq!(b.visuals, b.collisions);
}

#[test]
fn rotated_welds_turn_shapes_and_pads() {
    let quarter = std::f64::consts::FRAC_PI_2;
    let text = WELDED.replace("WELD_RPY", &format!("0 0 {quarter}"));
    let (map, file) = load(&text);
    let m = parse(&map, file).expect("parses");
    let b = m.links.first().expect("base");
    // The plate's centre of mass (0, 0, 0.1) is on the turning axis: unchanged, so the
    // combined one is too; its x and y moments swap (equal here).
    assert!(close(b.com[0], 0.15, 1e-12) && close(b.com[2], 0.075, 1e-12));
    // The pad's x (0.01) becomes y, its y (0.02) becomes -x; its size swaps x and y.
    let p = m.pads.first().expect("pad");
    assert!(close(p.xyz[0], 0.2 - 0.02, 1e-12) && close(p.xyz[1], 0.01, 1e-12) && close(p.xyz[2], -0.03, 1e-12));
    assert!(close(p.size[0], 0.02, 1e-12) && close(p.size[1], 0.01, 1e-12) && close(p.size[2], 0.004, 1e-12));
    let s = b.collisions.first().expect("shape");
    assert!(close(s.origin.rpy[2], quarter, 1e-12));
    // At 45° a pad cannot stay a box aligned with its body.
    let text = WELDED.replace("WELD_RPY", "0 0 0.785398");
    let (map, d) = errors(&text);
    let (_, marked) = the(&map, &d, code::UNSUPPORTED);
    assert!(marked.starts_with("<rnnc:pad name=\"p\""));
}

#[test]
fn rpy_is_urdfs_fixed_axis_convention_and_round_trips() {
    let about = |axis: Vector3<f64>, angle: f64| Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle);
    for rpy in [[0.1, 0.2, 0.3], [-2.0, 1.2, 3.0], [3.1, -1.5, -0.4], [0.0, std::f64::consts::FRAC_PI_2, 0.7]] {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        // URDF: R = Rz(yaw) Ry(pitch) Rx(roll), about the fixed axes.
        let want = about(Vector3::z(), rpy[2]) * about(Vector3::y(), rpy[1]) * about(Vector3::x(), rpy[0]);
        assert!((r.matrix() - want.matrix()).abs().max() < 1e-12, "{rpy:?}");
        // The angles read back (at pitch ±90° another triple) give the same rotation.
        let (roll, pitch, yaw) = r.euler_angles();
        let back = Rotation3::from_euler_angles(roll, pitch, yaw);
        assert!((back.matrix() - r.matrix()).abs().max() < 1e-9, "{rpy:?}");
    }
}

// -- defaults -----------------------------------------------------------------------------

#[test]
fn default_and_overridden_servos() {
    let (map, file) = load(&base());
    let m = parse(&map, file).expect("parses");
    let s = m.joints.first().expect("joint").servo;
    assert_eq!((s.kp, s.kd, s.quantum, s.deadband), (2.0 / 0.2, 2.0 / 0.2 / 50.0, 0.0, 0.0));
    assert_eq!(m.initial, vec![0.0]);
    assert_eq!(m.provenance.text, "");

    let text = with(
        "</robot>",
        r#"<link name="hand">INERTIAL</link>
  <joint name="wrist" type="continuous"><parent link="arm"/><child link="hand"/><limit effort="4" velocity="1"/></joint>
  <rnnc:servo joint="*" kp="5" quantum="0.01"/>
  <rnnc:servo joint="elbow" kd="0.3" armature="0.002"/>
  <rnnc:initial joint="elbow" angle="-0.5"/>
  <rnnc:provenance>
First line,
second line.

Another paragraph.
  </rnnc:provenance>
</robot>"#,
    )
    .replace("INERTIAL", INERTIAL);
    let (map, file) = load(&text);
    let m = parse(&map, file).expect("parses");
    let servo = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.servo).expect(n);
    assert_eq!(servo("elbow"), Servo { kp: 5.0, kd: 0.3, quantum: 0.01, deadband: 0.0, armature: 0.002 });
    assert_eq!(servo("wrist"), Servo { kp: 5.0, kd: 0.1, quantum: 0.01, deadband: 0.0, armature: 0.0 });
    let wrist = m.joint("wrist").and_then(|i| m.joints.get(i)).expect("wrist");
    assert_eq!((wrist.lower, wrist.upper), (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(wrist.axis, [1.0, 0.0, 0.0]);
    assert_eq!(m.initial, vec![-0.5, 0.0]);
    assert_eq!(m.provenance.text, "First line, second line.\n\nAnother paragraph.");
}
