//! Elaboration: instantiating a circuit and everything it contains into one flat [`ir::Circuit`],
//! resolving names and reporting what is wrong on the way.

use super::CheckError;
use super::library::Library;
use crate::diag::Diags;
use crate::ir::{self, Expr, Func, NeuronId, ParamId, Role};
use crate::source::Span;
use crate::suggest::suggest;
use crate::syntax::ast::{self, Ast, BinOp, ExprKind, Item, NeuronDecl};
use rustc_hash::FxHashMap;
use std::collections::HashMap;

/// Whether an error pushed now may be among those shown (see [`super::limits::MAX_ERRORS`]).
/// Suggestions cost a comparison with every name in scope, so with thousands of errors in a
/// circuit of thousands of names they are only worked out for the errors that can be shown.
fn shown(errors: &Diags) -> bool {
    !errors.is_full()
}

fn suggest_if_shown(errors: &Diags, name: &str, candidates: &[String]) -> Option<String> {
    if shown(errors) { suggest(name, candidates.iter().map(String::as_str)) } else { None }
}

/// The source span of every IR expression node, 12 bytes each: a 100,000-neuron circuit has two
/// million nodes, and the table lives beside the syntax tree while checking.
#[derive(Debug, Default)]
pub(super) struct SpanTable(Vec<[u32; 3]>);

impl SpanTable {
    fn push(&mut self, s: Span) {
        // Files are under 4 GiB (`syntax::parse` refuses larger ones), and so are file ids.
        let small = |x: usize| u32::try_from(x).unwrap_or(u32::MAX);
        self.0.push([small(s.file), small(s.start), small(s.end)]);
    }

    /// The span of node `id`.
    pub(super) fn get(&self, id: ir::ExprId) -> Span {
        let [file, start, end] = self.0.get(id as usize).copied().unwrap_or_default();
        Span::new(file as usize, start as usize, end as usize)
    }
}

/// A parsed file and its text, which the names in its expressions point into.
#[derive(Clone, Copy)]
pub(super) struct Src<'a> {
    ast: &'a Ast,
    text: &'a str,
}

/// What a name in a circuit's scope stands for.
#[derive(Clone, Copy, Debug)]
enum Entity {
    Neuron(NeuronId),
    Param(ParamId),
    /// An instance: the index of its scope.
    Inst(usize),
    /// An array of params or neurons: its index in [`ir::Circuit::arrays`].
    Array(usize),
}

/// The names one circuit instance declares.
#[derive(Debug, Default)]
struct Scope {
    circuit: String,
    /// Fx-hashed: a name lookup per reference is most of lowering a large circuit, and the
    /// names are the user's own file, not an adversary's.
    names: FxHashMap<String, (Entity, Span)>,
    /// Member names in declaration order, for help texts.
    order: Vec<String>,
    /// This instance's own input ports.
    inputs: Vec<NeuronId>,
    /// A stand-in for an instance that could not be elaborated (unknown or recursive circuit):
    /// its members are not reported as unknown, since the real error is already reported.
    broken: bool,
}

/// Whether an expression may read neurons, and what it is for when it may not.
#[derive(Clone, Copy)]
enum Ctx {
    Equation,
    Constant(&'static str),
}

/// The state of one elaboration.
pub(super) struct Elab<'l, 'd> {
    lib: &'l Library,
    pub(super) out: ir::Circuit,
    /// Where errors go (shared by every circuit of the file, so each is shown once).
    pub(super) errors: &'d mut Diags,
    scopes: Vec<Scope>,
    /// Source span of every IR expression node (only kept during checking).
    pub(super) spans: SpanTable,
    /// Default value of every param so far, to evaluate delays while checking.
    param_values: Vec<f64>,
    /// Per neuron: whether its equation's circuit is `@two_way`.
    pub(super) two_way: Vec<bool>,
    /// Circuits being elaborated, outermost first, to catch recursion.
    stack: Vec<String>,
    /// The `inst` statements being elaborated, outermost first: errors found inside an
    /// instance also point at the user's instantiation, where its arguments are.
    sites: Vec<Span>,
    /// The same names as a set, so that the recursion check does not walk the stack.
    on_stack: std::collections::HashSet<String>,
    /// Index variables bound now (of an array equation's target, of the sums around), innermost
    /// last, with their current values.
    index_env: Vec<(String, i64)>,
    /// Params read by sizes and indices (see [`ir::Circuit::fixed_params`]), before the closure
    /// over param values.
    pub(super) fixed: Vec<ParamId>,
    /// Whether unrolling has passed [`super::limits::MAX_NODES`] (reported once, then nothing
    /// more is unrolled).
    over_budget: bool,
    /// [`Elab::lower`]'s work list and lowered operands, kept between calls: a large circuit
    /// lowers hundreds of thousands of small expressions.
    walk: (Vec<Step>, Vec<ir::ExprId>),
}

/// A step of [`Elab::lower`]'s walk: `Visit` lowers a subtree; `Build` makes a node from its
/// lowered operands.
enum Step {
    Visit(ast::ExprId),
    Build(ast::ExprId),
}

impl<'l, 'd> Elab<'l, 'd> {
    pub(super) fn new(lib: &'l Library, name: &str, errors: &'d mut Diags) -> Self {
        Elab {
            lib,
            out: ir::Circuit { name: name.to_string(), ..Default::default() },
            errors,
            scopes: Vec::new(),
            spans: SpanTable::default(),
            param_values: Vec::new(),
            two_way: Vec::new(),
            stack: Vec::new(),
            sites: Vec::new(),
            on_stack: std::collections::HashSet::new(),
            index_env: Vec::new(),
            fixed: Vec::new(),
            over_budget: false,
            walk: (Vec::new(), Vec::new()),
        }
    }

    fn push(&mut self, e: Expr, span: Span) -> ir::ExprId {
        self.spans.push(span);
        self.out.exprs.push(e)
    }

