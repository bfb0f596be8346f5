//! Seed 000's Table 1 as circuits: the architectures, their seeded initial weights and the
//! generated `.rnn` text (`circuits/seed000/`, written by `cargo run --example seed000_circuits`).
//!
//! Every hidden neuron follows seed 000's eq. 1 as a discrete-time circuit (eps = 1, run with
//! `--method euler --dt 1`, so each delayed neuron is an exact unit delay):
//!
//! ```text
//! s_i(t+1) = s_i(t) + Σ_k c_ik x_k(t) + Σ_j d_ij tanh(s_j(t−τ)) + J_i
//! ```
//!
//! with f = identity on the input layer x, g = tanh on the hidden layer, and the delay τ a chain
//! of τ unit-delay neurons holding past activations. The read-out is linear:
//! `next_m(t) = Σ_i w_mi tanh(s_i(t)) + b_m`, the prediction of input m at step t made from the
//! inputs up to t−1. docs/learn.md ("Seed 000 circuits") gives the reasons for each choice.

use super::gait::{JOINTS, N_JOINTS};
use crate::ir::format_number;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::fmt::Write;

/// One row of seed 000's Table 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arch {
    /// The circuit's name and file stem.
    pub name: &'static str,
    /// The row's label in Table 1.
    pub label: &'static str,
    /// Hidden neurons.
    pub hidden: usize,
    /// The delay τ of every recurrent connection, in steps (Table 1's "Delay").
    pub tau: usize,
    /// Eq. 1's memory: the self term s_i(t) and the hidden-to-hidden d_ij connections.
    pub recurrent: bool,
    /// Elman: each hidden activation, τ steps old, feeds the input layer (weights `e`).
    pub hidden_to_input: bool,
    /// Output recurrence: each output, τ steps old, feeds the input layer (weights `o`).
    pub output_to_input: bool,
    /// The seed of the initial weights.
    pub seed: u64,
    /// The error the seed reports for this row (the units are not stated).
    pub seed_error: f64,
    /// What the row is, in one line.
    pub about: &'static str,
}

const fn arch(name: &'static str, label: &'static str, hidden: usize, tau: usize, seed: u64, seed_error: f64) -> Arch {
    Arch {
        name,
        label,
        hidden,
        tau,
        recurrent: true,
        hidden_to_input: false,
        output_to_input: false,
        seed,
        seed_error,
        about: "",
    }
}

/// The eleven rows of Table 1, in the seed's order.
pub const TABLE1: [Arch; 11] = [
    Arch {
        recurrent: false,
        about: "a feed-forward network: no self term, no recurrent connection",
        ..arch("nn", "Neural Network", 10, 0, 0, 1.72e-4)
    },
    Arch {
        about: "5 hidden neurons connected among themselves through a delay of 1",
        ..arch("rnn1", "RNN1", 5, 1, 1, 8.9e-5)
    },
    Arch {
        about: "8 hidden neurons connected among themselves through a delay of 1",
        ..arch("rnn2", "RNN2", 8, 1, 2, 4.7e-5)
    },
    Arch {
        about: "10 hidden neurons connected among themselves through a delay of 1",
        ..arch("rnn3", "RNN3", 10, 1, 3, 3.9e-5)
    },
    Arch {
        about: "12 hidden neurons connected among themselves through a delay of 1",
        ..arch("rnn4", "RNN4", 12, 1, 4, 7.6e-5)
    },
    Arch {
        about: "10 hidden neurons connected among themselves with no delay",
        ..arch("rnn5", "RNN5", 10, 0, 5, 3.3e-3)
    },
    Arch {
        about: "12 hidden neurons connected among themselves through a delay of 2",
        ..arch("rnn6", "RNN6", 12, 2, 6, 5.2e-3)
    },
    Arch {
        hidden_to_input: true,
        about: "RNN3 plus Elman feedback: the hidden layer, 1 step old, feeds the input layer",
        ..arch("rnn7", "RNN7", 10, 1, 7, 2.24e-4)
    },
    Arch {
        output_to_input: true,
        about: "RNN3 plus output recurrence: the outputs, 1 step old, feed the input layer",
        ..arch("rnn8", "RNN8", 10, 1, 8, 1.5e-4)
    },
    Arch {
        hidden_to_input: true,
        output_to_input: true,
        about: "RNN3 plus both feedbacks into the input layer",
        ..arch("rnn9", "RNN9", 10, 1, 9, 2.23e-4)
    },
    Arch {
        about: "RNN3's circuit and initial weights, to be trained by an extended Kalman filter",
        ..arch("rnn_ekf", "RNN with e-kalman", 10, 1, 3, 1.88e-5)
    },
];

