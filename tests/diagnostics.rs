//! One snapshot per diagnostic the front end can give: the exact text `rnnc check` (or
//! `rnnc run`) prints on stderr for a small program with that one mistake.
//!
//! Each program is written to `<CARGO_TARGET_TMPDIR>/diagnostics/<name>/<name>.rnn` and the
//! binary is run from that directory with the bare file name, so the `╭─[name.rnn:L:C]` header
//! in the snapshot does not depend on where the crate is checked out. stderr is a pipe, so the
//! rendering is plain (no colours); `NO_COLOR` is set as well to make sure.
//!
//! Regenerate with `INSTA_UPDATE=always cargo test --test diagnostics` and review the diff.

use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh directory for test `name` (each test its own, so parallel tests never collide).
fn dir_for(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("diagnostics").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("cannot create the test directory");
    dir
}

/// Runs `rnnc` in `dir` with `args`.
fn rnnc_in(dir: &PathBuf, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("cannot start the rnnc binary")
}

/// Asserts exit code 1 and an empty stdout; returns stderr.
fn failure(out: &Output, what: &str) -> String {
    let stderr = String::from_utf8(out.stderr.clone()).expect("diagnostics are UTF-8");
    assert_eq!(out.status.code(), Some(1), "{what}: expected exit code 1, got {}; stderr:\n{stderr}", out.status);
    assert!(!stderr.contains("\x1b["), "{what}: colour codes in piped stderr:\n{stderr}");
    stderr
}

/// Writes `bytes` to `<name>.rnn`, runs `rnnc <cmd> <name>.rnn <extra...>` and returns stderr
/// (asserting exit code 1).
fn run_bytes(name: &str, bytes: &[u8], cmd: &str, extra: &[&str]) -> String {
    let dir = dir_for(name);
    let file = format!("{name}.rnn");
    std::fs::write(dir.join(&file), bytes).expect("cannot write the test program");
    let mut args = vec![cmd, file.as_str()];
    args.extend_from_slice(extra);
    let out = rnnc_in(&dir, &args);
    failure(&out, name)
}

/// `rnnc check <name>.rnn` on `src`; asserts exit code 1 and returns stderr.
fn check(name: &str, src: &str) -> String {
    run_bytes(name, src.as_bytes(), "check", &[])
}

/// Snapshots the diagnostics of `rnnc check` on `src` under the snapshot name `name`, and checks
/// that every diagnostic code in `codes` is among them.
/// With `not [...]`, also checks that none of those texts appear (follow-on errors that would
/// only distract from the real one).
macro_rules! diag {
    ($name:ident, $codes:expr, not [$($absent:expr),*], $src:expr) => {
        #[test]
        fn $name() {
            let src: &str = $src;
            let stderr = check(stringify!($name), src);
            for code in $codes {
                assert!(
                    stderr.contains(code),
                    "expected `{code}` in the diagnostics:\n{stderr}"
                );
            }
            $(
                assert!(
                    !stderr.contains($absent),
                    "did not expect `{}` in the diagnostics:\n{stderr}",
                    $absent
                );
            )*
            insta::assert_snapshot!(stderr);
        }
    };
    ($name:ident, $codes:expr, $src:expr) => {
        diag!($name, $codes, not [], $src);
    };
}

// ---- Names and declarations ----

#[test]
fn duplicate_name_in_source_order() {
    // Params are declared before neurons internally; the labels must still follow the source.
    let stderr = check("duplicate_name_in_source_order", "circuit a {\n    var x(0.1) = 0;\n    param x = 2;\n}\n");
    let first = stderr.find("first declared here").expect(&stderr);
    let again = stderr.find("declared again here").expect(&stderr);
    assert!(first < again, "labels out of source order:\n{stderr}");
    assert!(stderr.contains("duplicate_name_in_source_order.rnn:3:11]"), "{stderr}");
}

diag!(
    unknown_name_with_suggestion,
    ["rnnc::unknown_name", "did you mean `speed`?", "unknown_name_with_suggestion.rnn:4:12"],
    "circuit car {
    var speed(0.1) = 0;
    var pos(0.1) = 0;
    pos := sped;
    speed := 1;
}
"
);

diag!(
    unknown_name_without_suggestion,
    ["rnnc::unknown_name", "declare it first"],
    "circuit a {
    var x(0.1) = 0;
    x := -velocity;
}
"
);

