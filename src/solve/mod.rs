//! Time integrators for a circuit's state neurons.
//!
//! Every state neuron obeys `eps * dV/dt + V = rhs`, so a system hands the integrator its delays,
//! the values its neurons relax toward ([`Rhs::rhs`]) and their *drives* `rhs - V`
//! ([`Rhs::drive`]): the derivative is `drive / eps`. A back-end computes the drive without
//! forming `rhs` first where the neuron's equation contains the neuron itself (see
//! `ir::Drive`), so an integrator `y := y + x` advances by `x` however small it is against `y`.
//! Keeping the relaxation form alongside is what lets [`Method::Euler`] be an exact unit delay
//! when the step equals `eps`: it then takes `V = rhs`.
//!
//! A [`Stepper`] owns every scratch buffer, so [`Stepper::advance`] never allocates and can be
//! called once per output sample. The adaptive methods choose their first step themselves when
//! asked to ([`Stepper::advance_auto`], Hairer–Wanner's starting step) and give up with
//! [`SolveError::TooManySteps`] rather than creep along for ever.

mod dopri5;
mod euler;
mod first_step;
mod implicit;
mod rk4;
mod sparse_lu;
pub mod stability;

use dopri5::Dopri5;
use euler::Euler;
pub use implicit::LinearStats;
use implicit::Rodas4;
use rk4::Rk4;
pub use rk4::StepCoefs;

/// What an integrator needs from a circuit: the state neurons' delays, right-hand sides and
/// drives.
pub trait Rhs {
    /// Number of state (eps > 0) neurons.
    fn len(&self) -> usize;

    /// Whether the system has no state neurons.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Delay eps of each state neuron, all finite and > 0.
    fn eps(&self) -> &[f64];

    /// Writes into out[i] the right-hand side ("input", the value the neuron relaxes toward) of
    /// state neuron i at time t and state y. Euler at a step equal to eps takes it as the new
    /// value; every other use goes through [`Rhs::drive`].
    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]);

    /// Writes into out[i] the drive `rhs_i - y_i` of state neuron i at time t and state y, so
    /// that `eps_i * dy_i/dt = out[i]`. A back-end that knows the equations computes it without
    /// cancellation (the self terms folded); the default forms `rhs - y`. Wrappers must forward
    /// it, or they silently fall back to the default.
    fn drive(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.rhs(t, y, out);
        for (o, &yi) in out.iter_mut().zip(y) {
            *o -= yi;
        }
    }

    /// Advances `y` from `t` by one whole step of size `h` of a fixed-step `method` in one call
    /// (stages fused, e.g. compiled native code). Returns false, having done nothing, when the
    /// back-end has no fused step for `method`; the stepper then drives [`Rhs::rhs`] itself. A
    /// fused step must give the same numbers as the stage-by-stage one.
    fn fused_step(&mut self, _method: Method, _t: f64, _y: &mut [f64], _h: f64) -> bool {
        false
    }

    /// Advances `y` from `t` by up to `steps` whole steps of size `h` of a fixed-step `method`
    /// in one call, giving the numbers of that many calls of [`Rhs::fused_step`], but stopping
    /// after the first step that leaves a state non-finite (which is then in `y`). Returns how
    /// many steps it took (1 to `steps`), or `None`, having done nothing, when it cannot; the
    /// stepper then takes the steps one by one. The steps' times are not passed: a back-end
    /// whose steps depend on the time (inputs) must decline. Wrappers must forward it, or they
    /// silently fall back to one call per step.
    fn fused_steps(&mut self, _method: Method, _t: f64, _y: &mut [f64], _h: f64, _steps: u64) -> Option<u64> {
        None
    }

    /// The sparsity pattern of the Jacobian of the drives, `d drive_i / d y_j` (state by state:
    /// `d rhs_i / d y_j` minus the identity), with zero values, or `None` when the back-end
    /// cannot compute Jacobians.
    fn jacobian_pattern(&self) -> Option<Csr> {
        None
    }

    /// Fills `jac.vals` (laid out as [`Rhs::jacobian_pattern`] returned) with
    /// `d drive_i / d y_j` at `(t, y)`.
    fn jacobian(&mut self, _t: f64, _y: &[f64], _jac: &mut Csr) {}
}

