//! How the trained values reach the numbers of a run through [`Circuit::bind`].
//!
//! Trained values are overrides: a trained param's value replaces its default, a trained initial
//! value replaces the neuron's. Everything else follows as `bind` computes it: a param whose
//! default reads a trained param moves with it (unless it is overridden itself), and so do the
//! initial values and delays whose expressions read such params. [`Chain`] finds, once, which
//! params, initial values and delays follow the trained values, and derives the partial
//! derivatives of their expressions; [`Chain::jacobian`] evaluates `d value / d theta` at one
//! bind. Gradients are then exact for the map theta → bind → trajectory → loss.

use super::LearnError;
use crate::ir::{Arena, Bound, Circuit, ExprId, NeuronId, Override, ParamId, Role, Seed};
use std::collections::BTreeMap;

/// A value to differentiate with respect to (and to train).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrt {
    /// A param's value, as `Override::Param` sets it.
    Param(ParamId),
    /// A neuron's initial value, as `Override::Init` sets it: a state neuron's starting value,
    /// or the constant value of a dead neuron without an equation.
    Init(NeuronId),
}

impl Wrt {
    /// The override setting this value to `v`.
    pub fn set(self, v: f64) -> Override {
        match self {
            Wrt::Param(p) => Override::Param(p, v),
            Wrt::Init(n) => Override::Init(n, v),
        }
    }

    /// The value in a bind.
    pub fn get(self, bound: &Bound) -> f64 {
        match self {
            Wrt::Param(p) => bound.params[p],
            Wrt::Init(n) => bound.init[n],
        }
    }

    /// The param's or neuron's name.
    pub fn name(self, c: &Circuit) -> String {
        match self {
            Wrt::Param(p) => c.params[p].name.clone(),
            Wrt::Init(n) => format!("{} (initial value)", c.neurons[n].name),
        }
    }
}

/// A sparse row of `d value / d theta`: `(index into theta, derivative)`.
pub(crate) type Row = Vec<(usize, f64)>;

/// Which bound values follow the trained ones, and the symbolic derivatives of the expressions
/// through which they do.
#[derive(Clone, Debug)]
pub(crate) struct Chain {
    wrt: Vec<Wrt>,
    /// The params that follow, ascending (the trained params among them).
    pub params: Vec<ParamId>,
    /// For each param: whether it follows.
    follows: Vec<bool>,
    /// For each neuron: whether its delay follows (states only).
    pub eps_follows: Vec<bool>,
    /// The partials of followed defaults: `(param, [(param read, d default / d param read)])`, in
    /// id order; likewise for initial values.
    param_parts: Vec<(ParamId, Vec<(ParamId, ExprId)>)>,
    init_parts: Vec<(NeuronId, Vec<(ParamId, ExprId)>)>,
    exprs: Arena,
}

/// `d value / d theta` at one bind.
#[derive(Clone, Debug, Default)]
pub(crate) struct Jacobian {
    /// By param id (empty rows for params that do not follow).
    pub params: Vec<Row>,
    /// By neuron id.
    pub init: Vec<Row>,
}