diag!(
    duplicate_name,
    ["rnnc::duplicate_name", "declared again here", "first declared here"],
    "circuit a {
    var x(0.1) = 0;
    param x = 2;
    x := 1;
}
"
);

diag!(
    equation_for_undeclared,
    ["rnnc::undeclared_equation", "did you mean `speed`?"],
    "circuit a {
    var speed(0.1) = 0;
    speed := 1;
    sped := 2;
}
"
);

diag!(
    equation_for_param,
    ["rnnc::param_equation", "declared as a param here"],
    "circuit a {
    param gain = 2;
    var x(0.1) = 0;
    x := gain;
    gain := 3;
}
"
);

diag!(
    equation_for_own_input,
    ["rnnc::input_equation", "declared as an input here"],
    "circuit a {
    input u;
    var x(0.1) = 0;
    x := u;
    u := 1;
}
"
);

diag!(
    equation_for_instance_neuron,
    ["rnnc::instance_equation", "its inputs are `u`"],
    "circuit a {
    inst f = lag(tau = 0.5);
    f.u := 1;
    f.y := 2;
}
"
);

diag!(
    duplicate_equation,
    ["rnnc::duplicate_equation", "second equation", "first equation"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
    x := 2;
}
"
);

diag!(
    not_an_instance,
    ["rnnc::not_an_instance"],
    "circuit a {
    var x(0.1) = 0;
    var y(0.1) = 0;
    x := y.out;
    y := 1;
}
"
);

diag!(
    instance_not_value,
    ["rnnc::instance_not_value", "e.g. `osc.y1`"],
    not["osc.omega"],
    "circuit a {
    inst osc = sine(omega = 2);
    var x(0.1) = 0;
    x := osc;
}
"
);

diag!(
    unknown_member,
    // The outputs come first in the list of members, before the sine's 23 params.
    ["rnnc::unknown_member", "its members are `y1`, `y2`, `omega`"],
    "circuit a {
    inst osc = sine(omega = 2);
    var x(0.1) = 0;
    x := osc.y3;
}
"
);

// ---- Constants ----

diag!(
    neuron_in_constant_eps,
    ["rnnc::neuron_in_constant", "delay eps must be a constant"],
    "circuit a {
    var x(0.1) = 0;
    var y(x) = 0;
    x := 1;
    y := x;
}
"
);

diag!(
    neuron_in_constant_init,
    ["rnnc::neuron_in_constant", "initial value must be a constant"],
    "circuit a {
    var x(0.1) = 0;
    var y(0.1) = 2 * x;
    x := 1;
    y := x;
}
"
);

diag!(
    used_before_decl,
    ["rnnc::used_before_decl", "declared later here"],
    "circuit a {
    param k = 2 * gain;
    param gain = 3;
    var x(0.1) = 0;
    x := k;
}
"
);

diag!(
    eps_negative,
    ["rnnc::bad_eps", "is -0.1"],
    "circuit a {
    var x(-0.1) = 0;
    x := 1;
}
"
);

diag!(
    bad_instance_arguments_point_at_the_inst,
    ["rnnc::bad_eps", "instantiated here", "rnnc::not_finite", "<stdlib>/lag.rnn"],
    "circuit top {
    param z = 0;
    inst l = lag(y0 = 1 / z);
    inst m = lag(tau = -1);
    l.u := 1;
    m.u := 1;
}
"
);

diag!(
    eps_negative_via_param,
    ["rnnc::bad_eps", "is -0.5"],
    "circuit a {
    param tau = 0.5;
    var x(0 - tau) = 0;
    x := 1;
}
"
);

diag!(
    eps_not_finite,
    ["rnnc::bad_eps", "is inf"],
    "circuit a {
    var x(1e308 * 10) = 0;
    x := 1;
}
"
);

diag!(
    eps_nan,
    ["rnnc::bad_eps", "is NaN"],
    "circuit a {
    var x(0 / 0) = 0;
    x := 1;
}
"
);

diag!(
    param_not_finite,
    ["rnnc::not_finite", "param value evaluates to inf"],
    "circuit a {
    param big = 1e308 * 10;
    var x(0.1) = 0;
    x := big;
}
"
);

diag!(
    init_not_finite,
    ["rnnc::not_finite", "initial value evaluates to"],
    "circuit a {
    var x(0.1) = 1 / 0;
    x := 1;
}
"
);

