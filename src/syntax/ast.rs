//! The abstract syntax tree, with byte spans on every node.
//!
//! Expressions live in an arena ([`Ast::exprs`]) and refer to each other by [`ExprId`]: a program
//! of 200,000 nested parentheses is a long vector, not a deep chain of boxes, so building, walking
//! and dropping it never recurses on the machine stack. Children are always pushed before their
//! parent, which lets [`Ast::depths`] compute nesting depths in one forward pass.

use crate::source::Span;

/// Index of an expression in [`Ast::exprs`].
pub type ExprId = usize;

/// A name with the place it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it stands.
    pub span: Span,
}

/// A possibly dotted name: `y1`, `osc.y1`, `leg.pd.e`.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// The dotted parts, at least one.
    pub parts: Vec<Ident>,
    /// The whole path.
    pub span: Span,
}

impl Path {
    /// The path as written, parts joined by dots.
    pub fn dotted(&self) -> String {
        let names: Vec<&str> = self.parts.iter().map(|p| p.name.as_str()).collect();
        names.join(".")
    }
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
}

/// One expression node.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal, already known to be finite.
    Num(f64),
    /// A name: a neuron, a param, or a member of an instance. Boxed, like `Call`, to keep every
    /// node small: a 100,000-neuron circuit has over a million of them.
    Path(Box<Path>),
    /// Unary minus.
    Neg(ExprId),
    /// A binary operation.
    Bin(BinOp, ExprId, ExprId),
    /// A builtin function call `name(args)`.
    Call(Box<Call>),
    /// A parenthesised expression, kept so that spans and pretty-printing follow the source.
    Paren(ExprId),
}

/// A call `func(args)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    /// The function's name.
    pub func: Ident,
    /// The arguments.
    pub args: Vec<ExprId>,
}

/// An expression node and its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it is.
    pub span: Span,
}

/// `name = value` in an instance's argument list.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The child's param.
    pub name: Ident,
    /// Its value, a constant expression over the parent's params.
    pub value: ExprId,
}

/// Which kind of neuron a declaration makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NeuronDecl {
    /// `var`: an internal neuron.
    Var,
    /// `output`: a neuron the environment reads (a motor).
    Output,
}

/// One statement inside a circuit.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `var NAME(EPS) = INIT;` or `output NAME(EPS) = INIT;`
    Neuron {
        /// `var` or `output`.
        decl: NeuronDecl,
        /// The neuron's name.
        name: Ident,
        /// Its delay, a constant expression.
        eps: ExprId,
        /// Its initial value, a constant expression; 0 when omitted.
        init: Option<ExprId>,
        /// The whole statement.
        span: Span,
    },
    /// `input NAME;` or `input NAME = DEFAULT;`: a neuron set from outside (a sensor).
    Input {
        /// The port's name.
        name: Ident,
        /// Value used when nothing drives it.
        default: Option<ExprId>,
        /// The whole statement.
        span: Span,
    },
    /// `param NAME = VALUE;`
    Param {
        /// The param's name.
        name: Ident,
        /// Its default, a constant expression.
        value: ExprId,
        /// The whole statement.
        span: Span,
    },
    /// `inst NAME = CIRCUIT(ARG = VALUE, ...);`
    Inst {
        /// The instance's name.
        name: Ident,
        /// The circuit instantiated.
        circuit: Ident,
        /// Param overrides.
        args: Vec<Arg>,
        /// The whole statement.
        span: Span,
    },
    /// `TARGET := RHS;`
    Equation {
        /// The neuron the equation defines.
        target: Path,
        /// Its right-hand side.
        rhs: ExprId,
        /// The whole statement.
        span: Span,
    },
}

impl Item {
    /// The span of the whole statement.
    pub fn span(&self) -> Span {
        match self {
            Item::Neuron { span, .. }
            | Item::Input { span, .. }
            | Item::Param { span, .. }
            | Item::Inst { span, .. }
            | Item::Equation { span, .. } => *span,
        }
    }
}

/// `@attr circuit NAME { items }`
#[derive(Clone, Debug, PartialEq)]
pub struct Circuit {
    /// Attributes such as `@two_way`.
    pub attrs: Vec<Ident>,
    /// The circuit's name.
    pub name: Ident,
    /// Its statements in source order.
    pub items: Vec<Item>,
    /// The whole block.
    pub span: Span,
}

/// A parsed file: its circuits and the expression arena they share.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ast {
    /// Circuits in source order.
    pub circuits: Vec<Circuit>,
    /// Every expression of the file.
    pub exprs: Vec<Expr>,
}

impl Ast {
    /// Pushes an expression and returns its id.
    pub fn push(&mut self, kind: ExprKind, span: Span) -> ExprId {
        self.exprs.push(Expr { kind, span });
        self.exprs.len() - 1
    }

    /// The expression with this id.
    pub fn expr(&self, id: ExprId) -> &Expr {
        &self.exprs[id]
    }

    /// Nesting depth of every expression (a leaf has depth 1), in one pass without recursion.
    pub fn depths(&self) -> Vec<u32> {
        let mut depth = vec![0u32; self.exprs.len()];
        for (i, e) in self.exprs.iter().enumerate() {
            let d = match &e.kind {
                ExprKind::Num(_) | ExprKind::Path(_) => 0,
                ExprKind::Neg(a) | ExprKind::Paren(a) => depth[*a],
                ExprKind::Bin(_, a, b) => depth[*a].max(depth[*b]),
                ExprKind::Call(call) => call.args.iter().map(|a| depth[*a]).max().unwrap_or(0),
            };
            depth[i] = d.saturating_add(1);
        }
        depth
    }
}
