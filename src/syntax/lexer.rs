//! The logos lexer and the adapter that feeds its tokens to the lalrpop parser.

use logos::Logos;
use std::fmt;

/// What can go wrong while cutting the text into tokens.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum LexError {
    /// A character that starts no token.
    #[default]
    UnexpectedChar,
    /// A numeric literal that does not fit in an `f64` (`1e999`).
    NumberOutOfRange,
}

/// A token. Names carry their text, numbers their value.
#[derive(Logos, Clone, Debug, PartialEq)]
#[logos(error = LexError)]
#[logos(skip r"[ \t\r\n\f]+")]
#[logos(skip(r"//[^\n]*", allow_greedy = true))]
pub enum Tok {
    /// `circuit`
    #[token("circuit")]
    Circuit,
    /// `var`
    #[token("var")]
    Var,
    /// `param`
    #[token("param")]
    Param,
    /// `input`
    #[token("input")]
    Input,
    /// `output`
    #[token("output")]
    Output,
    /// `inst`
    #[token("inst")]
    Inst,
    /// `{`
    #[token("{")]
    LBrace,
    /// `}`
    #[token("}")]
    RBrace,
    /// `(`
    #[token("(")]
    LParen,
    /// `)`
    #[token(")")]
    RParen,
    /// `[`
    #[token("[")]
    LBracket,
    /// `]`
    #[token("]")]
    RBracket,
    /// `;`
    #[token(";")]
    Semi,
    /// `,`
    #[token(",")]
    Comma,
    /// `:=`
    #[token(":=")]
    Define,
    /// `=`
    #[token("=")]
    Assign,
    /// `+`
    #[token("+")]
    Plus,
    /// `-`
    #[token("-")]
    Minus,
    /// `*`
    #[token("*")]
    Star,
    /// `/`
    #[token("/")]
    Slash,
    /// `.`
    #[token(".")]
    Dot,
    /// `@`
    #[token("@")]
    At,
    /// A numeric literal: `1`, `1.0`, `.5`, `1.`, `1e-3`, `2.5E+4`.
    #[regex(r"[0-9]+(\.[0-9]*)?([eE][+-]?[0-9]+)?", number)]
    #[regex(r"\.[0-9]+([eE][+-]?[0-9]+)?", number)]
    Num(f64),
    /// A name.
    /// A name: its text is the source's, at the token's span (the parser copies it only where
    /// the syntax tree keeps it, so the name in every reference costs no allocation).
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident,
}

fn number(lex: &mut logos::Lexer<Tok>) -> Result<f64, LexError> {
    match lex.slice().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(LexError::NumberOutOfRange),
    }
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Tok::Circuit => "`circuit`",
            Tok::Var => "`var`",
            Tok::Param => "`param`",
            Tok::Input => "`input`",
            Tok::Output => "`output`",
            Tok::Inst => "`inst`",
            Tok::LBrace => "`{`",
            Tok::RBrace => "`}`",
            Tok::LParen => "`(`",
            Tok::RParen => "`)`",
            Tok::LBracket => "`[`",
            Tok::RBracket => "`]`",
            Tok::Semi => "`;`",
            Tok::Comma => "`,`",
            Tok::Define => "`:=`",
            Tok::Assign => "`=`",
            Tok::Plus => "`+`",
            Tok::Minus => "`-`",
            Tok::Star => "`*`",
            Tok::Slash => "`/`",
            Tok::Dot => "`.`",
            Tok::At => "`@`",
            Tok::Num(v) => return write!(f, "number `{v}`"),
            Tok::Ident => "a name",
        };
        f.write_str(s)
    }
}

/// A lexing error with its byte range.
#[derive(Clone, Debug, PartialEq)]
pub struct SpannedLexError {
    /// What went wrong.
    pub error: LexError,
    /// First byte of the offending text.
    pub start: usize,
    /// One past its last byte.
    pub end: usize,
}

/// `(start, token, end)` or an error, as lalrpop wants from an external lexer.
pub type Spanned = Result<(usize, Tok, usize), SpannedLexError>;

/// Iterates over the tokens of a text.
pub struct Lexer<'a> {
    inner: logos::SpannedIter<'a, Tok>,
    text: &'a str,
}

/// The UTF-8 byte-order mark some editors put at the start of a file.
pub const BOM: char = '\u{feff}';

impl<'a> Lexer<'a> {
    /// A lexer over `text`. A byte-order mark at the very start is skipped (offsets still count
    /// its bytes, so spans index `text` itself); anywhere else it is an unexpected character.
    pub fn new(text: &'a str) -> Self {
        let mut inner = Tok::lexer(text);
        if text.starts_with(BOM) {
            inner.bump(BOM.len_utf8());
        }
        Lexer { inner: inner.spanned(), text }
    }
}

impl Iterator for Lexer<'_> {
    type Item = Spanned;

    fn next(&mut self) -> Option<Spanned> {
        let (tok, range) = self.inner.next()?;
        Some(match tok {
            Ok(t) => Ok((range.start, t, range.end)),
            Err(error) => {
                // Point at one whole character, never inside a multi-byte one.
                let mut end = range.end.max(range.start + 1).min(self.text.len());
                if error == LexError::UnexpectedChar {
                    end = self.text[range.start..].chars().next().map_or(end, |c| range.start + c.len_utf8());
                }
                Err(SpannedLexError { error, start: range.start, end })
            }
        })
    }
}
