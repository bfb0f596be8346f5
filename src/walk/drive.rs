//! The generator as the servo goals of a simulated biped12: a [`TickHook`] beside an empty
//! circuit, in the robot loop every `rnnc run --robot` uses (`robot::rollout`), so the run
//! reports the same gait metrics and writes the same recording.
//!
//! The walk's time line (docs/walk.md §5): for `settle` seconds the joints blend from the
//! robot's initial crouch to the gait's first pose (feet under the hips at `sit`); then one gait
//! sample every `time_step`, the goal moving linearly from one sample's angles to the next (as
//! the seed's motor controller does). The gait grows from standing: over the first cycle the
//! body sway grows to `sway_body` (a smooth step) with the feet on the ground, then over the
//! next [`RAMP_CYCLES`] cycles the stride, the lift and the foot sway grow to theirs. After
//! that the gait is periodic.

use super::gait::{self, Amp, JOINTS};
use super::ik::{Leg, OutOfReach};
use super::params::Params;
use crate::diag::Diag;
use crate::exec::{BackendKind, EngineOptions};
use crate::ir::{Circuit, format_number};
use crate::robot::model::RobotModel;
use crate::robot::rollout::Rollout;
use crate::robot::run::{LoopOptions, Outcome, TickHook, TickView};
use crate::robot::world::PhysicsOptions;
use crate::solve::Method;
use crate::source::SourceMap;

/// The robot's circuit under the walk: no neurons; the hook sets every goal.
pub const CIRCUIT: &str =
    "// rnnc walk: the robot's circuit is empty; src/walk/drive.rs sets the twelve goals.\ncircuit walk { }\n";

/// Seconds from the initial crouch to the gait's first pose.
pub const SETTLE_S: f64 = 1.0;
/// Gait cycles over which the steps grow to full size, after one cycle of growing sway.
pub const RAMP_CYCLES: usize = 2;

/// 3 t² − 2 t³ on [0, 1].
fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The goals over time.
#[derive(Clone, Debug)]
pub struct Timeline {
    /// The walk's parameters.
    pub params: Params,
    /// Seconds of blending from the initial pose.
    pub settle: f64,
    /// The initial pose (rad, [`JOINTS`] order).
    pub initial: [f64; 12],
    /// Samples of the ramp, then one cycle at full size: every sample the walk will use.
    rows: Vec<[f64; 12]>,
    ramp: usize,
}

