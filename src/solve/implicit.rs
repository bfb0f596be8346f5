//! Rodas4: an adaptive, L-stable, stiffly accurate Rosenbrock method of order 4 (embedded
//! order 3) for stiff circuits, those that mix very different delays.
//!
//! A Rosenbrock method is linearly implicit: each step solves six linear systems with the one
//! matrix `I/(h*gamma) - J_f`, where `J_f = d f / d y` is the Jacobian of the derivative
//! `f = drive / eps` at the step's start, so `J_f = D^-1 J_drive` with `D = diag(eps)` and
//! `J_drive = J_rhs - I` the Jacobian of the drives. There are no Newton iterations. Rows are
//! scaled by eps before factorising:
//!
//! ```text
//! (I/(h*gamma) - J_f) k = b   <=>   (diag(eps/(h*gamma)) - J_drive) k = eps * b
//! ```
//!
//! which keeps the matrix free of 1/eps (a 1 µs neuron beside a 1 s one does not make its
//! entries differ by 1e6), and the drives' Jacobian comes from [`Rhs::jacobian`] unchanged. Its
//! diagonal is derived with the drive, so an integrator's `1 - 1` is an exact 0 there rather than
//! a rounding of `eps/(h*gamma) + 1 - 1`. The matrix is factorised by [`SparseLu`] on the
//! Jacobian's sparsity pattern (symbolic analysis once, on the first call), so a step costs six
//! drive evaluations, one Jacobian (plus one drive evaluation for the time derivative, shared by
//! the retries of a rejected step) and one sparse factorisation per attempt.
//!
//! Coefficients: Hairer & Wanner, "Solving ODEs II" (1996), §IV.7, in the form with
//! `a = alpha Gamma^-1`, `C = diag(1/gamma) - Gamma^-1` and `m = b Gamma^-1` (as in their code
//! RODAS and in KPP's Rosenbrock integrators). The order conditions are checked by a test.
//! Non-autonomous systems (inputs that vary in time) get `d f / d t` by a forward difference.

use super::first_step::{Control, initial_step};
use super::sparse_lu::{SparseLu, valid_pattern};
use super::{Csr, MAX_ADAPTIVE_STEPS, Rhs, SolveError, Stats, check_finite, derivative, min_step};

/// Number of stages.
const S: usize = 6;
/// The diagonal gamma.
const GAMMA: f64 = 0.25;
/// Stage times `t + ALPHA[i] * h`.
const ALPHA: [f64; S] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
/// Row sums of Gamma, for the time-derivative term.
const GAMMA_SUM: [f64; S] = [0.25, -0.1043, 0.1035, -0.362_000_000_000_002_3e-1, 0.0, 0.0];
/// Strictly lower `a` (stage arguments `y + sum a_ij k_j`), row by row.
const A: [[f64; 5]; S] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.946_678_528_081_582_6, 0.255_701_169_898_328_4, 0.0, 0.0, 0.0],
    [3.314_825_187_068_521, 2.896_124_015_972_201, 0.998_641_913_997_781_7, 0.0, 0.0],
    [1.221_224_509_226_641, 6.019_134_481_288_629, 12.537_083_329_320_87, -0.687_886_036_105_895, 0.0],
    [1.221_224_509_226_641, 6.019_134_481_288_629, 12.537_083_329_320_87, -0.687_886_036_105_895, 1.0],
];
/// Strictly lower `C` (stage right-hand sides `+ sum (c_ij / h) k_j`).
const C: [[f64; 5]; S] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430_093_356_833_875, -0.206_359_915_709_191_5, 0.0, 0.0, 0.0],
    [-0.107_352_905_815_137_5, -9.594_562_251_023_355, -20.470_286_148_096_16, 0.0, 0.0],
    [7.496_443_313_967_647, -10.246_804_314_643_52, -33.999_903_528_199_05, 11.708_908_932_061_6, 0.0],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];
/// Solution weights: stiffly accurate, `y_new` is the last stage's argument plus `k_6`.
const M: [f64; S] =
    [1.221_224_509_226_641, 6.019_134_481_288_629, 12.537_083_329_320_87, -0.687_886_036_105_895, 1.0, 1.0];
/// Error estimate weights (`y_new` minus the embedded order-3 solution): `k_6` alone.
const E: [f64; S] = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];

