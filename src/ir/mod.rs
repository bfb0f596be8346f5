//! The flat circuit: every neuron of every instance in one list, an expression arena, params and
//! ports, with dead neurons in dependency order.
//!
//! Invariants (established by [`crate::sema`], relied on by every back-end):
//! - `neurons` is in declaration order, instance members dotted (`osc.y1`) at the place of their
//!   `inst` statement. This is the CSV column order.
//! - Expressions stay symbolic (no evaluation has happened); Jacobians and gradients are derived
//!   from them later.
//! - `eps`, `init` and param values are constant expressions: they read params, never neurons.
//!   A param's value reads only params with a smaller id, so evaluating in id order works.
//! - `dead_order` lists every [`Role::Dead`] neuron that has an equation, each after all the
//!   dead neurons it reads. There is no algebraic loop.
//! - `drives` gives each state neuron's drive `rhs - V` with its self terms folded
//!   ([`Circuit::derive_drives`]): the integrators advance `eps dV/dt = drive`.

mod bind;
mod deriv;
mod dot;
mod drive;
mod expr;
pub mod math;
mod print;

pub use print::format_number;

pub use bind::{BindError, Bound, Override};
pub use deriv::{Adjoints, Seed};
pub use dot::to_dot;
pub use drive::Drive;
pub use expr::{Arena, Expr, ExprId, Func};

use crate::source::Span;

/// Index of a neuron in [`Circuit::neurons`].
pub type NeuronId = usize;
/// Index of a param in [`Circuit::params`].
pub type ParamId = usize;

/// How a neuron's value is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// `eps > 0`: integrated, `eps * dV/dt + V = rhs`.
    State,
    /// `eps = 0`: `V = rhs` at every instant (or constant `init` with no equation).
    Dead,
    /// Set by the environment (a sensor); holds its default until set.
    Input,
}

/// One neuron of the flat circuit.
#[derive(Clone, Debug, PartialEq)]
pub struct Neuron {
    /// Dotted name, unique in the circuit.
    pub name: String,
    /// State, dead or input.
    pub role: Role,
    /// Read by the environment (a motor).
    pub output: bool,
    /// Delay, a constant expression (0 for dead neurons and inputs).
    pub eps: ExprId,
    /// Initial value (or an input's default), a constant expression.
    pub init: ExprId,
    /// Right-hand side; `None` means the neuron holds its value.
    pub rhs: Option<ExprId>,
    /// The declaration.
    pub span: Span,
    /// The equation, when there is one.
    pub eq_span: Option<Span>,
}

/// One param of the flat circuit.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Dotted name, unique in the circuit.
    pub name: String,
    /// Default value, a constant expression over params with smaller ids.
    pub value: ExprId,
    /// The declaration.
    pub span: Span,
}

/// What the elements of an [`Array`] are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrayKind {
    /// Params (`param kernel[12, 400] = 0;`): [`Array::first`] is a [`ParamId`].
    Param,
    /// Neurons or ports (`var h[100](1);`, `input x[12];`): [`Array::first`] is a [`NeuronId`].
    Neuron,
}

/// An array declared with a shape. Sema unrolls it into scalar params or neurons with
/// consecutive ids in row-major order, named `name[i]` (one index) or `name[i][j]` (two or more:
/// one bracket per index, so that no name holds a comma and every name is a CSV column).
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// Dotted name without indices (`lstm.kernel`).
    pub name: String,
    /// Params or neurons.
    pub kind: ArrayKind,
    /// The extent of every index, each at least 1.
    pub shape: Vec<usize>,
    /// The id of element `[0, 0, ...]`; element `[i, j]` of shape `[m, n]` is `first + i * n + j`.
    pub first: usize,
    /// The declaration's name.
    pub span: Span,
}

impl Array {
    /// The number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether it has no elements (never, for a checked circuit).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The name of the element at row-major offset `k`: `x[3]`, `kernel[1][7]`.
    pub fn element_name(&self, k: usize) -> String {
        let mut idx = vec![0; self.shape.len()];
        let mut rest = k;
        for (d, &n) in self.shape.iter().enumerate().rev() {
            idx[d] = rest % n.max(1);
            rest /= n.max(1);
        }
        let mut out = self.name.clone();
        for i in idx {
            out.push_str(&format!("[{i}]"));
        }
        out
    }
}

/// A checked, flattened circuit.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Circuit {
    /// The top circuit's name.
    pub name: String,
    /// All neurons in declaration order.
    pub neurons: Vec<Neuron>,
    /// All params in evaluation order.
    pub params: Vec<Param>,
    /// Every expression.
    pub exprs: Arena,
    /// Dead neurons with equations, in dependency order.
    pub dead_order: Vec<NeuronId>,
    /// The drive of each state neuron, in state order ([`Circuit::states`]); see
    /// [`Circuit::derive_drives`]. Empty until derived (every drive then counts as
    /// [`Drive::Relax`]).
    pub drives: Vec<Drive>,
    /// The arrays among the params and neurons, in declaration order (instances' dotted).
    pub arrays: Vec<Array>,
    /// Params that array sizes or indices read (directly or through instance arguments),
    /// sorted: they shaped the unrolled circuit, so a run cannot give them other values.
    pub fixed_params: Vec<ParamId>,
}

impl Circuit {
    /// The neuron with this dotted name.
    pub fn neuron(&self, name: &str) -> Option<NeuronId> {
        self.neurons.iter().position(|n| n.name == name)
    }

    /// The array with this dotted name (`lstm.kernel`).
    pub fn array(&self, name: &str) -> Option<&Array> {
        self.arrays.iter().find(|a| a.name == name)
    }

    /// The param with this dotted name.
    pub fn param(&self, name: &str) -> Option<ParamId> {
        self.params.iter().position(|p| p.name == name)
    }

    /// Neurons integrated by the solver, in declaration order: the state vector's layout.
    pub fn states(&self) -> Vec<NeuronId> {
        self.ids_with(Role::State)
    }

    /// Input ports in declaration order.
    pub fn inputs(&self) -> Vec<NeuronId> {
        self.ids_with(Role::Input)
    }

    /// Output ports in declaration order.
    pub fn outputs(&self) -> Vec<NeuronId> {
        (0..self.neurons.len()).filter(|&i| self.neurons[i].output).collect()
    }

    fn ids_with(&self, role: Role) -> Vec<NeuronId> {
        (0..self.neurons.len()).filter(|&i| self.neurons[i].role == role).collect()
    }

    /// Neurons that read neuron `id` in their equation (the fan-out).
    pub fn readers(&self, id: NeuronId) -> Vec<NeuronId> {
        let mut out = Vec::new();
        for (i, n) in self.neurons.iter().enumerate() {
            if let Some(rhs) = n.rhs
                && self.exprs.neurons_in(rhs).contains(&id)
            {
                out.push(i);
            }
        }
        out
    }
}
