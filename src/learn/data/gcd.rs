//! Reader for `.gcd` gait-cycle files (Vicon Polygon / Plug-in Gait "GCD" text).
//!
//! The format, as the files in the wild use it: lines (LF or CRLF); `#` lines are comments (the
//! first is usually `#!DST-0.1 GCD Oxford Metrics`); `$NAME` opens a section whose following
//! lines are words (`$PREFIXES` then `Left`, `Right`); `!NAME [CODE]` opens a variable, and
//! every following line of numbers is one of its rows (normal data: `mean sd` over the gait
//! cycle, 51 rows for 0, 2, ..., 100 %; scalars such as `!Cadence` have one row). A DOS
//! end-of-file mark (byte 0x1A) may end the text. Every malformed line is a diagnostic with a
//! span; nothing here panics on any input.

use crate::diag::Diag;
use crate::sema::suggest;
use crate::source::{FileId, SourceMap, Span};

/// The diagnostic code of every error in a `.gcd` file.
pub const CODE: &str = "rnnc::gcd";

/// At most this many diagnostics are reported for one file.
const MAX_ERRORS: usize = 20;

/// A parsed `.gcd` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Gcd {
    /// The file in the source map.
    pub file: FileId,
    /// `$NAME` sections in file order.
    pub sections: Vec<Section>,
    /// `!NAME` variables in file order.
    pub variables: Vec<Variable>,
}

/// A `$NAME` section and its words.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// The name after `$`.
    pub name: String,
    /// The words on the lines that follow it.
    pub words: Vec<String>,
}

/// A `!NAME` variable: rows of numbers, all of one width.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// The name after `!`.
    pub name: String,
    /// The token after the name, if any (its meaning is not documented; the normal data have
    /// `1`, `2` or `3` there).
    pub code: Option<String>,
    /// The name's bytes, for diagnostics.
    pub span: Span,
    /// The rows.
    pub rows: Vec<Vec<f64>>,
    /// Each row's line, for diagnostics.
    pub row_spans: Vec<Span>,
}

impl Variable {
    /// The two columns of `mean sd` rows, checked to have `rows` rows (`None`: any number).
    pub fn mean_sd(&self, rows: Option<usize>) -> Result<(Vec<f64>, Vec<f64>), Diag> {
        let width = self.rows.first().map_or(0, Vec::len);
        if width != 2 {
            return Err(Diag::error(CODE, format!("`!{}` has {width} columns; `mean sd` rows have 2", self.name))
                .label(self.row_spans.first().copied().unwrap_or(self.span), "this row")
                .help("normal data give each row as `mean sd`"));
        }
        if let Some(n) = rows.filter(|&n| n != self.rows.len()) {
            return Err(Diag::error(CODE, format!("`!{}` has {} rows; {n} were expected", self.name, self.rows.len()))
                .label(self.span, "this variable")
                .help(if n == 51 {
                    "a gait-cycle curve has 51 rows: 0, 2, ..., 100 % of the cycle".to_string()
                } else {
                    format!("give `!{}` {n} rows", self.name)
                }));
        }
        Ok(self.rows.iter().map(|r| (r[0], r[1])).unzip())
    }
}