/// Whether error-controlled methods can meet these tolerances: finite, >= 0, not both 0.
fn tolerances_usable(rtol: f64, atol: f64) -> bool {
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    ok(rtol) && ok(atol) && (rtol > 0.0 || atol > 0.0)
}

/// Step-size control shared by the adaptive methods: the standard rule `h * SAFETY * err^-exponent`,
/// with bounds on the change per step.
struct Controller {
    /// `1 / (q + 1)` for an error estimate of order `q`.
    exponent: f64,
    /// Largest growth per accepted step.
    fac_max: f64,
    /// Largest factor after a second rejection in a row (1 for no extra cut).
    fac_reject: f64,
}

impl Controller {
    /// Safety factor applied to the optimal step estimate.
    const SAFETY: f64 = 0.9;
    /// Smallest factor per step; keeps one odd error estimate from derailing h.
    const FAC_MIN: f64 = 0.2;

    /// The next step after accepting step `hs` with scaled error `err` (<= 1).
    fn accepted(&self, err: f64, hs: f64, after_reject: bool) -> f64 {
        let mut fac = if err == 0.0 {
            self.fac_max
        } else {
            (Self::SAFETY * err.powf(-self.exponent)).clamp(Self::FAC_MIN, self.fac_max)
        };
        // Growing right after a rejection tends to cause another one.
        if after_reject {
            fac = fac.min(1.0);
        }
        hs * fac
    }

    /// The retry after rejecting step `hs` with scaled error `err` (> 1, or NaN on overflow).
    fn rejected(&self, err: f64, hs: f64, after_reject: bool) -> f64 {
        // NaN errors (overflow in the stages) fall back to the largest cut.
        let fac = Self::SAFETY * err.powf(-self.exponent);
        let fac = if fac.is_nan() { Self::FAC_MIN } else { fac.clamp(Self::FAC_MIN, 1.0) };
        hs * if after_reject { fac.min(self.fac_reject) } else { fac }
    }
}

/// A sparse matrix in compressed sparse row form, its pattern fixed when it is made.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Csr {
    /// Number of rows (and columns: Jacobians here are square).
    pub n: usize,
    /// Row i's entries are `row_start[i]..row_start[i + 1]`; `row_start.len() == n + 1`.
    pub row_start: Vec<usize>,
    /// Column of each entry, ascending within a row.
    pub cols: Vec<usize>,
    /// Value of each entry.
    pub vals: Vec<f64>,
}

/// Integration method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Forward Euler in relaxation form; an exact unit delay when the step equals eps.
    Euler,
    /// Classic fixed-step 4-stage Runge–Kutta.
    Rk4,
    /// Adaptive Dormand–Prince 5(4). Tolerances should be finite and >= 0, not both 0; otherwise
    /// the accuracy cannot be met and [`Stepper::advance`] returns [`SolveError::StepTooSmall`].
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// Adaptive Rodas4, a linearly implicit (Rosenbrock) method of order 4(3), L-stable, for
    /// stiff circuits: its step follows the accuracy asked for, not the smallest eps. It needs
    /// the system's Jacobian ([`Rhs::jacobian_pattern`], [`Rhs::jacobian`]); without one
    /// [`Stepper::advance`] returns [`SolveError::StepTooSmall`] with a NaN step at once.
    /// Tolerances as for [`Method::Dopri5`].
    Rodas4 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

/// Every method by the name the front doors use (`--method`, the REPL's `:run`, specs), with a
/// line on what it is.
pub const METHODS: [(&str, &str); 4] = [
    ("euler", "explicit Euler (with dt = eps a neuron is an exact unit delay)"),
    ("rk4", "classic fourth-order Runge–Kutta"),
    ("dopri5", "adaptive Dormand–Prince 5(4), explicit; rtol and atol"),
    ("rodas4", "adaptive Rodas4, implicit (Rosenbrock, L-stable) for stiff circuits; rtol and atol"),
];

