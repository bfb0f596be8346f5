//! Many copies of one circuit advanced together ([`Batch`]): a parameter sweep, a population of
//! search trials, a training batch. Each copy (a *lane*) has its own bound values (params,
//! delays, initial state) and its own trajectory, which is bit for bit what a single
//! [`Engine`] run of that bind gives.
//!
//! Where the circuit allows it (the JIT asked for, a fixed-step method, and every drive a table
//! row of `weight * state` terms with nothing else in a stage), the lanes run side by side in the
//! JIT's lane kernel ([`super::jit::Wide`]): one pass over the circuit's rows advances
//! [`super::jit::LANES`] lanes with vector instructions. Any other circuit runs lane by lane on
//! one engine rebound to each lane in turn: the same results, without the speed-up
//! ([`Batch::is_wide`] says which). Either way the circuit is compiled once, and a lane costs
//! only its bind and its state.

use super::engine::{BackendKind, Engine, EngineOptions, InputSource, Note};
use super::jit::{JitOptions, Shape, Wide};
use super::sim::{SimError, SimOptions, sample_times};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::solve::stability::{self, Stiffness};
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
    states: Vec<NeuronId>,
    lanes: Lanes<'c>,
    /// Each lane's state.
    ys: Vec<Vec<f64>>,
}

