//! The front ends: a line editor (rustyline) on a terminal, plain line reading otherwise, and
//! the Ctrl-C handler. Both hand every line to [`Session::eval_line`] and print its [`Output`]:
//! results on stdout, diagnostics on stderr.

use super::command;
use super::output::{Interrupt, Output, Status};
use super::session::Session;
use super::store;
use rustyline::completion::{Completer, FilenameCompleter, Pair};
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::history::FileHistory;
use rustyline::validate::{ValidationContext, ValidationResult, Validator};
use rustyline::{CompletionType, Config, Context, Editor, Helper};
use std::cell::RefCell;
use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

/// Runs the REPL on the process's stdin and stdout. True unless a line of a non-interactive
/// session failed.
pub fn main(file: Option<&Path>) -> bool {
    let interactive = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let color =
        std::io::stdout().is_terminal() && std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let session = Session::new(color);
    install_ctrlc(session.interrupt(), interactive);
    if interactive {
        match tty(session, file) {
            Ok(()) => true,
            Err(e) => {
                eprintln!("error: the line editor failed: {e}");
                false
            }
        }
    } else {
        plain(session, file)
    }
}

/// Ctrl-C stops a running simulation. With no simulation running, it ends a non-interactive
/// session (on a terminal, the line editor reads Ctrl-C itself and clears the line).
fn install_ctrlc(interrupt: Arc<Interrupt>, interactive: bool) {
    // A second REPL in one process (only tests do that) keeps the first handler.
    let _ = ctrlc::set_handler(move || {
        if !interrupt.request() && !interactive {
            std::process::exit(130);
        }
    });
}

fn show(out: &Output) {
    if !out.diags.is_empty() {
        let mut e = std::io::stderr().lock();
        let _ = e.write_all(out.diags.as_bytes());
        let _ = e.flush();
    }
    if !out.text.is_empty() {
        let mut o = std::io::stdout().lock();
        let _ = o.write_all(out.text.as_bytes());
        let _ = o.flush();
    }
}

fn load_arg(file: Option<&Path>) -> Option<String> {
    file.map(|f| format!(":load {}", f.display()))
}

/// Lines from a pipe or a file: no prompt (unless stdin is a terminal), no echo.
fn plain(mut session: Session, file: Option<&Path>) -> bool {
    let mut failed = false;
    if let Some(cmd) = load_arg(file) {
        let out = session.eval_line(&cmd);
        show(&out);
        failed |= out.status == Status::Failed;
    }
    let prompt = std::io::stdin().is_terminal();
    let mut stdin = std::io::stdin().lock();
    let mut buf = Vec::new();
    loop {
        if prompt {
            eprint!("{}", session.prompt());
        }
        buf.clear();
        match stdin.read_until(b'\n', &mut buf) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                eprintln!("error: cannot read the input: {e}");
                return false;
            }
        }
        let line = String::from_utf8_lossy(&buf);
        let out = session.eval_line(line.trim_end_matches(['\n', '\r']));
        show(&out);
        match out.status {
            Status::Failed => failed = true,
            Status::Quit => return !failed,
            _ => {}
        }
    }
    let out = session.finish();
    show(&out);
    !(failed || out.status == Status::Failed)
}

/// Where the history is kept: `$XDG_STATE_HOME/rnnc/history`, else `~/.rnnc_history`.
pub fn history_path() -> Option<PathBuf> {
    let nonempty = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    if let Some(state) = nonempty("XDG_STATE_HOME") {
        return Some(PathBuf::from(state).join("rnnc").join("history"));
    }
    nonempty("HOME").map(|h| PathBuf::from(h).join(".rnnc_history"))
}

/// Completion, multi-line input: what rustyline asks of the REPL.
struct ReplHelper {
    words: Rc<RefCell<Vec<String>>>,
    circuits: Rc<RefCell<Vec<String>>>,
    files: FilenameCompleter,
}

