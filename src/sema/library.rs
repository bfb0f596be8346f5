//! The circuits a program can instantiate: those of the main file, then the stdlib's.

use super::CheckError;
use crate::diag::Diag;
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::{self, ast::Ast};
use std::collections::HashMap;

/// Parsed files and an index from circuit name to its definition.
#[derive(Debug, Default)]
pub struct Library {
    /// Parsed files; index 0 is the main file.
    pub asts: Vec<Ast>,
    index: HashMap<String, (usize, usize)>,
    /// Names of the main file's circuits, in source order.
    pub main_circuits: Vec<String>,
}

impl Library {
    /// Parses the main file (already in `map`) and the stdlib. Returns the library and every
    /// syntax error and duplicate circuit found in the main file.
    pub fn load(map: &mut SourceMap, main: FileId) -> (Library, Vec<Diag>) {
        let mut diags = Vec::new();
        let text = map.get(main).text.clone();
        let (ast, errors) = syntax::parse(main, &text);
        diags.extend(errors.iter().map(|e| e.to_diag()));
        let mut lib = Library::default();
        let mut first: HashMap<String, Span> = HashMap::new();
        for (i, c) in ast.circuits.iter().enumerate() {
            if let Some(prev) = first.get(&c.name.name) {
                diags.push(
                    CheckError::DuplicateCircuit { name: c.name.name.clone(), first: *prev, second: c.name.span }
                        .to_diag(),
                );
                continue;
            }
            first.insert(c.name.name.clone(), c.name.span);
            lib.index.insert(c.name.name.clone(), (0, i));
            lib.main_circuits.push(c.name.name.clone());
        }
        if ast.circuits.is_empty() && diags.is_empty() {
            diags.push(CheckError::NoCircuit { span: Span::new(main, 0, 0) }.to_diag());
        }
        lib.asts.push(ast);
        for f in crate::stdlib::FILES {
            let name = format!("<stdlib>/{}.rnn", f.name);
            let id = map.find(&name).unwrap_or_else(|| map.add(name, f.source));
            let (ast, errors) = syntax::parse(id, f.source);
            diags.extend(errors.iter().map(|e| e.to_diag()));
            let k = lib.asts.len();
            for (i, c) in ast.circuits.iter().enumerate() {
                // The user's own circuits shadow the stdlib's.
                lib.index.entry(c.name.name.clone()).or_insert((k, i));
            }
            lib.asts.push(ast);
        }
        (lib, diags)
    }

    /// Where circuit `name` is defined: (file index in `asts`, circuit index).
    pub fn lookup(&self, name: &str) -> Option<(usize, usize)> {
        self.index.get(name).copied()
    }

    /// Every circuit name known, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.index.keys().cloned().collect();
        v.sort();
        v
    }
}
