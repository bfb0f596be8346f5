//! Circuit ↔ robot binding: output neurons named after joints drive the servos; input neurons
//! named after sensors receive the readings. A name the robot does not have is an error that
//! lists the names it does have.

use super::ports::{Port, Ports};
use crate::diag::Diag;
use crate::ir::{Circuit, NeuronId};

/// How a circuit's ports map onto a robot's.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    /// For each input the robot drives: its index in [`Circuit::inputs`] and the sensor port
    /// index feeding it. The other inputs keep the values the front door gave them.
    pub inputs: Vec<(usize, usize)>,
    /// For each driven motor: the output neuron and the motor index.
    pub outputs: Vec<(NeuronId, usize)>,
}

/// The port most likely meant by `name` ([`crate::suggest`]).
fn closest<'a>(name: &str, ports: &'a [Port]) -> Option<&'a str> {
    crate::suggest::close_names(name, ports.iter().map(|p| p.name.as_str()), 1).first().copied()
}

fn listing(ports: &[Port]) -> String {
    let names: Vec<&str> = ports.iter().map(|p| p.name.as_str()).collect();
    names.join(", ")
}

/// Binds `circuit` to a robot with `ports`; `robot` names the robot in messages. The inputs in
/// `given` have values from elsewhere (the user's `--input`), so they need not be sensors.
pub fn bind(circuit: &Circuit, ports: &Ports, robot: &str, given: &[NeuronId]) -> Result<Binding, Vec<Diag>> {
    let mut diags = Vec::new();
    let mut inputs = Vec::new();
    for (j, id) in circuit.inputs().into_iter().enumerate() {
        let n = &circuit.neurons[id];
        if given.contains(&id) {
            continue;
        }
        match ports.sensors.iter().position(|p| p.name == n.name) {
            Some(k) => inputs.push((j, k)),
            None => {
                let mut help = match closest(&n.name, &ports.sensors) {
                    Some(c) => format!("did you mean `{c}`? "),
                    None => String::new(),
                };
                help.push_str(&format!("the sensors of {robot} are: {}", listing(&ports.sensors)));
                if ports.motors.iter().any(|m| m.name == n.name) {
                    help = format!(
                        "`{0}` is a motor: drive it with `output {0}(EPS) = INIT;`, or read its angle with `input {0}_pos;`",
                        n.name
                    );
                }
                let d = Diag::error("rnnc::unknown_sensor", format!("{robot} has no sensor `{}`", n.name))
                    .label(n.span, "this input is not a sensor of the robot")
                    .help(help);
                diags.push(d);
            }
        }
    }
    let mut outputs: Vec<(NeuronId, usize)> = Vec::new();
    for id in circuit.outputs() {
        let n = &circuit.neurons[id];
        // Outputs of instances (dotted names) are the instance's business, not motors.
        if n.name.contains('.') {
            continue;
        }
        match ports.motors.iter().position(|p| p.name == n.name) {
            Some(k) => outputs.push((id, k)),
            None => {
                let mut help = match closest(&n.name, &ports.motors) {
                    Some(c) => format!("did you mean `{c}`? "),
                    None => String::new(),
                };
                help.push_str(&format!("the motors of {robot} are: {}", listing(&ports.motors)));
                diags.push(
                    Diag::error("rnnc::unknown_motor", format!("{robot} has no joint `{}`", n.name))
                        .label(n.span, "this output does not name a joint of the robot")
                        .help(help),
                );
            }
        }
    }
    if diags.is_empty() { Ok(Binding { inputs, outputs }) } else { Err(diags) }
}
