//! The preset forward motion: a circuit (`circuits/bioloid/walk.rnn`, circuit `preset`) that the
//! walk steps beside the robot's own circuit. Its inputs are commands from the sub-step machine
//! (lift a leg, swing the legs), not sensors, so the walk owns it: every control tick it sets the
//! commands as the engine's held inputs, reads the outputs as goals of the joints they name, and
//! advances it over the tick.

use crate::diag::Diag;
use crate::exec::{Backend, BackendKind, Engine, EngineOptions, InputSource};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::robot::ports::Ports;
use crate::solve::{Method, Stepper};
use crate::source::Span;

/// The commands, in the order [`COMMANDS`] names them.
pub const COMMANDS: [&str; 3] = ["lift_r", "lift_l", "swing"];
/// The neurons the walk reads besides the outputs: the smoothed lift of each leg (0..1).
pub const LIFT_NEURONS: [&str; 2] = ["up_r", "up_l"];

/// The preset circuit, running (on the interpreter: it is a handful of neurons, and a trial
/// makes its own).
pub struct Preset<'c> {
    engine: Engine<'c>,
    /// The commands in force, in [`COMMANDS`] order.
    commands: [f64; 3],
    /// For each input of the circuit (in [`Circuit::inputs`] order), its command.
    order: Vec<usize>,
    stepper: Stepper,
    y: Vec<f64>,
    values: Vec<f64>,
    /// (output neuron, motor index).
    outputs: Vec<(NeuronId, usize)>,
    lift_neurons: [NeuronId; 2],
    /// The circuit's own step (s).
    dt: f64,
}

impl<'c> Preset<'c> {
    /// Checks that `circuit` has the commands as inputs, the lift neurons, and outputs that name
    /// motors of `ports`; `dt` is its integration step; `named_at` is where the spec names it.
    pub fn new(
        circuit: &'c Circuit,
        bound: &Bound,
        ports: &Ports,
        dt: f64,
        named_at: Span,
    ) -> Result<Preset<'c>, Vec<Diag>> {
        let mut diags = Vec::new();
        let mut order = Vec::new();
        for id in circuit.inputs() {
            let name = &circuit.neurons[id].name;
            match COMMANDS.iter().position(|c| c == name) {
                Some(k) => order.push(k),
                None => diags.push(
                    Diag::error("rnnc::nnm_preset", format!("the preset circuit's input `{name}` is not a command"))
                        .label(circuit.neurons[id].span, "not one of lift_r, lift_l, swing")
                        .help("the walk drives exactly the inputs lift_r, lift_l (0 or 1) and swing (-1 to 1)"),
                ),
            }
        }
        let mut outputs = Vec::new();
        for id in circuit.outputs() {
            let n = &circuit.neurons[id];
            match ports.motors.iter().position(|m| m.name == n.name) {
                Some(k) => outputs.push((id, k)),
                None => diags.push(
                    Diag::error("rnnc::nnm_preset", format!("the preset circuit's output `{}` is not a joint", n.name))
                        .label(n.span, "no joint of the robot has this name")
                        .help("outputs of the preset circuit must be named after the robot's joints"),
                ),
            }
        }
        let lift: Vec<Option<NeuronId>> = LIFT_NEURONS.iter().map(|n| circuit.neuron(n)).collect();
        if lift.iter().any(|l| l.is_none()) {
            diags.push(
                Diag::error("rnnc::nnm_preset", "the preset circuit has no neurons `up_r` and `up_l`")
                    .label(named_at, "this circuit")
                    .help("the walk reads the smoothed lift of each leg (0 to 1) from neurons up_r and up_l"),
            );
        }
        if !diags.is_empty() {
            return Err(diags);
        }
        let opts = EngineOptions::new(BackendKind::Interp, Method::Rk4);
        let mut engine = Engine::new(circuit, bound, InputSource::defaults(circuit, bound), &opts);
        engine.held_inputs().fill(0.0);
        let y = engine.initial_state();
        let values = vec![0.0; engine.n_neurons()];
        Ok(Preset {
            stepper: engine.stepper(),
            engine,
            commands: [0.0; 3],
            order,
            y,
            values,
            outputs,
            lift_neurons: [lift[0].unwrap_or(0), lift[1].unwrap_or(0)],
            dt,
        })
    }

    /// Sets the commands: lift of the right and left leg (0 or 1), swing (-1 to 1).
    pub fn command(&mut self, lift_r: f64, lift_l: f64, swing: f64) {
        self.commands = [lift_r, lift_l, swing];
        let order = &self.order;
        for (slot, &k) in self.engine.held_inputs().iter_mut().zip(order) {
            *slot = self.commands[k];
        }
    }

    /// The commands now in force.
    pub fn commands(&self) -> [f64; 3] {
        self.commands
    }

    /// Writes the circuit's outputs at `t` into the goals of the joints they name.
    pub fn goals(&mut self, t: f64, goals: &mut [f64]) {
        self.engine.observe(t, &self.y, &mut self.values);
        for &(n, k) in &self.outputs {
            if let Some(g) = goals.get_mut(k) {
                *g = self.values[n];
            }
        }
    }

    /// The smoothed lift of leg `side` (0 right, 1 left) at the last [`Preset::goals`].
    pub fn lifted(&self, side: usize) -> f64 {
        self.values[self.lift_neurons[side]]
    }

    /// Advances the circuit from `t0` to `t1`; `Err` names the neuron that diverged.
    pub fn advance(&mut self, t0: f64, t1: f64) -> Result<(), String> {
        self.engine.advance(&mut self.stepper, &mut self.y, t0, t1, self.dt).map_err(|e| e.to_string())
    }
}
