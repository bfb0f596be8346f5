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
use std::collections::HashSet;
use std::fmt;
use std::hash::Hash;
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
const CLIP: usize = 100;

/// The longest stretch of one line that one label marks; a label running further along a line
/// (a 1 MB expression that is too deep) is marked from its start for this many bytes.
const MARK: usize = 100;

/// The longest stretch of source scanned for one label, whatever its lines.
const MAX_LABEL: usize = 8192;

/// What stands for the part of a line that is not shown.
const ELLIPSIS: &str = "…";

/// How many of the windows with an [`ELLIPSIS`] one rendering can hold (a few per label); past
/// them windows are shown without it.
const WINDOWS: usize = 64;

/// A source text as miette reads it, with three changes. Only the lines around a span are
/// scanned (miette's own reader scans from the start of the text on every call, which with a
/// hundred diagnostics on a 1 MB file adds up). At most [`CLIP`] bytes are shown either side of
/// a span, with an [`ELLIPSIS`] where a line is cut, so that a 1 MB line (generated code, a
/// minified file) is not printed whole by every diagnostic on it; and two labels far apart on
/// one long line are shown in two windows, not one window spanning both. A byte-order mark at
/// the start of the text is not shown and takes no column. Ordinary lines come out exactly as
/// miette shows them.
#[derive(Debug)]
struct Clipped {
    text: Arc<String>,
    /// Offsets of the `\n`s, found on first use.
    newlines: OnceLock<Vec<usize>>,
    /// Windows with an ellipsis, built on use: miette borrows what is read for as long as it
    /// holds the source, so they are kept here.
    windows: Vec<OnceLock<Box<[u8]>>>,
    next_window: std::sync::atomic::AtomicUsize,
}