/// The weights of one architecture. Matrices are row-major `Vec`s of rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// `c[i][k]`: input-layer neuron k → hidden i.
    pub c: Vec<[f64; N_JOINTS]>,
    /// `d[i][j]`: hidden j, τ steps old → hidden i (empty without recurrence).
    pub d: Vec<Vec<f64>>,
    /// `j[i]`: hidden i's bias J_i.
    pub j: Vec<f64>,
    /// `w[m][i]`: hidden i → output m.
    pub w: Vec<Vec<f64>>,
    /// `b[m]`: output m's bias.
    pub b: [f64; N_JOINTS],
    /// `e[k][j]`: hidden j, τ steps old → input-layer neuron k (Elman; empty otherwise).
    pub e: Vec<Vec<f64>>,
    /// `o[k][m]`: output m, τ steps old → input-layer neuron k (empty otherwise).
    pub o: Vec<[f64; N_JOINTS]>,
}

/// The self-weight d_ii starts here: a leak through the delayed path that keeps eq. 1's
/// integrating self term (weight 1) from drifting at the start of training.
pub const D_DIAGONAL: f64 = -0.5;
/// c_ik starts uniform in ±this, half of 1/√(fan-in): with larger input weights the drive
/// c·x pushes some hidden neurons of the gait data into tanh's flat tails (|s| > 3) before any
/// training; with these every initial circuit keeps |s| < 1.2 on the test set.
pub const C_SCALE: f64 = 0.5 / 3.1622776601683795; // 0.5 / √10
/// Off-diagonal d_ij and the feedback weights e, o start uniform in ±this.
pub const SMALL: f64 = 0.1;

/// A uniform number in [−a, a) from one draw.
fn uniform(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    a * (2.0 * u - 1.0)
}

impl Weights {
    /// The seeded initial weights (docs/learn.md): drawn from ChaCha8 seeded with `arch.seed`, in
    /// the order c, d, w, e, o (each row by row); c uniform in ±[`C_SCALE`], w in ±1/√H, d in
    /// ±[`SMALL`] plus [`D_DIAGONAL`] on the diagonal, e and o in ±[`SMALL`]; J and b are 0.
    pub fn init(arch: &Arch) -> Weights {
        let mut rng = ChaCha8Rng::seed_from_u64(arch.seed);
        let h = arch.hidden;
        let c = (0..h).map(|_| std::array::from_fn(|_| uniform(&mut rng, C_SCALE))).collect();
        let d = if arch.recurrent {
            (0..h)
                .map(|i| (0..h).map(|j| uniform(&mut rng, SMALL) + if i == j { D_DIAGONAL } else { 0.0 }).collect())
                .collect()
        } else {
            Vec::new()
        };
        let w_scale = 1.0 / (h as f64).sqrt();
        let w = (0..N_JOINTS).map(|_| (0..h).map(|_| uniform(&mut rng, w_scale)).collect()).collect();
        let e = if arch.hidden_to_input {
            (0..N_JOINTS).map(|_| (0..h).map(|_| uniform(&mut rng, SMALL)).collect()).collect()
        } else {
            Vec::new()
        };
        let o = if arch.output_to_input {
            (0..N_JOINTS).map(|_| std::array::from_fn(|_| uniform(&mut rng, SMALL))).collect()
        } else {
            Vec::new()
        };
        Weights { c, d, j: vec![0.0; h], w, b: [0.0; N_JOINTS], e, o }
    }
}

/// Names of the circuits' neurons and params, in one place for the generator and its users.
pub mod names {
    use super::JOINTS;

