//! `rnnc graph FILE`: the circuit as Graphviz DOT on stdout.

use super::{Report, load_file};
use std::io::Write;
use std::path::Path;

/// Prints the DOT graph of a circuit; true on success.
pub fn graph(path: &Path, circuit: Option<&str>, report: &mut Report) -> bool {
    let Some(file) = load_file(report, path) else { return false };
    match crate::sema::compile(&mut report.map, file, circuit) {
        Ok(c) => {
            let dot = crate::ir::to_dot(&c);
            let mut out = std::io::stdout().lock();
            let _ = out.write_all(dot.as_bytes());
            true
        }
        Err(diags) => {
            report.diags.extend(diags);
            false
        }
    }
}
