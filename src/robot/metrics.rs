//! Gait metrics of a robot run, accumulated once per physics step.
//!
//! The robot loop builds [`Accumulator::new`] from the state at the start of the run, calls
//! [`Accumulator::push`] after every physics step (1 kHz) and [`Accumulator::finish`] at the end.
//! The metrics are the usual ones for a simulated biped walk (survival, progress, posture, balance
//! margin, energy, actuator realism), reported together because an optimiser exploits any single
//! one.
//!
//! # The interval
//!
//! The first tick given to [`Accumulator::new`] is the reference: its time `t₀`, base position,
//! torso yaw and foot contacts. It is a state, not a step, so it enters the point-wise metrics
//! (fall, tilt maximum, CoP margin) but none of the time integrals; every pushed tick stands for
//! the step `(t − dt, t]` that ended at its `t`. If the first tick is unusable (see *Bad input*)
//! the first usable pushed tick becomes the reference instead.
//!
//! **Fall** (*survival*): the first tick where `torso_tilt > fall_tilt_deg` or the base height
//! `z < fall_height_frac × standing_height`. The defaults of [`MetricsConfig::new`] (45°, 0.5) sit
//! inside the usual ranges (30–60°, 0.5–0.7); the third usual criterion, a non-foot link touching
//! the ground, needs contact data the tick does not carry. `fell` says whether it
//! happened, `time_to_fall_s = t_fall − t₀` when. The fall tick is the last one counted: every
//! metric below covers `[t₀, t_fall]` (or `[t₀, t_end]` without a fall), later ticks are ignored,
//! and `duration_s` is the length of that interval.
//!
//! **Progress**: `distance_m` is the base displacement in the horizontal plane
//! projected on the initial heading, the unit vector at the torso yaw of the reference tick;
//! walking backwards gives a negative distance. `lateral_drift_m` is the displacement along the
//! heading turned 90° anticlockwise, so drift to the robot's left is positive (the world is z-up).
//! `steps` counts touch-downs: a foot's normal force rising above `contact_threshold_n` after it
//! has been at or below it for at least `min_swing_s`, measured from the first tick below to the
//! tick above. The contact present at `t₀` is not a step; a foot in the air at `t₀` has been in
//! swing since `t₀`.
//!
//! **Posture**: `torso_roll_rms_deg` and `torso_pitch_rms_deg` are
//! `√(Σ φ²·dt / Σ dt)` over the pushed ticks, in degrees; `torso_tilt_max_deg` is the largest
//! `torso_tilt`.
//!
//! **Balance margin**: a tick's margin is [`support_margin`]`(cop, `
//! [`convex_hull`]`(support))`, the CoP's signed distance inside the support polygon: the soles
//! of the feet on the ground (the stance foot's sole in single support, the hull of both in
//! double support), positive inside, negative outside. `cop_margin_min_m` is its minimum over the
//! ticks that have a CoP and a support polygon, `cop_margin_p5_m` its 5th percentile (nearest
//! rank) over the same ticks: the minimum is one moment, the percentile says how close to an edge
//! the CoP runs for the worst 5 % of the time. Both are `None` if no tick qualified.
//!
//! **Energy**: `energy_j = ∫ Σⱼ |τⱼ·ωⱼ| dt`, the mechanical work with negative work
//! counted as spent (servos do not recover it); `cost_of_transport = energy / (mass·g·distance)`
//! when `distance > 0.01 m`, otherwise `None` since the ratio blows up for a robot that stands.
//!
//! **Actuator realism**: `torque_saturation_s` is the time during which at least one
//! motor has `|τ| ≥ 0.99 × limit`; two motors saturated at once count once.
//!
//! # Bad input
//!
//! A tick with any non-finite number, a non-positive `dt` (pushed ticks), torque, velocity and
//! limit slices of different lengths, or a different number of feet from the reference tick is
//! skipped whole and counted in `skipped_ticks`; so is a tick whose finite but huge values would
//! overflow an accumulated sum. The result therefore never holds a NaN or infinity, which JSON
//! would otherwise turn into a silent `null`.

use super::percentile::Percentile;
use serde::Serialize;

/// Touch-down and swing times are differences of tick times that are themselves sums or products
/// of `dt` in floating point: a swing of exactly `min_swing_s` must not be lost to rounding.
const TIME_EPS: f64 = 1e-9;

/// Torque at or above this fraction of the limit counts as saturated: at 99 % a servo has no
/// reserve left, while exact equality would miss a limit reached only up to rounding.
const SATURATION_FRACTION: f64 = 0.99;

/// Points closer to a line than this fraction of their distances from its origin count as on it,
/// so that pads rotated by the foot's yaw, collinear up to rounding, are not kept as hull corners.
const COLLINEAR_REL: f64 = 1e-12;

/// The percentile of the CoP margin reported beside its minimum: low enough to show the CoP near an
/// edge, high enough not to be one moment's contact chatter.
const MARGIN_PERCENTILE: u64 = 5;

/// Below this distance (m) the cost of transport is not reported: the ratio blows up as d → 0.
const MIN_COT_DISTANCE: f64 = 0.01;

/// What the loop knows after one physics step.
#[derive(Clone, Copy, Debug)]
pub struct Tick<'a> {
    /// Time at the end of the step (s).
    pub t: f64,
    /// Physics step (s).
    pub dt: f64,
    /// Root link (pelvis/torso) position, world (m).
    pub base: [f64; 3],
    /// Torso roll, pitch, yaw (rad).
    pub torso_rpy: [f64; 3],
    /// Angle between the torso's up axis and world up (rad).
    pub torso_tilt: f64,
    /// Servo torque applied per motor (N·m).
    pub joint_torque: &'a [f64],
    /// Joint angular velocity per motor (rad/s), same order as `joint_torque`.
    pub joint_vel: &'a [f64],
    /// Per-motor torque limit (N·m), same order.
    pub torque_limit: &'a [f64],
    /// Total normal force per foot (N), e.g. `[left, right]`, in the same order on every tick.
    pub foot_force: &'a [f64],
    /// Overall centre of pressure, world x, y (m); `None` when nothing touches the ground.
    pub cop: Option<[f64; 2]>,
    /// World x, y of the outline of every foot in contact (m); the support polygon is their
    /// convex hull.
    pub support: &'a [[f64; 2]],
}

