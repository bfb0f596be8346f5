//! The walking task of seed 002 (§4, Tables 2, 4, 5 and 7) on the simulated Bioloid: the
//! sub-step machine, the motor groups, the targets, and the NNM controllers at work beside the
//! robot's circuit, as a [`TickHook`].
//!
//! Every control tick (5 ms, the seed's sensor polling) the walk reads the foot pads and the
//! torso IMU; every 10th tick (50 ms, the seed's sequence refresh) each active controller gets
//! a new sensor event and, when it is idle and off target, predicts an increment; the preset
//! circuit gives the lift and tilt, and the controllers' group angles are added to its goals.
//! docs/nnm.md explains every number here.

use super::controller::{Context, Controller, Feedback, MAX_INCREMENT};
use super::preset::Preset;
use crate::robot::ports::Ports;
use crate::robot::run::{TickHook, TickView};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// One AX-12 position count (300° over 1023 counts), the unit of increments and group angles.
pub const COUNT: f64 = 300.0 / 1023.0 * std::f64::consts::PI / 180.0;
/// Half the distance between the feet's centres (m): the hips are 0.077 m apart.
pub const HALF_STANCE: f64 = 0.0385;
/// The CoP unit between the feet (m): ±2 are the feet's centres.
pub const BETWEEN_UNIT: f64 = HALF_STANCE / 2.0;
/// The CoP unit on one foot (m): ±2 are the lines of its pads, 0.0255 m either side of its centre.
pub const FOOT_UNIT: f64 = 0.0255 / 2.0;
/// A foot carries weight above this force (N): 5 % of the Bioloid's 16.7 N.
pub const LOADED: f64 = 0.83;
/// Control ticks per sequence refresh (10 × 5 ms = 50 ms).
pub const TICKS_PER_REFRESH: u32 = 10;
/// Entries kept in a controller's buffer (2 s of refreshes).
const BUFFER: usize = 40;

/// The sub-steps of a walking cycle (seed Table 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SubStep {
    /// 1/7: shift the weight to the left (double support).
    ShiftLeft,
    /// 2: lift the right foot while keeping the balance.
    LiftRight,
    /// 2b: keep the balance with the right foot up.
    HoldRight,
    /// 3: tilt the body forward.
    TiltRight,
    /// 3b: put the right foot down.
    DownRight,
    /// 4: shift the weight to the right.
    ShiftRight,
    /// 5: lift the left foot.
    LiftLeft,
    /// 5b: keep the balance with the left foot up.
    HoldLeft,
    /// 6: tilt forward.
    TiltLeft,
    /// 6b: put the left foot down.
    DownLeft,
}

impl SubStep {
    /// The seed's label.
    pub fn label(self) -> &'static str {
        match self {
            SubStep::ShiftLeft => "1/7",
            SubStep::LiftRight => "2",
            SubStep::HoldRight => "2b",
            SubStep::TiltRight => "3",
            SubStep::DownRight => "3b",
            SubStep::ShiftRight => "4",
            SubStep::LiftLeft => "5",
            SubStep::HoldLeft => "5b",
            SubStep::TiltLeft => "6",
            SubStep::DownLeft => "6b",
        }
    }

    fn next(self) -> SubStep {
        use SubStep::*;
        match self {
            ShiftLeft => LiftRight,
            LiftRight => HoldRight,
            HoldRight => TiltRight,
            TiltRight => DownRight,
            DownRight => ShiftRight,
            ShiftRight => LiftLeft,
            LiftLeft => HoldLeft,
            HoldLeft => TiltLeft,
            TiltLeft => DownLeft,
            DownLeft => ShiftLeft,
        }
    }

    /// Whether the sub-step ends when the preset motion is done (else when its target is reached).
    fn preset_driven(self) -> bool {
        matches!(self, SubStep::LiftRight | SubStep::TiltRight | SubStep::LiftLeft | SubStep::TiltLeft)
    }
}

/// The five controllers of seed Table 7, in the order of [`CONTROLLERS`].
pub const CONTROLLERS: [&str; 5] =
    ["double_support", "single_support_left", "single_support_right", "extension_left", "extension_right"];
const DS: usize = 0;
const SSL: usize = 1;
const SSR: usize = 2;
const LEL: usize = 3;
const LER: usize = 4;

/// What a controller measures: its sensor network's events.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Measure {
    /// The CoP left of the feet's midpoint (units of [`BETWEEN_UNIT`]).
    Between,
    /// The CoP left of the left foot's centre (foot units).
    LeftFoot,
    /// The CoP left of the right foot's centre (foot units).
    RightFoot,
    /// The right leg's flexion beyond the crouch (counts, from the knee).
    RightFlexion,
    /// The left leg's flexion.
    LeftFlexion,
}

const MEASURES: usize = 5;

/// The motor groups (seed Tables 4, 5): the weight shift (Dynamixel 9, 10, 17, 18) and the
/// extension of each leg (11, 13, 15 right; 12, 14, 16 left).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Group {
    Shift,
    ExtendRight,
    ExtendLeft,
}

/// A target region of a measure: `lo..=hi` (either may be infinite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Its elemental in the target network.
    pub id: i64,
}

impl Target {
    fn contains(&self, x: f64) -> bool {
        x >= self.lo && x <= self.hi
    }
    fn near(&self, x: f64, tol: f64) -> bool {
        x >= self.lo - tol && x <= self.hi + tol
    }
    /// Which way the measure must move: +1 up, -1 down, 0 on target.
    fn direction(&self, x: f64) -> i32 {
        if x < self.lo {
            1
        } else if x > self.hi {
            -1
        } else {
            0
        }
    }
}

