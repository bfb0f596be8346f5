//! The expression arena of the IR and the builtin functions.

use super::{NeuronId, ParamId};

/// Index of an expression in an [`Arena`].
pub type ExprId = u32;

/// A builtin function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func {
    /// Hyperbolic tangent.
    Tanh,
    /// Logistic function `1 / (1 + e^-x)`.
    Sigmoid,
    /// Absolute value.
    Abs,
    /// Exponential.
    Exp,
    /// Sine (for constants such as an oscillator's initial phase; CPGs make their own sines).
    Sin,
    /// Cosine.
    Cos,
    /// Heaviside step: 1 for `x >= 0`, else 0 (a threshold).
    Step,
    /// The smaller of two values.
    Min,
    /// The larger of two values.
    Max,
    /// `clamp(x, lo, hi)`: `x` limited to `[lo, hi]`.
    Clamp,
}

impl Func {
    /// Every builtin, for lookups and completion.
    pub const ALL: [Func; 10] = [
        Func::Tanh,
        Func::Sigmoid,
        Func::Abs,
        Func::Exp,
        Func::Sin,
        Func::Cos,
        Func::Step,
        Func::Min,
        Func::Max,
        Func::Clamp,
    ];

    /// The name used in source.
    pub fn name(self) -> &'static str {
        match self {
            Func::Tanh => "tanh",
            Func::Sigmoid => "sigmoid",
            Func::Abs => "abs",
            Func::Exp => "exp",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Step => "step",
            Func::Min => "min",
            Func::Max => "max",
            Func::Clamp => "clamp",
        }
    }

    /// The builtin with this source name.
    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Tanh | Func::Sigmoid | Func::Abs | Func::Exp | Func::Sin | Func::Cos | Func::Step => 1,
            Func::Min | Func::Max => 2,
            Func::Clamp => 3,
        }
    }

    /// Applies the function; `args` has [`Func::arity`] values (unused slots are ignored).
    pub fn apply(self, args: [f64; 3]) -> f64 {
        let [a, b, c] = args;
        match self {
            Func::Tanh => super::math::tanh(a),
            Func::Sigmoid => super::math::sigmoid(a),
            Func::Abs => a.abs(),
            Func::Exp => a.exp(),
            Func::Sin => a.sin(),
            Func::Cos => a.cos(),
            Func::Step => {
                if a >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Func::Min => a.min(b),
            Func::Max => a.max(b),
            // Written out rather than f64::clamp, which panics when lo > hi or either is NaN.
            Func::Clamp => a.max(b).min(c),
        }
    }
}

/// One IR expression node; operands are ids of earlier nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Expr {
    /// A constant.
    Const(f64),
    /// A param's current value.
    Param(ParamId),
    /// A neuron's current value.
    Neuron(NeuronId),
    /// `-a`
    Neg(ExprId),
    /// `a + b`
    Add(ExprId, ExprId),
    /// `a - b`
    Sub(ExprId, ExprId),
    /// `a * b`
    Mul(ExprId, ExprId),
    /// `a / b`
    Div(ExprId, ExprId),
    /// A builtin call; the first `arity` argument slots are used.
    Call(Func, [ExprId; 3]),
}

/// The expression store of a circuit. Operands always have smaller ids than their users.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Arena {
    nodes: Vec<Expr>,
}

impl Arena {
    /// Adds a node.
    pub fn push(&mut self, e: Expr) -> ExprId {
        self.nodes.push(e);
        (self.nodes.len() - 1) as ExprId
    }

