//! `rnnc repl`: driven through a pipe (a script on stdin), through a pseudo-terminal (the line
//! editor, with rexpect), and through the library's `Session`.

mod common;

use common::{Csv, remove_temp, rnnc, write_temp};
use rnnc::repl::{Session, Status};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn sin_path() -> String {
    format!("{}/circuits/paper/sin.rnn", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `rnnc repl ARGS` with `script` on stdin.
fn repl(args: &[&str], script: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .arg("repl")
        .args(args)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start rnnc");
    child.stdin.take().expect("stdin").write_all(script.as_bytes()).expect("cannot write the script");
    child.wait_with_output().expect("rnnc did not finish")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn is_braille(c: char) -> bool {
    ('\u{2801}'..='\u{28ff}').contains(&c)
}

/// A fresh directory for a test's files.
fn temp_dir(tag: &str) -> PathBuf {
    write_temp(tag, "").parent().expect("a directory").to_path_buf()
}

// ---------------------------------------------------------------------------------------------
// Through a pipe.

/// The session of the issue: load the paper's `sin`, plot it, change eps, hit an error, recover,
/// save CSV.
#[test]
fn pipe_sin_session() {
    let dir = temp_dir("pipe_sin");
    let first = dir.join("first.csv");
    let second = dir.join("second.csv");
    let script = format!(
        ":load {sin}\n:run 1\n:plot y1 y2\n:csv {first}\n:info y1\nvar y1(0.2) = 0.0;\n:run 1\n\
         y2 := -1.0 * y1 + 1.0 * y3;\n:run 1\ny2 := -1.0 * y1 + 1.0 * y2;\n:run 1\n:csv {second}\n:info y1\n",
        sin = sin_path(),
        first = first.display(),
        second = second.display()
    );
    let o = repl(&[], &script);
    let (out, err) = text(&o);
    // An error happened (and was recovered from): a script's exit status says so.
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(out.contains("loaded") && out.contains("circuit `sin`: 2 neurons"), "{out}");
    assert!(out.contains("t = 1: y1 = -0.544021, y2 = -0.839072"), "{out}");
    // The plot: braille, axes, legend.
    assert!(out.chars().any(is_braille), "{out}");
    assert!(out.contains("1.0 ┤") && out.contains("-1.0 ┤") && out.contains('└'), "{out}");
    assert!(out.contains("* y1 [") && out.contains("+ y2 ["), "{out}");
    // :info before the change.
    assert!(out.contains("y1: var, delayed (eps > 0)") && out.contains("equation  y1 := 1.0 * y1 + 1.0 * y2"), "{out}");
    assert!(out.contains("read by   y1, y2"), "{out}");
    // After eps = 0.2 for y1.
    assert!(out.contains("t = 1: y1 = 0.501241, y2 = 0.705348"), "{out}");
    // The typo: a diagnostic pointing into the typed line (line 8 of the script).
    assert!(err.contains("rnnc::unknown_name") && err.contains("unknown name `y3`"), "{err}");
    assert!(err.contains("<repl:8>:1:25"), "{err}");
    assert!(err.contains("1 │ y2 := -1.0 * y1 + 1.0 * y3;"), "{err}");
    assert!(err.contains("cannot run until the errors above are fixed"), "{err}");
    // Recovered: the run after the fix happened (the same values as before the typo).
    assert_eq!(out.matches("t = 1: y1 = 0.501241, y2 = 0.705348").count(), 2, "{out}");
    assert!(out.contains("eps       0.2"), "{out}");
    // The first CSV is exactly what `rnnc run` writes.
    let run = rnnc(&["run", &sin_path(), "--duration", "1"]);
    assert_eq!(std::fs::read_to_string(&first).expect("first csv"), String::from_utf8_lossy(&run.stdout));
    let csv = Csv::parse(&std::fs::read_to_string(&second).expect("second csv"));
    assert_eq!(csv.header, ["t", "y1", "y2"]);
    assert_eq!(csv.rows.len(), 1001);
    assert_eq!(csv.rows[0], [0.0, 0.0, 1.0]);
    let last = &csv.rows[1000];
    assert_eq!(last[0], 1.0);
    assert!((last[1] - 0.501241).abs() < 1e-6 && (last[2] - 0.705348).abs() < 1e-6, "{last:?}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_clean_script_exits_zero_and_prints_only_results() {
    let o = repl(&[&sin_path()], ":run 0.5 0.001 0.25\n:quit\n:run 1\n");
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(err.is_empty(), "{err}");
    assert!(out.contains("3 samples of 2 neurons"), "{out}");
    // Nothing after :quit ran; no prompt, no echo.
    assert_eq!(out.matches("ran `sin`").count(), 1, "{out}");
    assert!(!out.contains("sin>") && !out.contains(":run"), "{out}");
}

#[test]
fn statements_build_a_circuit_from_nothing() {
    let script = "var x(1) = 0;\nx := 1.0 * x + 1.0\n:run 2 0.001 1\nparam k = 3;\nvar y(0) ;\ny := k * x;\n\
                  :run 2 0.001 1\n:set k=0.5\n:info k\n:info y\n";
    let o = repl(&[], script);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(out.contains("ran `main` to t = 2"), "{out}");
    assert!(out.contains("t = 2: x = 2\n"), "{out}");
    assert!(out.contains("x = 2, y = 6"), "{out}");
    assert!(out.contains("re-ran `:run 2 0.001 1` with k = 0.5 (rebound, no recompile)"), "{out}");
    assert!(out.contains("x = 2, y = 1"), "{out}");
    assert!(out.contains("k: param = 0.5 (set with `:set`)") && out.contains("used by   y (equation)"), "{out}");
    assert!(out.contains("y: var, dead (eps = 0)") && out.contains("reads     x"), "{out}");
}

#[test]
fn a_multi_line_block_replaces_the_circuit() {
    let script = "circuit osc {\n  param eps = 0.1;\n  var y1(eps) = 0.0;\n  var y2(eps) = 1.0;\n\
                  y1 := 1.0 * y1 + 1.0 * y2;\n  y2 := -1.0 * y1 +\n    1.0 * y2;\n}\n:run 1\n:set eps=0.2\n:use\n";
    let o = repl(&[], script);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(out.contains("circuit `osc`: 2 neurons (2 delayed, 0 dead, 0 inputs), 1 param (current)"), "{out}");
    assert!(out.contains("y1 = -0.544021"), "{out}");
    // eps = 0.2: y1 = sin(5 t).
    assert!(out.contains("with eps = 0.2 (rebound, no recompile)") && out.contains("y1 = -0.958924"), "{out}");
    // The empty `main` the session started with is gone.
    assert!(out.contains("circuits: osc (current)"), "{out}");
}

#[test]
fn errors_never_end_the_session() {
    let script = ":load /no/such/file.rnn\nvar y(0.1 = 0;\n:frobnicate\n:run\n:plot\n:set y=1\nvar y(1) = 2;\n:run 0\n";
    let o = repl(&[], script);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("rnnc::io") && err.contains("cannot read `/no/such/file.rnn`"), "{err}");
    assert!(err.contains("rnnc::syntax::unexpected") && err.contains("<repl:2>:1:11"), "{err}");
    assert!(err.contains("unknown command `:frobnicate`"), "{err}");
    assert!(err.contains("`:run` needs the end time T"), "{err}");
    assert!(err.contains("nothing has run yet"), "{err}");
    assert!(err.contains(":set y: the circuit has no param or neuron `y`"), "{err}");
    // And still alive at the end.
    assert!(out.contains("t = 0: y = 2"), "{out}");
}

#[test]
fn an_unfinished_block_at_the_end_is_reported() {
    let o = repl(&[], "circuit c {\n var y(1) = 0;\n");
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("rnnc::syntax::eof") && err.contains("<repl:1>"), "{err}");
}

#[test]
fn set_bad_values_are_refused_and_forgotten() {
    let script =
        "param tau = 0.5;\nvar y(tau) = 0;\ny := 1;\n:run 1 0.001 1\n:set tau=0\n:set tau=-1\n:set\n:run 1 0.001 1\n";
    let o = repl(&[], script);
    let (out, err) = text(&o);
    assert!(err.contains("rnnc::bind") && err.contains("would change between dead"), "{err}");
    assert!(err.contains("rnnc::bind") && err.contains("eps = -1"), "{err}");
    assert!(out.contains("no values set"), "{out}");
    assert_eq!(out.matches("y = 0.864665").count(), 2, "{out}");
}

#[test]
fn graph_check_show_save_del_undo() {
    let dir = temp_dir("graph");
    let saved = dir.join("saved.rnn");
    let script =
        format!(":load {}\n:graph\n:check\n:del y2\n:check\n:undo\n:show\n:save {}\n", sin_path(), saved.display());
    let o = repl(&[], &script);
    let (out, err) = text(&o);
    assert!(out.contains("digraph \"sin\" {"), "{out}");
    assert!(out.contains("ok: 1 circuit; current `sin`: 2 neurons"), "{out}");
    assert!(out.contains("removed the declaration of `y2`, the equation of `y2`"), "{out}");
    assert!(err.contains("unknown name `y2`") && err.contains("sin.rnn:6:24"), "{err}");
    assert!(out.contains("undone"), "{out}");
    assert!(out.contains("circuit sin {\n    var y1(0.1) = 0.0;\n    var y2(0.1) = 1.0;"), "{out}");
    let back = rnnc(&["run", saved.to_str().expect("utf-8 path"), "--duration", "1"]);
    let orig = rnnc(&["run", &sin_path(), "--duration", "1"]);
    assert_eq!(back.stdout, orig.stdout);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn load_use_new_and_reload() {
    let file = write_temp(
        "two.rnn",
        "circuit smooth {\n param tau = 0.2;\n input u;\n output y(tau) = 0;\n y := u;\n}\n\
         circuit main {\n inst f = smooth(tau = 0.05);\n f.u := 1;\n}\n",
    );
    let script = format!(
        ":load {}\n:run 0.1 0.001 0.1\n:use smooth\n:set u=2\n:run 0.1 0.001 0.1\n:use nope\n:new scratch\n:use\n:reload\n:use\n",
        file.display()
    );
    let o = repl(&[], &script);
    let (out, err) = text(&o);
    assert!(out.contains("loaded") && out.contains("`smooth`, `main`"), "{out}");
    assert!(out.contains("circuit `main`: 2 neurons"), "{out}");
    assert!(out.contains("f.u = 1, f.y = 0.864665"), "{out}");
    assert!(out.contains("circuit `smooth`: 2 neurons (1 delayed, 0 dead, 1 input), 1 param"), "{out}");
    assert!(out.contains("u = 2, y = 0.786939"), "{out}");
    assert!(err.contains("no circuit `nope` in this session"), "{err}");
    assert!(out.contains("new empty circuit `scratch`"), "{out}");
    assert!(out.contains("circuits: smooth, main, scratch (current)"), "{out}");
    // :reload keeps the current circuit.
    assert!(out.matches("circuits: smooth, main, scratch (current)").count() == 2, "{out}");
    remove_temp(&file);
}

// ---------------------------------------------------------------------------------------------
// Through the library API.

#[test]
fn session_api_results_and_prompt() {
    let mut s = Session::new(false);
    assert_eq!(s.prompt(), "main> ");
    assert_eq!(s.eval_line("circuit c {").status, Status::More);
    assert_eq!(s.prompt(), "    | ");
    assert_eq!(s.eval_line("var y(0.5) = 0; y := 1;").status, Status::More);
    let out = s.eval_line("}");
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    assert_eq!(s.current(), "c");
    assert_eq!(s.prompt(), "c> ");
    let out = s.eval_line(":run 1 0.001 0.5");
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    let t = s.result().expect("a result");
    assert_eq!(t.names, ["y"]);
    assert_eq!(t.t, [0.0, 0.5, 1.0]);
    assert!((t.row(2)[0] - (1.0 - (-2.0f64).exp())).abs() < 1e-9);
    assert!(s.words().contains(&"y".to_string()) && s.words().contains(&"tanh".to_string()));
    assert_eq!(s.eval_line(":q").status, Status::Quit);
}

#[test]
fn session_weights_set_params_like_set_and_rerun() {
    use rnnc::weights::{Tensor, write_npz};
    let path = write_temp("w.npz", "");
    let t = Tensor { name: "gain".into(), shape: vec![1], data: vec![3.0] };
    std::fs::write(&path, write_npz(&[t]).unwrap()).unwrap();
    let mut s = Session::new(false);
    for l in ["param gain = 1;", "var y(0) = 0;", "y := gain;", ":run 0"] {
        let out = s.eval_line(l);
        assert_eq!(out.status, Status::Ok, "{l}: {}", out.diags);
    }
    let out = s.eval_line(&format!(":weights {}", path.display()));
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
    assert!(out.text.contains("y = 3"), "{}", out.text);
    assert!(s.eval_line(":weights").text.contains("weights from"));
    // `:set` applies after the file.
    assert!(s.eval_line(":set gain=5").text.contains("y = 5"));
    s.eval_line(":unset");
    assert!(s.eval_line(":weights off").text.contains("dropped"));
    assert!(s.eval_line(":run 0").text.contains("y = 1"));
    // A file that does not fit is refused, and the session keeps going.
    let bad = Tensor { name: "gian".into(), shape: vec![], data: vec![1.0] };
    std::fs::write(&path, write_npz(&[bad]).unwrap()).unwrap();
    let out = s.eval_line(&format!(":weights {}", path.display()));
    assert_eq!(out.status, Status::Failed);
    assert!(out.diags.contains("did you mean `gain`?"), "{}", out.diags);
    let out = s.eval_line(":weights /nonexistent/w.npz");
    assert_eq!(out.status, Status::Failed);
    assert!(out.diags.contains("cannot read the weights file"), "{}", out.diags);
    remove_temp(&path);
}

#[test]
fn session_redefining_keeps_the_order_and_marks_results_stale() {
    let mut s = Session::new(false);
    for l in ["var a(1) = 1;", "var b(1) = 2;", ":run 0", "var a(1) = 3;", ":plot"] {
        let out = s.eval_line(l);
        assert_eq!(out.status, Status::Ok, "{l}: {}", out.diags);
        if l == ":plot" {
            assert!(out.diags.contains("from before the last change"), "{}", out.diags);
        }
    }
    let out = s.eval_line(":run 0");
    assert!(out.text.contains("t = 0: a = 3, b = 2"), "{}", out.text);
}

#[test]
fn session_reuses_the_jit_when_only_runtime_data_changed() {
    let mut s = Session::new(false);
    let run = |s: &mut Session| {
        let out = s.eval_line(":run 0.1");
        assert_eq!(out.status, Status::Ok, "{}", out.diags);
        out.text.contains("JIT compile")
    };
    assert_eq!(s.eval_line(&format!(":load {}", sin_path())).status, Status::Ok);
    assert!(run(&mut s), "the first run compiles");
    assert!(!run(&mut s), "a second run does not");
    assert_eq!(s.eval_line("var y1(0.2) = 0.5;").status, Status::Ok);
    assert!(!run(&mut s), "another eps and init: rebound");
    assert_eq!(s.eval_line("y1 := 1.0 * y1 + 2.0 * y2;").status, Status::Ok);
    assert!(run(&mut s), "another equation: recompiled");
    // An error in between keeps the compiled code for when it is fixed.
    assert_eq!(s.eval_line("y1 := 1.0 * y1 + 2.0 * nope;").status, Status::Failed);
    assert_eq!(s.eval_line("y1 := 1.0 * y1 + 2.0 * y2;").status, Status::Ok);
    assert!(!run(&mut s), "the same code as before the error");
}

/// A rebound JIT computes what a fresh one computes.
#[test]
fn session_rebound_results_match_a_fresh_session() {
    let src = |eps: &str, init: &str, tau: &str| {
        format!(
            "circuit c {{\n param k = 2;\n input u = 0.5;\n inst osc = sine(omega = 10);\n inst f = lag(tau = {tau});\n\
             f.u := osc.y1 + u;\n var x({eps}) = {init};\n var d(0);\n d := tanh(k * x) + f.y;\n\
             x := 1.0 * x - 0.5 * d;\n}}\n"
        )
    };
    let csv = |s: &mut Session| {
        let out = s.eval_line(":run 1 0.001 0.1");
        assert_eq!(out.status, Status::Ok, "{}", out.diags);
        let t = s.result().expect("a result");
        (t.csv(&(0..t.names.len()).collect::<Vec<_>>()), out.text.contains("JIT compile"))
    };
    let mut a = Session::new(false);
    assert_eq!(a.eval_line(&src("0.3", "1", "0.1")).status, Status::Ok);
    let _ = csv(&mut a);
    // Only runtime data changes: another eps, initial value and instance argument.
    assert_eq!(a.eval_line("var x(0.7) = -2;").status, Status::Ok);
    assert_eq!(a.eval_line("inst f = lag(tau = 0.25);").status, Status::Ok);
    assert_eq!(a.eval_line(":set k=3 u=1.5").status, Status::Ok);
    let (rebound, compiled) = csv(&mut a);
    assert!(!compiled, "the code did not change");
    let mut b = Session::new(false);
    assert_eq!(b.eval_line(&src("0.7", "-2", "0.25")).status, Status::Ok);
    assert_eq!(b.eval_line(":set k=3 u=1.5").status, Status::Ok);
    assert_eq!(rebound, csv(&mut b).0);
}

#[test]
fn session_errors_point_at_the_typed_line() {
    let mut s = Session::new(false);
    let _ = s.eval_line("var x(1) = 0;");
    let out = s.eval_line("x := tanh(x, x);");
    assert_eq!(out.status, Status::Failed);
    assert!(out.diags.contains("rnnc::arity") && out.diags.contains("<repl:2>:1:6"), "{}", out.diags);
    // The same error is not shown again on the next line, only counted.
    let out = s.eval_line("var z(1) = 0;");
    assert_eq!(out.status, Status::Failed);
    assert!(out.diags.contains("1 earlier error remains"), "{}", out.diags);
    let out = s.eval_line(":check");
    assert!(out.diags.contains("rnnc::arity"), "{}", out.diags);
    let out = s.eval_line(":undo");
    assert!(out.diags.contains("1 earlier error remains"), "{}", out.diags);
    let out = s.eval_line(":undo");
    assert_eq!(out.status, Status::Ok, "{}", out.diags);
}

// ---------------------------------------------------------------------------------------------
// Through a pseudo-terminal.

mod pty {
    use super::*;
    use rexpect::session::{PtySession, spawn_command};

    /// rexpect reads bytes as Latin-1 characters: put the UTF-8 back together.
    fn utf8(s: &str) -> String {
        let bytes: Vec<u8> = s.chars().map(|c| c as u32 as u8).collect();
        String::from_utf8_lossy(&bytes).into_owned()
    }

    fn send(p: &mut PtySession, s: &str) {
        p.send(s).expect("send");
        p.flush().expect("flush");
    }

    /// Ctrl-D at the prompt ends the session. A Ctrl-D that reaches the terminal while the editor is
    /// between lines (cooked mode, on a loaded machine) is eaten by the line discipline, so press it
    /// again until the process has gone; a REPL that ignores Ctrl-D still fails after ten presses.
    fn ctrl_d_leaves(p: &mut PtySession) {
        use rexpect::process::WaitStatus;
        for _ in 0..10 {
            std::thread::sleep(std::time::Duration::from_millis(200));
            p.send_control('d').expect("Ctrl-D");
            for _ in 0..20 {
                std::thread::sleep(std::time::Duration::from_millis(100));
                if !matches!(p.process().status(), Some(WaitStatus::StillAlive)) {
                    p.exp_eof().expect("Ctrl-D leaves");
                    return;
                }
            }
        }
        panic!("Ctrl-D did not end the session");
    }

    fn spawn(state: &Path, timeout_ms: u64) -> PtySession {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_rnnc"));
        cmd.arg("repl")
            .env("NO_COLOR", "1")
            .env("TERM", "xterm")
            .env("XDG_STATE_HOME", state)
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        spawn_command(cmd, Some(timeout_ms)).expect("cannot start rnnc in a pty")
    }

    #[test]
    fn sin_session_in_a_terminal() {
        let dir = temp_dir("pty_sin");
        let csv = dir.join("sin.csv");
        let mut p = spawn(&dir, 20_000);
        p.exp_string("`:help` lists the commands").expect("banner");
        p.exp_string("main> ").expect("first prompt");
        p.send_line(":load circuits/paper/sin.rnn").expect("send");
        p.exp_string("2 neurons (2 delayed").expect("loaded");
        p.exp_string("sin> ").expect("prompt names the circuit");
        p.send_line(":run 1").expect("send");
        p.exp_string("y1 = -0.544021, y2 = -0.839072").expect("ran");
        p.send_line(":plot y1 y2").expect("send");
        let (before, _) = p.exp_regex(r"\* y1 \[[^\]]*\]\s+\+ y2 \[").expect("a legend");
        let before = utf8(&before);
        assert!(before.chars().any(is_braille), "{before}");
        assert!(before.contains("┤") && before.contains('└'), "{before}");
        // Change eps by redefining the declaration.
        p.send_line("var y1(0.2) = 0.0;").expect("send");
        p.send_line(":run 1").expect("send");
        p.exp_string("y1 = 0.501241, y2 = 0.705348").expect("ran with eps 0.2");
        // A typo: the diagnostic, then the session goes on.
        p.send_line("y2 := -1.0 * y1 + 1.0 * y3;").expect("send");
        p.exp_string("unknown name `y3`").expect("diagnostic");
        p.exp_string("<repl:").expect("points at the typed line");
        p.send_line("y2 := -1.0 * y1 + 1.0 * y2;").expect("send");
        p.send_line(":run 1").expect("send");
        p.exp_string("1001 samples of 2 neurons").expect("recovered");
        p.send_line(&format!(":csv {}", csv.display())).expect("send");
        p.exp_string("wrote 1001 rows").expect("csv");
        p.send_line(":info y1").expect("send");
        p.exp_string("eps       0.2").expect("info");
        p.exp_string("read by   y1, y2").expect("info readers");
        // A multi-line block through the editor.
        p.send_line("circuit relax {").expect("send");
        p.send_line("var y(0.5) = 0;").expect("send");
        p.send_line("y := 1; }").expect("send");
        p.exp_string("circuit `relax`: 1 neuron").expect("block");
        p.exp_string("relax> ").expect("prompt follows the circuit");
        ctrl_d_leaves(&mut p);
        let data = Csv::parse(&std::fs::read_to_string(&csv).expect("the CSV"));
        assert_eq!(data.header, ["t", "y1", "y2"]);
        assert_eq!(data.rows.len(), 1001);
        let history = std::fs::read_to_string(dir.join("rnnc").join("history")).expect("history kept");
        assert!(history.contains(":plot y1 y2") && history.contains("var y1(0.2) = 0.0;"), "{history}");
        // The next session starts with that history: Up brings back the last input, the block.
        let mut p = spawn(&dir, 20_000);
        p.exp_string("main> ").expect("first prompt");
        send(&mut p, "\x1b[A");
        std::thread::sleep(std::time::Duration::from_millis(200));
        send(&mut p, "\r");
        p.exp_string("circuit `relax`: 1 neuron").expect("the block again, from the history");
        ctrl_d_leaves(&mut p);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn ctrl_c_cancels_a_run_and_the_session_goes_on() {
        let dir = temp_dir("pty_ctrlc");
        let mut p = spawn(&dir, 5_000);
        p.exp_string("main> ").expect("first prompt");
        p.send_line(":load circuits/paper/sin.rnn").expect("send");
        p.exp_string("sin> ").expect("loaded");
        // 1e9 steps: far too long to finish.
        p.send_line(":run 1000000 0.001 100").expect("send");
        // A Ctrl-C that reaches the editor before the run starts is taken as a key, not a signal:
        // try again until the run is cancelled.
        let mut cancelled = false;
        for _ in 0..6 {
            std::thread::sleep(std::time::Duration::from_millis(300));
            p.send_control('c').expect("Ctrl-C");
            if p.exp_string("cancelled at t = ").is_ok() {
                cancelled = true;
                break;
            }
        }
        assert!(cancelled, "Ctrl-C did not stop the run");
        p.exp_string("sin> ").expect("back at the prompt");
        p.send_line(":run 1").expect("send");
        p.exp_string("1001 samples of 2 neurons").expect("runs again");
        // Ctrl-C at the prompt clears the line and does not leave.
        send(&mut p, "var broken(");
        p.send_control('c').expect("Ctrl-C");
        // (rustyline drops what was typed ahead of a Ctrl-C: type on after the new prompt.)
        std::thread::sleep(std::time::Duration::from_millis(300));
        p.send_line(":info y2").expect("send");
        p.exp_string("y2: var, delayed").expect("still alive");
        p.send_line(":quit").expect("send");
        p.exp_eof().expect(":quit leaves");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn completion_of_commands_and_names() {
        let dir = temp_dir("pty_complete");
        let mut p = spawn(&dir, 20_000);
        p.exp_string("main> ").expect("first prompt");
        p.send_line(":load circuits/paper/sin.rnn").expect("send");
        p.exp_string("sin> ").expect("loaded");
        // `:inf<Tab>` completes to `:info`, `y<Tab>` lists y1 and y2, `y2<Enter>` then runs it.
        send(&mut p, ":inf\t");
        p.exp_string(":info").expect("completed the command");
        send(&mut p, " y\t\t");
        p.exp_regex("y1\\s+y2").expect("listed the names");
        send(&mut p, "2\r");
        p.exp_string("y2: var, delayed").expect("ran the completed line");
        ctrl_d_leaves(&mut p);
        let _ = std::fs::remove_dir_all(dir);
    }
}