/// Thresholds and constants of the metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsConfig {
    /// Total robot mass (kg), for the cost of transport.
    pub mass: f64,
    /// Root link height at t = 0 (m), the reference of the height fall criterion.
    pub standing_height: f64,
    /// Torso tilt beyond which the robot has fallen (degrees).
    pub fall_tilt_deg: f64,
    /// The robot has fallen when the root is lower than this fraction of `standing_height`.
    pub fall_height_frac: f64,
    /// A foot is in contact when its normal force exceeds this (N).
    pub contact_threshold_n: f64,
    /// A foot must have been unloaded this long (s) for its next contact to count as a step.
    pub min_swing_s: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
}

impl MetricsConfig {
    /// The defaults for a robot of `mass` (kg) whose root stands at `standing_height` (m): fall at
    /// 45° tilt or half height, contact above 5 % of body weight, swings of at least 50 ms.
    pub fn new(mass: f64, standing_height: f64) -> Self {
        let gravity = 9.81;
        MetricsConfig {
            mass,
            standing_height,
            fall_tilt_deg: 45.0,
            fall_height_frac: 0.5,
            // 5 % of body weight: well above contact-solver noise, well below a foot's share of
            // the weight in double support.
            contact_threshold_n: 0.05 * mass * gravity,
            min_swing_s: 0.05,
            gravity,
        }
    }

    fn has_fallen(&self, tick: &Tick) -> bool {
        tick.torso_tilt > self.fall_tilt_deg.to_radians() || tick.base[2] < self.fall_height_frac * self.standing_height
    }
}

/// The gait metrics of a run; see the module docs for each definition.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Whether the robot fell.
    pub fell: bool,
    /// Time from the start to the fall (s); `None` without a fall.
    pub time_to_fall_s: Option<f64>,
    /// Base displacement along the initial heading (m).
    pub distance_m: f64,
    /// Base displacement perpendicular to the initial heading, left positive (m).
    pub lateral_drift_m: f64,
    /// Foot touch-downs.
    pub steps: u32,
    /// Time-weighted RMS torso roll (degrees).
    pub torso_roll_rms_deg: f64,
    /// Time-weighted RMS torso pitch (degrees).
    pub torso_pitch_rms_deg: f64,
    /// Largest torso tilt from vertical (degrees).
    pub torso_tilt_max_deg: f64,
    /// Smallest signed distance of the CoP inside the support polygon, the soles on the ground
    /// (m), negative outside; `None` if there never was a CoP with support.
    pub cop_margin_min_m: Option<f64>,
    /// The 5th percentile of that distance over the ticks (m).
    pub cop_margin_p5_m: Option<f64>,
    /// Mechanical work of the motors, ∫Σ|τ·ω| dt (J).
    pub energy_j: f64,
    /// energy / (m·g·distance); `None` for a distance of 1 cm or less.
    pub cost_of_transport: Option<f64>,
    /// Time during which any motor was at 99 % of its torque limit or more (s).
    pub torque_saturation_s: f64,
    /// Length of the interval the metrics cover: to the fall, or the whole run (s).
    pub duration_s: f64,
    /// Ticks ignored because of non-finite or inconsistent values.
    pub skipped_ticks: u32,
}

impl Metrics {
    /// Pretty-printed JSON, keys named as the fields, absent options as `null`.
    pub fn to_json(&self) -> String {
        match serde_json::to_string_pretty(self) {
            Ok(s) => s,
            // Unreachable for this struct (plain numbers and options, no maps), but a caller
            // writing a report file should still get valid JSON that says what went wrong.
            Err(e) => format!("{{\"error\": {}}}", serde_json::Value::String(e.to_string())),
        }
    }

    /// An aligned two-column summary with units, for the terminal.
    pub fn table(&self) -> String {
        // An absent value is a bare "-": a unit after it would read as a quantity.
        fn opt(v: Option<f64>, decimals: usize, unit: &str) -> (String, &str) {
            v.map_or_else(|| ("-".to_string(), ""), |x| (format!("{x:.decimals$}"), unit))
        }
        let (fall, fall_unit) = opt(self.time_to_fall_s, 3, "s");
        let (margin, margin_unit) = opt(self.cop_margin_min_m, 4, "m");
        let (p5, p5_unit) = opt(self.cop_margin_p5_m, 4, "m");
        let (cot, _) = opt(self.cost_of_transport, 3, "");
        let rows: [(&str, String, &str); 15] = [
            ("fell", if self.fell { "yes" } else { "no" }.to_string(), ""),
            ("time to fall", fall, fall_unit),
            ("duration", format!("{:.3}", self.duration_s), "s"),
            ("distance", format!("{:.3}", self.distance_m), "m"),
            ("lateral drift", format!("{:.3}", self.lateral_drift_m), "m"),
            ("steps", self.steps.to_string(), ""),
            ("torso roll RMS", format!("{:.2}", self.torso_roll_rms_deg), "deg"),
            ("torso pitch RMS", format!("{:.2}", self.torso_pitch_rms_deg), "deg"),
            ("torso tilt max", format!("{:.2}", self.torso_tilt_max_deg), "deg"),
            ("CoP margin min", margin, margin_unit),
            ("CoP margin p5", p5, p5_unit),
            ("energy", format!("{:.3}", self.energy_j), "J"),
            ("cost of transport", cot, ""),
            ("torque saturation", format!("{:.3}", self.torque_saturation_s), "s"),
            ("skipped ticks", self.skipped_ticks.to_string(), ""),
        ];
        let label_w = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
        let value_w = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0);
        let mut out = String::new();
        for (label, value, unit) in rows {
            // Values right-aligned so that decimal points of equal precision line up.
            let line = format!("{label:<label_w$}  {value:>value_w$} {unit}");
            out.push_str(line.trim_end());
            out.push('\n');
        }
        out
    }
}

