//! Classic 4-stage Runge–Kutta.

use super::{Rhs, Stats, derivative};

/// Scratch for RK4: four stage derivatives and one trial state.
#[derive(Clone, Debug)]
pub(super) struct Rk4 {
    k: [Vec<f64>; 4],
    ytmp: Vec<f64>,
}

impl Rk4 {
    pub(super) fn new(n: usize) -> Self {
        Rk4 { k: std::array::from_fn(|_| vec![0.0; n]), ytmp: vec![0.0; n] }
    }

    /// One step of size `hs` from `t`; `t_end` is the grid time the step lands on, used for
    /// the last stage so that stage sees exactly the sample time.
    pub(super) fn step<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &mut [f64],
        t: f64,
        hs: f64,
        t_end: f64,
        stats: &mut Stats,
    ) {
        let [k1, k2, k3, k4] = &mut self.k;
        let ytmp = &mut self.ytmp[..];
        let half = 0.5 * hs;
        let tmid = t + half;

        derivative(sys, t, y, k1, stats);
        axpy(ytmp, y, half, k1);
        derivative(sys, tmid, ytmp, k2, stats);
        axpy(ytmp, y, half, k2);
        derivative(sys, tmid, ytmp, k3, stats);
        axpy(ytmp, y, hs, k3);
        derivative(sys, t_end, ytmp, k4, stats);

        let sixth = hs / 6.0;
        for ((((yi, &a), &b), &c), &d) in y.iter_mut().zip(&*k1).zip(&*k2).zip(&*k3).zip(&*k4) {
            *yi += sixth * (a + 2.0 * (b + c) + d);
        }
        stats.steps += 1;
    }
}

/// out = y + a * k.
fn axpy(out: &mut [f64], y: &[f64], a: f64, k: &[f64]) {
    for ((o, &yi), &ki) in out.iter_mut().zip(y).zip(k) {
        *o = yi + a * ki;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_systems::*;
    use super::super::*;

    fn dist(y: &[f64], e: &[f64]) -> f64 {
        y.iter().zip(e).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    /// The exact discrete RK4 solution of the oscillator: z = y1 + i y0 evolves as
    /// z *= R(i*w*h) per step, with R the RK4 stability polynomial (w = 10, so z' = i w z).
    fn rk4_discrete(h: f64, steps: u32) -> [f64; 2] {
        let th = 10.0 * h;
        // R(i th) = 1 + i th - th^2/2 - i th^3/6 + th^4/24
        let (rr, ri) = (1.0 - th * th / 2.0 + th.powi(4) / 24.0, th - th.powi(3) / 6.0);
        let (mut zr, mut zi) = (1.0, 0.0);
        for _ in 0..steps {
            (zr, zi) = (zr * rr - zi * ri, zr * ri + zi * rr);
        }
        [zi, zr]
    }

    #[test]
    fn oscillator_matches_analytic_and_discrete_solution() {
        let dt = 1e-3;
        let mut s = Stepper::new(Method::Rk4, 2);
        let mut sys = Oscillator::new();
        let mut y = [0.0, 1.0];
        // One call per output sample, as a simulation loop would.
        for k in 0..10_000u32 {
            let (t0, t1) = (f64::from(k) * dt, f64::from(k + 1) * dt);
            s.advance(&mut sys, &mut y, t0, t1, dt).unwrap();
        }
        // RK4's phase error is (w h)^5/120 per step: 1e4 * 1e-10/120 = 8.3e-9 at t = 10,
        // so 1e-8 is the tight analytic bound here (half of h would give 5e-10).
        let e = dist(&y, &Oscillator::exact(10.0));
        assert!(e < 1e-8, "analytic error {e}");
        assert!(e > 5e-9, "error {e} is smaller than RK4 can achieve: not RK4?");
        // Against the exact discrete RK4 map the only difference is rounding.
        let d = dist(&y, &rk4_discrete(dt, 10_000));
        assert!(d < 1e-11, "discrete error {d}");
        assert_eq!(s.stats().steps, 10_000);
        assert_eq!(s.stats().rhs_evals, 40_000);
        assert_eq!(s.stats().rejected, 0);

        // Finer step over the same span: within 1e-9.
        let mut s = Stepper::new(Method::Rk4, 2);
        let mut y = [0.0, 1.0];
        s.advance(&mut sys, &mut y, 0.0, 10.0, 5e-4).unwrap();
        let e = dist(&y, &Oscillator::exact(10.0));
        assert!(e < 1e-9, "analytic error {e}");
    }

    #[test]
    fn fourth_order_convergence() {
        let err = |h: f64| {
            let mut s = Stepper::new(Method::Rk4, 2);
            let mut y = [0.0, 1.0];
            s.advance(&mut Oscillator::new(), &mut y, 0.0, 1.0, h).unwrap();
            dist(&y, &Oscillator::exact(1.0))
        };
        let (e1, e2, e3) = (err(0.01), err(0.005), err(0.0025));
        for ratio in [e1 / e2, e2 / e3] {
            assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
        }
    }

    #[test]
    fn time_dependent_rhs_uses_stage_times() {
        // V' = 4 t^3 (eps = 1, rhs = V + 4 t^3): quadrature of a cubic is exact for RK4 (Simpson),
        // which only holds if stages are evaluated at t, t + h/2, t + h/2, t + h.
        struct Cubic([f64; 1]);
        impl Rhs for Cubic {
            fn len(&self) -> usize {
                1
            }
            fn eps(&self) -> &[f64] {
                &self.0
            }
            fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
                out[0] = y[0] + 4.0 * t * t * t;
            }
        }
        let mut s = Stepper::new(Method::Rk4, 1);
        let mut y = [0.0];
        s.advance(&mut Cubic([1.0]), &mut y, 0.0, 2.0, 0.25).unwrap();
        assert!((y[0] - 16.0).abs() < 1e-13, "{}", y[0]);
    }

    #[test]
    fn decay_and_landing() {
        let mut s = Stepper::new(Method::Rk4, 1);
        let mut y = [2.0];
        s.advance(&mut Decay { eps: vec![0.5] }, &mut y, 0.0, 1.0, 1e-3).unwrap();
        let exact = 2.0 * (-2.0f64).exp();
        assert!((y[0] - exact).abs() < 1e-12, "{}", y[0] - exact);

        let mut sys = Clock::new();
        let mut s = Stepper::new(Method::Rk4, 1);
        let mut y = [0.0];
        s.advance(&mut sys, &mut y, 0.0, 0.95, 0.1).unwrap();
        assert!((y[0] - 0.95).abs() < 1e-15, "{}", y[0]);
        assert_eq!(s.stats().steps, 10);
        assert_eq!(sys.times.last(), Some(&0.95));
        assert!(sys.times.iter().all(|&t| t <= 0.95));
    }

    #[test]
    fn overflow_reports_index_and_step_end() {
        let mut s = Stepper::new(Method::Rk4, 2);
        let mut y = [1.0, 1.0];
        let r = s.advance(&mut Blowup { eps: [1.0, 1.0] }, &mut y, 0.0, 1.0, 0.25);
        // The first step already overflows inside its stages, so it fails at its end, t = 0.25.
        assert!(
            matches!(r, Err(SolveError::NonFinite { index: 1, t, value }) if t == 0.25 && !value.is_finite()),
            "{r:?}"
        );
        assert_eq!(s.stats().steps, 1);
        assert!(y[0].is_finite());
    }
}
