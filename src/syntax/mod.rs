//! Source text to AST: the logos lexer, the lalrpop grammar (grammar/rnn.lalrpop) and the glue
//! that turns their errors into diagnostics.

pub mod ast;
pub mod lexer;

use crate::diag::{Collectable, Collector, Diag};
use crate::source::{FileId, Span};
use ast::Ast;
use lalrpop_util::{ParseError, lalrpop_mod};
use lexer::{LexError, Lexer, SpannedLexError, Tok};

lalrpop_mod!(
    #[allow(clippy::all, clippy::pedantic, unused_qualifications, missing_docs)]
    grammar,
    "/rnn.rs"
);

/// The deepest expression nesting accepted; deeper input is rejected with a diagnostic so that
/// no later phase can overflow the stack walking it.
pub const MAX_DEPTH: u32 = 1000;

/// The most syntax errors reported for one file; past the first few, error recovery is mostly
/// guessing, and each diagnostic shows its source line (which may be very long).
pub const MAX_ERRORS: usize = 20;

/// What can be wrong with the text of a program.
#[derive(Clone, Debug, PartialEq, Eq, Hash, thiserror::Error)]
pub enum SyntaxError {
    /// A character that starts no token.
    #[error("unexpected character {ch:?}")]
    UnexpectedChar {
        /// The character.
        ch: char,
        /// Where.
        span: Span,
    },
    /// A literal beyond the range of `f64`.
    #[error("number `{text}` is out of range")]
    NumberOutOfRange {
        /// The literal.
        text: String,
        /// Where.
        span: Span,
    },
    /// A token where the grammar does not allow it.
    #[error("unexpected {found}")]
    UnexpectedToken {
        /// The token found.
        found: String,
        /// What could have stood there.
        expected: Vec<String>,
        /// Where.
        span: Span,
    },
    /// The text ends inside a construct.
    #[error("unexpected end of file")]
    UnexpectedEof {
        /// What could have come next.
        expected: Vec<String>,
        /// The end of the text.
        span: Span,
    },
    /// An expression nested deeper than [`MAX_DEPTH`].
    #[error("expression nested too deeply (more than {MAX_DEPTH} levels)")]
    TooDeep {
        /// The outermost expression.
        span: Span,
    },
    /// More than [`MAX_ERRORS`] errors: the rest are not shown.
    #[error("{more} more syntax error{} not shown", if *more == 1 { " is" } else { "s are" })]
    TooManyErrors {
        /// How many are left out.
        more: usize,
        /// The first one left out.
        span: Span,
    },
    /// The file is not UTF-8 text.
    #[error("file is not valid UTF-8 text")]
    NotUtf8 {
        /// The first bad byte.
        span: Span,
    },
    /// The file is 4 GiB or more: offsets in the syntax tree are 32-bit.
    #[error("file is too large ({bytes} bytes; the limit is 4 GiB)")]
    FileTooLarge {
        /// Its size.
        bytes: usize,
        /// Its start.
        span: Span,
    },
}

