//! The simulation driver shared by the consumers: integrate a back-end from 0 to T and hand every
//! neuron's values to a sink at each sample time.

use crate::exec::Backend;
use crate::ir::{Circuit, format_number};
use crate::solve::{Method, SolveError, Stats, Stepper};

/// How to run a simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// End time T.
    pub duration: f64,
    /// Step size H. Fixed-step methods need it; for adaptive methods it is the first trial step,
    /// and `None` lets them choose it ([`crate::solve::Stepper::advance_auto`]).
    pub dt: Option<f64>,
    /// Sample interval S: rows at 0, S, 2S, ... and at T.
    pub sample: f64,
    /// Integration method.
    pub method: Method,
}

/// Why a simulation stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A neuron's value became NaN or infinite.
    #[error("neuron `{neuron}` diverged (became {what}) at t = {t}")]
    Diverged {
        /// The neuron.
        neuron: String,
        /// The time.
        t: f64,
        /// `inf`, `-inf` or `NaN`.
        what: String,
    },
    /// The adaptive method could not make progress.
    #[error("the step size fell to {h:e} at t = {t}; the circuit may be stiff or singular here")]
    StepTooSmall {
        /// The time.
        t: f64,
        /// The step.
        h: f64,
    },
    /// The adaptive method took too many steps between two samples.
    #[error("the solver took {steps} steps between two samples and had only reached t = {t} (step {h:e})")]
    TooManySteps {
        /// How far it got.
        t: f64,
        /// Its step size there.
        h: f64,
        /// The steps taken.
        steps: u64,
    },
    /// The sink failed (e.g. the output file could not be written).
    #[error("writing the output failed: {0}")]
    Sink(#[from] std::io::Error),
}

impl SimError {
    /// The diagnostic, with a hint on what to try.
    pub fn to_diag(&self) -> crate::diag::Diag {
        let d = crate::diag::Diag::error("rnnc::run", self.to_string());
        match self {
            SimError::Diverged { .. } => d.help(
                "check the circuit's weights for runaway feedback, or use a smaller --dt (an explicit method is unstable when dt is large against the smallest eps)",
            ),
            SimError::StepTooSmall { .. } => d.help("loosen --rtol/--atol or use a fixed-step method"),
            SimError::TooManySteps { .. } => d.help(
                "the circuit may be stiff (try --method rodas4), the tolerances too tight, or the samples too far apart (--sample)",
            ),
            SimError::Sink(_) => d.help("check the output path and free disk space"),
        }
    }
}

/// The sample times: 0, S, 2S, ... and T itself when T is not a multiple of S.
pub fn sample_times(opts: &SimOptions) -> impl Iterator<Item = f64> {
    let (t_end, s) = (opts.duration, opts.sample);
    // The small allowance keeps T = 10, S = 0.1 from losing its last row to rounding.
    let n = (t_end / s * (1.0 + 1e-12) + 1e-9).floor() as u64;
    let last = n as f64 * s;
    let extra = (t_end - last > 1e-9 * s).then_some(t_end);
    (0..=n).map(move |k| k as f64 * s).chain(extra)
}

/// Runs `backend` from 0 to T, calling `sink(t, values)` at every sample time with every neuron's
/// value in declaration order.
pub fn simulate<B: Backend + ?Sized>(
    circuit: &Circuit,
    backend: &mut B,
    opts: &SimOptions,
    mut sink: impl FnMut(f64, &[f64]) -> std::io::Result<()>,
) -> Result<Stats, SimError> {
    let mut y = backend.initial_state();
    let mut values = vec![0.0; backend.n_neurons()];
    let mut stepper = Stepper::new(opts.method, y.len());
    let mut t_prev = 0.0;
    for (k, t) in sample_times(opts).enumerate() {
        if k > 0 {
            let step = match opts.dt {
                Some(h) => stepper.advance(backend, &mut y, t_prev, t, h),
                None => stepper.advance_auto(backend, &mut y, t_prev, t),
            };
            step.map_err(|e| match e {
                SolveError::NonFinite { index, t, value } => {
                    let n = backend.state_neurons()[index];
                    SimError::Diverged { neuron: circuit.neurons[n].name.clone(), t, what: format_number(value) }
                }
                SolveError::StepTooSmall { t, h } => SimError::StepTooSmall { t, h },
                SolveError::TooManySteps { t, h, steps } => SimError::TooManySteps { t, h, steps },
            })?;
        }
        backend.observe(t, &y, &mut values);
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Diverged {
                neuron: circuit.neurons[i].name.clone(),
                t,
                what: format_number(values[i]),
            });
        }
        sink(t, &values)?;
        t_prev = t;
    }
    Ok(stepper.stats())
}
