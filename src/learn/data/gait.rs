//! Seed 000's data set, built from one set of normal gait curves: 10 joint angles (5 per leg),
//! 8 training tests and 1 test of 300 scored steps each, differing in a seeded, documented way
//! (docs/learn.md, "Seed 000 data").
//!
//! Each test is a pure function of the curves and [`SEED`]: a cadence and a starting phase per
//! test, and per joint an offset and a smooth noise that keep the curve within one SD of the mean.
//! The left leg follows the same curves half a cycle later. Angles are in radians.

use super::gcd::Gcd;
use super::periodic::PeriodicSpline;
use super::series::Series;
use crate::diag::Diag;
use crate::source::SourceMap;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::f64::consts::{PI, TAU};

/// The number of joint angles (inputs and outputs of every seed 000 circuit).
pub const N_JOINTS: usize = 10;

/// Which leg a joint belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leg {
    /// Right leg: the curves as the file gives them.
    Right,
    /// Left leg: the same curves half a cycle later.
    Left,
}

/// One of the seed's ten joint angles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Joint {
    /// The name of the circuits' input port (the output is `next_` + this).
    pub name: &'static str,
    /// The `.gcd` variable it is read from (Plug-in Gait; the positive direction is the second
    /// word of [`Joint::sign`]).
    pub gcd: &'static str,
    /// The leg.
    pub leg: Leg,
    /// Negative and positive direction, as Plug-in Gait names them.
    pub sign: (&'static str, &'static str),
}

const fn joint(name: &'static str, gcd: &'static str, leg: Leg, sign: (&'static str, &'static str)) -> Joint {
    Joint { name, gcd, leg, sign }
}

/// The ten joints in input/output order: the right leg's five, then the left leg's.
/// "Ankle rotation" is `FootRotation`, Plug-in Gait's `AnkleAnglesZ`: the foot's rotation
/// about the shank, a joint angle (`FootProgression` is the foot's angle to the walking
/// direction, a segment angle in the room).
pub const JOINTS: [Joint; N_JOINTS] = [
    joint("r_hip_flex", "HipFlexExt", Leg::Right, ("extension", "flexion")),
    joint("r_hip_add", "HipAbAdduct", Leg::Right, ("abduction", "adduction")),
    joint("r_knee_flex", "KneeFlexExt", Leg::Right, ("extension", "flexion")),
    joint("r_ankle_dorsi", "DorsiPlanFlex", Leg::Right, ("plantarflexion", "dorsiflexion")),
    joint("r_ankle_rot", "FootRotation", Leg::Right, ("external", "internal")),
    joint("l_hip_flex", "HipFlexExt", Leg::Left, ("extension", "flexion")),
    joint("l_hip_add", "HipAbAdduct", Leg::Left, ("abduction", "adduction")),
    joint("l_knee_flex", "KneeFlexExt", Leg::Left, ("extension", "flexion")),
    joint("l_ankle_dorsi", "DorsiPlanFlex", Leg::Left, ("plantarflexion", "dorsiflexion")),
    joint("l_ankle_rot", "FootRotation", Leg::Left, ("external", "internal")),
];

/// The seed of the construction.
pub const SEED: u64 = 0;
/// Training tests (the seed's "2400 steps of 8 tests").
pub const N_TRAIN: usize = 8;
/// Scored one-step predictions per test.
pub const STEPS: usize = 300;
/// Samples before the first scored target: every predictor may use two past samples.
pub const WARMUP: usize = 2;
/// Time steps per gait cycle at the mean cadence (the curves are given every 2 %).
pub const STEPS_PER_CYCLE: f64 = 100.0;
/// Each test's cadence is the mean times `1 + CADENCE_SPREAD * (2U - 1)`.
pub const CADENCE_SPREAD: f64 = 0.05;
/// Each joint's offset is `OFFSET * (2U - 1)` SDs.
pub const OFFSET: f64 = 0.6;
/// The smooth noise is at most this many SDs.
pub const NOISE: f64 = 0.4;
/// Sinusoids in a joint's smooth noise.
pub const NOISE_TERMS: usize = 3;
/// Their periods lie in `[NOISE_PERIOD.0, NOISE_PERIOD.1)` steps: slower than a gait cycle.
pub const NOISE_PERIOD: (f64, f64) = (150.0, 600.0);

/// The mean and SD curves of the five joints over one cycle, and the cadence.
#[derive(Clone, Debug)]
pub struct Curves {
    /// Mean curve (degrees) of `JOINTS[0..5]`'s variables, by phase in cycles.
    pub mean: Vec<PeriodicSpline>,
    /// SD curve (degrees).
    pub sd: Vec<PeriodicSpline>,
    /// The file's `!Cadence` mean (read as strides per second).
    pub cadence: f64,
    /// The largest difference (degrees) between a curve's 0 % and 100 % rows; the 100 % row is
    /// dropped, as it repeats the phase of the 0 % row.
    pub seam: f64,
}

