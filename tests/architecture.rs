//! The architecture, checked (after rust-analyzer's tidy tests): every module's imports against
//! the table "What may import what" in docs/architecture.md, and no import cycles between the
//! files of a module. The checker is plain text processing, so its own tests below show that it
//! catches a forbidden import and a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One source file: its module path (`["exec", "jit", "codegen"]`) and its code without comments
/// and without its test module.
struct File {
    module: Vec<String>,
    code: String,
}

/// The code of a file with comments removed and everything from its first `#[cfg(test)]` on
/// dropped (test modules sit at the end of a file and may use anything).
fn strip(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        // Cut a `//` comment unless it sits inside a string literal on this line.
        let mut in_str = false;
        let mut prev = ' ';
        let mut cut = line.len();
        for (i, ch) in line.char_indices() {
            if ch == '"' && prev != '\\' {
                in_str = !in_str;
            }
            if !in_str && ch == '/' && prev == '/' {
                cut = i - 1;
                break;
            }
            prev = ch;
        }
        out.push_str(&line[..cut]);
        out.push('\n');
    }
    out
}

fn module_of(root: &Path, path: &Path) -> Vec<String> {
    let rel = path.strip_prefix(root).unwrap_or(path);
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if let Some(last) = parts.pop() {
        let stem = last.trim_end_matches(".rs").to_string();
        if stem != "mod" && stem != "lib" && stem != "main" {
            parts.push(stem);
        }
    }
    parts
}

fn read_tree(root: &Path) -> Vec<File> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let module = module_of(root, &p);
                // A test module in files of its own (`urdf/tests/`) is a test module too.
                if module.iter().any(|m| m == "tests") {
                    continue;
                }
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                files.push(File { module, code: strip(&text) });
            }
        }
    }
    files.sort_by(|a, b| a.module.cmp(&b.module));
    files
}

/// The paths a file's code names: `crate::a::b`, `super::x`, `self::x`, resolved to absolute
/// module paths (as long as they go; the caller matches them against the files).
fn referenced(file: &File) -> Vec<Vec<String>> {
    let code = &file.code;
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let word_start =
        |i: usize| i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_' || bytes[i - 1] == b':');
    for (prefix, base) in [("crate::", Vec::new()), ("super::", parent(&file.module)), ("self::", file.module.clone())]
    {
        let mut from = 0;
        while let Some(k) = code[from..].find(prefix) {
            let at = from + k;
            from = at + prefix.len();
            if !word_start(at) {
                continue;
            }
            let mut path = base.clone();
            let mut rest = &code[at + prefix.len()..];
            // `super::super::x`
            while prefix == "super::" && rest.starts_with("super::") {
                path = parent(&path);
                rest = &rest["super::".len()..];
            }
            let run: String =
                rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ':').collect();
            path.extend(run.split("::").filter(|seg| !seg.is_empty()).map(String::from));
            if path.is_empty() {
                continue;
            }
            out.push(path);
        }
        // A braced group `use crate::{a, b}` names several top modules.
        let mut from = 0;
        let group = format!("{prefix}{{");
        while let Some(k) = code[from..].find(&group) {
            let at = from + k;
            from = at + group.len();
            if !word_start(at) {
                continue;
            }
            let end = code[from..].find('}').map_or(code.len(), |e| from + e);
            for item in code[from..end].split(',') {
                let name: String = item.trim().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                if !name.is_empty() {
                    let mut path = base.clone();
                    path.push(name);
                    out.push(path);
                }
            }
        }
    }
    out
}

fn parent(m: &[String]) -> Vec<String> {
    m[..m.len().saturating_sub(1)].to_vec()
}

