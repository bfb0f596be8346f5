//! The reference interpreter: walks the IR expressions directly. Slow but obviously right; every
//! other back-end is tested against it.

use super::{Backend, Inputs, SparseJacobian};
use crate::ir::{Bound, Circuit, Drive, NeuronId};
use crate::solve::{Csr, Rhs};
use std::cell::OnceCell;

/// A bound circuit evaluated by walking its expressions.
pub struct Interp<'c> {
    circuit: &'c Circuit,
    params: Vec<f64>,
    states: Vec<NeuronId>,
    state_eps: Vec<f64>,
    inputs: Vec<NeuronId>,
    input_values: Vec<f64>,
    source: Box<dyn Inputs + Send + 'c>,
    /// Every neuron's current value; dead neurons without equations hold their initial value.
    values: Vec<f64>,
    init: Vec<f64>,
    /// The symbolic Jacobian, derived on first use.
    jac: OnceCell<SparseJacobian>,
}

impl<'c> Interp<'c> {
    /// An interpreter for `circuit` with the numbers of `bound` and inputs from `source`.
    pub fn new(circuit: &'c Circuit, bound: &Bound, source: Box<dyn Inputs + Send + 'c>) -> Self {
        let states = circuit.states();
        let inputs = circuit.inputs();
        Interp {
            circuit,
            params: bound.params.clone(),
            state_eps: states.iter().map(|&n| bound.eps[n]).collect(),
            input_values: inputs.iter().map(|&n| bound.init[n]).collect(),
            states,
            inputs,
            source,
            values: bound.init.clone(),
            init: bound.init.clone(),
            jac: OnceCell::new(),
        }
    }

    /// Loads state and inputs into `values` and computes the dead neurons.
    fn settle(&mut self, t: f64, y: &[f64]) {
        for (i, &n) in self.states.iter().enumerate() {
            self.values[n] = y[i];
        }
        if !self.inputs.is_empty() {
            self.source.at(t, &mut self.input_values);
            for (j, &n) in self.inputs.iter().enumerate() {
                self.values[n] = self.input_values[j];
            }
        }
        let c = self.circuit;
        for &d in &c.dead_order {
            if let Some(r) = c.neurons[d].rhs {
                self.values[d] = c.exprs.eval(r, &self.values, &self.params);
            }
        }
    }
}

impl Rhs for Interp<'_> {
    fn len(&self) -> usize {
        self.states.len()
    }

    fn eps(&self) -> &[f64] {
        &self.state_eps
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.settle(t, y);
        let c = self.circuit;
        for (i, &n) in self.states.iter().enumerate() {
            out[i] = match c.neurons[n].rhs {
                Some(r) => c.exprs.eval(r, &self.values, &self.params),
                None => y[i],
            };
        }
    }

    // `y - y` on purpose: a hand-built circuit's neuron without an equation drives with its own
    // rhs `y` minus `y`, NaN for an infinite state, as the JIT computes it.
    #[allow(clippy::eq_op)]
    fn drive(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.settle(t, y);
        let c = self.circuit;
        for (i, &n) in self.states.iter().enumerate() {
            out[i] = match (c.drive(i), c.neurons[n].rhs) {
                (Drive::Folded(d), _) => c.exprs.eval(d, &self.values, &self.params),
                (Drive::Relax, Some(r)) => c.exprs.eval(r, &self.values, &self.params) - y[i],
                (Drive::Relax, None) => y[i] - y[i],
            };
        }
    }

    fn jacobian_pattern(&self) -> Option<Csr> {
        Some(self.jac.get_or_init(|| SparseJacobian::new(self.circuit)).pattern())
    }

    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut Csr) {
        self.settle(t, y);
        let c = self.circuit;
        self.jac.get_or_init(|| SparseJacobian::new(c));
        let j = self.jac.get_mut().expect("initialised above");
        j.eval(&self.values, &self.params, jac);
    }
}

impl Backend for Interp<'_> {
    fn initial_state(&self) -> Vec<f64> {
        self.states.iter().map(|&n| self.init[n]).collect()
    }

    fn observe(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.settle(t, y);
        out.copy_from_slice(&self.values);
    }

    fn n_neurons(&self) -> usize {
        self.circuit.neurons.len()
    }

    fn state_neurons(&self) -> &[NeuronId] {
        &self.states
    }

    fn rebind(&mut self, bound: &Bound) {
        self.params.copy_from_slice(&bound.params);
        for (e, &n) in self.state_eps.iter_mut().zip(&self.states) {
            *e = bound.eps[n];
        }
        for (v, &n) in self.input_values.iter_mut().zip(&self.inputs) {
            *v = bound.init[n];
        }
        self.values.copy_from_slice(&bound.init);
        self.init.copy_from_slice(&bound.init);
    }

    fn inputs_mut(&mut self) -> &mut dyn Inputs {
        self.source.as_mut()
    }
}
