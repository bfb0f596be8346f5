//! Source files and byte spans shared by every phase.
//!
//! A [`Span`] names a byte range in one [`SourceFile`] of a [`SourceMap`]. Spans are plain data
//! (no borrow of the text) so that the AST, the checked circuit and the IR can all carry them.

use std::sync::Arc;

/// Index of a file in a [`SourceMap`].
pub type FileId = usize;

/// A byte range `start..end` inside file `file`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Span {
    /// The file the range lies in.
    pub file: FileId,
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// A span from `start` to `end` in `file`.
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span { file, start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span { file: self.file, start: self.start.min(other.start), end: self.end.max(other.end) }
    }

    /// Length in bytes.
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// True for an empty range.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One loaded source text and the name it is shown under in diagnostics.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// Display name (a path, `<stdlib>/sine.rnn`, `<repl>`...).
    pub name: String,
    /// The text; shared so that diagnostics can hold it cheaply.
    pub text: Arc<String>,
}

/// Every source text the compiler has seen in one session.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    /// An empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file and returns its id.
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        self.files.push(SourceFile { name: name.into(), text: Arc::new(text.into()) });
        self.files.len() - 1
    }

    /// The file with this id.
    ///
    /// Ids come only from [`SourceMap::add`], so a missing id is a bug in the caller.
    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id]
    }

    /// Finds an already loaded file by display name.
    pub fn find(&self, name: &str) -> Option<FileId> {
        self.files.iter().position(|f| f.name == name)
    }

    /// The text of a span.
    pub fn snippet(&self, span: Span) -> &str {
        self.files.get(span.file).and_then(|f| f.text.get(span.start..span.end)).unwrap_or("")
    }

    /// 1-based line and column (in characters) of a byte offset. A byte-order mark at the start
    /// of the file is not a column: editors do not show it.
    pub fn line_col(&self, file: FileId, offset: usize) -> (usize, usize) {
        let text = &self.files[file].text;
        let offset = offset.min(text.len());
        let before = text.get(..offset).unwrap_or("");
        let line = before.matches('\n').count() + 1;
        let last = before.rsplit('\n').next().unwrap_or("");
        let last = if line == 1 { last.strip_prefix('\u{feff}').unwrap_or(last) } else { last };
        (line, last.chars().count() + 1)
    }
}
