//! AST to checked, flat circuit: names, params, instances, and the loop and cable checks.
//!
//! Errors are collected, not stopped at the first: one `rnnc check` shows everything wrong.

mod elaborate;
mod error;
mod graph;
mod library;

/// The one suggestion function ([`crate::suggest`]), under the name its callers know.
pub use crate::suggest::suggest;
pub use error::CheckError;
pub use library::{Expansion, Library};

/// Limits on what one file may expand to, with every instance copied out, so that a small file
/// (a chain of circuits that each instantiate the one below twice doubles at every level) cannot
/// make the checker run for hours or exhaust memory. Real circuits stay far below them.
pub mod limits {
    /// Deepest nesting of instances.
    pub const MAX_INSTANCE_DEPTH: u64 = 1000;
    /// Statements and expression nodes of all circuits of a file, instances expanded.
    /// About 400,000 neurons of the benchmark family: far beyond a robot's circuits.
    pub const MAX_NODES: u64 = 5_000_000;
    /// Bytes of the dotted names of all the params and neurons of a file, instances expanded.
    pub const MAX_NAME_BYTES: u64 = 64 << 20;
    /// The most diagnostics shown for one file (each shows its source lines, so thousands of
    /// them would bury the first, and take long to render): the cap of its [`crate::diag::Diags`].
    pub const MAX_ERRORS: usize = 100;
}

use crate::diag::{Diag, Diags};
use crate::ir::{self, Override};
use crate::source::{FileId, SourceMap};
use std::collections::HashMap;

/// Elaborates circuit `name` (which must exist in `lib`) into a flat circuit, with every error found.
/// Its drives are not derived yet ([`compile`] does that, `ir::Circuit::derive_drives`).
pub fn elaborate(lib: &Library, name: &str) -> (ir::Circuit, Vec<Diag>) {
    let mut diags = Diags::new(limits::MAX_ERRORS);
    let circuit = elaborate_into(lib, name, &mut diags);
    (circuit, diags.finish())
}

/// [`elaborate`], its errors added to `diags`.
fn elaborate_into(lib: &Library, name: &str, diags: &mut Diags) -> ir::Circuit {
    let mut e = elaborate::Elab::new(lib, name, diags);
    if let Some((file, circ)) = lib.lookup(name) {
        e.circuit(file, circ, "", &HashMap::new());
    }
    let (mut out, spans, two_way, fixed) = (e.out, e.spans, e.two_way, e.fixed);
    out.fixed_params = fixed_closure(&out, fixed);
    // The graph checks run even after other errors: names that failed to resolve stand in as
    // constants, so every loop and cable reported is real.
    let deps = graph::dependencies(&out);
    out.dead_order = graph::dead_order(&out, &deps, diags);
    graph::two_way_cables(&out, &deps, &spans, &two_way, diags);
    out
}

/// `fixed` and every param their values read, sorted and each once.
fn fixed_closure(c: &ir::Circuit, mut todo: Vec<ir::ParamId>) -> Vec<ir::ParamId> {
    let mut seen = vec![false; c.params.len()];
    while let Some(p) = todo.pop() {
        if p >= seen.len() || seen[p] {
            continue;
        }
        seen[p] = true;
        for e in c.exprs.subtree(c.params[p].value) {
            if let ir::Expr::Param(q) = c.exprs.get(e) {
                todo.push(q);
            }
        }
    }
    (0..seen.len()).filter(|&p| seen[p]).collect()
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
    // One collector for the file: an error inside a circuit shows once, however often it is used.
    let mut diags = Diags::new(limits::MAX_ERRORS);
    let (lib, loaded) = Library::load(map, file);
    diags.extend(loaded);
    if diags.has_errors() {
        return Err(diags.finish());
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
    // Every circuit is elaborated on its own, so the work is the sum of their expanded sizes.
    let sizes = lib.expansions(&lib.main_circuits);
    let mut total = Expansion::default();
    for (c, size) in lib.main_circuits.iter().zip(&sizes) {
        total.nodes = total.nodes.saturating_add(size.nodes);
        total.name_bytes = total.name_bytes.saturating_add(size.name_bytes);
        if let Some(reason) = too_large(size, &total) {
            let span = lib.lookup(c).map(|(f, i)| lib.asts[f].circuits[i].name.span).unwrap_or_default();
            diags.push(CheckError::TooLarge { circuit: c.clone(), reason, span }.to_diag());
            break;
        }
        let circuit = elaborate_into(&lib, c, &mut diags);
        if *c == chosen {
            result = Some(circuit);
        }
    }
    match result {
        Some(mut circuit) if !diags.has_errors() => {
            // The drives are part of the IR every back-end reads. Derived once the syntax trees
            // are gone, so that their nodes do not add to the front end's peak memory.
            drop(lib);
            circuit.derive_drives();
            Ok(circuit)
        }
        _ => Err(diags.finish()),
    }
}

/// Why a circuit of expanded size `size`, bringing the file's running total to `total`, is not
/// elaborated.
fn too_large(size: &Expansion, total: &Expansion) -> Option<String> {
    use limits::*;
    if size.depth > MAX_INSTANCE_DEPTH {
        Some(format!("its instances nest {} levels deep (the limit is {MAX_INSTANCE_DEPTH})", size.depth))
    } else if size.nodes > MAX_NODES {
        Some(format!(
            "with its instances expanded it has {} statements and expression nodes (the limit is {MAX_NODES})",
            size.nodes
        ))
    } else if size.name_bytes > MAX_NAME_BYTES {
        Some(format!(
            "with its instances expanded its dotted names take {} bytes (the limit is {MAX_NAME_BYTES})",
            size.name_bytes
        ))
    } else if total.nodes > MAX_NODES || total.name_bytes > MAX_NAME_BYTES {
        Some(format!(
            "together with the circuits before it, the file expands to more than {MAX_NODES} statements and \
             expression nodes (or {MAX_NAME_BYTES} bytes of names), counting every instance; it and the circuits \
             after it are not checked"
        ))
    } else {
        None
    }
}

/// Resolves `--set NAME=VALUE` pairs: a param's name sets the param, a neuron's its initial value.
pub fn overrides(circuit: &ir::Circuit, sets: &[(String, f64)]) -> Result<Vec<Override>, Vec<Diag>> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (name, value) in sets {
        if let Some(p) = circuit.param(name) {
            if circuit.fixed_params.binary_search(&p).is_ok() {
                errors.push(CheckError::FixedParam { name: name.clone(), span: circuit.params[p].span }.to_diag());
                continue;
            }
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
