//! `rnnc check FILE... [--info]`

use super::{Report, load_file};
use crate::diag::has_errors;
use std::io::Write;
use std::path::PathBuf;

/// Checks every file; true when all are valid. With `info`, prints each valid file's parameter
/// count (its last circuit's): the total and each param array with its shape.
pub fn check(files: &[PathBuf], info: bool, report: &mut Report) -> bool {
    let mut ok = true;
    for f in files {
        let Some(id) = load_file(report, f) else {
            ok = false;
            continue;
        };
        let diags = crate::sema::check_file(&mut report.map, id);
        let valid = !has_errors(&diags);
        ok &= valid;
        report.diags.extend(diags);
        if info && valid {
            match crate::sema::compile(&mut report.map, id, None) {
                Ok(c) => {
                    let table = crate::weights::count(&c).table(&c.name);
                    let _ = std::io::stdout().lock().write_all(format!("{}: {table}", f.display()).as_bytes());
                }
                Err(d) => {
                    ok = false;
                    report.diags.extend(d);
                }
            }
        }
    }
    ok
}
