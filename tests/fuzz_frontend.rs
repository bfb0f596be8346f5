//! Property tests of the front end, called as a library (no process per case):
//!
//! (a) arbitrary bytes and strings,
//! (b) soups of the language's own tokens,
//! (c) random valid circuits, and the same with random damage,
//! (d) the same after a byte-order mark, and sums, differences and products thousands of terms long,
//!
//! must never panic in `syntax::parse`, `sema::check_file` or `diag::render`, and every
//! diagnostic must point inside the file it names. Random valid circuits may only be refused for
//! the two reasons a well-formed program can be wrong: an algebraic loop or a two-way cable.
//!
//! Case counts keep the file at a few seconds in a debug build; raise them with the
//! `PROPTEST_CASES` environment variable for a longer hunt.

use proptest::prelude::*;
use rnnc::diag::{Diag, Severity, render};
use rnnc::source::SourceMap;

/// `n` cases, unless `PROPTEST_CASES` asks for another number.
fn cases(n: u32) -> ProptestConfig {
    if std::env::var_os("PROPTEST_CASES").is_some() { ProptestConfig::default() } else { ProptestConfig::with_cases(n) }
}

/// Checks `text` as file `fuzz.rnn` and asserts the invariants every diagnostic must keep.
/// Returns the diagnostics.
fn check_text(text: &str) -> Vec<Diag> {
    let mut map = SourceMap::new();
    let id = map.add("fuzz.rnn", text);
    let diags = rnnc::sema::check_file(&mut map, id);
    assert_diags_sane(&map, &diags, text);
    // Checking is deterministic.
    let mut again = SourceMap::new();
    let id2 = again.add("fuzz.rnn", text);
    assert_eq!(rnnc::sema::check_file(&mut again, id2), diags, "two checks of one text differ");
    diags
}

/// Every label lies inside its file on character boundaries, every error has a message, and
/// rendering never panics and names the file.
fn assert_diags_sane(map: &SourceMap, diags: &[Diag], text: &str) {
    for d in diags {
        assert!(!d.message.is_empty(), "empty message: {d:?}");
        assert!(d.code.starts_with("rnnc::"), "odd code: {d:?}");
        for l in &d.labels {
            let file = map.get(l.span.file);
            let t = file.text.as_str();
            assert!(
                l.span.start <= l.span.end && l.span.end <= t.len(),
                "label {:?} outside `{}` ({} bytes): {d:?}\ntext: {text:?}",
                l.span,
                file.name,
                t.len()
            );
            assert!(
                t.is_char_boundary(l.span.start) && t.is_char_boundary(l.span.end),
                "label {:?} cuts a character: {d:?}\ntext: {text:?}",
                l.span
            );
        }
        let shown = render(d, map, false);
        assert!(shown.contains(&d.code.to_string()), "rendering lost the code: {shown}");
        if let Some(span) = d.primary() {
            let name = &map.get(span.file).name;
            assert!(shown.contains(name.as_str()), "rendering lost the file name {name}: {shown}");
        }
        let _ = render(d, map, true);
    }
}

/// Bytes as the CLI takes them: UTF-8 is checked, anything else is one `NotUtf8` diagnostic.
fn check_bytes(bytes: &[u8]) {
    match rnnc::syntax::decode(0, bytes) {
        Ok(text) => {
            check_text(text);
        }
        Err(e) => {
            let mut map = SourceMap::new();
            let id = map.add("fuzz.rnn", String::from_utf8_lossy(bytes).into_owned());
            assert_eq!(id, 0);
            let d = e.to_diag();
            let span = d.primary().expect("NotUtf8 has a place");
            assert!(span.end <= map.get(0).text.len() + 1, "{span:?} past the end");
            let shown = render(&d, &map, false);
            assert!(shown.contains("rnnc::syntax::utf8"), "{shown}");
        }
    }
}