impl Clipped {
    fn new(text: Arc<String>) -> Self {
        Clipped {
            text,
            newlines: OnceLock::new(),
            windows: (0..WINDOWS).map(|_| OnceLock::new()).collect(),
            next_window: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// `data` kept for as long as the source, or `None` when every window is used.
    fn keep(&self, data: Vec<u8>) -> Option<&[u8]> {
        let k = self.next_window.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let slot = self.windows.get(k)?;
        Some(slot.get_or_init(|| data.into_boxed_slice()))
    }
}

/// Whether `bytes[lo..hi]` runs more than [`MARK`] bytes along one line.
fn has_long_stretch(bytes: &[u8], lo: usize, hi: usize) -> bool {
    let mut run = 0;
    for &b in &bytes[lo..hi] {
        run = if b == b'\n' { 0 } else { run + 1 };
        if run > MARK {
            return true;
        }
    }
    false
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
        // miette merges the windows of labels on neighbouring lines into one, if this read
        // succeeds; two labels far apart on one long line would make it show everything between.
        if before > 0 && has_long_stretch(bytes, lo, hi) {
            return Err(MietteError::OutOfBounds);
        }
        let nl = self
            .newlines
            .get_or_init(|| bytes.iter().enumerate().filter(|&(_, &b)| b == b'\n').map(|(i, _)| i).collect());
        // The first line starts after a byte-order mark, unless a label points into the mark.
        let bom = if text.starts_with('\u{feff}') && lo >= 3 { 3 } else { 0 };
        let breaks_before = |at: usize| nl.partition_point(|&p| p < at);
        let line_start = |at: usize| match breaks_before(at) {
            0 => bom.min(at),
            k => nl[k - 1] + 1,
        };
        // The `before` lines above the span's and two more than the `after` lines below its end
        // (so that miette stops where it would in the whole text), then clipped.
        let mut start = line_start(lo);
        for _ in 0..before {
            if breaks_before(start) == 0 {
                break;
            }
            start = line_start(start - 1);
        }
        let below = breaks_before(hi);
        let mut end = nl.get(below + after + 1).map_or(bytes.len(), |p| p + 1);
        // Cut only what is worth an ellipsis.
        if lo.saturating_sub(start) > CLIP + 8 {
            start = lo - CLIP;
            while !text.is_char_boundary(start) {
                start -= 1;
            }
        }
        if end.saturating_sub(hi) > CLIP + 8 {
            end = hi + CLIP;
            while !text.is_char_boundary(end) {
                end += 1;
            }
        }
        let local = SourceSpan::new((lo - start).into(), span.len());
        let inner = bytes[start..end].read_span(&local, before, after)?;
        let data_start = start + inner.span().offset();
        let data_end = data_start + inner.span().len();
        let data = &bytes[data_start..data_end];
        let line = breaks_before(data_start);
        let column = data_start - line_start(data_start);
        let line_count = inner.line_count() + breaks_before(start);
        // A window of context that starts or ends inside a line says so.
        let cut_before = before > 0 && column > 0;
        let cut_after = before > 0
            && data_end > 0
            && data_end < bytes.len()
            && !matches!(bytes[data_end - 1], b'\n')
            && !matches!(bytes[data_end], b'\n' | b'\r');
        if cut_before || cut_after {
            let mut marked = Vec::with_capacity(data.len() + 2 * ELLIPSIS.len());
            if cut_before {
                marked.extend_from_slice(ELLIPSIS.as_bytes());
            }
            marked.extend_from_slice(data);
            if cut_after {
                marked.extend_from_slice(ELLIPSIS.as_bytes());
            }
            // The ellipsis in front takes the place of the bytes before the window, so that
            // every offset after it is the text's own.
            let offset = data_start - if cut_before { ELLIPSIS.len() } else { 0 };
            let len = marked.len();
            if let Some(kept) = self.keep(marked) {
                return Ok(Box::new(MietteSpanContents::new(
                    kept,
                    (offset, len).into(),
                    line,
                    column.saturating_sub(data_start - offset),
                    line_count,
                )));
            }
        }
        Ok(Box::new(MietteSpanContents::new(data, (data_start, data.len()).into(), line, column, line_count)))
    }
}

/// The longest message, label text or help shown (a 1 MB name in `unknown name `...`` is cut).
const MAX_TEXT: usize = 1000;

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

/// A label's `(offset, length)` for miette: cut where it has run [`MARK`] bytes along one line
/// (or [`MAX_LABEL`] bytes in all), then widened to the end of the character it ends in.
fn clip_span(text: &str, span: Span) -> (usize, usize) {
    let bytes = text.as_bytes();
    let lo = span.start.min(bytes.len());
    let hi = span.end.min(bytes.len()).max(lo).min(lo.saturating_add(MAX_LABEL));
    let mut end = hi;
    let mut run = 0;
    for (i, &b) in bytes[lo..hi].iter().enumerate() {
        run = if b == b'\n' { 0 } else { run + 1 };
        if run > MARK {
            end = lo + i;
            break;
        }
    }
    while end < bytes.len() && !text.is_char_boundary(end) {
        end += 1;
    }
    (lo, end - lo)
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

/// What a [`Collector`] needs of the reports it gathers.
pub trait Collectable {
    /// What makes two reports the same one (shown once).
    type Key: Eq + Hash;
    /// This report's key.
    fn key(&self) -> Self::Key;
    /// Where it points, if anywhere.
    fn place(&self) -> Option<Span>;
}

impl Collectable for Diag {
    /// Code, message and primary place: an error inside a circuit used by several instances is
    /// one error, even though each instance adds its own "instantiated here" label.
    type Key = (&'static str, String, Option<Span>);
    fn key(&self) -> Self::Key {
        (self.code, self.message.clone(), self.primary())
    }
    fn place(&self) -> Option<Span> {
        self.primary()
    }
}

/// Gathers the reports of one piece of work (a file's syntax errors, its semantic errors, a
/// robot model's errors): each distinct report once, in the order found, at most `cap` of them,
/// and a count of the rest, which the last report ("N more errors are not shown") gives.
///
/// Past the first few dozen, errors are mostly consequences of the first ones, and each one
/// shows source lines, so thousands would bury the first and take long to render.
#[derive(Debug)]
pub struct Collector<T: Collectable> {
    kept: Vec<T>,
    seen: HashSet<T::Key>,
    cap: usize,
    pushed: usize,
    more: usize,
    next: Option<Span>,
}

/// The collector of [`Diag`]s.
pub type Diags = Collector<Diag>;

impl<T: Collectable> Collector<T> {
    /// An empty collector keeping at most `cap` distinct reports.
    pub fn new(cap: usize) -> Self {
        Collector { kept: Vec::new(), seen: HashSet::new(), cap, pushed: 0, more: 0, next: None }
    }

    /// Adds a report; true when it is kept (new, and under the cap).
    pub fn push(&mut self, report: T) -> bool {
        self.pushed += 1;
        if !self.seen.insert(report.key()) {
            return false;
        }
        if self.kept.len() < self.cap {
            self.kept.push(report);
            return true;
        }
        if self.more == 0 {
            self.next = report.place();
        }
        self.more += 1;
        false
    }

    /// Whether a new report would be dropped, so that costly help (suggestions, listings) need
    /// not be worked out for it.
    pub fn is_full(&self) -> bool {
        self.kept.len() >= self.cap
    }

    /// How many reports were pushed, repeats and dropped ones included: a change tells that
    /// something was reported.
    pub fn pushed(&self) -> usize {
        self.pushed
    }

    /// The reports kept so far.
    pub fn kept(&self) -> &[T] {
        &self.kept
    }

    /// True when nothing was reported.
    pub fn is_empty(&self) -> bool {
        self.pushed == 0
    }

    /// The kept reports, then `note(more, next)` when `more` distinct ones were dropped (`next`
    /// being where the first of them points).
    pub fn finish_with(mut self, note: impl FnOnce(usize, Option<Span>) -> T) -> Vec<T> {
        if self.more > 0 {
            self.kept.push(note(self.more, self.next));
        }
        self.kept
    }
}

impl<T: Collectable> Extend<T> for Collector<T> {
    fn extend<I: IntoIterator<Item = T>>(&mut self, iter: I) {
        for r in iter {
            self.push(r);
        }
    }
}

impl Collector<Diag> {
    /// Whether any kept diagnostic is an error (a dropped one always comes after a kept one).
    pub fn has_errors(&self) -> bool {
        has_errors(&self.kept)
    }

    /// The kept diagnostics, then [`too_many`] when some were dropped.
    pub fn finish(self) -> Vec<Diag> {
        self.finish_with(too_many)
    }
}

/// The last diagnostic of a capped list: how many more there are, and where the next one is.
pub fn too_many(more: usize, next: Option<Span>) -> Diag {
    let d = Diag::error(
        "rnnc::too_many_errors",
        format!("{more} more error{} not shown", if more == 1 { " is" } else { "s are" }),
    )
    .help("fix the errors above first; the later ones are often of the same kind");
    match next {
        Some(span) => d.label(span, "the next one is here"),
        None => d,
    }
}