/// Step-size control for a 3rd-order error estimate (Hairer & Wanner's defaults for RODAS:
/// growth up to 6, a cut to at most 0.1 after two rejections in a row).
const CONTROL: super::Controller = super::Controller { exponent: 0.25, fac_max: 6.0, fac_reject: 0.1 };
/// Cut after a singular matrix.
const FAC_SINGULAR: f64 = 0.5;
/// As in Dopri5: a last step up to this much longer than the controlled step reaches t1.
const STRETCH: f64 = 1.01;

/// What the linear algebra has cost, over the life of a stepper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinearStats {
    /// Calls to [`Rhs::jacobian`].
    pub jacobians: u64,
    /// Sparse LU factorisations.
    pub factorizations: u64,
    /// Factorisations that found a (numerically) singular matrix, each followed by a smaller
    /// step (counted in [`Stats::rejected`]).
    pub singular: u64,
    /// Triangular solves (one per stage).
    pub solves: u64,
    /// Entries of the Jacobian pattern.
    pub jacobian_nnz: usize,
    /// Entries of the L and U factors together (the fill-in of the ordering).
    pub lu_nnz: usize,
}

/// The buffers sized by the Jacobian's pattern, made on the first call.
#[derive(Clone, Debug)]
struct Linear {
    jac: Csr,
    lu: SparseLu,
}

/// Scratch and step memory for Rodas4.
#[derive(Clone, Debug)]
pub(super) struct Rodas4 {
    rtol: f64,
    atol: f64,
    /// Step size to try next, carried across calls.
    h_next: Option<f64>,
    linear: Option<Linear>,
    k: [Vec<f64>; S],
    /// f(t, y) at the step's start.
    f0: Vec<f64>,
    /// d f / d t at the step's start.
    ft: Vec<f64>,
    /// Stage argument, then stage derivative.
    ytmp: Vec<f64>,
    fstage: Vec<f64>,
    ynew: Vec<f64>,
    /// `eps/(h*gamma)`, the diagonal of the scaled matrix (besides the Jacobian's).
    diag: Vec<f64>,
    pub(super) linear_stats: LinearStats,
}

impl Rodas4 {
    pub(super) fn new(n: usize, rtol: f64, atol: f64) -> Self {
        let v = || vec![0.0; n];
        Rodas4 {
            rtol,
            atol,
            h_next: None,
            linear: None,
            k: std::array::from_fn(|_| v()),
            f0: v(),
            ft: v(),
            ytmp: v(),
            fstage: v(),
            ynew: v(),
            diag: v(),
            linear_stats: LinearStats::default(),
        }
    }

