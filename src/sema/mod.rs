//! AST to checked, flat circuit: names, params, instances, and the loop and cable checks.
//!
//! Errors are collected, not stopped at the first: one `rnnc check` shows everything wrong.

mod elaborate;
mod error;
mod graph;
mod library;

pub use error::{CheckError, suggest};
pub use library::Library;

use crate::diag::{Diag, has_errors};
use crate::ir::{self, Override};
use crate::source::{FileId, SourceMap};
use std::collections::{HashMap, HashSet};

/// Elaborates circuit `name` (which must exist in `lib`) into a flat circuit, with every error found.
pub fn elaborate(lib: &Library, name: &str) -> (ir::Circuit, Vec<Diag>) {
    let mut e = elaborate::Elab::new(lib, name);
    if let Some((file, circ)) = lib.lookup(name) {
        e.circuit(file, circ, "", &HashMap::new());
    }
    let mut errors = std::mem::take(&mut e.errors);
    // The graph checks run even after other errors: names that failed to resolve stand in as
    // constants, so every loop and cable reported is real.
    e.out.dead_order = graph::dead_order(&e.out, &mut errors);
    graph::two_way_cables(&e.out, &e.spans, &e.two_way, &mut errors);
    (e.out, errors.iter().map(CheckError::to_diag).collect())
}

/// Drops repeated diagnostics: an error inside a circuit shows once, however often it is used.
fn dedup(diags: Vec<Diag>) -> Vec<Diag> {
    let mut seen = HashSet::new();
    diags.into_iter().filter(|d| seen.insert((d.code, d.message.clone(), d.primary()))).collect()
}

/// Checks every circuit of a file. Returns all diagnostics (empty when the file is valid).
pub fn check_file(map: &mut SourceMap, file: FileId) -> Vec<Diag> {
    match compile(map, file, None) {
        Ok(_) => Vec::new(),
        Err(diags) => diags,
    }
}

/// Checks every circuit of a file and returns circuit `name` (by default the file's last) as a
/// flat circuit; or every diagnostic found.
pub fn compile(map: &mut SourceMap, file: FileId, name: Option<&str>) -> Result<ir::Circuit, Vec<Diag>> {
    let (lib, mut diags) = Library::load(map, file);
    if has_errors(&diags) {
        return Err(dedup(diags));
    }
    let chosen = match name {
        Some(n) if !lib.main_circuits.iter().any(|c| c == n) => {
            return Err(vec![
                CheckError::NoSuchCircuit {
                    name: n.to_string(),
                    file: map.get(file).name.clone(),
                    known: lib.main_circuits.clone(),
                }
                .to_diag(),
            ]);
        }
        Some(n) => n.to_string(),
        None => lib.main_circuits.last().cloned().unwrap_or_default(),
    };
    let mut result = None;
    for c in &lib.main_circuits {
        let (circuit, errors) = elaborate(&lib, c);
        diags.extend(errors);
        if *c == chosen {
            result = Some(circuit);
        }
    }
    match result {
        Some(circuit) if !has_errors(&diags) => Ok(circuit),
        _ => Err(dedup(diags)),
    }
}

/// Resolves `--set NAME=VALUE` pairs: a param's name sets the param, a neuron's its initial value.
pub fn overrides(circuit: &ir::Circuit, sets: &[(String, f64)]) -> Result<Vec<Override>, Vec<Diag>> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (name, value) in sets {
        if let Some(p) = circuit.param(name) {
            out.push(Override::Param(p, *value));
        } else if let Some(n) = circuit.neuron(name) {
            out.push(Override::Init(n, *value));
        } else {
            let candidates =
                circuit.params.iter().map(|p| p.name.as_str()).chain(circuit.neurons.iter().map(|n| n.name.as_str()));
            errors.push(
                CheckError::UnknownSetName {
                    name: name.clone(),
                    params: circuit.params.iter().map(|p| p.name.clone()).collect(),
                    suggestion: suggest(name, candidates),
                }
                .to_diag(),
            );
        }
    }
    if errors.is_empty() { Ok(out) } else { Err(errors) }
}
