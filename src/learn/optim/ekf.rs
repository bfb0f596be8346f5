//! Extended Kalman filter training (Puskorius & Feldkamp): the trained values are the state of
//! a random walk, `theta_{k+1} = theta_k + omega`, `omega ~ N(0, Q)`, observed through the
//! circuit, `y_k = h(theta_k) + nu`, `nu ~ N(0, R)`.
//!
//! With `H` the Jacobian of the observed values with respect to theta (`obs × n`, as
//! [`crate::learn::Rtrl::jacobian`] gives it; Haykin's `H` is its transpose) and the innovation
//! `xi = target - prediction`, one update is
//!
//! ```text
//! A = (R + H P Hᵀ)⁻¹          K = P Hᵀ A          theta += eta K xi
//! P = (P - K H P + Q) / lambda
//! ```
//!
//! with `P0 = p0 I`, `Q = q I`, `R = r I`, a learning rate `eta` and a forgetting factor
//! `lambda` (1: none); `q`, `r` and `eta` may be annealed ([`Schedule`]). P is kept symmetric.
//! The decoupled filter ([`Dekf`]) keeps one block of P per group of values (usually the values
//! feeding one neuron: [`node_groups`]); `A` is shared, `A = (R + Σ_i H_i P_i H_iᵀ)⁻¹`, and each
//! group is updated with its own block: O(Σ n_i² obs) per update rather than O(n² obs). An
//! innovation that is NaN (a missing target) drops that output from the update.

use super::Schedule;
use crate::learn::{LearnError, Problem, Wrt};
use nalgebra::{DMatrix, DVector};

/// The filter's settings. The defaults are the Čerňanský toolbox's (P0 = 1000 I, R = 100 I,
/// Q = 1e-5 I, eta = 1, lambda = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EkfSettings {
    /// `P0 = p0 I`.
    pub p0: f64,
    /// `Q = q I` at each update.
    pub q: Schedule,
    /// `R = r I` at each update.
    pub r: Schedule,
    /// The learning rate multiplying the gain.
    pub eta: Schedule,
    /// The forgetting factor, in (0, 1].
    pub lambda: f64,
}

impl Default for EkfSettings {
    fn default() -> Self {
        EkfSettings {
            p0: 1000.0,
            q: Schedule::Constant(1e-5),
            r: Schedule::Constant(100.0),
            eta: Schedule::Constant(1.0),
            lambda: 1.0,
        }
    }
}

impl EkfSettings {
    fn check(&self) -> Result<(), LearnError> {
        let ok = self.p0.is_finite()
            && self.p0 > 0.0
            && self.q.is_valid()
            && self.r.is_valid()
            && self.eta.is_valid()
            && self.lambda > 0.0
            && self.lambda <= 1.0;
        if ok {
            Ok(())
        } else {
            Err(LearnError::Optimiser(format!(
                "EKF settings must have p0 > 0, finite schedules and 0 < lambda <= 1: {self:?}"
            )))
        }
    }
}

/// The observed outputs with a finite innovation, and the checks shared by both filters.
fn usable(h: &[f64], xi: &[f64], n: usize) -> Result<Vec<usize>, LearnError> {
    if h.len() != xi.len() * n {
        return Err(LearnError::Optimiser(format!(
            "the Jacobian has {} entries, {} outputs × {n} values need {}",
            h.len(),
            xi.len(),
            xi.len() * n
        )));
    }
    Ok((0..xi.len()).filter(|&o| xi[o].is_finite()).collect())
}

/// `(R + S)⁻¹` for the symmetric positive-definite `R + S`, by Cholesky (LU if rounding has
/// made it indefinite).
fn inverse(mut s: DMatrix<f64>, r: f64) -> Result<DMatrix<f64>, LearnError> {
    for i in 0..s.nrows() {
        s[(i, i)] += r;
    }
    if let Some(c) = s.clone().cholesky() {
        return Ok(c.inverse());
    }
    s.try_inverse().ok_or_else(|| LearnError::Optimiser("R + H P Hᵀ is singular: give R > 0".into()))
}

/// The global EKF: one covariance over all the trained values.
#[derive(Clone, Debug)]
pub struct Ekf {
    settings: EkfSettings,
    p: DMatrix<f64>,
    t: usize,
}

impl Ekf {
    /// A filter over `n` values.
    pub fn new(n: usize, settings: EkfSettings) -> Result<Self, LearnError> {
        settings.check()?;
        Ok(Ekf { settings, p: DMatrix::identity(n, n) * settings.p0, t: 0 })
    }

    /// The covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Updates done.
    pub fn updates(&self) -> usize {
        self.t
    }

