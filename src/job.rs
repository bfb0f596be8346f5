//! Pieces the long jobs (`rnnc np`, `rnnc nnm`, `rnnc train`) share: atomic output files as diagnostics, the
//! checks of a TOML spec with spans into it, and the JSONL log that a resumed job cuts back to
//! its checkpoint.

use crate::diag::Diag;
use crate::source::{FileId, Span};
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// A file that cannot be written, as a diagnostic.
pub fn io_diag(path: &Path, e: impl std::fmt::Display) -> Diag {
    Diag::error("rnnc::io", format!("cannot write `{}`: {e}", path.display()))
        .help("check that the directory exists and is writable")
}

/// Writes a file atomically ([`crate::atomic::write`]), a failure as a diagnostic.
pub fn write_atomic(path: &Path, text: &[u8]) -> Result<(), Diag> {
    crate::atomic::write(path, text).map_err(|e| io_diag(path, e))
}

/// Keeps the first `lines` lines of the log at `path` (the rest are trials after the checkpoint,
/// which a resumed job runs again); a missing log counts as empty.
pub fn cut_log(path: &Path, lines: u64) -> Result<(), Diag> {
    let log = std::fs::read_to_string(path).unwrap_or_default();
    let kept: String = log.lines().take(lines as usize).map(|l| format!("{l}\n")).collect();
    write_atomic(path, kept.as_bytes())
}

/// Collects the errors found while checking a spec, each pointing into the spec file.
pub struct Checker {
    /// The spec file.
    pub file: FileId,
    /// The diagnostics so far.
    pub diags: Vec<Diag>,
    /// The code of every diagnostic, e.g. `rnnc::np_spec`.
    pub code: &'static str,
}

impl Checker {
    /// A checker for `file` whose diagnostics carry `code`.
    pub fn new(file: FileId, code: &'static str) -> Self {
        Checker { file, diags: Vec::new(), code }
    }

    /// The span of a byte range of the spec.
    pub fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    /// Records an error at `r`.
    pub fn err(&mut self, r: Range<usize>, msg: impl Into<String>, label: &str, help: impl Into<String>) {
        let d = Diag::error(self.code, msg).label(self.span(r), label).help(help);
        self.diags.push(d);
    }

    /// The value, with an error unless it is a positive finite number.
    pub fn positive(&mut self, v: &Spanned<f64>, what: &str) -> f64 {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            self.err(
                v.span(),
                format!("{what} must be a positive number, not {x}"),
                "here",
                format!("give {what} a value above 0"),
            );
        }
        x
    }
}
