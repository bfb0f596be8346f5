//! Forward Euler in relaxation form.

use super::{Rhs, Stats};

/// Scratch for Euler: the right-hand sides and the drives.
#[derive(Clone, Debug)]
pub(super) struct Euler {
    input: Vec<f64>,
    drive: Vec<f64>,
}

impl Euler {
    pub(super) fn new(n: usize) -> Self {
        Euler { input: vec![0.0; n], drive: vec![0.0; n] }
    }

    /// One step of size `hs` from time `t`: `y += (hs/eps) * drive`.
    ///
    /// `alpha` is a true division and `alpha == 1` copies rhs, so that `hs == eps` gives
    /// `y[k+1] = rhs[k]` bit-exactly (a unit delay) instead of `y + drive` with rounding. Each of
    /// the rhs and the drive is only evaluated when some neuron needs it.
    pub(super) fn step<R: Rhs + ?Sized>(&mut self, sys: &mut R, y: &mut [f64], t: f64, hs: f64, stats: &mut Stats) {
        let (mut unit, mut other) = (false, false);
        for &e in sys.eps() {
            if hs / e == 1.0 {
                unit = true;
            } else {
                other = true;
            }
        }
        if unit {
            sys.rhs(t, y, &mut self.input);
            stats.rhs_evals += 1;
        }
        if other {
            sys.drive(t, y, &mut self.drive);
            stats.rhs_evals += 1;
        }
        for (((yi, &u), &d), &e) in y.iter_mut().zip(&self.input).zip(&self.drive).zip(sys.eps()) {
            let alpha = hs / e;
            *yi = if alpha == 1.0 { u } else { *yi + alpha * d };
        }
        stats.steps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_systems::*;
    use super::super::*;

    /// A system whose rhs mixes state and time nonlinearly, to make bit-exactness meaningful.
    struct Mixer {
        eps: [f64; 3],
    }

    fn mixer_rhs(t: f64, y: &[f64]) -> [f64; 3] {
        [(y[1] * 1.3 + t).tanh(), 0.7 * y[0] - 0.2 * y[2] + (3.0 * t).sin(), y[0] * y[1] + 0.1]
    }

    impl Rhs for Mixer {
        fn len(&self) -> usize {
            3
        }
        fn eps(&self) -> &[f64] {
            &self.eps
        }
        fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
            out.copy_from_slice(&mixer_rhs(t, y));
        }
    }

    #[test]
    fn dt_equal_eps_is_an_exact_unit_delay() {
        // Neurons 0 and 1 have eps == dt (unit delays); neuron 2 a slower eps.
        let dt = 0.1;
        let mut sys = Mixer { eps: [0.1, 0.1, 0.35] };
        let mut s = Stepper::new(Method::Euler, 3);
        let mut y = [0.2, -0.4, 0.9];
        let mut hand = y;
        for k in 0..200u32 {
            let (t0, t1) = (f64::from(k) * dt, f64::from(k + 1) * dt);
            s.advance(&mut sys, &mut y, t0, t1, dt).unwrap();
            let u = mixer_rhs(t0, &hand);
            let a2 = dt / 0.35;
            hand = [u[0], u[1], hand[2] + a2 * (u[2] - hand[2])];
            assert_eq!(y.map(f64::to_bits), hand.map(f64::to_bits), "step {k}");
        }
        // Each step needs the rhs (neurons 0, 1) and the drive (neuron 2): two evaluations.
        assert_eq!(s.stats(), Stats { steps: 200, rejected: 0, rhs_evals: 400 });

        // The same grid covered by one call gives the same bits.
        let mut s = Stepper::new(Method::Euler, 3);
        let mut y2 = [0.2, -0.4, 0.9];
        s.advance(&mut sys, &mut y2, 0.0, 20.0, dt).unwrap();
        assert_eq!(y2.map(f64::to_bits), hand.map(f64::to_bits));
    }

