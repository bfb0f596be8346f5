//! Diagnostics: the one error value every phase reports, and its rendering with miette.
//!
//! Each phase has its own error enum (`syntax::SyntaxError`, `sema::CheckError`, ...) that says
//! *what* is wrong; each converts into a [`Diag`] that also says *where* (labels on spans) and
//! *how to fix it* (`help`). [`render`] turns a `Diag` into the `file:line:col` snippet with
//! markers that users see.

use crate::source::{SourceMap, Span};
use miette::{
    GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteError, MietteSpanContents, NamedSource, SourceCode,
    SourceSpan, SpanContents,
};
use std::fmt;
use std::sync::{Arc, OnceLock};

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
    source: Option<NamedSource<Clipped>>,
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
fn renderable(text: &Arc<String>) -> Clipped {
    if text.is_empty() || text.ends_with('\n') {
        return Clipped::new(Arc::clone(text));
    }
    let mut s = String::with_capacity(text.len() + 1);
    s.push_str(text);
    s.push('\n');
    Clipped::new(Arc::new(s))
}

/// How many bytes of a long line are shown either side of a label.
const CLIP: usize = 240;

/// A source text as miette reads it, with two changes. Only the lines around a span are
/// scanned (miette's own reader scans from the start of the text on every call, which with a
/// hundred diagnostics on a 1 MB file adds up). And at most [`CLIP`] bytes are shown either
/// side of a span, so that a 1 MB line (generated code, a minified file) is not printed whole by
/// every diagnostic on it. Ordinary lines come out exactly as miette shows them.
#[derive(Debug)]
struct Clipped {
    text: Arc<String>,
    /// Offsets of the `\n`s, found on first use.
    newlines: OnceLock<Vec<usize>>,
}

impl Clipped {
    fn new(text: Arc<String>) -> Self {
        Clipped { text, newlines: OnceLock::new() }
    }
}

impl SourceCode for Clipped {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        let text: &'a str = self.text.as_str();
        let bytes = text.as_bytes();
        let (lo, hi) = (span.offset(), span.offset() + span.len());
        // A lone `\r` is a line break to miette but not to the search below: read it miette's way.
        let lone_cr = || bytes.iter().enumerate().any(|(i, &c)| c == b'\r' && bytes.get(i + 1) != Some(&b'\n'));
        if hi > bytes.len() || (bytes.contains(&b'\r') && lone_cr()) {
            return bytes.read_span(span, before, after);
        }
        let nl = self
            .newlines
            .get_or_init(|| bytes.iter().enumerate().filter(|&(_, &b)| b == b'\n').map(|(i, _)| i).collect());
        let breaks_before = |at: usize| nl.partition_point(|&p| p < at);
        let line_start = |at: usize| match breaks_before(at) {
            0 => 0,
            k => nl[k - 1] + 1,
        };
        // The `before` lines above the span's and two more than the `after` lines below its end
        // (so that miette stops where it would in the whole text), then clipped.
        let mut start = line_start(lo);
        for _ in 0..before {
            if start == 0 {
                break;
            }
            start = line_start(start - 1);
        }
        let below = breaks_before(hi);
        let mut end = nl.get(below + after + 1).map_or(bytes.len(), |p| p + 1);
        start = start.max(lo.saturating_sub(CLIP));
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        end = end.min(hi.saturating_add(CLIP).max(hi));
        while !text.is_char_boundary(end) {
            end += 1;
        }
        let local = SourceSpan::new((lo - start).into(), span.len());
        let inner = bytes[start..end].read_span(&local, before, after)?;
        let data_start = start + inner.span().offset();
        Ok(Box::new(MietteSpanContents::new(
            &bytes[data_start..data_start + inner.span().len()],
            (data_start, inner.span().len()).into(),
            breaks_before(data_start),
            data_start - line_start(data_start),
            inner.line_count() + breaks_before(start),
        )))
    }
}

/// The longest message, label text or help shown (a 1 MB name in `unknown name `...`` is cut).
const MAX_TEXT: usize = 1000;

/// The longest stretch of source one label marks; a longer one (a 1 MB expression that is too
/// deep) is marked from its start for this many bytes.
const MAX_LABEL: usize = 8192;

fn clip_text(s: &str) -> String {
    if s.len() <= MAX_TEXT {
        return s.to_string();
    }
    let mut end = MAX_TEXT;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}…", &s[..end])
}

/// A label's `(offset, length)` for miette, cut to [`MAX_LABEL`] bytes (on a character boundary).
fn clip_span(text: &str, span: Span) -> (usize, usize) {
    if span.len() <= MAX_LABEL {
        return (span.start, span.len());
    }
    let mut end = (span.start + MAX_LABEL).min(text.len());
    while end < text.len() && !text.is_char_boundary(end) {
        end += 1;
    }
    (span.start, end.saturating_sub(span.start))
}

fn to_rendered(diag: &Diag, map: &SourceMap) -> Rendered {
    let severity = match diag.severity {
        Severity::Error => miette::Severity::Error,
        Severity::Warning => miette::Severity::Warning,
    };
    let Some(primary) = diag.primary() else {
        return Rendered {
            code: diag.code,
            message: clip_text(&diag.message),
            severity,
            source: None,
            labels: Vec::new(),
            help: diag.help.as_deref().map(clip_text),
            related: Vec::new(),
        };
    };
    let file = map.get(primary.file);
    let mut labels = Vec::new();
    let mut related = Vec::new();
    for (i, l) in diag.labels.iter().enumerate() {
        let msg = (!l.message.is_empty()).then(|| clip_text(&l.message));
        if l.span.file == primary.file {
            let span = clip_span(&file.text, l.span);
            labels.push(if i == 0 {
                LabeledSpan::new_primary_with_span(msg, span)
            } else {
                LabeledSpan::new_with_span(msg, span)
            });
        } else {
            let other = map.get(l.span.file);
            related.push(Rendered {
                code: "",
                message: format!("note: {}", clip_text(&l.message)),
                severity: miette::Severity::Advice,
                source: Some(NamedSource::new(other.name.clone(), renderable(&other.text))),
                labels: vec![LabeledSpan::new_primary_with_span(None, clip_span(&other.text, l.span))],
                help: None,
                related: Vec::new(),
            });
        }
    }
    Rendered {
        code: diag.code,
        message: clip_text(&diag.message),
        severity,
        source: Some(NamedSource::new(file.name.clone(), renderable(&file.text))),
        labels,
        help: diag.help.as_deref().map(clip_text),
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