    /// The node with this id.
    pub fn get(&self, id: ExprId) -> Expr {
        self.nodes[id as usize]
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The direct operands of a node.
    pub fn operands(&self, id: ExprId) -> impl Iterator<Item = ExprId> {
        let (ops, n): ([ExprId; 3], usize) = match self.get(id) {
            Expr::Const(_) | Expr::Param(_) | Expr::Neuron(_) => ([0; 3], 0),
            Expr::Neg(a) => ([a, 0, 0], 1),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => ([a, b, 0], 2),
            Expr::Call(f, args) => (args, f.arity()),
        };
        ops.into_iter().take(n)
    }

    /// Every node reachable from `root`, each once, operands before users.
    pub fn subtree(&self, root: ExprId) -> Vec<ExprId> {
        let mut out = Vec::new();
        self.subtree_into(root, &mut out, &mut Vec::new());
        out
    }

    /// [`Arena::subtree`] into `out` (cleared first), with `stack` as the walk's scratch: for
    /// callers that walk every equation of a large circuit, without two allocations each.
    pub fn subtree_into(&self, root: ExprId, out: &mut Vec<ExprId>, stack: &mut Vec<ExprId>) {
        // Most equations are a few dozen nodes: those are deduplicated by a scan of `out`,
        // without the hash set (which was a third of `rnnc check`'s time on 100,000 neurons).
        const SMALL: usize = 32;
        let mut seen: Option<std::collections::HashSet<ExprId>> = None;
        out.clear();
        stack.clear();
        stack.push(root);
        while let Some(id) = stack.pop() {
            let new = match &mut seen {
                Some(seen) => seen.insert(id),
                None => !out.contains(&id),
            };
            if new {
                out.push(id);
                if seen.is_none() && out.len() > SMALL {
                    seen = Some(out.iter().copied().collect());
                }
                stack.extend(self.operands(id));
            }
        }
        out.sort_unstable();
    }

    /// The neurons an expression reads, sorted, each once.
    pub fn neurons_in(&self, root: ExprId) -> Vec<NeuronId> {
        self.neurons_in_with(root, &mut Vec::new(), &mut Vec::new())
    }

    /// [`Arena::neurons_in`] with the walk's buffers (see [`Arena::subtree_into`]) passed in.
    pub fn neurons_in_with(&self, root: ExprId, nodes: &mut Vec<ExprId>, stack: &mut Vec<ExprId>) -> Vec<NeuronId> {
        // The common factors of a product, without a walk.
        match self.get(root) {
            Expr::Neuron(n) => return vec![n],
            Expr::Const(_) | Expr::Param(_) => return Vec::new(),
            _ => {}
        }
        self.subtree_into(root, nodes, stack);
        let mut v: Vec<NeuronId> = nodes
            .iter()
            .filter_map(|&id| match self.get(id) {
                Expr::Neuron(n) => Some(n),
                _ => None,
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// For every node, whether it reads no neuron (operands come before their users; a malformed
    /// operand counts as a neuron).
    pub fn neuron_free(&self) -> Vec<bool> {
        let mut free = Vec::with_capacity(self.len());
        for id in 0..self.len() as ExprId {
            let f = match self.get(id) {
                Expr::Neuron(_) => false,
                _ => self.operands(id).all(|op| op < id && free[op as usize]),
            };
            free.push(f);
        }
        free
    }

    /// Evaluates an expression given neuron and param values.
    ///
    /// Recursive (the fastest way for the short expressions of real circuits) down to
    /// [`EVAL_RECURSION`] levels; below that the subtree is evaluated with an explicit stack, so
    /// a left-leaning sum of 100,000 terms, which is as deep as it is long, cannot overflow the
    /// machine stack. Both evaluate operands left to right with the same operations, so the
    /// result does not depend on where the switch happens.
    pub fn eval(&self, id: ExprId, neurons: &[f64], params: &[f64]) -> f64 {
        self.eval_at(id, neurons, params, 0)
    }

    fn eval_at(&self, id: ExprId, neurons: &[f64], params: &[f64], depth: u32) -> f64 {
        if depth >= EVAL_RECURSION {
            return self.eval_iterative(id, neurons, params);
        }
        let d = depth + 1;
        match self.get(id) {
            Expr::Const(c) => c,
            Expr::Param(p) => params[p],
            Expr::Neuron(n) => neurons[n],
            Expr::Neg(a) => -self.eval_at(a, neurons, params, d),
            Expr::Add(a, b) => self.eval_at(a, neurons, params, d) + self.eval_at(b, neurons, params, d),
            Expr::Sub(a, b) => self.eval_at(a, neurons, params, d) - self.eval_at(b, neurons, params, d),
            Expr::Mul(a, b) => self.eval_at(a, neurons, params, d) * self.eval_at(b, neurons, params, d),
            Expr::Div(a, b) => self.eval_at(a, neurons, params, d) / self.eval_at(b, neurons, params, d),
            Expr::Call(f, args) => {
                let mut v = [0.0; 3];
                for (slot, a) in v.iter_mut().zip(args).take(f.arity()) {
                    *slot = self.eval_at(a, neurons, params, d);
                }
                f.apply(v)
            }
        }
    }

    /// [`Arena::eval`] with an explicit stack, kept per thread so that the interpreter's
    /// evaluations of a huge equation allocate only the first time.
    fn eval_iterative(&self, id: ExprId, neurons: &[f64], params: &[f64]) -> f64 {
        thread_local! {
            static SCRATCH: std::cell::RefCell<EvalStack> = const { std::cell::RefCell::new(EvalStack::new()) };
        }
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut stack) => stack.eval(self, id, neurons, params),
            // Not reachable (the walk calls nothing that evaluates), but never a panic.
            Err(_) => EvalStack::new().eval(self, id, neurons, params),
        })
    }
}

/// How many levels [`Arena::eval`] recurses before it goes on with an explicit stack.
pub const EVAL_RECURSION: u32 = 64;

/// The buffers of an iterative evaluation: nodes still to visit (and whether their operands are
/// already on the value stack), and the values computed.
struct EvalStack {
    todo: Vec<(ExprId, bool)>,
    values: Vec<f64>,
}

impl EvalStack {
    const fn new() -> Self {
        EvalStack { todo: Vec::new(), values: Vec::new() }
    }

    fn eval(&mut self, arena: &Arena, root: ExprId, neurons: &[f64], params: &[f64]) -> f64 {
        self.todo.clear();
        self.values.clear();
        self.todo.push((root, false));
        let values = &mut self.values;
        let pop = |values: &mut Vec<f64>| values.pop().unwrap_or(f64::NAN);
        while let Some((id, ready)) = self.todo.pop() {
            let e = arena.get(id);
            let v = match e {
                Expr::Const(c) => c,
                Expr::Param(p) => params[p],
                Expr::Neuron(n) => neurons[n],
                _ if !ready => {
                    // Come back to this node once its operands are computed, the first on top.
                    self.todo.push((id, true));
                    let mut ops = [0; 3];
                    let mut n = 0;
                    for op in arena.operands(id) {
                        ops[n] = op;
                        n += 1;
                    }
                    self.todo.extend(ops[..n].iter().rev().map(|&op| (op, false)));
                    continue;
                }
                Expr::Neg(_) => -pop(values),
                Expr::Add(..) | Expr::Sub(..) | Expr::Mul(..) | Expr::Div(..) => {
                    let b = pop(values);
                    let a = pop(values);
                    match e {
                        Expr::Add(..) => a + b,
                        Expr::Sub(..) => a - b,
                        Expr::Mul(..) => a * b,
                        _ => a / b,
                    }
                }
                Expr::Call(f, _) => {
                    let mut v = [0.0; 3];
                    for slot in v[..f.arity()].iter_mut().rev() {
                        *slot = pop(values);
                    }
                    f.apply(v)
                }
            };
            values.push(v);
        }
        pop(values)
    }
}
