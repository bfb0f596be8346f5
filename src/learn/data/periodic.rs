//! The periodic cubic spline through equally spaced samples of one cycle: a curve known at
//! 0, 2, ..., 98 % of the gait cycle, evaluated at any phase, smooth (C²) across the seam.

/// A periodic interpolating cubic spline with period 1 through `n` equally spaced knots.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicSpline {
    /// Values at phases `i / n`.
    y: Vec<f64>,
    /// Second derivatives (with respect to phase) at the knots.
    m: Vec<f64>,
}

impl PeriodicSpline {
    /// The spline through `y[i]` at phase `i / y.len()`; `None` with fewer than 3 knots.
    pub fn new(y: &[f64]) -> Option<Self> {
        let n = y.len();
        if n < 3 {
            return None;
        }
        let h = 1.0 / n as f64;
        // M[i-1] + 4 M[i] + M[i+1] = 6 (y[i+1] - 2 y[i] + y[i-1]) / h², indices mod n.
        let d: Vec<f64> = (0..n).map(|i| 6.0 * (y[(i + 1) % n] - 2.0 * y[i] + y[(i + n - 1) % n]) / (h * h)).collect();
        Some(PeriodicSpline { y: y.to_vec(), m: solve_cyclic(&d) })
    }

    /// The value at `phase` (any real number; the period is 1).
    pub fn at(&self, phase: f64) -> f64 {
        let n = self.y.len();
        let x = phase.rem_euclid(1.0) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let t = x - i as f64;
        let j = (i + 1) % n;
        let h = 1.0 / n as f64;
        let u = 1.0 - t;
        u * self.y[i] + t * self.y[j] + h * h / 6.0 * ((u * u * u - u) * self.m[i] + (t * t * t - t) * self.m[j])
    }
}

/// Solves the cyclic system `x[i-1] + 4 x[i] + x[i+1] = d[i]` (indices mod n, n >= 3) by the
/// Sherman–Morrison form of the tridiagonal algorithm.
fn solve_cyclic(d: &[f64]) -> Vec<f64> {
    let n = d.len();
    // The corner entries (1 and 1) are moved into a rank-one update u vᵀ with u = (γ, 0.., 1),
    // v = (1, 0.., 1/γ); the tridiagonal part gets diagonal 4 - γ at 0 and 4 - 1/γ at n-1.
    let gamma = -4.0;
    let mut diag = vec![4.0; n];
    diag[0] -= gamma;
    diag[n - 1] -= 1.0 / gamma;
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = 1.0;
    let y = solve_tridiagonal(&diag, d);
    let z = solve_tridiagonal(&diag, &u);
    let factor = (y[0] + y[n - 1] / gamma) / (1.0 + z[0] + z[n - 1] / gamma);
    y.iter().zip(&z).map(|(yi, zi)| yi - factor * zi).collect()
}

/// Solves the tridiagonal system with off-diagonals 1 and the given diagonal (Thomas algorithm).
fn solve_tridiagonal(diag: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut x = vec![0.0; n];
    let mut beta = diag[0];
    x[0] = rhs[0] / beta;
    for i in 1..n {
        c[i] = 1.0 / beta;
        beta = diag[i] - c[i];
        x[i] = (rhs[i] - x[i - 1]) / beta;
    }
    for i in (0..n - 1).rev() {
        x[i] -= c[i + 1] * x[i + 1];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn passes_through_the_knots_and_is_periodic() {
        let y: Vec<f64> = (0..50).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let s = PeriodicSpline::new(&y).unwrap();
        for (i, v) in y.iter().enumerate() {
            assert!((s.at(i as f64 / 50.0) - v).abs() < 1e-12);
            assert!((s.at(i as f64 / 50.0 + 3.0) - v).abs() < 1e-11);
        }
        // C¹ and C² across a knot and across the seam. One-sided four-point differences are exact
        // on a cubic, so each side sees its own piece's derivatives (up to rounding).
        for x in [0.0, 0.2, 0.98] {
            let e = 1e-3;
            let side = |dir: f64| {
                let f: Vec<f64> = (0..4).map(|k| s.at(x + dir * k as f64 * e)).collect();
                let d1 = dir * (-11.0 * f[0] + 18.0 * f[1] - 9.0 * f[2] + 2.0 * f[3]) / (6.0 * e);
                let d2 = (2.0 * f[0] - 5.0 * f[1] + 4.0 * f[2] - f[3]) / (e * e);
                (d1, d2)
            };
            let ((l1, l2), (r1, r2)) = (side(-1.0), side(1.0));
            assert!((l1 - r1).abs() < 1e-6 * (1.0 + l1.abs()), "slope jumps at {x}: {l1} vs {r1}");
            assert!((l2 - r2).abs() < 1e-5 * (1.0 + l2.abs()), "curvature jumps at {x}: {l2} vs {r2}");
        }
    }

    #[test]
    fn reproduces_a_smooth_cycle() {
        let f = |p: f64| 3.0 * (TAU * p).sin() + (2.0 * TAU * p + 1.0).cos();
        let y: Vec<f64> = (0..50).map(|i| f(i as f64 / 50.0)).collect();
        let s = PeriodicSpline::new(&y).unwrap();
        // A cubic spline's error is O(h⁴ f''''): about 1e-4 here.
        let worst = (0..1000).map(|k| (s.at(k as f64 / 1000.0) - f(k as f64 / 1000.0)).abs()).fold(0.0, f64::max);
        assert!(worst < 2e-4, "{worst}");
        assert!(worst > 0.0);
        assert!(PeriodicSpline::new(&[1.0, 2.0]).is_none());
    }
}
