//! The adaptive methods' first step when none is given: Hairer, Nørsett and Wanner's
//! starting-step algorithm ("Solving Ordinary Differential Equations I", 2nd ed., §II.4,
//! "Starting Step Size"; the `HINIT` routine of their codes).
//!
//! With the weighted RMS norm `||v|| = sqrt(mean((v_i / sc_i)^2))`, `sc_i = atol + rtol |y0_i|`:
//! a first guess `h0 = 0.01 ||y0|| / ||f0||` (or 1e-6 when either norm is below 1e-5), an
//! explicit Euler step of `h0` to estimate the second derivative
//! `d2 = ||f(t0 + h0, y0 + h0 f0) - f0|| / h0`, and the step whose local error
//! `h^(q+1) max(||f0||, d2)` would be 0.01: `h1 = (0.01 / max(||f0||, d2))^(1/(q+1))`, or
//! `max(1e-6, h0 / 1000)` when both are below 1e-15. The result is `min(100 h0, h1)`, and never
//! more than the interval. It costs one derivative evaluation besides `f0`.

use super::{Rhs, Stats, derivative};

/// The tolerances and error order of the method asking.
pub(super) struct Control {
    pub rtol: f64,
    pub atol: f64,
    /// `1 / (q + 1)` for an error estimate of order `q`.
    pub exponent: f64,
}

/// The starting step from `(t0, y0)` with derivative `f0`, for an interval of length `span`;
/// `y1` and `f1` are scratch of the state's length.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step<R: Rhs + ?Sized>(
    sys: &mut R,
    c: &Control,
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    span: f64,
    (y1, f1): (&mut [f64], &mut [f64]),
    stats: &mut Stats,
) -> f64 {
    let scale = |i: usize| c.atol + c.rtol * y0[i].abs();
    let norm = |v: &dyn Fn(usize) -> f64| {
        let n = y0.len().max(1);
        ((0..y0.len()).map(|i| (v(i) / scale(i)).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    let d0 = norm(&|i| y0[i]);
    let d1 = norm(&|i| f0[i]);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
    let h0 = h0.min(span);
    for ((o, &y), &f) in y1.iter_mut().zip(y0).zip(f0) {
        *o = y + h0 * f;
    }
    derivative(sys, t0 + h0, y1, f1, stats);
    let d2 = norm(&|i| f1[i] - f0[i]) / h0;
    let m = d1.max(d2);
    let h1 = if m <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / m).powf(c.exponent) };
    let h = (100.0 * h0).min(h1).min(span);
    // A non-finite derivative leaves no estimate: start small and let the error control decide.
    if h.is_finite() && h > 0.0 { h } else { 1e-6f64.min(span) }
}

#[cfg(test)]
mod tests {
    use super::super::test_systems::*;
    use super::*;

    fn first(sys: &mut dyn Rhs, y0: &[f64], span: f64, exponent: f64) -> f64 {
        let n = y0.len();
        let mut f0 = vec![0.0; n];
        let mut stats = Stats::default();
        derivative(sys, 0.0, y0, &mut f0, &mut stats);
        let (mut y1, mut f1) = (vec![0.0; n], vec![0.0; n]);
        let c = Control { rtol: 1e-6, atol: 1e-9, exponent };
        let h = initial_step(sys, &c, 0.0, y0, &f0, span, (&mut y1, &mut f1), &mut stats);
        assert_eq!(stats.rhs_evals, 2, "one evaluation besides f0");
        h
    }

    #[test]
    fn decay_gets_the_textbook_step() {
        // y' = -y / eps from y0 = 1, sc = atol + rtol: ||y0|| / ||f0|| = eps, so h0 = 0.01 eps;
        // f1 - f0 = h0 / eps^2 exactly (f is linear), so d2 = 1 / (eps^2 sc) >= d1 = 1 / (eps sc)
        // for eps <= 1, and h1 = (0.01 sc eps^2)^(1/5).
        let sc = 1e-9 + 1e-6;
        for eps in [1.0, 0.1, 1e-3] {
            let h = first(&mut Decay { eps: vec![eps] }, &[1.0], 100.0, 0.2);
            let want = (100.0 * 0.01 * eps).min((0.01 * sc * eps * eps).powf(0.2));
            assert!((h / want - 1.0).abs() < 1e-9, "eps = {eps}: {h} vs {want}");
        }
        // Faster neurons get smaller first steps.
        let slow = first(&mut Decay { eps: vec![1.0] }, &[1.0], 100.0, 0.2);
        let fast = first(&mut Decay { eps: vec![1e-3] }, &[1.0], 100.0, 0.2);
        assert!(fast < slow / 10.0, "{fast} {slow}");
    }

    #[test]
    fn a_zero_state_starts_at_a_hundred_times_one_micro_step_and_the_interval_caps_it() {
        // ||y0|| = 0 gives h0 = 1e-6; f is constant (d2 = 0) and ||f0|| = 1 / sc is large, so
        // h1 = (0.01 sc)^(1/5) = 0.0063 and h = min(100 h0, h1) = 1e-4.
        let h = first(&mut Clock::new(), &[0.0], 100.0, 0.2);
        assert!((h - 1e-4).abs() < 1e-15, "{h}");
        let h = first(&mut Oscillator::new(), &[0.0, 1.0], 1e-9, 0.2);
        assert_eq!(h, 1e-9);
    }
}
