//! The session's circuits as source text: statements keyed by the name they declare or define.
//!
//! Every statement keeps the exact text it was typed (or loaded) with and where that text lives
//! in the [`SourceMap`]: a typed line is a source of its own (`<repl:3>`), a loaded file is the
//! file. To compile, the store writes all its circuits into one synthetic `circuit NAME { ... }`
//! text and remembers which byte of it came from where ([`Synth`]), so that every span the
//! checker reports can be moved back onto what the user actually typed.

use crate::diag::Diag;
use crate::sema::CheckError;
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::{
    self,
    ast::{self, Item},
    lexer::{Lexer, Tok},
};
use std::collections::HashMap;

/// Where a piece of text came from: a source of the map and the offset of its first byte there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Origin {
    /// The source (a typed line or a loaded file).
    pub file: FileId,
    /// The byte offset of the piece in it.
    pub offset: usize,
}

/// A piece of source text and its origin (`None` for text the session made up, such as the
/// name of the empty circuit it starts with).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// The text.
    pub text: String,
    /// Where it came from.
    pub origin: Option<Origin>,
}

/// What a statement declares or defines; a new statement with the same key replaces the old.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// `var`, `output`, `input`, `param` or `inst NAME` (one namespace, as in the language).
    Decl(String),
    /// The equation `PATH := ...`.
    Eq(String),
}

impl Key {
    /// The name declared or defined.
    pub fn name(&self) -> &str {
        match self {
            Key::Decl(n) | Key::Eq(n) => n,
        }
    }
}

/// One statement of a circuit.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    /// What it declares or defines.
    pub key: Key,
    /// Its text, `;` included.
    pub piece: Piece,
}

/// One circuit of the session.
#[derive(Clone, Debug, PartialEq)]
pub struct CircuitDef {
    /// Attribute names (`two_way`).
    pub attrs: Vec<Piece>,
    /// The circuit's name.
    pub name: Piece,
    /// Statements in order (the order of params and of the CSV columns).
    pub stmts: Vec<Stmt>,
}

impl CircuitDef {
    /// An empty circuit with a made-up name.
    pub fn empty(name: &str) -> Self {
        CircuitDef { attrs: Vec::new(), name: Piece { text: name.to_string(), origin: None }, stmts: Vec::new() }
    }

    /// The circuit's name.
    pub fn name(&self) -> &str {
        &self.name.text
    }

    /// Puts `stmt` in place of the statement with its key (dropping any later duplicates of the
    /// key, which only a loaded file can have), or at the end. True when it replaced one.
    pub fn upsert(&mut self, stmt: Stmt) -> bool {
        match self.stmts.iter().position(|s| s.key == stmt.key) {
            Some(i) => {
                let key = stmt.key.clone();
                self.stmts[i] = stmt;
                let mut k = 0;
                self.stmts.retain(|s| {
                    k += 1;
                    k <= i + 1 || s.key != key
                });
                true
            }
            None => {
                self.stmts.push(stmt);
                false
            }
        }
    }

    /// Removes the declaration and the equation of `name`, for an array the equations of its
    /// elements, and, for an instance, the equations that drive its inputs. Returns the keys
    /// removed.
    pub fn remove(&mut self, name: &str) -> Vec<Key> {
        let (member, element) = (format!("{name}."), format!("{name}["));
        let mut removed = Vec::new();
        self.stmts.retain(|s| {
            let hit = match &s.key {
                Key::Decl(n) => n == name,
                Key::Eq(n) => n == name || n.starts_with(&member) || n.starts_with(&element),
            };
            if hit {
                removed.push(s.key.clone());
            }
            !hit
        });
        removed
    }

    /// The circuit as source text (for `:show` and `:save`).
    pub fn source(&self) -> String {
        let mut s = String::new();
        for a in &self.attrs {
            s.push('@');
            s.push_str(&a.text);
            s.push('\n');
        }
        s.push_str("circuit ");
        s.push_str(&self.name.text);
        s.push_str(" {\n");
        for st in &self.stmts {
            s.push_str("    ");
            s.push_str(&st.piece.text);
            s.push('\n');
        }
        s.push_str("}\n");
        s
    }
}

/// The synthetic text of all the session's circuits and where each piece of it came from.
#[derive(Clone, Debug, Default)]
pub struct Synth {
    /// The text handed to the checker.
    pub text: String,
    /// `(start, end, origin)` of every piece with an origin, by increasing `start`.
    segments: Vec<(usize, usize, Origin)>,
}