impl Gcd {
    /// The variable named `name`.
    pub fn get(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The variable named `name`, or a diagnostic that says which names the file has.
    pub fn require(&self, map: &SourceMap, name: &str) -> Result<&Variable, Diag> {
        self.get(name).ok_or_else(|| {
            let names = self.variables.iter().map(|v| v.name.as_str());
            let help = match suggest(name, names) {
                Some(s) => format!("did you mean `!{s}`?"),
                None => format!("the file has {} variables; `!{name}` is not among them", self.variables.len()),
            };
            let text = &map.get(self.file).text;
            let first_line = text.find('\n').unwrap_or(text.len());
            Diag::error(CODE, format!("`{}` has no variable `!{name}`", map.get(self.file).name))
                .label(Span::new(self.file, 0, first_line.min(text.len())), "in this file")
                .help(help)
        })
    }
}

/// What a line is.
enum Line<'a> {
    Blank,
    Comment,
    Section(&'a str),
    Variable(&'a str, Option<&'a str>, Option<&'a str>),
    Words,
}

fn classify(line: &str) -> Line<'_> {
    let line = line.trim();
    if line.is_empty() {
        Line::Blank
    } else if line.starts_with('#') {
        Line::Comment
    } else if let Some(rest) = line.strip_prefix('$') {
        Line::Section(rest)
    } else if let Some(rest) = line.strip_prefix('!') {
        let mut toks = rest.split_whitespace();
        let name = toks.next().unwrap_or("");
        let code = toks.next();
        Line::Variable(name, code, toks.next())
    } else {
        Line::Words
    }
}

fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Parses file `file` of `map`: every variable and section, or every error found (at most
/// [`MAX_ERRORS`]).
pub fn parse(map: &SourceMap, file: FileId) -> Result<Gcd, Vec<Diag>> {
    let text = map.get(file).text.clone();
    let mut errors = Vec::new();
    let mut gcd = Gcd { file, sections: Vec::new(), variables: Vec::new() };
    // Which block the numbers and words go to.
    enum Open {
        Nothing,
        Section,
        Variable,
    }
    let mut open = Open::Nothing;
    let mut start = 0;
    for raw in text.split_inclusive('\n') {
        let line_start = start;
        start += raw.len();
        if errors.len() >= MAX_ERRORS {
            break;
        }
        let body = raw.trim_end_matches(['\n', '\r']);
        let span = Span::new(file, line_start, line_start + body.len());
        // A DOS end-of-file mark ends the text; only blank space may follow it.
        let (body, eof) = match body.find('\u{1a}') {
            Some(at) => (&body[..at], Some(line_start + at)),
            None => (body, None),
        };
        if let Some(at) = eof {
            let after = &text[at + 1..];
            if !after.trim().is_empty() {
                let rest = after.trim_start();
                let off = at + 1 + (after.len() - rest.len());
                let len = rest.chars().next().map_or(0, char::len_utf8);
                errors.push(
                    Diag::error(CODE, "text after the end-of-file mark (byte 0x1A)")
                        .label(Span::new(file, off, off + len), "this is past the end of the file")
                        .help("remove the 0x1A byte or everything after it"),
                );
            }
        }
        match classify(body) {
            Line::Blank | Line::Comment => {}
            Line::Section(name) => {
                let name = name.trim();
                if !is_name(name) {
                    errors.push(
                        Diag::error(CODE, format!("`${name}` is not a section name"))
                            .label(span, "here")
                            .help("a section line is `$NAME`, e.g. `$PREFIXES`"),
                    );
                }
                gcd.sections.push(Section { name: name.to_string(), words: Vec::new() });
                open = Open::Section;
            }
            Line::Variable(name, code, extra) => {
                let name_at = line_start + body.find(name).unwrap_or(0);
                let name_span = Span::new(file, name_at, name_at + name.len());
                if !is_name(name) {
                    errors.push(
                        Diag::error(CODE, format!("`!{name}` is not a variable name"))
                            .label(if name.is_empty() { span } else { name_span }, "here")
                            .help("a variable line is `!NAME` or `!NAME CODE`, e.g. `!KneeFlexExt 3`"),
                    );
                } else if let Some(first) = gcd.get(name) {
                    errors.push(
                        Diag::error(CODE, format!("variable `!{name}` appears twice"))
                            .label(name_span, "again here")
                            .label(first.span, "first here")
                            .help("give each variable once"),
                    );
                }
                if let Some(x) = extra {
                    let at = line_start + body.rfind(x).unwrap_or(0);
                    errors.push(
                        Diag::error(CODE, format!("unexpected `{x}` after `!{name}`"))
                            .label(Span::new(file, at, at + x.len()), "here")
                            .help("a variable line is `!NAME` or `!NAME CODE`; its rows go on the lines below"),
                    );
                }
                gcd.variables.push(Variable {
                    name: name.to_string(),
                    code: code.map(str::to_string),
                    span: name_span,
                    rows: Vec::new(),
                    row_spans: Vec::new(),
                });
                open = Open::Variable;
            }
            Line::Words => match (&open, parse_row(body)) {
                (Open::Section, Err(_)) => {
                    if let Some(s) = gcd.sections.last_mut() {
                        s.words.extend(body.split_whitespace().map(str::to_string));
                    }
                }
                (Open::Variable, Ok(row)) => {
                    let Some(var) = gcd.variables.last_mut() else { continue };
                    if let Some(width) = var.rows.first().map(Vec::len).filter(|&w| w != row.len()) {
                        errors.push(
                            Diag::error(
                                CODE,
                                format!("this row of `!{}` has {} values, its first has {width}", var.name, row.len()),
                            )
                            .label(span, "this row")
                            .label(var.row_spans[0], "the first row")
                            .help("every row of a variable has the same number of values"),
                        );
                    }
                    var.rows.push(row);
                    var.row_spans.push(span);
                }
                (Open::Variable, Err(bad)) => {
                    let at = line_start + bad;
                    let tok = body[bad..].split_whitespace().next().unwrap_or("");
                    errors.push(
                        Diag::error(CODE, format!("`{tok}` is not a finite number"))
                            .label(Span::new(file, at, at + tok.len()), "in this row")
                            .help(
                                "a variable's rows are numbers such as `12.5 0.3`; a new variable starts with `!NAME`",
                            ),
                    );
                }
                (Open::Nothing, _) | (Open::Section, Ok(_)) => {
                    let what =
                        if matches!(open, Open::Nothing) { "before any `!NAME` variable" } else { "in a `$` section" };
                    errors.push(
                        Diag::error(CODE, format!("a row of numbers {what}"))
                            .label(span, "this row")
                            .help("numbers belong to the `!NAME` line above them"),
                    );
                }
            },
        }
        if eof.is_some() {
            break;
        }
    }
    for v in &gcd.variables {
        if v.rows.is_empty() && errors.len() < MAX_ERRORS {
            errors.push(
                Diag::error(CODE, format!("variable `!{}` has no rows", v.name))
                    .label(v.span, "this variable")
                    .help("give its rows on the lines below it"),
            );
        }
    }
    if errors.is_empty() { Ok(gcd) } else { Err(errors) }
}

/// The numbers of a row, or the byte offset of the first token that is not a finite number.
fn parse_row(line: &str) -> Result<Vec<f64>, usize> {
    let mut row = Vec::new();
    let mut rest = line;
    while let Some(at) = rest.find(|c: char| !c.is_whitespace()) {
        let tok_end = rest[at..].find(char::is_whitespace).map_or(rest.len(), |e| at + e);
        let off = line.len() - rest.len() + at;
        match rest[at..tok_end].parse::<f64>() {
            Ok(v) if v.is_finite() => row.push(v),
            _ => return Err(off),
        }
        rest = &rest[tok_end..];
    }
    if row.is_empty() { Err(0) } else { Ok(row) }
}

/// Adds the file at `path` to `map` (invalid UTF-8 is a diagnostic at its first bad byte) and
/// parses it.
pub fn load(map: &mut SourceMap, path: &std::path::Path) -> Result<Gcd, Vec<Diag>> {
    let bytes = std::fs::read(path).map_err(|e| {
        vec![
            Diag::error("rnnc::io", format!("cannot read `{}`: {e}", path.display()))
                .help("check the path; `cargo run --example seed000_data` fetches the seed 000 data"),
        ]
    })?;
    let name = path.display().to_string();
    match String::from_utf8(bytes) {
        Ok(text) => {
            let file = map.add(name, text);
            parse(map, file)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let file = map.add(name, String::from_utf8_lossy(e.as_bytes()).into_owned());
            Err(vec![
                Diag::error(CODE, "the file is not UTF-8 text")
                    .label(Span::new(file, at, at), "here")
                    .help("a .gcd file is plain text"),
            ])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A small file in the layout of the gait-lab normal data (made up numbers, CRLF, the 0x1A mark).
    pub(crate) fn sample() -> String {
        let mut s = String::from(
            "#!DST-0.1 GCD Oxford Metrics\r\n$PREFIXES\r\nLeft\r\nRight\r\n!Cadence 3\r\n0.851 0.006 \r\n",
        );
        for (name, base) in [("HipFlexExt", 30.0), ("KneeFlexExt", 5.0)] {
            s.push_str(&format!("!{name} 3\r\n"));
            for k in 0..51 {
                s.push_str(&format!("{:.3} {:.3} \r\n", base + (k as f64 * 0.123).sin() * 10.0, 1.0 + k as f64 * 0.01));
            }
        }
        s.push('\u{1a}');
        s
    }

    fn parse_text(text: &str) -> (SourceMap, Result<Gcd, Vec<Diag>>) {
        let mut map = SourceMap::new();
        let file = map.add("t.gcd", text);
        let r = parse(&map, file);
        (map, r)
    }

    fn errors(text: &str) -> Vec<String> {
        let (map, r) = parse_text(text);
        match r {
            Ok(_) => Vec::new(),
            Err(ds) => ds.iter().map(|d| format!("{} @ {:?}", d.message, map.snippet(d.labels[0].span))).collect(),
        }
    }

    #[test]
    fn reads_the_normal_data_layout() {
        let (map, r) = parse_text(&sample());
        let g = r.unwrap_or_else(|d| panic!("{d:?}"));
        assert_eq!(g.sections, vec![Section { name: "PREFIXES".into(), words: vec!["Left".into(), "Right".into()] }]);
        assert_eq!(g.variables.len(), 3);
        let cad = g.require(&map, "Cadence").unwrap();
        assert_eq!(cad.code.as_deref(), Some("3"));
        assert_eq!(cad.rows, vec![vec![0.851, 0.006]]);
        assert_eq!(map.snippet(cad.span), "Cadence");
        let (mean, sd) = g.require(&map, "KneeFlexExt").unwrap().mean_sd(Some(51)).unwrap();
        assert_eq!(mean.len(), 51);
        assert_eq!(mean[0], 5.0);
        assert_eq!(sd[50], 1.5);
        let d = g.require(&map, "KneeFlexEx").unwrap_err();
        assert_eq!(d.help.as_deref(), Some("did you mean `!KneeFlexExt`?"));
        let d = g.require(&map, "Cadence").unwrap().mean_sd(Some(51)).unwrap_err();
        assert!(d.message.contains("has 1 rows; 51 were expected"), "{d:?}");
    }

    #[test]
    fn every_malformed_line_is_pointed_at() {
        assert_eq!(errors("!A\n1 2\n1 x\n"), ["`x` is not a finite number @ \"x\""]);
        assert_eq!(errors("!A\n1 2\n1 inf\n"), ["`inf` is not a finite number @ \"inf\""]);
        assert_eq!(errors("!A\n1 2\n1\n"), ["this row of `!A` has 1 values, its first has 2 @ \"1\""]);
        assert_eq!(errors("1 2\n!A\n3\n"), ["a row of numbers before any `!NAME` variable @ \"1 2\""]);
        assert_eq!(errors("$P\n1 2\n"), ["a row of numbers in a `$` section @ \"1 2\""]);
        assert_eq!(errors("!A 3\n1\n!A 3\n2\n"), ["variable `!A` appears twice @ \"A\""]);
        assert_eq!(errors("!A\n!B\n1\n"), ["variable `!A` has no rows @ \"A\""]);
        assert_eq!(errors("!9x\n1\n"), ["`!9x` is not a variable name @ \"9x\""]);
        assert_eq!(errors("!\n1\n"), ["`!` is not a variable name @ \"!\""]);
        assert_eq!(errors("!A 3 4\n1\n"), ["unexpected `4` after `!A` @ \"4\""]);
        assert_eq!(errors("!A\n1\n\u{1a}\n!B\n"), ["text after the end-of-file mark (byte 0x1A) @ \"!\""]);
        assert_eq!(errors("!A\r\n1\r\n\u{1a}\r\n"), Vec::<String>::new());
        let many: String = (0..50).map(|_| "1\n").collect();
        assert_eq!(errors(&many).len(), MAX_ERRORS);
    }

    #[test]
    fn bad_utf8_and_missing_files_are_diagnostics() {
        let dir = std::env::temp_dir().join(format!("rnnc-gcd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.gcd");
        std::fs::write(&path, b"!A\n1 \xff\n").unwrap();
        let mut map = SourceMap::new();
        let d = load(&mut map, &path).unwrap_err();
        assert_eq!(d[0].message, "the file is not UTF-8 text");
        assert_eq!(d[0].labels[0].span.start, 5);
        let d = load(&mut map, &dir.join("missing.gcd")).unwrap_err();
        assert_eq!(d[0].code, "rnnc::io");
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn check_any(text: &str) {
        let (map, r) = parse_text(text);
        if let Err(diags) = r {
            assert!(!diags.is_empty());
            crate::fuzz::assert_spans_inside(&map, &diags);
            for d in &diags {
                let shown = crate::diag::render(d, &map, false);
                assert!(shown.contains("rnnc::gcd"), "{shown}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,300}") {
            check_any(&text);
        }

        #[test]
        fn gcd_like_text_never_panics(text in "[!$#0-9a-zA-Z_ .eE+\\-\r\n\u{1a}é]{0,300}") {
            check_any(&text);
        }

        #[test]
        fn damaged_files_never_panic(
            edits in proptest::collection::vec(
                (any::<prop::sample::Index>(), 0usize..30, 0u8..4, "[!$#0-9a-z .\\-\r\n\u{1a}é]{0,8}"),
                1..6,
            ),
        ) {
            let mut t = sample();
            for (at, len, kind, insert) in edits {
                crate::fuzz::damage(&mut t, at, len, kind, &insert);
            }
            check_any(&t);
        }
    }
}
