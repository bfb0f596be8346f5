//! The trajectory generator: foot points of both legs at every gait sample, and the 12 joint
//! angles they give (docs/walk.md §3).
//!
//! A gait cycle has `N = 2 (bodyMovePoint + legMovePoint)` samples, `timeStep` apart. Counting a
//! leg's samples `k = 1 … N` from its touch-down, it is in stance for `k ≤ 2 bmp + lmp`: the foot
//! moves back in a straight line at constant speed over the stance length
//! `L = stride (2 bmp + lmp) / (bmp + lmp)`, and swings forward for the last `lmp`. Body sway is
//! one sine over the cycle, `swayShift` samples ahead; the left leg does what the right leg did
//! half a cycle before, mirrored left to right.
//!
//! The walk's samples `n = 0, 1, 2, …` start with the right step: the right foot lifts in
//! samples `bmp − swayShift … bmp − swayShift + lmp − 1` of each cycle.

use super::ik::{FootPoint, Leg, LegAngles, OutOfReach};
use super::params::Params;
use std::f64::consts::PI;

/// The twelve joints in the seed's column order: the right leg, then the left, each hip yaw,
/// hip roll, hip pitch, knee, ankle pitch, ankle roll (biped12's names).
pub const JOINTS: [&str; 12] = [
    "r_hip_yaw",
    "r_hip_roll",
    "r_hip_pitch",
    "r_knee",
    "r_ankle_pitch",
    "r_ankle_roll",
    "l_hip_yaw",
    "l_hip_roll",
    "l_hip_pitch",
    "l_knee",
    "l_ankle_pitch",
    "l_ankle_roll",
];

/// How much of the gait a sample has: the body sway, and the step (stride, lift and foot sway).
/// [`Amp::FULL`] is the gait as the parameters say; the start of a walk ramps both up from 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Amp {
    /// Fraction of `sway_body`.
    pub sway: f64,
    /// Fraction of the stride, the lift and `sway_foot`.
    pub step: f64,
}

impl Amp {
    /// The whole gait.
    pub const FULL: Amp = Amp { sway: 1.0, step: 1.0 };
}

/// A foot point of the right leg at sample `k` (1-based, from its touch-down) of the cycle,
/// scaled by `amp`.
pub fn right_foot(p: &Params, k: usize, amp: Amp) -> FootPoint {
    let (bmp, lmp) = (p.body_move_point as f64, p.leg_move_point as f64);
    let n = p.cycle_points();
    let stance = 2 * p.body_move_point + p.leg_move_point;
    let length = p.stride * (2.0 * bmp + lmp) / (bmp + lmp);
    let sway = p.sway_body * (2.0 * PI * (k as f64 - p.sway_shift as f64) / n as f64).sin();
    let (x, y, z) = if k <= stance {
        // Stance: from +L/2 (just landed) back to −L/2, on the ground.
        let s = k as f64 / stance as f64;
        (-length * (s - 0.5), sway, 0.0)
    } else {
        // Swing: forward along 2t − 1, pushed back early (liftPush · (1 − t) sin πt) and
        // reaching forward late (landPull · t sin πt), lifted by height · sin πt.
        let t = (k - stance) as f64 / lmp;
        let bump = (PI * t).sin();
        let x = (2.0 * t - 1.0 - (1.0 - t) * p.lift_push * bump + t * p.land_pull * bump) * length / 2.0;
        (x, sway, p.height * bump)
    };
    let foot = if k <= stance { 0.0 } else { p.sway_foot * (PI * (k - stance) as f64 / lmp).sin() };
    let (x, y, mut z) = (amp.step * x, amp.sway * y + amp.step * foot, p.sit + amp.step * z);
    // Damping: the first sample after touch-down a little raised, the first of the double
    // support before lift-off a little lowered, by `damping` × half the lift.
    let damp = p.damping * p.height / 2.0 * amp.step;
    if k == 1 {
        z += damp;
    } else if k == p.step_points() + 1 {
        z -= damp;
    }
    // A slope raises the feet ahead of the hip; then the body is moved ahead of the feet.
    z += p.incline * x;
    FootPoint { x: x - p.body_position_forward, y, z }
}

/// The right leg's cycle sample (1-based) at walk sample `n`.
pub fn right_phase(p: &Params, n: usize) -> usize {
    (p.step_points() + p.sway_shift + n) % p.cycle_points() + 1
}

