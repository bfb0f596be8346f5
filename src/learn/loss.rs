//! Losses over a trajectory: functions of the observed neurons' values at chosen steps.

/// A loss that is a sum of terms, one per observed step, each a function of the observed
/// neurons' values at that step (at the step's start: after `k` steps, with the inputs of row
/// `k`).
pub trait Loss {
    /// Whether the loss has a term at step `k` (0 is the initial state).
    fn observes(&self, k: usize) -> bool;

    /// The term at step `k` from the observed `values` (in the problem's target order), with its
    /// gradient with respect to them written into `grad` (as long as `values`).
    fn term(&mut self, k: usize, values: &[f64], grad: &mut [f64]) -> f64;
}

/// E = (1/N) Σ ½ ‖S_d − S‖² over N samples (seed 000, eqs. 2–3): a sample is one observed step
/// and the values desired there (several samples may share a step). A NaN desired value is a
/// missing target: it adds nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeanSquared {
    /// `(step, desired values)`.
    samples: Vec<(usize, Vec<f64>)>,
    /// The samples of each step (a scan per step would make long runs quadratic).
    by_step: std::collections::HashMap<usize, Vec<usize>>,
}

impl MeanSquared {
    /// A loss over these samples.
    pub fn new(samples: Vec<(usize, Vec<f64>)>) -> Self {
        let mut by_step: std::collections::HashMap<usize, Vec<usize>> = std::collections::HashMap::new();
        for (i, s) in samples.iter().enumerate() {
            by_step.entry(s.0).or_default().push(i);
        }
        MeanSquared { samples, by_step }
    }

    /// Number of samples N.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The samples.
    pub fn samples(&self) -> &[(usize, Vec<f64>)] {
        &self.samples
    }
}

impl Loss for MeanSquared {
    fn observes(&self, k: usize) -> bool {
        self.by_step.contains_key(&k)
    }

    fn term(&mut self, k: usize, values: &[f64], grad: &mut [f64]) -> f64 {
        grad.fill(0.0);
        let Some(ids) = self.by_step.get(&k) else { return 0.0 };
        let n = self.samples.len() as f64;
        let mut e = 0.0;
        for &i in ids {
            for ((g, &s), &d) in grad.iter_mut().zip(values).zip(&self.samples[i].1) {
                if d.is_nan() {
                    continue;
                }
                let r = s - d;
                e += 0.5 * r * r;
                *g += r / n;
            }
        }
        e / n
    }
}