fn candidates<'a>(prefix: &str, words: impl IntoIterator<Item = &'a str>) -> Vec<Pair> {
    words
        .into_iter()
        .filter(|w| w.starts_with(prefix))
        .map(|w| Pair { display: w.to_string(), replacement: w.to_string() })
        .collect()
}

impl Completer for ReplHelper {
    type Candidate = Pair;

    fn complete(&self, line: &str, pos: usize, ctx: &Context<'_>) -> rustyline::Result<(usize, Vec<Pair>)> {
        let before = &line[..pos];
        let word_start = before
            .char_indices()
            .rev()
            .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '.'))
            .map_or(0, |(i, c)| i + c.len_utf8());
        let word = &before[word_start..];
        if store::is_command(before) {
            let body = before.trim_start();
            let colon = before.len() - body.len();
            if !body.contains(char::is_whitespace) {
                let names: Vec<String> = command::names().map(|n| format!(":{n}")).collect();
                return Ok((colon, candidates(body, names.iter().map(String::as_str))));
            }
            let (name, _) = command::split(body);
            match command::lookup(name) {
                Ok(command::Cmd::Load | command::Cmd::Csv | command::Cmd::Save | command::Cmd::Graph) => {
                    return self.files.complete(line, pos, ctx);
                }
                Ok(command::Cmd::Use | command::Cmd::Show) => {
                    let c = self.circuits.borrow();
                    return Ok((word_start, candidates(word, c.iter().map(String::as_str))));
                }
                _ => {}
            }
        }
        if word.is_empty() {
            return Ok((pos, Vec::new()));
        }
        let w = self.words.borrow();
        Ok((word_start, candidates(word, w.iter().map(String::as_str))))
    }
}

impl Hinter for ReplHelper {
    type Hint = String;
}

impl Highlighter for ReplHelper {}

impl Validator for ReplHelper {
    fn validate(&self, ctx: &mut ValidationContext) -> rustyline::Result<ValidationResult> {
        Ok(if store::is_complete(ctx.input()) { ValidationResult::Valid(None) } else { ValidationResult::Incomplete })
    }
}

impl Helper for ReplHelper {}

/// The interactive REPL on a terminal.
fn tty(mut session: Session, file: Option<&Path>) -> rustyline::Result<()> {
    let config = Config::builder()
        .auto_add_history(false)
        .history_ignore_space(true)
        .max_history_size(5000)?
        .completion_type(CompletionType::List)
        .build();
    let mut rl: Editor<ReplHelper, FileHistory> = Editor::with_config(config)?;
    let words = Rc::new(RefCell::new(Vec::new()));
    let circuits = Rc::new(RefCell::new(Vec::new()));
    rl.set_helper(Some(ReplHelper {
        words: Rc::clone(&words),
        circuits: Rc::clone(&circuits),
        files: FilenameCompleter::new(),
    }));
    let history = history_path();
    if let Some(p) = &history {
        let _ = rl.load_history(p);
    }
    println!("rnnc repl: type statements or `circuit` blocks; `:help` lists the commands, Ctrl-D leaves.");
    if let Some(cmd) = load_arg(file) {
        show(&session.eval_line(&cmd));
    }
    loop {
        *words.borrow_mut() = session.words();
        *circuits.borrow_mut() = session.circuit_names();
        match rl.readline(&session.prompt()) {
            Ok(line) => {
                if !line.trim().is_empty() {
                    let _ = rl.add_history_entry(line.as_str());
                }
                let out = session.eval_line(&line);
                show(&out);
                if out.status == Status::Quit {
                    break;
                }
            }
            // Ctrl-C at the prompt clears the line (and any unfinished input).
            Err(ReadlineError::Interrupted) => {
                let _ = session.discard();
            }
            Err(ReadlineError::Eof) => break,
            Err(e) => return Err(e),
        }
    }
    if let Some(p) = &history {
        if let Some(dir) = p.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let _ = rl.append_history(p);
    }
    Ok(())
}
