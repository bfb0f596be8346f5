//! `rnnc check FILE...`

use super::{Report, load_file};
use crate::diag::has_errors;
use std::path::PathBuf;

/// Checks every file; true when all are valid.
pub fn check(files: &[PathBuf], report: &mut Report) -> bool {
    let mut ok = true;
    for f in files {
        let Some(id) = load_file(report, f) else {
            ok = false;
            continue;
        };
        let diags = crate::sema::check_file(&mut report.map, id);
        ok &= !has_errors(&diags);
        report.diags.extend(diags);
    }
    ok
}