impl Method {
    /// The method called `name` in [`METHODS`], with these tolerances for the adaptive ones.
    pub fn from_name(name: &str, rtol: f64, atol: f64) -> Option<Method> {
        Some(match name {
            "euler" => Method::Euler,
            "rk4" => Method::Rk4,
            "dopri5" => Method::Dopri5 { rtol, atol },
            "rodas4" => Method::Rodas4 { rtol, atol },
            _ => return None,
        })
    }

    /// The method's name in [`METHODS`].
    pub fn name(&self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::Rk4 => "rk4",
            Method::Dopri5 { .. } => "dopri5",
            Method::Rodas4 { .. } => "rodas4",
        }
    }

    /// Whether the method chooses its own steps (dt is then only the first trial step).
    pub fn is_adaptive(self) -> bool {
        matches!(self, Method::Dopri5 { .. } | Method::Rodas4 { .. })
    }
}

/// Most steps (accepted and rejected) an adaptive method takes in one [`Stepper::advance`] call
/// before giving up with [`SolveError::TooManySteps`]: a step size held far below the interval
/// by stiffness or by unreachable tolerances would otherwise run for hours. (Hairer and Wanner's
/// codes stop at 100,000 by default; this leaves room for long smooth stretches between samples.)
pub const MAX_ADAPTIVE_STEPS: u64 = 1_000_000;

/// Why an integration stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// State index `index` became NaN/inf at time `t` (the end time of the failed step).
    #[error("state {index} became non-finite (NaN or infinite) at t = {t}")]
    NonFinite {
        /// Index of the first non-finite state neuron.
        index: usize,
        /// End time of the step that produced it.
        t: f64,
        /// The bad value (NaN or an infinity).
        value: f64,
    },
    /// The step size `h` at time `t` fell below what f64 time can resolve
    /// (`h < 1e-12 * max(|t|, 1)`), or the step, times or tolerances were unusable
    /// (non-positive or NaN step, infinite times, invalid tolerances).
    #[error("step size {h} too small at t = {t}")]
    StepTooSmall {
        /// Time at which the step could not be taken.
        t: f64,
        /// The offending step size.
        h: f64,
    },
    /// An adaptive method took [`MAX_ADAPTIVE_STEPS`] steps in one call and had only reached `t`.
    #[error("{steps} steps without reaching the end of the interval, at t = {t} (step size {h})")]
    TooManySteps {
        /// How far it got.
        t: f64,
        /// The step size at that point.
        h: f64,
        /// The steps taken (accepted and rejected).
        steps: u64,
    },
}

/// Work counters, accumulated over the life of a [`Stepper`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive methods only).
    pub rejected: u64,
    /// Right-hand-side evaluations: calls to [`Rhs::rhs`], and the stages of fused steps.
    pub rhs_evals: u64,
}

/// Drives one [`Method`] over a system of fixed size, reusing preallocated buffers.
#[derive(Clone, Debug)]
pub struct Stepper {
    method: Method,
    n: usize,
    stats: Stats,
    scratch: Scratch,
}

/// Per-method buffers and memory, so each method only pays for what it uses.
#[derive(Clone, Debug)]
enum Scratch {
    Euler(Euler),
    Rk4(Rk4),
    Dopri5(Dopri5),
    Rodas4(Box<Rodas4>),
}

impl Stepper {
    /// Creates a stepper for systems with `n` state neurons; all scratch space is allocated here.
    pub fn new(method: Method, n: usize) -> Self {
        let scratch = match method {
            Method::Euler => Scratch::Euler(Euler::new(n)),
            Method::Rk4 => Scratch::Rk4(Rk4::new(n)),
            Method::Dopri5 { rtol, atol } => Scratch::Dopri5(Dopri5::new(n, rtol, atol)),
            Method::Rodas4 { rtol, atol } => Scratch::Rodas4(Box::new(Rodas4::new(n, rtol, atol))),
        };
        Stepper { method, n, stats: Stats::default(), scratch }
    }

