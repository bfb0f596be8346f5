//! Closed-form inverse kinematics of one biped12 leg, and its forward kinematics.
//!
//! The chain (robots/biped12.urdf): hip yaw (z) → hip roll (x) → hip pitch (y), all at one
//! point; the thigh down to the knee (y); the shank down to the ankle pitch (y) → ankle roll (x).
//! rnnc's signs: a positive roll moves the leg to the left (+y), a positive pitch swings it back
//! (−x), knee flexion is positive. Hip yaw is always 0.
//!
//! A foot point is given as the generator writes it (docs/walk.md §3): millimetres from the hip
//! joint, x forward, y left, and `z` how far the ankle is raised from where a straight leg
//! would put it, so the ankle is `thigh + shank − z` below the hip. The sole stays level: the
//! ankle roll undoes the hip roll and the ankle pitch undoes hip pitch plus knee.

use crate::robot::model::{JointKind, RobotModel};

/// A point of one foot in the generator's hip frame (mm): see the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootPoint {
    /// Forward of the hip (mm).
    pub x: f64,
    /// Left of the hip (mm).
    pub y: f64,
    /// Raised from the straight-leg position (mm).
    pub z: f64,
}

/// One leg's joint angles (rad), in the seed's per-leg column order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegAngles {
    /// Hip yaw (always 0 from [`Leg::ik`]).
    pub hip_yaw: f64,
    /// Hip roll.
    pub hip_roll: f64,
    /// Hip pitch.
    pub hip_pitch: f64,
    /// Knee.
    pub knee: f64,
    /// Ankle pitch.
    pub ankle_pitch: f64,
    /// Ankle roll.
    pub ankle_roll: f64,
}

impl LegAngles {
    /// The six angles in column order.
    pub fn to_array(self) -> [f64; 6] {
        [self.hip_yaw, self.hip_roll, self.hip_pitch, self.knee, self.ankle_pitch, self.ankle_roll]
    }
}

/// The joints of one leg, in the seed's column order, without the side prefix.
pub const LEG_JOINTS: [&str; 6] = ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"];

/// The axis each of [`LEG_JOINTS`] must turn about.
const AXES: [[f64; 3]; 6] =
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];

/// A foot point the leg cannot reach.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "the ankle would be {distance_mm:.1} mm from the hip, outside the leg's reach of {min_mm:.1} to {max_mm:.1} mm (foot point x {x:.1}, y {y:.1}, z {z:.1} mm)"
)]
pub struct OutOfReach {
    /// Hip-to-ankle distance asked for (mm).
    pub distance_mm: f64,
    /// The shortest reach, |thigh − shank| (mm).
    pub min_mm: f64,
    /// The longest, thigh + shank (mm).
    pub max_mm: f64,
    /// The foot point.
    pub x: f64,
    /// The foot point.
    pub y: f64,
    /// The foot point.
    pub z: f64,
}

