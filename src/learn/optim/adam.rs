//! Adam, exactly as Keras 3 computes it.

use super::Optimiser;
use crate::exec::jit::split_each;

/// Adam with Keras's defaults (`lr = 1e-3`, `beta_1 = 0.9`, `beta_2 = 0.999`, `epsilon = 1e-7`)
/// and Keras 3's arithmetic: at update `t` (from 1),
/// `alpha = lr * sqrt(1 - beta_2^t) / (1 - beta_1^t)`, `m += (g - m) (1 - beta_1)`,
/// `v += (g² - v) (1 - beta_2)`, `theta -= m alpha / (sqrt(v) + epsilon)`. Keras's epsilon is the
/// "epsilon hat" of Kingma and Ba: it is added outside the bias correction of `v`.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// The learning rate.
    pub lr: f64,
    /// Decay of the first moment.
    pub beta_1: f64,
    /// Decay of the second moment.
    pub beta_2: f64,
    /// Added to the root of the second moment.
    pub epsilon: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
}

impl Adam {
    /// Adam over `n` values with Keras's defaults.
    pub fn new(n: usize) -> Self {
        Adam::with(n, 1e-3, 0.9, 0.999, 1e-7)
    }

    /// Adam over `n` values with these settings.
    pub fn with(n: usize, lr: f64, beta_1: f64, beta_2: f64, epsilon: f64) -> Self {
        Adam { lr, beta_1, beta_2, epsilon, m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// Updates done.
    pub fn updates(&self) -> u64 {
        self.t
    }

    /// The moments and the update count, to save a run (see [`Adam::restore`]).
    pub fn moments(&self) -> (&[f64], &[f64], u64) {
        (&self.m, &self.v, self.t)
    }

    /// Goes on from saved moments and update count; `false` (and nothing changed) when their
    /// lengths are not this optimiser's.
    pub fn restore(&mut self, m: &[f64], v: &[f64], t: u64) -> bool {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return false;
        }
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
        true
    }
}

/// Values per piece of an update (see [`split_each`]).
const PIECE: usize = 4096;

/// A piece of an update: the values, their gradients, and their two moments.
type Piece<'a> = (((&'a mut [f64], &'a [f64]), &'a mut [f64]), &'a mut [f64]);

impl Optimiser for Adam {
    fn step(&mut self, theta: &mut [f64], grad: &[f64]) {
        self.t += 1;
        let t = self.t as f64;
        let alpha = self.lr * (1.0 - self.beta_2.powf(t)).sqrt() / (1.0 - self.beta_1.powf(t));
        let (b1, b2, eps) = (1.0 - self.beta_1, 1.0 - self.beta_2, self.epsilon);
        let update = |(((theta, grad), m), v): Piece<'_>| {
            for (((x, &g), m), v) in theta.iter_mut().zip(grad).zip(m).zip(v) {
                *m += (g - *m) * b1;
                *v += (g * g - *v) * b2;
                *x -= *m * alpha / (v.sqrt() + eps);
            }
        };
        // Element by element, so a large model's update is shared with the helper core in
        // pieces, with the same bits.
        let pieces: Vec<_> = theta
            .chunks_mut(PIECE)
            .zip(grad.chunks(PIECE))
            .zip(self.m.chunks_mut(PIECE))
            .zip(self.v.chunks_mut(PIECE))
            .collect();
        split_each(pieces, update);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_steps_match_the_textbook_update() {
        // The first step moves each value by lr * s / (s + epsilon) against its gradient, with
        // s = sqrt(1 - beta_2) |g|: about lr whatever the gradient's size, less when the
        // gradient is so small that epsilon matters.
        let mut a = Adam::new(3);
        let mut x = [1.0, -2.0, 0.5];
        a.step(&mut x, &[4.0, -1e-3, 0.0]);
        let first = |g: f64| {
            let s = 0.001f64.sqrt() * g;
            1e-3 * s / (s + 1e-7)
        };
        assert!((x[0] - (1.0 - first(4.0))).abs() < 1e-15, "{}", x[0]);
        assert!((x[1] - (-2.0 + first(1e-3))).abs() < 1e-15, "{}", x[1]);
        assert!(first(1e-3) < 0.998e-3);
        assert_eq!(x[2], 0.5);
        // Against an independent implementation of the same recurrences.
        let (mut m, mut v, mut y) = (0.0f64, 0.0f64, 3.0f64);
        let mut a = Adam::with(1, 0.1, 0.8, 0.99, 1e-7);
        let mut x = [3.0];
        for t in 1..=50 {
            let g = 2.0 * y; // d/dy of y²
            m = 0.8 * m + 0.2 * g;
            v = 0.99 * v + 0.01 * g * g;
            let mhat = m / (1.0 - 0.8f64.powi(t));
            let vhat = v / (1.0 - 0.99f64.powi(t));
            // Keras's epsilon outside the correction is epsilon / sqrt(1 - beta_2^t) inside it.
            let eps_inside = 1e-7 / (1.0 - 0.99f64.powi(t)).sqrt();
            y -= 0.1 * mhat / (vhat.sqrt() + eps_inside);
            let g = [2.0 * x[0]];
            a.step(&mut x, &g);
            assert!((x[0] - y).abs() < 1e-9 * (1.0 + y.abs()), "t = {t}: {} vs {y}", x[0]);
        }
        assert!(x[0].abs() < 0.5, "Adam did not approach the minimum: {}", x[0]);
    }
}