    /// The method this stepper runs.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Work done so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The implicit method's Jacobians and factorisations so far; `None` for explicit methods.
    pub fn linear_stats(&self) -> Option<LinearStats> {
        match &self.scratch {
            Scratch::Rodas4(r) => Some(r.linear_stats),
            _ => None,
        }
    }

    /// Advances y from t0 to t1 (t1 > t0; usually the next output sample time).
    ///
    /// Fixed-step methods take steps of `h` at times `t0 + k*h`, the last one shortened so the
    /// run lands exactly on t1; a remainder below `1e-9*h` is absorbed into the previous step
    /// rather than taken as a sliver step. The adaptive methods use `h` as their first trial step
    /// (first call only), then their own error control, remembering the step size across calls
    /// and never stepping past t1; [`Stepper::advance_auto`] lets them choose the first step too.
    ///
    /// If `t1 <= t0` (or either is NaN) nothing happens. After a `NonFinite` error from an
    /// accepted step, `y` holds that step's result; when an adaptive method gives up because
    /// every shrunken trial step came out non-finite, `y` holds the last good state and `t` is
    /// the end of the last trial.
    ///
    /// # Panics
    ///
    /// If `y`, `sys.len()` or `sys.eps()` do not have the length given to [`Stepper::new`]
    /// (a caller bug, not a data condition).
    pub fn advance<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        h: f64,
    ) -> Result<(), SolveError> {
        self.advance_with(sys, y, t0, t1, Some(h))
    }

    /// [`Stepper::advance`] with the first step of an adaptive method chosen by Hairer, Nørsett
    /// and Wanner's starting-step algorithm (from the derivative's size and change over a trial
    /// Euler step; "Solving ODEs I", §II.4) on the first call; later calls continue with the
    /// step they remember. A fixed-step method has nothing to choose with: it returns
    /// [`SolveError::StepTooSmall`] with a NaN step, having done nothing.
    pub fn advance_auto<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &mut [f64],
        t0: f64,
        t1: f64,
    ) -> Result<(), SolveError> {
        self.advance_with(sys, y, t0, t1, None)
    }

    fn advance_with<R: Rhs + ?Sized>(
        &mut self,
        sys: &mut R,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        first: Option<f64>,
    ) -> Result<(), SolveError> {
        assert_eq!(y.len(), self.n, "state length differs from Stepper::new");
        assert_eq!(sys.len(), self.n, "system length differs from Stepper::new");
        assert_eq!(sys.eps().len(), self.n, "eps length differs from Stepper::new");
        if t0.is_nan() || t1.is_nan() || t1 <= t0 {
            return Ok(());
        }
        let h = first.unwrap_or(f64::NAN);
        // Infinite times would make the step loops run forever (or on NaN times).
        if !t0.is_finite() || !t1.is_finite() {
            return Err(SolveError::StepTooSmall { t: t0, h });
        }
        if self.n == 0 {
            return Ok(());
        }
        let stats = &mut self.stats;
        match &mut self.scratch {
            // A back-end's run of whole steps in one call where it can (`Rhs::fused_steps`),
            // else its fused step (one call per step) when it has one; the stages it ran count
            // as right-hand-side evaluations.
            Scratch::Euler(e) => fixed_grid_runs(t0, t1, h, |t, hs, t_end, run| {
                if let Some((len, end)) = run
                    && let Some(j) = sys.fused_steps(Method::Euler, t, y, hs, len)
                {
                    stats.steps += j;
                    stats.rhs_evals += j;
                    return check_finite(y, end(j)).map(|()| j);
                }
                if sys.fused_step(Method::Euler, t, y, hs) {
                    stats.steps += 1;
                    stats.rhs_evals += 1;
                } else {
                    e.step(sys, y, t, hs, stats);
                }
                check_finite(y, t_end).map(|()| 1)
            }),
            Scratch::Rk4(r) => fixed_grid_runs(t0, t1, h, |t, hs, t_end, run| {
                if let Some((len, end)) = run
                    && let Some(j) = sys.fused_steps(Method::Rk4, t, y, hs, len)
                {
                    stats.steps += j;
                    stats.rhs_evals += 4 * j;
                    return check_finite(y, end(j)).map(|()| j);
                }
                if sys.fused_step(Method::Rk4, t, y, hs) {
                    stats.steps += 1;
                    stats.rhs_evals += 4;
                } else {
                    r.step(sys, y, t, hs, t_end, stats);
                }
                check_finite(y, t_end).map(|()| 1)
            }),
            Scratch::Dopri5(d) => d.advance(sys, y, t0, t1, first, stats),
            Scratch::Rodas4(r) => r.advance(sys, y, t0, t1, first, stats),
        }
    }
}

