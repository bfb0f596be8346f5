//! Stochastic gradient descent with momentum, as Keras computes it.

use super::Optimiser;

/// SGD: `m = momentum * m - lr * g; theta += m` (with momentum 0, `theta -= lr * g`). Keras's
/// defaults are `lr = 0.01`, `momentum = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sgd {
    /// The learning rate.
    pub lr: f64,
    /// The momentum (0 for plain gradient descent).
    pub momentum: f64,
    velocity: Vec<f64>,
}

impl Sgd {
    /// SGD over `n` values.
    pub fn new(n: usize, lr: f64, momentum: f64) -> Self {
        Sgd { lr, momentum, velocity: vec![0.0; n] }
    }
}

impl Optimiser for Sgd {
    fn step(&mut self, theta: &mut [f64], grad: &[f64]) {
        for ((t, &g), m) in theta.iter_mut().zip(grad).zip(&mut self.velocity) {
            *m = -g * self.lr + *m * self.momentum;
            *t += *m;
        }
    }
}