    /// Hidden neuron i's state (1-based in the text).
    pub fn state(i: usize) -> String {
        format!("s_h{}", i + 1)
    }
    /// Hidden neuron i's activation tanh(s).
    pub fn act(i: usize) -> String {
        format!("a_h{}", i + 1)
    }
    /// Hidden neuron i's activation `lag` steps old (`lag` = 0 is the activation itself).
    pub fn act_tap(i: usize, lag: usize) -> String {
        if lag == 0 { act(i) } else { format!("a_h{}_d{lag}", i + 1) }
    }
    /// Output m: the prediction of input m.
    pub fn output(m: usize) -> String {
        format!("next_{}", JOINTS[m].name)
    }
    /// Output m, `lag` steps old.
    pub fn output_tap(m: usize, lag: usize) -> String {
        if lag == 0 { output(m) } else { format!("next_{}_d{lag}", JOINTS[m].name) }
    }
    /// The input-layer neuron k when feedback enters it (else the port itself).
    pub fn input_layer(k: usize) -> String {
        format!("x_{}", JOINTS[k].name)
    }
    /// Weight c_ik.
    pub fn c(i: usize, k: usize) -> String {
        format!("c_h{}_{}", i + 1, JOINTS[k].name)
    }
    /// Weight d_ij.
    pub fn d(i: usize, j: usize) -> String {
        format!("d_h{}_h{}", i + 1, j + 1)
    }
    /// Bias J_i.
    pub fn bias(i: usize) -> String {
        format!("J_h{}", i + 1)
    }
    /// Read-out weight w_mi.
    pub fn w(m: usize, i: usize) -> String {
        format!("w_{}_h{}", JOINTS[m].name, i + 1)
    }
    /// Read-out bias b_m.
    pub fn b(m: usize) -> String {
        format!("b_{}", JOINTS[m].name)
    }
    /// Elman weight e_kj.
    pub fn e(k: usize, j: usize) -> String {
        format!("e_{}_h{}", JOINTS[k].name, j + 1)
    }
    /// Output-feedback weight o_km.
    pub fn o(k: usize, m: usize) -> String {
        format!("o_{}_{}", JOINTS[k].name, JOINTS[m].name)
    }
}

/// The circuit of `arch` with initial weights `w`, as `.rnn` text.
pub fn circuit_text(arch: &Arch, wts: &Weights) -> String {
    use names::*;
    let h = arch.hidden;
    let feedback = arch.hidden_to_input || arch.output_to_input;
    let mut s = String::new();
    let mut line = |text: String| {
        s.push_str(&text);
        s.push('\n');
    };
    line("// Generated by `cargo run --example seed000_circuits`; do not edit (tests/seed000.rs checks it).".into());
    line(format!("// Seed 000, Table 1, {}: {}.", arch.label, arch.about));
    line("// Run with `--method euler --dt 1`: every eps-1 neuron is then an exact unit delay (one sample).".into());
    line(format!(
        "// Weights are params with seeded initial values (seed {}); docs/learn.md explains the model.",
        arch.seed
    ));
    line(format!("circuit {} {{", arch.name));
    line("    // Input ports: the ten joint angles at step t, in radians.".into());
    for j in &JOINTS {
        line(format!("    input {};", j.name));
    }
    line("    // Input to hidden, c_ik.".into());
    for i in 0..h {
        for k in 0..N_JOINTS {
            line(format!("    param {} = {};", c(i, k), format_number(wts.c[i][k])));
        }
    }
    if arch.recurrent {
        line(format!("    // Hidden to hidden through the delay tau = {}, d_ij.", arch.tau));
        for i in 0..h {
            for j in 0..h {
                line(format!("    param {} = {};", d(i, j), format_number(wts.d[i][j])));
            }
        }
    }
    line("    // Hidden biases J_i.".into());
    for i in 0..h {
        line(format!("    param {} = {};", bias(i), format_number(wts.j[i])));
    }
    line("    // Read-out w_mi and b_m.".into());
    for m in 0..N_JOINTS {
        for i in 0..h {
            line(format!("    param {} = {};", names::w(m, i), format_number(wts.w[m][i])));
        }
    }
    for m in 0..N_JOINTS {
        line(format!("    param {} = {};", b(m), format_number(wts.b[m])));
    }
    if arch.hidden_to_input {
        line(format!("    // Hidden ({} step old) to input layer, e_kj.", arch.tau));
        for k in 0..N_JOINTS {
            for j in 0..h {
                line(format!("    param {} = {};", e(k, j), format_number(wts.e[k][j])));
            }
        }
    }
    if arch.output_to_input {
        line(format!("    // Output ({} step old) to input layer, o_km.", arch.tau));
        for k in 0..N_JOINTS {
            for m in 0..N_JOINTS {
                line(format!("    param {} = {};", o(k, m), format_number(wts.o[k][m])));
            }
        }
    }
    let x = |k: usize| if feedback { input_layer(k) } else { JOINTS[k].name.to_string() };
    if feedback {
        line("    // Input layer: the joint angle plus the feedback into it.".into());
        for (k, joint) in JOINTS.iter().enumerate() {
            line(format!("    var {}(0);", input_layer(k)));
            let mut rhs = joint.name.to_string();
            if arch.hidden_to_input {
                for j in 0..h {
                    // Writing into a String cannot fail.
                    let _ = write!(rhs, " + {} * {}", e(k, j), act_tap(j, arch.tau));
                }
            }
            if arch.output_to_input {
                for m in 0..N_JOINTS {
                    let _ = write!(rhs, " + {} * {}", o(k, m), output_tap(m, arch.tau));
                }
            }
            line(format!("    {} := {rhs};", input_layer(k)));
        }
    }
    if arch.recurrent {
        line(format!(
            "    // Hidden layer, eq. 1: s_i(t+1) = s_i(t) + sum_k c_ik x_k(t) + sum_j d_ij tanh(s_j(t-{})) + J_i.",
            arch.tau
        ));
    } else {
        line("    // Hidden layer without memory: s_i(t+1) = sum_k c_ik x_k(t) + J_i.".into());
    }
    for i in 0..h {
        line(format!("    var {}(1) = 0;", state(i)));
        let mut terms: Vec<String> = Vec::new();
        if arch.recurrent {
            terms.push(state(i));
        }
        terms.extend((0..N_JOINTS).map(|k| format!("{} * {}", c(i, k), x(k))));
        if arch.recurrent {
            terms.extend((0..h).map(|j| format!("{} * {}", d(i, j), act_tap(j, arch.tau))));
        }
        terms.push(bias(i));
        line(format!("    {} := {};", state(i), terms.join(" + ")));
    }
    line("    // Activations tanh(s_i), dead (eps = 0): the present state's.".into());
    for i in 0..h {
        line(format!("    var {}(0);", act(i)));
        line(format!("    {} := tanh({});", act(i), state(i)));
    }
    let taps = if arch.recurrent || arch.hidden_to_input { arch.tau } else { 0 };
    if taps > 0 {
        line(format!("    // The delay chain: a_hi_dL holds tanh(s_i) of L steps ago (L = 1..{taps})."));
        for i in 0..h {
            for lag in 1..=taps {
                line(format!("    var {}(1) = 0;", act_tap(i, lag)));
                line(format!("    {} := {};", act_tap(i, lag), act_tap(i, lag - 1)));
            }
        }
    }
    line(
        "    // Read-out: next_m(t) = sum_i w_mi tanh(s_i(t)) + b_m predicts input m at step t from steps < t.".into(),
    );
    for m in 0..N_JOINTS {
        line(format!("    output {}(0);", output(m)));
        let terms: Vec<String> = (0..h).map(|i| format!("{} * {}", names::w(m, i), act(i))).collect();
        line(format!("    {} := {} + {};", output(m), terms.join(" + "), b(m)));
    }
    if arch.output_to_input && arch.tau > 0 {
        line(format!("    // The outputs' delay chain (L = 1..{}).", arch.tau));
        for m in 0..N_JOINTS {
            for lag in 1..=arch.tau {
                line(format!("    var {}(1) = 0;", output_tap(m, lag)));
                line(format!("    {} := {};", output_tap(m, lag), output_tap(m, lag - 1)));
            }
        }
    }
    line("}".into());
    s
}