/// The table of docs/architecture.md: top module → the top modules it may import.
fn allowed(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut table = BTreeMap::new();
    let Some(start) = doc.find("## What may import what") else { return table };
    for line in doc[start..].lines().skip(1) {
        if line.starts_with("## ") {
            break;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 3 || !cells[1].starts_with('`') {
            continue;
        }
        let name = cells[1].trim_matches('`').to_string();
        let deps = cells[2]
            .split(',')
            .map(|d| d.trim().trim_matches('`').to_string())
            .filter(|d| !d.is_empty() && d != "—")
            .collect();
        table.insert(name, deps);
    }
    table
}

/// Every import of a top module that the table does not allow: `(importer, imported)`.
fn forbidden(files: &[File], table: &BTreeMap<String, BTreeSet<String>>, tops: &BTreeSet<String>) -> Vec<String> {
    let mut bad = BTreeSet::new();
    for f in files {
        let Some(me) = f.module.first() else { continue };
        for r in referenced(f) {
            let Some(top) = r.first() else { continue };
            if top == me || !tops.contains(top) {
                continue;
            }
            let ok = table.get(me).is_some_and(|deps| deps.contains(top));
            if !ok {
                bad.insert(format!("`{}` imports `{top}` (crate::{})", f.module.join("::"), r.join("::")));
            }
        }
    }
    bad.into_iter().collect()
}

/// Import cycles between files of one module that are not each other's ancestors: `a -> b -> a`.
fn cycles(files: &[File]) -> Vec<String> {
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
    // The longest prefix of `path` that is a file's module.
    let resolve = |path: &[String]| (1..=path.len()).rev().map(|n| path[..n].to_vec()).find(|p| modules.contains(p));
    let is_ancestor = |a: &[String], b: &[String]| b.len() >= a.len() && b[..a.len()] == *a;
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for f in files {
        for r in referenced(f) {
            if let Some(target) = resolve(&r)
                && !is_ancestor(&target, &f.module)
                && !is_ancestor(&f.module, &target)
            {
                edges.entry(f.module.clone()).or_default().insert(target);
            }
        }
    }
    let mut found = BTreeSet::new();
    for (a, targets) in &edges {
        for b in targets {
            // Is there a path back from b to a?
            let mut seen = BTreeSet::new();
            let mut stack = vec![b.clone()];
            while let Some(x) = stack.pop() {
                if &x == a {
                    let (p, q) = if a < b { (a, b) } else { (b, a) };
                    found.insert(format!("{} <-> {}", p.join("::"), q.join("::")));
                    break;
                }
                if seen.insert(x.clone()) {
                    stack.extend(edges.get(&x).into_iter().flatten().cloned());
                }
            }
        }
    }
    found.into_iter().collect()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn top_modules(files: &[File]) -> BTreeSet<String> {
    files.iter().filter_map(|f| f.module.first().cloned()).collect()
}

#[test]
fn every_module_imports_only_what_the_architecture_allows() {
    let files = read_tree(&root().join("src"));
    let doc = std::fs::read_to_string(root().join("docs/architecture.md")).expect("docs/architecture.md");
    let table = allowed(&doc);
    let tops = top_modules(&files);
    assert!(table.len() > 10, "the table in docs/architecture.md was not found or is nearly empty: {table:?}");
    let missing: Vec<&String> = tops.iter().filter(|t| !table.contains_key(*t)).collect();
    assert!(missing.is_empty(), "modules missing from docs/architecture.md's table: {missing:?}");
    let stale: Vec<&String> = table.keys().filter(|t| !tops.contains(*t)).collect();
    assert!(stale.is_empty(), "docs/architecture.md's table names modules that do not exist: {stale:?}");
    let bad = forbidden(&files, &table, &tops);
    assert!(bad.is_empty(), "imports that docs/architecture.md does not allow:\n{}", bad.join("\n"));
}

#[test]
fn the_allowed_imports_have_no_cycle() {
    let doc = std::fs::read_to_string(root().join("docs/architecture.md")).expect("docs/architecture.md");
    let table = allowed(&doc);
    let files: Vec<File> = table
        .iter()
        .map(|(m, deps)| File {
            module: vec![m.clone()],
            code: deps.iter().map(|d| format!("use crate::{d};\n")).collect(),
        })
        .collect();
    let found = cycles(&files);
    assert!(found.is_empty(), "the table allows cycles: {found:?}");
}

#[test]
fn no_two_files_import_each_other() {
    let files = read_tree(&root().join("src"));
    let found = cycles(&files);
    assert!(found.is_empty(), "import cycles between files:\n{}", found.join("\n"));
}

// ---- the checker's own tests -------------------------------------------------------------------

fn fake(module: &str, code: &str) -> File {
    File { module: module.split("::").map(String::from).collect(), code: strip(code) }
}

const TABLE: &str = "## What may import what\n\n| module | may import |\n|---|---|\n| `syntax` | `source` |\n| `sema` | `syntax`, `source` |\n| `source` | — |\n";

#[test]
fn the_checker_catches_a_forbidden_import() {
    let table = allowed(TABLE);
    assert_eq!(table["sema"], BTreeSet::from(["syntax".to_string(), "source".to_string()]));
    let tops = BTreeSet::from(["syntax".to_string(), "sema".to_string(), "source".to_string()]);
    let good = [
        fake("sema::check", "use crate::syntax::Ast;\nuse crate::source::Span;"),
        fake("syntax", "use crate::source;"),
    ];
    assert!(forbidden(&good, &table, &tops).is_empty());
    // syntax reaching up into sema, written three ways.
    for code in ["use crate::sema::check;", "let x = crate::sema::compile(a);", "use crate::{source, sema};"] {
        let bad = [fake("syntax::parse", code)];
        let found = forbidden(&bad, &table, &tops);
        assert_eq!(found.len(), 1, "{code}: {found:?}");
        assert!(found[0].contains("`syntax::parse` imports `sema`"), "{found:?}");
    }
    // Comments, doc comments and test modules do not count.
    let quiet = [fake(
        "syntax",
        "// uses crate::sema::x\n/// see [`crate::sema`]\nfn f() {}\n#[cfg(test)]\nmod tests { use crate::sema; }",
    )];
    assert!(forbidden(&quiet, &table, &tops).is_empty());
}

#[test]
fn the_checker_catches_a_cycle_between_files() {
    let files = [
        fake("exec::jit", "mod codegen; mod fused; use self::codegen::x;"),
        fake("exec::jit::codegen", "use super::fused::Fused; use super::JitError;"),
        fake("exec::jit::fused", "use super::codegen::{Helpers, builtin};"),
    ];
    assert_eq!(cycles(&files), vec!["exec::jit::codegen <-> exec::jit::fused".to_string()]);
    // Parents and children may name each other.
    let fine = [fake("exec::jit", "use self::codegen::x;"), fake("exec::jit::codegen", "use super::JitError;")];
    assert!(cycles(&fine).is_empty());
}