/// Both feet at walk sample `n` (right, left), the gait scaled by `amp`.
pub fn feet(p: &Params, n: usize, amp: Amp) -> (FootPoint, FootPoint) {
    let k = right_phase(p, n);
    let half = p.step_points();
    let right = right_foot(p, k, amp);
    // The left leg: the right leg half a cycle earlier, mirrored.
    let kl = (k - 1 + half) % p.cycle_points() + 1;
    let l = right_foot(p, kl, amp);
    (right, FootPoint { y: -l.y, ..l })
}

/// The twelve joint angles (rad, [`JOINTS`] order) that put the feet at `feet`.
pub fn angles(right_leg: &Leg, left_leg: &Leg, feet: (FootPoint, FootPoint)) -> Result<[f64; 12], OutOfReach> {
    let r = right_leg.ik(feet.0)?.to_array();
    let l = left_leg.ik(feet.1)?.to_array();
    let mut out = [0.0; 12];
    out[..6].copy_from_slice(&r);
    out[6..].copy_from_slice(&l);
    Ok(out)
}

/// The angles of one leg from a row (`0` right, `1` left).
pub fn leg_of(row: &[f64; 12], side: usize) -> LegAngles {
    let a = &row[6 * side..6 * side + 6];
    LegAngles { hip_yaw: a[0], hip_roll: a[1], hip_pitch: a[2], knee: a[3], ankle_pitch: a[4], ankle_roll: a[5] }
}

/// `rows` samples of the steady gait from walk sample 0: the right step first.
pub fn sequence(p: &Params, leg: &Leg, rows: usize) -> Result<Vec<[f64; 12]>, OutOfReach> {
    (0..rows).map(|n| angles(leg, leg, feet(p, n, Amp::FULL))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walk::params::WALKS;

    const LEG: Leg = Leg { thigh: 0.11, shank: 0.11 };

    #[test]
    fn the_stance_is_a_line_and_the_swing_lands_where_the_stance_begins() {
        let p = Params { body_position_forward: 0.0, ..Params::WALK1_FIRST };
        let length = p.stride * 24.0 / 16.0;
        for k in 1..=24 {
            let f = right_foot(&p, k, Amp::FULL);
            assert!((f.x - (-length * (k as f64 / 24.0 - 0.5))).abs() < 1e-12);
            assert_eq!(f.z, p.sit);
        }
        // The swing ends at the front (+L/2), on the ground.
        let last = right_foot(&p, 32, Amp::FULL);
        assert!((last.x - length / 2.0).abs() < 1e-12 && (last.z - p.sit).abs() < 1e-9, "{last:?}");
        // Mid-swing is lifted by the height.
        assert!((right_foot(&p, 28, Amp::FULL).z - p.sit - p.height).abs() < 1e-12);
    }

    #[test]
    fn the_body_sways_over_the_stance_foot() {
        // A foot at +y of its hip means the body is shifted right: over the right foot while
        // the left one is up, and the other way round.
        let p = Params::WALK1_FIRST;
        for n in 0..32 {
            let (r, l) = feet(&p, n, Amp::FULL);
            // Both feet see the same sideways shift of the body.
            assert!((r.y - l.y).abs() < 1e-9 || p.sway_foot != 0.0, "n {n}: {r:?} {l:?}");
            if r.z > p.sit + 1.0 {
                assert!(r.y < 0.0, "right foot up: the body is over the left foot, n {n}");
            }
            if l.z > p.sit + 1.0 {
                assert!(l.y > 0.0, "left foot up: the body is over the right foot, n {n}");
            }
        }
    }

    #[test]
    fn the_right_foot_lifts_first_and_the_legs_alternate() {
        let p = Params::WALK1_FIRST;
        let up: Vec<(bool, bool)> = (0..32)
            .map(|n| {
                let (r, l) = feet(&p, n, Amp::FULL);
                (r.z > p.sit + 1e-6, l.z > p.sit + 1e-6)
            })
            .collect();
        let first_r = up.iter().position(|u| u.0).unwrap();
        let first_l = up.iter().position(|u| u.1).unwrap();
        assert_eq!((first_r, first_l), (5, 21));
        assert!(up.iter().all(|u| !(u.0 && u.1)), "never both feet up");
    }

    #[test]
    fn every_grid_point_is_within_reach() {
        for w in WALKS {
            for p in w.grid() {
                sequence(&p, &LEG, 64).unwrap();
            }
        }
    }
}
