//! Classic 4-stage Runge–Kutta.
//!
//! The arithmetic is the contract every back-end follows bit for bit (the JIT's fused steps,
//! `learn::step`'s differentiated step). With `half = 0.5 h` and `sixth = h / 6`, per state
//! `i` the step constants are `c1 = half / eps`, `c3 = h / eps` and `c4 = sixth / eps` (one
//! division each, made once per step size); with `d_s` the stage drives `rhs - V`:
//!
//! ```text
//! Y2 = y + c1 d1    Y3 = y + c1 d2    Y4 = y + c3 d3
//! y' = y + c4 ((d1 + 2 (d2 + d3)) + d4)
//! ```
//!
//! That is RK4 on `V' = d / eps` with `h / eps` folded into the stage constants: no division in
//! a step, and one multiplication less per stage, as a careful hand-written stepper does.

use super::{Rhs, Stats};

/// Scratch for RK4: four stage drives, one trial state, and the step constants.
#[derive(Clone, Debug)]
pub(super) struct Rk4 {
    d: [Vec<f64>; 4],
    ytmp: Vec<f64>,
    coefs: StepCoefs,
}

/// RK4's per-state step constants `c1`, `c3` and `c4`, for one step size and one eps vector.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepCoefs {
    h: f64,
    eps: Vec<f64>,
    /// `(0.5 h) / eps`, per state.
    pub c1: Vec<f64>,
    /// `h / eps`, per state.
    pub c3: Vec<f64>,
    /// `(h / 6) / eps`, per state.
    pub c4: Vec<f64>,
}

impl StepCoefs {
    /// Makes the constants those of step `h` and `eps`, recomputing them only if either
    /// changed since the last call (bits compared, so a NaN eps is recomputed every time).
    pub fn update(&mut self, h: f64, eps: &[f64]) {
        let same = self.h.to_bits() == h.to_bits()
            && self.eps.len() == eps.len()
            && self.eps.iter().zip(eps).all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            self.fill(h, eps);
        }
    }

    /// Computes the constants of step `h` and `eps`.
    pub fn fill(&mut self, h: f64, eps: &[f64]) {
        let (half, sixth) = (0.5 * h, h / 6.0);
        self.h = h;
        self.eps.clear();
        self.eps.extend_from_slice(eps);
        // Refilled in place: a sample grid that is not a multiple of the step alternates two
        // step sizes, and that must not allocate per step.
        for (v, num) in [(&mut self.c1, half), (&mut self.c3, h), (&mut self.c4, sixth)] {
            v.clear();
            v.extend(eps.iter().map(|&e| num / e));
        }
    }
}

impl Rk4 {
    pub(super) fn new(n: usize) -> Self {
        Rk4 { d: std::array::from_fn(|_| vec![0.0; n]), ytmp: vec![0.0; n], coefs: StepCoefs::default() }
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
        self.coefs.update(hs, sys.eps());
        let StepCoefs { c1, c3, c4, .. } = &self.coefs;
        let [d1, d2, d3, d4] = &mut self.d;
        let ytmp = &mut self.ytmp[..];
        let tmid = t + 0.5 * hs;

        sys.drive(t, y, d1);
        axpy(ytmp, y, c1, d1);
        sys.drive(tmid, ytmp, d2);
        axpy(ytmp, y, c1, d2);
        sys.drive(tmid, ytmp, d3);
        axpy(ytmp, y, c3, d3);
        sys.drive(t_end, ytmp, d4);
        stats.rhs_evals += 4;

        for (((((yi, &a), &b), &c), &d), &w) in y.iter_mut().zip(&*d1).zip(&*d2).zip(&*d3).zip(&*d4).zip(c4) {
            *yi += w * ((a + 2.0 * (b + c)) + d);
        }
        stats.steps += 1;
    }
}

/// out = y + c * d, element by element.
fn axpy(out: &mut [f64], y: &[f64], c: &[f64], d: &[f64]) {
    for (((o, &yi), &ci), &di) in out.iter_mut().zip(y).zip(c).zip(d) {
        *o = yi + ci * di;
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
