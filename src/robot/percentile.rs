//! A low percentile of a growing series, exact and cheap to read at any time: the gait metrics
//! read it after every control tick, so sorting the series each time would be quadratic.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// An `f64` ordered by [`f64::total_cmp`], so that it can live in a heap.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ordered(f64);

impl Eq for Ordered {}

impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The `percent`-th percentile, by nearest rank, of the values pushed so far: the k-th smallest of
/// n values with k = ⌈percent · n / 100⌉ (at least 1). Each push is O(log n); reading is O(1).
#[derive(Clone, Debug)]
pub struct Percentile {
    percent: u64,
    /// The k smallest values, the largest of them on top: the answer.
    low: BinaryHeap<Ordered>,
    /// The other n − k, the smallest on top.
    high: BinaryHeap<Reverse<Ordered>>,
}

impl Percentile {
    /// A percentile in 0..=100 (clamped): 0 is the minimum, 50 the median, 100 the maximum.
    pub fn new(percent: u64) -> Percentile {
        Percentile { percent: percent.min(100), low: BinaryHeap::new(), high: BinaryHeap::new() }
    }

    /// How many values have been pushed.
    pub fn len(&self) -> usize {
        self.low.len() + self.high.len()
    }

    /// Whether no value has been pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds a value; NaN is ignored (a percentile of numbers has no place for it).
    pub fn push(&mut self, x: f64) {
        if x.is_nan() {
            return;
        }
        let x = Ordered(x);
        match self.low.peek() {
            Some(&top) if x > top => self.high.push(Reverse(x)),
            _ => self.low.push(x),
        }
        let n = self.len() as u64;
        let k = ((n * self.percent).div_ceil(100)).max(1) as usize;
        // One push moves k by at most one, so these loops run at most once each.
        while self.low.len() > k {
            if let Some(v) = self.low.pop() {
                self.high.push(Reverse(v));
            }
        }
        while self.low.len() < k {
            match self.high.pop() {
                Some(Reverse(v)) => self.low.push(v),
                None => break,
            }
        }
    }

    /// The percentile of the values so far, `None` before the first.
    pub fn value(&self) -> Option<f64> {
        self.low.peek().map(|v| v.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nearest-rank percentile by sorting, the definition itself.
    fn by_sorting(values: &[f64], percent: u64) -> Option<f64> {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let k = ((v.len() as u64 * percent).div_ceil(100)).max(1) as usize;
        v.get(k - 1).copied()
    }

    #[test]
    fn agrees_with_sorting_after_every_push() {
        // A deterministic scramble with repeats, negatives and a trend.
        let values: Vec<f64> =
            (0..3000u64).map(|i| ((i * 7919) % 1013) as f64 * 0.01 - 3.0 + i as f64 * 1e-4).collect();
        for percent in [0, 1, 5, 50, 95, 100] {
            let mut p = Percentile::new(percent);
            assert_eq!(p.value(), None);
            for (n, &x) in values.iter().enumerate() {
                p.push(x);
                assert_eq!(p.value(), by_sorting(&values[..=n], percent), "{percent} % after {} values", n + 1);
            }
        }
    }

    #[test]
    fn small_series_and_ties() {
        let mut p = Percentile::new(5);
        // Fewer than 20 values: the 5th percentile is the smallest.
        for x in [3.0, 1.0, 2.0] {
            p.push(x);
        }
        assert_eq!(p.value(), Some(1.0));
        // 21 values, 2 of them the smallest: rank ⌈1.05⌉ = 2.
        let mut p = Percentile::new(5);
        for k in 0..21 {
            p.push(if k < 2 { -1.0 } else { k as f64 });
        }
        assert_eq!((p.len(), p.value()), (21, Some(-1.0)));
        p.push(f64::NAN);
        assert_eq!(p.len(), 21);
    }
}
