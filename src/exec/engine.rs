//! The one way to run a circuit. Every front door (`rnnc run`, robot rollouts, the REPL, `rnnc np`,
//! `rnnc train`) makes an [`Engine`] from a checked circuit, its bound values, an input source
//! and [`EngineOptions`], and drives it; none of them picks a back-end or maps solver errors itself.
//!
//! What the engine owns, so that the front doors cannot drift apart:
//! - the back-end choice, and the JIT's fallback to the interpreter as a typed [`Note`];
//! - the Jacobian that implicit methods need, derived from the IR when the back-end has none;
//! - rebinding new values without recompiling ([`Engine::rebind`]);
//! - the input source, whose held values the environment may overwrite ([`Engine::held_inputs`]);
//! - the step-count guard of fixed-step methods ([`check_steps`]);
//! - the mapping of solver errors to [`SimError`]s that name neurons.
//!
//! Library errors carry data; the front door that shows them writes the words.

use super::jit::{Jit, JitError, JitOptions};
use super::sim::{self, SimError, SimOptions};
use super::{Backend, ConstInputs, Inputs, Interp, SeriesInputs, SparseJacobian};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::solve::stability::{self, Stiffness};
use crate::solve::{Csr, Method, Rhs, Stats, Stepper};

/// More integration steps (or samples) than this is surely a typo in the duration or the step, not
/// a wish: at 1 ns a step it would take over a minute and a half.
pub const MAX_STEPS: f64 = 1e11;

/// Which evaluator runs a circuit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendKind {
    /// Native code compiled with cranelift; falls back to the interpreter if it cannot compile.
    Jit,
    /// The reference interpreter.
    Interp,
}

impl BackendKind {
    /// Every back-end by the name front doors use.
    pub const ALL: [(&'static str, BackendKind); 2] = [("jit", BackendKind::Jit), ("interp", BackendKind::Interp)];

    /// The back-end's name.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Jit => "jit",
            BackendKind::Interp => "interp",
        }
    }

    /// The back-end called `name`.
    pub fn from_name(name: &str) -> Option<BackendKind> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
    }
}

/// How an engine runs its circuit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EngineOptions {
    /// The evaluator asked for.
    pub backend: BackendKind,
    /// The integration method.
    pub method: Method,
    /// How the JIT compiles (chunk size, code shape).
    pub jit: JitOptions,
}

impl Default for EngineOptions {
    fn default() -> Self {
        EngineOptions { backend: BackendKind::Jit, method: Method::Rk4, jit: JitOptions::default() }
    }
}

impl EngineOptions {
    /// Options with this back-end and method, the JIT's defaults otherwise.
    pub fn new(backend: BackendKind, method: Method) -> Self {
        EngineOptions { backend, method, jit: JitOptions::default() }
    }
}

/// Something the user should know about how the circuit runs; the front door words it.
#[derive(Debug)]
pub enum Note {
    /// The JIT could not compile the circuit, so the interpreter runs it: same results, slower.
    JitFallback(JitError),
}

/// Why a run was refused before it started.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RunError {
    /// A fixed-step method would take more than [`MAX_STEPS`] steps.
    #[error("the run asks for {steps:.1e} integration steps, more than {MAX_STEPS:.0e}")]
    TooManySteps {
        /// The number of steps asked for.
        steps: f64,
    },
    /// More than [`MAX_STEPS`] samples would be handed to the sink.
    #[error("the run asks for {samples:.1e} sample rows, more than {MAX_STEPS:.0e}")]
    TooManySamples {
        /// The number of samples asked for.
        samples: f64,
    },
}

/// Checks a run's size before it starts: fixed-step methods take `duration / dt` steps, and every
/// method hands `duration / sample` samples on. Adaptive methods choose their own steps, so only
/// their samples count.
pub fn check_steps(method: Method, duration: f64, dt: f64, sample: f64) -> Result<(), RunError> {
    let fixed = matches!(method, Method::Euler | Method::Rk4);
    let steps = duration / dt;
    if fixed && steps > MAX_STEPS {
        return Err(RunError::TooManySteps { steps });
    }
    let samples = duration / sample;
    if samples > MAX_STEPS {
        return Err(RunError::TooManySamples { samples });
    }
    Ok(())
}

/// The input sources an engine can be given: held constants, or a time series whose inputs
/// without a column keep their held values.
#[derive(Clone, Debug)]
pub enum InputSource {
    /// Every input held at a value.
    Held(ConstInputs),
    /// A time series.
    Series(SeriesInputs),
}

impl InputSource {
    /// Every input held at its initial value in `bound`.
    pub fn defaults(circuit: &Circuit, bound: &Bound) -> InputSource {
        InputSource::Held(ConstInputs(circuit.inputs().iter().map(|&n| bound.init[n]).collect()))
    }
}

