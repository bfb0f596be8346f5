//! Whether an explicit method can be stable on a circuit at a given step.
//!
//! A neuron without feedback onto itself relaxes as `eps * V' = -V + ...`: the eigenvalue
//! `-1/eps` (its lag mode). An explicit method stays stable on it only while `h / eps` lies in
//! the method's real stability interval: `h <= 2 eps` for Euler (so `h = eps`, the unit delay,
//! is fine) and `h <= 2.785 eps` for RK4. Beyond that the lag mode grows by a factor above 1
//! every step and the run diverges, however smooth the true solution is. The check uses the
//! smallest eps among the state neurons, the fastest lag.
//!
//! Dopri5 picks its own step, so it never goes unstable; but on a stiff circuit its step is held
//! near `3.3 * eps_min` by stability for the whole run. It is reported when the delays spread
//! over more than [`STIFF_RATIO`] (the stiffness ratio), where an implicit method takes steps
//! many times larger. The implicit method, [`Method::Rodas4`], is never reported.

use super::Method;

/// Real stability limit of explicit Euler: `|1 + z| <= 1` on `[-2, 0]`.
pub const EULER_LIMIT: f64 = 2.0;
/// Real stability limit of classic RK4: `1 + z + z²/2 + z³/6 + z⁴/24` reaches -1 at z = -2.785.
pub const RK4_LIMIT: f64 = 2.785;
/// Real stability limit of Dormand–Prince 5(4) (for messages only).
pub const DOPRI5_LIMIT: f64 = 3.3;
/// An eps spread above this makes an adaptive explicit method worth a warning.
pub const STIFF_RATIO: f64 = 1e4;

/// Why an explicit method is a poor fit for a circuit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stiffness {
    /// The fixed step is past the stability bound of the state neuron with the smallest eps.
    Unstable {
        /// Index of that neuron in the state vector.
        index: usize,
        /// Its eps.
        eps: f64,
        /// The largest stable step, `limit * eps`.
        max_dt: f64,
    },
    /// The adaptive explicit step will be bounded by the fastest neuron throughout.
    Stiff {
        /// Index of the state neuron with the smallest eps.
        index: usize,
        /// The smallest eps.
        eps_min: f64,
        /// The largest eps.
        eps_max: f64,
    },
}

/// Checks `method` with step `dt` against the state neurons' delays `eps` (all > 0).
pub fn check(method: Method, dt: f64, eps: &[f64]) -> Option<Stiffness> {
    let (index, &eps_min) = eps.iter().enumerate().filter(|e| *e.1 > 0.0).min_by(|a, b| a.1.total_cmp(b.1))?;
    let limit = match method {
        Method::Euler => EULER_LIMIT,
        Method::Rk4 => RK4_LIMIT,
        Method::Dopri5 { .. } => {
            let eps_max = eps.iter().copied().fold(eps_min, f64::max);
            return (eps_max / eps_min > STIFF_RATIO).then_some(Stiffness::Stiff { index, eps_min, eps_max });
        }
        Method::Rodas4 { .. } => return None,
    };
    let max_dt = limit * eps_min;
    (dt > max_dt).then_some(Stiffness::Unstable { index, eps: eps_min, max_dt })
}

/// `x` rounded down to three significant digits, for a step bound that is safe to type back.
pub fn round_down(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let scale = 10f64.powi(x.log10().floor() as i32 - 2);
    let r = (x / scale).floor() * scale;
    // Undo representation error so that 2.78e-3 prints as such.
    let r: f64 = format!("{r:.3e}").parse().unwrap_or(r);
    if r > x { r - scale } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_unit_delay_is_stable_and_twice_eps_is_the_edge() {
        let eps = [0.5, 0.1, 2.0];
        assert_eq!(check(Method::Euler, 0.1, &eps), None);
        assert_eq!(check(Method::Euler, 0.2, &eps), None);
        assert_eq!(check(Method::Euler, 0.2001, &eps), Some(Stiffness::Unstable { index: 1, eps: 0.1, max_dt: 0.2 }));
    }

    #[test]
    fn rk4_limit_is_its_real_stability_interval() {
        // |R(-2.785)| is just below 1, |R(-2.786)| just above.
        let r = |z: f64| 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
        assert!(r(-RK4_LIMIT).abs() < 1.0 && r(-2.786).abs() > 1.0);
        let eps = [1.0, 1e-3];
        assert_eq!(check(Method::Rk4, 2.7e-3, &eps), None);
        match check(Method::Rk4, 0.01, &eps) {
            Some(Stiffness::Unstable { index: 1, eps, max_dt }) => {
                assert_eq!(eps, 1e-3);
                assert!((max_dt - 2.785e-3).abs() < 1e-15);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn dopri5_reports_a_wide_spread_and_rodas4_nothing() {
        let dopri = Method::Dopri5 { rtol: 1e-6, atol: 1e-9 };
        assert_eq!(check(dopri, 0.1, &[1.0, 1e-3]), None);
        assert_eq!(check(dopri, 0.1, &[1.0, 1e-6]), Some(Stiffness::Stiff { index: 1, eps_min: 1e-6, eps_max: 1.0 }));
        assert_eq!(check(Method::Rodas4 { rtol: 1e-6, atol: 1e-9 }, 10.0, &[1.0, 1e-9]), None);
        assert_eq!(check(Method::Rk4, 10.0, &[]), None);
    }

    #[test]
    fn bounds_round_down() {
        assert_eq!(round_down(2.785e-3), 2.78e-3);
        assert_eq!(round_down(0.2), 0.2);
        assert_eq!(round_down(2.785), 2.78);
        assert_eq!(round_down(123456.0), 123000.0);
        assert!(round_down(2.785e-9) <= 2.785e-9);
    }
}