impl Timeline {
    /// The goals of a walk with `params` on legs `right` and `left`, starting from `initial`;
    /// every foot point of the ramp and the steady cycle is checked to be within reach.
    pub fn new(params: Params, right: &Leg, left: &Leg, initial: [f64; 12]) -> Result<Timeline, OutOfReach> {
        let n = params.cycle_points();
        let ramp = (1 + RAMP_CYCLES) * n;
        let rows = (0..ramp + n)
            .map(|k| {
                let amp = Amp {
                    sway: smoothstep(k as f64 / n as f64),
                    step: smoothstep((k as f64 - n as f64) / (RAMP_CYCLES * n) as f64),
                };
                gait::angles(right, left, gait::feet(&params, k, amp))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Timeline { params, settle: SETTLE_S, initial, rows, ramp })
    }

    /// The angles of walk sample `k` (the ramp, then the cycle over and over).
    pub fn row(&self, k: usize) -> [f64; 12] {
        let n = self.params.cycle_points();
        if k < self.ramp { self.rows[k] } else { self.rows[self.ramp + (k - self.ramp) % n] }
    }

    /// The goals at time `t` (s).
    pub fn goals(&self, t: f64) -> [f64; 12] {
        if t < self.settle {
            let s = smoothstep(t / self.settle);
            let to = self.row(0);
            let mut g = [0.0; 12];
            for j in 0..12 {
                g[j] = self.initial[j] + s * (to[j] - self.initial[j]);
            }
            return g;
        }
        let u = (t - self.settle) / self.params.time_step;
        let k = u.floor();
        let frac = u - k;
        let k = k as usize;
        let (a, b) = (self.row(k), self.row(k + 1));
        let mut g = [0.0; 12];
        for j in 0..12 {
            g[j] = a[j] + frac * (b[j] - a[j]);
        }
        g
    }

    /// The goals as a CSV time series, one row every `time_step` from t = 0 to `duration` (the
    /// settle and the ramp-up included): header `t,walker[0],…,walker[11]` in [`JOINTS`] order,
    /// ready as `rnnc run --inputs` for a circuit with `input walker[12]` (docs/seed001.md §5).
    /// Numbers are written in their shortest form that reads back to the same `f64`.
    pub fn goals_csv(&self, duration: f64) -> String {
        let dt = self.params.time_step;
        let rows = (duration / dt + 1e-9).floor().max(0.0) as usize;
        let mut s = String::from("t");
        for j in 0..JOINTS.len() {
            s.push_str(&format!(",walker[{j}]"));
        }
        s.push('\n');
        for k in 0..=rows {
            let t = k as f64 * dt;
            s.push_str(&format_number(t));
            for v in self.goals(t) {
                s.push(',');
                s.push_str(&format_number(v));
            }
            s.push('\n');
        }
        s
    }
}

/// The hook: the timeline's goals for the twelve motors, every control tick.
pub struct Drive {
    timeline: Timeline,
    /// The motor index of each of [`JOINTS`].
    motors: [usize; 12],
}

impl TickHook for Drive {
    fn tick(&mut self, view: &TickView<'_>, goals: &mut [f64]) -> bool {
        let g = self.timeline.goals(view.t);
        for (j, &m) in self.motors.iter().enumerate() {
            goals[m] = g[j];
        }
        true
    }
}

/// A robot set up to walk: its legs, the timeline and the loop's hook.
pub struct Walker {
    /// The legs' geometry read from the robot (right, left).
    pub legs: (Leg, Leg),
    /// The goals over time.
    pub timeline: Timeline,
    motors: [usize; 12],
}

/// Why a robot cannot walk with the generator.
#[derive(Debug)]
pub enum SetupError {
    /// The robot lacks the joints, or they are not arranged as biped12's.
    Robot(Vec<String>),
    /// A foot point of the walk is out of the legs' reach.
    Reach(OutOfReach),
}

impl Walker {
    /// Reads the legs of `model` (biped12's joint names and chain) and plans the walk.
    pub fn new(model: &RobotModel, params: Params) -> Result<Walker, SetupError> {
        let right = Leg::of(model, "r");
        let left = Leg::of(model, "l");
        let (right, left) = match (right, left) {
            (Ok(r), Ok(l)) => (r, l),
            (r, l) => {
                let mut p = r.err().unwrap_or_default();
                p.extend(l.err().unwrap_or_default());
                return Err(SetupError::Robot(p));
            }
        };
        let motor_names: Vec<&str> = model.motors().map(|(_, j)| j.name.as_str()).collect();
        let mut motors = [0; 12];
        let mut initial = [0.0; 12];
        for (j, name) in JOINTS.iter().enumerate() {
            // Leg::of found every joint, and each is revolute: a motor.
            let Some(m) = motor_names.iter().position(|n| n == name) else {
                return Err(SetupError::Robot(vec![format!("`{name}` is not a motor")]));
            };
            motors[j] = m;
            initial[j] = model.initial.get(m).copied().unwrap_or(0.0);
        }
        let timeline = Timeline::new(params, &right, &left, initial).map_err(SetupError::Reach)?;
        Ok(Walker { legs: (right, left), timeline, motors })
    }

    /// The loop's hook.
    pub fn hook(&self) -> Drive {
        Drive { timeline: self.timeline.clone(), motors: self.motors }
    }
}

/// Compiles [`CIRCUIT`] (added to `map` as `<walk>`).
pub fn circuit(map: &mut SourceMap) -> Result<Circuit, Vec<Diag>> {
    let file = map.add("<walk>", CIRCUIT);
    crate::sema::compile(map, file, Some("walk"))
}

/// Runs the walk on `model` through the robot loop.
pub fn run(
    circuit: &Circuit,
    model: RobotModel,
    walker: &Walker,
    physics: PhysicsOptions,
    opts: &LoopOptions,
) -> Result<Outcome, Vec<Diag>> {
    let bound = circuit.bind(&[]).map_err(|e| vec![e.to_diag(circuit)])?;
    let mut rollout = Rollout::new(circuit, &bound, model, &EngineOptions::new(BackendKind::Interp, Method::Euler))?;
    let mut hook = walker.hook();
    Ok(rollout.run_with(&bound, physics, opts, Some(&mut hook)))
}