impl Inputs for InputSource {
    fn at(&mut self, t: f64, out: &mut [f64]) {
        match self {
            InputSource::Held(c) => c.at(t, out),
            InputSource::Series(s) => s.at(t, out),
        }
    }

    fn held_mut(&mut self) -> &mut [f64] {
        match self {
            InputSource::Held(c) => c.held_mut(),
            InputSource::Series(s) => s.held_mut(),
        }
    }
}

/// The back-end an engine drives. The JIT's code does not borrow the circuit, so it can be kept
/// after the engine is gone ([`Engine::into_compiled`]) and driven again later.
enum Runner<'c> {
    Jit(Box<Jit<'static>>),
    Interp(Box<Interp<'c>>),
}

/// A circuit ready to run: a back-end, the method, and what the method needs.
pub struct Engine<'c> {
    circuit: &'c Circuit,
    runner: Runner<'c>,
    method: Method,
    note: Option<Note>,
    /// The Jacobian for implicit methods when the back-end has none of its own.
    jac: Option<SparseJacobian>,
    params: Vec<f64>,
    eps: Vec<f64>,
    /// Scratch for the Jacobian's values.
    values: Vec<f64>,
}

impl<'c> Engine<'c> {
    /// Makes the back-end `opts` asks for; when the JIT cannot compile the circuit the interpreter
    /// takes over, and [`Engine::note`] says why.
    pub fn new(circuit: &'c Circuit, bound: &Bound, inputs: InputSource, opts: &EngineOptions) -> Engine<'c> {
        let interp = |inputs| Runner::Interp(Box::new(Interp::new(circuit, bound, Box::new(inputs))));
        let (runner, note) = match opts.backend {
            BackendKind::Interp => (interp(inputs), None),
            BackendKind::Jit => match Jit::with_options(circuit, bound, Box::new(inputs.clone()), opts.jit) {
                Ok(j) => (Runner::Jit(Box::new(j)), None),
                Err(e) => (interp(inputs), Some(Note::JitFallback(e))),
            },
        };
        Self::with_runner(circuit, bound, runner, note, opts.method)
    }

    /// An engine around code compiled earlier for `circuit` (kept with [`Engine::into_compiled`]),
    /// rebound to `bound`: no compile.
    pub fn from_compiled(circuit: &'c Circuit, bound: &Bound, mut jit: Jit<'static>, method: Method) -> Engine<'c> {
        jit.rebind(bound);
        Self::with_runner(circuit, bound, Runner::Jit(Box::new(jit)), None, method)
    }

