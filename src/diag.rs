//! Diagnostics: the one error value every phase reports, and its rendering with miette.
//!
//! Each phase has its own error enum (`syntax::SyntaxError`, `sema::CheckError`, ...) that says
//! *what* is wrong; each converts into a [`Diag`] that also says *where* (labels on spans) and
//! *how to fix it* (`help`). [`render`] turns a `Diag` into the `file:line:col` snippet with
//! markers that users see.

use crate::source::{SourceMap, Span};
use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource};
use std::fmt;

/// A marked place in the source and what to say there.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The marked bytes.
    pub span: Span,
    /// Text shown beside the marker.
    pub message: String,
}

/// How bad it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Stops the compile or the run.
    Error,
    /// Reported, but the work goes on.
    Warning,
}

/// A rendered-independent diagnostic: code, message, labelled spans, help.
#[derive(Clone, Debug, PartialEq)]
pub struct Diag {
    /// Stable identifier, e.g. `rnnc::unknown_name`.
    pub code: &'static str,
    /// One line saying what is wrong.
    pub message: String,
    /// Marked places; the first is the primary one.
    pub labels: Vec<Label>,
    /// How to fix it.
    pub help: Option<String>,
    /// Error or warning.
    pub severity: Severity,
}

impl Diag {
    /// An error with no labels yet.
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diag { code, message: message.into(), labels: Vec::new(), help: None, severity: Severity::Error }
    }

    /// A warning with no labels yet.
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Diag { severity: Severity::Warning, ..Diag::error(code, message) }
    }

    /// Adds a label.
    pub fn label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label { span, message: message.into() });
        self
    }

    /// Sets the help text.
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// The primary span, if any.
    pub fn primary(&self) -> Option<Span> {
        self.labels.first().map(|l| l.span)
    }
}

impl fmt::Display for Diag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// The miette view of a [`Diag`]: labels in the primary file, the others as related notes.
#[derive(Debug)]
struct Rendered {
    code: &'static str,
    message: String,
    severity: miette::Severity,
    source: Option<NamedSource<String>>,
    labels: Vec<LabeledSpan>,
    help: Option<String>,
    related: Vec<Rendered>,
}

impl fmt::Display for Rendered {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Rendered {}

impl miette::Diagnostic for Rendered {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        if self.code.is_empty() { None } else { Some(Box::new(self.code)) }
    }
    fn severity(&self) -> Option<miette::Severity> {
        Some(self.severity)
    }
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help.as_ref().map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.source.as_ref().map(|s| s as &dyn miette::SourceCode)
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() { None } else { Some(Box::new(self.labels.iter().cloned())) }
    }
    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn miette::Diagnostic> + 'a>> {
        if self.related.is_empty() {
            None
        } else {
            Some(Box::new(self.related.iter().map(|r| r as &dyn miette::Diagnostic)))
        }
    }
}

/// The text as miette should see it: miette drops a label at the very end of a text that does
/// not end in a newline (say, "unexpected end of file" after `x := 1 +`), so add one. Offsets,
/// lines and columns of everything else are unchanged.
fn renderable(text: &str) -> String {
    let mut s = text.to_string();
    if !s.is_empty() && !s.ends_with('\n') {
        s.push('\n');
    }
    s
}

fn to_rendered(diag: &Diag, map: &SourceMap) -> Rendered {
    let severity = match diag.severity {
        Severity::Error => miette::Severity::Error,
        Severity::Warning => miette::Severity::Warning,
    };
    let Some(primary) = diag.primary() else {
        return Rendered {
            code: diag.code,
            message: diag.message.clone(),
            severity,
            source: None,
            labels: Vec::new(),
            help: diag.help.clone(),
            related: Vec::new(),
        };
    };
    let file = map.get(primary.file);
    let mut labels = Vec::new();
    let mut related = Vec::new();
    for (i, l) in diag.labels.iter().enumerate() {
        let msg = (!l.message.is_empty()).then(|| l.message.clone());
        if l.span.file == primary.file {
            let span = (l.span.start, l.span.len());
            labels.push(if i == 0 {
                LabeledSpan::new_primary_with_span(msg, span)
            } else {
                LabeledSpan::new_with_span(msg, span)
            });
        } else {
            let other = map.get(l.span.file);
            related.push(Rendered {
                code: "",
                message: format!("note: {}", l.message),
                severity: miette::Severity::Advice,
                source: Some(NamedSource::new(other.name.clone(), renderable(&other.text))),
                labels: vec![LabeledSpan::new_primary_with_span(None, (l.span.start, l.span.len()))],
                help: None,
                related: Vec::new(),
            });
        }
    }
    Rendered {
        code: diag.code,
        message: diag.message.clone(),
        severity,
        source: Some(NamedSource::new(file.name.clone(), renderable(&file.text))),
        labels,
        help: diag.help.clone(),
        related,
    }
}

/// Renders a diagnostic as text: `file:line:col`, the source lines with markers, the help.
///
/// `color` picks ANSI colours (for a terminal) or plain text (for pipes, files and snapshots).
pub fn render(diag: &Diag, map: &SourceMap, color: bool) -> String {
    let theme = if color { GraphicalTheme::unicode() } else { GraphicalTheme::unicode_nocolor() };
    let handler = GraphicalReportHandler::new_themed(theme).with_width(100).with_links(false);
    let mut out = String::new();
    let rendered = to_rendered(diag, map);
    if handler.render_report(&mut out, &rendered).is_err() {
        // Rendering only fails on a broken formatter; fall back to the bare message.
        out = format!("error: {}\n", diag.message);
    }
    out
}

/// Whether any of these stops the work.
pub fn has_errors(diags: &[Diag]) -> bool {
    diags.iter().any(|d| d.severity == Severity::Error)
}
