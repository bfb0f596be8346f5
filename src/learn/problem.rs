//! A training problem: a circuit, the values to train, the method and step, the observed
//! neurons; and the input rows that drive it.

use super::chain::{Chain, Jacobian};
use super::step::{Layout, StepMethod, StepSpec, step_program};
use super::{LearnError, Wrt};
use crate::exec::{Program, ProgramBackend};
use crate::ir::{Bound, Circuit, NeuronId, Override};
use crate::solve::Method;

/// What to differentiate and how the trajectory is computed.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// Euler or RK4 (`solve::Method::Euler` or `Rk4`).
    pub method: Method,
    /// The fixed step.
    pub h: f64,
    /// Overrides that hold during training (`--set`): they are not trained, and values they set
    /// do not follow the trained ones.
    pub fixed: Vec<Override>,
    /// The values trained, in the order of the gradient vector.
    pub wrt: Vec<Wrt>,
    /// The neurons the loss observes, in the order of its values.
    pub targets: Vec<NeuronId>,
    /// Who runs the derived programs.
    pub backend: ProgramBackend,
}

/// A checked problem, with its step program derived from the circuit.
pub struct Problem<'c> {
    circuit: &'c Circuit,
    spec: Spec,
    method: StepMethod,
    chain: Chain,
    layout: Layout,
    base: Bound,
    step: Program,
    /// The Jacobian of the bound values by theta when no bind changes it (no default or initial
    /// value reads a trained value: the usual case), made once rather than at every gradient.
    fixed_jacobian: Option<Jacobian>,
    /// `fixed_jacobian`'s rows in the order [`Problem::gradient`] reads them, flat.
    fixed_rows: Option<FlatRows>,
}

/// Rows of a Jacobian one after another: row `r` is `entries[start[r]..start[r + 1]]`.
#[derive(Clone, Debug, Default)]
struct FlatRows {
    start: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl<'c> Problem<'c> {
    /// Checks `spec` against `circuit` and derives the step program.
    pub fn new(circuit: &'c Circuit, spec: Spec) -> Result<Self, LearnError> {
        let method = StepMethod::of(spec.method).ok_or_else(|| LearnError::Method(format!("{:?}", spec.method)))?;
        if !(spec.h.is_finite() && spec.h > 0.0) {
            return Err(LearnError::Step(spec.h));
        }
        for &t in &spec.targets {
            if t >= circuit.neurons.len() {
                return Err(LearnError::NoNeuron(t));
            }
        }
        let chain = Chain::new(circuit, &spec.fixed, &spec.wrt)?;
        let base = circuit.bind(&spec.fixed)?;
        let layout = Layout::new(circuit);
        if method == StepMethod::Euler {
            for &n in &layout.states {
                if chain.eps_follows[n] && spec.h / base.eps[n] == 1.0 {
                    return Err(LearnError::UnitDelay {
                        param: chain.eps_param(circuit, n),
                        neuron: n,
                        name: circuit.neurons[n].name.clone(),
                    });
                }
            }
        }
        let eps_varies = |n: NeuronId| chain.eps_follows[n];
        let step = step_program(
            circuit,
            &base,
            &layout,
            &StepSpec { method, h: spec.h, targets: &spec.targets, eps_varies: &eps_varies },
        );
        let fixed_jacobian = chain.is_fixed().then(|| chain.jacobian(circuit, &base));
        let mut p = Problem { circuit, spec, method, chain, layout, base, step, fixed_jacobian, fixed_rows: None };
        p.fixed_rows = p.fixed_jacobian.as_ref().map(|j| {
            let mut f = FlatRows { start: vec![0], entries: Vec::new() };
            for row in p.jacobian_rows(j) {
                f.entries.extend_from_slice(row);
                f.start.push(f.entries.len());
            }
            f
        });
        Ok(p)
    }

    /// The circuit.
    pub fn circuit(&self) -> &'c Circuit {
        self.circuit
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The method.
    pub fn method(&self) -> StepMethod {
        self.method
    }

    /// The trained values' starting point: their values in the bind of the fixed overrides.
    pub fn theta0(&self) -> Vec<f64> {
        self.spec.wrt.iter().map(|w| w.get(&self.base)).collect()
    }

    /// The bind with the trained values set to `theta`.
    pub fn bind(&self, theta: &[f64]) -> Result<Bound, LearnError> {
        if theta.len() != self.spec.wrt.len() {
            return Err(LearnError::Theta { got: theta.len(), expected: self.spec.wrt.len() });
        }
        if self.fixed_jacobian.is_some()
            && !self.chain.eps_follows.contains(&true)
            && theta.iter().all(|v| v.is_finite())
        {
            // No default, delay or initial value reads a trained value: the bind is the base
            // bind with the trained values put in, which is what `Circuit::bind` would compute
            // (the values are finite, so it would not refuse them either), without evaluating
            // every expression again.
            let mut b = self.base.clone();
            for (w, &v) in self.spec.wrt.iter().zip(theta) {
                match *w {
                    Wrt::Param(p) => b.params[p] = v,
                    Wrt::Init(n) => b.init[n] = v,
                }
            }
            return Ok(b);
        }
        let mut o = self.spec.fixed.clone();
        o.extend(self.spec.wrt.iter().zip(theta).map(|(w, &v)| w.set(v)));
        Ok(self.circuit.bind(&o)?)
    }

    /// Checks that `inputs` fits the circuit's input ports.
    pub fn check_inputs(&self, inputs: &InputRows) -> Result<(), LearnError> {
        let expected = self.layout.inputs.len();
        if inputs.width() != expected {
            return Err(LearnError::InputWidth { got: inputs.width(), expected });
        }
        if expected > 0 && inputs.is_empty() {
            return Err(LearnError::NoInputRows);
        }
        Ok(())
    }

    pub(crate) fn layout(&self) -> &Layout {
        &self.layout
    }

    pub(crate) fn chain(&self) -> &Chain {
        &self.chain
    }

    pub(crate) fn step_program(&self) -> &Program {
        &self.step
    }

    /// `d value / d theta` at `bound`.
    pub(crate) fn jacobian(&self, bound: &Bound) -> std::borrow::Cow<'_, Jacobian> {
        match &self.fixed_jacobian {
            Some(j) => std::borrow::Cow::Borrowed(j),
            None => std::borrow::Cow::Owned(self.chain.jacobian(self.circuit, bound)),
        }
    }

