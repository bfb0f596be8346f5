//! Helpers shared by the integration tests: run the `rnnc` binary, write sources to temp
//! files and read the CSV it prints. Each test crate uses a subset, hence `dead_code`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs `rnnc` with `args` and waits for it.
pub fn rnnc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rnnc")).args(args).output().expect("cannot start the rnnc binary")
}

/// A rendered diagnostic with miette's line wrapping undone: the gutter (`│`, `×`) and the
/// indentation dropped and the lines joined by single spaces. A message that names a path
/// wraps at a place that depends on the checkout's path, so tests match phrases in this form.
pub fn unwrapped(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let words = text.split_whitespace().filter(|w| !matches!(*w, "│" | "×" | "╰─▶" | "├─▶"));
    words.collect::<Vec<_>>().join(" ")
}

/// Runs `rnnc run ...` (`args` start with `run FILE`) once per back-end, the interpreter and
/// the JIT, and checks they agree: the same exit status, and CSV values equal to 1e-12 relative
/// (the JIT is bit-exact in practice; time-varying inputs may differ in the last bit). Returns
/// the JIT's output. A test that names `--backend` itself runs only that back-end.
pub fn run_both(args: &[&str]) -> Output {
    if args.contains(&"--backend") {
        return rnnc(args);
    }
    let interp = rnnc(&[args, &["--backend", "interp"]].concat());
    let jit = rnnc(&[args, &["--backend", "jit"]].concat());
    assert_eq!(interp.status.code(), jit.status.code(), "back-ends disagree on success for {args:?}");
    if jit.status.success() && !args.contains(&"--out") {
        let (a, b) = (String::from_utf8_lossy(&interp.stdout), String::from_utf8_lossy(&jit.stdout));
        let (a, b) = (Csv::parse(&a), Csv::parse(&b));
        assert_eq!(a.header, b.header, "back-ends disagree on the header for {args:?}");
        assert_eq!(a.rows.len(), b.rows.len(), "back-ends disagree on the rows for {args:?}");
        for (ra, rb) in a.rows.iter().zip(&b.rows) {
            for (k, (x, y)) in ra.iter().zip(rb).enumerate() {
                let scale = x.abs().max(y.abs()).max(1e-300);
                assert!(
                    x == y || (x - y).abs() / scale <= 1e-12,
                    "interp {x} vs jit {y} in column `{}` for {args:?}",
                    a.header[k]
                );
            }
        }
    }
    jit
}

/// Writes `src` to `<fresh temp dir>/name` and returns the path. Each call gets its own
/// directory (process id + counter), so parallel tests never share a file.
pub fn write_temp(name: &str, src: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("rnnc-test-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("cannot create temp dir");
    let path = dir.join(name);
    std::fs::write(&path, src).expect("cannot write temp file");
    path
}

/// Removes a file made by [`write_temp`] together with its directory.
pub fn remove_temp(path: &Path) {
    if let Some(dir) = path.parent() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// The CSV printed by `rnnc run`: a header and rows of numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Csv {
    /// Column names, `t` first.
    pub header: Vec<String>,
    /// One row per sample time, as many values as header names.
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Parses CSV text; panics on a ragged row or a field that is not a number.
    pub fn parse(text: &str) -> Csv {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<String> =
            lines.next().unwrap_or_else(|| panic!("empty CSV")).split(',').map(|s| s.trim().to_string()).collect();
        let rows = lines
            .map(|l| {
                let row: Vec<f64> = l
                    .split(',')
                    .map(|f| f.trim().parse().unwrap_or_else(|e| panic!("bad field {f:?} in {l:?}: {e}")))
                    .collect();
                assert_eq!(row.len(), header.len(), "ragged CSV row {l:?}");
                row
            })
            .collect();
        Csv { header, rows }
    }

    /// Index of column `name`; panics listing the header when there is none.
    pub fn index(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name:?} in {:?}", self.header))
    }

    /// The values of column `name`, one per row.
    pub fn col(&self, name: &str) -> Vec<f64> {
        let i = self.index(name);
        self.rows.iter().map(|r| r[i]).collect()
    }

    /// The sample times.
    pub fn t(&self) -> Vec<f64> {
        self.col("t")
    }
}

/// Asserts that `out` exited with status 0, showing stderr otherwise.
pub fn assert_success(out: &Output, what: &str) {
    assert!(out.status.success(), "{what} failed ({}):\n{}", out.status, String::from_utf8_lossy(&out.stderr));
}

/// Writes `src` to a temp `.rnn` file, runs `rnnc run <file> args...`, asserts success and
/// parses the CSV it prints.
pub fn run_csv(src: &str, args: &[&str]) -> Csv {
    let path = write_temp("test.rnn", src);
    let file = path.to_str().expect("temp path is UTF-8");
    let out = run_both(&[&["run", file], args].concat());
    remove_temp(&path);
    assert_success(&out, &format!("rnnc run {args:?} on\n{src}\n"));
    Csv::parse(&String::from_utf8(out.stdout).expect("CSV is UTF-8"))
}

/// Runs `rnnc check` on `src`; returns the output (which may be a failure).
pub fn check(src: &str) -> Output {
    let path = write_temp("test.rnn", src);
    let out = rnnc(&["check", path.to_str().expect("temp path is UTF-8")]);
    remove_temp(&path);
    out
}

/// The circuit of `src` (file name `x.rnn`), compiled; panics with the diagnostics if it does
/// not compile.
pub fn compile(src: &str) -> rnnc::ir::Circuit {
    let mut map = rnnc::source::SourceMap::new();
    let id = map.add("x.rnn", src);
    match rnnc::sema::compile(&mut map, id, None) {
        Ok(c) => c,
        Err(d) => panic!("does not compile: {d:?}\n{src}"),
    }
}