/// One leg's geometry (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// Hip pitch axis to knee axis (m).
    pub thigh: f64,
    /// Knee axis to ankle pitch axis (m).
    pub shank: f64,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Leg {
    /// The leg of `model` whose joints are `{side}_hip_yaw` … `{side}_ankle_roll` (side `l` or
    /// `r`): the joints must exist, be revolute about the axes above, meet at the hip and at the
    /// ankle, with the thigh and shank straight down. Every mismatch is named.
    pub fn of(model: &RobotModel, side: &str) -> Result<Leg, Vec<String>> {
        let mut problems = Vec::new();
        let mut origin = [[0.0; 3]; 6];
        for (k, name) in LEG_JOINTS.iter().enumerate() {
            let full = format!("{side}_{name}");
            let Some(j) = model.joint(&full).map(|j| &model.joints[j]) else {
                problems.push(format!("{} has no joint `{full}`", model.name));
                continue;
            };
            if j.kind != JointKind::Revolute {
                problems.push(format!("`{full}` is not a revolute joint"));
            }
            if (0..3).any(|i| (j.axis[i] - AXES[k][i]).abs() > 1e-9) {
                problems.push(format!("`{full}` turns about {:?}, not {:?}", j.axis, AXES[k]));
            }
            if j.origin.rpy.iter().any(|a| a.abs() > 1e-9) {
                problems.push(format!("`{full}`'s frame is rotated ({:?}); the IK assumes rpy 0", j.origin.rpy));
            }
            origin[k] = j.origin.xyz;
        }
        // Roll and pitch at the yaw joint, ankle roll at the ankle pitch joint; thigh and shank
        // straight down.
        for k in [1, 2, 5] {
            if norm(origin[k]) > 1e-9 {
                problems
                    .push(format!("`{side}_{}` is offset from its parent joint by {:?} m", LEG_JOINTS[k], origin[k]));
            }
        }
        for k in [3, 4] {
            let o = origin[k];
            if o[0].abs() > 1e-9 || o[1].abs() > 1e-9 || o[2] >= 0.0 {
                problems.push(format!("`{side}_{}` is not straight below its parent joint ({o:?} m)", LEG_JOINTS[k]));
            }
        }
        if problems.is_empty() { Ok(Leg { thigh: -origin[3][2], shank: -origin[4][2] }) } else { Err(problems) }
    }

    /// The angles that put the ankle at `p` with the sole level (hip yaw 0).
    pub fn ik(&self, p: FootPoint) -> Result<LegAngles, OutOfReach> {
        let (l1, l2) = (self.thigh, self.shank);
        let x = p.x * 1e-3;
        let y = p.y * 1e-3;
        let down = l1 + l2 - p.z * 1e-3;
        // Hip roll tilts the leg's plane to reach y; in that plane the ankle is `r` below the hip.
        let hip_roll = y.atan2(down);
        let r = y.hypot(down);
        let d = x.hypot(r);
        let (lo, hi) = ((l1 - l2).abs(), l1 + l2);
        if !(d.is_finite() && d >= lo && d <= hi && d > 0.0) {
            return Err(OutOfReach {
                distance_mm: d * 1e3,
                min_mm: lo * 1e3,
                max_mm: hi * 1e3,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        // The triangle hip–knee–ankle: the knee's interior angle and the thigh's angle to the
        // hip–ankle line (law of cosines, clamped against rounding at full stretch).
        let interior = ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2)).clamp(-1.0, 1.0).acos();
        let at_hip = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0).acos();
        let knee = std::f64::consts::PI - interior;
        // The hip–ankle line leans forward by atan2(x, r); the thigh leans at_hip further.
        let hip_pitch = -(x.atan2(r) + at_hip);
        let ankle_pitch = -(hip_pitch + knee);
        Ok(LegAngles { hip_yaw: 0.0, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll: -hip_roll })
    }

    /// Where the ankle is for these angles, as a foot point (mm); hip yaw included.
    pub fn fk(&self, a: &LegAngles) -> FootPoint {
        // In the pitch plane: thigh, then shank, turned by hip pitch and knee about +y.
        let (s1, c1) = a.hip_pitch.sin_cos();
        let (s12, c12) = (a.hip_pitch + a.knee).sin_cos();
        let px = -self.thigh * s1 - self.shank * s12;
        let pz = -self.thigh * c1 - self.shank * c12;
        // Roll about +x, then yaw about +z.
        let (sr, cr) = a.hip_roll.sin_cos();
        let (x, y, z) = (px, -sr * pz, cr * pz);
        let (sy, cy) = a.hip_yaw.sin_cos();
        let (x, y) = (cy * x - sy * y, sy * x + cy * y);
        FootPoint { x: x * 1e3, y: y * 1e3, z: (self.thigh + self.shank + z) * 1e3 }
    }

    /// The sole's rotation from level for these angles: (roll, pitch) of the foot, in rad
    /// (both 0 when hip yaw is 0 and the sole is level).
    pub fn sole_tilt(a: &LegAngles) -> (f64, f64) {
        // Roll and pitch axes alternate x, y, y, y, x: with yaw 0 the foot's rotation is
        // Rx(hip_roll) Ry(pitch sum) Rx(ankle_roll), level exactly when both sums vanish.
        (a.hip_roll + a.ankle_roll, a.hip_pitch + a.knee + a.ankle_pitch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEG: Leg = Leg { thigh: 0.11, shank: 0.11 };

    #[test]
    fn a_straight_crouch_bends_hip_knee_and_ankle_as_the_robot_file_does() {
        // The robot's initial crouch: hip -a, knee 2a, ankle -a; legs 2 · 0.11 cos a long.
        let a: f64 = 0.25;
        let z = (0.22 - 0.22 * a.cos()) * 1e3;
        let q = LEG.ik(FootPoint { x: 0.0, y: 0.0, z }).unwrap();
        assert!(
            (q.hip_pitch + a).abs() < 1e-12 && (q.knee - 2.0 * a).abs() < 1e-12 && (q.ankle_pitch + a).abs() < 1e-12,
            "{q:?}"
        );
        assert_eq!((q.hip_roll, q.ankle_roll, q.hip_yaw), (0.0, 0.0, 0.0));
    }

    #[test]
    fn signs_follow_the_robot_conventions() {
        // Foot forward: thigh forward (hip pitch more negative than for the same leg length
        // straight down); foot to the left: positive hip roll.
        let down = LEG.ik(FootPoint { x: 0.0, y: 0.0, z: 40.0 }).unwrap();
        let fwd = LEG.ik(FootPoint { x: 30.0, y: 0.0, z: 40.0 }).unwrap();
        assert!(fwd.hip_pitch < down.hip_pitch);
        let left = LEG.ik(FootPoint { x: 0.0, y: 20.0, z: 40.0 }).unwrap();
        assert!(left.hip_roll > 0.0 && left.ankle_roll < 0.0);
    }

    #[test]
    fn out_of_reach_is_an_error_not_a_nan() {
        let e = LEG.ik(FootPoint { x: 150.0, y: 0.0, z: 0.0 }).unwrap_err();
        assert!(e.distance_mm > 220.0 && e.to_string().contains("outside the leg's reach"), "{e}");
        assert!(LEG.ik(FootPoint { x: 0.0, y: 0.0, z: f64::NAN }).is_err());
        assert!(LEG.ik(FootPoint { x: 0.0, y: 0.0, z: 220.0 }).is_err(), "the ankle at the hip");
    }
}
