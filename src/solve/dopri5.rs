//! Adaptive Dormand–Prince 5(4) with first-same-as-last and standard step-size control.

use super::first_step::{Control, initial_step};
use super::{MAX_ADAPTIVE_STEPS, Rhs, SolveError, Stats, check_finite, derivative, min_step};

// Butcher tableau (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// The 5th-order weights double as the last stage row, which is what makes FSAL work.
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;

// Error weights: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Step-size control for a 4th-order error estimate.
const CONTROL: super::Controller = super::Controller { exponent: 0.2, fac_max: 5.0, fac_reject: 1.0 };
/// A final step up to this much longer than the controlled step is stretched to reach t1,
/// rather than leaving a tiny last step.
const STRETCH: f64 = 1.01;

/// Scratch and step memory for Dopri5.
#[derive(Clone, Debug)]
pub(super) struct Dopri5 {
    rtol: f64,
    atol: f64,
    /// Step size to try next, carried across calls; `None` until the first accepted step.
    h_next: Option<f64>,
    k: [Vec<f64>; 7],
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
}

impl Dopri5 {
    pub(super) fn new(n: usize, rtol: f64, atol: f64) -> Self {
        Dopri5 {
            rtol,
            atol,
            h_next: None,
            k: std::array::from_fn(|_| vec![0.0; n]),
            ytmp: vec![0.0; n],
            ynew: vec![0.0; n],
        }
    }

    /// Integrates from t0 to t1 (t1 > t0, both finite, checked by the caller), starting with
    /// the remembered step, else `h_first`, else the automatic starting step.
    pub(super) fn advance<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        h_first: Option<f64>,
        stats: &mut Stats,
    ) -> Result<(), SolveError> {
        let given = self.h_next.or(h_first);
        if given.is_some_and(|h| h.is_nan() || h <= 0.0) || !super::tolerances_usable(self.rtol, self.atol) {
            return Err(SolveError::StepTooSmall { t: t0, h: given.unwrap_or(f64::NAN) });
        }
        // FSAL is only used within a call: the caller may change y or the system between
        // calls, so the first stage is re-evaluated at t0 (one extra evaluation per call).
        derivative(sys, t0, y, &mut self.k[0], stats);
        let mut h = match given {
            Some(h) => h,
            None => {
                let c = Control { rtol: self.rtol, atol: self.atol, exponent: CONTROL.exponent };
                let [k1, k2, ..] = &mut self.k;
                initial_step(sys, &c, t0, y, k1, t1 - t0, (&mut self.ytmp, k2), stats)
            }
        };
        let mut t = t0;
        let mut after_reject = false;
        // First non-finite state of the latest rejected trial, reported if h then collapses.
        let mut bad: Option<(usize, f64, f64)> = None;
        let mut tries: u64 = 0;
        loop {
            tries += 1;
            if tries > MAX_ADAPTIVE_STEPS {
                return Err(SolveError::TooManySteps { t, h, steps: tries - 1 });
            }
            let rest = t1 - t;
            let last = rest <= h * STRETCH;
            let hs = if last { rest } else { h };
            if !last && hs < min_step(t) {
                return Err(match bad {
                    Some((index, t, value)) => SolveError::NonFinite { index, t, value },
                    None => SolveError::StepTooSmall { t, h: hs },
                });
            }
            // Land exactly on t1 rather than on t + (t1 - t), which may round differently.
            let t_new = if last { t1 } else { t + hs };
            let err = self.trial(sys, y, t, hs, t_new, stats);

            if err <= 1.0 {
                stats.steps += 1;
                y.copy_from_slice(&self.ynew);
                // FSAL: the last stage was evaluated at (t_new, y_new).
                self.k.swap(0, 6);
                t = t_new;
                check_finite(y, t)?;
                let proposal = CONTROL.accepted(err, hs, after_reject);
                after_reject = false;
                bad = None;
                if last {
                    // A step shortened to hit t1 says little about the natural step size, so
                    // do not let it shrink the memory below the step it was cut from.
                    self.h_next = Some(proposal.max(h));
                    return Ok(());
                }
                h = proposal;
            } else {
                stats.rejected += 1;
                h = CONTROL.rejected(err, hs, after_reject);
                after_reject = true;
                bad = self.ynew.iter().position(|v| !v.is_finite()).map(|index| (index, t_new, self.ynew[index]));
            }
        }
    }

    /// Computes stages 2..7 of a step of size `hs` from (t, y), with `k[0]` = f(t, y) already
    /// set; leaves the 5th-order solution in `ynew`, f(t_new, ynew) in `k[6]`, and returns the
    /// scaled RMS error estimate (NaN/inf if the stages overflowed).
    fn trial<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &[f64],
        t: f64,
        hs: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> f64 {
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let ytmp = &mut self.ytmp[..];
        let ynew = &mut self.ynew[..];

        combine(ytmp, y, hs, &[(A21, k1)]);
        derivative(sys, t + C2 * hs, ytmp, k2, stats);
        combine(ytmp, y, hs, &[(A31, k1), (A32, k2)]);
        derivative(sys, t + C3 * hs, ytmp, k3, stats);
        combine(ytmp, y, hs, &[(A41, k1), (A42, k2), (A43, k3)]);
        derivative(sys, t + C4 * hs, ytmp, k4, stats);
        combine(ytmp, y, hs, &[(A51, k1), (A52, k2), (A53, k3), (A54, k4)]);
        derivative(sys, t + C5 * hs, ytmp, k5, stats);
        combine(ytmp, y, hs, &[(A61, k1), (A62, k2), (A63, k3), (A64, k4), (A65, k5)]);
        derivative(sys, t_new, ytmp, k6, stats);
        combine(ynew, y, hs, &[(A71, k1), (A73, k3), (A74, k4), (A75, k5), (A76, k6)]);
        derivative(sys, t_new, ynew, k7, stats);

        let mut sum = 0.0;
        for (i, (&yi, &yn)) in y.iter().zip(&*ynew).enumerate() {
            let e = hs * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let scale = self.atol + self.rtol * yi.abs().max(yn.abs());
            sum += (e / scale) * (e / scale);
        }
        // Lengths are nonzero here: the caller returns early for empty systems.
        (sum / y.len() as f64).sqrt()
    }
}