/// Relative size of a remainder that is absorbed into the previous fixed step.
const SLIVER: f64 = 1e-9;

/// Smallest step f64 time can meaningfully resolve near `t`.
fn min_step(t: f64) -> f64 {
    1e-12 * t.abs().max(1.0)
}

/// Walks the fixed-step grid `t0 + k*h` up to t1, calling `step(t_start, step_size, t_end)`.
///
/// Non-final steps use exactly `h` as their size (not a difference of grid times), so that
/// `h == eps` stays an exact unit delay for Euler.
pub fn fixed_grid<F>(t0: f64, t1: f64, h: f64, mut step: F) -> Result<(), SolveError>
where
    F: FnMut(f64, f64, f64) -> Result<(), SolveError>,
{
    fixed_grid_runs(t0, t1, h, |t, hs, t_end, _| step(t, hs, t_end).map(|()| 1))
}

/// The steps of size `h` from grid step `k` on that are not the last one (at least 1: step
/// `k` is not). Grid times grow with the step index, so the last of them being short of the
/// landing rule's reach means all are.
fn whole_steps(t0: f64, t1: f64, h: f64, k: u64) -> u64 {
    let not_last = |j: u64| t1 - (if j == 0 { t0 } else { t0 + j as f64 * h }) > h * (1.0 + SLIVER);
    let mut m = (((t1 - t0) / h) as u64).saturating_sub(k).max(1);
    while m > 1 && !not_last(k + m - 1) {
        m -= 1;
    }
    m
}

/// The end time of step `j` of a run (see [`fixed_grid_runs`]).
type RunEnd<'a> = &'a dyn Fn(u64) -> f64;

/// [`fixed_grid`], offering runs of whole steps: `step(t, hs, t_end, run)` takes one step, or,
/// when `run` is `Some((len, end))`, any number `j` in `1..=len` of steps of size `h` from `t`
/// (none of them the last), `end(j)` the end time of the `j`-th. It returns how many it took.
fn fixed_grid_runs<F>(t0: f64, t1: f64, h: f64, mut step: F) -> Result<(), SolveError>
where
    F: FnMut(f64, f64, f64, Option<(u64, RunEnd)>) -> Result<u64, SolveError>,
{
    // Also rejects NaN and non-positive h, which would never reach t1.
    if h.is_nan() || h < min_step(t0.abs().max(t1.abs())) {
        return Err(SolveError::StepTooSmall { t: t0, h });
    }
    let mut k: u64 = 0;
    // How many steps from `k` on are known to be whole (none of them the last): counted down as
    // steps are taken, and worked out again only when used up, so not once per step for a
    // back-end that takes its steps one at a time.
    let mut whole: u64 = 0;
    loop {
        // Multiplying rather than accumulating keeps grid times free of drift.
        let t = if k == 0 { t0 } else { t0 + k as f64 * h };
        let rest = t1 - t;
        if rest <= 0.0 {
            // Unreachable by the landing rule below; guards against rounding surprises.
            return Ok(());
        }
        if rest <= h * (1.0 + SLIVER) {
            let hs = if rest >= h * (1.0 - SLIVER) { h } else { rest };
            return step(t, hs, t1, None).map(|_| ());
        }
        if whole == 0 {
            whole = whole_steps(t0, t1, h, k);
        }
        let end = |j: u64| t0 + (k + j) as f64 * h;
        let run = (whole > 1).then_some((whole, &end as RunEnd));
        let taken = step(t, h, end(1), run)?.clamp(1, whole);
        k += taken;
        whole -= taken;
    }
}

