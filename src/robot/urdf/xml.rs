//! Reading XML with roxmltree: spans of tags and attributes, typed attribute values, and the
//! diagnostics for what cannot be read. The URDF elements ([`super::elements`]) and the rnnc ones
//! ([`super::ext`]) are read with these.

use super::report::{Report, short};
use super::{NAMESPACE, code};
use crate::diag::Diag;
use crate::robot::model::Pose;
use crate::source::{FileId, Span};
use roxmltree::Node;
use std::ops::Range;

/// At most this many XML nodes are read: a large robot has a few thousand, and the limit bounds the
/// memory a hostile file can take.
pub(super) const NODES_LIMIT: u32 = 500_000;

/// The XML phase's state: the text being read and what has been reported about it.
pub(super) struct Reader<'t> {
    pub(super) file: FileId,
    pub(super) text: &'t str,
    pub(super) report: Report,
}

/// Whether an element is a URDF element (not an rnnc one) called `name`.
pub(super) fn is_urdf(n: &Node, name: &str) -> bool {
    n.is_element() && n.tag_name().name() == name && n.tag_name().namespace() != Some(NAMESPACE)
}

/// An element's name as written in messages (`rnnc:pad` for extension elements).
pub(super) fn shown_tag(n: &Node) -> String {
    if n.tag_name().namespace() == Some(NAMESPACE) {
        format!("rnnc:{}", n.tag_name().name())
    } else {
        n.tag_name().name().to_string()
    }
}

