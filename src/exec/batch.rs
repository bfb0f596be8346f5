//! Many copies of one circuit advanced together ([`Batch`]): a parameter sweep, a population of
//! search trials, a training batch. Each copy (a *lane*) has its own bound values (params,
//! delays, initial state) and its own trajectory, which is bit for bit what a single
//! [`Engine`] run of that bind gives.
//!
//! Where the circuit allows it (the JIT asked for, a fixed-step method, and every drive a table
//! row of `weight * state` terms with nothing else in a stage), the lanes run side by side in the
//! JIT's lane kernel ([`super::jit::Wide`]): one pass over the circuit's rows advances
//! [`super::jit::LANES`] lanes with vector instructions. Any other circuit runs lane by lane on
//! its own engines: the same results, without the speed-up ([`Batch::is_wide`] says which).

use super::Backend;
use super::engine::{BackendKind, Engine, EngineOptions, InputSource, Note};
use super::jit::{JitOptions, Shape, Wide};
use super::sim::{SimError, SimOptions, sample_times};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::solve::stability::Stiffness;
use crate::solve::{Method, SolveError, Stepper, fixed_grid};

/// Why a batch stopped: which lane, and what happened to it.
#[derive(Debug)]
pub struct LaneError {
    /// The lane (the index of its bind).
    pub lane: usize,
    /// What went wrong there.
    pub error: SimError,
}

/// Copies of one circuit, each with its own bind, advanced together.
pub struct Batch<'c> {
    circuit: &'c Circuit,
    method: Method,
    /// One engine per lane: observes its lane, and steps it when the lane kernel does not.
    engines: Vec<Engine<'c>>,
    steppers: Vec<Stepper>,
    /// Each lane's state.
    ys: Vec<Vec<f64>>,
    wide: Option<Wide>,
}