/// One controller's job in a sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Role {
    controller: usize,
    measure: Measure,
    group: Group,
    target: Target,
}

const INF: f64 = f64::INFINITY;

/// The active controllers of each sub-step (seed Table 7), the CoP targets in cm.
fn roles(s: SubStep, full_extension: f64) -> Vec<Role> {
    use SubStep::*;
    let t = |lo, hi, id| Target { lo, hi, id };
    let shift = |controller, measure, target| Role { controller, measure, group: Group::Shift, target };
    // The extension target: flexion (counts) down to 0 ± the tolerance band.
    let ext = Target { lo: -INF, hi: full_extension, id: 1 };
    match s {
        ShiftLeft => vec![shift(DS, Measure::Between, t(1.0, 2.0, 0))],
        LiftRight => vec![shift(SSL, Measure::LeftFoot, t(0.0, INF, 0))],
        HoldRight | TiltRight => vec![shift(SSL, Measure::LeftFoot, t(-1.0, 0.0, 1))],
        DownRight => vec![
            Role { controller: LEL, measure: Measure::RightFlexion, group: Group::ExtendRight, target: ext },
            shift(SSL, Measure::LeftFoot, t(-1.0, 1.0, 2)),
        ],
        ShiftRight => vec![shift(DS, Measure::Between, t(-2.0, -1.0, 1))],
        LiftLeft => vec![shift(SSR, Measure::RightFoot, t(-INF, 0.0, 0))],
        HoldLeft | TiltLeft => vec![shift(SSR, Measure::RightFoot, t(0.0, 1.0, 1))],
        DownLeft => vec![
            Role { controller: LER, measure: Measure::LeftFlexion, group: Group::ExtendLeft, target: ext },
            shift(SSR, Measure::RightFoot, t(-1.0, 1.0, 2)),
        ],
    }
}

/// How increments are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The NNM: networks first, a biased random increment when none is above the threshold.
    Nnm,
    /// Baseline: a biased random increment every time (the NNM's exploration, never learning).
    BiasedRandom,
    /// Baseline: random increments in either direction.
    Random,
    /// Baseline: no balance control, the preset motion alone.
    None,
}

impl Mode {
    /// The name used in specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Nnm => "nnm",
            Mode::BiasedRandom => "biased_random",
            Mode::Random => "random",
            Mode::None => "none",
        }
    }
}

/// The walk's settings (from the spec; docs/nnm.md explains each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// How increments are chosen.
    pub mode: Mode,
    /// Whether feedback changes the networks.
    pub learn: bool,
    /// Events in a history (the sensor sequence's length).
    pub history: usize,
    /// A controller neuron must weigh more than this to be used.
    pub threshold: i32,
    /// Whether a matched state without a usable controller neuron passes the prediction to the
    /// next shorter matching history ([`Controller::predict`]).
    pub backoff: bool,
    /// The biased random increment of the weight shift group is at most this many counts per CoP
    /// unit between the CoP and the far edge of the target (0: always 1 to 99 units).
    pub random_gain: f64,
    /// CoP per event (cm).
    pub cop_step: f64,
    /// Flexion per event (counts).
    pub flexion_step: f64,
    /// The band around a CoP target that earns +1 (cm).
    pub tolerance: f64,
    /// Flexion (counts) that counts as full extension; twice it earns +1.
    pub full_extension: f64,
    /// Time over which an increment is carried out (s): the servo speed follows its size.
    pub move_time: f64,
    /// Longest wait for the CoP to settle after a move before judging it (s).
    pub settle_time: f64,
    /// The CoP has settled when its 50 ms averages change by less than this (cm).
    pub settle_cop: f64,
    /// Time a preset motion (lift, tilt) is given (s).
    pub preset_time: f64,
    /// A target-driven sub-step gives up after this long and the walk goes on (s).
    pub timeout: f64,
    /// Stand still this long before the first sub-step (s).
    pub settle_start: f64,
    /// The biped has fallen when the torso rolls or pitches beyond this (degrees).
    pub fall_tilt_deg: f64,
    /// A trial ends at this many steps.
    pub steps: u32,
    /// The lift of the preset circuit (rad): the extension controllers' full range.
    pub lift: f64,
    /// The crouch of the preset circuit (rad): the knee's flexion is measured from 2 × it.
    pub crouch: f64,
}

/// What one trial did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialStats {
    /// Steps completed.
    pub steps: u32,
    /// Whether it ended in a fall.
    pub fell: bool,
    /// The sub-step it ended in.
    pub last_substep: String,
    /// Predictions from the networks.
    pub predictions: u32,
    /// Random increments issued.
    pub random: u32,
    /// Feedback given: on target, within tolerance, falls (one per buffered moment).
    pub rewards: [u32; 3],
    /// Sub-steps that ran out of time.
    pub timeouts: u32,
    /// Simulated time (s).
    pub sim_time: f64,
}

/// Port indices the walk needs.
struct Layout {
    force: [usize; 2],
    cop_y: [usize; 2],
    knee_pos: [usize; 2],
    roll: usize,
    pitch: usize,
    hip_roll: [usize; 2],
    ankle_roll: [usize; 2],
    hip_pitch: [usize; 2],
    knee: [usize; 2],
    ankle_pitch: [usize; 2],
}