/// Reports the first non-finite state, attributing it to time `t`.
fn check_finite(y: &[f64], t: f64) -> Result<(), SolveError> {
    match y.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SolveError::NonFinite { index, t, value: y[index] }),
        None => Ok(()),
    }
}

/// Evaluates the derivative `drive / eps` into `k`, using `k` itself as the drive buffer.
///
/// The one place the explicit methods divide by eps (the JIT's fused steps mirror it).
fn derivative<R: Rhs + ?Sized>(sys: &mut R, t: f64, y: &[f64], k: &mut [f64], stats: &mut Stats) {
    sys.drive(t, y, k);
    stats.rhs_evals += 1;
    for (ki, &e) in k.iter_mut().zip(sys.eps()) {
        *ki /= e;
    }
}

#[cfg(test)]
pub(crate) mod test_systems {
    //! Plain-Rust systems with known solutions, shared by the method tests.

    use super::Rhs;

    /// eps = 0.1, rhs0 = y0 + y1, rhs1 = -y0 + y1: y0' = 10 y1, y1' = -10 y0,
    /// so y = (sin 10t, cos 10t) from (0, 1).
    pub struct Oscillator {
        pub eps: [f64; 2],
    }

    impl Oscillator {
        pub fn new() -> Self {
            Oscillator { eps: [0.1, 0.1] }
        }
        pub fn exact(t: f64) -> [f64; 2] {
            [(10.0 * t).sin(), (10.0 * t).cos()]
        }
    }

    impl Rhs for Oscillator {
        fn len(&self) -> usize {
            2
        }
        fn eps(&self) -> &[f64] {
            &self.eps
        }
        fn rhs(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
            out[0] = y[0] + y[1];
            out[1] = -y[0] + y[1];
        }
    }

    /// eps dV/dt + V = 0: V = V0 exp(-t/eps).
    pub struct Decay {
        pub eps: Vec<f64>,
    }

    impl Rhs for Decay {
        fn len(&self) -> usize {
            self.eps.len()
        }
        fn eps(&self) -> &[f64] {
            &self.eps
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) {
            out.fill(0.0);
        }
    }

    /// dV/dt = 1 (eps = 1, rhs = V + 1), recording every evaluation time.
    pub struct Clock {
        pub eps: [f64; 1],
        pub times: Vec<f64>,
    }

    impl Clock {
        pub fn new() -> Self {
            Clock { eps: [1.0], times: Vec::new() }
        }
    }