    /// Integrates from t0 to t1 (t1 > t0, both finite, n > 0: checked by the caller).
    ///
    /// Needs [`Rhs::jacobian_pattern`]: a system without one (or with a malformed one) gets
    /// `StepTooSmall` at t0 with a NaN step, before anything is evaluated.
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
        let h_or_nan = given.unwrap_or(f64::NAN);
        if given.is_some_and(|h| h.is_nan() || h <= 0.0) || !super::tolerances_usable(self.rtol, self.atol) {
            return Err(SolveError::StepTooSmall { t: t0, h: h_or_nan });
        }
        if self.linear.is_none() {
            match sys.jacobian_pattern() {
                Some(mut jac) if valid_pattern(&jac, y.len()) => {
                    jac.vals.fill(0.0);
                    let lu = SparseLu::new(&jac);
                    self.linear_stats.jacobian_nnz = jac.cols.len();
                    self.linear_stats.lu_nnz = lu.nnz();
                    self.linear = Some(Linear { jac, lu });
                }
                _ => return Err(SolveError::StepTooSmall { t: t0, h: f64::NAN }),
            }
        }
        let mut t = t0;
        // Whether f0, ft and the Jacobian belong to (t, y): they survive rejections.
        let mut fresh = false;
        let mut h = match given {
            Some(h) => h,
            None => {
                self.start_step(sys, y, t, stats);
                fresh = true;
                let c = Control { rtol: self.rtol, atol: self.atol, exponent: CONTROL.exponent };
                initial_step(sys, &c, t0, y, &self.f0, t1 - t0, (&mut self.ytmp, &mut self.fstage), stats)
            }
        };
        let mut after_reject = false;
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
            let t_new = if last { t1 } else { t + hs };
            if !fresh {
                self.start_step(sys, y, t, stats);
                fresh = true;
            }
            let Some(err) = self.trial(sys, y, t, hs, stats) else {
                // Singular at this step: retry smaller (the matrix tends to the identity).
                stats.rejected += 1;
                h = hs * FAC_SINGULAR;
                after_reject = true;
                continue;
            };
            if err <= 1.0 {
                stats.steps += 1;
                y.copy_from_slice(&self.ynew);
                t = t_new;
                fresh = false;
                check_finite(y, t)?;
                let proposal = CONTROL.accepted(err, hs, after_reject);
                after_reject = false;
                bad = None;
                if last {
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

    /// f, d f / d t and the Jacobian at the start of a step.
    fn start_step<R: Rhs + ?Sized>(&mut self, sys: &mut R, y: &[f64], t: f64, stats: &mut Stats) {
        derivative(sys, t, y, &mut self.f0, stats);
        let dt = f64::EPSILON.sqrt() * t.abs().max(1e-5);
        derivative(sys, t + dt, y, &mut self.ft, stats);
        for (ft, &f0) in self.ft.iter_mut().zip(&self.f0) {
            *ft = (*ft - f0) / dt;
        }
        let lin = self.linear.as_mut().expect("made before the first step");
        sys.jacobian(t, y, &mut lin.jac);
        self.linear_stats.jacobians += 1;
    }

    /// One attempt of size `hs` from (t, y) with f0, ft and the Jacobian current. Leaves the
    /// solution in `ynew` and returns the scaled RMS error estimate (NaN/inf if a stage
    /// overflowed), or `None` when the matrix is singular at this step size.
    fn trial<R: Rhs + ?Sized>(&mut self, sys: &mut R, y: &[f64], t: f64, hs: f64, stats: &mut Stats) -> Option<f64> {
        let lin = self.linear.as_mut().expect("made before the first step");
        let hg = hs * GAMMA;
        for (d, &e) in self.diag.iter_mut().zip(sys.eps()) {
            *d = e / hg;
        }
        self.linear_stats.factorizations += 1;
        if !lin.lu.factor(&self.diag, &lin.jac) {
            self.linear_stats.singular += 1;
            return None;
        }
        for i in 0..S {
            let (done, rest) = self.k.split_at_mut(i);
            let ki = &mut rest[0];
            if i == 0 {
                ki.copy_from_slice(&self.f0);
            } else {
                for (m, (yt, &yv)) in self.ytmp.iter_mut().zip(y.iter()).enumerate() {
                    let mut acc = yv;
                    for (j, kj) in done.iter().enumerate() {
                        acc += A[i][j] * kj[m];
                    }
                    *yt = acc;
                }
                derivative(sys, t + ALPHA[i] * hs, &self.ytmp, &mut self.fstage, stats);
                ki.copy_from_slice(&self.fstage);
            }
            let g = hs * GAMMA_SUM[i];
            for (m, (kv, &e)) in ki.iter_mut().zip(sys.eps()).enumerate() {
                let mut acc = *kv + g * self.ft[m];
                for (j, kj) in done.iter().enumerate() {
                    acc += C[i][j] / hs * kj[m];
                }
                *kv = acc * e;
            }
            lin.lu.solve(ki);
            self.linear_stats.solves += 1;
        }
        let mut sum = 0.0;
        for (m, (&y0, out)) in y.iter().zip(self.ynew.iter_mut()).enumerate() {
            let mut yn = y0;
            let mut err = 0.0;
            for (i, k) in self.k.iter().enumerate() {
                yn += M[i] * k[m];
                err += E[i] * k[m];
            }
            *out = yn;
            let scale = self.atol + self.rtol * y0.abs().max(yn.abs());
            sum += (err / scale) * (err / scale);
        }
        Some((sum / y.len() as f64).sqrt())
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop, clippy::type_complexity)]
mod tests {
    use super::super::test_systems::*;
    use super::super::*;
    use super::*;

    /// Gamma, the stage coefficient matrix `alpha` and the weights `b`, `b_hat` of the
    /// textbook form, recovered from the implementation's coefficients.
    fn textbook() -> ([[f64; S]; S], [[f64; S]; S], [f64; S], [f64; S]) {
        // Gamma^-1 = diag(1/gamma) - C, lower triangular: invert by forward substitution.
        let mut ginv = [[0.0; S]; S];
        for i in 0..S {
            ginv[i][i] = 1.0 / GAMMA;
            for j in 0..i {
                ginv[i][j] = -C[i][j];
            }
        }
        let mut g = [[0.0; S]; S];
        for col in 0..S {
            for i in 0..S {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for j in 0..i {
                    s -= ginv[i][j] * g[j][col];
                }
                g[i][col] = s / ginv[i][i];
            }
        }
        let mut alpha = [[0.0; S]; S];
        for i in 0..S {
            for j in 0..S {
                alpha[i][j] = (0..S).map(|k| if k < i { A[i][k] * g[k][j] } else { 0.0 }).sum();
            }
        }
        let b: [f64; S] = std::array::from_fn(|j| (0..S).map(|i| M[i] * g[i][j]).sum());
        let bh: [f64; S] = std::array::from_fn(|j| (0..S).map(|i| (M[i] - E[i]) * g[i][j]).sum());
        (g, alpha, b, bh)
    }

    #[test]
    fn coefficients_satisfy_order_conditions() {
        let (g, alpha, b, bh) = textbook();
        let tol = 1e-10;
        for i in 0..S {
            let ai: f64 = alpha[i].iter().sum();
            assert!((ai - ALPHA[i]).abs() < tol, "alpha_{i}: {ai}");
            let gi: f64 = g[i].iter().sum();
            assert!((gi - GAMMA_SUM[i]).abs() < tol, "gamma_{i}: {gi}");
        }
        let gm = GAMMA;
        // beta_ij = alpha_ij + gamma_ij below the diagonal; beta'_i its row sums.
        let beta = |i: usize, j: usize| if j < i { alpha[i][j] + g[i][j] } else { 0.0 };
        let bp: [f64; S] = std::array::from_fn(|i| (0..i).map(|j| beta(i, j)).sum());
        let ai: [f64; S] = std::array::from_fn(|i| alpha[i].iter().sum());
        let conds = |w: &[f64; S], order: usize| {
            let mut c = vec![(w.iter().sum::<f64>(), 1.0, "sum b")];
            c.push(((0..S).map(|i| w[i] * bp[i]).sum(), 0.5 - gm, "b beta'"));
            if order >= 3 {
                c.push(((0..S).map(|i| w[i] * ai[i] * ai[i]).sum(), 1.0 / 3.0, "b alpha^2"));
                let s: f64 = (0..S).map(|i| (0..S).map(|j| w[i] * beta(i, j) * bp[j]).sum::<f64>()).sum();
                c.push((s, 1.0 / 6.0 - gm + gm * gm, "b beta beta'"));
            }
            if order >= 4 {
                c.push(((0..S).map(|i| w[i] * ai[i].powi(3)).sum(), 0.25, "b alpha^3"));
                let s: f64 = (0..S).map(|i| (0..S).map(|j| w[i] * ai[i] * alpha[i][j] * bp[j]).sum::<f64>()).sum();
                c.push((s, 1.0 / 8.0 - gm / 3.0, "b alpha alpha beta'"));
                let s: f64 = (0..S).map(|i| (0..S).map(|j| w[i] * beta(i, j) * ai[j] * ai[j]).sum::<f64>()).sum();
                c.push((s, 1.0 / 12.0 - gm / 3.0, "b beta alpha^2"));
                let mut s = 0.0;
                for i in 0..S {
                    for j in 0..S {
                        for k in 0..S {
                            s += w[i] * beta(i, j) * beta(j, k) * bp[k];
                        }
                    }
                }
                c.push((s, 1.0 / 24.0 - gm / 2.0 + 1.5 * gm * gm - gm.powi(3), "b beta beta beta'"));
            }
            c
        };
        for (got, want, what) in conds(&b, 4) {
            assert!((got - want).abs() < tol, "order 4, {what}: {got} vs {want}");
        }
        for (got, want, what) in conds(&bh, 3) {
            assert!((got - want).abs() < tol, "embedded order 3, {what}: {got} vs {want}");
        }
        // The embedded method is not of order 4 (or the error estimate would be blind).
        let c4 = conds(&bh, 4);
        assert!(c4[4..].iter().any(|(got, want, _)| (got - want).abs() > 1e-6));
        // Stiffly accurate: the last row of the textbook alpha + Gamma is b, so R(inf) = 0.
        for j in 0..S {
            let last = alpha[S - 1][j] + g[S - 1][j];
            assert!((last - b[j]).abs() < tol, "stiffly accurate, column {j}");
        }
    }

    /// The Oscillator and Decay test systems with exact Jacobians of their drives
    /// (`d rhs / d y - I`).
    struct WithJac<R>(R, Csr);

    impl<R: Rhs> Rhs for WithJac<R> {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn eps(&self) -> &[f64] {
            self.0.eps()
        }
        fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
            self.0.rhs(t, y, out)
        }
        fn jacobian_pattern(&self) -> Option<Csr> {
            Some(Csr { vals: vec![0.0; self.1.vals.len()], ..self.1.clone() })
        }
        fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut Csr) {
            jac.vals.copy_from_slice(&self.1.vals);
        }
    }