impl Layout {
    /// Index 0 is the right side, 1 the left, as in the preset's commands.
    fn of(ports: &Ports) -> Result<Layout, String> {
        let s = |n: &str| {
            ports.sensors.iter().position(|p| p.name == n).ok_or_else(|| format!("the robot has no sensor `{n}`"))
        };
        let m = |n: &str| {
            ports.motors.iter().position(|p| p.name == n).ok_or_else(|| format!("the robot has no joint `{n}`"))
        };
        let both = |f: &dyn Fn(&str) -> Result<usize, String>, name: &str| -> Result<[usize; 2], String> {
            Ok([f(&format!("r_{name}"))?, f(&format!("l_{name}"))?])
        };
        Ok(Layout {
            force: both(&s, "force")?,
            cop_y: both(&s, "cop_y")?,
            knee_pos: both(&s, "knee_pos")?,
            roll: s("torso_roll")?,
            pitch: s("torso_pitch")?,
            hip_roll: both(&m, "hip_roll")?,
            ankle_roll: both(&m, "ankle_roll")?,
            hip_pitch: both(&m, "hip_pitch")?,
            knee: both(&m, "knee")?,
            ankle_pitch: both(&m, "ankle_pitch")?,
        })
    }
}

/// A move in progress.
#[derive(Clone, Copy, Debug)]
struct Move {
    from: f64,
    to: f64,
    start: f64,
    /// The controller neuron it came from (None: random).
    neuron: Option<u32>,
    /// The way the measure had to go when the move began (+1 up, -1 down).
    direction: i32,
    /// Cut short: the swing foot touched down during an extension.
    cut: bool,
}

impl Group {
    /// How the measure answers a positive increment: a shift to the left raises the CoP; an
    /// extension lowers the flexion.
    fn polarity(self) -> i32 {
        match self {
            Group::Shift => 1,
            Group::ExtendRight | Group::ExtendLeft => -1,
        }
    }
}

/// A buffered moment: what the controller saw and the group angle then.
#[derive(Clone, Debug)]
struct Entry {
    ctx: Context,
    angle: f64,
}

/// One controller's run-time state within a trial.
#[derive(Default)]
struct Run {
    moving: Option<Move>,
    buffer: Vec<Entry>,
    /// Reached its target in the current sub-step.
    reached: bool,
    /// Inactive since the last sub-step change, its buffer kept for a fall.
    pending: bool,
    /// The last increment it issued (0: none since its buffer was last emptied).
    last: i32,
    /// The controller neurons whose predictions it carried out since then.
    issued: Vec<u32>,
}

/// The motor group each controller drives.
fn group_of(controller: usize) -> Group {
    match controller {
        LEL => Group::ExtendRight,
        LER => Group::ExtendLeft,
        _ => Group::Shift,
    }
}

/// The 50 ms averages of a measure: the raw averages and their events, newest first.
#[derive(Clone, Default)]
struct History {
    raw: Vec<f64>,
    events: Vec<i64>,
}

/// Seed §3.2's feedback: every buffered moment's sensor neurons are linked to the motor neuron of
/// the *net* change of the group angle from that moment to `now` (not the increment that was
/// predicted then), and that link's weight moves by `fb`'s reward.
fn learn_buffer(controller: &mut Controller, buffer: &[Entry], now: f64, fb: Feedback) {
    for e in buffer {
        let net = (now - e.angle).round() as i32;
        controller.reinforce(&e.ctx, net, fb);
    }
}

/// The feedback a role's target gives for `avg`, its measure's average (seed Table 6): a CoP on
/// target earns +3, within `tolerance` of it +1, elsewhere nothing (no feedback at all); a leg put
/// down (`swing_loaded`) earns +3 fully extended, +1 otherwise, and nothing while it is in the air.
fn judge(role: &Role, avg: f64, tolerance: f64, swing_loaded: bool) -> Option<Feedback> {
    if role.group == Group::Shift {
        if role.target.contains(avg) {
            Some(Feedback::OnTarget)
        } else if role.target.near(avg, tolerance) {
            Some(Feedback::WithinTolerance)
        } else {
            None
        }
    } else if !swing_loaded {
        None
    } else if role.target.contains(avg) {
        Some(Feedback::OnTarget)
    } else {
        Some(Feedback::WithinTolerance)
    }
}

/// The largest biased random increment (units) for `role` at measure `avg`: `gain` counts per
/// unit of the distance from `avg` to the far edge of the target (one unit past the edge of a
/// half-open target), 1 to 99; 99 for the extension groups or with `gain` 0. A CoP just off its
/// target then gets a small correction, not a swing of up to 29°.
fn random_most(role: &Role, avg: f64, gain: f64) -> i32 {
    if role.group != Group::Shift || gain <= 0.0 {
        return MAX_INCREMENT;
    }
    let t = role.target;
    let far = if avg < t.lo {
        if t.hi.is_finite() { t.hi } else { t.lo + 1.0 }
    } else if t.lo.is_finite() {
        t.lo
    } else {
        t.hi - 1.0
    };
    let most = (gain * (far - avg).abs()).ceil();
    if most.is_finite() { (most as i32).clamp(1, MAX_INCREMENT) } else { MAX_INCREMENT }
}