    /// Elaborates circuit `circ` of file `file` with `prefix` before its names; `args` replace
    /// param defaults. Returns the index of its scope.
    pub(super) fn circuit(
        &mut self,
        file: usize,
        circ: usize,
        prefix: &str,
        args: &HashMap<String, ir::ExprId>,
    ) -> usize {
        let lib = self.lib;
        let ast = &lib.asts[file];
        let src = Src { ast, text: &lib.texts[file] };
        let c = &ast.circuits[circ];
        self.stack.push(c.name.name.clone());
        self.on_stack.insert(c.name.name.clone());
        let scope_id = self.scopes.len();
        self.scopes.push(Scope { circuit: c.name.name.clone(), ..Default::default() });
        let mut two_way = false;
        for a in &c.attrs {
            if a.name == "two_way" {
                two_way = true;
            } else {
                self.errors.push(CheckError::UnknownAttr { name: a.name.clone(), span: a.span }.to_diag());
            }
        }
        // Params first, in order: each may read only the params above it.
        let later_params: HashMap<&str, Span> = c
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Param { name, .. } => Some((name.name.as_str(), name.span)),
                _ => None,
            })
            .collect();
        for item in &c.items {
            if let Item::Param { name, dims, value, .. } = item {
                if !self.declare_check(scope_id, name) {
                    continue;
                }
                let shape = if dims.is_empty() { None } else { Some(self.shape(src, scope_id, dims, name)) };
                let (v, value_span) = match args.get(&name.name) {
                    Some(v) => (*v, self.spans.get(*v)),
                    None => (
                        self.lower(src, scope_id, *value, Ctx::Constant("param value"), &later_params),
                        ast.span(*value),
                    ),
                };
                let value_now = self.out.exprs.eval(v, &[], &self.param_values);
                if !value_now.is_finite() {
                    self.errors.push(
                        CheckError::NotFinite {
                            what: "param value",
                            value: value_now,
                            span: value_span,
                            site: self.site(value_span),
                        }
                        .to_diag(),
                    );
                }
                let id = self.out.params.len();
                let full = format!("{prefix}{}", name.name);
                match shape {
                    None => {
                        self.out.params.push(ir::Param { name: full, value: v, span: name.span });
                        self.param_values.push(value_now);
                        self.declare(scope_id, name, Entity::Param(id));
                    }
                    Some(shape) => {
                        let array =
                            ir::Array { name: full, kind: ir::ArrayKind::Param, shape, first: id, span: name.span };
                        for k in 0..array.len() {
                            self.out.params.push(ir::Param { name: array.element_name(k), value: v, span: name.span });
                            self.param_values.push(value_now);
                        }
                        self.out.arrays.push(array);
                        self.declare(scope_id, name, Entity::Array(self.out.arrays.len() - 1));
                    }
                }
            }
        }
        let no_later = HashMap::new();
        // Neurons and instances in source order: this is the CSV column order.
        for item in &c.items {
            match item {
                Item::Neuron { decl, name, dims, eps, init, .. } => {
                    if !self.declare_check(scope_id, name) {
                        continue;
                    }
                    let shape = if dims.is_empty() { None } else { Some(self.shape(src, scope_id, dims, name)) };
                    let eps_id = self.lower(src, scope_id, *eps, Ctx::Constant("delay eps"), &no_later);
                    let e = self.out.exprs.eval(eps_id, &[], &self.param_values);
                    let full = format!("{prefix}{}", name.name);
                    if !e.is_finite() || e < 0.0 {
                        let span = ast.span(*eps);
                        self.errors.push(
                            CheckError::BadEps { name: full.clone(), value: e, span, site: self.site(span) }.to_diag(),
                        );
                    }
                    let init_id = self.constant_or_zero(src, scope_id, *init, "initial value", name.span);
                    let make = |n: String| ir::Neuron {
                        name: n,
                        role: if e > 0.0 { Role::State } else { Role::Dead },
                        output: *decl == NeuronDecl::Output,
                        eps: eps_id,
                        init: init_id,
                        rhs: None,
                        span: name.span,
                        eq_span: None,
                    };
                    let entity = self.declare_neurons(full, shape, name.span, make, false, scope_id);
                    self.declare(scope_id, name, entity);
                }
                Item::Input { name, dims, default, .. } => {
                    if !self.declare_check(scope_id, name) {
                        continue;
                    }
                    let shape = if dims.is_empty() { None } else { Some(self.shape(src, scope_id, dims, name)) };
                    let zero = self.push(Expr::Const(0.0), name.span);
                    let init_id = self.constant_or_zero(src, scope_id, *default, "input default", name.span);
                    let make = |n: String| ir::Neuron {
                        name: n,
                        role: Role::Input,
                        output: false,
                        eps: zero,
                        init: init_id,
                        rhs: None,
                        span: name.span,
                        eq_span: None,
                    };
                    let entity =
                        self.declare_neurons(format!("{prefix}{}", name.name), shape, name.span, make, true, scope_id);
                    self.declare(scope_id, name, entity);
                }
                Item::Inst { name, circuit, args: inst_args, span } => {
                    if !self.declare_check(scope_id, name) {
                        continue;
                    }
                    let child = match self.instance(
                        src,
                        scope_id,
                        circuit,
                        inst_args,
                        *span,
                        &format!("{prefix}{}.", name.name),
                    ) {
                        Some(child) => child,
                        None => {
                            self.scopes.push(Scope {
                                circuit: circuit.name.clone(),
                                broken: true,
                                ..Default::default()
                            });
                            self.scopes.len() - 1
                        }
                    };
                    self.declare(scope_id, name, Entity::Inst(child));
                }
                Item::Param { .. } | Item::Equation { .. } => {}
            }
        }
        for item in &c.items {
            if let Item::Equation { target, index, rhs, span } = item {
                if !index.is_empty() {
                    self.array_equation(src, scope_id, target, index, *rhs, *span, two_way);
                } else if let Some(id) = self.equation_target(scope_id, target) {
                    let r = self.lower(src, scope_id, *rhs, Ctx::Equation, &no_later);
                    self.set_equation(id, r, target.span, two_way);
                }
            }
        }
        // Every instance's inputs must now be driven.
        for item in &c.items {
            if let Item::Inst { name, span, .. } = item
                && let Some((Entity::Inst(child), _)) = self.scopes[scope_id].names.get(&name.name).copied()
            {
                for &input in &self.scopes[child].inputs {
                    if self.out.neurons[input].eq_span.is_none() {
                        let full = &self.out.neurons[input].name;
                        let input_name = full.rsplit('.').next().unwrap_or(full).to_string();
                        self.errors.push(
                            CheckError::UnconnectedInput { inst: name.name.clone(), input: input_name, span: *span }
                                .to_diag(),
                        );
                    }
                }
            }
        }
        if let Some(name) = self.stack.pop() {
            self.on_stack.remove(&name);
        }
        scope_id
    }

    /// Gives neuron `id` its equation `r`, or reports that it already has one.
    fn set_equation(&mut self, id: NeuronId, r: ir::ExprId, target: Span, two_way: bool) {
        let n = &mut self.out.neurons[id];
        if let Some(first) = n.eq_span {
            self.errors.push(CheckError::DuplicateEquation { name: n.name.clone(), first, second: target }.to_diag());
        } else {
            n.rhs = Some(r);
            n.eq_span = Some(target);
            self.two_way[id] = two_way;
            if n.role == Role::Input {
                // A driven input of an instance is a dead neuron of the parent.
                n.role = Role::Dead;
            }
        }
    }

    /// Makes one neuron, or an array of them (`shape`), named `full`; inputs join the scope's
    /// ports. Returns what the declared name stands for.
    fn declare_neurons(
        &mut self,
        full: String,
        shape: Option<Vec<usize>>,
        span: Span,
        make: impl Fn(String) -> ir::Neuron,
        input: bool,
        scope: usize,
    ) -> Entity {
        match shape {
            None => {
                let id = self.new_neuron(make(full));
                if input {
                    self.scopes[scope].inputs.push(id);
                }
                Entity::Neuron(id)
            }
            Some(shape) => {
                let array =
                    ir::Array { name: full, kind: ir::ArrayKind::Neuron, shape, first: self.out.neurons.len(), span };
                for k in 0..array.len() {
                    let id = self.new_neuron(make(array.element_name(k)));
                    if input {
                        self.scopes[scope].inputs.push(id);
                    }
                }
                self.out.arrays.push(array);
                Entity::Array(self.out.arrays.len() - 1)
            }
        }
    }

    /// The sizes of an array declaration; a size that is not a whole number >= 1 is reported
    /// and taken as 1.
    fn shape(&mut self, src: Src, scope: usize, dims: &[ast::ExprId], name: &ast::Ident) -> Vec<usize> {
        let mut shape = Vec::with_capacity(dims.len());
        for &d in dims {
            let span = src.ast.span(d);
            let size = match self.const_value(src, scope, d) {
                Some(v) if v >= 1.0 && v.fract() == 0.0 && v <= super::limits::MAX_NODES as f64 => v as usize,
                Some(v) => {
                    self.errors.push(CheckError::BadSize { name: name.name.clone(), value: v, span }.to_diag());
                    1
                }
                None => 1,
            };
            shape.push(size);
        }
        let elements = shape.iter().fold(1u128, |a, &n| a.saturating_mul(n as u128));
        let limit = super::limits::MAX_NODES;
        if elements > limit as u128 {
            let span = match (dims.first(), dims.last()) {
                (Some(&a), Some(&b)) => src.ast.span(a).to(src.ast.span(b)),
                _ => name.span,
            };
            self.errors.push(CheckError::ArrayTooLarge { name: name.name.clone(), elements, limit, span }.to_diag());
            return vec![1; shape.len()];
        }
        shape
    }

    /// The value of a constant expression of the AST over numbers, params and the index
    /// variables bound now: a size or an index. Reports what makes it not constant (`None`).
    fn const_value(&mut self, src: Src, scope: usize, id: ast::ExprId) -> Option<f64> {
        let ast = src.ast;
        let span = ast.span(id);
        let not_constant = |this: &mut Self, name: String| {
            this.errors.push(CheckError::NeuronInConstant { name, what: "index or size", span }.to_diag());
            None
        };
        match &ast.expr(id).kind {
            ExprKind::Num(v) => Some(*v),
            ExprKind::Paren(a) => self.const_value(src, scope, *a),
            ExprKind::Neg(a) => self.const_value(src, scope, *a).map(|v| -v),
            ExprKind::Bin(op, a, b) => {
                let a = self.const_value(src, scope, *a);
                let b = self.const_value(src, scope, *b);
                let (a, b) = (a?, b?);
                Some(match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                })
            }
            ExprKind::Name => {
                let name = ast.text_of(src.text, id);
                if let Some((_, v)) = self.index_env.iter().rev().find(|(n, _)| n == name) {
                    return Some(*v as f64);
                }
                match self.resolve_name(scope, name, span)? {
                    Entity::Param(p) => {
                        self.fixed.push(p);
                        self.param_values.get(p).copied()
                    }
                    _ => not_constant(self, name.to_string()),
                }
            }
            ExprKind::Path(p) => match self.resolve(scope, p)? {
                Entity::Param(id) => {
                    self.fixed.push(id);
                    self.param_values.get(id).copied()
                }
                _ => not_constant(self, p.dotted()),
            },
            ExprKind::Call(call) => {
                let mut args = [0.0; 3];
                let func = Func::from_name(&call.func.name).filter(|f| f.arity() == call.args.len());
                for (k, &a) in call.args.iter().enumerate().take(3) {
                    args[k] = self.const_value(src, scope, a)?;
                }
                match func {
                    Some(f) => Some(f.apply(args)),
                    None => not_constant(self, call.func.name.clone()),
                }
            }
            ExprKind::Index(ix) => not_constant(self, ix.base.dotted()),
        }
    }

    /// An index's value as a whole number, reported when it is not one.
    fn index_value(&mut self, src: Src, scope: usize, id: ast::ExprId) -> Option<i64> {
        let v = self.const_value(src, scope, id)?;
        if v.fract() == 0.0 && v.abs() < 9.0e15 {
            Some(v as i64)
        } else {
            self.errors.push(CheckError::BadIndex { value: v, span: src.ast.span(id) }.to_diag());
            None
        }
    }

    /// Row-major offset of element `index` of `array`, each index checked against its dimension.
    fn offset(&mut self, src: Src, scope: usize, aid: usize, index: &[ast::ExprId], span: Span) -> Option<usize> {
        let shape = self.out.arrays[aid].shape.clone();
        if index.len() != shape.len() {
            let name = self.out.arrays[aid].name.clone();
            self.errors
                .push(CheckError::WrongIndexCount { name, expected: shape.len(), found: index.len(), span }.to_diag());
            return None;
        }
        let mut off = 0usize;
        let mut ok = true;
        for (dim, (&i, &n)) in index.iter().zip(&shape).enumerate() {
            match self.index_value(src, scope, i) {
                Some(v) if v >= 0 && (v as u64) < n as u64 => off = off * n + v as usize,
                Some(v) => {
                    let is = src.ast.span(i);
                    let name = self.out.arrays[aid].name.clone();
                    self.errors.push(
                        CheckError::IndexOutOfRange {
                            name,
                            dim: dim + 1,
                            value: v,
                            last: n - 1,
                            span: is,
                            site: self.site(is),
                        }
                        .to_diag(),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        ok.then_some(off)
    }

    /// Whether unrolling may go on; reports the limit once when it is passed.
    fn budget(&mut self, span: Span) -> bool {
        if self.over_budget {
            return false;
        }
        if self.out.exprs.len() as u64 > super::limits::MAX_NODES {
            self.over_budget = true;
            self.errors.push(CheckError::UnrollTooLarge { limit: super::limits::MAX_NODES, span }.to_diag());
            return false;
        }
        true
    }

    /// `h[i] := rhs;` (or `y[0] := ...`, `w[i, 2] := ...`): one equation per element that the
    /// target's index variables reach, the rhs lowered with them bound.
    #[allow(clippy::too_many_arguments)]
    fn array_equation(
        &mut self,
        src: Src,
        scope: usize,
        target: &ast::Path,
        index: &[ast::ExprId],
        rhs: ast::ExprId,
        span: Span,
        two_way: bool,
    ) {
        let ast = src.ast;
        let Some(aid) = self.target_array(scope, target) else { return };
        let shape = self.out.arrays[aid].shape.clone();
        if index.len() != shape.len() {
            let name = self.out.arrays[aid].name.clone();
            self.errors.push(
                CheckError::WrongIndexCount { name, expected: shape.len(), found: index.len(), span: target.span }
                    .to_diag(),
            );
            return;
        }
        // Each subscript is a fresh name (a binder that runs over its dimension) or a constant.
        let mut binders: Vec<(usize, String)> = Vec::new();
        for (dim, &i) in index.iter().enumerate() {
            if matches!(ast.expr(i).kind, ExprKind::Name) {
                let name = ast.text_of(src.text, i);
                if !self.scopes[scope].names.contains_key(name) {
                    if binders.iter().any(|(_, b)| b == name) {
                        self.errors.push(
                            CheckError::DuplicateIndexVar { name: name.to_string(), span: target.span }.to_diag(),
                        );
                        return;
                    }
                    binders.push((dim, name.to_string()));
                }
            }
        }
        let count: usize = binders.iter().map(|&(d, _)| shape[d]).product();
        let no_later = HashMap::new();
        let base = self.index_env.len();
        self.index_env.extend(binders.iter().map(|(_, n)| (n.clone(), 0)));
        for k in 0..count {
            if !self.budget(span) {
                break;
            }
            // The k-th combination of the binders' values, the last binder fastest.
            let mut rest = k;
            for (b, &(d, _)) in binders.iter().enumerate().rev() {
                self.index_env[base + b].1 = (rest % shape[d]) as i64;
                rest /= shape[d];
            }
            let Some(off) = self.offset(src, scope, aid, index, target.span) else { break };
            let id = self.out.arrays[aid].first + off;
            let r = self.lower(src, scope, rhs, Ctx::Equation, &no_later);
            self.set_equation(id, r, target.span, two_way);
        }
        self.index_env.truncate(base);
    }

    /// The array of neurons an array equation defines, reporting why when it cannot be one.
    fn target_array(&mut self, scope: usize, target: &ast::Path) -> Option<usize> {
        let entity = if target.parts.len() == 1 {
            match self.scopes[scope].names.get(&target.parts[0].name).copied() {
                Some((e, _)) => e,
                None => {
                    self.undeclared_target(scope, target);
                    return None;
                }
            }
        } else {
            self.resolve(scope, target)?
        };
        let aid = match entity {
            Entity::Array(aid) if self.out.arrays[aid].kind == ir::ArrayKind::Neuron => aid,
            Entity::Array(aid) => {
                let decl = self.out.arrays[aid].span;
                self.errors
                    .push(CheckError::EquationForParam { name: target.dotted(), span: target.span, decl }.to_diag());
                return None;
            }
            _ => {
                self.errors.push(CheckError::NotAnArray { name: target.dotted(), span: target.span }.to_diag());
                return None;
            }
        };
        let first = self.out.arrays[aid].first;
        let owner = if target.parts.len() == 1 { Some(scope) } else { self.owner_scope(scope, target) }?;
        let is_input = self.scopes[owner].inputs.contains(&first);
        if target.parts.len() == 1 && is_input {
            let decl = self.out.arrays[aid].span;
            self.errors.push(CheckError::EquationForInput { name: target.dotted(), span: target.span, decl }.to_diag());
            return None;
        }
        if target.parts.len() > 1 && !is_input {
            self.not_an_input(target, Vec::new());
            return None;
        }
        Some(aid)
    }

    /// An array without its index: reported, standing in as 0.
    fn unindexed(&mut self, aid: usize, span: Span) -> Expr {
        let a = &self.out.arrays[aid];
        let shape = a.shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ");
        let name = a.name.rsplit('.').next().unwrap_or(&a.name).to_string();
        self.errors.push(CheckError::ArrayNotIndexed { name, shape, span }.to_diag());
        Expr::Const(0.0)
    }

    /// `x[j]`, `lstm.kernel[j, H + i]`: the element's param or neuron.
    fn element(&mut self, src: Src, scope: usize, ix: &ast::Index, span: Span, ctx: Ctx) -> Expr {
        let entity = if ix.base.parts.len() == 1 {
            let name = &ix.base.parts[0];
            self.resolve_name(scope, &name.name, name.span)
        } else {
            self.resolve(scope, &ix.base)
        };
        let aid = match entity {
            Some(Entity::Array(aid)) => aid,
            Some(_) => {
                self.errors.push(CheckError::NotAnArray { name: ix.base.dotted(), span }.to_diag());
                return Expr::Const(0.0);
            }
            None => return Expr::Const(0.0),
        };
        let Some(off) = self.offset(src, scope, aid, &ix.index, span) else { return Expr::Const(0.0) };
        let a = &self.out.arrays[aid];
        let id = a.first + off;
        match (a.kind, ctx) {
            (ir::ArrayKind::Param, _) => Expr::Param(id),
            (ir::ArrayKind::Neuron, Ctx::Equation) => Expr::Neuron(id),
            (ir::ArrayKind::Neuron, Ctx::Constant(what)) => {
                let name = self.out.neurons[id].name.clone();
                self.errors.push(CheckError::NeuronInConstant { name, what, span }.to_diag());
                Expr::Const(0.0)
            }
        }
    }

    /// `sum(j, body)` or `sum(j, N, body)`: the body lowered once per value of `j`, added up.
    fn sum(
        &mut self,
        src: Src,
        scope: usize,
        call: &ast::Call,
        span: Span,
        ctx: Ctx,
        later_params: &HashMap<&str, Span>,
    ) -> ir::ExprId {
        let ast = src.ast;
        let zero = |this: &mut Self| this.push(Expr::Const(0.0), span);
        let (var, count, body) = match call.args[..] {
            [v, b] => (v, None, b),
            [v, n, b] => (v, Some(n), b),
            _ => {
                self.errors.push(CheckError::BadSum { span }.to_diag());
                return zero(self);
            }
        };
        if !matches!(ast.expr(var).kind, ExprKind::Name) {
            self.errors.push(CheckError::BadSum { span }.to_diag());
            return zero(self);
        }
        let name = ast.text_of(src.text, var).to_string();
        let n = match count {
            Some(c) => match self.index_value(src, scope, c) {
                Some(n) if n >= 0 => n as usize,
                Some(n) => {
                    self.errors.push(CheckError::BadIndex { value: n as f64, span: ast.span(c) }.to_diag());
                    return zero(self);
                }
                None => return zero(self),
            },
            None => match self.sum_range(src, scope, &name, body, span) {
                Some(n) => n,
                None => return zero(self),
            },
        };
        let mut acc: Option<ir::ExprId> = None;
        self.index_env.push((name, 0));
        let at = self.index_env.len() - 1;
        for k in 0..n {
            if !self.budget(span) {
                break;
            }
            self.index_env[at].1 = k as i64;
            let t = self.lower(src, scope, body, ctx, later_params);
            acc = Some(match acc {
                None => t,
                Some(a) => self.push(Expr::Add(a, t), span),
            });
        }
        self.index_env.truncate(at);
        acc.unwrap_or_else(|| zero(self))
    }

    /// How far `var` runs in `body`: the size of every dimension it indexes alone there.
    fn sum_range(&mut self, src: Src, scope: usize, var: &str, body: ast::ExprId, span: Span) -> Option<usize> {
        let ast = src.ast;
        let mut found: Vec<(usize, Span)> = Vec::new();
        let mut stack = vec![body];
        while let Some(id) = stack.pop() {
            match &ast.expr(id).kind {
                ExprKind::Num(_) | ExprKind::Name | ExprKind::Path(_) => {}
                ExprKind::Neg(a) | ExprKind::Paren(a) => stack.push(*a),
                ExprKind::Bin(_, a, b) => stack.extend([*a, *b]),
                ExprKind::Call(c) => stack.extend(c.args.iter().copied()),
                ExprKind::Index(ix) => {
                    stack.extend(ix.index.iter().copied());
                    let Some(aid) = self.quiet_array(scope, &ix.base) else { continue };
                    for (dim, &i) in ix.index.iter().enumerate() {
                        if matches!(ast.expr(i).kind, ExprKind::Name)
                            && ast.text_of(src.text, i) == var
                            && let Some(&n) = self.out.arrays[aid].shape.get(dim)
                        {
                            found.push((n, ast.span(i)));
                        }
                    }
                }
            }
        }
        let Some(&(n, _)) = found.first() else {
            self.errors.push(CheckError::SumRangeUnknown { index: var.to_string(), span }.to_diag());
            return None;
        };
        if found.iter().all(|&(m, _)| m == n) {
            return Some(n);
        }
        let mut sizes: Vec<usize> = found.iter().map(|&(m, _)| m).collect();
        sizes.sort_unstable();
        sizes.dedup();
        let mut uses = Vec::new();
        for &s in &sizes {
            if let Some(&(_, sp)) = found.iter().find(|&&(m, _)| m == s) {
                uses.push(sp);
            }
        }
        let sizes = sizes.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(" and ");
        self.errors.push(CheckError::SumRangeMismatch { index: var.to_string(), sizes, span, uses }.to_diag());
        None
    }

    /// The array a path names, without reporting anything when it names none.
    fn quiet_array(&self, scope: usize, path: &ast::Path) -> Option<usize> {
        let mut cur = scope;
        for (i, part) in path.parts.iter().enumerate() {
            let (entity, _) = self.scopes[cur].names.get(&part.name).copied()?;
            match entity {
                Entity::Inst(child) if i + 1 < path.parts.len() => cur = child,
                Entity::Array(aid) if i + 1 == path.parts.len() => return Some(aid),
                _ => return None,
            }
        }
        None
    }

    /// The outermost instantiation, when an error at `span` lies in another file than it.
    fn site(&self, span: Span) -> Option<Span> {
        self.sites.first().copied().filter(|site| site.file != span.file)
    }

    fn new_neuron(&mut self, n: ir::Neuron) -> NeuronId {
        self.out.neurons.push(n);
        self.two_way.push(false);
        self.out.neurons.len() - 1
    }

    fn constant_or_zero(
        &mut self,
        src: Src,
        scope: usize,
        e: Option<ast::ExprId>,
        what: &'static str,
        at: Span,
    ) -> ir::ExprId {
        let ast = src.ast;
        match e {
            Some(e) => {
                let id = self.lower(src, scope, e, Ctx::Constant(what), &HashMap::new());
                let v = self.out.exprs.eval(id, &[], &self.param_values);
                if !v.is_finite() {
                    let span = ast.span(e);
                    self.errors.push(CheckError::NotFinite { what, value: v, span, site: self.site(span) }.to_diag());
                }
                id
            }
            None => self.push(Expr::Const(0.0), at),
        }
    }

    /// Reports a duplicate; true when the name is free.
    fn declare_check(&mut self, scope: usize, name: &ast::Ident) -> bool {
        if let Some((_, other)) = self.scopes[scope].names.get(&name.name) {
            // Params are declared before everything else, so the one seen first need not be the
            // one written first: report them in source order.
            let (first, second) =
                if other.start <= name.span.start { (*other, name.span) } else { (name.span, *other) };
            self.errors.push(CheckError::DuplicateName { name: name.name.clone(), first, second }.to_diag());
            return false;
        }
        true
    }

    fn declare(&mut self, scope: usize, name: &ast::Ident, e: Entity) {
        let s = &mut self.scopes[scope];
        s.names.insert(name.name.clone(), (e, name.span));
        s.order.push(name.name.clone());
    }

    /// Elaborates `inst NAME = circuit(args)`; `None` when it cannot be.
    fn instance(
        &mut self,
        src: Src,
        scope: usize,
        circuit: &ast::Ident,
        inst_args: &[ast::Arg],
        span: Span,
        prefix: &str,
    ) -> Option<usize> {
        let Some((file, circ)) = self.lib.lookup(&circuit.name) else {
            self.errors.push(
                CheckError::UnknownCircuit {
                    name: circuit.name.clone(),
                    span: circuit.span,
                    // Past the errors that are shown, skip the work of listing (and sorting) them.
                    known: if shown(self.errors) { self.lib.names() } else { Vec::new() },
                }
                .to_diag(),
            );
            return None;
        };
        if self.on_stack.contains(&circuit.name) {
            let start = self.stack.iter().position(|c| *c == circuit.name).unwrap_or(0);
            let mut chain: Vec<String> = self.stack[start..].to_vec();
            chain.push(circuit.name.clone());
            self.errors.push(CheckError::RecursiveInstance { chain, span }.to_diag());
            return None;
        }
        let child = &self.lib.asts[file].circuits[circ];
        let child_params: Vec<String> = child
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Param { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect();
        let mut args: HashMap<String, ir::ExprId> = HashMap::new();
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for a in inst_args {
            if let Some(first) = seen.get(a.name.name.as_str()) {
                self.errors.push(
                    CheckError::DuplicateArg { name: a.name.name.clone(), first: *first, second: a.name.span }
                        .to_diag(),
                );
                continue;
            }
            seen.insert(&a.name.name, a.name.span);
            if !child_params.contains(&a.name.name) {
                self.errors.push(
                    CheckError::UnknownArg {
                        circuit: circuit.name.clone(),
                        name: a.name.name.clone(),
                        span: a.name.span,
                        params: child_params.clone(),
                    }
                    .to_diag(),
                );
                continue;
            }
            let before = self.errors.pushed();
            let v = self.lower(src, scope, a.value, Ctx::Constant("instance argument"), &HashMap::new());
            // A broken argument stands in as 0; leave the param at its default instead, so that
            // the error does not cascade into the instantiated circuit (say, a delay of 1 / 0).
            if self.errors.pushed() == before {
                args.insert(a.name.name.clone(), v);
            }
        }
        self.sites.push(span);
        let scope = self.circuit(file, circ, prefix, &args);
        self.sites.pop();
        Some(scope)
    }

    /// Resolves an equation's target to the neuron it defines, reporting why when it cannot.
    fn equation_target(&mut self, scope: usize, target: &ast::Path) -> Option<NeuronId> {
        let first = &target.parts[0];
        let Some((entity, decl)) = self.scopes[scope].names.get(&first.name).copied() else {
            self.undeclared_target(scope, target);
            return None;
        };
        if target.parts.len() == 1 {
            return match entity {
                Entity::Neuron(id) if self.scopes[scope].inputs.contains(&id) => {
                    self.errors.push(
                        CheckError::EquationForInput { name: first.name.clone(), span: target.span, decl }.to_diag(),
                    );
                    None
                }
                Entity::Neuron(id) => Some(id),
                Entity::Param(_) => {
                    self.errors.push(
                        CheckError::EquationForParam { name: first.name.clone(), span: target.span, decl }.to_diag(),
                    );
                    None
                }
                Entity::Inst(child) => {
                    self.errors.push(
                        CheckError::InstanceNotValue {
                            name: first.name.clone(),
                            span: target.span,
                            members: if shown(self.errors) { self.neuron_members(child) } else { Vec::new() },
                        }
                        .to_diag(),
                    );
                    None
                }
                Entity::Array(aid) => {
                    self.unindexed(aid, target.span);
                    None
                }
            };
        }
        let id = self.resolve(scope, target)?;
        if let Entity::Array(aid) = id {
            self.unindexed(aid, target.span);
            return None;
        }
        let Entity::Neuron(id) = id else {
            self.not_an_input(target, Vec::new());
            return None;
        };
        // The owner scope is the one reached by all but the last part.
        let owner = self.owner_scope(scope, target)?;
        if self.scopes[owner].inputs.contains(&id) {
            Some(id)
        } else {
            let inputs = self.scopes[owner]
                .inputs
                .iter()
                .map(|&i| {
                    let n = &self.out.neurons[i].name;
                    n.rsplit('.').next().unwrap_or(n).to_string()
                })
                .collect();
            self.not_an_input(target, inputs);
            None
        }
    }

    /// Reports an equation whose target's first name nothing in `scope` declares.
    fn undeclared_target(&mut self, scope: usize, target: &ast::Path) {
        let first = &target.parts[0].name;
        let suggestion = suggest_if_shown(self.errors, first, &self.scopes[scope].order);
        self.errors
            .push(CheckError::EquationForUndeclared { name: target.dotted(), span: target.span, suggestion }.to_diag());
    }

    /// Reports an equation for `inst.member` where the member is no input of the instance;
    /// `inputs` are the instance's inputs, for the help (empty when not worth listing).
    fn not_an_input(&mut self, target: &ast::Path, inputs: Vec<String>) {
        let parts = &target.parts[..target.parts.len().saturating_sub(1)];
        let inst = parts.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(".");
        self.errors.push(
            CheckError::EquationForInstanceNeuron { path: target.dotted(), inst, span: target.span, inputs }.to_diag(),
        );
    }

    /// The members of scope `s` for a help text: outputs, other neurons, inputs, instances,
    /// then params (each group in declaration order), so that the likely ones come first.
    fn members_for_help(&self, s: usize) -> Vec<String> {
        let scope = &self.scopes[s];
        let rank = |name: &String| match scope.names.get(name).map(|(e, _)| *e) {
            Some(Entity::Neuron(id)) if self.out.neurons[id].output => 0,
            Some(Entity::Neuron(id)) if !scope.inputs.contains(&id) => 1,
            Some(Entity::Neuron(_)) => 2,
            Some(Entity::Array(a)) if self.out.arrays[a].kind == ir::ArrayKind::Neuron => 1,
            Some(Entity::Inst(_)) => 3,
            Some(Entity::Param(_)) | Some(Entity::Array(_)) | None => 4,
        };
        let mut members = scope.order.clone();
        members.sort_by_key(rank);
        members
    }

    /// The neurons of scope `s`, outputs first.
    fn neuron_members(&self, s: usize) -> Vec<String> {
        let scope = &self.scopes[s];
        self.members_for_help(s)
            .into_iter()
            .filter(|m| match scope.names.get(m) {
                Some((Entity::Neuron(_), _)) => true,
                Some((Entity::Array(a), _)) => self.out.arrays[*a].kind == ir::ArrayKind::Neuron,
                _ => false,
            })
            .collect()
    }

    fn owner_scope(&self, scope: usize, path: &ast::Path) -> Option<usize> {
        let mut cur = scope;
        for part in &path.parts[..path.parts.len() - 1] {
            match self.scopes[cur].names.get(&part.name) {
                Some((Entity::Inst(child), _)) => cur = *child,
                _ => return None,
            }
        }
        Some(cur)
    }

    /// Resolves a plain name to what it stands for.
    fn resolve_name(&mut self, scope: usize, name: &str, span: Span) -> Option<Entity> {
        match self.scopes[scope].names.get(name) {
            Some((entity, _)) => Some(*entity),
            None => {
                if !self.scopes[scope].broken {
                    self.unknown_name(scope, name, span);
                }
                None
            }
        }
    }

    fn unknown_name(&mut self, scope: usize, name: &str, span: Span) {
        let suggestion = suggest_if_shown(self.errors, name, &self.scopes[scope].order);
        self.errors.push(CheckError::UnknownName { name: name.to_string(), span, suggestion }.to_diag());
    }

    /// Resolves a (dotted) name to what it stands for.
    fn resolve(&mut self, scope: usize, path: &ast::Path) -> Option<Entity> {
        let mut cur = scope;
        for (i, part) in path.parts.iter().enumerate() {
            let Some((entity, _)) = self.scopes[cur].names.get(&part.name).copied() else {
                let s = &self.scopes[cur];
                if s.broken {
                    return None;
                }
                if i == 0 {
                    self.unknown_name(cur, &part.name, part.span);
                } else {
                    self.errors.push(
                        CheckError::UnknownMember {
                            inst: path.parts[..i].iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join("."),
                            circuit: s.circuit.clone(),
                            member: part.name.clone(),
                            span: part.span,
                            members: if shown(self.errors) { self.members_for_help(cur) } else { Vec::new() },
                        }
                        .to_diag(),
                    );
                }
                return None;
            };
            if i + 1 == path.parts.len() {
                return Some(entity);
            }
            match entity {
                Entity::Inst(child) => cur = child,
                _ => {
                    self.errors.push(
                        CheckError::NotAnInstance {
                            name: part.name.clone(),
                            member: path.parts[i + 1].name.clone(),
                            span: path.span,
                        }
                        .to_diag(),
                    );
                    return None;
                }
            }
        }
        None
    }

    /// Lowers an AST expression into the IR arena. On an error, reports it and stands in a 0.
    ///
    /// Iterative (an explicit stack in place of recursion), so that a sum of 100,000 terms, a
    /// left-leaning chain as deep as it is long, cannot overflow the machine stack. Nodes are
    /// lowered, and errors reported, in the order a recursive walk would take: operands left to
    /// right, then the node.
    fn lower(
        &mut self,
        src: Src,
        scope: usize,
        id: ast::ExprId,
        ctx: Ctx,
        later_params: &HashMap<&str, Span>,
    ) -> ir::ExprId {
        let ast = src.ast;
        // The buffers of the last walk (a sum's body, lowered from inside this walk, takes
        // empty ones and leaves its own).
        let (mut steps, mut done) = std::mem::take(&mut self.walk);
        steps.clear();
        done.clear();
        steps.push(Step::Visit(id));
        while let Some(step) = steps.pop() {
            match step {
                Step::Visit(id) => match &ast.expr(id).kind {
                    // A parenthesised expression is its content.
                    ExprKind::Paren(a) => steps.push(Step::Visit(*a)),
                    ExprKind::Neg(a) => steps.extend([Step::Build(id), Step::Visit(*a)]),
                    ExprKind::Bin(_, a, b) => steps.extend([Step::Build(id), Step::Visit(*b), Step::Visit(*a)]),
                    // A sum binds its index: its body is lowered once per value (see `sum`).
                    ExprKind::Call(call) if call.func.name == "sum" => {
                        let r = self.sum(src, scope, call, ast.span(id), ctx, later_params);
                        done.push(r);
                    }
                    ExprKind::Call(call) => {
                        steps.push(Step::Build(id));
                        steps.extend(call.args.iter().rev().map(|a| Step::Visit(*a)));
                    }
                    ExprKind::Num(_) | ExprKind::Name | ExprKind::Path(_) | ExprKind::Index(_) => {
                        let node = self.leaf(src, scope, id, ctx, later_params);
                        done.push(self.push(node, ast.span(id)));
                    }
                },
                Step::Build(id) => {
                    let span = ast.span(id);
                    let node = self.node(&ast.expr(id).kind, span, &mut done);
                    done.push(self.push(node, span));
                }
            }
        }
        // The walk leaves exactly the root's value (a malformed arena would leave none: a 0).
        let root = match done.pop() {
            Some(root) => root,
            None => self.push(Expr::Const(0.0), ast.span(id)),
        };
        self.walk = (steps, done);
        root
    }

    /// The IR node of an interior AST node whose operands are the last ones in `done` (taken).
    fn node(&mut self, kind: &ExprKind, span: Span, done: &mut Vec<ir::ExprId>) -> Expr {
        match kind {
            ExprKind::Neg(_) => Expr::Neg(done.pop().unwrap_or(0)),
            ExprKind::Bin(op, _, _) => {
                // Popped, not split off: a node must not cost an allocation.
                let b = done.pop().unwrap_or(0);
                let a = done.pop().unwrap_or(0);
                match op {
                    BinOp::Add => Expr::Add(a, b),
                    BinOp::Sub => Expr::Sub(a, b),
                    BinOp::Mul => Expr::Mul(a, b),
                    BinOp::Div => Expr::Div(a, b),
                }
            }
            ExprKind::Call(call) => {
                let f = &call.func;
                let lowered = done.split_off(done.len().saturating_sub(call.args.len()));
                match Func::from_name(&f.name) {
                    None => {
                        self.errors.push(CheckError::UnknownFunction { name: f.name.clone(), span: f.span }.to_diag());
                        Expr::Const(0.0)
                    }
                    Some(func) if func.arity() != lowered.len() => {
                        self.errors.push(
                            CheckError::WrongArity {
                                func: func.name(),
                                expected: func.arity(),
                                found: lowered.len(),
                                span,
                            }
                            .to_diag(),
                        );
                        Expr::Const(0.0)
                    }
                    Some(func) => {
                        let mut slots = [0; 3];
                        slots[..lowered.len()].copy_from_slice(&lowered);
                        Expr::Call(func, slots)
                    }
                }
            }
            // Leaves and parentheses are not built (see `lower`).
            ExprKind::Num(_) | ExprKind::Name | ExprKind::Path(_) | ExprKind::Paren(_) | ExprKind::Index(_) => {
                Expr::Const(0.0)
            }
        }
    }

    /// The IR node of a number or a name.
    fn leaf(&mut self, src: Src, scope: usize, id: ast::ExprId, ctx: Ctx, later_params: &HashMap<&str, Span>) -> Expr {
        let ast = src.ast;
        let span = ast.span(id);
        let entity = match &ast.expr(id).kind {
            ExprKind::Num(v) => return Expr::Const(*v),
            ExprKind::Index(ix) => return self.element(src, scope, ix, span, ctx),
            ExprKind::Name => {
                let name = ast.text_of(src.text, id);
                if let Some((_, v)) = self.index_env.iter().rev().find(|(n, _)| n == name) {
                    return Expr::Const(*v as f64);
                }
                // One lookup in the common case: the name is declared.
                if let Some((entity, _)) = self.scopes[scope].names.get(name) {
                    Some(*entity)
                } else if let Some(decl) = later_params.get(name) {
                    let name = name.to_string();
                    self.errors.push(CheckError::UsedBeforeDecl { name, span, decl: *decl }.to_diag());
                    return Expr::Const(0.0);
                } else {
                    self.resolve_name(scope, name, span)
                }
            }
            ExprKind::Path(p) => self.resolve(scope, p),
            _ => return Expr::Const(0.0),
        };
        let dotted = || match &ast.expr(id).kind {
            ExprKind::Path(p) => p.dotted(),
            _ => ast.text_of(src.text, id).to_string(),
        };
        match entity {
            Some(Entity::Param(id)) => Expr::Param(id),
            Some(Entity::Neuron(id)) => match ctx {
                Ctx::Equation => Expr::Neuron(id),
                Ctx::Constant(what) => {
                    self.errors.push(CheckError::NeuronInConstant { name: dotted(), what, span }.to_diag());
                    Expr::Const(0.0)
                }
            },
            Some(Entity::Inst(child)) => {
                self.errors.push(
                    CheckError::InstanceNotValue {
                        name: dotted(),
                        span,
                        members: if shown(self.errors) { self.neuron_members(child) } else { Vec::new() },
                    }
                    .to_diag(),
                );
                Expr::Const(0.0)
            }
            Some(Entity::Array(aid)) => self.unindexed(aid, span),
            None => Expr::Const(0.0),
        }
    }
}
