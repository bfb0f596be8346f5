//! The diagnostics of one URDF file: the capped list they are collected in, and the name
//! suggestion of the "unknown link" and "unknown attribute" messages.
//!
//! Every phase of the reader reports through [`Report`] (the crate's capped collector), and every
//! suggestion comes from [`close_names`] (the crate's one suggestion function).

use super::code;
use crate::diag::{Diag, Diags};
use crate::source::Span;

/// At most this many diagnostics are reported for one file; a last one says how many more there were.
pub const MAX_DIAGS: usize = 100;

/// The problems found in one file: the crate's one capped collector ([`Diags`]), at most
/// [`MAX_DIAGS`] of them kept, each distinct one once.
pub(super) struct Report {
    diags: Diags,
}

impl Default for Report {
    fn default() -> Self {
        Report { diags: Diags::new(MAX_DIAGS) }
    }
}

impl Report {
    /// Keeps `d`, or counts it as dropped when the list is full.
    pub(super) fn push(&mut self, d: Diag) {
        self.diags.push(d);
    }

    /// Whether further diagnostics would be dropped (so costly ones need not be prepared).
    pub(super) fn full(&self) -> bool {
        self.diags.is_full()
    }

    /// How many problems have been reported so far (kept, repeated or dropped).
    pub(super) fn count(&self) -> usize {
        self.diags.pushed()
    }

    /// Whether nothing has been reported.
    pub(super) fn is_empty(&self) -> bool {
        self.diags.is_empty()
    }

    /// An error with one label and a help.
    pub(super) fn error(&mut self, code: &'static str, span: Span, message: String, label: &str, help: String) {
        self.push(Diag::error(code, message).label(span, label).help(help));
    }

    /// Reports a name that is defined twice.
    pub(super) fn duplicate(&mut self, what: &str, name: &str, second: Span, first: Span) {
        let d = Diag::error(code::DUPLICATE, format!("two {what}s are called `{}`", short(name)))
            .label(second, "defined again here")
            .label(first, "first defined here")
            .help(format!("give each {what} its own name"));
        self.push(d);
    }

    /// Reports a reference to a name that is not defined, with the likely intended ones.
    pub(super) fn unknown(&mut self, what: &str, name: &str, span: Span, known: &[&str]) {
        let label = format!("no {what} is called this");
        let message = format!("unknown {what} `{}`", short(name));
        if self.full() {
            // Only counted: the suggestion scans every known name, not worth it for a message
            // that is dropped.
            self.push(Diag::error(code::UNKNOWN_NAME, message).label(span, label));
            return;
        }
        let close = close_names(name, known);
        let help = if close.is_empty() {
            format!("the {what}s are {}", list(known, 12))
        } else {
            let shown: Vec<String> = close.iter().map(|c| format!("`{c}`")).collect();
            format!("did you mean {}?", shown.join(" or "))
        };
        self.error(code::UNKNOWN_NAME, span, message, &label, help);
    }

    /// The diagnostics, with a last one counting those dropped.
    pub(super) fn finish(self) -> Vec<Diag> {
        self.diags.finish_with(|more, next| {
            let d = Diag::error(code::TOO_MANY, format!("{more} more errors in this file were not shown"))
                .help("fix the errors above and read the file again");
            match next {
                Some(span) => d.label(span, "the next one is here"),
                None => d,
            }
        })
    }
}

/// Up to three of `known` that look like `name` mistyped, best first ([`crate::suggest`]: case
/// and separators ignored, a transposition one edit).
pub(super) fn close_names<'k>(name: &str, known: &[&'k str]) -> Vec<&'k str> {
    crate::suggest::close_names(name, known.iter().copied(), 3)
}

/// A value shown inside a message, cut so that a huge attribute does not make a huge line.
pub(super) fn short(s: &str) -> String {
    const MAX: usize = 40;
    if s.len() <= MAX {
        return s.to_string();
    }
    let mut end = MAX;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}…", s.get(..end).unwrap_or(""))
}

/// `a`, `b` and `c` (at most `max`, then "and N more").
pub(super) fn list(names: &[&str], max: usize) -> String {
    if names.is_empty() {
        return "none".to_string();
    }
    let shown: Vec<String> = names.iter().take(max).map(|n| format!("`{}`", short(n))).collect();
    let more = if names.len() > max { format!(" and {} more", names.len() - max) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}