/// The walk, one trial: plug into [`crate::robot::rollout::Rollout::run_with`].
pub struct Walk<'a, 'c, 'f> {
    settings: &'a Settings,
    controllers: &'a mut [Controller],
    preset: Preset<'c>,
    layout: Layout,
    rng: ChaCha8Rng,
    substep: SubStep,
    substep_start: f64,
    /// Steps completed; the trial's statistics.
    pub stats: TrialStats,
    /// Group angles (counts): shift, extension right, extension left.
    angle: [f64; 3],
    runs: Vec<Run>,
    ticks: u32,
    sums: [f64; MEASURES],
    counts: [u32; MEASURES],
    histories: [History; MEASURES],
    started: bool,
    /// After a leg is put down, its extension is held until the preset has lowered it.
    handover: [bool; 2],
    /// Why it stopped (for the log).
    pub end: &'static str,
    /// The control tick (s).
    control_dt: f64,
    /// Whether the swing foot has touched down in this sub-step 3b or 6b.
    touched: bool,
    /// Whether it carries weight now.
    swing_loaded: bool,
    /// When the lift of sub-step 2 or 5 began.
    lift_at: Option<f64>,
    /// The goals of the first tick: the robot circuit's posture, the base of every goal.
    base: Vec<f64>,
    /// Told the step count after every completed step.
    pub on_step: Option<&'f mut dyn FnMut(u32)>,
}

fn q(x: f64, step: f64, lo: i64, hi: i64) -> i64 {
    ((x / step).round() as i64).clamp(lo, hi)
}