    fn oscillator() -> WithJac<Oscillator> {
        let j = Csr { n: 2, row_start: vec![0, 2, 4], cols: vec![0, 1, 0, 1], vals: vec![0.0, 1.0, -1.0, 0.0] };
        WithJac(Oscillator::new(), j)
    }

    fn dist(y: &[f64], e: &[f64]) -> f64 {
        y.iter().zip(e).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn oscillator_to_tolerance() {
        let method = Method::Rodas4 { rtol: 1e-9, atol: 1e-9 };
        let mut s = Stepper::new(method, 2);
        let mut sys = oscillator();
        let mut y = [0.0, 1.0];
        s.advance(&mut sys, &mut y, 0.0, 10.0, 1e-3).unwrap();
        let e = dist(&y, &Oscillator::exact(10.0));
        assert!(e < 1e-6, "error {e}");
        let loose = Method::Rodas4 { rtol: 1e-4, atol: 1e-4 };
        let mut s2 = Stepper::new(loose, 2);
        let mut y2 = [0.0, 1.0];
        s2.advance(&mut sys, &mut y2, 0.0, 10.0, 1e-3).unwrap();
        let e2 = dist(&y2, &Oscillator::exact(10.0));
        assert!(e2 > e && e2 < 1e-1, "loose error {e2}");
        assert!(s2.stats().steps < s.stats().steps);
        let ls = s.linear_stats().unwrap();
        assert_eq!(ls.jacobians, s.stats().steps);
        assert_eq!(ls.factorizations, s.stats().steps + s.stats().rejected);
    }

    #[test]
    fn fourth_order_convergence_on_fixed_steps() {
        // Loose tolerances with steps capped by sampling: the error falls ~16x per halving.
        let err = |h: f64| {
            let mut s = Stepper::new(Method::Rodas4 { rtol: 1e3, atol: 1e3 }, 2);
            let mut sys = oscillator();
            let mut y = [0.0, 1.0];
            let steps = (1.0 / h).round() as u32;
            for k in 0..steps {
                s.advance(&mut sys, &mut y, f64::from(k) * h, f64::from(k + 1) * h, h).unwrap();
            }
            dist(&y, &Oscillator::exact(1.0))
        };
        let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
        for ratio in [e1 / e2, e2 / e3] {
            assert!(ratio > 12.0 && ratio < 20.0, "ratio {ratio} ({e1} {e2} {e3})");
        }
    }

    #[test]
    fn stiff_decay_takes_huge_steps() {
        // eps = 1e-6 and 1: RK4 would need 10 / 2.785e-6 = 3.6e6 steps over [0, 10]; here the
        // step follows the accuracy of the slow neuron (the embedded order-3 estimate).
        let eps = vec![1e-6, 1.0];
        let j = Csr { n: 2, row_start: vec![0, 1, 2], cols: vec![0, 1], vals: vec![-1.0, -1.0] };
        let mut sys = WithJac(Decay { eps: eps.clone() }, j);
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-8, atol: 1e-10 }, 2);
        let mut y = [1.0, 1.0];
        s.advance(&mut sys, &mut y, 0.0, 10.0, 1e-3).unwrap();
        assert!(y[0].abs() < 1e-10, "{}", y[0]);
        assert!((y[1] - (-10.0f64).exp()).abs() < 1e-8, "{}", y[1] - (-10.0f64).exp());
        assert!(s.stats().steps < 1000, "{:?}", s.stats());
    }

    #[test]
    fn lands_on_t1_and_never_evaluates_past_it() {
        let j = Csr { n: 1, row_start: vec![0, 1], cols: vec![0], vals: vec![0.0] };
        let mut sys = WithJac(Clock::new(), j);
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-8, atol: 1e-8 }, 1);
        let mut y = [0.0];
        s.advance(&mut sys, &mut y, 0.0, 0.95, 0.1).unwrap();
        assert!((y[0] - 0.95).abs() < 1e-13, "{}", y[0]);
        // The time derivative's difference looks a hair past t, but never past t1 by more.
        assert!(sys.0.times.iter().all(|&t| t <= 0.95 + 1e-6), "{:?}", sys.0.times);
    }

    #[test]
    fn no_jacobian_is_an_error_not_a_panic() {
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-6, atol: 1e-6 }, 2);
        let mut y = [0.0, 1.0];
        let r = s.advance(&mut Oscillator::new(), &mut y, 0.0, 1.0, 0.1);
        assert!(matches!(r, Err(SolveError::StepTooSmall { t: 0.0, .. })), "{r:?}");
        assert_eq!(y, [0.0, 1.0]);
        // A malformed pattern, likewise.
        let bad = Csr { n: 2, row_start: vec![0, 1], cols: vec![7], vals: vec![0.0] };
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-6, atol: 1e-6 }, 2);
        let r = s.advance(&mut WithJac(Oscillator::new(), bad), &mut y, 0.0, 1.0, 0.1);
        assert!(matches!(r, Err(SolveError::StepTooSmall { .. })), "{r:?}");
    }

    #[test]
    fn singular_matrix_shrinks_the_step() {
        // rhs = 2 y with eps = 1 (y' = y, drive y): the scaled matrix is 1/(h/4) - 1, singular at
        // h = 4. Starting there forces a retry; the result is still e^t.
        let j = Csr { n: 1, row_start: vec![0, 1], cols: vec![0], vals: vec![1.0] };
        struct Grow([f64; 1]);
        impl Rhs for Grow {
            fn len(&self) -> usize {
                1
            }
            fn eps(&self) -> &[f64] {
                &self.0
            }
            fn rhs(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
                out[0] = 2.0 * y[0];
            }
        }
        let mut sys = WithJac(Grow([1.0]), j);
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-10, atol: 1e-10 }, 1);
        let mut y = [1.0];
        s.advance(&mut sys, &mut y, 0.0, 8.0, 4.0).unwrap();
        assert!((y[0] / 8.0f64.exp() - 1.0).abs() < 1e-7, "{}", y[0]);
        assert!(s.linear_stats().unwrap().singular >= 1);
    }

    #[test]
    fn overflow_is_reported() {
        let j = Csr { n: 2, row_start: vec![0, 1, 2], cols: vec![0, 1], vals: vec![0.0, 0.0] };
        struct BlowupJ(Blowup, Csr);
        impl Rhs for BlowupJ {
            fn len(&self) -> usize {
                2
            }
            fn eps(&self) -> &[f64] {
                self.0.eps()
            }
            fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
                self.0.rhs(t, y, out)
            }
            fn jacobian_pattern(&self) -> Option<Csr> {
                Some(self.1.clone())
            }
            fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut Csr) {
                jac.vals[0] = -1.0;
                jac.vals[1] = 2e300 * y[1] - 1.0;
            }
        }
        let mut s = Stepper::new(Method::Rodas4 { rtol: 1e-6, atol: 1e-6 }, 2);
        let mut y = [1.0, 1.0];
        let r = s.advance(&mut BlowupJ(Blowup { eps: [1.0, 1.0] }, j), &mut y, 0.0, 1.0, 0.1);
        assert!(matches!(r, Err(SolveError::NonFinite { index: 1, .. } | SolveError::StepTooSmall { .. })), "{r:?}");
    }
}
