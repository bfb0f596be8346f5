//! The circuits a program can instantiate: those of the main file, then the stdlib's.

use super::CheckError;
use crate::diag::Diag;
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::{
    self,
    ast::{Ast, ExprId, ExprKind, Item},
};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// How big a circuit is once every instance in it is expanded, counted on the AST before
/// elaborating, so that a circuit too large to elaborate can be refused up front (a chain of
/// circuits that each instantiate the one below twice doubles at every level).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Expansion {
    /// Statements and expression nodes.
    pub nodes: u64,
    /// Params, neurons and inputs.
    pub decls: u64,
    /// Bytes of their dotted names (`osc.y1`), which grow with the nesting.
    pub name_bytes: u64,
    /// Deepest nesting of instances (0 for a circuit without `inst`).
    pub depth: u64,
}

/// Parsed files and an index from circuit name to its definition.
#[derive(Debug, Default)]
pub struct Library {
    /// Parsed files; index 0 is the main file.
    pub asts: Vec<Ast>,
    /// The text of each, which the names in its expressions point into.
    pub texts: Vec<Arc<String>>,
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
            // After a byte-order mark, where an editor shows the start of the file.
            let start =
                if text.starts_with(crate::syntax::lexer::BOM) { crate::syntax::lexer::BOM.len_utf8() } else { 0 };
            diags.push(CheckError::NoCircuit { span: Span::new(main, start, start) }.to_diag());
        }
        lib.asts.push(ast);
        lib.texts.push(text);
        for f in crate::stdlib::FILES {
            let name = format!("<stdlib>/{}.rnn", f.name);
            let id = map.find(&name).unwrap_or_else(|| map.add(name, f.source));
            let text = map.get(id).text.clone();
            let (ast, errors) = syntax::parse(id, &text);
            diags.extend(errors.iter().map(|e| e.to_diag()));
            let k = lib.asts.len();
            for (i, c) in ast.circuits.iter().enumerate() {
                // The user's own circuits shadow the stdlib's.
                lib.index.entry(c.name.name.clone()).or_insert((k, i));
            }
            lib.asts.push(ast);
            lib.texts.push(text);
        }
        (lib, diags)
    }

    /// Where circuit `name` is defined: (file index in `asts`, circuit index).
    pub fn lookup(&self, name: &str) -> Option<(usize, usize)> {
        self.index.get(name).copied()
    }

    /// The expanded size of each circuit of `names` (zero for an unknown one). Instances that
    /// close a cycle count as empty: elaboration reports the recursion. Iterative, so a chain of
    /// 100,000 circuits cannot overflow the stack; linear in the size of the library.
    pub fn expansions(&self, names: &[String]) -> Vec<Expansion> {
        let mut memo: HashMap<(usize, usize), Expansion> = HashMap::new();
        let mut sizes: HashMap<usize, Vec<u64>> = HashMap::new();
        names
            .iter()
            .map(|name| match self.lookup(name) {
                Some(root) => self.expand(root, &mut memo, &mut sizes),
                None => Expansion::default(),
            })
            .collect()
    }

    fn expand(
        &self,
        root: (usize, usize),
        memo: &mut HashMap<(usize, usize), Expansion>,
        sizes: &mut HashMap<usize, Vec<u64>>,
    ) -> Expansion {
        if let Some(e) = memo.get(&root) {
            return *e;
        }
        let mut active: HashSet<(usize, usize)> = HashSet::new();
        // Frames: (circuit, index of the next item to look at, size so far).
        let mut frames: Vec<((usize, usize), usize, Expansion)> = Vec::new();
        let own = |key: (usize, usize), sizes: &mut HashMap<usize, Vec<u64>>| {
            let (file, circ) = key;
            let sizes = sizes.entry(file).or_insert_with(|| subtree_sizes_of(&self.asts[file]));
            own_size(&self.asts[file].circuits[circ].items, sizes)
        };
        frames.push((root, 0, own(root, sizes)));
        active.insert(root);
        while let Some(&mut (key, ref mut next, _)) = frames.last_mut() {
            let items = &self.asts[key.0].circuits[key.1].items;
            let Some(item) = items.get(*next) else {
                let Some((_, _, size)) = frames.pop() else { break };
                active.remove(&key);
                memo.insert(key, size);
                if let Some(parent) = frames.last_mut() {
                    let inst_name = match &self.asts[parent.0.0].circuits[parent.0.1].items[parent.1 - 1] {
                        Item::Inst { name, .. } => name.name.len() as u64,
                        _ => 0,
                    };
                    add_child(&mut parent.2, &size, inst_name);
                }
                continue;
            };
            *next += 1;
            let Item::Inst { name, circuit, .. } = item else { continue };
            let Some(child) = self.lookup(&circuit.name) else { continue };
            if active.contains(&child) {
                continue;
            }
            if let Some(size) = memo.get(&child).copied() {
                if let Some(top) = frames.last_mut() {
                    add_child(&mut top.2, &size, name.name.len() as u64);
                }
                continue;
            }
            frames.push((child, 0, own(child, sizes)));
            active.insert(child);
        }
        memo.get(&root).copied().unwrap_or_default()
    }

    /// Every circuit name known, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.index.keys().cloned().collect();
        v.sort();
        v
    }
}