    /// The initial state in `bound`.
    pub(crate) fn y0(&self, bound: &Bound) -> Vec<f64> {
        self.layout.states.iter().map(|&n| bound.init[n]).collect()
    }

    /// The held neurons' values in `bound`.
    pub(crate) fn held(&self, bound: &Bound) -> Vec<f64> {
        self.layout.held.iter().map(|&n| bound.init[n]).collect()
    }

    /// The first non-finite state of `y` after step `step`, as an error.
    pub(crate) fn check_finite(&self, y: &[f64], step: usize) -> Result<(), LearnError> {
        match y.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => {
                let n = self.layout.states[i];
                Err(LearnError::NonFinite { step, neuron: n, name: self.circuit.neurons[n].name.clone(), value: y[i] })
            }
        }
    }

    /// The gradient over theta from the adjoints of the bound values: params (in
    /// `chain.params` order), held neurons' values and the initial state.
    pub(crate) fn gradient(&self, jac: &Jacobian, params: &[f64], held: &[f64], y0: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; self.spec.wrt.len()];
        let adjoints = params.iter().chain(held).chain(y0);
        if let (Some(f), Some(fixed)) = (&self.fixed_rows, &self.fixed_jacobian)
            && std::ptr::eq(jac, fixed)
        {
            // The same rows in the same order, without a pointer to chase per row.
            for (r, &a) in f.start.windows(2).zip(adjoints) {
                for &(w, d) in &f.entries[r[0]..r[1]] {
                    g[w] += a * d;
                }
            }
            return g;
        }
        for (row, &a) in self.jacobian_rows(jac).zip(adjoints) {
            for &(w, d) in row {
                g[w] += a * d;
            }
        }
        g
    }

    /// The rows of `jac` that [`Problem::gradient`] multiplies by the adjoints of the params
    /// (in `chain.params` order), the held neurons and the initial state, in that order.
    fn jacobian_rows<'j>(&'j self, jac: &'j Jacobian) -> impl Iterator<Item = &'j [(usize, f64)]> + 'j {
        let params = self.chain.params.iter().map(|&p| jac.params[p].as_slice());
        let held = self.layout.held.iter().map(|&n| jac.init[n].as_slice());
        let states = self.layout.states.iter().map(|&n| jac.init[n].as_slice());
        params.chain(held).chain(states)
    }
}

/// The input ports' values step by step: row `k` (in `Circuit::inputs` order) holds through all
/// the stages of step `k`; the last row holds beyond the end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputRows {
    width: usize,
    values: Vec<f64>,
}

impl InputRows {
    /// Rows of `width` values, concatenated (a trailing partial row is an error).
    pub fn new(width: usize, values: Vec<f64>) -> Result<Self, LearnError> {
        if width == 0 && !values.is_empty() || width > 0 && !values.len().is_multiple_of(width) {
            return Err(LearnError::InputWidth { got: values.len() % width.max(1), expected: width });
        }
        Ok(InputRows { width, values })
    }

    /// No input ports.
    pub fn none() -> Self {
        InputRows::default()
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.len().checked_div(self.width).unwrap_or(0)
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row `k` (the last row beyond the end; empty without ports).
    pub fn row(&self, k: usize) -> &[f64] {
        let n = self.len();
        if n == 0 {
            return &[];
        }
        let k = k.min(n - 1);
        &self.values[k * self.width..(k + 1) * self.width]
    }
}
