//! What every SVG plot needs before plotters draws it (robot runs, training curves): a y range
//! that plotters accepts for any data, and lines broken where a value is missing.

/// Values beyond this are drawn at it: plotters' tick search does not end on ranges near f64's
/// limits.
pub const LIMIT: f64 = 1e12;

/// A non-empty range around the finite values of `v`, padded by 6 %; a flat or empty set still
/// gets one (plotters needs it).
pub fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    // Only finite values got here, so lo > hi means there were none.
    if lo > hi {
        return (-1.0, 1.0);
    }
    let (lo, hi) = (lo.clamp(-LIMIT, LIMIT), hi.clamp(-LIMIT, LIMIT));
    // A span that f64 can barely resolve counts as flat: plotters' ticks would not terminate.
    if hi - lo > 1e-9 * lo.abs().max(hi.abs()) {
        let pad = 0.06 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let pad = (0.1 * lo.abs()).max(0.1);
        (lo - pad, lo + pad)
    }
}

/// The runs of consecutive known points, values clamped to ±[`LIMIT`]: a line is broken where
/// a value is missing or not finite.
pub fn segments(points: impl IntoIterator<Item = (f64, Option<f64>)>) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (t, v) in points {
        match v {
            Some(v) if v.is_finite() && t.is_finite() => cur.push((t, v.clamp(-LIMIT, LIMIT))),
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_break_at_missing_values_and_ranges_are_never_empty() {
        let s = segments([(0.0, Some(1.0)), (1.0, None), (2.0, Some(f64::NAN)), (3.0, Some(2.0)), (4.0, Some(3.0))]);
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(3.0, 2.0), (4.0, 3.0)]]);
        assert_eq!(range(std::iter::empty()), (-1.0, 1.0));
        let (lo, hi) = range([5.0, 5.0].into_iter());
        assert!(lo < 5.0 && hi > 5.0);
        let (lo, hi) = range([f64::MAX, -f64::MAX].into_iter());
        assert!(lo >= -1.2 * LIMIT && hi <= 1.2 * LIMIT, "padded by 6 % of the clamped span");
    }
}