/// The reference state of the run.
#[derive(Clone, Copy, Debug)]
struct Start {
    t: f64,
    base: [f64; 2],
    /// Unit vector of the initial heading (cos yaw, sin yaw).
    heading: [f64; 2],
}

/// Contact state of one foot.
#[derive(Clone, Copy, Debug)]
struct Foot {
    loaded: bool,
    /// Time of the first unloaded tick of the current swing (meaningful while unloaded).
    unloaded_since: f64,
}

/// The accumulated numbers, kept together so that a tick can be tried on a copy and committed
/// only if everything stays finite.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    /// Time of the last counted tick.
    t_end: f64,
    /// Horizontal base position at the last counted tick.
    base: [f64; 2],
    /// Σ dt over pushed ticks: the weight of the RMS.
    weight: f64,
    roll2: f64,
    pitch2: f64,
    /// Largest tilt (rad).
    tilt_max: f64,
    cop_min: Option<f64>,
    /// The margin of the last observed tick, if it had one.
    margin: Option<f64>,
    energy: f64,
    saturated: f64,
}

impl Sums {
    fn is_finite(&self) -> bool {
        [self.t_end, self.base[0], self.base[1], self.weight, self.roll2, self.pitch2, self.tilt_max]
            .iter()
            .chain([self.energy, self.saturated].iter())
            .chain(self.cop_min.iter())
            .chain(self.margin.iter())
            .all(|x| x.is_finite())
    }

    /// Folds in the point-wise quantities of a tick: time, position, tilt and CoP margin.
    fn observe(&mut self, tick: &Tick) {
        self.t_end = tick.t;
        self.base = [tick.base[0], tick.base[1]];
        self.tilt_max = self.tilt_max.max(tick.torso_tilt);
        self.margin = None;
        if let Some(cop) = tick.cop
            && !tick.support.is_empty()
        {
            let m = support_margin(cop, &convex_hull(tick.support));
            self.cop_min = Some(self.cop_min.map_or(m, |c| c.min(m)));
            self.margin = Some(m);
        }
    }

    /// Folds in the step `(t − dt, t]` that the tick ends.
    fn integrate(&mut self, tick: &Tick) {
        let dt = tick.dt;
        self.weight += dt;
        self.roll2 += tick.torso_rpy[0] * tick.torso_rpy[0] * dt;
        self.pitch2 += tick.torso_rpy[1] * tick.torso_rpy[1] * dt;
        let power: f64 = tick.joint_torque.iter().zip(tick.joint_vel).map(|(tau, w)| (tau * w).abs()).sum();
        self.energy += power * dt;
        let saturated = tick
            .joint_torque
            .iter()
            .zip(tick.torque_limit)
            .any(|(tau, limit)| tau.abs() >= SATURATION_FRACTION * limit);
        if saturated {
            self.saturated += dt;
        }
    }
}

/// Accumulates [`Metrics`] over a run, one [`Tick`] per physics step.
#[derive(Clone, Debug)]
pub struct Accumulator {
    cfg: MetricsConfig,
    /// `None` until a usable tick has been seen.
    start: Option<Start>,
    sums: Sums,
    feet: Vec<Foot>,
    steps: u32,
    /// Time of the fall tick; once set, nothing more is counted.
    fall_t: Option<f64>,
    skipped: u32,
    /// Every counted tick's CoP margin, for its low percentile.
    margins: Percentile,
}

impl Accumulator {
    /// Starts a run at `first`, the state at t = 0: it fixes the start position, the heading
    /// (torso yaw), the feet already in contact and the number of feet. A `first` tick with a
    /// non-finite value is counted as skipped and the first usable [`push`](Self::push)ed tick
    /// takes its place.
    pub fn new(cfg: MetricsConfig, first: &Tick) -> Self {
        let mut acc = Accumulator {
            cfg,
            start: None,
            sums: Sums::default(),
            feet: Vec::new(),
            steps: 0,
            fall_t: None,
            skipped: 0,
            margins: Percentile::new(MARGIN_PERCENTILE),
        };
        acc.begin(first);
        acc
    }

    /// Whether the robot has fallen; from then on [`push`](Self::push) ignores its ticks, so the
    /// loop may stop early.
    pub fn fell(&self) -> bool {
        self.fall_t.is_some()
    }

    /// Counts the physics step that ended at `tick.t`.
    pub fn push(&mut self, tick: &Tick) {
        if self.fall_t.is_some() {
            // Everything is measured up to the fall: what the body does on the ground is noise.
            return;
        }
        if self.start.is_none() {
            self.begin(tick);
            return;
        }
        if !is_usable(tick, Some(self.feet.len())) || tick.dt <= 0.0 {
            self.skipped = self.skipped.saturating_add(1);
            return;
        }
        let mut sums = self.sums;
        sums.observe(tick);
        sums.integrate(tick);
        if !sums.is_finite() {
            // Finite inputs whose products overflow: dropping the tick keeps the rest meaningful.
            self.skipped = self.skipped.saturating_add(1);
            return;
        }
        self.sums = sums;
        if let Some(m) = sums.margin {
            self.margins.push(m);
        }
        self.count_touchdowns(tick);
        if self.cfg.has_fallen(tick) {
            self.fall_t = Some(tick.t);
        }
    }

