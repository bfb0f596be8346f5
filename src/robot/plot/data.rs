//! The numbers the plot draws, derived from a recording: the detail window, series thinned to
//! what a page can show, the CoP in the stance foot's frame and the forward speed.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use crate::robot::math::rpy_of;
use crate::robot::record::{Frame, Recording};

/// Runs longer than this (s) get a detail window for the fast signals (joints, feet, probes).
pub const DETAIL_ABOVE: f64 = 12.0;
/// The detail window's length (s): a few gait cycles.
pub const DETAIL_SPAN: f64 = 6.0;
/// Half the window of the forward speed's centred difference (s): long enough to average the
/// sway of a step, short enough to show a stumble.
pub const SPEED_HALF_WINDOW: f64 = 0.25;
/// At most this many points per line: about two per pixel column of the widest chart.
pub const MAX_POINTS: usize = 2400;

/// A named line: points in time order, `None` a gap.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (t, value) points.
    pub points: Vec<(f64, Option<f64>)>,
}

impl Series {
    /// A series of one value per frame.
    pub fn of(name: impl Into<String>, frames: &[Frame], f: impl Fn(&Frame) -> Option<f64>) -> Series {
        Series { name: name.into(), points: frames.iter().map(|fr| (fr.t, f(fr))).collect() }
    }
}

/// The points inside `[t0, t1]`, thinned to at most [`MAX_POINTS`] by keeping each bucket's
/// lowest and highest value in time order, so that peaks and dips survive.
pub fn thin(points: &[(f64, Option<f64>)], (t0, t1): (f64, f64)) -> Vec<(f64, Option<f64>)> {
    let inside: Vec<(f64, Option<f64>)> =
        points.iter().copied().filter(|(t, _)| t.is_finite() && *t >= t0 && *t <= t1).collect();
    if inside.len() <= MAX_POINTS {
        return inside;
    }
    let buckets = MAX_POINTS / 2;
    let per = inside.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in inside.chunks(per) {
        // A gap inside a bucket stays a gap: the line must not bridge missing values.
        if chunk.iter().any(|(_, v)| v.is_none_or(|v| !v.is_finite())) {
            out.push((chunk[0].0, None));
            continue;
        }
        let key = |p: &&(f64, Option<f64>)| p.1.unwrap_or(0.0);
        let lo = chunk.iter().min_by(|a, b| key(a).total_cmp(&key(b)));
        let hi = chunk.iter().max_by(|a, b| key(a).total_cmp(&key(b)));
        if let (Some(&lo), Some(&hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out
}

/// Half the window of the trend drawn over a long run's whole-run panels (s): a few gait cycles,
/// so that a walk's sway averages out and its drift shows.
pub const TREND_HALF_WINDOW: f64 = 1.0;

/// The centred moving mean of `points` over ±`half` seconds (gaps left out of the sums; a point
/// with no finite value in its window is a gap). Linear in the number of points.
pub fn moving_mean(points: &[(f64, Option<f64>)], half: f64) -> Vec<(f64, Option<f64>)> {
    let val = |k: usize| points[k].1.filter(|v| v.is_finite());
    let (mut lo, mut hi) = (0usize, 0usize);
    let (mut sum, mut n) = (0.0, 0usize);
    let mut out = Vec::with_capacity(points.len());
    for &(t, _) in points {
        while hi < points.len() && points[hi].0 <= t + half {
            if let Some(v) = val(hi) {
                sum += v;
                n += 1;
            }
            hi += 1;
        }
        while lo < hi && points[lo].0 < t - half {
            if let Some(v) = val(lo) {
                sum -= v;
                n -= 1;
            }
            lo += 1;
        }
        out.push((t, (n > 0).then(|| sum / n as f64)));
    }
    out
}

/// The finite time span of the frames, if it is one plotters can draw.
pub fn span(frames: &[Frame]) -> Option<(f64, f64)> {
    let times = frames.iter().map(|f| f.t).filter(|t| t.is_finite());
    let (t0, t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)));
    // plotters' tick placement does not terminate on spans too small for f64 to tell the ends
    // apart, so those are refused, like times far beyond any run.
    let ok = t1 > t0 && t1 - t0 >= 1e-9 * t0.abs().max(t1.abs()) && t0.abs().max(t1.abs()) <= crate::chart::LIMIT;
    ok.then_some((t0, t1))
}

/// The detail window: the whole run when it is short, else the [`DETAIL_SPAN`] seconds before
/// the fall (and a little after it), or before the end.
pub fn detail((t0, t1): (f64, f64), fall: Option<f64>) -> (f64, f64) {
    if t1 - t0 <= DETAIL_ABOVE {
        return (t0, t1);
    }
    let end = fall.filter(|f| f.is_finite() && *f > t0).map_or(t1, |f| (f + 1.0).min(t1));
    ((end - DETAIL_SPAN).max(t0), end)
}

/// A link pose `[x, y, z, qw, qx, qy, qz]` as an isometry (`None` if a number is not finite).
pub fn pose_of(a: &[f64; 7]) -> Option<Isometry3<f64>> {
    a.iter().all(|v| v.is_finite()).then(|| {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(a[3], a[4], a[5], a[6]));
        Isometry3::from_parts(Translation3::new(a[0], a[1], a[2]), q)
    })
}

/// A stance foot keeps its role while it carries at least this share of the load: without such
/// hysteresis, a double support of two nearly equal feet (or chattering contacts) would flip the
/// frame the CoP is drawn in at every tick.
pub const STANCE_KEEP: f64 = 0.35;

