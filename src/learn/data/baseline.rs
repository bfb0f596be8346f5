//! Seed 000's error measure and the two predictors any learned one must beat: persistence
//! (S(t+1) = S(t)) and linear extrapolation (S(t+1) = 2 S(t) − S(t−1)).

use super::gait::{N_JOINTS, Sequence, Split, WARMUP};

/// Seed 000's E (eqs. 2–3): the mean over samples k of ½‖S_d(k) − S(k)‖².
///
/// `predicted` and `desired` pair up sample by sample; they must have equal lengths (a caller's
/// bug otherwise, so it panics). An empty set has E = 0.
pub fn error<P: AsRef<[f64]>, D: AsRef<[f64]>>(predicted: &[P], desired: &[D]) -> f64 {
    assert_eq!(predicted.len(), desired.len(), "predictions and targets differ in number");
    if desired.is_empty() {
        return 0.0;
    }
    let total: f64 = predicted
        .iter()
        .zip(desired)
        .map(|(p, d)| 0.5 * p.as_ref().iter().zip(d.as_ref()).map(|(a, b)| (b - a) * (b - a)).sum::<f64>())
        .sum();
    total / desired.len() as f64
}

/// Persistence: each target predicted by the sample before it.
pub fn persistence(seq: &Sequence) -> Vec<[f64; N_JOINTS]> {
    (WARMUP..seq.samples.len()).map(|k| seq.samples[k - 1]).collect()
}

/// Linear extrapolation from the two samples before each target: 2 S(t) − S(t−1).
pub fn linear(seq: &Sequence) -> Vec<[f64; N_JOINTS]> {
    (WARMUP..seq.samples.len())
        .map(|k| {
            let (a, b) = (seq.samples[k - 1], seq.samples[k - 2]);
            std::array::from_fn(|j| 2.0 * a[j] - b[j])
        })
        .collect()
}

/// A predictor's E on the training tests (all 2400 targets pooled) and on the test set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scores {
    /// E over the training tests' targets.
    pub train: f64,
    /// E over the test set's targets.
    pub test: f64,
}

/// The E of `predict` (one prediction per target of a sequence) on `split`.
pub fn score(split: &Split, predict: impl Fn(&Sequence) -> Vec<[f64; N_JOINTS]>) -> Scores {
    let (mut pred, mut want) = (Vec::new(), Vec::new());
    for s in &split.train {
        pred.extend(predict(s));
        want.extend_from_slice(s.targets());
    }
    Scores { train: error(&pred, &want), test: error(&predict(&split.test), split.test.targets()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_is_half_the_mean_squared_norm() {
        assert_eq!(error(&[[1.0, 2.0], [0.0, 0.0]], &[[1.0, 0.0], [3.0, 4.0]]), (0.5 * 4.0 + 0.5 * 25.0) / 2.0);
        assert_eq!(error::<[f64; 1], [f64; 1]>(&[], &[]), 0.0);
    }

    #[test]
    fn the_baselines_are_exact_on_what_they_assume() {
        // A constant is persistence's fixed point, a ramp linear extrapolation's.
        let ramp = Sequence { samples: (0..10).map(|k| [k as f64 * 0.25; N_JOINTS]).collect() };
        let flat = Sequence { samples: vec![[0.3; N_JOINTS]; 10] };
        assert_eq!(error(&linear(&ramp), ramp.targets()), 0.0);
        assert_eq!(error(&persistence(&flat), flat.targets()), 0.0);
        // On the ramp, persistence is off by one step, 0.25 in each of the 10 joints.
        assert_eq!(error(&persistence(&ramp), ramp.targets()), 0.5 * 10.0 * 0.0625);
        assert_eq!(persistence(&ramp).len(), 10 - WARMUP);
    }
}