    /// One update of `theta` from the Jacobian `h` (outputs × values, row by row) and the
    /// innovation `xi` (target − prediction, per output).
    pub fn update(&mut self, theta: &mut [f64], h: &[f64], xi: &[f64]) -> Result<(), LearnError> {
        let n = theta.len();
        if self.p.nrows() != n {
            return Err(LearnError::Optimiser(format!("the filter has {} values, {n} given", self.p.nrows())));
        }
        let rows = usable(h, xi, n)?;
        let (q, r, eta) = (self.settings.q.at(self.t), self.settings.r.at(self.t), self.settings.eta.at(self.t));
        self.t += 1;
        let hm = DMatrix::from_fn(rows.len(), n, |i, j| h[rows[i] * n + j]);
        let e = DVector::from_iterator(rows.len(), rows.iter().map(|&o| xi[o]));
        let ph = &self.p * hm.transpose();
        let a = inverse(&hm * &ph, r)?;
        let k = ph * a;
        let step = &k * e * eta;
        for (x, d) in theta.iter_mut().zip(step.iter()) {
            *x += d;
        }
        let khp = &k * (&hm * &self.p);
        self.p -= khp;
        for i in 0..n {
            self.p[(i, i)] += q;
        }
        self.p /= self.settings.lambda;
        self.p = (&self.p + self.p.transpose()) * 0.5;
        Ok(())
    }
}

/// The decoupled EKF: one covariance block per group of values.
#[derive(Clone, Debug)]
pub struct Dekf {
    settings: EkfSettings,
    groups: Vec<Vec<usize>>,
    blocks: Vec<DMatrix<f64>>,
    n: usize,
    t: usize,
}

impl Dekf {
    /// A filter over `n` values in `groups` (disjoint lists of indices; values in no group are
    /// not updated).
    pub fn new(n: usize, groups: Vec<Vec<usize>>, settings: EkfSettings) -> Result<Self, LearnError> {
        settings.check()?;
        let mut seen = vec![false; n];
        for g in &groups {
            for &i in g {
                if i >= n || seen[i] {
                    return Err(LearnError::Optimiser(format!("value {i} is outside 0..{n} or in two groups")));
                }
                seen[i] = true;
            }
        }
        let blocks = groups.iter().map(|g| DMatrix::identity(g.len(), g.len()) * settings.p0).collect();
        Ok(Dekf { settings, groups, blocks, n, t: 0 })
    }

    /// The covariance block of each group.
    pub fn blocks(&self) -> &[DMatrix<f64>] {
        &self.blocks
    }

    /// The groups.
    pub fn groups(&self) -> &[Vec<usize>] {
        &self.groups
    }

    /// One update of `theta` from the Jacobian `h` (outputs × values, row by row) and the
    /// innovation `xi`.
    pub fn update(&mut self, theta: &mut [f64], h: &[f64], xi: &[f64]) -> Result<(), LearnError> {
        let n = theta.len();
        if n != self.n {
            return Err(LearnError::Optimiser(format!("the filter has {} values, {n} given", self.n)));
        }
        let rows = usable(h, xi, n)?;
        let (q, r, eta) = (self.settings.q.at(self.t), self.settings.r.at(self.t), self.settings.eta.at(self.t));
        self.t += 1;
        let m = rows.len();
        let hs: Vec<DMatrix<f64>> =
            self.groups.iter().map(|g| DMatrix::from_fn(m, g.len(), |i, j| h[rows[i] * n + g[j]])).collect();
        let phs: Vec<DMatrix<f64>> = self.blocks.iter().zip(&hs).map(|(p, hi)| p * hi.transpose()).collect();
        let mut s = DMatrix::zeros(m, m);
        for (hi, phi) in hs.iter().zip(&phs) {
            s += hi * phi;
        }
        let a = inverse(s, r)?;
        let e = DVector::from_iterator(m, rows.iter().map(|&o| xi[o]));
        for (((g, p), hi), phi) in self.groups.iter().zip(&mut self.blocks).zip(&hs).zip(phs) {
            let k = phi * &a;
            let step = &k * &e * eta;
            for (&i, d) in g.iter().zip(step.iter()) {
                theta[i] += d;
            }
            let khp = &k * (hi * &*p);
            *p -= khp;
            for i in 0..g.len() {
                p[(i, i)] += q;
            }
            *p /= self.settings.lambda;
            *p = (&*p + p.transpose()) * 0.5;
        }
        Ok(())
    }
}

/// Node-decoupled groups for a problem: the trained params read by each neuron's equation
/// (each param in the group of the first neuron, in declaration order, that reads it), then one
/// group per remaining trained value (initial values, params no equation reads).
pub fn node_groups(problem: &Problem) -> Vec<Vec<usize>> {
    let c = problem.circuit();
    let wrt = &problem.spec().wrt;
    let mut group_of: Vec<Option<usize>> = vec![None; wrt.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for neuron in &c.neurons {
        let Some(rhs) = neuron.rhs else { continue };
        let reads: Vec<usize> = c
            .exprs
            .subtree(rhs)
            .into_iter()
            .filter_map(|id| match c.exprs.get(id) {
                crate::ir::Expr::Param(p) => Some(p),
                _ => None,
            })
            .collect();
        let mut g = Vec::new();
        for (w, x) in wrt.iter().enumerate() {
            if let Wrt::Param(p) = *x
                && group_of[w].is_none()
                && reads.contains(&p)
            {
                group_of[w] = Some(groups.len());
                g.push(w);
            }
        }
        if !g.is_empty() {
            groups.push(g);
        }
    }
    for (w, g) in group_of.iter().enumerate() {
        if g.is_none() {
            groups.push(vec![w]);
        }
    }
    groups
}