    /// The metrics so far.
    pub fn finish(&self) -> Metrics {
        let Some(start) = self.start else {
            // Not a single usable tick: report an empty run rather than invent numbers.
            return Metrics {
                fell: false,
                time_to_fall_s: None,
                distance_m: 0.0,
                lateral_drift_m: 0.0,
                steps: 0,
                torso_roll_rms_deg: 0.0,
                torso_pitch_rms_deg: 0.0,
                torso_tilt_max_deg: 0.0,
                cop_margin_min_m: None,
                cop_margin_p5_m: None,
                energy_j: 0.0,
                cost_of_transport: None,
                torque_saturation_s: 0.0,
                duration_s: 0.0,
                skipped_ticks: self.skipped,
            };
        };
        let s = &self.sums;
        let d = [s.base[0] - start.base[0], s.base[1] - start.base[1]];
        let [c, sn] = start.heading;
        let distance = d[0] * c + d[1] * sn;
        let lateral = -d[0] * sn + d[1] * c;
        let rms = |sum2: f64| if s.weight > 0.0 { (sum2 / s.weight).sqrt().to_degrees() } else { 0.0 };
        let cost_of_transport = if distance > MIN_COT_DISTANCE {
            let cot = s.energy / (self.cfg.mass * self.cfg.gravity * distance);
            // A zero or non-finite mass in the config must not leak an infinity into the report.
            cot.is_finite().then_some(cot)
        } else {
            None
        };
        Metrics {
            fell: self.fall_t.is_some(),
            time_to_fall_s: self.fall_t.map(|t| t - start.t),
            distance_m: distance,
            lateral_drift_m: lateral,
            steps: self.steps,
            torso_roll_rms_deg: rms(s.roll2),
            torso_pitch_rms_deg: rms(s.pitch2),
            torso_tilt_max_deg: s.tilt_max.to_degrees(),
            cop_margin_min_m: s.cop_min,
            cop_margin_p5_m: self.margins.value(),
            energy_j: s.energy,
            cost_of_transport,
            torque_saturation_s: s.saturated,
            duration_s: s.t_end - start.t,
            skipped_ticks: self.skipped,
        }
    }

    /// Takes `tick` as the reference state if it is usable, else counts it as skipped.
    fn begin(&mut self, tick: &Tick) {
        let mut sums = Sums::default();
        sums.observe(tick);
        if !is_usable(tick, None) || !sums.is_finite() {
            self.skipped = self.skipped.saturating_add(1);
            return;
        }
        let yaw = tick.torso_rpy[2];
        self.start = Some(Start { t: tick.t, base: [tick.base[0], tick.base[1]], heading: [yaw.cos(), yaw.sin()] });
        self.sums = sums;
        if let Some(m) = sums.margin {
            self.margins.push(m);
        }
        let threshold = self.cfg.contact_threshold_n;
        self.feet = tick.foot_force.iter().map(|&f| Foot { loaded: f > threshold, unloaded_since: tick.t }).collect();
        if self.cfg.has_fallen(tick) {
            self.fall_t = Some(tick.t);
        }
    }

    fn count_touchdowns(&mut self, tick: &Tick) {
        let threshold = self.cfg.contact_threshold_n;
        let min_swing = self.cfg.min_swing_s - TIME_EPS;
        for (foot, &force) in self.feet.iter_mut().zip(tick.foot_force) {
            let loaded = force > threshold;
            if loaded && !foot.loaded {
                // A shorter gap is a contact flicker or a bounce at landing, not a new step.
                if tick.t - foot.unloaded_since >= min_swing {
                    self.steps = self.steps.saturating_add(1);
                }
            } else if !loaded && foot.loaded {
                foot.unloaded_since = tick.t;
            }
            foot.loaded = loaded;
        }
    }
}

/// Whether every number of the tick is finite and its slices are consistent; `feet` is the foot
/// count of the reference tick, once there is one.
fn is_usable(tick: &Tick, feet: Option<usize>) -> bool {
    let n = tick.joint_torque.len();
    let scalars = [tick.t, tick.dt, tick.torso_tilt];
    scalars.iter().chain(&tick.base).chain(&tick.torso_rpy).all(|x| x.is_finite())
        && tick.joint_vel.len() == n
        && tick.torque_limit.len() == n
        && tick.joint_torque.iter().chain(tick.joint_vel).chain(tick.torque_limit).all(|x| x.is_finite())
        && feet.is_none_or(|f| f == tick.foot_force.len())
        && tick.foot_force.iter().all(|x| x.is_finite())
        && tick.cop.is_none_or(|p| p.iter().all(|x| x.is_finite()))
        && tick.support.iter().flatten().all(|x| x.is_finite())
}

/// `(a − o) × (b − o)`: positive when o → a → b turns anticlockwise.
fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    if len2 == 0.0 {
        return dist(p, a);
    }
    let s = (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0);
    dist(p, [a[0] + s * ab[0], a[1] + s * ab[1]])
}

/// Whether `b` turns clockwise from, or lies on, the line `o` → `a` (up to rounding).
fn not_left_turn(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    cross(o, a, b) <= COLLINEAR_REL * dist(o, a) * dist(o, b)
}

/// The convex hull of `points` by Andrew's monotone chain: anticlockwise, starting at the point
/// with the smallest x (then y), without duplicate or collinear points. Fewer than three distinct
/// points, or points all on one line, give the distinct points or the two ends of the line.
/// Non-finite points are ignored.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    // Adding 0.0 turns −0.0 into +0.0, so that the sort puts equal points next to each other.
    let mut pts: Vec<[f64; 2]> =
        points.iter().filter(|p| p.iter().all(|x| x.is_finite())).map(|p| [p[0] + 0.0, p[1] + 0.0]).collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(pts.len() + 1);
    // Lower chain left to right, then upper chain right to left; each pops the points that would
    // make a clockwise or straight turn.
    for pass in 0..2 {
        let floor = hull.len();
        let ordered: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in ordered {
            while hull.len() >= floor + 2 && not_left_turn(hull[hull.len() - 2], hull[hull.len() - 1], p) {
                hull.pop();
            }
            hull.push(p);
        }
        // Each chain's last point is the other chain's first.
        hull.pop();
    }
    hull
}