impl Chain {
    /// Checks `wrt` against the circuit and the fixed overrides and derives the chain.
    pub fn new(c: &Circuit, fixed: &[Override], wrt: &[Wrt]) -> Result<Chain, LearnError> {
        let np = c.params.len();
        let nn = c.neurons.len();
        let mut wrt_param: Vec<Option<usize>> = vec![None; np];
        let mut wrt_init: Vec<Option<usize>> = vec![None; nn];
        for (w, &x) in wrt.iter().enumerate() {
            let slot = match x {
                Wrt::Param(p) => wrt_param.get_mut(p).ok_or(LearnError::NoParam(p))?,
                Wrt::Init(n) => {
                    let neuron = c.neurons.get(n).ok_or(LearnError::NoNeuron(n))?;
                    let why = match neuron.role {
                        Role::Input => Some("an input port's value comes from the input rows"),
                        Role::Dead if neuron.rhs.is_some() => Some("a dead neuron with an equation is computed"),
                        _ => None,
                    };
                    if let Some(why) = why {
                        return Err(LearnError::InitUnused { neuron: n, name: neuron.name.clone(), why });
                    }
                    &mut wrt_init[n]
                }
            };
            if slot.is_some() {
                return Err(LearnError::Duplicate(x.name(c)));
            }
            *slot = Some(w);
        }
        let mut fixed_param = vec![false; np];
        let mut fixed_init = vec![false; nn];
        for o in fixed {
            match *o {
                Override::Param(p, _) if p < np => fixed_param[p] = true,
                Override::Init(n, _) if n < nn => fixed_init[n] = true,
                Override::Param(p, _) => return Err(LearnError::NoParam(p)),
                Override::Init(n, _) => return Err(LearnError::NoNeuron(n)),
            }
        }
        let mut exprs = c.exprs.clone();
        // Params in id order: a default reads only params with smaller ids.
        let mut follows = vec![false; np];
        let mut param_parts = Vec::new();
        for p in 0..np {
            if wrt_param[p].is_some() {
                follows[p] = true;
            } else if !fixed_param[p] {
                let parts = exprs.adjoints(c.params[p].value, Seed::One, &|q| follows.get(q).copied().unwrap_or(false));
                if !parts.params.is_empty() {
                    follows[p] = true;
                    param_parts.push((p, parts.params));
                }
            }
        }
        let reads_follower = |exprs: &mut Arena, e: ExprId| exprs.adjoints(e, Seed::One, &|q| follows[q]).params;
        let mut init_parts = Vec::new();
        let mut eps_follows = vec![false; nn];
        for (n, neuron) in c.neurons.iter().enumerate() {
            if wrt_init[n].is_none() && !fixed_init[n] {
                let parts = reads_follower(&mut exprs, neuron.init);
                if !parts.is_empty() {
                    init_parts.push((n, parts));
                }
            }
            if neuron.role == Role::State && !reads_follower(&mut exprs, neuron.eps).is_empty() {
                eps_follows[n] = true;
            }
        }
        Ok(Chain {
            wrt: wrt.to_vec(),
            params: (0..np).filter(|&p| follows[p]).collect(),
            follows,
            eps_follows,
            param_parts,
            init_parts,
            exprs,
        })
    }

    /// A followed param that the delay expression of neuron `n` reads, for messages.
    pub fn eps_param(&self, c: &Circuit, n: NeuronId) -> String {
        self.exprs
            .subtree(c.neurons[n].eps)
            .iter()
            .find_map(|&id| match self.exprs.get(id) {
                crate::ir::Expr::Param(p) if self.follows[p] => Some(c.params[p].name.clone()),
                _ => None,
            })
            .unwrap_or_default()
    }

    /// Whether [`Chain::jacobian`] is the same at every bind: no followed default or initial
    /// value depends on the trained values through an expression.
    pub fn is_fixed(&self) -> bool {
        self.param_parts.is_empty() && self.init_parts.is_empty()
    }

    /// `d value / d theta` at `bound`.
    pub fn jacobian(&self, c: &Circuit, bound: &Bound) -> Jacobian {
        let mut j = Jacobian { params: vec![Vec::new(); c.params.len()], init: vec![Vec::new(); c.neurons.len()] };
        for (w, x) in self.wrt.iter().enumerate() {
            match *x {
                Wrt::Param(p) => j.params[p] = vec![(w, 1.0)],
                Wrt::Init(n) => j.init[n] = vec![(w, 1.0)],
            }
        }
        let combine = |parts: &[(ParamId, ExprId)], rows: &[Row]| -> Row {
            let mut acc: BTreeMap<usize, f64> = BTreeMap::new();
            for &(q, e) in parts {
                let d = self.exprs.eval(e, &[], &bound.params);
                for &(w, v) in &rows[q] {
                    *acc.entry(w).or_insert(0.0) += d * v;
                }
            }
            acc.into_iter().collect()
        };
        for (p, parts) in &self.param_parts {
            j.params[*p] = combine(parts, &j.params);
        }
        for (n, parts) in &self.init_parts {
            j.init[*n] = combine(parts, &j.params);
        }
        j
    }
}
