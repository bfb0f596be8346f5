//! The sampling driver: integrate a back-end from 0 to T and hand every neuron's values to a sink
//! at each sample time. [`super::Engine::simulate`] is how front doors call it.

use super::Backend;
use crate::ir::{Circuit, NeuronId, format_number};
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
    /// The run was interrupted (Ctrl-C) at time `t`; what was made up to then was handed on.
    #[error("interrupted at t = {t}")]
    Interrupted {
        /// The last time handed to the sink.
        t: f64,
    },
}

impl SimError {
    /// The error of a solver, with the neuron behind a state index named.
    pub fn from_solve(e: SolveError, circuit: &Circuit, states: &[NeuronId]) -> SimError {
        match e {
            SolveError::NonFinite { index, t, value } => SimError::Diverged {
                neuron: states
                    .get(index)
                    .map_or_else(|| format!("state {index}"), |&n| circuit.neurons[n].name.clone()),
                t,
                what: format_number(value),
            },
            SolveError::StepTooSmall { t, h } => SimError::StepTooSmall { t, h },
            SolveError::TooManySteps { t, h, steps } => SimError::TooManySteps { t, h, steps },
        }
    }

    /// The first neuron of `values` (every neuron, in declaration order) that is not finite.
    pub fn check_values(circuit: &Circuit, t: f64, values: &[f64]) -> Result<(), SimError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => {
                Err(SimError::Diverged { neuron: circuit.neurons[i].name.clone(), t, what: format_number(values[i]) })
            }
        }
    }
}

/// The sample times up to `t_end` every `s`: 0, S, 2S, ... and T itself when T is not a multiple
/// of S. Every sampled output (the CSV of `rnnc run`, a robot's trajectory) uses these.
pub fn sample_times(t_end: f64, s: f64) -> impl Iterator<Item = f64> {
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
    for (k, t) in sample_times(opts.duration, opts.sample).enumerate() {
        if k > 0 {
            if crate::interrupt::requested() {
                return Err(SimError::Interrupted { t: t_prev });
            }
            let step = match opts.dt {
                Some(h) => stepper.advance(backend, &mut y, t_prev, t, h),
                None => stepper.advance_auto(backend, &mut y, t_prev, t),
            };
            step.map_err(|e| SimError::from_solve(e, circuit, backend.state_neurons()))?;
        }
        backend.observe(t, &y, &mut values);
        SimError::check_values(circuit, t, &values)?;
        sink(t, &values)?;
        t_prev = t;
    }
    Ok(stepper.stats())
}