impl<'a, 'c, 'f> Walk<'a, 'c, 'f> {
    /// A trial with these networks (one per name in [`CONTROLLERS`]), seeded by `seed`, on a
    /// robot with `ports` controlled every `control_dt` seconds.
    pub fn new(
        settings: &'a Settings,
        controllers: &'a mut [Controller],
        preset: Preset<'c>,
        ports: &Ports,
        control_dt: f64,
        seed: u64,
    ) -> Result<Walk<'a, 'c, 'f>, String> {
        if controllers.len() != CONTROLLERS.len() {
            return Err(format!("the walk needs {} controllers, not {}", CONTROLLERS.len(), controllers.len()));
        }
        let layout = Layout::of(ports)?;
        Ok(Walk {
            settings,
            controllers,
            preset,
            layout,
            rng: ChaCha8Rng::seed_from_u64(seed),
            substep: SubStep::ShiftLeft,
            substep_start: 0.0,
            stats: TrialStats { last_substep: SubStep::ShiftLeft.label().into(), ..TrialStats::default() },
            angle: [0.0; 3],
            runs: (0..CONTROLLERS.len()).map(|_| Run::default()).collect(),
            ticks: 0,
            sums: [0.0; MEASURES],
            counts: [0; MEASURES],
            histories: Default::default(),
            started: false,
            handover: [false; 2],
            end: "time",
            control_dt,
            base: Vec::new(),
            lift_at: None,
            touched: false,
            swing_loaded: false,
            on_step: None,
        })
    }

    /// The sub-step now running.
    pub fn substep(&self) -> SubStep {
        self.substep
    }

    /// Every measure from this tick's readings; `None` where it does not apply (a foot unloaded).
    fn measures(&self, r: &[f64]) -> [Option<f64>; MEASURES] {
        let l = &self.layout;
        let (fr, fl) = (r[l.force[0]], r[l.force[1]]);
        let (cr, cl) = (r[l.cop_y[0]], r[l.cop_y[1]]);
        // The whole robot's CoP left of the feet's midpoint (m), from the two feet's readings.
        let y = (fl + fr > LOADED).then(|| (fl * (HALF_STANCE + cl) + fr * (-HALF_STANCE + cr)) / (fl + fr));
        let flex = |k: usize| (r[l.knee_pos[k]] - 2.0 * self.settings.crouch) / 2.0 / COUNT;
        [
            y.map(|y| y / BETWEEN_UNIT),
            // Measured from a foot's centre: that foot's own CoP once it carries all the weight.
            y.map(|y| (y - HALF_STANCE) / FOOT_UNIT),
            y.map(|y| (y + HALF_STANCE) / FOOT_UNIT),
            Some(flex(0)),
            Some(flex(1)),
        ]
    }

    fn measure_index(m: Measure) -> usize {
        match m {
            Measure::Between => 0,
            Measure::LeftFoot => 1,
            Measure::RightFoot => 2,
            Measure::RightFlexion => 3,
            Measure::LeftFlexion => 4,
        }
    }

    fn group_index(g: Group) -> usize {
        match g {
            Group::Shift => 0,
            Group::ExtendRight => 1,
            Group::ExtendLeft => 2,
        }
    }

    /// The refresh: the window's averages become events.
    fn refresh_histories(&mut self) {
        let s = self.settings;
        for m in 0..MEASURES {
            if self.counts[m] == 0 {
                continue;
            }
            let avg = self.sums[m] / self.counts[m] as f64;
            let event = if m < 3 { q(avg, s.cop_step, -12, 12) } else { q(avg, s.flexion_step, -5, 30) };
            let h = &mut self.histories[m];
            h.raw.insert(0, avg);
            h.events.insert(0, event);
            h.raw.truncate(s.history);
            h.events.truncate(s.history);
            self.sums[m] = 0.0;
            self.counts[m] = 0;
        }
    }

    /// The average of a measure over its history (the seed's "average of the CoP sequence").
    fn average(&self, m: Measure) -> Option<f64> {
        let h = &self.histories[Self::measure_index(m)];
        (!h.raw.is_empty()).then(|| h.raw.iter().sum::<f64>() / h.raw.len() as f64)
    }

    /// The shift group's tilt direction: -1, 0, +1 (a dead band of 3 counts).
    fn tilt(&self) -> i64 {
        let w = self.angle[0];
        if w > 3.0 {
            1
        } else if w < -3.0 {
            -1
        } else {
            0
        }
    }

    fn context(&self, role: &Role) -> Context {
        let tilt = if role.group == Group::Shift { self.tilt() } else { 0 };
        Context {
            events: self.histories[Self::measure_index(role.measure)].events.clone(),
            tilt,
            target: role.target.id,
        }
    }

    /// Feedback for every buffered moment of controller `c`; the buffer is emptied.
    fn feedback(&mut self, c: usize, group: usize, fb: Feedback) {
        let now = self.angle[group];
        let buffer = std::mem::take(&mut self.runs[c].buffer);
        let issued = std::mem::take(&mut self.runs[c].issued);
        self.runs[c].last = 0;
        self.stats.rewards[match fb {
            Feedback::OnTarget => 0,
            Feedback::WithinTolerance => 1,
            Feedback::Fall => 2,
        }] += buffer.len() as u32;
        if self.settings.learn && self.settings.mode == Mode::Nnm {
            learn_buffer(&mut self.controllers[c], &buffer, now, fb);
            // A fall also counts against the predictions that were carried out: in a
            // deterministic simulation a move that leads to a fall would otherwise be chosen
            // again and again, its net-change sibling taking the penalty instead.
            if fb == Feedback::Fall {
                for n in issued {
                    self.controllers[c].adjust(n, fb);
                }
            }
        }
    }

    /// A random increment (units): toward the target, 1 to `most` units, for the NNM and the
    /// biased baseline; 1 to 99 units either way for the `random` baseline.
    fn random_increment(&mut self, direction: i32, most: i32) -> i32 {
        match self.settings.mode {
            Mode::Random => {
                let size = 1 + (self.rng.next_u64() % MAX_INCREMENT as u64) as i32;
                if self.rng.next_u64().is_multiple_of(2) { size } else { -size }
            }
            _ => direction * (1 + (self.rng.next_u64() % most.clamp(1, MAX_INCREMENT) as u64) as i32),
        }
    }

    /// The group angles at time `t`, with the moves in progress.
    fn step_moves(&mut self, t: f64) {
        let roles = roles(self.substep, self.settings.full_extension);
        for role in &roles {
            let g = Self::group_index(role.group);
            if let Some(m) = self.runs[role.controller].moving {
                let f = ((t - m.start) / self.settings.move_time).clamp(0.0, 1.0);
                self.angle[g] = m.from + (m.to - m.from) * f;
            }
        }
    }

    fn judge(&self, role: &Role, avg: f64) -> Option<Feedback> {
        judge(role, avg, self.settings.tolerance, self.swing_loaded)
    }

    /// The 50 ms work of each active controller.
    fn refresh_controllers(&mut self, t: f64) {
        let s = self.settings;
        for role in roles(self.substep, s.full_extension) {
            let c = role.controller;
            let g = Self::group_index(role.group);
            let Some(avg) = self.average(role.measure) else { continue };
            let ctx = self.context(&role);
            self.runs[c].buffer.push(Entry { ctx: ctx.clone(), angle: self.angle[g] });
            if self.runs[c].buffer.len() > BUFFER {
                self.runs[c].buffer.remove(0);
            }
            if let Some(m) = self.runs[c].moving {
                let overshot = m.cut || (m.direction != 0 && role.target.direction(avg) == -m.direction);
                let h = &self.histories[Self::measure_index(role.measure)].raw;
                let still = h.len() >= 2 && (h[0] - h[1]).abs() < s.settle_cop;
                let done = t >= m.start + s.move_time;
                if overshot && !done {
                    // The target is overshot: the rest of the move is cancelled (seed §4.1).
                    self.angle[g] = self.angle[g].round();
                }
                if overshot || (done && still) || t >= m.start + s.move_time + s.settle_time {
                    self.runs[c].moving = None;
                    if let Some(n) = m.neuron
                        && s.learn
                        && s.mode == Mode::Nnm
                    {
                        if overshot {
                            self.controllers[c].flag(n, true);
                        } else if !role.target.contains(avg) {
                            self.controllers[c].flag(n, false);
                        }
                    }
                    if let Some(fb) = self.judge(&role, avg) {
                        self.feedback(c, g, fb);
                        self.runs[c].reached |= fb == Feedback::OnTarget;
                    }
                }
                continue;
            }
            if let Some(fb) = self.judge(&role, avg)
                && (fb == Feedback::OnTarget || role.group != Group::Shift)
            {
                // Idle on target: no move needed; what brought it here is rewarded.
                self.feedback(c, g, fb);
                self.runs[c].reached = true;
                continue;
            }
            if s.mode == Mode::None {
                continue;
            }
            let direction = role.target.direction(avg);
            // Off target a move is needed: `predict` never answers "hold still".
            let predicted =
                (s.mode == Mode::Nnm).then(|| self.controllers[c].predict(&ctx, s.threshold, s.backoff)).flatten();
            let (inc, neuron) = match predicted {
                Some(p) => {
                    self.stats.predictions += 1;
                    (p.increment, Some(p.controller))
                }
                _ => {
                    self.stats.random += 1;
                    let most = random_most(&role, avg, s.random_gain);
                    (self.random_increment(direction * role.group.polarity(), most), None)
                }
            };
            let b = &self.controllers[c].boundary;
            let inc = b.saturate(self.angle[g].round() as i32, inc);
            if inc == 0 {
                continue;
            }
            let from = self.angle[g];
            self.runs[c].moving =
                Some(Move { from, to: from.round() + inc as f64, start: t, neuron, direction, cut: false });
            self.runs[c].last = inc;
            if let Some(n) = neuron {
                self.runs[c].issued.push(n);
            }
        }
    }

    /// Moves to the next sub-step: the preset commands change, steps are counted.
    fn advance(&mut self, t: f64, readings: &[f64]) {
        use SubStep::*;
        let done = self.substep;
        let [mut lift_r, mut lift_l, mut swing] = self.preset.commands();
        match done {
            DownRight | DownLeft => {
                let side = if done == DownRight { 0 } else { 1 };
                if self.touched || readings[self.layout.force[side]] > LOADED {
                    self.stats.steps += 1;
                    if let Some(f) = self.on_step.as_deref_mut() {
                        f(self.stats.steps);
                    }
                }
                if side == 0 {
                    lift_r = 0.0;
                } else {
                    lift_l = 0.0;
                }
                self.handover[side] = true;
            }
            _ => {}
        }
        let next = done.next();
        match next {
            TiltRight => swing = 1.0,
            TiltLeft => swing = -1.0,
            _ => {}
        }
        self.lift_at = None;
        self.touched = false;
        self.preset.command(lift_r, lift_l, swing);
        // Controllers that stay active carry on. Those that stop drop their move but keep their
        // buffer through the next sub-step: a fall then is their doing as much as the new ones'.
        let staying: Vec<usize> = roles(next, self.settings.full_extension).iter().map(|r| r.controller).collect();
        for (c, run) in self.runs.iter_mut().enumerate() {
            run.reached = false;
            if staying.contains(&c) {
                if run.pending {
                    run.buffer.clear();
                    run.issued.clear();
                }
                run.pending = false;
            } else {
                run.moving = None;
                if run.pending {
                    run.buffer.clear();
                    run.issued.clear();
                }
                run.pending = true;
            }
        }
        self.substep = next;
        self.substep_start = t;
        self.stats.last_substep = next.label().into();
    }

    /// Sub-steps 2 and 5 lift the foot once the weight is on the other one (the single-support
    /// controller's target reached), or when that takes longer than the timeout.
    fn start_lift(&mut self, t: f64) {
        let side = match self.substep {
            SubStep::LiftRight => 0,
            SubStep::LiftLeft => 1,
            _ => return,
        };
        let c = if side == 0 { SSL } else { SSR };
        if self.lift_at.is_none() && (self.runs[c].reached || t - self.substep_start >= self.settings.timeout) {
            if !self.runs[c].reached {
                self.stats.timeouts += 1;
            }
            let [mut r, mut l, swing] = self.preset.commands();
            if side == 0 {
                r = 1.0;
            } else {
                l = 1.0;
            }
            self.preset.command(r, l, swing);
            self.lift_at = Some(t);
        }
    }

    fn substep_done(&self, t: f64) -> bool {
        let s = self.settings;
        let elapsed = t - self.substep_start;
        if matches!(self.substep, SubStep::LiftRight | SubStep::LiftLeft) {
            return self.lift_at.is_some_and(|t0| t - t0 >= s.preset_time);
        }
        if self.substep.preset_driven() {
            return elapsed >= s.preset_time;
        }
        let first = roles(self.substep, s.full_extension)[0].controller;
        let down = !matches!(self.substep, SubStep::DownRight | SubStep::DownLeft) || self.touched;
        (self.runs[first].reached && down) || elapsed >= s.timeout
    }

    /// A fall: every active controller's buffer is penalised, and the support controllers'
    /// angle boundaries exclude the extreme angle of their history when the biped fell the way
    /// that angle pushes it.
    fn fall(&mut self, roll: f64) {
        self.stats.fell = true;
        self.end = "fall";
        for c in 0..self.runs.len() {
            if self.runs[c].buffer.is_empty() {
                continue;
            }
            let group = group_of(c);
            let g = Self::group_index(group);
            if group == Group::Shift && self.settings.learn && self.settings.mode == Mode::Nnm {
                let extreme = self.runs[c]
                    .buffer
                    .iter()
                    .map(|e| e.angle)
                    .chain([self.angle[g]])
                    .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                    .unwrap_or(0.0)
                    .round() as i32;
                // A positive shift pushes the weight left; falling left rolls the torso negative.
                // The extreme angle is blamed when the controller's last move went that way.
                let fell_left = roll < 0.0;
                let last = self.runs[c].last;
                if extreme != 0 && (extreme > 0) == fell_left && (last > 0) == (extreme > 0) && last != 0 {
                    self.controllers[c].boundary.exclude(extreme);
                }
            }
            self.feedback(c, g, Feedback::Fall);
        }
    }

    /// Writes the preset's goals plus the group angles into `goals`.
    fn write_goals(&mut self, t: f64, goals: &mut [f64]) {
        // The loop keeps one goal vector: every goal is rewritten from its base each tick.
        if self.base.is_empty() {
            self.base = goals.to_vec();
        }
        goals.copy_from_slice(&self.base);
        self.preset.goals(t, goals);
        let l = &self.layout;
        let w = self.angle[0] * COUNT;
        for k in 0..2 {
            goals[l.hip_roll[k]] -= w;
            goals[l.ankle_roll[k]] += w;
            // An extension undoes at most the lift that is there.
            let lifted = self.settings.lift * self.preset.lifted(k);
            let e = (self.angle[1 + k] * COUNT).clamp(0.0, lifted.max(0.0));
            goals[l.hip_pitch[k]] += e;
            goals[l.knee[k]] -= 2.0 * e;
            goals[l.ankle_pitch[k]] += e;
            if self.handover[k] && lifted < 0.5 * COUNT {
                self.angle[1 + k] = 0.0;
                self.handover[k] = false;
            }
        }
    }
}