/// The stance foot at every frame: of the feet in contact, the one carrying most, kept while it
/// carries at least [`STANCE_KEEP`] of the total.
pub fn stances(frames: &[Frame]) -> Vec<Option<usize>> {
    let mut current: Option<usize> = None;
    frames
        .iter()
        .map(|f| {
            let force = |k: usize| f.foot_force.get(k).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
            let touching = |k: usize| f.touching.get(k).copied().unwrap_or(false);
            let total: f64 = (0..f.touching.len()).filter(|&k| touching(k)).map(force).sum();
            let keep = current.filter(|&k| touching(k) && force(k) >= STANCE_KEEP * total);
            current = keep.or_else(|| {
                (0..f.touching.len()).filter(|&k| touching(k)).max_by(|&a, &b| force(a).total_cmp(&force(b)))
            });
            current
        })
        .collect()
}

/// The CoP of every frame in its stance foot's link frame (x forward, y left; m), with that foot.
pub fn stance_cops(rec: &Recording) -> Vec<Option<(usize, [f64; 2])>> {
    let st = stances(&rec.frames);
    rec.frames
        .iter()
        .zip(st)
        .map(|(f, foot)| {
            let foot = foot?;
            let [x, y] = f.cop?;
            let link = rec.feet.get(foot)?.link;
            let pose = pose_of(f.links.get(link)?)?;
            let local = pose.inverse() * Point3::new(x, y, f.cop_z.unwrap_or(0.0));
            (local.x.is_finite() && local.y.is_finite()).then_some((foot, [local.x, local.y]))
        })
        .collect()
}

/// The root's speed along its own heading (m/s), by a centred difference over
/// ±[`SPEED_HALF_WINDOW`] (one-sided at the ends).
pub fn forward_speed(rec: &Recording) -> Series {
    let frames = &rec.frames;
    let root = |k: usize| frames.get(k).and_then(|f| f.links.get(rec.root)).and_then(pose_of);
    let mut points = Vec::with_capacity(frames.len());
    let (mut lo, mut hi) = (0usize, 0usize);
    for (i, f) in frames.iter().enumerate() {
        while lo < i && frames[lo].t < f.t - SPEED_HALF_WINDOW {
            lo += 1;
        }
        hi = hi.max(i);
        while hi + 1 < frames.len() && frames[hi + 1].t <= f.t + SPEED_HALF_WINDOW {
            hi += 1;
        }
        let v = match (root(lo), root(hi), root(i)) {
            (Some(a), Some(b), Some(here)) if frames[hi].t > frames[lo].t => {
                let yaw = rpy_of(&here.rotation)[2];
                let d = b.translation.vector - a.translation.vector;
                Some((d.x * yaw.cos() + d.y * yaw.sin()) / (frames[hi].t - frames[lo].t))
            }
            _ => None,
        };
        points.push((f.t, v));
    }
    Series { name: "forward speed".into(), points }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64, x: f64) -> Frame {
        Frame { t, links: vec![[x, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0]], ..Frame::default() }
    }

    #[test]
    fn speed_is_the_slope_along_the_heading() {
        let frames: Vec<Frame> = (0..400).map(|i| frame(i as f64 * 0.005, 0.1 * i as f64 * 0.005)).collect();
        let rec = Recording { frames, ..Recording::default() };
        let s = forward_speed(&rec);
        assert!(s.points.iter().all(|(_, v)| v.is_some_and(|v| (v - 0.1).abs() < 1e-9)), "{:?}", &s.points[..3]);
    }

    #[test]
    fn the_trend_is_the_mean_of_its_window() {
        let pts: Vec<(f64, Option<f64>)> =
            (0..101).map(|i| (i as f64 * 0.1, Some(if i % 2 == 0 { 1.0 } else { 3.0 }))).collect();
        let m = moving_mean(&pts, 0.55);
        // Eleven points around t = 5 (4.5 to 5.5): five even ones (1) and six odd ones (3).
        let mid = m[50].1.expect("a value");
        assert!((mid - (5.0 + 18.0) / 11.0).abs() < 1e-12, "{mid}");
        let with_gap: Vec<(f64, Option<f64>)> = vec![(0.0, None), (1.0, Some(2.0)), (5.0, None)];
        assert_eq!(moving_mean(&with_gap, 0.5), vec![(0.0, None), (1.0, Some(2.0)), (5.0, None)]);
    }

    #[test]
    fn the_stance_foot_holds_through_an_even_double_support() {
        let f =
            |l: f64, r: f64| Frame { foot_force: vec![l, r], touching: vec![l > 0.05, r > 0.05], ..Frame::default() };
        let frames = [f(10.0, 0.0), f(6.0, 5.0), f(5.0, 6.0), f(3.0, 8.0), f(0.0, 9.0), f(5.0, 5.5), f(0.0, 0.0)];
        assert_eq!(stances(&frames), [Some(0), Some(0), Some(0), Some(1), Some(1), Some(1), None]);
    }

    #[test]
    fn thinning_keeps_extremes_and_gaps() {
        let n = 10 * MAX_POINTS;
        let mut s = Series {
            name: "x".into(),
            points: (0..n).map(|i| (i as f64, Some(if i == 777 { 5.0 } else { (i as f64).sin() }))).collect(),
        };
        s.points[5000].1 = None;
        let w = thin(&s.points, (0.0, n as f64));
        assert!(w.len() <= MAX_POINTS + 2, "{}", w.len());
        assert!(w.iter().any(|(_, v)| *v == Some(5.0)), "the peak survives");
        assert!(w.iter().any(|(_, v)| v.is_none()), "the gap survives");
        assert_eq!(detail((0.0, 60.0), None), (54.0, 60.0));
        assert_eq!(detail((0.0, 60.0), Some(30.0)), (25.0, 31.0));
        assert_eq!(detail((0.0, 2.0), Some(1.0)), (0.0, 2.0));
    }
}
