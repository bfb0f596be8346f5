//! The preset forward motion: a circuit (`circuits/bioloid/walk.rnn`, circuit `preset`) that the
//! walk steps beside the robot's own circuit. Its inputs are commands from the sub-step machine
//! (lift a leg, swing the legs), not sensors, so the walk owns it: every control tick it sets the
//! commands, reads the outputs as goals of the joints they name, and advances it over the tick.

use crate::diag::Diag;
use crate::exec::{Backend, Inputs, Interp};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::robot::ports::Ports;
use crate::solve::{Method, Stepper};
use crate::source::Span;
use std::cell::RefCell;
use std::rc::Rc;

/// The commands, in the order [`COMMANDS`] names them.
pub const COMMANDS: [&str; 3] = ["lift_r", "lift_l", "swing"];
/// The neurons the walk reads besides the outputs: the smoothed lift of each leg (0..1).
pub const LIFT_NEURONS: [&str; 2] = ["up_r", "up_l"];

/// The commands as the circuit reads them.
struct Commands(Rc<RefCell<[f64; 3]>>, Vec<usize>);

impl Inputs for Commands {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        let c = self.0.borrow();
        for (slot, &k) in out.iter_mut().zip(&self.1) {
            *slot = c[k];
        }
    }
}

/// The preset circuit, running.
pub struct Preset<'c> {
    backend: Interp<'c>,
    commands: Rc<RefCell<[f64; 3]>>,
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
        let commands = Rc::new(RefCell::new([0.0; 3]));
        let backend = Interp::new(circuit, bound, Box::new(Commands(commands.clone(), order)));
        let y = backend.initial_state();
        let values = vec![0.0; backend.n_neurons()];
        Ok(Preset {
            stepper: Stepper::new(Method::Rk4, y.len()),
            backend,
            commands,
            y,
            values,
            outputs,
            lift_neurons: [lift[0].unwrap_or(0), lift[1].unwrap_or(0)],
            dt,
        })
    }

    /// Sets the commands: lift of the right and left leg (0 or 1), swing (-1 to 1).
    pub fn command(&mut self, lift_r: f64, lift_l: f64, swing: f64) {
        *self.commands.borrow_mut() = [lift_r, lift_l, swing];
    }

    /// The commands now in force.
    pub fn commands(&self) -> [f64; 3] {
        *self.commands.borrow()
    }

    /// Writes the circuit's outputs at `t` into the goals of the joints they name.
    pub fn goals(&mut self, t: f64, goals: &mut [f64]) {
        self.backend.observe(t, &self.y, &mut self.values);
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
        self.stepper.advance(&mut self.backend, &mut self.y, t0, t1, self.dt).map_err(|e| e.to_string())
    }
}