/// out = y + h * sum(a_j * k_j), summed per element in the tableau's order.
fn combine(out: &mut [f64], y: &[f64], h: f64, terms: &[(f64, &Vec<f64>)]) {
    for (i, (o, &yi)) in out.iter_mut().zip(y).enumerate() {
        let mut acc = 0.0;
        for (a, k) in terms {
            acc += a * k[i];
        }
        *o = yi + h * acc;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_systems::*;
    use super::super::*;
    use super::*;

    fn dist(y: &[f64], e: &[f64]) -> f64 {
        y.iter().zip(e).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn tableau_satisfies_order_conditions() {
        let c = [0.0, C2, C3, C4, C5, 1.0, 1.0];
        let a: [&[f64]; 7] = [
            &[],
            &[A21],
            &[A31, A32],
            &[A41, A42, A43],
            &[A51, A52, A53, A54],
            &[A61, A62, A63, A64, A65],
            &[A71, 0.0, A73, A74, A75, A76],
        ];
        for (row, ci) in a.iter().zip(c) {
            assert!((row.iter().sum::<f64>() - ci).abs() < 1e-14, "row sum {ci}");
        }
        let b = [A71, 0.0, A73, A74, A75, A76, 0.0];
        let e = [E1, 0.0, E3, E4, E5, E6, E7];
        let bhat: Vec<f64> = b.iter().zip(e).map(|(b, e)| b - e).collect();
        // Quadrature conditions: b integrates c^q exactly for q <= 4, bhat for q <= 3.
        for q in 0..5 {
            let exact = 1.0 / f64::from(q + 1);
            let qb: f64 = b.iter().zip(c).map(|(b, c)| b * c.powi(q)).sum();
            assert!((qb - exact).abs() < 1e-14, "b, q = {q}");
            if q < 4 {
                let qh: f64 = bhat.iter().zip(c).map(|(b, c)| b * c.powi(q)).sum();
                assert!((qh - exact).abs() < 1e-14, "bhat, q = {q}");
            }
        }
        // ...and bhat does not integrate c^4 exactly, or the error estimate would be blind.
        let qh: f64 = bhat.iter().zip(c).map(|(b, c)| b * c.powi(4)).sum();
        assert!((qh - 0.2).abs() > 1e-6);
        // 5th-order conditions involving the stage matrix:
        // sum b_i a_ij c_j^3 = 1/20 and sum b_i c_i a_ij c_j^2 = 1/15.
        let (mut s1, mut s2) = (0.0, 0.0);
        for i in 0..7 {
            for (j, &aij) in a[i].iter().enumerate() {
                s1 += b[i] * aij * c[j].powi(3);
                s2 += b[i] * c[i] * aij * c[j].powi(2);
            }
        }
        assert!((s1 - 1.0 / 20.0).abs() < 1e-14, "{s1}");
        assert!((s2 - 1.0 / 15.0).abs() < 1e-14, "{s2}");
    }

    fn tight() -> Method {
        Method::Dopri5 { rtol: 1e-10, atol: 1e-10 }
    }

    #[test]
    fn oscillator_tight_tolerance() {
        let mut s = Stepper::new(tight(), 2);
        let mut sys = Oscillator::new();
        let mut y = [0.0, 1.0];
        let dt = 0.01;
        for k in 0..1000u32 {
            let (t0, t1) = (f64::from(k) * dt, f64::from(k + 1) * dt);
            s.advance(&mut sys, &mut y, t0, t1, dt).unwrap();
            let e = dist(&y, &Oscillator::exact(t1));
            assert!(e < 1e-8, "t = {t1}: error {e}");
        }
        // One long call: fewer, larger steps, same accuracy.
        let mut s = Stepper::new(tight(), 2);
        let mut y = [0.0, 1.0];
        s.advance(&mut sys, &mut y, 0.0, 10.0, 1e-3).unwrap();
        let e = dist(&y, &Oscillator::exact(10.0));
        assert!(e < 1e-8, "error {e}");
        // A looser tolerance must be visibly less accurate (the control is doing something).
        let mut s = Stepper::new(Method::Dopri5 { rtol: 1e-4, atol: 1e-4 }, 2);
        let mut y = [0.0, 1.0];
        s.advance(&mut sys, &mut y, 0.0, 10.0, 1e-3).unwrap();
        let loose = dist(&y, &Oscillator::exact(10.0));
        assert!(loose > 1e-6 && loose < 1e-2, "loose error {loose}");
    }

    #[test]
    fn exponential_decay_tight_tolerance() {
        let eps = vec![0.5, 0.05, 2.0];
        let v0 = [2.0, -1.0, 3.0];
        let mut s = Stepper::new(tight(), 3);
        let mut sys = Decay { eps: eps.clone() };
        let mut y = v0;
        for k in 0..20u32 {
            let (t0, t1) = (f64::from(k) * 0.1, f64::from(k + 1) * 0.1);
            s.advance(&mut sys, &mut y, t0, t1, 0.1).unwrap();
            for i in 0..3 {
                let exact = v0[i] * (-t1 / eps[i]).exp();
                assert!((y[i] - exact).abs() < 1e-8, "t = {t1}, i = {i}: {}", y[i] - exact);
            }
        }
    }

    #[test]
    fn quartic_quadrature_is_exact_in_one_step() {
        // V' = 5 t^4 (eps = 1, rhs = V + 5 t^4): y = t^5, integrated exactly by a 5th-order
        // method, so one step over [0, 1] must land on 1 up to rounding.
        struct Quartic([f64; 1]);
        impl Rhs for Quartic {
            fn len(&self) -> usize {
                1
            }
            fn eps(&self) -> &[f64] {
                &self.0
            }
            fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
                out[0] = y[0] + 5.0 * t.powi(4);
            }
        }
        let mut s = Stepper::new(Method::Dopri5 { rtol: 1.0, atol: 1.0 }, 1);
        let mut y = [0.0];
        s.advance(&mut Quartic([1.0]), &mut y, 0.0, 1.0, 1.0).unwrap();
        assert!((y[0] - 1.0).abs() < 1e-15, "{}", y[0]);
        assert_eq!(s.stats(), Stats { steps: 1, rejected: 0, rhs_evals: 7 });
    }

    #[test]
    fn never_steps_past_t1_and_lands_on_it() {
        let mut sys = Clock::new();
        let mut s = Stepper::new(tight(), 1);
        let mut y = [0.0];
        s.advance(&mut sys, &mut y, 0.0, 0.95, 0.1).unwrap();
        assert!((y[0] - 0.95).abs() < 1e-14, "{}", y[0]);
        assert!(sys.times.iter().all(|&t| t <= 0.95));
        assert_eq!(sys.times.last(), Some(&0.95));
        // Constant derivative: zero error, so h grows fivefold each step: 0.1, 0.5, then the
        // remaining 0.35 to t1.
        assert_eq!(s.stats().steps, 3);
    }

    #[test]
    fn stats_and_step_memory() {
        let mut sys = Oscillator::new();
        let mut s = Stepper::new(tight(), 2);
        let mut y = [0.0, 1.0];
        // A far too large first trial forces rejections.
        s.advance(&mut sys, &mut y, 0.0, 1.0, 1.0).unwrap();
        let a = s.stats();
        assert!(a.rejected > 0, "{a:?}");
        // 1 evaluation to start the call, 6 per attempted step (FSAL).
        assert_eq!(a.rhs_evals, 1 + 6 * (a.steps + a.rejected));

        // The next call ignores its (absurdly small) h and resumes with the remembered step.
        s.advance(&mut sys, &mut y, 1.0, 2.0, 1e-9).unwrap();
        let b = s.stats();
        let (steps, rejected) = (b.steps - a.steps, b.rejected - a.rejected);
        assert_eq!(rejected, 0);
        assert_eq!(b.rhs_evals - a.rhs_evals, 1 + 6 * (steps + rejected));
        assert!(dist(&y, &Oscillator::exact(2.0)) < 1e-8);
        // A fresh stepper really starting from 1e-9 needs extra steps to grow h (factor 5 per
        // step: about 10 more), so memory shows as a clear difference.
        let mut fresh = Stepper::new(tight(), 2);
        let mut y2 = Oscillator::exact(1.0);
        fresh.advance(&mut sys, &mut y2, 1.0, 2.0, 1e-9).unwrap();
        assert!(fresh.stats().steps >= steps + 8, "{} vs {steps}", fresh.stats().steps);
    }

    #[test]
    fn overflow_is_reported() {
        // y1' = y1^2 1e300 - y1 blows up almost at once; the accepted step that produces the
        // overflow, or the collapse of h after overflowing trials, must name neuron 1.
        let mut s = Stepper::new(tight(), 2);
        let mut y = [1.0, 1.0];
        let r = s.advance(&mut Blowup { eps: [1.0, 1.0] }, &mut y, 0.0, 1.0, 0.1);
        assert!(matches!(r, Err(SolveError::NonFinite { index: 1, t, .. }) if t > 0.0 && t < 1e-9), "{r:?}");
    }

    #[test]
    fn nan_rhs_is_reported_with_time() {
        // Neuron 2's input turns NaN after t = 0.5.
        struct Poison([f64; 3]);
        impl Rhs for Poison {
            fn len(&self) -> usize {
                3
            }
            fn eps(&self) -> &[f64] {
                &self.0
            }
            fn rhs(&mut self, t: f64, _y: &[f64], out: &mut [f64]) {
                out[0] = 1.0;
                out[1] = t;
                out[2] = if t > 0.5 { f64::NAN } else { 0.0 };
            }
        }
        let mut s = Stepper::new(tight(), 3);
        let mut y = [0.0; 3];
        let r = s.advance(&mut Poison([1.0; 3]), &mut y, 0.0, 1.0, 0.1);
        match r {
            Err(SolveError::NonFinite { index: 2, t, .. }) => {
                assert!(t > 0.5 && t < 0.5 + 1e-9, "{t}");
            }
            other => panic!("{other:?}"),
        }
        // y is the last good state, at t just below 0.5: still finite.
        assert!(y.iter().all(|v| v.is_finite()));
    }
}