    /// The compiled code, to run again later without compiling (`None` on the interpreter).
    pub fn into_compiled(self) -> Option<Jit<'static>> {
        match self.runner {
            Runner::Jit(j) => Some(*j),
            Runner::Interp(_) => None,
        }
    }

    /// The JIT behind this engine, if it runs on one (rebinding it directly leaves the engine's
    /// own copies of the bound values behind: for a JIT that is used alone from then on).
    pub(crate) fn jit_mut(&mut self) -> Option<&mut Jit<'static>> {
        match &mut self.runner {
            Runner::Jit(j) => Some(j),
            Runner::Interp(_) => None,
        }
    }

    fn with_runner(
        circuit: &'c Circuit,
        bound: &Bound,
        runner: Runner<'c>,
        note: Option<Note>,
        method: Method,
    ) -> Self {
        let mut engine = Engine {
            circuit,
            runner,
            method,
            note,
            jac: None,
            params: bound.params.clone(),
            eps: circuit.states().iter().map(|&n| bound.eps[n]).collect(),
            values: vec![0.0; circuit.neurons.len()],
        };
        engine.set_method(method);
        engine
    }

    fn backend(&self) -> &dyn Backend {
        match &self.runner {
            Runner::Jit(j) => j.as_ref(),
            Runner::Interp(i) => i.as_ref(),
        }
    }

    fn backend_mut(&mut self) -> &mut dyn Backend {
        match &mut self.runner {
            Runner::Jit(j) => j.as_mut(),
            Runner::Interp(i) => i.as_mut(),
        }
    }

    /// The circuit.
    pub fn circuit(&self) -> &'c Circuit {
        self.circuit
    }

    /// What the user should be told about how the circuit runs, if anything.
    pub fn note(&self) -> Option<&Note> {
        self.note.as_ref()
    }

    /// The note, taken away (to be shown once).
    pub fn take_note(&mut self) -> Option<Note> {
        self.note.take()
    }

    /// The back-end that actually runs (the interpreter after a JIT fallback).
    pub fn backend_kind(&self) -> BackendKind {
        match self.runner {
            Runner::Jit(_) => BackendKind::Jit,
            Runner::Interp(_) => BackendKind::Interp,
        }
    }

    /// The integration method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Switches the method (the REPL's `:run ... rodas4`); the Jacobian is derived when the new
    /// method needs one and the back-end has none.
    pub fn set_method(&mut self, method: Method) {
        self.method = method;
        let implicit = matches!(method, Method::Rodas4 { .. });
        if implicit && self.jac.is_none() && self.backend().jacobian_pattern().is_none() {
            self.jac = Some(SparseJacobian::new(self.circuit));
        }
    }

    /// Takes the values of another bind of the same circuit without recompiling: every neuron
    /// holds its (new) initial value again; the held inputs are reset to the bind's defaults only
    /// where the input source has no other value for them.
    pub fn rebind(&mut self, bound: &Bound) {
        self.backend_mut().rebind(bound);
        self.params.copy_from_slice(&bound.params);
        // The back-end's state list, not `Circuit::states` (which allocates): a batch rebinds
        // once per copy and sample.
        let states = match &self.runner {
            Runner::Jit(j) => j.state_neurons(),
            Runner::Interp(i) => i.state_neurons(),
        };
        for (e, &n) in self.eps.iter_mut().zip(states) {
            *e = bound.eps[n];
        }
    }

    /// The values the inputs hold (in [`Circuit::inputs`] order), for the environment to set
    /// between steps. A series overrides them for the inputs it has a column for.
    pub fn held_inputs(&mut self) -> &mut [f64] {
        self.backend_mut().inputs_mut().held_mut()
    }

    /// A stepper for the method, with its buffers made for this circuit.
    pub fn stepper(&self) -> Stepper {
        Stepper::new(self.method, self.backend().len())
    }

    /// Advances `y` from `t0` to `t1` (steps of `dt`, or `dt` as the first trial step of an
    /// adaptive method); a diverging neuron is named in the error.
    pub fn advance(&mut self, stepper: &mut Stepper, y: &mut [f64], t0: f64, t1: f64, dt: f64) -> Result<(), SimError> {
        let circuit = self.circuit;
        stepper
            .advance(self, y, t0, t1, dt)
            .map_err(|e| SimError::from_solve(e, circuit, self.backend().state_neurons()))
    }

    /// Every neuron's value at `(t, y)` into `out`, or the first one that is not finite.
    pub fn observe_checked(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), SimError> {
        self.backend_mut().observe(t, y, out);
        SimError::check_values(self.circuit, t, out)
    }

    /// Runs from 0 to T, handing every neuron's values to `sink` at each sample time
    /// ([`sim::simulate`]); Ctrl-C ends it with [`SimError::Interrupted`].
    pub fn simulate(
        &mut self,
        opts: &SimOptions,
        sink: impl FnMut(f64, &[f64]) -> std::io::Result<()>,
    ) -> Result<Stats, SimError> {
        let opts = SimOptions { method: self.method, ..*opts };
        let circuit = self.circuit;
        sim::simulate(circuit, self, &opts, sink)
    }

    /// Whether the method is a poor fit at step `dt` (an explicit step past its stability bound,
    /// or a stiff circuit under dopri5).
    pub fn stiffness(&self, dt: f64) -> Option<(NeuronId, Stiffness)> {
        let s = stability::check(self.method, dt, &self.eps)?;
        let index = match s {
            Stiffness::Unstable { index, .. } | Stiffness::Stiff { index, .. } => index,
        };
        Some((self.backend().state_neurons()[index], s))
    }
}

impl Rhs for Engine<'_> {
    fn len(&self) -> usize {
        self.backend().len()
    }

    fn eps(&self) -> &[f64] {
        self.backend().eps()
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.backend_mut().rhs(t, y, out);
    }

    fn drive(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.backend_mut().drive(t, y, out);
    }

    fn fused_step(&mut self, method: Method, t: f64, y: &mut [f64], h: f64) -> bool {
        self.backend_mut().fused_step(method, t, y, h)
    }

    fn fused_steps(&mut self, method: Method, t: f64, y: &mut [f64], h: f64, steps: u64) -> Option<u64> {
        self.backend_mut().fused_steps(method, t, y, h, steps)
    }

    fn jacobian_pattern(&self) -> Option<Csr> {
        match &self.jac {
            Some(j) => Some(j.pattern()),
            None => self.backend().jacobian_pattern(),
        }
    }

    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut Csr) {
        let mut values = std::mem::take(&mut self.values);
        match self.jac.take() {
            Some(mut j) => {
                self.backend_mut().observe(t, y, &mut values);
                j.eval(&values, &self.params, jac);
                self.jac = Some(j);
            }
            None => self.backend_mut().jacobian(t, y, jac),
        }
        self.values = values;
    }
}