impl Synth {
    /// Writes the circuits one after the other.
    pub fn new(circuits: &[CircuitDef]) -> Synth {
        let mut s = Synth::default();
        for c in circuits {
            for a in &c.attrs {
                s.text.push('@');
                s.push(a);
                s.text.push('\n');
            }
            s.text.push_str("circuit ");
            s.push(&c.name);
            s.text.push_str(" {\n");
            for st in &c.stmts {
                s.push(&st.piece);
                s.text.push('\n');
            }
            s.text.push_str("}\n\n");
        }
        s
    }

    fn push(&mut self, p: &Piece) {
        let start = self.text.len();
        self.text.push_str(&p.text);
        if let Some(o) = p.origin {
            self.segments.push((start, self.text.len(), o));
        }
    }

    /// Moves a span of the synthetic text onto its origin; `None` for made-up text.
    pub fn map(&self, span: Span, map: &SourceMap) -> Option<Span> {
        let i = self.segments.partition_point(|s| s.0 <= span.start).checked_sub(1)?;
        let (start, end, o) = self.segments[i];
        if span.start > end {
            return None;
        }
        let len = map.get(o.file).text.len();
        let lo = (o.offset + span.start - start).min(len);
        let hi = (o.offset + span.end.min(end).max(span.start) - start).min(len);
        Some(Span::new(o.file, lo, hi))
    }
}

/// What an input of code (not a `:command`) asks for.
#[derive(Debug)]
pub enum Change {
    /// One or more `circuit NAME { ... }` blocks: each replaces the session's circuit of its name.
    Circuits(Vec<CircuitDef>),
    /// Statements for the current circuit.
    Stmts(Vec<Stmt>),
}

/// What the lexer sees in a text: the nesting left open and the last token.
struct Shape {
    braces: i64,
    parens: i64,
    first: Option<Tok>,
    last: Option<(Tok, usize)>,
}

fn shape(text: &str) -> Shape {
    let mut s = Shape { braces: 0, parens: 0, first: None, last: None };
    for t in Lexer::new(text).flatten() {
        let (_, tok, end) = t;
        match tok {
            Tok::LBrace => s.braces += 1,
            Tok::RBrace => s.braces -= 1,
            Tok::LParen => s.parens += 1,
            Tok::RParen => s.parens -= 1,
            _ => {}
        }
        if s.first.is_none() {
            s.first = Some(tok.clone());
        }
        s.last = Some((tok, end));
    }
    s
}

/// Whether a line is a `:command` (a `:` and then a letter, `?` or nothing: `:=` is code).
pub fn is_command(text: &str) -> bool {
    let t = text.trim_start();
    let mut c = t.chars();
    c.next() == Some(':') && c.next().is_none_or(|ch| ch.is_ascii_alphabetic() || ch == '?' || ch.is_whitespace())
}

/// Whether `text` is a whole input, or more lines must follow: a `{` is still open, or the
/// input does not end in `;` and a `(` is still open or the last token is an operator, `=`,
/// `:=`, `,`, `@` or a keyword.
pub fn is_complete(text: &str) -> bool {
    if is_command(text) {
        return true;
    }
    let s = shape(text);
    if s.braces > 0 {
        return false;
    }
    if matches!(s.last, None | Some((Tok::Semi, _))) {
        return true;
    }
    s.parens <= 0
        && !matches!(
            s.last,
            Some((
                Tok::Plus
                    | Tok::Minus
                    | Tok::Star
                    | Tok::Slash
                    | Tok::Assign
                    | Tok::Define
                    | Tok::Comma
                    | Tok::Dot
                    | Tok::At
                    | Tok::Circuit
                    | Tok::Var
                    | Tok::Param
                    | Tok::Input
                    | Tok::Output
                    | Tok::Inst,
                _
            ))
        )
}

/// Whether the text holds nothing but whitespace and comments.
pub fn is_blank(text: &str) -> bool {
    Lexer::new(text).next().is_none()
}

/// The circuit name the statements typed at the prompt are parsed inside (never seen).
const WRAPPER: &str = "circuit __repl__ {\n";