    impl Rhs for Clock {
        fn len(&self) -> usize {
            1
        }
        fn eps(&self) -> &[f64] {
            &self.eps
        }
        fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
            self.times.push(t);
            out[0] = y[0] + 1.0;
        }
    }

    /// Neuron 0 decays harmlessly; neuron 1 has rhs = y1^2 * 1e300 and overflows.
    pub struct Blowup {
        pub eps: [f64; 2],
    }

    impl Rhs for Blowup {
        fn len(&self) -> usize {
            2
        }
        fn eps(&self) -> &[f64] {
            &self.eps
        }
        fn rhs(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
            out[0] = 0.0;
            out[1] = y[1] * y[1] * 1e300;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_systems::*;
    use super::*;

    #[test]
    fn empty_interval_and_empty_system_are_no_ops() {
        for method in [Method::Euler, Method::Rk4, Method::Dopri5 { rtol: 1e-6, atol: 1e-6 }] {
            let mut s = Stepper::new(method, 2);
            let mut sys = Oscillator::new();
            let mut y = [0.0, 1.0];
            assert_eq!(s.advance(&mut sys, &mut y, 1.0, 1.0, 0.1), Ok(()));
            assert_eq!(s.advance(&mut sys, &mut y, 1.0, 0.5, 0.1), Ok(()));
            assert_eq!(s.advance(&mut sys, &mut y, f64::NAN, 0.5, 0.1), Ok(()));
            assert_eq!(y, [0.0, 1.0]);
            assert_eq!(s.stats(), Stats::default());
            assert_eq!(s.method(), method);

            let mut s = Stepper::new(method, 0);
            let mut sys = Decay { eps: vec![] };
            assert_eq!(s.advance(&mut sys, &mut [], 0.0, 1.0, 0.1), Ok(()));
        }
    }

    #[test]
    fn unusable_steps_and_times_are_errors_not_hangs() {
        for method in [Method::Euler, Method::Rk4, Method::Dopri5 { rtol: 1e-6, atol: 1e-6 }] {
            let mut sys = Oscillator::new();
            let mut y = [0.0, 1.0];
            for h in [0.0, -0.1, f64::NAN] {
                let mut s = Stepper::new(method, 2);
                let r = s.advance(&mut sys, &mut y, 0.0, 1.0, h);
                assert!(matches!(r, Err(SolveError::StepTooSmall { t: 0.0, .. })), "{method:?} {h}: {r:?}");
            }
            let mut s = Stepper::new(method, 2);
            let r = s.advance(&mut sys, &mut y, 0.0, f64::INFINITY, 0.1);
            assert!(matches!(r, Err(SolveError::StepTooSmall { .. })), "{r:?}");
        }
        // Tolerances that can never be met.
        for (rtol, atol) in [(0.0, 0.0), (-1.0, 1e-6), (f64::NAN, 1e-6), (1e-6, f64::INFINITY)] {
            let mut s = Stepper::new(Method::Dopri5 { rtol, atol }, 2);
            let r = s.advance(&mut Oscillator::new(), &mut [0.0, 1.0], 0.0, 1.0, 0.1);
            assert!(matches!(r, Err(SolveError::StepTooSmall { .. })), "{rtol} {atol}: {r:?}");
        }
    }

    #[test]
    fn adaptive_methods_choose_their_first_step_and_fixed_ones_cannot() {
        let j = Csr { n: 2, row_start: vec![0, 2, 4], cols: vec![0, 1, 0, 1], vals: vec![0.0; 4] };
        for method in [Method::Dopri5 { rtol: 1e-10, atol: 1e-10 }, Method::Rodas4 { rtol: 1e-9, atol: 1e-9 }] {
            struct Osc(Oscillator, Csr);
            impl Rhs for Osc {
                fn len(&self) -> usize {
                    2
                }
                fn eps(&self) -> &[f64] {
                    &self.0.eps
                }
                fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
                    self.0.rhs(t, y, out)
                }
                fn jacobian_pattern(&self) -> Option<Csr> {
                    Some(self.1.clone())
                }
                fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut Csr) {
                    // Drives y1 and -y0, over eps = 0.1.
                    jac.vals.copy_from_slice(&[0.0, 1.0, -1.0, 0.0]);
                }
            }
            let mut sys = Osc(Oscillator::new(), j.clone());
            let mut s = Stepper::new(method, 2);
            let mut y = [0.0, 1.0];
            s.advance_auto(&mut sys, &mut y, 0.0, 5.0).unwrap();
            let e = Oscillator::exact(5.0);
            let err = (y[0] - e[0]).abs().max((y[1] - e[1]).abs());
            assert!(err < 1e-6, "{method:?}: error {err}");
            assert!(s.stats().steps < 5000, "{method:?}: {:?}", s.stats());
        }
        for method in [Method::Euler, Method::Rk4] {
            let mut s = Stepper::new(method, 2);
            let mut y = [0.0, 1.0];
            let r = s.advance_auto(&mut Oscillator::new(), &mut y, 0.0, 1.0);
            assert!(matches!(r, Err(SolveError::StepTooSmall { t: 0.0, h }) if h.is_nan()), "{r:?}");
            assert_eq!(y, [0.0, 1.0]);
        }
    }

    #[test]
    fn an_adaptive_method_that_cannot_finish_gives_up() {
        // An explicit method on a 1 ns lag over 1000 s: held near 3.3 ns by stability, it would
        // need some 3e11 steps.
        let mut s = Stepper::new(Method::Dopri5 { rtol: 1e-6, atol: 1e-9 }, 1);
        let mut y = [1.0];
        let r = s.advance_auto(&mut Decay { eps: vec![1e-9] }, &mut y, 0.0, 1e3);
        match r {
            Err(SolveError::TooManySteps { t, h, steps }) => {
                assert_eq!(steps, MAX_ADAPTIVE_STEPS);
                assert!(t > 0.0 && t < 1e-2 && h < 1e-8, "t = {t}, h = {h}");
            }
            r => panic!("{r:?}"),
        }
        assert_eq!(s.stats().steps + s.stats().rejected, MAX_ADAPTIVE_STEPS);
    }

    #[test]
    fn fixed_grid_lands_on_t1_without_slivers() {
        let mut calls = Vec::new();
        fixed_grid(0.0, 0.95, 0.1, |t, hs, te| {
            calls.push((t, hs, te));
            Ok(())
        })
        .unwrap();
        assert_eq!(calls.len(), 10);
        for (k, &(t, hs, te)) in calls[..9].iter().enumerate() {
            assert_eq!(t, k as f64 * 0.1);
            assert_eq!(hs, 0.1);
            assert_eq!(te, (k + 1) as f64 * 0.1);
        }
        let (t, hs, te) = calls[9];
        assert_eq!((t, te), (0.9, 0.95));
        assert!((hs - 0.05).abs() < 1e-15);

        // A remainder of 1e-12 (< 1e-9*h) is absorbed: 10 steps, all of size h.
        let mut calls = Vec::new();
        fixed_grid(0.0, 1.0 + 1e-12, 0.1, |t, hs, te| {
            calls.push((t, hs, te));
            Ok(())
        })
        .unwrap();
        assert_eq!(calls.len(), 10);
        assert!(calls.iter().all(|c| c.1 == 0.1));
        assert_eq!(calls[9].2, 1.0 + 1e-12);

        // 3*0.1 overshoots 0.3 by one ulp: still exactly 3 steps of h.
        let mut n = 0;
        fixed_grid(0.0, 0.3, 0.1, |_, hs, _| {
            n += 1;
            assert_eq!(hs, 0.1);
            Ok(())
        })
        .unwrap();
        assert_eq!(n, 3);
    }

    #[test]
    fn runs_of_whole_steps_walk_the_grid_of_single_steps() {
        for (t0, t1, h) in
            [(0.0, 0.95, 0.1), (0.0, 1.0 + 1e-12, 0.1), (0.0, 0.3, 0.1), (2.5, 7.3, 1e-3), (-1.0, 1.0, 0.07)]
        {
            let mut single = Vec::new();
            fixed_grid(t0, t1, h, |t, hs, te| {
                single.push((t, hs, te));
                Ok(())
            })
            .unwrap();
            // Take runs of at most `most` steps, recording each step of a run as a single one.
            for most in [1, 2, 3, 1000, u64::MAX] {
                let mut walked = Vec::new();
                fixed_grid_runs(t0, t1, h, |t, hs, te, run| match run {
                    Some((len, end)) => {
                        assert!(len > 1, "a run of one step is offered as a single step");
                        let j = len.min(most);
                        let mut start = t;
                        for i in 1..=j {
                            walked.push((start, hs, end(i)));
                            start = end(i);
                        }
                        assert_eq!(end(1), te);
                        Ok(j)
                    }
                    None => {
                        walked.push((t, hs, te));
                        Ok(1)
                    }
                })
                .unwrap();
                assert_eq!(walked, single, "t0 {t0}, t1 {t1}, h {h}, runs of {most}");
            }
        }
    }
}