// ---- (a) arbitrary input ----

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check_bytes(&bytes);
    }

    #[test]
    fn arbitrary_strings(text in any::<String>()) {
        check_text(&text);
    }

    #[test]
    fn arbitrary_ascii(text in "[ -~\n\t]{0,300}") {
        check_text(&text);
    }

    /// A valid opening, then anything.
    #[test]
    fn arbitrary_after_a_valid_prefix(rest in "[ -~\n]{0,200}") {
        check_text(&format!("circuit a {{ var x(0.1) = 0; {rest}"));
        check_text(&format!("circuit a {{ var x(0.1) = 0; x := {rest}"));
    }

    /// The parser alone, on arbitrary strings.
    #[test]
    fn parse_arbitrary(text in any::<String>()) {
        let (_, errors) = rnnc::syntax::parse(0, &text);
        for e in errors {
            let d = e.to_diag();
            for l in &d.labels {
                prop_assert!(l.span.end <= text.len() && l.span.start <= l.span.end, "{:?} in {:?}", l.span, text);
            }
        }
    }
}

// ---- (b) token soup ----

const TOKENS: &[&str] = &[
    "circuit",
    "var",
    "param",
    "input",
    "output",
    "inst",
    "{",
    "}",
    "(",
    ")",
    ";",
    ",",
    ":=",
    "=",
    "+",
    "-",
    "*",
    "/",
    ".",
    "@",
    "@two_way",
    "two_way",
    "x",
    "y",
    "z",
    "a",
    "u",
    "p",
    "osc",
    "f",
    "sine",
    "lag",
    "pd",
    "delay",
    "tanh",
    "sigmoid",
    "abs",
    "exp",
    "sin",
    "cos",
    "step",
    "min",
    "max",
    "clamp",
    "log",
    "0",
    "1",
    "0.1",
    ".5",
    "1.",
    "2.5e3",
    "1e-3",
    "1e308",
    "1e999",
    "0.0",
    " ",
    "\n",
    "\t",
    "// comment\n",
    "#",
    "$",
    "λ",
    "\u{0}",
];

fn token_soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(0..TOKENS.len(), 0..80).prop_map(|picks| {
        let mut s = String::new();
        for i in picks {
            s.push_str(TOKENS[i]);
            s.push(' ');
        }
        s
    })
}

/// Statements that are each well-formed, in random order and combination: more of the soup
/// gets past the parser and exercises the checker.
const STATEMENTS: &[&str] = &[
    "var x(0.1) = 0;",
    "var y(0) = 1;",
    "var z(p) = -p;",
    "output w(0.5);",
    "input u;",
    "input v = 2;",
    "param p = 0.25;",
    "param q = p * 2;",
    "param r = s;",
    "inst osc = sine(omega = 2);",
    "inst f = lag(tau = q);",
    "inst g = pd(kp = 1, kd = 0.1);",
    "inst h = nothere();",
    "inst self_ = a();",
    "x := y + 1;",
    "y := x * y;",
    "y := tanh(x) - osc.y1;",
    "z := max(x, y) / 2;",
    "w := clamp(z, -1, 1);",
    "f.u := x;",
    "f.y := 1;",
    "g.ref := u;",
    "g.x := w;",
    "u := 1;",
    "p := 1;",
    "x := f.y * g.u;",
    "x := osc;",
    "x := x.y;",
    "x := nope;",
    "q.r := 1;",
    "x := abs(1, 2);",
];

fn statement_soup() -> impl Strategy<Value = String> {
    (proptest::collection::vec(0..STATEMENTS.len(), 0..16), any::<bool>(), any::<bool>()).prop_map(
        |(picks, two_way, second)| {
            let mut s = String::new();
            if two_way {
                s.push_str("@two_way ");
            }
            s.push_str("circuit a {\n");
            for i in &picks {
                s.push_str("    ");
                s.push_str(STATEMENTS[*i]);
                s.push('\n');
            }
            s.push_str("}\n");
            if second {
                // A second circuit using the first.
                s.push_str("circuit b { inst m = a(); var k(0.1) = 0; k := m.x; }\n");
            }
            s
        },
    )
}

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn token_soup_never_panics(soup in token_soup()) {
        check_text(&soup);
        check_text(&format!("circuit a {{ {soup} }}"));
    }

    #[test]
    fn statement_soup_never_panics(src in statement_soup()) {
        check_text(&src);
    }
}

// ---- (c) random valid circuits ----