/// Parses typed (or loaded) code in source `file`: circuit blocks when it starts with `circuit`
/// or `@`, else statements, where a missing final `;` is supplied.
pub fn parse_input(map: &SourceMap, file: FileId) -> Result<Change, Vec<Diag>> {
    let text = map.get(file).text.clone();
    let s = shape(&text);
    if matches!(s.first, Some(Tok::Circuit | Tok::At)) {
        return parse_blocks(file, &text).map(Change::Circuits);
    }
    // Statements: parse them inside a wrapper circuit, then move the spans back.
    let mut body = text.to_string();
    if let Some((tok, end)) = s.last
        && tok != Tok::Semi
    {
        body.insert(end, ';');
    }
    let wrapped = format!("{WRAPPER}{body}\n}}\n");
    let shift = WRAPPER.len();
    let (parsed, errors) = syntax::parse(file, &wrapped);
    let back = |sp: Span| {
        let lo = sp.start.saturating_sub(shift).min(text.len());
        let hi = sp.end.saturating_sub(shift).min(text.len()).max(lo);
        Span::new(file, lo, hi)
    };
    if !errors.is_empty() {
        return Err(errors
            .iter()
            .map(|e| {
                let mut d = e.to_diag();
                for l in &mut d.labels {
                    l.span = back(l.span);
                }
                // The wrapper's `}` is not what the user typed: speak of the end of the input.
                if d.code == "rnnc::syntax::eof" || d.message == "unexpected `}`" {
                    d.help = Some(match d.help.take() {
                        Some(h) => format!("{h} (at the prompt, a statement ends with `;`)"),
                        None => "at the prompt, a statement ends with `;`".into(),
                    });
                }
                d
            })
            .collect());
    }
    if parsed.circuits.len() != 1 {
        let at = Span::new(file, 0, text.len());
        return Err(vec![
            Diag::error("rnnc::syntax::unexpected", "unbalanced `}` in a statement")
                .label(at, "here")
                .help("type statements one by one, or a whole `circuit NAME { ... }` block"),
        ]);
    }
    let stmts = parsed.circuits[0]
        .items
        .iter()
        .map(|item| {
            let sp = item.span();
            Stmt {
                key: key_of(&parsed, &wrapped, item),
                piece: Piece {
                    text: wrapped[sp.start..sp.end].to_string(),
                    origin: Some(Origin { file, offset: sp.start.saturating_sub(shift) }),
                },
            }
        })
        .collect();
    Ok(Change::Stmts(stmts))
}