impl Curves {
    /// Reads the five variables (51 rows of `mean sd` each) and `!Cadence` from `gcd`.
    pub fn from_gcd(map: &SourceMap, gcd: &Gcd) -> Result<Curves, Vec<Diag>> {
        let mut errors = Vec::new();
        let (mut mean, mut sd, mut seam) = (Vec::new(), Vec::new(), 0.0f64);
        for j in &JOINTS[..5] {
            match gcd.require(map, j.gcd).and_then(|v| v.mean_sd(Some(51))) {
                Ok((m, s)) => {
                    seam = seam.max((m[50] - m[0]).abs());
                    // 50 distinct knots, so `new` cannot fail.
                    mean.extend(PeriodicSpline::new(&m[..50]));
                    sd.extend(PeriodicSpline::new(&s[..50]));
                }
                Err(d) => errors.push(d),
            }
        }
        let cadence = match gcd.require(map, "Cadence").and_then(|v| v.mean_sd(Some(1))) {
            Ok((m, _)) if m[0] > 0.0 => m[0],
            Ok(_) => {
                let span = gcd.get("Cadence").map(|v| v.row_spans[0]).unwrap_or_default();
                errors.push(
                    Diag::error(super::gcd::CODE, "the cadence must be positive")
                        .label(span, "this row")
                        .help("`!Cadence` gives strides per second"),
                );
                0.0
            }
            Err(d) => {
                errors.push(d);
                0.0
            }
        };
        if errors.is_empty() { Ok(Curves { mean, sd, cadence, seam }) } else { Err(errors) }
    }

    /// The length of one time step in seconds (a cycle at the mean cadence is
    /// [`STEPS_PER_CYCLE`] steps).
    pub fn step_seconds(&self) -> f64 {
        1.0 / (self.cadence * STEPS_PER_CYCLE)
    }
}

/// One test: `STEPS + WARMUP` samples of the ten angles (radians), one per time step.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// `samples[k][j]`: joint `JOINTS[j]` at step k.
    pub samples: Vec<[f64; N_JOINTS]>,
}

impl Sequence {
    /// The scored targets: samples `WARMUP..`. A predictor of sample k may use samples `..k`.
    pub fn targets(&self) -> &[[f64; N_JOINTS]] {
        &self.samples[WARMUP.min(self.samples.len())..]
    }

    /// The samples as a `t,JOINT,...` series with t = 0, 1, 2, ... (steps), as
    /// `rnnc run --method euler --dt 1 --inputs` reads it.
    pub fn to_series(&self) -> Series {
        Series::new(
            JOINTS.iter().map(|j| j.name.to_string()).collect(),
            (0..self.samples.len()).map(|k| k as f64).collect(),
            self.samples.iter().map(|s| s.to_vec()).collect(),
        )
    }
}

/// The seed's split: 8 training tests and 1 test.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The training tests.
    pub train: Vec<Sequence>,
    /// The test set.
    pub test: Sequence,
    /// Seconds per step.
    pub step_seconds: f64,
}

/// A uniform number in [0, 1) from the top 53 bits of one draw (exact on every platform).
fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Test `index`'s samples; the draws come from `rng` in the order docs/learn.md gives.
fn sequence(curves: &Curves, rng: &mut ChaCha8Rng) -> Sequence {
    let period = STEPS_PER_CYCLE / (1.0 + CADENCE_SPREAD * (2.0 * uniform(rng) - 1.0));
    let phase0 = uniform(rng);
    struct Wobble {
        offset: f64,
        terms: [(f64, f64, f64); NOISE_TERMS],
    }
    let wobbles: Vec<Wobble> = (0..N_JOINTS)
        .map(|_| {
            let offset = OFFSET * (2.0 * uniform(rng) - 1.0);
            let mut terms = [(0.0, 0.0, 0.0); NOISE_TERMS];
            for t in &mut terms {
                let weight = uniform(rng);
                let p = NOISE_PERIOD.0 + (NOISE_PERIOD.1 - NOISE_PERIOD.0) * uniform(rng);
                *t = (weight, p, TAU * uniform(rng));
            }
            // Weights summing to NOISE (the draws are never all zero in practice; guard anyway).
            let total: f64 = terms.iter().map(|t| t.0).sum::<f64>().max(1e-12);
            for t in &mut terms {
                t.0 *= NOISE / total;
            }
            Wobble { offset, terms }
        })
        .collect();
    let samples = (0..STEPS + WARMUP)
        .map(|k| {
            let t = k as f64;
            let mut s = [0.0; N_JOINTS];
            for (j, (joint, w)) in JOINTS.iter().zip(&wobbles).enumerate() {
                let shift = if joint.leg == Leg::Left { 0.5 } else { 0.0 };
                let phase = phase0 + t / period + shift;
                let noise: f64 = w.terms.iter().map(|&(a, p, psi)| a * (TAU * t / p + psi).sin()).sum();
                let deg = curves.mean[j % 5].at(phase) + curves.sd[j % 5].at(phase) * (w.offset + noise);
                s[j] = deg * (PI / 180.0);
            }
            s
        })
        .collect();
    Sequence { samples }
}

