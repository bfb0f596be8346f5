//! Seed 001's analytic walk generator (Einsbon's PyBullet biped walking-pattern generator, as the
//! seed's Table I parameterises it), for the 12-joint biped `biped12`: [`params`] (Table I and
//! the Walk1–3 grid), [`gait`] (foot points of both legs at every gait sample, and the joint
//! angles), [`ik`] (one leg's closed-form inverse and forward kinematics, from the robot's own
//! geometry), [`dataset`] (the seed's 864 sequences of 64 × 12 and their 734 / 130 split) and
//! [`drive`] (the generator as the servo goals in the robot loop). docs/walk.md.
//!
//! It is Rust rather than a circuit: the motion is piecewise, phases picked by a sample counter
//! (stance, swing, the start ramp), and each sample goes through a closed-form inverse
//! kinematics. A circuit could count samples and switch phases with `step` thresholds, but the
//! IK needs `acos`, `atan2` and square roots, which are not builtins, and a generator with no
//! state to integrate gains nothing from being a differential equation (docs/walk.md §1).

pub mod dataset;
pub mod drive;
pub mod gait;
pub mod ik;
pub mod params;