// ---- Graph checks ----

diag!(
    algebraic_loop,
    ["rnnc::algebraic_loop", "a -> b -> c -> a"],
    "circuit loop {
    var a(0) = 0;
    var b(0) = 0;
    var c(0) = 0;
    a := b + 1;
    b := 2 * c;
    c := a;
}
"
);

// The first walk from `n0` runs into the inner loop `n1 <-> n2`; the loop through `n0` is
// then found by a search (this once gave a loop of one name and no labels).
diag!(
    algebraic_loop_found_by_search,
    ["rnnc::algebraic_loop", "n0 -> n2 -> n3 -> n0"],
    "circuit main {
    var n0(0) = 0;
    var n1(0) = 0;
    var n2(0) = 0;
    var n3(0) = 0;
    n0 := n2;
    n1 := -n2;
    n2 := n1 + n3;
    n3 := -n0;
}
"
);

diag!(
    algebraic_self_loop,
    ["rnnc::algebraic_loop", "x -> x"],
    "circuit loop {
    var x(0) = 0;
    x := tanh(x);
}
"
);

diag!(
    two_way_cable,
    ["rnnc::two_way_cable", "`m` is used as a coefficient in `x`'s equation", "here `x` flows back"],
    "circuit gate {
    var x(0.1) = 1;
    var m(0.1) = 0;
    x := m * x;
    m := x;
}
"
);

// ---- Calls ----

diag!(
    wrong_arity,
    ["rnnc::arity", "`tanh` takes 1 argument, but 2 were given"],
    "circuit a {
    var x(0.1) = 0;
    x := tanh(x, 2);
}
"
);

diag!(
    wrong_arity_clamp,
    ["rnnc::arity", "`clamp` takes 3 arguments, but 1 was given", "clamp(x, lo, hi)"],
    "circuit a {
    var x(0.1) = 0;
    x := clamp(x);
}
"
);

diag!(
    unknown_function,
    ["rnnc::unknown_function", "did you mean `tanh`?"],
    "circuit a {
    var x(0.1) = 0;
    x := tahn(x);
}
"
);

diag!(
    unknown_function_without_suggestion,
    ["rnnc::unknown_function", "the builtins are"],
    "circuit a {
    var x(0.1) = 0;
    x := log(x);
}
"
);

// ---- Instances ----

diag!(
    unknown_circuit,
    ["rnnc::unknown_circuit", "did you mean `sine`?"],
    not ["rnnc::unknown_name", "rnnc::unknown_member"],
    "circuit a {
    inst osc = sien(omega = 2);
    var x(0.1) = 0;
    x := osc.y1;
}
"
);

diag!(
    unknown_inst_argument,
    ["rnnc::unknown_arg", "did you mean `omega`?"],
    "circuit a {
    inst osc = sine(omgea = 2);
    var x(0.1) = 0;
    x := osc.y1;
}
"
);

diag!(
    duplicate_inst_argument,
    ["rnnc::duplicate_arg", "given again here", "first given here"],
    "circuit a {
    inst osc = sine(omega = 2, amp = 1, omega = 3);
    var x(0.1) = 0;
    x := osc.y1;
}
"
);

diag!(
    neuron_in_inst_argument,
    ["rnnc::neuron_in_constant", "instance argument must be a constant"],
    not ["<stdlib>", "rnnc::bad_eps"],
    "circuit a {
    var x(0.1) = 1;
    inst osc = sine(omega = x);
    x := osc.y1;
}
"
);

diag!(
    recursive_instantiation,
    ["rnnc::recursive_instance", "ping -> pong -> ping"],
    not ["rnnc::unknown_name", "rnnc::unknown_member"],
    "circuit ping {
    inst p = pong();
    var x(0.1) = 0;
    x := p.x;
}

circuit pong {
    inst p = ping();
    var x(0.1) = 0;
    x := p.x;
}
"
);

diag!(
    unconnected_instance_input,
    ["rnnc::unconnected_input", "`f.u := 0.0;`"],
    "circuit a {
    inst f = lag(tau = 0.5);
    var x(0.1) = 0;
    x := f.y;
}
"
);

diag!(
    unknown_attribute,
    ["rnnc::unknown_attr", "`@two_way`"],
    "@twoway
circuit gate {
    var x(0.1) = 1;
    x := x;
}
"
);

