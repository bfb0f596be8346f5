//! Binding: turning a circuit's constant expressions into numbers for one run.
//!
//! Params, delays and initial values are runtime data: a new [`Bound`] is all it takes to run
//! with other values; nothing is recompiled.

use super::{Circuit, NeuronId, ParamId, Role};
use crate::diag::Diag;

/// A value given from outside (`--set NAME=VALUE`, the REPL's `:set`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Override {
    /// Replaces a param's default.
    Param(ParamId, f64),
    /// Replaces a neuron's initial value (an input's default).
    Init(NeuronId, f64),
}

/// The numbers of one run: param values, and each neuron's delay and initial value.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    /// Param values by [`ParamId`].
    pub params: Vec<f64>,
    /// Delay of every neuron by [`NeuronId`] (0 for dead neurons and inputs).
    pub eps: Vec<f64>,
    /// Initial value of every neuron by [`NeuronId`].
    pub init: Vec<f64>,
}

/// Why a set of values cannot be run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BindError {
    /// A param evaluates to NaN or infinity.
    #[error("param `{name}` is {value}")]
    ParamNotFinite {
        /// The param.
        name: String,
        /// Its value.
        value: f64,
    },
    /// A delay evaluates to a negative or non-finite number.
    #[error("neuron `{name}` has delay eps = {value}; a delay must be a finite number >= 0")]
    BadEps {
        /// The neuron.
        name: String,
        /// Its delay.
        value: f64,
    },
    /// A delay crosses zero: which neurons are dead is fixed when the circuit is checked.
    #[error("neuron `{name}` would change between dead (eps = 0) and delayed (eps > 0): eps = {value}")]
    DeadChanged {
        /// The neuron.
        name: String,
        /// Its new delay.
        value: f64,
    },
    /// An initial value evaluates to NaN or infinity.
    #[error("neuron `{name}` has initial value {value}")]
    InitNotFinite {
        /// The neuron.
        name: String,
        /// Its value.
        value: f64,
    },
}

impl BindError {
    /// The diagnostic, pointing at the declaration when one is known.
    pub fn to_diag(&self, circuit: &Circuit) -> Diag {
        let (name, help) = match self {
            BindError::ParamNotFinite { name, .. } => (name, "give the param a finite value"),
            BindError::BadEps { name, .. } => (name, "use eps > 0 for a delayed neuron or eps = 0 for a dead one"),
            BindError::DeadChanged { name, .. } => {
                (name, "declare the neuron with the eps it needs; a dead neuron cannot become delayed at run time")
            }
            BindError::InitNotFinite { name, .. } => (name, "give the neuron a finite initial value"),
        };
        let span = circuit
            .neuron(name)
            .map(|n| circuit.neurons[n].span)
            .or_else(|| circuit.param(name).map(|p| circuit.params[p].span));
        let d = Diag::error("rnnc::bind", self.to_string()).help(help);
        match span {
            Some(s) => d.label(s, "declared here"),
            None => d,
        }
    }
}

impl Circuit {
    /// Evaluates params, delays and initial values, with `overrides` applied.
    pub fn bind(&self, overrides: &[Override]) -> Result<Bound, BindError> {
        // The last override of each id wins; one pass, since a weights file gives one per param.
        let mut given_param = vec![None; self.params.len()];
        let mut given_init = vec![None; self.neurons.len()];
        for o in overrides {
            match *o {
                Override::Param(id, v) => {
                    if let Some(slot) = given_param.get_mut(id) {
                        *slot = Some(v);
                    }
                }
                Override::Init(id, v) => {
                    if let Some(slot) = given_init.get_mut(id) {
                        *slot = Some(v);
                    }
                }
            }
        }
        let mut params = vec![0.0; self.params.len()];
        for (i, p) in self.params.iter().enumerate() {
            let v = given_param[i].unwrap_or_else(|| self.exprs.eval(p.value, &[], &params));
            if !v.is_finite() {
                return Err(BindError::ParamNotFinite { name: p.name.clone(), value: v });
            }
            params[i] = v;
        }
        let mut eps = Vec::with_capacity(self.neurons.len());
        let mut init = Vec::with_capacity(self.neurons.len());
        for (i, n) in self.neurons.iter().enumerate() {
            let e = self.exprs.eval(n.eps, &[], &params);
            if !e.is_finite() || e < 0.0 {
                return Err(BindError::BadEps { name: n.name.clone(), value: e });
            }
            if (n.role == Role::State) != (e > 0.0) {
                return Err(BindError::DeadChanged { name: n.name.clone(), value: e });
            }
            let v = given_init[i].unwrap_or_else(|| self.exprs.eval(n.init, &[], &params));
            if !v.is_finite() {
                return Err(BindError::InitNotFinite { name: n.name.clone(), value: v });
            }
            eps.push(e);
            init.push(v);
        }
        Ok(Bound { params, eps, init })
    }
}
