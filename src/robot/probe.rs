//! Probes: which of a circuit's neurons a robot run records at every control tick, chosen by
//! name or glob (`--probe 'reflex.*'`, `--probe-all`).
//!
//! A glob knows `*` (any run of characters, dots included, so `reflex.*` takes a nested
//! instance's members too) and `?` (any one character); every other character is literal, so an
//! array element `x[3]` is named as it is written.

use crate::glob;
use crate::ir::{Circuit, NeuronId};

/// The neurons chosen, in declaration order, each once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Probes {
    /// Their ids.
    pub ids: Vec<NeuronId>,
    /// Their names (as the CSV columns and the plots show them).
    pub names: Vec<String>,
}

/// A pattern that chose nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct NoMatch {
    /// The pattern as given.
    pub pattern: String,
    /// The closest neuron name, for a plain name that looks like a typo.
    pub suggestion: Option<String>,
    /// How many neurons the circuit has.
    pub neurons: usize,
    /// A few of its neuron names, to show what there is.
    pub examples: Vec<String>,
}

/// The neurons of `circuit` that `patterns` name (every one with `all`). Each pattern must match
/// at least one neuron; the first that does not is the error.
pub fn select(circuit: &Circuit, patterns: &[String], all: bool) -> Result<Probes, NoMatch> {
    let mut chosen = vec![all; circuit.neurons.len()];
    for pattern in patterns {
        let mut any = false;
        for (k, n) in circuit.neurons.iter().enumerate() {
            if glob::matches(pattern, &n.name) {
                chosen[k] = true;
                any = true;
            }
        }
        if !any {
            let is_glob = glob::is_pattern(pattern);
            let names = circuit.neurons.iter().map(|n| n.name.as_str());
            return Err(NoMatch {
                pattern: pattern.clone(),
                suggestion: if is_glob { None } else { crate::suggest::suggest(pattern, names) },
                neurons: circuit.neurons.len(),
                examples: circuit.neurons.iter().take(8).map(|n| n.name.clone()).collect(),
            });
        }
    }
    let ids: Vec<NeuronId> = (0..circuit.neurons.len()).filter(|&k| chosen[k]).collect();
    let names = ids.iter().map(|&k| circuit.neurons[k].name.clone()).collect();
    Ok(Probes { ids, names })
}
