//! Values that change with the update count: annealed noise covariances and learning rates.

/// A value as a function of the update count `t` (0 for the first update).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Schedule {
    /// Always the same.
    Constant(f64),
    /// From `start` to `end` in `steps` updates on a log scale (each update multiplies by the
    /// same factor), then `end`: e.g. R from 100 to 5 and Q from 1e-2 to 1e-6, as the rnntool
    /// EKF anneals them.
    Geometric {
        /// The value at `t = 0`.
        start: f64,
        /// The value from `t = steps` on.
        end: f64,
        /// Updates to go from one to the other.
        steps: usize,
    },
    /// From `start` to `end` in `steps` updates in equal increments, then `end`.
    Linear {
        /// The value at `t = 0`.
        start: f64,
        /// The value from `t = steps` on.
        end: f64,
        /// Updates to go from one to the other.
        steps: usize,
    },
}

impl Schedule {
    /// The value at update `t`.
    pub fn at(&self, t: usize) -> f64 {
        match *self {
            Schedule::Constant(v) => v,
            Schedule::Geometric { start, end, steps } => {
                if t >= steps {
                    end
                } else {
                    start * (end / start).powf(t as f64 / steps as f64)
                }
            }
            Schedule::Linear { start, end, steps } => {
                if t >= steps {
                    end
                } else {
                    start + (end - start) * (t as f64 / steps as f64)
                }
            }
        }
    }

    /// Whether every value is finite and the geometric ends have one sign (not 0).
    pub fn is_valid(&self) -> bool {
        match *self {
            Schedule::Constant(v) => v.is_finite(),
            Schedule::Geometric { start, end, .. } => {
                start.is_finite() && end.is_finite() && start != 0.0 && (start > 0.0) == (end > 0.0)
            }
            Schedule::Linear { start, end, .. } => start.is_finite() && end.is_finite(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_reach_their_ends() {
        let g = Schedule::Geometric { start: 100.0, end: 5.0, steps: 10 };
        assert_eq!(g.at(0), 100.0);
        assert!((g.at(5) - (100.0f64 * 5.0).sqrt()).abs() < 1e-12);
        assert_eq!(g.at(10), 5.0);
        assert_eq!(g.at(1000), 5.0);
        // Each update multiplies by the same factor.
        let r = g.at(3) / g.at(2);
        assert!((g.at(8) / g.at(7) - r).abs() < 1e-12);
        let l = Schedule::Linear { start: 1.0, end: 0.0, steps: 4 };
        assert_eq!([l.at(0), l.at(1), l.at(2), l.at(4), l.at(9)], [1.0, 0.75, 0.5, 0.0, 0.0]);
        assert_eq!(Schedule::Constant(3.0).at(7), 3.0);
        assert!(!Schedule::Geometric { start: 0.0, end: 1.0, steps: 3 }.is_valid());
        assert!(!Schedule::Constant(f64::NAN).is_valid());
    }
}