fn expected_list(expected: &[String]) -> String {
    let shown: Vec<String> = expected.iter().take(8).map(|e| pretty_terminal(e)).collect();
    let more = if expected.len() > 8 { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}

/// lalrpop names terminals by their quoted grammar text (`"\";\""`) or by name (`num`).
fn pretty_terminal(t: &str) -> String {
    match t {
        "num" => "a number".into(),
        "ident" => "a name".into(),
        _ => format!("`{}`", t.trim_matches('"')),
    }
}

impl SyntaxError {
    /// Where the error is.
    pub fn span(&self) -> Span {
        match self {
            SyntaxError::UnexpectedChar { span, .. }
            | SyntaxError::NumberOutOfRange { span, .. }
            | SyntaxError::UnexpectedToken { span, .. }
            | SyntaxError::UnexpectedEof { span, .. }
            | SyntaxError::TooDeep { span }
            | SyntaxError::TooManyErrors { span, .. }
            | SyntaxError::NotUtf8 { span }
            | SyntaxError::FileTooLarge { span, .. } => *span,
        }
    }

    /// The diagnostic for this error.
    pub fn to_diag(&self) -> Diag {
        let msg = self.to_string();
        match self {
            SyntaxError::UnexpectedChar { ch, span } => {
                Diag::error("rnnc::syntax::char", msg).label(*span, "not part of the language").help(if *ch == '#' {
                    "comments start with `//`".to_string()
                } else {
                    "names are letters, digits and `_`; operators are `+ - * /`; statements end with `;`".to_string()
                })
            }
            SyntaxError::NumberOutOfRange { span, .. } => Diag::error("rnnc::syntax::number", msg)
                .label(*span, "does not fit in a 64-bit float")
                .help("write a number between about -1.8e308 and 1.8e308"),
            SyntaxError::UnexpectedToken { expected, span, found } => {
                let d = Diag::error("rnnc::syntax::unexpected", msg).label(*span, "unexpected here");
                let help = if found == "`:=`" || found == "`=`" {
                    format!(
                        "expected {}; declarations use `=` (`var y(0.1) = 0.0;`), equations `:=` (`y := 1.0 * y;`)",
                        expected_list(expected)
                    )
                } else if expected.iter().any(|t| t == "\"circuit\"") {
                    // Outside every circuit.
                    if found == "`}`" {
                        format!("expected {}; is there one `}}` too many?", expected_list(expected))
                    } else {
                        format!(
                            "expected {}; declarations and equations go inside a `circuit NAME {{ ... }}` block",
                            expected_list(expected)
                        )
                    }
                } else if found == "`]`" && expected.iter().any(|t| t == "num") {
                    // `[]`: brackets with nothing between them.
                    format!(
                        "expected {}; an array's size or an element's index goes between the brackets \
                         (`var h[3](1);`, `h[0] := 1;`), and a single neuron has no brackets",
                        expected_list(expected)
                    )
                } else if expected.is_empty() {
                    "check the statement against docs/language.md".to_string()
                } else {
                    format!("expected {}", expected_list(expected))
                };
                d.help(help)
            }
            SyntaxError::UnexpectedEof { expected, span } => {
                Diag::error("rnnc::syntax::eof", msg).label(*span, "the file ends here").help(if expected.is_empty() {
                    "the last statement is incomplete".to_string()
                } else {
                    format!("expected {}; is a `}}` or `;` missing?", expected_list(expected))
                })
            }
            SyntaxError::TooDeep { span } => Diag::error("rnnc::syntax::too_deep", msg)
                .label(*span, "this expression")
                .help("split it into several neurons or equations"),
            SyntaxError::TooManyErrors { span, .. } => Diag::error("rnnc::syntax::too_many", msg)
                .label(*span, "the next one is here")
                .help("fix the errors above first; the later ones are often caused by them"),
            SyntaxError::NotUtf8 { span } => Diag::error("rnnc::syntax::utf8", msg)
                .label(*span, "this byte is not UTF-8")
                .help("save the file as UTF-8 text"),
            SyntaxError::FileTooLarge { span, .. } => Diag::error("rnnc::syntax::too_large", msg)
                .label(*span, "this file")
                .help("rnnc reads circuit files of less than 4 GiB"),
        }
    }
}

impl Collectable for SyntaxError {
    type Key = SyntaxError;
    fn key(&self) -> SyntaxError {
        self.clone()
    }
    fn place(&self) -> Option<Span> {
        Some(self.span())
    }
}

fn lex_error(e: SpannedLexError, file: FileId, text: &str) -> SyntaxError {
    let span = Span::new(file, e.start, e.end);
    match e.error {
        LexError::UnexpectedChar => {
            SyntaxError::UnexpectedChar { ch: text.get(e.start..).and_then(|s| s.chars().next()).unwrap_or('?'), span }
        }
        LexError::NumberOutOfRange => {
            SyntaxError::NumberOutOfRange { text: text.get(e.start..e.end).unwrap_or("").to_string(), span }
        }
    }
}

/// How a diagnostic names the token `t` at `l..r` of `text`: a name by its text.
fn found(t: &Tok, text: &str, l: usize, r: usize) -> String {
    match t {
        Tok::Ident => format!("name `{}`", text.get(l..r).unwrap_or_default()),
        t => t.to_string(),
    }
}

fn parse_error(e: ParseError<usize, Tok, SpannedLexError>, file: FileId, text: &str) -> SyntaxError {
    match e {
        ParseError::InvalidToken { location } => lex_error(
            SpannedLexError { error: LexError::UnexpectedChar, start: location, end: location + 1 },
            file,
            text,
        ),
        ParseError::UnrecognizedEof { location, expected } => {
            SyntaxError::UnexpectedEof { expected, span: Span::new(file, location, location) }
        }
        ParseError::UnrecognizedToken { token: (l, t, r), expected } => {
            SyntaxError::UnexpectedToken { found: found(&t, text, l, r), expected, span: Span::new(file, l, r) }
        }
        ParseError::ExtraToken { token: (l, t, r) } => SyntaxError::UnexpectedToken {
            found: found(&t, text, l, r),
            expected: Vec::new(),
            span: Span::new(file, l, r),
        },
        ParseError::User { error } => lex_error(error, file, text),
    }
}

/// Checks that a file's bytes are UTF-8 and returns the text, or the diagnostic.
pub fn decode(file: FileId, bytes: &[u8]) -> Result<&str, SyntaxError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        SyntaxError::NotUtf8 { span: Span::new(file, at, at + 1) }
    })
}

