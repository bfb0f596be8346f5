//! Hostile and huge inputs: `rnnc check` must answer every one with exit code 0 (valid) or 1
//! (diagnostics), never crash (101, a signal), hang or flood stderr, and answer quickly.
//!
//! Every run has a deadline (`DEADLINE`, generous for debug builds on a loaded machine); the
//! slowest cases in a debug build take about a second (see the timings in each test's comment).

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest any single run may take before it counts as a hang: a guard against runs that never
/// end, not a speed test (the slowest input, `exponential_instantiation`'s million neurons, takes
/// 10–20 s in a debug build while other tests run beside it on two cores).
const DEADLINE: Duration = Duration::from_secs(60);

/// Most stderr any single run may print: diagnostics are capped per file and long lines clipped.
const MAX_STDERR: usize = 2 << 20;

struct Run {
    code: Option<i32>,
    stderr: String,
    stdout: Vec<u8>,
    elapsed: Duration,
}

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("robustness");
    std::fs::create_dir_all(&d).expect("cannot create the test directory");
    d
}

/// Writes `bytes` to `<name>.rnn` and runs `rnnc <args...> <name>.rnn` with a deadline.
fn run_on(name: &str, bytes: &[u8], args: &[&str]) -> Run {
    let path = dir().join(format!("{name}.rnn"));
    std::fs::write(&path, bytes).expect("cannot write the test program");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rnnc"));
    cmd.args(args).arg(&path).stdout(Stdio::piped()).stderr(Stdio::piped()).env("NO_COLOR", "1");
    let start = Instant::now();
    let mut child = cmd.spawn().expect("cannot start rnnc");
    // Drain both pipes on threads so that a chatty child never blocks on a full pipe.
    let mut err_pipe = child.stderr.take().expect("stderr is piped");
    let mut out_pipe = child.stdout.take().expect("stdout is piped");
    let err_reader = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err_pipe.read_to_end(&mut v);
        v
    });
    let out_reader = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out_pipe.read_to_end(&mut v);
        v
    });
    let status = loop {
        if let Some(s) = child.try_wait().expect("cannot wait for rnnc") {
            break s;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{name}: rnnc {args:?} did not finish within {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let elapsed = start.elapsed();
    let stderr = err_reader.join().expect("stderr reader");
    let stdout = out_reader.join().expect("stdout reader");
    let _ = std::fs::remove_file(&path);
    // Shown with `--nocapture`: which inputs are slow.
    eprintln!("{name}: {elapsed:?}");
    Run { code: status.code(), stderr: String::from_utf8_lossy(&stderr).into_owned(), stdout, elapsed }
}

/// Runs `rnnc check` and asserts it exits with `expected` and prints sane diagnostics.
fn check_exits(name: &str, bytes: &[u8], expected: i32) -> Run {
    let r = run_on(name, bytes, &["check"]);
    let head: String = r.stderr.chars().take(3000).collect();
    assert_eq!(
        r.code,
        Some(expected),
        "{name}: expected exit code {expected}, got {:?} (None = killed by a signal) after {:?}; stderr starts:\n{head}",
        r.code,
        r.elapsed
    );
    assert!(!r.stderr.contains("panicked"), "{name}: panic:\n{head}");
    assert!(!r.stderr.contains("stopped unexpectedly"), "{name}: crash:\n{head}");
    assert!(r.stderr.len() <= MAX_STDERR, "{name}: {} bytes of stderr; starts:\n{head}", r.stderr.len());
    if expected == 0 {
        assert!(r.stderr.is_empty(), "{name}: a valid program printed diagnostics:\n{head}");
    } else {
        assert!(r.stderr.contains("rnnc::"), "{name}: no diagnostic code in:\n{head}");
    }
    assert!(r.stdout.is_empty(), "{name}: `check` printed on stdout");
    r
}

fn check_fails(name: &str, bytes: &[u8]) -> Run {
    check_exits(name, bytes, 1)
}

fn check_passes(name: &str, bytes: &[u8]) -> Run {
    check_exits(name, bytes, 0)
}

/// A reproducible byte stream (xorshift), so a failure can be replayed.
fn random_bytes(seed: u64, n: usize) -> Vec<u8> {
    let mut x = seed | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

/// Bytes drawn from `alphabet`.
fn random_from(seed: u64, n: usize, alphabet: &[u8]) -> Vec<u8> {
    random_bytes(seed, n).into_iter().map(|b| alphabet[b as usize % alphabet.len()]).collect()
}

const MB: usize = 1 << 20;

// ---- Degenerate files ----

#[test]
fn empty_file() {
    let r = check_fails("empty", b"");
    assert!(r.stderr.contains("rnnc::no_circuit"), "{}", r.stderr);
}

#[test]
fn whitespace_only() {
    let r = check_fails("whitespace", b" \t\r\n\n   \x0c\n\t\t  \r\n");
    assert!(r.stderr.contains("rnnc::no_circuit"), "{}", r.stderr);
}

#[test]
fn comment_without_newline_at_end() {
    check_passes("comment_eof", b"circuit a { var x(0.1) = 0; x := 1; } // done");
    check_passes("comment_eof_ok", b"// only\ncircuit a { var x(0.1) = 0; x := 1; }\n// done");
    check_fails("comment_eof_bad", b"circuit a { var x(0.1) = 0; x := 1; // done");
}

#[test]
fn random_binary_with_nuls() {
    for seed in 1..=8u64 {
        let mut bytes = random_bytes(seed, 4096);
        bytes[10] = 0;
        bytes[100] = 0;
        check_fails(&format!("binary_{seed}"), &bytes);
    }
}

#[test]
fn nul_bytes_in_valid_utf8() {
    check_fails("nul_only", &[0u8; 1000]);
    check_fails("nul_in_circuit", b"circuit a {\0 var x(0.1) = 0; x := 1; }");
    check_fails("nul_in_name", b"circuit a { var x\0y(0.1) = 0; x := 1; }");
}

#[test]
fn not_utf8_variants() {
    let cases: &[(&str, &[u8])] = &[
        ("lone_continuation", b"circuit a { \x80 }"),
        ("truncated_multibyte_at_eof", b"circuit a { var x(0.1) = 0; x := 1; } \xe2\x82"),
        ("overlong_encoding", b"circuit a { \xc0\xaf }"),
        ("surrogate", b"circuit a { \xed\xa0\x80 }"),
        ("utf16_bom", b"\xff\xfec\x00i\x00r\x00"),
        ("latin1_in_comment", b"// caf\xe9\ncircuit a { var x(0.1) = 0; x := 1; }\n"),
    ];
    for (name, bytes) in cases {
        let r = check_fails(name, bytes);
        assert!(r.stderr.contains("rnnc::syntax::utf8"), "{name}: {}", r.stderr);
    }
}

#[test]
fn utf8_bom_and_crlf() {
    // A UTF-8 byte order mark at the start of a file (as Windows editors write) is skipped.
    check_passes("utf8_bom", b"\xef\xbb\xbfcircuit a { var x(0.1) = 0; x := 1; }\n");
    // Anywhere else it is not whitespace in the language: rejected cleanly.
    check_fails("utf8_bom_inside", b"circuit a { \xef\xbb\xbfvar x(0.1) = 0; x := 1; }\n");
    // Windows line endings are whitespace.
    check_passes("crlf", b"circuit a {\r\n    var x(0.1) = 0;\r\n    x := 1;\r\n}\r\n");
    // An old-Mac lone CR, with an error after it, still renders.
    let r = check_fails("lone_cr", b"circuit a {\r    var x(0.1) = 0;\r    x := y;\r}\r");
    assert!(r.stderr.contains("rnnc::unknown_name"), "{}", r.stderr);
}

#[test]
fn exotic_unicode() {
    check_fails("emoji", "circuit a { var 🦀(0.1) = 0; }".as_bytes());
    check_fails("rtl_override", "circuit a { var x(0.1) = 0; x := 1; \u{202e} }".as_bytes());
    check_fails("combining", "circuit a\u{301} { }".as_bytes());
    check_fails("nbsp", "circuit\u{a0}a { }".as_bytes());
}

// ---- Huge inputs ----

/// 1 MB on one line: 500,000 nested parentheses, far past the nesting limit. The diagnostic is
/// `too_deep` (not a stack overflow) and its 1 MB line is shown clipped. ~2 s.
#[test]
fn one_megabyte_single_line_nesting() {
    let src = format!("circuit a {{ var x(0.1) = 0; x := {}1{}; }}", "(".repeat(MB / 2), ")".repeat(MB / 2));
    let r = check_fails("mb_nesting", src.as_bytes());
    assert!(r.stderr.len() < 20_000, "the 1 MB line is clipped: {} bytes of diagnostics", r.stderr.len());
    assert!(r.stderr.contains("rnnc::syntax::too_deep"), "{}", &r.stderr[..r.stderr.len().min(2000)]);
}

/// 1 MB of valid statements on one line. ~1 s.
#[test]
fn one_megabyte_single_line_valid() {
    let mut src = String::from("circuit a { ");
    let mut i = 0;
    while src.len() < MB {
        src.push_str(&format!("var x{i}(0.1) = 0; x{i} := 0.5 * x{i} + 1; "));
        i += 1;
    }
    src.push('}');
    check_passes("mb_valid", src.as_bytes());
}

/// A quarter megabyte on one line with an error in every statement: 100 diagnostics are shown,
/// then a count of the rest; each shows a few hundred bytes of the line, not all of it. ~2 s
/// (suggestions compare each unknown name with the 7,000 declared ones).
#[test]
fn long_line_with_many_errors() {
    let mut src = String::from("circuit a { ");
    let mut i = 0;
    while src.len() < MB / 4 {
        src.push_str(&format!("var x{i}(0.1) = 0; x{i} := nope{i}; "));
        i += 1;
    }
    src.push('}');
    let r = check_fails("long_line_errors", src.as_bytes());
    assert!(r.stderr.contains("rnnc::too_many_errors"), "{}", &r.stderr[..2000]);
    assert_eq!(r.stderr.matches("rnnc::unknown_name").count(), 100);
    assert!(r.stderr.len() < 200_000, "{} bytes of stderr", r.stderr.len());
}

/// 1 MB of printable garbage, one line and many lines; the lexer stops at the first character
/// that starts no token. Fast.
#[test]
fn one_megabyte_of_garbage() {
    let printable: Vec<u8> = (0x20u8..0x7f).collect();
    check_fails("mb_garbage_line", &random_from(7, MB, &printable));
    let mut with_newlines = printable.clone();
    with_newlines.extend_from_slice(b"\n\n\n");
    check_fails("mb_garbage_lines", &random_from(8, MB, &with_newlines));
    check_fails("mb_binary", &random_bytes(9, MB));
}

/// 1 MB of the language's own tokens in random order: every statement is an error, recovery
/// resumes at each `;`. Syntax errors are capped at 20 plus a count. Fast.
#[test]
fn one_megabyte_of_token_soup() {
    let tokens: &[&str] = &[
        "circuit ", "var ", "param ", "input ", "output ", "inst ", "{", "}", "(", ")", ";", ",", ":=", "=", "+", "-",
        "*", "/", ".", "@", "x ", "y1 ", "tanh", "1.5 ", "0 ", "\n",
    ];
    let picks = random_bytes(11, MB / 3);
    let mut src = String::from("circuit a {\n");
    for b in picks {
        src.push_str(tokens[b as usize % tokens.len()]);
    }
    let r = check_fails("mb_soup", src.as_bytes());
    assert!(r.stderr.matches("rnnc::syntax").count() <= 21, "{}", &r.stderr[..2000]);
    // The same, on one single line.
    let one_line = src.replace('\n', " ");
    let r = check_fails("mb_soup_line", one_line.as_bytes());
    assert!(r.stderr.len() < 100_000, "{} bytes of stderr", r.stderr.len());
}

/// 20,000 broken statements on 20,000 lines. Fast (the error count is capped).
#[test]
fn many_syntax_errors() {
    let src = format!("circuit a {{\n{}}}\n", "x x;\n".repeat(20_000));
    let r = check_fails("many_syntax_errors", src.as_bytes());
    assert!(r.stderr.contains("19980 more syntax errors are not shown"), "{}", r.stderr);
}

/// 10,000 unknown names on 10,000 lines. ~2 s.
#[test]
fn many_semantic_errors() {
    let body: String = (0..10_000).map(|i| format!("    var x{i}(0.1) = 0; x{i} := nope{i};\n")).collect();
    let src = format!("circuit a {{\n{body}}}\n");
    let r = check_fails("many_semantic_errors", src.as_bytes());
    assert!(r.stderr.contains("9900 more errors are not shown"), "{}", &r.stderr[r.stderr.len() - 1000..]);
}

/// 200,000 nested parentheses: `too_deep`, no stack overflow in the parser, the depth count or
/// the drop of the AST. ~0.5 s.
#[test]
fn deeply_nested_parentheses() {
    let n = 200_000;
    let src = format!("circuit a {{ var x(0.1) = 0; x := {}1{}; }}", "(".repeat(n), ")".repeat(n));
    let r = check_fails("parens", src.as_bytes());
    assert!(r.stderr.contains("rnnc::syntax::too_deep"), "{}", &r.stderr[..2000]);
    // Unclosed: the parser runs out of input 200,000 levels down.
    let src = format!("circuit a {{ var x(0.1) = 0; x := {}1", "(".repeat(n));
    let r = check_fails("parens_unclosed", src.as_bytes());
    assert!(r.stderr.contains("rnnc::syntax::eof"), "{}", &r.stderr[..2000]);
}

/// 200,000 unary minuses. ~0.3 s.
#[test]
fn deeply_nested_unary_minus() {
    let src = format!("circuit a {{ var x(0.1) = 0; x := {}1; }}", "-".repeat(200_000));
    let r = check_fails("minus", src.as_bytes());
    assert!(r.stderr.contains("rnnc::syntax::too_deep"), "{}", &r.stderr[..2000]);
    // Unary plus makes no node, so any number of them is fine.
    let src = format!("circuit a {{ var x(0.1) = 0; x := {}1; }}", "+".repeat(200_000));
    check_passes("plus", src.as_bytes());
}

/// Deep nesting in the other places an expression can stand: a delay, an initial value, a
/// param, an instance argument, a function argument.
#[test]
fn deep_nesting_everywhere() {
    let deep = format!("{}1{}", "(".repeat(5000), ")".repeat(5000));
    let cases = [
        format!("circuit a {{ var x({deep}) = 0; x := 1; }}"),
        format!("circuit a {{ var x(0.1) = {deep}; x := 1; }}"),
        format!("circuit a {{ param p = {deep}; var x(0.1) = 0; x := p; }}"),
        format!("circuit a {{ inst s = sine(omega = {deep}); var x(0.1) = 0; x := s.y1; }}"),
        format!("circuit a {{ var x(0.1) = 0; x := tanh({deep}); }}"),
        format!("circuit a {{ var x(0.1) = 0; x := {}x{}; }}", "tanh(".repeat(5000), ")".repeat(5000)),
        format!("circuit a {{ var x(0.1) = 0; x := {}x{}; }}", "max(1, ".repeat(5000), ")".repeat(5000)),
    ];
    for (i, src) in cases.iter().enumerate() {
        let r = check_fails(&format!("deep_{i}"), src.as_bytes());
        assert!(r.stderr.contains("rnnc::syntax::too_deep"), "case {i}: {}", &r.stderr[..2000]);
    }
}

/// Nesting right at the limit is accepted, one more is not.
#[test]
fn nesting_at_the_limit() {
    // A leaf has depth 1 and each operator adds one: 999 parentheses around `x` is depth 1000.
    let ok = format!("circuit a {{ var x(0.1) = 0; x := {}x{}; }}", "(".repeat(999), ")".repeat(999));
    check_passes("depth_1000", ok.as_bytes());
    let bad = format!("circuit a {{ var x(0.1) = 0; x := {}x{}; }}", "(".repeat(1000), ")".repeat(1000));
    check_fails("depth_1001", bad.as_bytes());
    // A chain of `+` is one level however long: depth counts nesting, not the chain's length.
    let sum = |n: usize| vec!["x"; n].join(" + ");
    check_passes("sum_1000", format!("circuit a {{ var x(0.1) = 0; x := {}; }}", sum(1000)).as_bytes());
    check_passes("sum_1001", format!("circuit a {{ var x(0.1) = 0; x := {}; }}", sum(1001)).as_bytes());
    // A sum inside 998 parentheses is still within the limit; inside 999 it is not.
    let wrapped =
        |n: usize| format!("circuit a {{ var x(0.1) = 0; x := {}{}{}; }}", "(".repeat(n), sum(3), ")".repeat(n));
    check_passes("sum_in_998", wrapped(998).as_bytes());
    check_fails("sum_in_999", wrapped(999).as_bytes());
}

/// A flat 100,000-term sum is one chain, a few levels deep: it checks; so do the same terms split
/// over 200 neurons of 500 terms each. ~2 s.
#[test]
fn hundred_thousand_term_sum() {
    let terms = vec!["x"; 100_000].join(" + ");
    check_passes("sum_100k", format!("circuit a {{ var x(0.1) = 0; x := {terms}; }}").as_bytes());
    let mut src = String::from("circuit a {\n    var x(0.1) = 0;\n");
    let part = vec!["x"; 500].join(" + ");
    for i in 0..200 {
        src.push_str(&format!("    var s{i}(0) = 0;\n    s{i} := {part};\n"));
    }
    let total: Vec<String> = (0..200).map(|i| format!("s{i}")).collect();
    src.push_str(&format!("    x := {};\n}}\n", total.join(" + ")));
    check_passes("sum_100k_split", src.as_bytes());
}

#[test]
fn number_out_of_range() {
    for (i, lit) in ["1e999", "1e309", "179769313486231580793728971405303415079934132710037826936173778980444968292764750946649017977587207096330286416692887910946555547851940402630657488671505820681908902000708383676273854845817711531764475730270069855571366959622842914819860834936475292719074168444365510704342711559699508093042880177904174497792", "1e99999999999999999999"].iter().enumerate() {
        let r = check_fails(&format!("range_{i}"), format!("circuit a {{ var x(0.1) = {lit}; }}").as_bytes());
        assert!(r.stderr.contains("rnnc::syntax::number"), "{lit}: {}", r.stderr);
    }
    // Tiny numbers underflow to 0 or subnormals; that is fine.
    check_passes("tiny", b"circuit a { var x(0.1) = 1e-999; x := 4.9e-324 * x; }");
    // A literal with a million digits.
    let long = format!("circuit a {{ var x(0.1) = 0.{}1; x := x; }}", "0".repeat(MB));
    check_passes("million_digits", long.as_bytes());
}

#[test]
fn overflow_in_constants() {
    // Finite literals whose value overflows: reported as non-finite, not a crash.
    let cases = [
        "circuit a { var x(1e308 * 10) = 0; x := 1; }",
        "circuit a { var x(0.1) = 1e308 + 1e308; x := 1; }",
        "circuit a { param p = 1 / 0; var x(0.1) = 0; x := p; }",
        "circuit a { param p = 0 / 0; var x(p) = 0; x := 1; }",
        "circuit a { param p = exp(1000); var x(0.1) = p; x := 1; }",
        "circuit a { inst s = sine(omega = 0); var x(0.1) = 0; x := s.y1; }",
        "circuit a { inst s = sine(omega = 1e308 * 10); var x(0.1) = 0; x := s.y1; }",
    ];
    for (i, src) in cases.iter().enumerate() {
        check_fails(&format!("overflow_{i}"), src.as_bytes());
    }
}

// ---- Truncated programs ----

#[test]
fn truncated_everywhere() {
    // Every prefix of a valid program: each must be answered with 0 or 1, never a crash.
    let src = "@two_way circuit a { param k = 2; input u = 1; var x(0.1) = -k; inst f = lag(tau = k); \
               f.u := x; x := tanh(u * x) + f.y; }";
    for end in 0..src.len() {
        let r = run_on("prefix", &src.as_bytes()[..end], &["check"]);
        assert!(matches!(r.code, Some(0 | 1)), "prefix {end} {:?}: {:?}\n{}", &src[..end], r.code, r.stderr);
        assert!(!r.stderr.contains("panicked"), "prefix {end}: {}", r.stderr);
        assert_eq!(r.code == Some(0), end == src.len(), "prefix {:?}", &src[..end]);
    }
}

#[test]
fn unterminated_circuit() {
    let r = check_fails("unterminated", b"circuit a {\n    var x(0.1) = 0;\n    x := 1;\n");
    assert!(r.stderr.contains("rnnc::syntax::eof"), "{}", r.stderr);
    check_fails("unterminated_brace_only", b"circuit a {");
    check_fails("circuit_keyword_only", b"circuit");
    check_fails("unterminated_args", b"circuit a { inst s = sine(omega = 1,");
    check_fails("unterminated_attr", b"@");
}

#[test]
fn missing_semicolons() {
    let r = check_fails(
        "no_semicolons",
        b"circuit a {\n    var x(0.1) = 0\n    var y(0.1) = 0\n    x := y\n    y := x\n}\n",
    );
    assert!(r.stderr.contains("rnnc::syntax::unexpected"), "{}", r.stderr);
    check_fails("no_semicolon_last", b"circuit a { var x(0.1) = 0; x := 1 }");
}

#[test]
fn unbalanced_braces() {
    check_fails("extra_close", b"circuit a { var x(0.1) = 0; x := 1; } }");
    check_fails("extra_open", b"circuit a { { var x(0.1) = 0; x := 1; }");
    check_fails("close_first", b"} circuit a { var x(0.1) = 0; x := 1; }");
    check_fails("nested_circuit", b"circuit a { circuit b { } }");
    check_fails("many_closes", "}".repeat(100_000).as_bytes());
    check_fails("many_opens", format!("circuit a {}", "{".repeat(100_000)).as_bytes());
    check_fails("many_semis", format!("circuit a {{ {} }}", ";".repeat(100_000)).as_bytes());
}

// ---- Large but valid programs ----

/// A chain of 200 circuits, each instantiating the one before: valid. ~0.3 s (each circuit is
/// checked on its own, so 20,000 instances are elaborated in all).
#[test]
fn chain_of_200_instances() {
    let mut src = String::from("circuit c0 { input u = 1; output y(0.1) = 0; y := u; }\n");
    for i in 1..200 {
        src.push_str(&format!(
            "circuit c{i} {{ input u = 1; inst s = c{}(); s.u := u; output y(0.1) = 0; y := s.y; }}\n",
            i - 1
        ));
    }
    check_passes("chain_200", src.as_bytes());
}

/// A chain of 2,000: the 1,000 levels of nesting allowed would be fine, but checking each circuit
/// on its own expands 2 million instances in all; the checker stops with `too_large` instead of
/// working for a minute. ~1.5 s.
#[test]
fn chain_of_2000_instances() {
    let mut src = String::from("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..2000 {
        src.push_str(&format!("circuit c{i} {{ inst s = c{}(); var x(0.1) = 0; x := s.x; }}\n", i - 1));
    }
    let r = check_fails("chain_2000", src.as_bytes());
    assert!(r.stderr.contains("rnnc::too_large"), "{}", r.stderr);
}

/// One circuit on top of a 1,001-deep chain: refused by depth before anything is elaborated.
#[test]
fn instances_nested_too_deep() {
    let n = 1001;
    let mut src = format!("circuit top {{ inst s = c{}(); var y(0.1) = 0; y := s.x; }}\n", n - 1);
    src.push_str("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..n {
        src.push_str(&format!("circuit c{i} {{ inst s = c{}(); var x(0.1) = 0; x := s.x; }}\n", i - 1));
    }
    let r = check_fails("nested_1001", src.as_bytes());
    assert!(r.stderr.contains("its instances nest 1001 levels deep"), "{}", r.stderr);
}

/// Circuits that each instantiate the one below twice: 2^60 neurons from 60 lines. Refused with
/// `too_large` after about two million nodes. ~3 s.
#[test]
fn exponential_instantiation() {
    let mut src = String::from("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..60 {
        src.push_str(&format!(
            "circuit c{i} {{ inst a = c{p}(); inst b = c{p}(); var x(0.1) = 0; x := a.x + b.x; }}\n",
            p = i - 1
        ));
    }
    let r = check_fails("doubling", src.as_bytes());
    assert!(r.stderr.contains("rnnc::too_large"), "{}", r.stderr);
    // The same with the top circuit first: refused at once, by its own size.
    let top = "circuit top { inst t = c59(); var y(0.1) = 0; y := t.x; }\n";
    let r = check_fails("doubling_top_first", format!("{top}{src}").as_bytes());
    assert!(r.stderr.contains("circuit `top` is too large"), "{}", r.stderr);
    assert!(r.elapsed < Duration::from_secs(5), "{:?}", r.elapsed);
}

/// Long instance names at every level of a chain make the dotted names grow quadratically.
#[test]
fn long_instance_names() {
    let name = "n".repeat(10_000);
    let mut src = String::from("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..400 {
        src.push_str(&format!("circuit c{i} {{ inst {name} = c{}(); var x(0.1) = 0; x := {name}.x; }}\n", i - 1));
    }
    let r = check_fails("long_inst_names", src.as_bytes());
    assert!(r.stderr.contains("rnnc::too_large"), "{}", &r.stderr[..r.stderr.len().min(3000)]);
}

/// 10,000 independent circuits in one file. ~0.3 s.
#[test]
fn ten_thousand_circuits() {
    let src: String =
        (0..10_000).map(|i| format!("circuit c{i} {{ var x(0.1) = {i}; x := 0.5 * x + tanh(x); }}\n")).collect();
    check_passes("circuits_10k", src.as_bytes());
    // ... each with an error: 100 shown, then the count.
    let src: String = (0..10_000).map(|i| format!("circuit c{i} {{ var x(0.1) = 0; x := y; }}\n")).collect();
    let r = check_fails("circuits_10k_bad", src.as_bytes());
    assert!(r.stderr.contains("9900 more errors are not shown"), "{}", &r.stderr[r.stderr.len() - 800..]);
}

/// 10,000 circuits all with the same name, and 10,000 unknown circuits instantiated.
#[test]
fn ten_thousand_duplicates() {
    let src = "circuit a { var x(0.1) = 0; x := 1; }\n".repeat(10_000);
    let r = check_fails("dup_circuits_10k", src.as_bytes());
    assert!(r.stderr.contains("rnnc::duplicate_circuit"), "{}", &r.stderr[..2000]);
    let body: String = (0..10_000).map(|i| format!("inst i{i} = nothing{i}();\n")).collect();
    let r = check_fails("unknown_circuits_10k", format!("circuit a {{\n{body}}}\n").as_bytes());
    assert!(r.stderr.contains("rnnc::unknown_circuit"), "{}", &r.stderr[..2000]);
}

/// 10,000 neurons in one ring through delayed neurons, and a 10,000-long dead chain: the graph
/// checks are iterative. A 10,000-long loop of dead neurons is one error naming the cycle.
#[test]
fn large_graphs() {
    let n = 10_000;
    let decls: String = (0..n).map(|i| format!("var x{i}(0.1) = 0;\n")).collect();
    let eqs: String = (0..n).map(|i| format!("x{i} := x{};\n", (i + 1) % n)).collect();
    check_passes("ring_10k", format!("circuit a {{\n{decls}{eqs}}}\n").as_bytes());

    let decls: String = (0..n).map(|i| format!("var d{i}(0) = 0;\n")).collect();
    let chain: String = (1..n).map(|i| format!("d{i} := d{} + 1;\n", i - 1)).collect();
    check_passes("dead_chain_10k", format!("circuit a {{\n{decls}{chain}d0 := 1;\n}}\n").as_bytes());

    let ring: String = (0..n).map(|i| format!("d{i} := d{};\n", (i + 1) % n)).collect();
    let r = check_fails("dead_ring_10k", format!("circuit a {{\n{decls}{ring}}}\n").as_bytes());
    assert_eq!(r.stderr.matches("rnnc::algebraic_loop").count(), 1, "{}", &r.stderr[..2000]);
}

/// Many two-way cables and many dead self-loops.
#[test]
fn many_graph_errors() {
    let n = 5_000;
    let body: String =
        (0..n).map(|i| format!("var x{i}(0.1) = 0; var m{i}(0.1) = 0; x{i} := m{i} * x{i}; m{i} := x{i};\n")).collect();
    let r = check_fails("cables_5k", format!("circuit a {{\n{body}}}\n").as_bytes());
    assert!(r.stderr.contains("rnnc::two_way_cable"), "{}", &r.stderr[..2000]);
    let body: String = (0..n).map(|i| format!("var d{i}(0) = 0; d{i} := d{i};\n")).collect();
    let r = check_fails("self_loops_5k", format!("circuit a {{\n{body}}}\n").as_bytes());
    assert!(r.stderr.contains("rnnc::algebraic_loop"), "{}", &r.stderr[..2000]);
}

/// Huge names and huge numbers of arguments.
#[test]
fn huge_tokens() {
    let name = "a".repeat(MB);
    check_passes("huge_name", format!("circuit {name} {{ var {name}(0.1) = 0; {name} := 1; }}").as_bytes());
    let r = check_fails("huge_unknown_name", format!("circuit a {{ var x(0.1) = 0; x := {name}; }}").as_bytes());
    assert!(r.stderr.len() < 100_000 || r.stderr.matches(&name[..100]).count() <= 2, "{}", r.stderr.len());
    let args = vec!["x"; 100_000].join(", ");
    let r = check_fails("huge_arity", format!("circuit a {{ var x(0.1) = 0; x := max({args}); }}").as_bytes());
    assert!(r.stderr.contains("rnnc::arity"), "{}", &r.stderr[..2000]);
    let inst_args: String = (0..20_000).map(|i| format!("p{i} = 1, ")).collect();
    let r = check_fails(
        "huge_inst_args",
        format!("circuit a {{ inst s = sine({inst_args}); var x(0.1) = 0; x := s.y1; }}").as_bytes(),
    );
    assert!(r.stderr.contains("rnnc::unknown_arg"), "{}", &r.stderr[..2000]);
}

// ---- Other commands on hostile input ----

#[test]
fn run_and_graph_on_bad_input() {
    let inputs: &[(&str, &[u8])] = &[
        ("empty", b""),
        ("binary", &[0xff, 0x00, 0xfe, 0x01]),
        ("unterminated", b"circuit a { var x(0.1) = 0;"),
        ("loop", b"circuit a { var x(0) = 0; x := x; }"),
    ];
    for (name, bytes) in inputs {
        for args in [&["run"][..], &["run", "--duration", "0.01"][..], &["graph"][..]] {
            let r = run_on(&format!("cmd_{name}"), bytes, args);
            assert_eq!(r.code, Some(1), "{name} {args:?}: {:?}\n{}", r.code, r.stderr);
            assert!(!r.stderr.contains("panicked"), "{name} {args:?}: {}", r.stderr);
        }
    }
}

#[test]
fn missing_and_unreadable_files() {
    let d = dir();
    for args in [&["check"][..], &["run"][..], &["graph"][..]] {
        let out = Command::new(env!("CARGO_BIN_EXE_rnnc"))
            .args(args)
            .arg(d.join("does-not-exist.rnn"))
            .output()
            .expect("cannot start rnnc");
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        // A directory instead of a file.
        let out = Command::new(env!("CARGO_BIN_EXE_rnnc")).args(args).arg(&d).output().expect("cannot start rnnc");
        assert_eq!(out.status.code(), Some(1), "{args:?} on a directory: {}", String::from_utf8_lossy(&out.stderr));
    }
}
