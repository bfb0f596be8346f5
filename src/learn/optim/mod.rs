//! Optimisers: first-order methods over a gradient ([`Adam`], [`Sgd`], with an optional [`L2`]
//! penalty) and the extended Kalman filters over an output Jacobian ([`Ekf`], global, and
//! [`Dekf`], node-decoupled), with [`Schedule`]s for annealing.

mod adam;
mod ekf;
mod schedule;
mod sgd;

pub use adam::Adam;
pub use ekf::{Dekf, Ekf, EkfSettings, node_groups};
pub use schedule::Schedule;
pub use sgd::Sgd;

/// A first-order optimiser: moves the trained values against a gradient.
pub trait Optimiser {
    /// One update of `theta` from the gradient `grad` of the loss.
    fn step(&mut self, theta: &mut [f64], grad: &[f64]);
}

/// An L2 penalty `lambda * Σ theta_i²` over the chosen values (Keras's `L2` regularizer; its
/// default `lambda` is 0.01).
#[derive(Clone, Debug, PartialEq)]
pub struct L2 {
    /// The weight of the penalty.
    pub lambda: f64,
    /// Which trained values it applies to.
    pub mask: Vec<bool>,
}

impl L2 {
    /// The penalty at `theta`.
    pub fn penalty(&self, theta: &[f64]) -> f64 {
        self.lambda * theta.iter().zip(&self.mask).filter(|(_, m)| **m).map(|(t, _)| t * t).sum::<f64>()
    }

    /// Adds the penalty's gradient `2 lambda theta_i` to `grad`.
    pub fn add_gradient(&self, theta: &[f64], grad: &mut [f64]) {
        for ((g, &t), &m) in grad.iter_mut().zip(theta).zip(&self.mask) {
            if m {
                *g += 2.0 * self.lambda * t;
            }
        }
    }
}
