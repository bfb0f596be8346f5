//! Advice: what a rollout did wrong, as numbers. The cost of a rollout is the sum of the squared
//! weighted advice values (seed 003 §4: "the evaluation function is the sum of squares of
//! advices"). Each library advice is 0 for the ideal and about 1 for "clearly bad"; a `neuron`
//! advice is the final value of a neuron the user wrote into the circuit.

use crate::ir::Circuit;
use crate::robot::run::Outcome;

/// One kind of advice.
#[derive(Clone, Debug, PartialEq)]
pub enum AdviceKind {
    /// 0 upright to the end; a fall at t gives 1 + (T - t)/T (an early fall is worse).
    Fall,
    /// How far the mean forward speed falls short of the target: max(0, 1 - v/target).
    Progress {
        /// Wanted speed (m/s).
        target_speed: f64,
    },
    /// Torso roll and pitch RMS, in units of 10°.
    Stability,
    /// RMS of the torso IMU's angular rate, in units of 1 rad/s.
    AngularRate,
    /// Mechanical work per kilogram and second, in units of 1 W/kg.
    Energy,
    /// How far the smallest CoP margin falls short of the wanted one, in units of that margin.
    CopMargin {
        /// Wanted margin (m).
        margin: f64,
    },
    /// Mean horizontal speed of loaded feet (sliding on the ground), in units of 0.1 m/s.
    Slip,
    /// Lateral drift, in units of 0.1 m.
    Drift,
    /// How far the mean step period is from the wanted one, relative to it.
    StepPeriod {
        /// Wanted time between touch-downs (s).
        period: f64,
    },
    /// The final value of a neuron of the circuit (user-written advice).
    Neuron {
        /// The neuron's name.
        name: String,
    },
}

/// An advice and its weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Advice {
    /// What it measures.
    pub kind: AdviceKind,
    /// Its weight: the cost adds (weight × value)².
    pub weight: f64,
}

impl Advice {
    /// A short name for logs and tables.
    pub fn label(&self) -> String {
        match &self.kind {
            AdviceKind::Fall => "fall".into(),
            AdviceKind::Progress { .. } => "progress".into(),
            AdviceKind::Stability => "stability".into(),
            AdviceKind::AngularRate => "angular_rate".into(),
            AdviceKind::Energy => "energy".into(),
            AdviceKind::CopMargin { .. } => "cop_margin".into(),
            AdviceKind::Slip => "slip".into(),
            AdviceKind::Drift => "drift".into(),
            AdviceKind::StepPeriod { .. } => "step_period".into(),
            AdviceKind::Neuron { name } => format!("neuron:{name}"),
        }
    }
}

/// Mean horizontal speed of feet while they carry load, from the recording: each foot's link
/// position between frames, counted when its `F_force` reading exceeds 10 % of the robot's weight.
fn slip(outcome: &Outcome, mass: f64, feet: &[(usize, usize)]) -> f64 {
    let frames = &outcome.recording.frames;
    let (mut sum, mut n) = (0.0, 0usize);
    for w in frames.windows(2) {
        let dt = w[1].t - w[0].t;
        if dt <= 0.0 {
            continue;
        }
        for &(link, force) in feet {
            let (Some(a), Some(b)) = (w[0].links.get(link), w[1].links.get(link)) else { continue };
            if w[1].sensors.get(force).copied().unwrap_or(0.0) > 0.1 * mass * 9.81 {
                sum += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / dt;
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// RMS of the first IMU's angular rate over the recording.
fn angular_rate(outcome: &Outcome) -> f64 {
    let rec = &outcome.recording;
    let idx: Vec<usize> = ["_gyro_x", "_gyro_y", "_gyro_z"]
        .iter()
        .filter_map(|s| rec.sensors.iter().position(|n| n.ends_with(s)))
        .collect();
    if idx.is_empty() || rec.frames.is_empty() {
        return 0.0;
    }
    let mut sum = 0.0;
    for f in &rec.frames {
        sum += idx.iter().map(|&i| f.sensors.get(i).copied().unwrap_or(0.0).powi(2)).sum::<f64>();
    }
    (sum / rec.frames.len() as f64).sqrt()
}

/// What an evaluator needs to know about the robot once.
#[derive(Clone, Debug)]
pub struct Context {
    /// Robot mass (kg).
    pub mass: f64,
    /// For each foot: (link index of its pads, sensor index of its `F_force`).
    pub feet: Vec<(usize, usize)>,
}

/// The value of one advice for one rollout of `duration` seconds (`circuit` names the neurons).
pub fn value(advice: &Advice, outcome: &Outcome, circuit: &Circuit, ctx: &Context, duration: f64) -> f64 {
    let m = &outcome.metrics;
    let v = match &advice.kind {
        AdviceKind::Fall => match m.time_to_fall_s {
            Some(t) if m.fell => 1.0 + (duration - t).max(0.0) / duration,
            _ => 0.0,
        },
        AdviceKind::Progress { target_speed } => (1.0 - m.distance_m / duration / target_speed).max(0.0),
        AdviceKind::Stability => (m.torso_roll_rms_deg.powi(2) + m.torso_pitch_rms_deg.powi(2)).sqrt() / 10.0,
        AdviceKind::AngularRate => angular_rate(outcome),
        AdviceKind::Energy => m.energy_j / (ctx.mass * duration),
        AdviceKind::CopMargin { margin } => match m.cop_margin_min_m {
            Some(got) => ((margin - got) / margin).max(0.0),
            None => 1.0,
        },
        AdviceKind::Slip => slip(outcome, ctx.mass, &ctx.feet) / 0.1,
        AdviceKind::Drift => m.lateral_drift_m.abs() / 0.1,
        AdviceKind::StepPeriod { period } => {
            let measured = if m.steps > 0 { m.duration_s / m.steps as f64 } else { m.duration_s.max(*period) * 2.0 };
            ((measured - period) / period).abs()
        }
        AdviceKind::Neuron { name } => circuit
            .neurons
            .iter()
            .position(|n| &n.name == name)
            .and_then(|i| outcome.final_values.get(i).copied())
            .unwrap_or(f64::NAN),
    };
    // A non-finite advice (a diverged neuron) is the worst outcome, not a hole in the search.
    if v.is_finite() { v } else { 1e6 }
}