/// A random expression over neurons `n0..n{k}` and params, at most `depth` deep.
fn expr(k: usize, params: usize, depth: u32) -> BoxedStrategy<String> {
    let mut leaves: Vec<BoxedStrategy<String>> = vec![
        prop_oneof![Just("0".to_string()), Just("1".to_string()), Just("0.5".to_string()), Just("2.5e-1".to_string())]
            .boxed(),
    ];
    if k > 0 {
        leaves.push((0..k).prop_map(|i| format!("n{i}")).boxed());
    }
    if params > 0 {
        leaves.push((0..params).prop_map(|i| format!("p{i}")).boxed());
    }
    let leaf = proptest::strategy::Union::new(leaves).boxed();
    if depth == 0 {
        return leaf;
    }
    let sub = expr(k, params, depth - 1);
    prop_oneof![
        3 => leaf,
        2 => (sub.clone(), sub.clone()).prop_map(|(a, b)| format!("{a} + {b}")),
        2 => (sub.clone(), sub.clone()).prop_map(|(a, b)| format!("{a} * {b}")),
        1 => (sub.clone(), sub.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
        1 => (sub.clone(), sub.clone()).prop_map(|(a, b)| format!("{a} / ({b} + 3)")),
        1 => sub.clone().prop_map(|a| format!("-{a}")),
        1 => sub.clone().prop_map(|a| format!("tanh({a})")),
        1 => (sub.clone(), sub.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
        1 => (sub.clone(), sub).prop_map(|(a, b)| format!("clamp({a}, -1, {b})")),
    ]
    .boxed()
}

/// A random circuit that is valid except, possibly, for an algebraic loop or a two-way cable.
#[derive(Clone, Debug)]
struct Program {
    src: String,
    any_dead: bool,
    two_way: bool,
}

fn program() -> impl Strategy<Value = Program> {
    (1usize..7, 0usize..3, any::<bool>(), any::<bool>())
        .prop_flat_map(|(k, params, two_way, with_inst)| {
            let eps = proptest::collection::vec(prop_oneof![Just("0"), Just("0.1"), Just("0.5")], k);
            let inits = proptest::collection::vec(expr(0, params, 1), k);
            let eqs = proptest::collection::vec(proptest::option::weighted(0.85, expr(k, params, 3)), k);
            let param_values = proptest::collection::vec(prop_oneof![Just("1"), Just("0.5"), Just("2")], params);
            (Just((k, params, two_way, with_inst)), eps, inits, eqs, param_values, expr(k, params, 2))
        })
        .prop_map(|((k, _params, two_way, with_inst), eps, inits, eqs, param_values, drive)| {
            let mut s = String::new();
            if two_way {
                s.push_str("@two_way\n");
            }
            s.push_str("circuit main {\n");
            for (i, v) in param_values.iter().enumerate() {
                s.push_str(&format!("    param p{i} = {v};\n"));
            }
            for i in 0..k {
                s.push_str(&format!("    var n{i}({}) = {};\n", eps[i], inits[i]));
            }
            if with_inst {
                // An instance whose output goes nowhere and whose input is driven from the circuit.
                s.push_str("    inst filt = lag(tau = 0.2);\n");
                s.push_str(&format!("    filt.u := {drive};\n"));
            }
            for (i, e) in eqs.iter().enumerate() {
                if let Some(e) = e {
                    s.push_str(&format!("    n{i} := {e};\n"));
                }
            }
            s.push_str("}\n");
            Program { src: s, any_dead: eps.contains(&"0"), two_way }
        })
}

proptest! {
    #![proptest_config(cases(200))]

    #[test]
    fn valid_circuits_check_or_fail_for_a_graph_reason(p in program()) {
        let diags = check_text(&p.src);
        for d in diags.iter().filter(|d| d.severity == Severity::Error) {
            prop_assert!(
                d.code == "rnnc::algebraic_loop" || d.code == "rnnc::two_way_cable",
                "a well-formed program got {}: {}\n{}", d.code, d.message, p.src
            );
            if d.code == "rnnc::algebraic_loop" {
                prop_assert!(p.any_dead, "loop without dead neurons:\n{}", p.src);
                prop_assert!(d.message.contains(" -> "), "a loop of one name: {}\n{}", d.message, p.src);
            }
            if d.code == "rnnc::two_way_cable" {
                prop_assert!(!p.two_way, "two-way cable in a @two_way circuit:\n{}", p.src);
            }
            prop_assert!(!d.labels.is_empty(), "no place given: {d:?}");
        }
    }

    /// The same programs with a random cut, a random deletion or a random insertion.
    #[test]
    fn damaged_circuits_never_panic(
        p in program(),
        at in any::<prop::sample::Index>(),
        len in 0usize..12,
        insert in 0..TOKENS.len(),
        how in 0u8..3,
    ) {
        let src = &p.src;
        let mut i = at.index(src.len().max(1)).min(src.len());
        while !src.is_char_boundary(i) {
            i -= 1;
        }
        let mut j = (i + len).min(src.len());
        while !src.is_char_boundary(j) {
            j -= 1;
        }
        let damaged = match how {
            0 => src[..i].to_string(),
            1 => format!("{}{}", &src[..i], &src[j..]),
            _ => format!("{}{}{}", &src[..i], TOKENS[insert], &src[i..]),
        };
        check_text(&damaged);
    }
}

// ---- (d) a byte-order mark, and long flat sums ----

/// The diagnostics without their places (which the mark moves by its three bytes).
fn without_places(diags: &[Diag]) -> Vec<(&'static str, String, Option<String>)> {
    diags.iter().map(|d| (d.code, d.message.clone(), d.help.clone())).collect()
}

proptest! {
    #![proptest_config(cases(64))]

    /// A byte-order mark in front changes nothing but the offsets, whatever follows it.
    #[test]
    fn a_byte_order_mark_changes_nothing(p in program(), soup in statement_soup()) {
        for src in [&p.src, &soup] {
            let plain = check_text(src);
            let marked = check_text(&format!("\u{feff}{src}"));
            prop_assert_eq!(without_places(&plain), without_places(&marked));
            for (a, b) in plain.iter().zip(&marked) {
                let starts = |d: &Diag| d.labels.iter().map(|l| l.span.start).collect::<Vec<_>>();
                let moved: Vec<usize> = starts(a).iter().map(|s| s + 3).collect();
                // Stdlib labels stay where they are; the user's file moves by three bytes.
                if a.labels.iter().all(|l| l.span.file == 0) {
                    prop_assert_eq!(moved, starts(b));
                }
            }
        }
    }

    /// Long sums, differences and products of random terms are checked (not "too deep"),
    /// and damage anywhere in them never panics.
    #[test]
    fn long_chains_check(
        n in 1000usize..4000,
        ops in proptest::collection::vec(0u8..3, 16),
        at in any::<prop::sample::Index>(),
    ) {
        let mut rhs = String::from("0.5 * n0");
        for i in 1..n {
            rhs.push_str(["  + 0.25 * n1", " - n0", " * 1.0001"][ops[i % ops.len()] as usize]);
        }
        let src = format!("circuit main {{\n    var n0(0.1) = 0;\n    var n1(0.2) = 1;\n    n0 := {rhs};\n    n1 := n0;\n}}\n");
        let diags = check_text(&src);
        prop_assert!(diags.is_empty(), "{:?}", diags.first());
        let i = at.index(src.len());
        check_text(&src[..i]);
    }
}

/// A few fixed cases the generators might miss.
#[test]
fn fixed_edge_cases() {
    for src in [
        "",
        "circuit",
        "circuit a",
        "circuit a {",
        "circuit a { }",
        "circuit a { } circuit a { }",
        "@",
        "@@@@",
        "@x circuit a { }",
        "circuit a { inst b = a(); }",
        "circuit a { inst b = b(); } circuit b { inst a = a(); }",
        "circuit a { var x(0) = 0; x := x; } circuit b { inst i = a(); var y(0) = 0; y := i.x; }",
        "circuit a { x.y.z := 1; }",
        "circuit a { inst s = sine(); s.y1.q := 1; s := 1; }",
        "circuit sine { inst s = sine(); }",
        "circuit lag { inst s = pd(); s.ref := 1; s.x := 1; }",
        "circuit a { var x(0.1) = 0; x := 1e308 * 1e308 - 1e308 * 1e308; }",
        "circuit a { param p = 0 / 0; var x(p) = p; x := p; }",
        "circuit a { var x(0.1) = 0; x := clamp(x, x); x := min(); }",
        "circuit a {\r\n var x(0.1) = 0;\r x := y;\r\n}",
        "circuit a { var x(0.1) = 0; x := y; } // \u{0}",
        "\u{feff}",
        "\u{feff}\u{feff}circuit a { }",
        "\u{feff}circuit a { var x(0.1) = 0; x := y; }",
        "circuit a { var x(0.1) = 0; x := \u{feff}y; }",
    ] {
        check_text(src);
    }
}