/// The seed 000 split from the normal curves: tests 0..8 train, test 8 is the test set.
pub fn split(curves: &Curves) -> Split {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut all: Vec<Sequence> = (0..=N_TRAIN).map(|_| sequence(curves, &mut rng)).collect();
    let test = all.pop().unwrap_or(Sequence { samples: Vec::new() });
    Split { train: all, test, step_seconds: curves.step_seconds() }
}

/// Fetches (if needed) and reads gaitutils' normal data and builds the split. Diagnostics refer
/// to files added to `map`.
pub fn load(map: &mut SourceMap) -> Result<Split, Vec<Diag>> {
    let path = super::fetch::fetch(&super::fetch::GAITUTILS_NORMAL).map_err(|d| vec![d])?;
    let gcd = super::gcd::load(map, &path)?;
    Ok(split(&Curves::from_gcd(map, &gcd)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Made-up curves with the real file's layout (no network needed).
    fn curves() -> Curves {
        let mut text = String::from("!Cadence 3\n0.9 0.01\n");
        for (k, j) in JOINTS[..5].iter().enumerate() {
            text.push_str(&format!("!{} 3\n", j.gcd));
            for i in 0..51 {
                let p = i as f64 / 50.0;
                text.push_str(&format!(
                    "{} {}\n",
                    10.0 * (k as f64 + 1.0) * (TAU * p).sin(),
                    1.0 + 0.5 * (TAU * p).cos()
                ));
            }
        }
        let mut map = SourceMap::new();
        let file = map.add("fake.gcd", text);
        let gcd = super::super::gcd::parse(&map, file).unwrap();
        Curves::from_gcd(&map, &gcd).unwrap()
    }

    #[test]
    fn the_split_is_deterministic_and_stays_within_one_sd() {
        let c = curves();
        let a = split(&c);
        assert_eq!(a, split(&c));
        assert_eq!(a.train.len(), 8);
        assert!((a.step_seconds - 1.0 / 90.0).abs() < 1e-15);
        for s in a.train.iter().chain([&a.test]) {
            assert_eq!(s.samples.len(), STEPS + WARMUP);
            assert_eq!(s.targets().len(), STEPS);
            for row in &s.samples {
                for (j, v) in row.iter().enumerate() {
                    // The fake mean is at most 10 (j % 5 + 1) degrees; the SD at most 1.5.
                    let bound = (10.0 * ((j % 5) as f64 + 1.0) + 1.5 * (OFFSET + NOISE)) * PI / 180.0;
                    assert!(v.abs() <= bound + 1e-12, "{v} > {bound}");
                }
            }
        }
        // The tests differ from one another.
        assert_ne!(a.train[0].samples[10], a.train[1].samples[10]);
    }

    #[test]
    fn the_left_leg_is_the_right_leg_half_a_cycle_later() {
        // With no offset and noise, both legs follow the mean: compare the right leg at step k with
        // the left leg half a cycle earlier, up to the SD terms (at most 1.5 (OFFSET + NOISE)
        // degrees each way).
        let c = curves();
        let s = &split(&c).test;
        // The lag is a whole number of steps and P / 2 need not be: up to half a step of phase
        // error, 30 * 2π / 100 / 2 < 1 degree on the fake knee curve.
        let slack = (2.0 * 1.5 * (OFFSET + NOISE) + 1.0) * PI / 180.0;
        // Find the period from the right knee's data: the cadence spread is 5 %, so the left leg
        // at k matches the right leg at k ± P/2 with P in [95, 105] steps.
        let best = (45..=55)
            .map(|lag| {
                let err: f64 = (60..200).map(|k| (s.samples[k][7] - s.samples[k + lag][2]).abs()).fold(0.0, f64::max);
                (err, lag)
            })
            .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
        assert!(best.0 <= slack, "best lag {} leaves {}", best.1, best.0);
    }
}