/// Signed distance (m) from `p` to the edge of the convex polygon `hull` (as from
/// [`convex_hull`], either orientation): positive inside, zero on the edge, negative outside. A
/// hull of one point or two (a segment) has no inside: the result is minus the distance to it. An
/// empty hull gives −∞ (no support at all), a non-finite `p` gives NaN.
pub fn support_margin(p: [f64; 2], hull: &[[f64; 2]]) -> f64 {
    if !p.iter().all(|x| x.is_finite()) {
        return f64::NAN;
    }
    match hull {
        [] => f64::NEG_INFINITY,
        [a] => -dist(p, *a),
        [a, b] => -segment_distance(p, *a, *b),
        _ => {
            let edges = || hull.iter().zip(hull.iter().cycle().skip(1));
            let nearest = edges().map(|(&a, &b)| segment_distance(p, a, b)).fold(f64::INFINITY, f64::min);
            // Twice the signed area: its sign is the orientation, so a clockwise hull works too.
            let area2: f64 = edges().map(|(&a, &b)| a[0] * b[1] - a[1] * b[0]).sum();
            let inside = area2 != 0.0 && edges().all(|(&a, &b)| cross(a, b, p) * area2.signum() >= 0.0);
            if inside { nearest } else { -nearest }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use std::f64::consts::PI;

    const DT: f64 = 0.001;
    const MASS: f64 = 10.0;
    const HEIGHT: f64 = 0.3;

    /// An owned tick, so that tests can build ticks from closures.
    #[derive(Clone, Debug)]
    struct Owned {
        t: f64,
        dt: f64,
        base: [f64; 3],
        rpy: [f64; 3],
        tilt: f64,
        torque: Vec<f64>,
        vel: Vec<f64>,
        limit: Vec<f64>,
        feet: Vec<f64>,
        cop: Option<[f64; 2]>,
        support: Vec<[f64; 2]>,
    }

    impl Owned {
        /// Standing still at tick `k`: both feet loaded, CoP in the middle of a 0.2 m square.
        fn standing(k: usize) -> Owned {
            Owned {
                t: k as f64 * DT,
                dt: DT,
                base: [0.0, 0.0, HEIGHT],
                rpy: [0.0; 3],
                tilt: 0.0,
                torque: vec![0.0, 0.0],
                vel: vec![0.0, 0.0],
                limit: vec![1.0, 2.0],
                feet: vec![50.0, 50.0],
                cop: Some([0.0, 0.0]),
                support: vec![[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]],
            }
        }

        fn tick(&self) -> Tick<'_> {
            Tick {
                t: self.t,
                dt: self.dt,
                base: self.base,
                torso_rpy: self.rpy,
                torso_tilt: self.tilt,
                joint_torque: &self.torque,
                joint_vel: &self.vel,
                torque_limit: &self.limit,
                foot_force: &self.feet,
                cop: self.cop,
                support: &self.support,
            }
        }
    }

    fn cfg() -> MetricsConfig {
        MetricsConfig::new(MASS, HEIGHT)
    }

    /// Runs ticks 0..=n (tick 0 is the reference) built by `f` from the tick index.
    fn run(n: usize, f: impl Fn(usize) -> Owned) -> Accumulator {
        let mut acc = Accumulator::new(cfg(), &f(0).tick());
        for k in 1..=n {
            acc.push(&f(k).tick());
        }
        acc
    }

    fn close(actual: f64, expected: f64, tol: f64) {
        assert!((actual - expected).abs() <= tol, "{actual} is not within {tol} of {expected}");
    }

    #[test]
    fn walk_along_a_heading_of_30_degrees() {
        // 0.4 m/s forward and 0.1 m/s to the left in the heading frame, for 2 s from (1, 2).
        let psi = 30f64.to_radians();
        let (vf, vl) = (0.4, 0.1);
        let v = [vf * psi.cos() - vl * psi.sin(), vf * psi.sin() + vl * psi.cos()];
        let acc = run(2000, |k| {
            let mut o = Owned::standing(k);
            o.base = [1.0 + v[0] * o.t, 2.0 + v[1] * o.t, HEIGHT];
            // The torso wobbles in yaw; progress is still measured along the yaw at t = 0.
            o.rpy[2] = psi + 0.2 * (2.0 * PI * o.t).sin();
            o.torque = vec![1.0, 0.0];
            o.vel = vec![2.0, 0.0];
            o
        });
        let m = acc.finish();
        // World x would give 0.593 and y 0.487: both far from these.
        close(m.distance_m, 0.8, 1e-9);
        close(m.lateral_drift_m, 0.2, 1e-9);
        close(m.duration_s, 2.0, 1e-9);
        assert!(!m.fell);
        assert_eq!(m.time_to_fall_s, None);
        // 2 W for 2 s over m·g·d.
        close(m.energy_j, 4.0, 1e-9);
        close(m.cost_of_transport.unwrap(), 4.0 / (MASS * 9.81 * 0.8), 1e-9);
    }

    #[test]
    fn walking_backwards_is_negative_distance_without_cost_of_transport() {
        let acc = run(1000, |k| {
            let mut o = Owned::standing(k);
            // Facing −y (yaw −90°): forward is −y and left is +x.
            o.rpy[2] = -PI / 2.0;
            o.base = [0.05 * o.t, 0.3 * o.t, HEIGHT];
            o
        });
        let m = acc.finish();
        close(m.distance_m, -0.3, 1e-9);
        close(m.lateral_drift_m, 0.05, 1e-9);
        assert_eq!(m.cost_of_transport, None);
    }

    /// A robot walking at 0.1 m/s while tipping forward: its tilt grows linearly and crosses the
    /// 45° threshold at 0.7375 s.
    fn tipping(k: usize) -> Owned {
        let t_cross = 0.7375;
        let mut o = Owned::standing(k);
        o.tilt = 45f64.to_radians() * o.t / t_cross;
        o.rpy[1] = o.tilt;
        o.base = [0.1 * o.t, 0.0, HEIGHT];
        o.torque = vec![0.5, 0.0];
        o.vel = vec![1.0, 0.0];
        o
    }

    #[test]
    fn tipping_over_stops_the_clock_at_the_fall() {
        let acc = run(900, tipping);
        let m = acc.finish();
        assert!(m.fell && acc.fell());
        let t_fall = m.time_to_fall_s.unwrap();
        assert!((0.7375..=0.7375 + DT + 1e-12).contains(&t_fall), "fell at {t_fall}");
        close(m.duration_s, t_fall, 1e-12);
        close(m.distance_m, 0.1 * t_fall, 1e-9);
        close(m.energy_j, 0.5 * t_fall, 1e-9);
        close(m.torso_tilt_max_deg, 45.0, 45.0 * DT / 0.7375 + 1e-9);

        // Whatever happens on the ground afterwards, nothing changes.
        let mut later = acc.clone();
        for k in 901..2000 {
            let mut o = tipping(k);
            o.base = [5.0, -3.0, 0.01];
            o.torque = vec![100.0, 100.0];
            o.vel = vec![10.0, 10.0];
            o.feet = if k % 100 < 50 { vec![0.0, 0.0] } else { vec![80.0, 80.0] };
            o.cop = Some([9.0, 9.0]);
            later.push(&o.tick());
            o.dt = f64::NAN;
            later.push(&o.tick());
        }
        assert_eq!(later.finish(), m);
    }

    #[test]
    fn sinking_below_half_height_is_a_fall() {
        // The base sinks at 0.2 m/s from 0.3 m and passes 0.15 m at 0.75 s.
        let m = run(2000, |k| {
            let mut o = Owned::standing(k);
            o.base[2] = HEIGHT - 0.2 * o.t;
            o
        })
        .finish();
        assert!(m.fell);
        let t_fall = m.time_to_fall_s.unwrap();
        assert!((0.75 - 1e-9..=0.75 + DT + 1e-9).contains(&t_fall), "fell at {t_fall}");
        close(m.duration_s, t_fall, 1e-12);
    }

    #[test]
    fn falling_at_the_start() {
        let mut first = Owned::standing(0);
        first.tilt = 1.0;
        let mut acc = Accumulator::new(cfg(), &first.tick());
        acc.push(&Owned::standing(1).tick());
        let m = acc.finish();
        assert_eq!((m.fell, m.time_to_fall_s, m.duration_s, m.energy_j), (true, Some(0.0), 0.0, 0.0));
    }

    #[test]
    fn sinusoidal_roll_has_rms_amplitude_over_root_two() {
        let a = 0.2;
        let b = -0.05;
        // Three whole periods of 1.5 Hz in 2 s.
        let m = run(2000, |k| {
            let mut o = Owned::standing(k);
            o.rpy = [a * (2.0 * PI * 1.5 * o.t).sin(), b, 0.0];
            o.tilt = o.rpy[0].abs().max(b.abs());
            o
        })
        .finish();
        // Mean |roll| would be 2A/π, 10 % lower; the maximum would be √2 higher.
        close(m.torso_roll_rms_deg, (a / 2f64.sqrt()).to_degrees(), 1e-3 * a.to_degrees());
        close(m.torso_pitch_rms_deg, b.abs().to_degrees(), 1e-9);
        close(m.torso_tilt_max_deg, a.to_degrees(), 1e-3);
    }

    #[test]
    fn touchdowns_after_real_swings_count_and_glitches_do_not() {
        // Unloaded intervals, in ticks (ms), per foot. Both feet are loaded at t = 0.
        let left = [(100, 400), (600, 620), (900, 1200), (1700, 2000)];
        // 803..806 is a bounce 3 ms after the 500..800 landing; 1000..1049 is a 49 ms flicker;
        // 2100..2160 is a short but real 60 ms step.
        let right = [(500, 800), (803, 806), (1000, 1049), (1300, 1600), (2100, 2160)];
        let force = |swings: &[(usize, usize)], k: usize| {
            // 2 N is below the 4.9 N threshold: an unloaded sensor need not read zero.
            if swings.iter().any(|&(a, b)| (a..b).contains(&k)) { 2.0 } else { 150.0 }
        };
        let m = run(2500, |k| {
            let mut o = Owned::standing(k);
            o.feet = vec![force(&left, k), force(&right, k)];
            o
        })
        .finish();
        // Left lands at 400, 1200, 2000; right at 800, 1600, 2160. Every rising edge would be 9,
        // counting the initial contact 8.
        assert_eq!(m.steps, 6);
    }

    #[test]
    fn a_foot_in_the_air_at_the_start_is_in_swing() {
        let m = run(500, |k| {
            let mut o = Owned::standing(k);
            if k < 100 {
                o.feet[1] = 0.0;
            }
            o
        })
        .finish();
        assert_eq!(m.steps, 1);
    }

    #[test]
    fn energy_of_constant_torque_at_constant_speed() {
        // 2 N·m at 3 rad/s on each motor, one doing negative work: 12 W for 1.5 s.
        let m = run(1500, |k| {
            let mut o = Owned::standing(k);
            o.torque = vec![2.0, -2.0];
            o.vel = vec![3.0, 3.0];
            o.limit = vec![10.0, 10.0];
            o
        })
        .finish();
        // Signed work would be 0, one motor 9 J.
        close(m.energy_j, 18.0, 1e-9);
        assert_eq!(m.torque_saturation_s, 0.0);
    }

    #[test]
    fn saturation_counts_time_with_any_motor_at_its_limit() {
        // Limits 1 and 2 N·m; motor 0 at −99.5 % over [0.2, 0.5) s, motor 1 at 99.5 % over
        // [0.4, 0.7) s, both at 95 % or less otherwise.
        let m = run(1000, |k| {
            let mut o = Owned::standing(k);
            o.torque = vec![
                if (200..500).contains(&k) { -0.995 } else { 0.5 },
                if (400..700).contains(&k) { 1.99 } else { 1.9 },
            ];
            o
        })
        .finish();
        // The union is 0.5 s; the sum of both would be 0.6 s.
        close(m.torque_saturation_s, 0.5, 1e-9);
    }

    #[test]
    fn hull_of_a_square_with_interior_collinear_and_duplicate_points() {
        let pts = [
            [0.5, 0.5],
            [1.0, 1.0],
            [0.5, 0.0],
            [0.0, 1.0],
            [0.2, 0.7],
            [1.0, 0.5],
            [1.0, 0.0],
            [0.0, 0.25],
            [1.0, 1.0],
            [0.0, 0.0],
            [0.5, 1.0],
            [-0.0, 0.0],
        ];
        assert_eq!(convex_hull(&pts), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }

    #[test]
    fn hull_drops_points_collinear_up_to_rounding() {
        // A square rotated by 0.3 rad with its edge midpoints: rotated, they are collinear with
        // the corners only up to rounding.
        let (s, c) = 0.3f64.sin_cos();
        let rot = |p: [f64; 2]| [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        let square = [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.2, 0.1], [0.2, 0.2], [0.1, 0.2], [0.0, 0.2], [0.0, 0.1]];
        let pts: Vec<[f64; 2]> = square.iter().map(|&p| rot(p)).collect();
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4, "{hull:?}");
        let area2: f64 = (0..4).map(|i| cross([0.0, 0.0], hull[i], hull[(i + 1) % 4])).sum();
        close(area2, 2.0 * 0.04, 1e-12);
    }

    #[test]
    fn hull_of_degenerate_sets() {
        assert_eq!(convex_hull(&[]), Vec::<[f64; 2]>::new());
        assert_eq!(convex_hull(&[[1.0, 2.0], [1.0, 2.0]]), vec![[1.0, 2.0]]);
        assert_eq!(convex_hull(&[[2.0, 2.0], [0.0, 0.0], [1.0, 1.0], [3.0, 3.0]]), vec![[0.0, 0.0], [3.0, 3.0]]);
        assert_eq!(convex_hull(&[[0.0, 0.0], [f64::NAN, 1.0], [1.0, 0.0]]), vec![[0.0, 0.0], [1.0, 0.0]]);
    }

    #[test]
    fn margins_inside_on_the_edge_and_outside() {
        let square = convex_hull(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]);
        // Nearest edge, not the centre distance or the nearest corner.
        close(support_margin([0.5, 1.2], &square), 0.5, 1e-12);
        close(support_margin([1.0, 1.0], &square), 1.0, 1e-12);
        assert_eq!(support_margin([2.0, 1.0], &square), 0.0);
        assert_eq!(support_margin([0.0, 0.0], &square), 0.0);
        close(support_margin([3.0, 1.0], &square), -1.0, 1e-12);
        close(support_margin([3.0, 3.0], &square), -(2f64.sqrt()), 1e-12);
        // Clockwise input is the same polygon.
        let clockwise: Vec<[f64; 2]> = square.iter().rev().copied().collect();
        close(support_margin([0.5, 1.2], &clockwise), 0.5, 1e-12);
        close(support_margin([3.0, 1.0], &clockwise), -1.0, 1e-12);
    }

    #[test]
    fn margins_of_a_segment_a_point_and_nothing() {
        let seg = [[0.0, 0.0], [2.0, 0.0]];
        close(support_margin([1.0, 1.0], &seg), -1.0, 1e-12);
        close(support_margin([1.0, -0.5], &seg), -0.5, 1e-12);
        close(support_margin([3.0, 0.0], &seg), -1.0, 1e-12);
        close(support_margin([-3.0, 4.0], &seg), -5.0, 1e-12);
        assert_eq!(support_margin([1.0, 0.0], &seg), 0.0);
        close(support_margin([3.0, 4.0], &[[0.0, 0.0]]), -5.0, 1e-12);
        assert_eq!(support_margin([0.0, 0.0], &[]), f64::NEG_INFINITY);
        assert!(support_margin([f64::NAN, 0.0], &seg).is_nan());
    }

    #[test]
    fn cop_margin_is_the_minimum_over_ticks_with_support() {
        // The CoP drifts from 0.05 m inside the 0.2 m square to 0.05 m outside it.
        let m = run(1000, |k| {
            let mut o = Owned::standing(k);
            o.cop = Some([0.05 + 0.1 * o.t, 0.0]);
            if k % 7 == 3 {
                // Neither a missing CoP nor an empty support polygon is a margin.
                o.cop = None;
            } else if k % 7 == 5 {
                o.cop = Some([5.0, 5.0]);
                o.support.clear();
            }
            o
        })
        .finish();
        close(m.cop_margin_min_m.unwrap(), -0.05, 1e-9);
        // The margin falls linearly, 0.05 − 0.1 t: its 5th percentile by nearest rank over the
        // ticks that have one, sorted independently here.
        let mut kept: Vec<f64> =
            (0..=1000usize).filter(|k| k % 7 != 3 && k % 7 != 5).map(|k| 0.05 - 0.1 * (k as f64 * DT)).collect();
        kept.sort_by(f64::total_cmp);
        let p5 = m.cop_margin_p5_m.unwrap();
        close(p5, kept[(kept.len() * 5).div_ceil(100) - 1], 1e-9);
        // Near -0.045: the worst 5 % of the time, not the one worst moment.
        close(p5, -0.045, 2e-4);
    }

    #[test]
    fn json_has_exactly_the_keys_and_null_for_absent_options() {
        let m = run(100, |k| {
            let mut o = Owned::standing(k);
            o.cop = None;
            o
        })
        .finish();
        let v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        let obj = v.as_object().unwrap();
        let keys: BTreeSet<&str> = obj.keys().map(String::as_str).collect();
        let expected: BTreeSet<&str> = [
            "fell",
            "time_to_fall_s",
            "distance_m",
            "lateral_drift_m",
            "steps",
            "torso_roll_rms_deg",
            "torso_pitch_rms_deg",
            "torso_tilt_max_deg",
            "cop_margin_min_m",
            "cop_margin_p5_m",
            "energy_j",
            "cost_of_transport",
            "torque_saturation_s",
            "duration_s",
            "skipped_ticks",
        ]
        .into_iter()
        .collect();
        assert_eq!(keys, expected);
        for absent in ["time_to_fall_s", "cop_margin_min_m", "cop_margin_p5_m", "cost_of_transport"] {
            assert!(obj[absent].is_null(), "{absent}: {}", obj[absent]);
        }
        assert_eq!(obj["fell"], serde_json::Value::Bool(false));
        assert_eq!(obj["steps"], serde_json::json!(0));
        close(obj["duration_s"].as_f64().unwrap(), 0.1, 1e-12);
        // Pretty-printed.
        assert!(m.to_json().contains("\n  \"fell\": false,\n"));
    }

    #[test]
    fn json_of_a_fall_has_numbers_for_the_options() {
        let m = run(900, tipping).finish();
        let v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(v["time_to_fall_s"].as_f64(), m.time_to_fall_s);
        assert_eq!(v["cop_margin_min_m"].as_f64(), m.cop_margin_min_m);
        assert_eq!(v["cop_margin_p5_m"].as_f64(), m.cop_margin_p5_m);
        assert_eq!(v["cost_of_transport"].as_f64(), m.cost_of_transport);
        assert!(m.cost_of_transport.is_some());
    }

    #[test]
    fn bad_ticks_are_skipped_and_counted() {
        let walk = |k: usize| {
            let mut o = Owned::standing(k);
            o.base = [0.3 * o.t, 0.0, HEIGHT];
            o.rpy[0] = 0.1 * (o.t * 7.0).sin();
            o.torque = vec![1.0, -0.5];
            o.vel = vec![2.0, 1.0];
            o
        };
        let clean = run(1000, walk).finish();
        // The same run with a bad copy of some ticks slipped in after them.
        let spoilers: [fn(&mut Owned); 13] = [
            |o| o.t = f64::NAN,
            |o| o.dt = f64::INFINITY,
            |o| o.dt = 0.0,
            |o| o.base[2] = f64::NAN,
            |o| o.rpy[0] = f64::NEG_INFINITY,
            |o| o.tilt = f64::NAN,
            |o| o.torque[1] = f64::NAN,
            |o| o.vel.truncate(1),
            |o| o.limit[0] = f64::NAN,
            |o| o.feet = vec![f64::NAN, 100.0],
            |o| o.feet = vec![100.0],
            |o| o.cop = Some([0.0, f64::NAN]),
            // Finite, but the power overflows.
            |o| {
                o.torque[0] = 1e200;
                o.vel[0] = 1e200;
            },
        ];
        let mut acc = Accumulator::new(cfg(), &walk(0).tick());
        let mut bad = 0u32;
        for k in 1..=1000 {
            acc.push(&walk(k).tick());
            if k % 50 == 0 {
                let mut o = walk(k);
                spoilers[bad as usize % spoilers.len()](&mut o);
                // Lift the feet too: a bad tick wrongly accepted would then also add steps.
                o.feet = o.feet.iter().map(|&f| if f.is_finite() { 0.0 } else { f }).collect();
                acc.push(&o.tick());
                bad += 1;
            }
        }
        let mut support_nan = walk(1000);
        support_nan.support[2][1] = f64::NAN;
        acc.push(&support_nan.tick());
        bad += 1;
        let m = acc.finish();
        assert_eq!(m.skipped_ticks, bad);
        assert_eq!(Metrics { skipped_ticks: 0, ..m }, clean);
    }

    #[test]
    fn a_bad_first_tick_hands_over_to_the_next() {
        let mut first = Owned::standing(0);
        first.base[0] = f64::NAN;
        let mut acc = Accumulator::new(cfg(), &first.tick());
        for k in 1..=100 {
            let mut o = Owned::standing(k);
            o.base[0] = 1.0 + 0.5 * o.t;
            acc.push(&o.tick());
        }
        let m = acc.finish();
        assert_eq!(m.skipped_ticks, 1);
        close(m.distance_m, 0.5 * 0.099, 1e-9);
        close(m.duration_s, 0.099, 1e-9);

        let nothing = Accumulator::new(cfg(), &first.tick()).finish();
        assert_eq!((nothing.skipped_ticks, nothing.duration_s, nothing.cop_margin_min_m), (1, 0.0, None));
        assert_eq!(nothing.cop_margin_p5_m, None);
    }

    #[test]
    fn table_is_aligned_with_units() {
        let m = run(900, tipping).finish();
        let table = m.table();
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 15);
        // Every value ends in the same column.
        let unitless = ["fell", "steps", "cost of transport", "skipped ticks"];
        let ends: BTreeSet<usize> = lines
            .iter()
            .map(|l| if unitless.iter().any(|u| l.starts_with(u)) { l.len() } else { l.rfind(' ').unwrap_or(0) })
            .collect();
        assert_eq!(ends.len(), 1, "{table}");
        assert!(lines[0].starts_with("fell") && lines[0].ends_with(" yes"), "{table}");
        assert!(table.contains(&format!(" {:.3} s\n", m.time_to_fall_s.unwrap())), "{table}");
        assert!(table.contains(" deg\n") && table.contains(" m\n") && table.contains(" J\n"), "{table}");
        let standing = run(10, Owned::standing).finish().table();
        assert!(standing.lines().any(|l| l.starts_with("time to fall") && l.ends_with(" -")), "{standing}");
    }
}