/// The number of nodes in the subtree of every expression of a file (children come first).
fn subtree_sizes_of(ast: &Ast) -> Vec<u64> {
    let mut size = vec![0u64; ast.exprs.len()];
    for (i, e) in ast.exprs.iter().enumerate() {
        let below: u64 = match &e.kind {
            ExprKind::Num(_) | ExprKind::Name | ExprKind::Path(_) => 0,
            ExprKind::Neg(a) | ExprKind::Paren(a) => size[*a as usize],
            ExprKind::Bin(_, a, b) => size[*a as usize].saturating_add(size[*b as usize]),
            ExprKind::Call(call) => call.args.iter().fold(0u64, |acc, a| acc.saturating_add(size[*a as usize])),
            ExprKind::Index(ix) => ix.index.iter().fold(0u64, |acc, a| acc.saturating_add(size[*a as usize])),
        };
        size[i] = below.saturating_add(1);
    }
    size
}

/// A circuit's own statements, expressions and declarations, instances not counted.
fn own_size(items: &[Item], sizes: &[u64]) -> Expansion {
    let mut e = Expansion::default();
    let expr = |id: ExprId, e: &mut Expansion| e.nodes = e.nodes.saturating_add(sizes[id as usize]);
    for item in items {
        e.nodes = e.nodes.saturating_add(1);
        match item {
            Item::Neuron { name, eps, init, .. } => {
                expr(*eps, &mut e);
                if let Some(i) = init {
                    expr(*i, &mut e);
                }
                e.decls += 1;
                e.name_bytes = e.name_bytes.saturating_add(name.name.len() as u64);
            }
            Item::Input { name, default, .. } => {
                if let Some(d) = default {
                    expr(*d, &mut e);
                }
                e.decls += 1;
                e.name_bytes = e.name_bytes.saturating_add(name.name.len() as u64);
            }
            Item::Param { name, value, .. } => {
                expr(*value, &mut e);
                e.decls += 1;
                e.name_bytes = e.name_bytes.saturating_add(name.name.len() as u64);
            }
            Item::Inst { args, .. } => {
                for a in args {
                    expr(a.value, &mut e);
                }
            }
            Item::Equation { rhs, .. } => expr(*rhs, &mut e),
        }
    }
    e
}

/// Adds an instance (named with `inst_name` bytes) of a circuit of expanded size `child`.
fn add_child(parent: &mut Expansion, child: &Expansion, inst_name: u64) {
    parent.nodes = parent.nodes.saturating_add(child.nodes);
    parent.decls = parent.decls.saturating_add(child.decls);
    // Every declaration inside gets the prefix `inst_name.`.
    parent.name_bytes =
        parent.name_bytes.saturating_add(child.name_bytes).saturating_add(child.decls.saturating_mul(inst_name + 1));
    parent.depth = parent.depth.max(child.depth.saturating_add(1));
}