/// Reads a file into `map`: the one loader of every front door (`rnnc` commands and the REPL).
/// A missing or unreadable file, or one that is not UTF-8, is a diagnostic (the latter pointing
/// at the first bad byte).
pub fn read_file(map: &mut crate::source::SourceMap, path: &std::path::Path) -> Result<FileId, crate::diag::Diag> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| {
        crate::diag::Diag::error("rnnc::io", format!("cannot read `{name}`: {e}"))
            .help("check the path and the file's permissions")
    })?;
    match String::from_utf8(bytes) {
        Ok(text) => Ok(map.add(name, text)),
        Err(e) => {
            let bytes = e.into_bytes();
            // Keep a readable copy so the marker can still point at the bad byte.
            let id = map.add(name, String::from_utf8_lossy(&bytes).into_owned());
            Err(match decode(id, &bytes) {
                Err(e) => e.to_diag(),
                Ok(_) => crate::diag::Diag::error("rnnc::io", "the file is not valid UTF-8"),
            })
        }
    }
}

/// Whether the parser stopped where a new `circuit` could start, i.e. outside every circuit.
fn expects_circuit(e: &ParseError<usize, Tok, SpannedLexError>) -> bool {
    match e {
        ParseError::UnrecognizedToken { expected, .. } => expected.iter().any(|t| t == "\"circuit\""),
        _ => false,
    }
}

/// Parses one file. Returns the AST (possibly partial) and every syntax error found.
pub fn parse(file: FileId, text: &str) -> (Ast, Vec<SyntaxError>) {
    let mut ast = Ast::new(file);
    if u32::try_from(text.len()).is_err() {
        return (ast, vec![SyntaxError::FileTooLarge { bytes: text.len(), span: Span::new(file, 0, 0) }]);
    }
    let mut recovered = Vec::new();
    let result = grammar::FileParser::new().parse(file, text, &mut ast, &mut recovered, Lexer::new(text));
    let mut errors = Collector::new(MAX_ERRORS);
    // An error between circuits (a statement outside any `circuit { }`) can only be recovered
    // from by popping back into the previous circuit's body, so everything reported after it
    // would be an artifact ("unexpected `circuit`", "expected `}`"): stop at the first such one.
    let mut at_top_level = false;
    for r in recovered {
        at_top_level = expects_circuit(&r.error);
        errors.push(parse_error(r.error, file, text));
        if at_top_level {
            break;
        }
    }
    match result {
        Ok(circuits) => ast.circuits = circuits,
        Err(e) if !at_top_level => {
            errors.push(parse_error(e, file, text));
        }
        Err(_) => {}
    }
    let mut errors = errors.finish_with(|more, next| SyntaxError::TooManyErrors {
        more,
        span: next.unwrap_or(Span::new(file, text.len(), text.len())),
    });
    if errors.is_empty() {
        // Parents follow their children in the arena, so the last too-deep node is outermost.
        if let Some(i) = ast.depths().iter().rposition(|d| *d > MAX_DEPTH) {
            errors.push(SyntaxError::TooDeep { span: ast.span(i as ast::ExprId) });
        }
    }
    (ast, errors)
}