impl<'c> Batch<'c> {
    /// A batch with one lane per bind in `bounds` (at least one), all reading `inputs`.
    pub fn new(circuit: &'c Circuit, bounds: &[Bound], inputs: &InputSource, opts: &EngineOptions) -> Batch<'c> {
        let fixed = matches!(opts.method, Method::Euler | Method::Rk4);
        let mut wide = None;
        let mut engines = Vec::new();
        if opts.backend == BackendKind::Jit && fixed && opts.jit.shape != Some(Shape::Straight) {
            // The lane kernel runs the CSR shape's tables, so its lanes are CSR-shape engines.
            let csr = EngineOptions { jit: JitOptions { shape: Some(Shape::Csr), ..opts.jit }, ..*opts };
            let mut binds = bounds.iter();
            if let Some(first) = binds.next().map(|b| Engine::new(circuit, b, inputs.clone(), &csr))
                && first.jit().is_some_and(|j| Wide::new(&[j]).is_some())
            {
                engines.push(first);
                engines.extend(binds.map(|b| Engine::new(circuit, b, inputs.clone(), &csr)));
                let jits: Option<Vec<_>> = engines.iter().map(Engine::jit).collect();
                wide = jits.and_then(|j| Wide::new(&j));
            }
        }
        if wide.is_none() {
            engines = bounds.iter().map(|b| Engine::new(circuit, b, inputs.clone(), opts)).collect();
        }
        let ys: Vec<Vec<f64>> = engines.iter().map(Engine::initial_state).collect();
        let steppers = engines.iter().map(Engine::stepper).collect();
        Batch { circuit, method: opts.method, engines, steppers, ys, wide }
    }

    /// Number of lanes.
    pub fn lanes(&self) -> usize {
        self.engines.len()
    }

    /// Whether the lanes run side by side in the JIT's lane kernel (rather than one by one).
    pub fn is_wide(&self) -> bool {
        self.wide.is_some()
    }

    /// What the user should know about how the lanes run (the JIT's fallback, say), from the
    /// first lane: every lane is built alike.
    pub fn note(&self) -> Option<&Note> {
        self.engines.first().and_then(Engine::note)
    }

    /// The first lane whose method is a poor fit at step `dt` ([`Engine::stiffness`]), with
    /// the neuron that makes it so.
    pub fn stiffness(&self, dt: f64) -> Option<(usize, NeuronId, Stiffness)> {
        self.engines.iter().enumerate().find_map(|(lane, e)| e.stiffness(dt).map(|(n, s)| (lane, n, s)))
    }

    /// Lane `lane`'s state.
    pub fn state(&self, lane: usize) -> &[f64] {
        &self.ys[lane]
    }

    /// Advances every lane from `t0` to `t1` with steps of `dt` (an adaptive method's first
    /// trial step; `None` lets it choose), as [`Engine::advance`] would each alone.
    pub fn advance(&mut self, t0: f64, t1: f64, dt: Option<f64>) -> Result<(), LaneError> {
        if let (Some(w), Some(h)) = (&mut self.wide, dt) {
            let lanes = (&mut self.engines[..], &mut self.steppers[..], &mut self.ys[..]);
            return advance_wide(w, lanes, self.method, self.circuit, (t0, t1, h));
        }
        let states = self.circuit.states();
        for (lane, ((e, s), y)) in self.engines.iter_mut().zip(&mut self.steppers).zip(&mut self.ys).enumerate() {
            let r = match dt {
                Some(h) => s.advance(e, y, t0, t1, h),
                None => s.advance_auto(e, y, t0, t1),
            };
            r.map_err(|e| LaneError { lane, error: SimError::from_solve(e, self.circuit, &states) })?;
        }
        Ok(())
    }

    /// Every neuron's value in lane `lane` at time `t` (its current state) into `out`.
    pub fn observe(&mut self, lane: usize, t: f64, out: &mut [f64]) -> Result<(), LaneError> {
        self.engines[lane].observe_checked(t, &self.ys[lane], out).map_err(|error| LaneError { lane, error })
    }

    /// Runs every lane from 0 to T, handing `sink(t, lane, values)` every neuron's values of
    /// each lane at each sample time, lane by lane within a time ([`super::sim::simulate`] for
    /// many lanes). Ctrl-C ends it with [`SimError::Interrupted`].
    pub fn simulate(
        &mut self,
        opts: &SimOptions,
        mut sink: impl FnMut(f64, usize, &[f64]) -> std::io::Result<()>,
    ) -> Result<(), LaneError> {
        let mut values = vec![0.0; self.circuit.neurons.len()];
        let mut t_prev = 0.0;
        for (k, t) in sample_times(opts.duration, opts.sample).enumerate() {
            if k > 0 {
                if crate::interrupt::requested() {
                    return Err(LaneError { lane: 0, error: SimError::Interrupted { t: t_prev } });
                }
                self.advance(t_prev, t, opts.dt)?;
            }
            for lane in 0..self.lanes() {
                self.observe(lane, t, &mut values)?;
                sink(t, lane, &values).map_err(|e| LaneError { lane, error: SimError::Sink(e) })?;
            }
            t_prev = t;
        }
        Ok(())
    }
}

/// [`Batch::advance`] on the lane kernel: the fixed-step grid of `solve::Stepper`, each step
/// taken by the kernel for all lanes at once (an Euler step onto a unit delay, which the kernel
/// does not take, by each lane's engine).
fn advance_wide(
    w: &mut Wide,
    (engines, steppers, ys): (&mut [Engine<'_>], &mut [Stepper], &mut [Vec<f64>]),
    method: Method,
    circuit: &Circuit,
    (t0, t1, h): (f64, f64, f64),
) -> Result<(), LaneError> {
    if t0.is_nan() || t1.is_nan() || t1 <= t0 {
        return Ok(());
    }
    let lane_error =
        |lane: usize, e: SolveError| LaneError { lane, error: SimError::from_solve(e, circuit, &circuit.states()) };
    if !t0.is_finite() || !t1.is_finite() {
        return Err(lane_error(0, SolveError::StepTooSmall { t: t0, h }));
    }
    for (l, y) in ys.iter().enumerate() {
        w.set_state(l, y);
    }
    let mut failed = 0;
    let r = fixed_grid(t0, t1, h, |t, hs, t_end| {
        if method == Method::Euler && !w.euler_ok(hs) {
            for (l, ((e, s), y)) in engines.iter_mut().zip(steppers.iter_mut()).zip(ys.iter_mut()).enumerate() {
                w.state(l, y);
                s.advance(e, y, t, t + hs, hs).inspect_err(|_| failed = l)?;
                w.set_state(l, y);
            }
            return Ok(());
        }
        match w.step(method, hs) {
            None => Ok(()),
            Some((lane, index)) => {
                failed = lane;
                let mut y = vec![0.0; ys[lane].len()];
                w.state(lane, &mut y);
                Err(SolveError::NonFinite { index, t: t_end, value: y[index] })
            }
        }
    });
    for (l, y) in ys.iter_mut().enumerate() {
        w.state(l, y);
    }
    r.map_err(|e| lane_error(failed, e))
}