impl Backend for Engine<'_> {
    fn initial_state(&self) -> Vec<f64> {
        self.backend().initial_state()
    }

    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.backend_mut().observe(t, y, out);
    }

    fn n_neurons(&self) -> usize {
        self.backend().n_neurons()
    }

    fn state_neurons(&self) -> &[NeuronId] {
        self.backend().state_neurons()
    }

    fn rebind(&mut self, bound: &Bound) {
        Engine::rebind(self, bound);
    }

    fn inputs_mut(&mut self) -> &mut dyn Inputs {
        self.backend_mut().inputs_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::SourceMap;

    fn compile(src: &str) -> Circuit {
        let mut map = SourceMap::new();
        let id = map.add("x.rnn", src);
        crate::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("{d:?}"))
    }

    const DECAY: &str = "circuit d { param k = 1; input u = 0; var y(1) = 1; y := -k * y + u; }";

    fn final_y(e: &mut Engine<'_>, t: f64) -> f64 {
        let mut last = 0.0;
        let opts = SimOptions { duration: t, dt: Some(1e-3), sample: t, method: e.method() };
        e.simulate(&opts, |_, v| {
            last = v[1];
            Ok(())
        })
        .unwrap();
        last
    }

    #[test]
    fn every_method_runs_on_every_backend_and_they_agree() {
        let c = compile(DECAY);
        let b = c.bind(&[]).unwrap();
        // eps dy/dt + y = -k y: y = exp(-2 t).
        let exact = (-2.0f64).exp();
        for method in [
            Method::Euler,
            Method::Rk4,
            Method::Dopri5 { rtol: 1e-9, atol: 1e-12 },
            Method::Rodas4 { rtol: 1e-9, atol: 1e-12 },
        ] {
            let mut got = Vec::new();
            for backend in [BackendKind::Jit, BackendKind::Interp] {
                let mut e = Engine::new(&c, &b, InputSource::defaults(&c, &b), &EngineOptions::new(backend, method));
                assert!(e.note().is_none());
                assert_eq!(e.backend_kind(), backend);
                got.push(final_y(&mut e, 1.0));
            }
            assert_eq!(got[0].to_bits(), got[1].to_bits(), "{method:?}: jit {} interp {}", got[0], got[1]);
            let tol = if method == Method::Euler { 2e-3 } else { 1e-7 };
            assert!((got[0] - exact).abs() < tol, "{method:?}: {} vs {exact}", got[0]);
        }
    }

    #[test]
    fn rebinding_changes_the_numbers_not_the_code() {
        let c = compile(DECAY);
        let b1 = c.bind(&[]).unwrap();
        let b2 = c.bind(&[crate::ir::Override::Param(c.param("k").unwrap(), 3.0)]).unwrap();
        let opts = EngineOptions::default();
        let mut e = Engine::new(&c, &b1, InputSource::defaults(&c, &b1), &opts);
        let first = final_y(&mut e, 1.0);
        e.rebind(&b2);
        let second = final_y(&mut e, 1.0);
        let mut fresh = Engine::new(&c, &b2, InputSource::defaults(&c, &b2), &opts);
        assert_eq!(second.to_bits(), final_y(&mut fresh, 1.0).to_bits());
        assert!((second - (-4.0f64).exp()).abs() < 1e-9);
        e.rebind(&b1);
        assert_eq!(first.to_bits(), final_y(&mut e, 1.0).to_bits());
    }

    #[test]
    fn held_inputs_are_what_the_circuit_reads() {
        let c = compile(DECAY);
        let b = c.bind(&[]).unwrap();
        for backend in [BackendKind::Jit, BackendKind::Interp] {
            let mut e = Engine::new(&c, &b, InputSource::defaults(&c, &b), &EngineOptions::new(backend, Method::Rk4));
            e.held_inputs()[0] = 2.0;
            // y -> u / 2 = 1.
            assert!((final_y(&mut e, 20.0) - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_step_guard_counts_fixed_steps_and_samples() {
        assert!(check_steps(Method::Rk4, 1e9, 1e-3, 1.0).is_err());
        assert!(check_steps(Method::Rodas4 { rtol: 1e-6, atol: 1e-9 }, 1e11, 1e-3, 1e9).is_ok());
        assert!(check_steps(Method::Dopri5 { rtol: 1e-6, atol: 1e-9 }, 1e11, 1e-3, 1e-3).is_err());
        assert!(check_steps(Method::Euler, 10.0, 1e-3, 1e-3).is_ok());
    }

    #[test]
    fn an_engine_can_move_to_another_thread() {
        fn send<T: Send>(_: &T) {}
        let c = compile(DECAY);
        let b = c.bind(&[]).unwrap();
        let e = Engine::new(&c, &b, InputSource::defaults(&c, &b), &EngineOptions::default());
        send(&e);
    }
}