/// How the lanes are stepped.
enum Lanes<'c> {
    /// One engine, rebound to each lane in turn to step or observe it (compiled once, however
    /// many lanes), the lane it is bound to now, and each lane's stepper.
    Separate { engine: Box<Engine<'c>>, bound: usize, binds: Vec<Bound>, steppers: Vec<Stepper> },
    /// No lanes at all.
    Empty,
    /// The lane kernel. A lane is then its bind and its state: the kernel holds its weights,
    /// and a pure circuit's neurons are its states and its held initial values. An engine is
    /// made for a lane only for a step the kernel does not take (Euler onto a unit delay).
    Wide { wide: Box<Wide>, binds: Vec<Bound>, spare: Spare<'c> },
}

/// The lanes' own engines, made when first needed, and how to make them.
struct Spare<'c> {
    engines: Vec<Option<(Engine<'c>, Stepper)>>,
    inputs: InputSource,
    opts: EngineOptions,
}

impl<'c> Batch<'c> {
    /// A batch with one lane per bind in `bounds` (at least one), all reading `inputs`.
    pub fn new(circuit: &'c Circuit, bounds: &[Bound], inputs: &InputSource, opts: &EngineOptions) -> Batch<'c> {
        let fixed = matches!(opts.method, Method::Euler | Method::Rk4);
        let states = circuit.states();
        let ys: Vec<Vec<f64>> = bounds.iter().map(|b| states.iter().map(|&n| b.init[n]).collect()).collect();
        if opts.backend == BackendKind::Jit && fixed && opts.jit.shape != Some(Shape::Straight) {
            // The lane kernel runs the CSR shape's tables: one CSR-shape engine, rebound to each
            // lane in turn, gives every lane's tables.
            let csr = EngineOptions { jit: JitOptions { shape: Some(Shape::Csr), ..opts.jit }, ..*opts };
            if let Some(first) = bounds.first() {
                let mut probe = Engine::new(circuit, first, inputs.clone(), &csr);
                if let Some(wide) = probe.jit_mut().and_then(|j| Wide::new(j, bounds)) {
                    let spare =
                        Spare { engines: bounds.iter().map(|_| None).collect(), inputs: inputs.clone(), opts: csr };
                    let lanes = Lanes::Wide { wide: Box::new(wide), binds: bounds.to_vec(), spare };
                    return Batch { circuit, method: opts.method, states, lanes, ys };
                }
            }
        }
        let lanes = match bounds.first() {
            None => Lanes::Empty,
            Some(first) => {
                let engine = Engine::new(circuit, first, inputs.clone(), opts);
                let steppers = bounds.iter().map(|_| engine.stepper()).collect();
                Lanes::Separate { engine: Box::new(engine), bound: 0, binds: bounds.to_vec(), steppers }
            }
        };
        Batch { circuit, method: opts.method, states, lanes, ys }
    }

    /// Number of lanes.
    pub fn lanes(&self) -> usize {
        self.ys.len()
    }

    /// Whether the lanes run side by side in the JIT's lane kernel (rather than one by one).
    pub fn is_wide(&self) -> bool {
        matches!(self.lanes, Lanes::Wide { .. })
    }

    /// What the user should know about how the lanes run (the JIT's fallback, say), from the
    /// first lane: every lane is built alike.
    pub fn note(&self) -> Option<&Note> {
        match &self.lanes {
            Lanes::Separate { engine, .. } => engine.note(),
            Lanes::Wide { .. } | Lanes::Empty => None,
        }
    }

    /// The first lane whose method is a poor fit at step `dt` ([`Engine::stiffness`]), with
    /// the neuron that makes it so.
    pub fn stiffness(&self, dt: f64) -> Option<(usize, NeuronId, Stiffness)> {
        match &self.lanes {
            Lanes::Empty => None,
            Lanes::Separate { binds, .. } | Lanes::Wide { binds, .. } => {
                binds.iter().enumerate().find_map(|(lane, b)| {
                    let eps: Vec<f64> = self.states.iter().map(|&n| b.eps[n]).collect();
                    let s = stability::check(self.method, dt, &eps)?;
                    let (Stiffness::Unstable { index, .. } | Stiffness::Stiff { index, .. }) = s;
                    Some((lane, self.states[index], s))
                })
            }
        }
    }

    /// Lane `lane`'s state.
    pub fn state(&self, lane: usize) -> &[f64] {
        &self.ys[lane]
    }

    /// Advances every lane from `t0` to `t1` with steps of `dt` (an adaptive method's first
    /// trial step; `None` lets it choose), as [`Engine::advance`] would each alone.
    pub fn advance(&mut self, t0: f64, t1: f64, dt: Option<f64>) -> Result<(), LaneError> {
        let circuit = self.circuit;
        match &mut self.lanes {
            Lanes::Wide { wide, binds, spare } => {
                let Some(h) = dt else {
                    let e = SolveError::StepTooSmall { t: t0, h: f64::NAN };
                    return Err(LaneError { lane: 0, error: SimError::from_solve(e, circuit, &self.states) });
                };
                advance_wide(wide, (binds, spare, &mut self.ys[..]), self.method, circuit, (t0, t1, h))
            }
            Lanes::Empty => Ok(()),
            Lanes::Separate { engine, bound, binds, steppers } => {
                for (lane, (s, y)) in steppers.iter_mut().zip(&mut self.ys).enumerate() {
                    let e = bind_lane(engine, bound, binds, lane);
                    let r = match dt {
                        Some(h) => s.advance(e, y, t0, t1, h),
                        None => s.advance_auto(e, y, t0, t1),
                    };
                    r.map_err(|e| LaneError { lane, error: SimError::from_solve(e, circuit, &self.states) })?;
                }
                Ok(())
            }
        }
    }

    /// Every neuron's value in lane `lane` at time `t` (its current state) into `out`.
    pub fn observe(&mut self, lane: usize, t: f64, out: &mut [f64]) -> Result<(), LaneError> {
        let y = &self.ys[lane];
        let checked = match &mut self.lanes {
            Lanes::Empty => Ok(()),
            Lanes::Separate { engine, bound, binds, .. } => {
                bind_lane(engine, bound, binds, lane).observe_checked(t, y, out)
            }
            Lanes::Wide { binds, .. } => {
                // A pure circuit has no inputs and no dead neuron with an equation: every other
                // neuron holds its initial value, as the CSR shape's `observe` leaves it.
                out.copy_from_slice(&binds[lane].init);
                for (&n, &v) in self.states.iter().zip(y) {
                    out[n] = v;
                }
                SimError::check_values(self.circuit, t, out)
            }
        };
        checked.map_err(|error| LaneError { lane, error })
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

/// The shared engine of lane-by-lane stepping, bound to `lane` (rebound only if it is not).
fn bind_lane<'e, 'c>(
    engine: &'e mut Engine<'c>,
    bound: &mut usize,
    binds: &[Bound],
    lane: usize,
) -> &'e mut Engine<'c> {
    if *bound != lane {
        engine.rebind(&binds[lane]);
        *bound = lane;
    }
    engine
}

/// [`Batch::advance`] on the lane kernel: the fixed-step grid of `solve::Stepper`, each step
/// taken by the kernel for all lanes at once (an Euler step onto a unit delay, which the kernel
/// does not take, by each lane's engine).
fn advance_wide<'c>(
    w: &mut Wide,
    (binds, spare, ys): (&[Bound], &mut Spare<'c>, &mut [Vec<f64>]),
    method: Method,
    circuit: &'c Circuit,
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
            for (l, y) in ys.iter_mut().enumerate() {
                let (e, s) = spare.engines[l].get_or_insert_with(|| {
                    let e = Engine::new(circuit, &binds[l], spare.inputs.clone(), &spare.opts);
                    let s = e.stepper();
                    (e, s)
                });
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
