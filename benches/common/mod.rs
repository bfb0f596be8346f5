//! Summaries shared by the benches: each records one figure per criterion sample and prints the
//! median and the best of the last [`SAMPLES`] (criterion's measurement samples follow warm-up).

/// Criterion's sample size in these benches.
pub const SAMPLES: usize = 10;

/// Median of the last [`SAMPLES`] records.
pub fn median(v: &[f64]) -> Option<f64> {
    let mut last: Vec<f64> = v[v.len().saturating_sub(SAMPLES)..].to_vec();
    if last.is_empty() {
        return None;
    }
    last.sort_by(f64::total_cmp);
    let m = last.len() / 2;
    Some(if last.len() % 2 == 1 { last[m] } else { 0.5 * (last[m - 1] + last[m]) })
}

/// The fastest of the last [`SAMPLES`] records.
pub fn best(v: &[f64]) -> Option<f64> {
    v[v.len().saturating_sub(SAMPLES)..].iter().copied().min_by(f64::total_cmp)
}
