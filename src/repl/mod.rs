//! `rnnc repl`: explore circuits interactively.

use crate::cli::Report;
use crate::diag::Diag;
use std::path::Path;

/// Runs the REPL; true on a clean exit.
pub fn run(_file: Option<&Path>, report: &mut Report) -> bool {
    report.diags.push(Diag::error("rnnc::repl", "the REPL is not built yet"));
    false
}