/// Every Table 1 circuit: `(file name, text)`, as committed in `circuits/seed000/`.
pub fn generate() -> Vec<(String, String)> {
    TABLE1.iter().map(|a| (format!("{}.rnn", a.name), circuit_text(a, &Weights::init(a)))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_the_seeds_rows() {
        let h: Vec<(usize, usize)> = TABLE1.iter().map(|a| (a.hidden, a.tau)).collect();
        assert_eq!(
            h,
            [(10, 0), (5, 1), (8, 1), (10, 1), (12, 1), (10, 0), (12, 2), (10, 1), (10, 1), (10, 1), (10, 1)]
        );
        // The EKF row is RNN3 with another name: same weights, same equations.
        assert_eq!(Weights::init(&TABLE1[10]), Weights::init(&TABLE1[3]));
        let (a, b) = (circuit_text(&TABLE1[3], &Weights::init(&TABLE1[3])), generate()[10].1.clone());
        let body = |t: &str| t.lines().skip(5).collect::<Vec<_>>().join("\n");
        assert_eq!(body(&a), body(&b));
    }

    #[test]
    fn every_circuit_compiles() {
        for (name, text) in generate() {
            let mut map = crate::source::SourceMap::new();
            let file = map.add(name.clone(), text);
            let c = crate::sema::compile(&mut map, file, None).unwrap_or_else(|d| panic!("{name}: {d:?}"));
            assert_eq!(c.inputs().len(), N_JOINTS, "{name}");
        }
    }
}