    #[test]
    fn unit_delays_take_the_rhs_and_other_steps_the_drive() {
        // A system whose drive is not rhs - y, to see which one each neuron's step used.
        struct Marked([f64; 2]);
        impl Rhs for Marked {
            fn len(&self) -> usize {
                2
            }
            fn eps(&self) -> &[f64] {
                &self.0
            }
            fn rhs(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
                out.copy_from_slice(&[10.0, 20.0]);
            }
            fn drive(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
                out.copy_from_slice(&[1.0, 2.0]);
            }
        }
        let mut s = Stepper::new(Method::Euler, 2);
        let mut y = [0.5, 0.5];
        s.advance(&mut Marked([0.1, 0.4]), &mut y, 0.0, 0.1, 0.1).unwrap();
        // Neuron 0: h = eps, so y = rhs = 10. Neuron 1: y + (0.1 / 0.4) * drive = 0.5 + 0.5.
        assert_eq!(y, [10.0, 1.0]);
        assert_eq!(s.stats().rhs_evals, 2);
        // Only unit delays: the drive is not evaluated; none: the rhs is not.
        let mut s = Stepper::new(Method::Euler, 2);
        s.advance(&mut Marked([0.1, 0.1]), &mut y, 0.0, 0.1, 0.1).unwrap();
        assert_eq!((y, s.stats().rhs_evals), ([10.0, 20.0], 1));
        let mut s = Stepper::new(Method::Euler, 2);
        s.advance(&mut Marked([0.2, 0.2]), &mut y, 0.0, 0.1, 0.1).unwrap();
        assert_eq!((y, s.stats().rhs_evals), ([10.5, 21.0], 1));
    }

    #[test]
    fn first_order_convergence() {
        let err = |h: f64| {
            let mut s = Stepper::new(Method::Euler, 2);
            let mut y = [0.0, 1.0];
            s.advance(&mut Oscillator::new(), &mut y, 0.0, 1.0, h).unwrap();
            let e = Oscillator::exact(1.0);
            ((y[0] - e[0]).powi(2) + (y[1] - e[1]).powi(2)).sqrt()
        };
        let (e1, e2, e3) = (err(1e-4), err(5e-5), err(2.5e-5));
        assert!(e1 < 1e-2, "{e1}");
        for ratio in [e1 / e2, e2 / e3] {
            assert!((ratio - 2.0).abs() < 0.02, "ratio {ratio}");
        }
    }

    #[test]
    fn decay_matches_closed_form_recurrence() {
        // Euler on eps V' = -V is V *= (1 - h/eps); check against the analytic curve too.
        let mut sys = Decay { eps: vec![0.5] };
        let mut s = Stepper::new(Method::Euler, 1);
        let mut y = [2.0];
        s.advance(&mut sys, &mut y, 0.0, 1.0, 1e-5).unwrap();
        let exact = 2.0 * (-2.0f64).exp();
        let predicted = 2.0 * (1.0 - 2e-5f64).powi(100_000);
        assert!((y[0] - predicted).abs() < 1e-12, "{} vs {predicted}", y[0]);
        assert!((y[0] - exact).abs() < 1e-5);
    }

    #[test]
    fn lands_exactly_on_t1() {
        let mut sys = Clock::new();
        let mut s = Stepper::new(Method::Euler, 1);
        let mut y = [0.0];
        s.advance(&mut sys, &mut y, 0.0, 0.95, 0.1).unwrap();
        assert!((y[0] - 0.95).abs() < 1e-15, "{}", y[0]);
        assert_eq!(sys.times.len(), 10);
        assert_eq!(sys.times[9], 0.9);
        assert_eq!(s.stats().steps, 10);
    }

    #[test]
    fn overflow_reports_index_and_step_end() {
        let mut sys = Blowup { eps: [1.0, 1.0] };
        let mut s = Stepper::new(Method::Euler, 2);
        let mut y = [1.0, 1.0];
        // Step 1 (alpha == 1) gives y1 = 1e300, step 2 gives 1e900 = inf, at t = 2*0.5.
        let mut sys_half = Blowup { eps: [0.5, 0.5] };
        let r = s.advance(&mut sys_half, &mut y, 0.0, 5.0, 0.5);
        assert!(
            matches!(r, Err(SolveError::NonFinite { index: 1, t, value }) if t == 1.0 && !value.is_finite()),
            "{r:?}"
        );
        assert_eq!(s.stats().steps, 2);
        assert!(y[1].is_infinite());

        let mut y = [1.0, 1.0];
        let mut s = Stepper::new(Method::Euler, 2);
        // One shortened step leaves y1 = 5e298, finite; the next call's first step overflows.
        let r = s.advance(&mut sys, &mut y, 0.0, 0.05, 0.1);
        assert_eq!(r, Ok(()));
        let r = s.advance(&mut sys, &mut y, 0.05, 10.0, 0.1);
        assert!(
            matches!(r, Err(SolveError::NonFinite { index: 1, t, value }) if t == 0.05 + 0.1 && !value.is_finite()),
            "{r:?}"
        );
    }
}