/// Parses a file's worth of circuit blocks.
pub fn parse_blocks(file: FileId, text: &str) -> Result<Vec<CircuitDef>, Vec<Diag>> {
    let (parsed, errors) = syntax::parse(file, text);
    if !errors.is_empty() {
        return Err(errors.iter().map(|e| e.to_diag()).collect());
    }
    let mut first: HashMap<&str, Span> = HashMap::new();
    let mut diags = Vec::new();
    for c in &parsed.circuits {
        if let Some(prev) = first.insert(&c.name.name, c.name.span) {
            diags.push(
                CheckError::DuplicateCircuit { name: c.name.name.clone(), first: prev, second: c.name.span }.to_diag(),
            );
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let piece =
        |sp: Span| Piece { text: text[sp.start..sp.end].to_string(), origin: Some(Origin { file, offset: sp.start }) };
    Ok(parsed
        .circuits
        .iter()
        .map(|c: &ast::Circuit| CircuitDef {
            attrs: c.attrs.iter().map(|a| piece(a.span)).collect(),
            name: piece(c.name.span),
            stmts: c.items.iter().map(|i| Stmt { key: key_of(&parsed, text, i), piece: piece(i.span()) }).collect(),
        })
        .collect())
}

/// What a statement defines. An indexed equation is keyed by its target and its indices, each
/// index variable written `_` (`y[i] := ...` and `y[j] := ...` define the same elements, so the
/// second replaces the first; `y[0] := ...` is another statement), and a constant index by its
/// text without spaces.
fn key_of(ast: &ast::Ast, text: &str, item: &Item) -> Key {
    match item {
        Item::Neuron { name, .. } | Item::Input { name, .. } | Item::Param { name, .. } | Item::Inst { name, .. } => {
            Key::Decl(name.name.clone())
        }
        Item::Equation { target, index, .. } => {
            let mut key = target.dotted();
            for &i in index {
                let part: String = match ast.expr(i).kind {
                    ast::ExprKind::Name => "_".into(),
                    _ => ast.text_of(text, i).chars().filter(|c| !c.is_whitespace()).collect(),
                };
                key.push('[');
                key.push_str(&part);
                key.push(']');
            }
            Key::Eq(key)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn typed(map: &mut SourceMap, text: &str) -> FileId {
        map.add("<repl:1>", text)
    }

    #[test]
    fn completeness() {
        assert!(is_complete("var y1(0.1) = 0;"));
        assert!(is_complete("var y1(0.1) = 0"));
        assert!(!is_complete("circuit sin {"));
        assert!(!is_complete("circuit sin {\n var y(1) = 0;"));
        assert!(is_complete("circuit sin {\n var y(1) = 0;\n}"));
        assert!(!is_complete("y := 1.0 * y +"));
        assert!(!is_complete("y := min(y, // comment\n"));
        assert!(is_complete(":run 1"));
        assert!(is_complete(":plot y1 y2 ("));
        assert!(!is_complete("y1\n:="));
        assert!(is_complete("x := 1; } "));
        // A statement that ends in `;` is whole, even with a `(` left open (a syntax error).
        assert!(is_complete("var y(0.1 = 0;"));
        assert!(!is_complete("var y(0.1 = 0"));
    }

    #[test]
    fn commands_are_not_equations() {
        assert!(is_command(":run 1"));
        assert!(is_command("  :q"));
        assert!(is_command(":"));
        assert!(!is_command(":= 1"));
        assert!(!is_command("y := 1"));
    }

    #[test]
    fn statements_get_keys_and_a_missing_semicolon() {
        let mut map = SourceMap::new();
        let f = typed(&mut map, "var y1(0.1) = 0.0; y1 := y2 // no semicolon");
        let Ok(Change::Stmts(s)) = parse_input(&map, f) else { panic!("not statements") };
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].key, Key::Decl("y1".into()));
        assert_eq!(s[0].piece.text, "var y1(0.1) = 0.0;");
        assert_eq!(s[0].piece.origin, Some(Origin { file: f, offset: 0 }));
        assert_eq!(s[1].key, Key::Eq("y1".into()));
        assert_eq!(s[1].piece.text, "y1 := y2;");
        assert_eq!(s[1].piece.origin, Some(Origin { file: f, offset: 19 }));
    }

    #[test]
    fn syntax_errors_point_into_the_typed_text() {
        let mut map = SourceMap::new();
        let f = typed(&mut map, "var y1(0.1 = 0.0;");
        let Err(d) = parse_input(&map, f) else { panic!("accepted") };
        let sp = d[0].primary().expect("a label");
        assert_eq!(sp.file, f);
        assert_eq!(map.snippet(sp), "=");
    }

    #[test]
    fn blocks_and_upsert() {
        let mut map = SourceMap::new();
        let f = typed(&mut map, "circuit a {\n var x(1) = 0;\n x := 1;\n}\n@two_way circuit b { }");
        let Ok(Change::Circuits(mut c)) = parse_input(&map, f) else { panic!("not circuits") };
        assert_eq!(c.len(), 2);
        assert_eq!(c[1].attrs[0].text, "two_way");
        let g = typed(&mut map, "var x(2) = 1;");
        let Ok(Change::Stmts(s)) = parse_input(&map, g) else { panic!("not statements") };
        assert!(c[0].upsert(s[0].clone()));
        assert_eq!(c[0].stmts[0].piece.text, "var x(2) = 1;");
        assert_eq!(c[0].remove("x"), vec![Key::Decl("x".into()), Key::Eq("x".into())]);
    }

    #[test]
    fn synth_maps_spans_back() {
        let mut map = SourceMap::new();
        let f = typed(&mut map, "   var y(1) = 0;");
        let Ok(Change::Stmts(s)) = parse_input(&map, f) else { panic!("not statements") };
        let mut c = CircuitDef::empty("main");
        c.upsert(s[0].clone());
        let syn = Synth::new(&[c]);
        let at = syn.text.find("y(").expect("in the text");
        let back = syn.map(Span::new(99, at, at + 1), &map).expect("mapped");
        assert_eq!((back.file, back.start, back.end), (f, 7, 8));
        let name = syn.text.find("main").expect("the name");
        assert_eq!(syn.map(Span::new(99, name, name + 4), &map), None);
    }

    #[test]
    fn indexed_equations_are_keyed_by_their_elements() {
        let mut map = SourceMap::new();
        let mut c = CircuitDef::empty("main");
        for text in ["var y[3](1);", "y[0] := 1;", "y[i] := 2;", "y[ 0 ] := 3;", "y[j] := 4;"] {
            let f = typed(&mut map, text);
            let Ok(Change::Stmts(s)) = parse_input(&map, f) else { panic!("not statements: {text}") };
            c.upsert(s[0].clone());
        }
        // `y[0]` and the index-variable equation are two statements; each was replaced by the
        // later one with the same elements.
        let texts: Vec<&str> = c.stmts.iter().map(|s| s.piece.text.as_str()).collect();
        assert_eq!(texts, ["var y[3](1);", "y[ 0 ] := 3;", "y[j] := 4;"]);
        assert_eq!(c.stmts[2].key, Key::Eq("y[_]".into()));
        assert_eq!(c.remove("y[0]"), vec![Key::Eq("y[0]".into())]);
        assert_eq!(c.remove("y"), vec![Key::Decl("y".into()), Key::Eq("y[_]".into())]);
    }

    #[test]
    fn duplicate_circuits_are_refused() {
        let mut map = SourceMap::new();
        let f = typed(&mut map, "circuit a {} circuit a {}");
        let Err(d) = parse_input(&map, f) else { panic!("accepted") };
        assert_eq!(d[0].code, "rnnc::duplicate_circuit");
    }
}