impl<'t> Reader<'t> {
    /// A reader of `text`, the text of `file`.
    pub(super) fn new(file: FileId, text: &'t str) -> Reader<'t> {
        Reader { file, text, report: Report::default() }
    }

    pub(super) fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    /// The start tag of an element (`<link name="x">`): the element's own line, not its children.
    pub(super) fn tag(&self, n: &Node) -> Span {
        let r = n.range();
        let bytes = self.text.as_bytes();
        let end = r.end.min(bytes.len());
        let mut quote: Option<u8> = None;
        for (i, &b) in bytes.iter().enumerate().take(end).skip(r.start) {
            match quote {
                Some(q) if b == q => quote = None,
                Some(_) => {}
                None if b == b'"' || b == b'\'' => quote = Some(b),
                None if b == b'>' => return Span::new(self.file, r.start, i + 1),
                None => {}
            }
        }
        self.span(r)
    }

    /// An attribute (`name="value"`), or the element's start tag when it is missing.
    pub(super) fn attr_span(&self, n: &Node, name: &str) -> Span {
        match n.attribute_node(name) {
            Some(a) => self.span(a.range()),
            None => self.tag(n),
        }
    }

    pub(super) fn error(&mut self, code: &'static str, span: Span, message: String, label: &str, help: String) {
        self.report.error(code, span, message, label, help);
    }

    /// A syntax error, marked at the character where the XML parser stopped.
    pub(super) fn xml_error(&self, e: &roxmltree::Error) -> Diag {
        let pos = e.pos();
        let at = self.offset_of(pos.row, pos.col);
        let end = self.text.get(at..).and_then(|s| s.chars().next()).map_or(at, |c| at + c.len_utf8());
        let message = e.to_string().replace(&format!(" at {pos}"), "");
        let help = match e {
            roxmltree::Error::UnknownNamespace(prefix, _) if *prefix == "rnnc" => {
                format!(
                    "declare the rnnc namespace on the root element: <robot name=\"...\" xmlns:rnnc=\"{NAMESPACE}\">"
                )
            }
            roxmltree::Error::UnknownNamespace(prefix, _) => {
                format!("declare the `{prefix}` prefix with xmlns:{prefix}=\"...\" on an enclosing element")
            }
            roxmltree::Error::DtdDetected => "remove the <!DOCTYPE ...> declaration: URDF files need none".to_string(),
            roxmltree::Error::NodesLimitReached => {
                format!("a robot needs far fewer than {NODES_LIMIT} XML nodes; is this the right file?")
            }
            _ => "a URDF file must be well-formed XML: fix the markup at the marked place".to_string(),
        };
        Diag::error(code::XML, format!("XML syntax error: {message}"))
            .label(Span::new(self.file, at, end), "the XML parser stopped here")
            .help(help)
    }

    /// The byte offset of a 1-based row and column (in characters), as roxmltree counts them.
    fn offset_of(&self, row: u32, col: u32) -> usize {
        let mut start = 0;
        for _ in 1..row {
            match self.text.get(start..).and_then(|s| s.find('\n')) {
                Some(i) => start += i + 1,
                None => break,
            }
        }
        let line = self.text.get(start..).unwrap_or("");
        let skip = (col as usize).saturating_sub(1);
        start + line.char_indices().nth(skip).map_or(line.len(), |(i, _)| i)
    }

    // -- attributes --------------------------------------------------------------------------

    /// A required, non-empty string attribute.
    pub(super) fn req_str<'a>(&mut self, n: &Node<'a, '_>, name: &str) -> Option<&'a str> {
        let tag = shown_tag(n);
        match n.attribute(name) {
            Some(v) if !v.trim().is_empty() => Some(v),
            Some(_) => {
                let span = self.attr_span(n, name);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("the `{name}` of <{tag}> is empty"),
                    "empty",
                    format!("give the <{tag}> a {name}"),
                );
                None
            }
            None => {
                let span = self.tag(n);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("<{tag}> has no `{name}` attribute"),
                    &format!("`{name}` is missing"),
                    format!("add {name}=\"...\" to the <{tag}>"),
                );
                None
            }
        }
    }

    /// An optional number: `Ok(None)` when absent, `Err(())` when present but unreadable (reported).
    pub(super) fn opt_num(&mut self, n: &Node, name: &str) -> Result<Option<f64>, ()> {
        let Some(a) = n.attribute_node(name) else { return Ok(None) };
        let value = a.value();
        let span = self.span(a.range());
        match value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            Ok(_) => {
                self.error(
                    code::NUMBER,
                    span,
                    format!("`{name}` is not a finite number: `{}`", short(value)),
                    "not finite",
                    "give a finite decimal number such as 0.5 (infinities and NaN are not allowed)".to_string(),
                );
                Err(())
            }
            Err(_) => {
                self.bad_number(span, name, value);
                Err(())
            }
        }
    }

    fn bad_number(&mut self, span: Span, name: &str, value: &str) {
        let help = if value.contains("${") || value.contains("$(") {
            "xacro expressions are not expanded: run `xacro` on the file and read its output".to_string()
        } else {
            "write a decimal number such as 0.5, -1.2e-3 or 10".to_string()
        };
        self.error(code::NUMBER, span, format!("`{name}` is not a number: `{}`", short(value)), "not a number", help);
    }

    /// A required number; `help` says what it means, for the "missing" diagnostic.
    pub(super) fn req_num(&mut self, n: &Node, name: &str, help: &str) -> Option<f64> {
        match self.opt_num(n, name) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                self.missing(n, name, help);
                None
            }
            Err(()) => None,
        }
    }

    /// An optional vector of three numbers.
    pub(super) fn opt_vec(&mut self, n: &Node, name: &str) -> Result<Option<[f64; 3]>, ()> {
        let Some(a) = n.attribute_node(name) else { return Ok(None) };
        let value = a.value();
        let span = self.span(a.range());
        let mut out = [0.0; 3];
        let mut count = 0;
        for word in value.split_whitespace() {
            match word.parse::<f64>() {
                Ok(v) if v.is_finite() => {
                    if let Some(slot) = out.get_mut(count) {
                        *slot = v;
                    }
                }
                Ok(_) => {
                    self.error(
                        code::NUMBER,
                        span,
                        format!("`{name}` holds a number that is not finite: `{}`", short(word)),
                        "not finite",
                        "give three finite decimal numbers such as \"0 0 0.1\"".to_string(),
                    );
                    return Err(());
                }
                Err(_) => {
                    self.bad_number(span, name, word);
                    return Err(());
                }
            }
            count += 1;
        }
        if count != 3 {
            self.error(
                code::NUMBER,
                span,
                format!("`{name}` needs 3 numbers, found {count}"),
                "not 3 numbers",
                "write three numbers separated by spaces, such as \"0 0 0.1\"".to_string(),
            );
            return Err(());
        }
        Ok(Some(out))
    }

    /// A required vector of three numbers.
    pub(super) fn req_vec(&mut self, n: &Node, name: &str, help: &str) -> Option<[f64; 3]> {
        match self.opt_vec(n, name) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                self.missing(n, name, help);
                None
            }
            Err(()) => None,
        }
    }

    /// Reports a required attribute that is absent.
    fn missing(&mut self, n: &Node, name: &str, help: &str) {
        let tag = shown_tag(n);
        let span = self.tag(n);
        self.error(
            code::STRUCTURE,
            span,
            format!("<{tag}> has no `{name}` attribute"),
            &format!("`{name}` is missing"),
            help.to_string(),
        );
    }

    /// Reports a number that must be positive (or, with `zero_ok`, not negative).
    pub(super) fn check_positive(&mut self, n: &Node, name: &str, v: f64, zero_ok: bool, help: &str) -> bool {
        let ok = if zero_ok { v >= 0.0 } else { v > 0.0 };
        if !ok {
            let span = self.attr_span(n, name);
            let want = if zero_ok { "must not be negative" } else { "must be positive" };
            let tag = shown_tag(n);
            self.error(code::VALUE, span, format!("`{name}` of <{tag}> {want}, not {v}"), want, help.to_string());
        }
        ok
    }

    // -- elements ----------------------------------------------------------------------------

    /// The one URDF child element `name` of `parent`, if any; a second one is reported.
    pub(super) fn single<'a, 'i>(&mut self, parent: &Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
        let mut found = parent.children().filter(|c| is_urdf(c, name));
        let first = found.next();
        if let Some(second) = found.next() {
            let span = self.tag(&second);
            let outer = shown_tag(parent);
            self.error(
                code::DUPLICATE,
                span,
                format!("more than one <{name}> in <{outer}>"),
                "a second one",
                format!("a <{outer}> has at most one <{name}>: keep one"),
            );
        }
        first
    }

    /// The `<origin>` of an element (identity when absent).
    pub(super) fn origin(&mut self, parent: &Node) -> Pose {
        let Some(o) = self.single(parent, "origin") else { return Pose::default() };
        let xyz = self.opt_vec(&o, "xyz").ok().flatten().unwrap_or([0.0; 3]);
        let rpy = self.opt_vec(&o, "rpy").ok().flatten().unwrap_or([0.0; 3]);
        Pose { xyz, rpy }
    }
}