diag!(
    duplicate_circuit,
    ["rnnc::duplicate_circuit", "defined again here", "first defined here"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
}

circuit a {
    var y(0.1) = 0;
    y := 2;
}
"
);

diag!(no_circuit_empty_file, ["rnnc::no_circuit"], "");

diag!(no_circuit_only_comments, ["rnnc::no_circuit"], "// just a comment\n\n// and another\n");

// ---- Command-line names ----

#[test]
fn unknown_set_name() {
    let src = "circuit a {
    param gain = 2;
    var x(0.1) = 0;
    x := gain;
}
";
    let stderr = run_bytes("unknown_set_name", src.as_bytes(), "run", &["--set", "nope=1"]);
    assert!(stderr.contains("rnnc::unknown_set"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn unknown_set_name_with_suggestion() {
    let src = "circuit a {
    param gain = 2;
    var x(0.1) = 0;
    x := gain;
}
";
    let stderr = run_bytes("unknown_set_name_with_suggestion", src.as_bytes(), "run", &["--set", "gian=1"]);
    assert!(stderr.contains("did you mean `gain`?"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn unknown_circuit_option() {
    let src = "circuit first {
    var x(0.1) = 0;
    x := 1;
}

circuit second {
    var y(0.1) = 0;
    y := 2;
}
";
    let stderr = run_bytes("unknown_circuit_option", src.as_bytes(), "run", &["--circuit", "secnd"]);
    assert!(stderr.contains("rnnc::no_such_circuit"), "{stderr}");
    assert!(stderr.contains("did you mean `second`?"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn missing_file() {
    let dir = dir_for("missing_file");
    let out = rnnc_in(&dir, &["check", "missing_file.rnn"]);
    let stderr = failure(&out, "missing_file");
    assert!(stderr.contains("rnnc::io"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

// ---- Syntax ----

diag!(
    unexpected_char,
    ["rnnc::syntax::char", "unexpected character '$'"],
    "circuit a {
    var x(0.1) = 0;
    x := $x;
}
"
);

diag!(
    unexpected_char_hash_comment,
    ["rnnc::syntax::char", "comments start with `//`"],
    "circuit a {
    # a shell-style comment
    var x(0.1) = 0;
    x := 1;
}
"
);

diag!(
    unexpected_char_multibyte,
    ["rnnc::syntax::char", "unexpected character 'λ'"],
    "circuit a {
    var λ(0.1) = 0;
}
"
);

diag!(
    unexpected_token,
    ["rnnc::syntax::unexpected", "unexpected number `2`"],
    "circuit a {
    var x(0.1) = 0;
    x := 1 2;
}
"
);

diag!(
    unexpected_token_define_in_decl,
    ["rnnc::syntax::unexpected", "declarations use `=`"],
    "circuit a {
    var x(0.1) := 0;
    x := 1;
}
"
);

diag!(
    unexpected_token_assign_in_equation,
    ["rnnc::syntax::unexpected", "equations `:=`"],
    "circuit a {
    var x(0.1) = 0;
    x = 1;
}
"
);

diag!(
    statement_outside_circuit,
    ["rnnc::syntax::unexpected", "go inside a `circuit NAME"],
    // LR error recovery resumes inside the previous circuit; what it would report after this
    // (an unexpected `circuit`, a missing `}`) is not a real error.
    not ["rnnc::syntax::eof", "unexpected `circuit`"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
}
var y(0.1) = 0;

circuit b {
    var z(0.1) = 0;
    z := 1;
}
"
);

diag!(
    extra_closing_brace,
    ["rnnc::syntax::unexpected", "is there one `}` too many?"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
}
}
"
);

diag!(
    unexpected_token_after_circuit,
    ["rnnc::syntax::unexpected"],
    not["rnnc::syntax::eof"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
}
var y(0.1) = 0;
"
);

diag!(
    missing_semicolon,
    ["rnnc::syntax::unexpected", "expected"],
    "circuit a {
    var x(0.1) = 0
    x := 1;
}
"
);

diag!(
    unexpected_eof,
    ["rnnc::syntax::eof", "is a `}` or `;` missing?"],
    "circuit a {
    var x(0.1) = 0;
    x := 1;
"
);

diag!(
    unexpected_eof_in_expression,
    // No newline at the end: the marker must still be shown.
    ["rnnc::syntax::eof", "the file ends here"],
    "circuit a {
    var x(0.1) = 0;
    x := (1 +"
);

diag!(
    number_out_of_range,
    ["rnnc::syntax::number", "number `1e999` is out of range"],
    "circuit a {
    var x(0.1) = 0;
    x := 1e999 * x;
}
"
);

#[test]
fn too_deep_nesting() {
    // 1,001 nested calls, `tanh(tanh(...(x)...))`, 10 per line.
    let calls = vec!["tanh("; 1001];
    let open = calls.chunks(10).map(|c| c.concat()).collect::<Vec<_>>().join("\n        ");
    let src = format!("circuit deep {{\n    var x(0.1) = 0;\n    x := {open}x{};\n}}\n", ")".repeat(1001));
    let stderr = check("too_deep_nesting", &src);
    assert!(stderr.contains("rnnc::syntax::too_deep"), "{stderr}");
    assert!(stderr.contains("too_deep_nesting.rnn:3:10"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn long_flat_sums_are_not_too_deep() {
    // 5,000 terms, `+` and `-` mixed, each a product: a chain, not a nesting.
    let terms: Vec<String> = (0..5000).map(|i| format!("{}.5 * x", i % 10)).collect();
    let src = format!("circuit wide {{\n    var x(0.1) = 0;\n    x := {} - x;\n}}\n", terms.join(" + "));
    let dir = dir_for("long_flat_sums_are_not_too_deep");
    std::fs::write(dir.join("wide.rnn"), src).unwrap();
    let out = rnnc_in(&dir, &["check", "wide.rnn"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn error_on_a_long_line_shows_a_window_with_ellipses() {
    // One mistake in the middle of a 2,000-term sum on one 28 kB line.
    let mut terms = vec!["0.0005 * y1".to_string(); 2000];
    terms[1000] = "0.0005 * y9".to_string();
    let src = format!(
        "circuit wide {{\n    var y1(0.1) = 1.0;\n    var s(0) = 0;\n    y1 := 0.0;\n    s := {};\n}}\n",
        terms.join(" + ")
    );
    assert!(src.len() > 28_000);
    let stderr = check("error_on_a_long_line_shows_a_window_with_ellipses", &src);
    assert!(stderr.contains("rnnc::unknown_name"), "{stderr}");
    let line = stderr.lines().find(|l| l.contains("y9 +")).expect("the source line");
    assert!(line.starts_with(" 5 │ …"), "no ellipsis before the window:\n{stderr}");
    assert!(line.ends_with('…'), "no ellipsis after the window:\n{stderr}");
    assert!(stderr.lines().all(|l| l.chars().count() < 400), "a line of the diagnostic is too long:\n{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn two_labels_far_apart_on_one_long_line_get_a_window_each() {
    // `x` declared twice, at both ends of a 20 kB line.
    let filler: String = (0..1000).map(|i| format!("var f{i}(0.1) = 0; ")).collect();
    let src = format!("circuit a {{ var x(0.1) = 0; {filler}var x(0.2) = 0; }}\n");
    let stderr = check("two_labels_far_apart_on_one_long_line_get_a_window_each", &src);
    assert!(stderr.contains("rnnc::duplicate_name"), "{stderr}");
    assert!(stderr.len() < 3000, "{} bytes:\n{stderr}", stderr.len());
    assert!(stderr.contains("declared again here") && stderr.contains("first declared here"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn error_after_a_byte_order_mark() {
    // The mark is not shown and takes no column: `y` is at 1:34 as an editor shows it.
    let src = "\u{feff}circuit a { var x(0.1) = 0; x := y; }\n";
    let stderr = check("error_after_a_byte_order_mark", src);
    assert!(stderr.contains("error_after_a_byte_order_mark.rnn:1:34"), "{stderr}");
    assert!(!stderr.contains('\u{feff}'), "the mark is shown:\n{stderr}");
    insta::assert_snapshot!(stderr);
}

diag!(
    unknown_name_suggestion_ignores_case_and_separators,
    ["rnnc::unknown_name", "did you mean `y2`?"],
    "circuit a {
    var y1(0.1) = 0;
    var y2(0.1) = 1;
    y1 := Y_2;
    y2 := -1.0 * y1;
}
"
);

#[test]
fn too_deep_parentheses() {
    // 1,001 nested parentheses, 77 per line (13 lines each way).
    let open = "(".repeat(1001);
    let close = ")".repeat(1001);
    let lines = |s: &str| {
        s.as_bytes()
            .chunks(77)
            .map(|c| std::str::from_utf8(c).unwrap().to_string())
            .collect::<Vec<_>>()
            .join("\n        ")
    };
    let src = format!(
        "circuit deep {{\n    var x(0.1) = 0;\n    x := {}\n        1\n        {};\n}}\n",
        lines(&open),
        lines(&close)
    );
    let stderr = check("too_deep_parentheses", &src);
    assert!(stderr.contains("rnnc::syntax::too_deep"), "{stderr}");
    assert!(stderr.contains("too_deep_parentheses.rnn:3:10"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn too_deep_unary_minus() {
    let src = format!("circuit deep {{\n    var x(0.1) = 0;\n    x := {}1;\n}}\n", "-".repeat(1001));
    let stderr = check("too_deep_unary_minus", &src);
    assert!(stderr.contains("rnnc::syntax::too_deep"), "{stderr}");
    assert!(stderr.contains("too_deep_unary_minus.rnn:3:10"), "{stderr}");
    // The source line is 1,000 characters wide: a window of it is shown, the label cut short.
    assert!(stderr.lines().all(|l| l.chars().count() < 300), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn not_utf8() {
    let mut bytes = b"circuit a {\n    var x(0.1) = 0;\n    x := ".to_vec();
    bytes.extend_from_slice(&[0xff, 0xfe]);
    bytes.extend_from_slice(b" 1;\n}\n");
    let stderr = run_bytes("not_utf8", &bytes, "check", &[]);
    assert!(stderr.contains("rnnc::syntax::utf8"), "{stderr}");
    assert!(stderr.contains("not_utf8.rnn:3:10"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn not_utf8_latin1_name() {
    // A Latin-1 `é` (0xE9) inside a name, as an editor with the wrong encoding would save it.
    let bytes = b"circuit caf\xe9 {\n    var x(0.1) = 0;\n    x := 1;\n}\n";
    let stderr = run_bytes("not_utf8_latin1_name", bytes, "check", &[]);
    assert!(stderr.contains("rnnc::syntax::utf8"), "{stderr}");
    assert!(stderr.contains("not_utf8_latin1_name.rnn:1:12"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

// ---- Collecting ----

diag!(
    several_errors_collected,
    [
        "rnnc::unknown_name",
        "rnnc::bad_eps",
        "rnnc::duplicate_equation",
        "rnnc::arity",
        "rnnc::unknown_circuit",
        "rnnc::algebraic_loop",
        "rnnc::param_equation"
    ],
    "circuit many {
    param k = 1;
    var x(-1) = 0;
    var d1(0) = 0;
    var d2(0) = 0;
    inst q = nothere();
    x := y;
    x := 2;
    k := 3;
    d1 := d2 + max(1);
    d2 := d1;
}
"
);

diag!(
    several_errors_in_several_circuits,
    ["rnnc::unknown_name", "rnnc::undeclared_equation"],
    "circuit one {
    var x(0.1) = 0;
    x := nope;
}

circuit two {
    var y(0.1) = 0;
    z := y;
}
"
);

diag!(
    several_syntax_errors_collected,
    ["rnnc::syntax::unexpected"],
    "circuit a {
    var x(0.1) = = 0;
    var y(0.1) 0;
    x := 1 +* 2;
    y := x;
}
"
);

#[test]
fn several_files() {
    let dir = dir_for("several_files");
    std::fs::write(dir.join("good.rnn"), "circuit g { var x(0.1) = 0; x := 1; }\n").unwrap();
    std::fs::write(dir.join("bad1.rnn"), "circuit b { var x(0.1) = 0; x := y; }\n").unwrap();
    std::fs::write(dir.join("bad2.rnn"), "circuit c { var x(0.1) = 0 }\n").unwrap();
    let out = rnnc_in(&dir, &["check", "good.rnn", "bad1.rnn", "bad2.rnn"]);
    let stderr = failure(&out, "several_files");
    assert!(stderr.contains("bad1.rnn:1:34"), "{stderr}");
    assert!(stderr.contains("bad2.rnn:1:"), "{stderr}");
    assert!(!stderr.contains("good.rnn"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn valid_program_is_silent() {
    let dir = dir_for("valid_program_is_silent");
    std::fs::write(
        dir.join("ok.rnn"),
        "@two_way circuit ok {\n    param k = 2;\n    input u = 1;\n    var x(0.1) = 0;\n    \
         inst f = lag(tau = k);\n    f.u := x;\n    x := u * x + f.y;\n}\n",
    )
    .unwrap();
    let out = rnnc_in(&dir, &["check", "ok.rnn"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
}

// ---- Limits ----

/// The last diagnostic of `stderr` (each starts with its `rnnc::` code at the start of a line).
fn last_diagnostic(stderr: &str) -> &str {
    let at = stderr.rfind("\nrnnc::").map_or(0, |i| i + 1);
    &stderr[at..]
}

#[test]
fn too_large_exponential() {
    // Each level instantiates the one below twice: `top` would have 2^40 neurons.
    let mut src = String::from("circuit top {\n    inst t = c40();\n    var y(0.1) = 0;\n    y := t.x;\n}\n\n");
    src.push_str("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..=40 {
        src.push_str(&format!(
            "circuit c{i} {{ inst a = c{p}(); inst b = c{p}(); var x(0.1) = 0; x := a.x + b.x; }}\n",
            p = i - 1
        ));
    }
    let stderr = check("too_large_exponential", &src);
    assert!(stderr.contains("rnnc::too_large"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn too_large_nesting() {
    let n = 1001;
    let mut src = format!("circuit top {{\n    inst s = c{}();\n    var y(0.1) = 0;\n    y := s.x;\n}}\n", n - 1);
    src.push_str("circuit c0 { var x(0.1) = 0; x := 1; }\n");
    for i in 1..n {
        src.push_str(&format!("circuit c{i} {{ inst s = c{}(); var x(0.1) = 0; x := s.x; }}\n", i - 1));
    }
    let stderr = check("too_large_nesting", &src);
    assert!(stderr.contains("nest 1001 levels deep"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn too_many_errors() {
    let body: String = (0..150).map(|i| format!("    var x{i}(0.1) = 0; x{i} := nope{i};\n")).collect();
    let stderr = check("too_many_errors", &format!("circuit a {{\n{body}}}\n"));
    assert_eq!(stderr.matches("rnnc::unknown_name").count(), 100, "{stderr}");
    assert!(stderr.contains("50 more errors are not shown"), "{stderr}");
    insta::assert_snapshot!(last_diagnostic(&stderr));
}

#[test]
fn too_many_syntax_errors() {
    let body = "    x x;\n".repeat(30);
    let stderr = check("too_many_syntax_errors", &format!("circuit a {{\n{body}}}\n"));
    assert_eq!(stderr.matches("rnnc::syntax::unexpected").count(), 20, "{stderr}");
    assert!(stderr.contains("10 more syntax errors are not shown"), "{stderr}");
    insta::assert_snapshot!(last_diagnostic(&stderr));
}

#[test]
fn long_line_is_clipped() {
    // An error in the middle of a 20,000-character line shows a window of the line around it.
    let mut line = String::new();
    for i in 0..400 {
        line.push_str(&format!("x{i} := {i}; "));
    }
    let decls: String = (0..800).map(|i| format!("var x{i}(0.1) = 0; ")).collect();
    let mut tail = String::new();
    for i in 400..800 {
        tail.push_str(&format!("x{i} := {i}; "));
    }
    let src = format!("circuit a {{\n    var zz(0.1) = 0; {decls}\n    {line}zz := oops; {tail}\n}}\n");
    let stderr = check("long_line_is_clipped", &src);
    assert!(stderr.contains("rnnc::unknown_name"), "{stderr}");
    assert!(stderr.len() < 3000, "{} bytes:\n{stderr}", stderr.len());
    insta::assert_snapshot!(stderr);
}

// ---- Arrays ----

diag!(
    array_bad_size,
    ["rnnc::bad_size", "array_bad_size.rnn:3:11"],
    "circuit a {
    param H = 2.5;
    var h[H](1);
    h[i] := 1;
}
"
);

diag!(
    array_index_out_of_range,
    ["rnnc::index_out_of_range", "runs 0 to 3", "array_index_out_of_range.rnn:4:15"],
    "circuit a {
    input x[4];
    output y[4](0);
    y[i] := x[i + 1];
}
"
);

diag!(
    array_not_indexed,
    ["rnnc::array_not_indexed", "sum(j, w[j] * x[j])"],
    "circuit a {
    input x[4];
    output y(0);
    y := x;
}
"
);

diag!(
    array_wrong_index_count,
    ["rnnc::index_count", "2 dimension(s), but 1"],
    "circuit a {
    param w[3, 4] = 1;
    input x[4];
    output y[3](0);
    y[i] := sum(j, 4, w[j] * x[j]);
}
"
);

diag!(
    array_index_of_a_scalar,
    ["rnnc::not_an_array"],
    "circuit a {
    input u;
    output y[2](0);
    y[i] := u[i];
}
"
);

diag!(
    array_sum_range_mismatch,
    ["rnnc::sum_range", "4 and 5"],
    "circuit a {
    param w[5] = 1;
    input x[4];
    output y(0);
    y := sum(j, w[j] * x[j]);
}
"
);

diag!(
    array_sum_range_unknown,
    ["rnnc::sum_range", "sum(j, N, ...)"],
    "circuit a {
    input x[4];
    output y(0);
    y := sum(j, x[j + 1]);
}
"
);

diag!(
    array_equation_for_every_element_twice,
    ["rnnc::duplicate_equation", "y[0]"],
    "circuit a {
    input x[2];
    output y[2](0);
    y[0] := 1;
    y[i] := x[i];
}
"
);

diag!(
    array_index_reads_a_neuron,
    ["rnnc::neuron_in_constant"],
    "circuit a {
    input x[2];
    var k(0);
    k := 1;
    output y(0);
    y := x[k];
}
"
);

diag!(
    array_empty_brackets,
    ["rnnc::syntax::unexpected", "array_empty_brackets.rnn:2:11", "a single neuron has no brackets"],
    "circuit a {
    var h[](1);
    h := 0;
}
"
);

diag!(
    array_too_large,
    ["rnnc::array_too_large"],
    "circuit a {
    var h[100000, 100000](1);
}
"
);

#[test]
fn a_size_param_cannot_be_set_at_run_time() {
    let dir = dir_for("a_size_param_cannot_be_set_at_run_time");
    std::fs::write(
        dir.join("a.rnn"),
        "circuit a {\n    param N = 3;\n    input x[N];\n    output y(0);\n    y := sum(j, x[j]);\n}\n",
    )
    .expect("program");
    let out = rnnc_in(&dir, &["run", "a.rnn", "--set", "N=4"]);
    let stderr = failure(&out, "set N");
    assert!(stderr.contains("rnnc::fixed_param") && stderr.contains("a.rnn:2:11"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

/// `rnnc run NAME.rnn --weights w.npz` with the weights file of `tensors`; stderr (exit code 1).
fn run_weights(name: &str, src: &str, tensors: &[rnnc::weights::Tensor]) -> String {
    let dir = dir_for(name);
    let file = format!("{name}.rnn");
    std::fs::write(dir.join(&file), src).expect("cannot write the test program");
    std::fs::write(dir.join("w.npz"), rnnc::weights::write_npz(tensors).expect("npz")).expect("cannot write w.npz");
    failure(&rnnc_in(&dir, &["run", &file, "--weights", "w.npz"]), name)
}

#[test]
fn weights_shape_mismatch() {
    let src = "circuit a {
    param gain = 2;
    var x(0.1) = 0;
    x := gain;
}
";
    let t = rnnc::weights::Tensor { name: "gain".into(), shape: vec![2, 3], data: vec![0.0; 6] };
    let stderr = run_weights("weights_shape_mismatch", src, &[t]);
    assert!(stderr.contains("rnnc::weights") && stderr.contains("declared here, a scalar"), "{stderr}");
    insta::assert_snapshot!(stderr);
}

#[test]
fn weights_unknown_name() {
    let src = "circuit a {
    param gain = 2;
    var x(0.1) = 0;
    x := gain;
}
";
    let t = rnnc::weights::Tensor { name: "gian".into(), shape: vec![], data: vec![1.0] };
    let stderr = run_weights("weights_unknown_name", src, &[t]);
    assert!(stderr.contains("did you mean `gain`?"), "{stderr}");
    insta::assert_snapshot!(stderr);
}
