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
}

impl Circuit {
    /// The neuron with this dotted name.
    pub fn neuron(&self, name: &str) -> Option<NeuronId> {
        self.neurons.iter().position(|n| n.name == name)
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