impl TickHook for Walk<'_, '_, '_> {
    fn tick(&mut self, view: &TickView<'_>, goals: &mut [f64]) -> bool {
        let t = view.t;
        let r = view.readings;
        let s = self.settings;
        self.stats.sim_time = t;
        let roll = r[self.layout.roll];
        let pitch = r[self.layout.pitch];
        let limit = s.fall_tilt_deg.to_radians();
        if view.fallen || roll.abs() > limit || pitch.abs() > limit || !roll.is_finite() || !pitch.is_finite() {
            self.fall(roll);
            return false;
        }
        let swing = match self.substep {
            SubStep::DownRight => Some(0),
            SubStep::DownLeft => Some(1),
            _ => None,
        };
        self.swing_loaded = swing.is_some_and(|k| r[self.layout.force[k]] > LOADED);
        if let Some(k) = swing
            && self.swing_loaded
            && !self.touched
        {
            self.touched = true;
            // The foot is down: the extension in progress stops where it is (the touch-down is
            // the extension controller's target, polled every tick like the pads).
            let le = if k == 0 { LEL } else { LER };
            if let Some(m) = self.runs[le].moving.as_mut() {
                let here = self.angle[1 + k].round();
                m.to = here;
                m.from = here;
                m.cut = true;
                self.angle[1 + k] = here;
            }
        }
        for (k, m) in self.measures(r).into_iter().enumerate() {
            if let Some(v) = m
                && v.is_finite()
            {
                self.sums[k] += v;
                self.counts[k] += 1;
            }
        }
        self.ticks += 1;
        if !self.started && t >= s.settle_start {
            self.started = true;
            self.substep_start = t;
        }
        if self.ticks.is_multiple_of(TICKS_PER_REFRESH) {
            self.refresh_histories();
            if self.started {
                self.refresh_controllers(t);
                self.start_lift(t);
                if self.substep_done(t) {
                    if !self.substep.preset_driven()
                        && !self.runs[roles(self.substep, s.full_extension)[0].controller].reached
                    {
                        self.stats.timeouts += 1;
                    }
                    self.advance(t, r);
                    if self.stats.steps >= s.steps {
                        self.end = "steps";
                        self.write_goals(t, goals);
                        return false;
                    }
                }
            }
        }
        self.step_moves(t);
        self.write_goals(t, goals);
        if self.preset.advance(t, t + self.control_dt).is_err() {
            self.end = "preset diverged";
            return false;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycle_runs_through_the_seeds_ten_sub_steps() {
        let mut s = SubStep::ShiftLeft;
        let mut labels = Vec::new();
        for _ in 0..10 {
            labels.push(s.label());
            s = s.next();
        }
        assert_eq!(labels, ["1/7", "2", "2b", "3", "3b", "4", "5", "5b", "6", "6b"]);
        assert_eq!(s, SubStep::ShiftLeft, "sub-step 7 is sub-step 1 again");
    }

    #[test]
    fn each_sub_step_has_the_controllers_and_targets_of_table_7() {
        use SubStep::*;
        let name = |r: &Role| CONTROLLERS[r.controller];
        let shown = |s: SubStep| -> Vec<(&str, f64, f64)> {
            roles(s, 8.0).iter().map(|r| (name(r), r.target.lo, r.target.hi)).collect()
        };
        assert_eq!(shown(ShiftLeft), [("double_support", 1.0, 2.0)]);
        assert_eq!(shown(LiftRight), [("single_support_left", 0.0, INF)]);
        assert_eq!(shown(HoldRight), [("single_support_left", -1.0, 0.0)]);
        assert_eq!(shown(TiltRight), [("single_support_left", -1.0, 0.0)]);
        assert_eq!(shown(DownRight), [("extension_left", -INF, 8.0), ("single_support_left", -1.0, 1.0)]);
        assert_eq!(shown(ShiftRight), [("double_support", -2.0, -1.0)]);
        assert_eq!(shown(LiftLeft), [("single_support_right", -INF, 0.0)]);
        assert_eq!(shown(HoldLeft), [("single_support_right", 0.0, 1.0)]);
        assert_eq!(shown(TiltLeft), [("single_support_right", 0.0, 1.0)]);
        assert_eq!(shown(DownLeft), [("extension_right", -INF, 8.0), ("single_support_right", -1.0, 1.0)]);
        // The extension controllers drive the leg that was lifted: the right one in 3b.
        assert_eq!(roles(DownRight, 8.0)[0].group, Group::ExtendRight);
        assert_eq!(roles(DownLeft, 8.0)[0].group, Group::ExtendLeft);
        // The same target in 2b and 3 is one target neuron; 1/7 and 4 are two.
        assert_eq!(roles(HoldRight, 8.0)[0].target.id, roles(TiltRight, 8.0)[0].target.id);
        assert_ne!(roles(ShiftLeft, 8.0)[0].target.id, roles(ShiftRight, 8.0)[0].target.id);
    }

    #[test]
    fn targets_say_which_way_to_go() {
        let t = Target { lo: 1.0, hi: 2.0, id: 0 };
        assert_eq!((t.direction(0.0), t.direction(1.5), t.direction(3.0)), (1, 0, -1));
        assert!(t.near(0.6, 0.5) && !t.near(0.4, 0.5) && t.near(2.5, 0.5));
        let up = Target { lo: 0.0, hi: INF, id: 0 };
        assert_eq!((up.direction(-0.1), up.direction(9.0)), (1, 0));
        // A shift increment raises the CoP (to the left), an extension lowers the flexion.
        assert_eq!(Group::Shift.polarity(), 1);
        assert_eq!(Group::ExtendRight.polarity(), -1);
    }

    #[test]
    fn a_random_shift_is_bounded_by_the_distance_to_the_targets_far_edge() {
        let shift = |target| Role { controller: DS, measure: Measure::Between, group: Group::Shift, target };
        let between = shift(Target { lo: 1.0, hi: 2.0, id: 0 });
        // From 0.5 to the far edge 2.0: 1.5 units, 45 counts; from -1.8, 3.8 units, capped at 99.
        assert_eq!(random_most(&between, 0.5, 30.0), 45);
        assert_eq!(random_most(&between, -1.8, 30.0), 99);
        assert_eq!(random_most(&between, 2.1, 30.0), 33);
        // A half-open target counts one unit past its edge: just below "≥ 0", 1.02 units.
        assert_eq!(random_most(&shift(Target { lo: 0.0, hi: INF, id: 0 }), -0.02, 30.0), 31);
        assert_eq!(random_most(&shift(Target { lo: -INF, hi: 0.0, id: 0 }), 0.5, 30.0), 45);
        // Never below one unit; the full range without a gain, and always for an extension.
        assert_eq!(random_most(&between, 0.999_999, 1e-3), 1);
        assert_eq!(random_most(&between, 0.5, 0.0), 99);
        let ext = Role { group: Group::ExtendLeft, ..between };
        assert_eq!(random_most(&ext, 0.5, 30.0), 99);
    }

    #[test]
    fn feedback_links_each_moment_to_the_net_angle_change_since_then() {
        use crate::nnm::controller::Boundary;
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        let at =
            |events: &[i64], angle: f64| Entry { ctx: Context { events: events.to_vec(), tilt: 0, target: 0 }, angle };
        // Moments at group angles 0, 10 and 25; the angle is 40 when the target is reached.
        let buffer = [at(&[1], 0.0), at(&[2, 1], 10.0), at(&[3, 2, 1], 25.0)];
        learn_buffer(&mut c, &buffer, 40.0, Feedback::OnTarget);
        assert_eq!(c.weight(&buffer[0].ctx, 40), Some(3), "0 -> 40: +40");
        assert_eq!(c.weight(&buffer[1].ctx, 30), Some(3), "10 -> 40: +30");
        assert_eq!(c.weight(&buffer[2].ctx, 15), Some(3), "25 -> 40: +15");
        assert_eq!(c.weight(&buffer[2].ctx, 40), None, "not the first moment's change");
        // The next prediction from the newest moment is its net change.
        assert_eq!(c.predict(&buffer[2].ctx, 0, false).map(|p| p.increment), Some(15));
        // A fall moves the same links by -2; within tolerance by +1.
        learn_buffer(&mut c, &buffer[2..], 40.0, Feedback::Fall);
        assert_eq!(c.weight(&buffer[2].ctx, 15), Some(1));
        learn_buffer(&mut c, &buffer[2..], 40.0, Feedback::WithinTolerance);
        assert_eq!(c.weight(&buffer[2].ctx, 15), Some(2));
    }

    #[test]
    fn feedback_comes_only_on_the_target_within_the_tolerance_or_a_leg_put_down() {
        use SubStep::*;
        let shift = roles(ShiftLeft, 8.0)[0];
        assert_eq!((shift.target.lo, shift.target.hi), (1.0, 2.0));
        assert_eq!(judge(&shift, 1.5, 0.5, false), Some(Feedback::OnTarget));
        assert_eq!(judge(&shift, 2.0, 0.5, false), Some(Feedback::OnTarget));
        assert_eq!(judge(&shift, 0.6, 0.5, false), Some(Feedback::WithinTolerance));
        assert_eq!(judge(&shift, 2.4, 0.5, false), Some(Feedback::WithinTolerance));
        assert_eq!(judge(&shift, 0.4, 0.5, false), None, "no feedback off target");
        assert_eq!(judge(&shift, -1.5, 0.5, true), None);
        let ext = roles(DownRight, 8.0)[0];
        assert_eq!(judge(&ext, 3.0, 0.5, false), None, "no feedback while the foot is in the air");
        assert_eq!(judge(&ext, 3.0, 0.5, true), Some(Feedback::OnTarget));
        assert_eq!(judge(&ext, 12.0, 0.5, true), Some(Feedback::WithinTolerance));
    }

    #[test]
    fn an_increment_unit_is_one_ax12_count() {
        assert!((COUNT * 1023.0 - 300f64.to_radians()).abs() < 1e-12);
        assert!((99.0 * COUNT - 0.5067).abs() < 1e-3, "±99 units are ±29°");
    }
}
