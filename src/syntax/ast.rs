//! The abstract syntax tree, with byte spans on every node.
//!
//! Expressions live in an arena ([`Ast::exprs`]) and refer to each other by [`ExprId`]: a program
//! of 200,000 nested parentheses is a long vector, not a deep chain of boxes, so building, walking
//! and dropping it never recurses on the machine stack. Children are always pushed before their
//! parent, which lets [`Ast::depths`] compute nesting depths in one forward pass.
//!
//! Expression nodes are small (24 bytes), since a 100,000-neuron circuit has nearly two million
//! of them: ids and offsets are `u32` (files are limited to 4 GiB), the file is the [`Ast`]'s,
//! and a plain name is no more than its span: its text is the source's (see [`Ast::text_of`]).

use crate::source::{FileId, Span};

/// Index of an expression in [`Ast::exprs`].
pub type ExprId = u32;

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

impl BinOp {
    /// How tightly it binds: 1 for `+` and `-`, 2 for `*` and `/`.
    pub fn precedence(self) -> u8 {
        match self {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
        }
    }
}

/// One expression node.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal, already known to be finite.
    Num(f64),
    /// A plain name (a neuron or a param): the source text of the node's span.
    Name,
    /// A dotted name, a member of an instance (`osc.y1`). Boxed, like `Call`, to keep every node
    /// small.
    Path(Box<Path>),
    /// Unary minus.
    Neg(ExprId),
    /// A binary operation.
    Bin(BinOp, ExprId, ExprId),
    /// A builtin function call `name(args)`.
    Call(Box<Call>),
    /// A parenthesised expression, kept so that spans and pretty-printing follow the source.
    Paren(ExprId),
    /// An element of an array, `x[j]` or `lstm.kernel[j, H + i]`. Boxed to keep nodes small.
    Index(Box<Index>),
}

/// `base[index, ...]`: an element of an array of neurons or params.
#[derive(Clone, Debug, PartialEq)]
pub struct Index {
    /// The array.
    pub base: Path,
    /// One integer expression per dimension, over numbers, params and index variables.
    pub index: Vec<ExprId>,
}

/// A call `func(args)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    /// The function's name.
    pub func: Ident,
    /// The arguments.
    pub args: Vec<ExprId>,
}

/// An expression node and where it is in the [`Ast`]'s file (see [`Ast::span`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Its first byte.
    pub start: u32,
    /// One past its last byte.
    pub end: u32,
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
        /// The sizes of an array of neurons (`var h[H](1);`); empty for one neuron.
        dims: Vec<ExprId>,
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
        /// The sizes of an array of ports (`input x[12];`); empty for one port.
        dims: Vec<ExprId>,
        /// Value used when nothing drives it.
        default: Option<ExprId>,
        /// The whole statement.
        span: Span,
    },
    /// `param NAME = VALUE;`
    Param {
        /// The param's name.
        name: Ident,
        /// The sizes of a param tensor (`param kernel[IN, 4 * H] = 0;`); empty for one param.
        dims: Vec<ExprId>,
        /// Its default, a constant expression (every element's, for a tensor).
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
        /// For an array target, one subscript per dimension: a fresh name (an index variable
        /// that runs over the dimension) or a constant (`h[i] := ...;`, `y[0] := ...;`).
        index: Vec<ExprId>,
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
    /// The file parsed.
    pub file: FileId,
    /// Circuits in source order.
    pub circuits: Vec<Circuit>,
    /// Every expression of the file.
    pub exprs: Vec<Expr>,
}

/// `at` as an offset of an expression node (`syntax::parse` refuses files of 4 GiB or more).
fn offset(at: usize) -> u32 {
    u32::try_from(at).unwrap_or(u32::MAX)
}

impl Ast {
    /// An empty tree of file `file`.
    pub fn new(file: FileId) -> Self {
        Ast { file, ..Ast::default() }
    }

    /// Pushes an expression and returns its id.
    pub fn push(&mut self, kind: ExprKind, span: Span) -> ExprId {
        self.exprs.push(Expr { kind, start: offset(span.start), end: offset(span.end) });
        // The parser makes at most one node per byte of a text under 4 GiB.
        (self.exprs.len() - 1) as ExprId
    }

    /// The expression with this id.
    pub fn expr(&self, id: ExprId) -> &Expr {
        &self.exprs[id as usize]
    }

    /// Where expression `id` is.
    pub fn span(&self, id: ExprId) -> Span {
        let e = self.expr(id);
        Span::new(self.file, e.start as usize, e.end as usize)
    }

    /// The source text of expression `id` in `text`, the file's text: the name of a
    /// [`ExprKind::Name`].
    pub fn text_of<'t>(&self, text: &'t str, id: ExprId) -> &'t str {
        let e = self.expr(id);
        text.get(e.start as usize..e.end as usize).unwrap_or("")
    }

    /// Nesting depth of every expression (a leaf has depth 1), in one pass without recursion.
    ///
    /// A chain of operators of one precedence, `a + b - c + ...` or `a * b / c * ...`, is one
    /// level however long it is: the parser builds it leaning left (`((a + b) - c) + ...`), and
    /// the left operand of such a node adds no level when it is a node of the same chain.
    /// Parentheses, unary minus, calls and operators of the other precedence do nest. Every walk
    /// after the parser follows chains iteratively, so only this depth bounds its recursion.
    pub fn depths(&self) -> Vec<u32> {
        let mut depth = vec![0u32; self.exprs.len()];
        for (i, e) in self.exprs.iter().enumerate() {
            let d = match &e.kind {
                ExprKind::Num(_) | ExprKind::Name | ExprKind::Path(_) => 1,
                ExprKind::Neg(a) | ExprKind::Paren(a) => depth[*a as usize].saturating_add(1),
                ExprKind::Bin(op, a, b) => {
                    let (a, b) = (*a as usize, *b as usize);
                    let same_chain =
                        matches!(&self.exprs[a].kind, ExprKind::Bin(left, ..) if left.precedence() == op.precedence());
                    let left = if same_chain { depth[a] } else { depth[a].saturating_add(1) };
                    left.max(depth[b].saturating_add(1))
                }
                ExprKind::Call(call) => {
                    call.args.iter().map(|a| depth[*a as usize]).max().unwrap_or(0).saturating_add(1)
                }
                ExprKind::Index(ix) => ix.index.iter().map(|a| depth[*a as usize]).max().unwrap_or(0).saturating_add(1),
            };
            depth[i] = d;
        }
        depth
    }
}
