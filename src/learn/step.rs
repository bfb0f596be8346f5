//! One step of a fixed-step method as a [`Program`]: the Euler and RK4 stage formulas, written
//! once, here, as expressions.
//!
//! These formulas must compute the very numbers `solve::Stepper` computes (`solve::euler`,
//! `solve::rk4`), operation for operation, so that the trajectory being differentiated is the
//! one a simulation gives; `tests/learn.rs` checks that they agree bit for bit. Like the
//! solver, they advance each state by its *drive* `rhs - V` (`ir::Drive`): the equation's self
//! terms folded where it has them, `rhs - V` formed after the rhs where it has none. The adjoint
//! and tangent programs are derived from these expressions, so they follow.
//!
//! The program's inputs are the state `y` (in `Circuit::states` order), the input ports `u` (in
//! `Circuit::inputs` order) and the held neurons (dead, without an equation: they keep their
//! initial values), in that order. Its outputs are the next state, then the observed neurons'
//! values at the start of the step (at `y` with inputs `u`, as `Backend::observe` would give
//! them). Every input port keeps its value `u` through all the stages of the step.

use super::builder::Builder;
use crate::exec::Program;
use crate::ir::{Bound, Circuit, Drive, ExprId, NeuronId, Role};
use crate::solve::Method;
use std::collections::HashMap;

/// The fixed-step methods a trajectory can be differentiated through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepMethod {
    /// Forward Euler in relaxation form (`solve::Method::Euler`).
    Euler,
    /// Classic Runge–Kutta (`solve::Method::Rk4`).
    Rk4,
}

impl StepMethod {
    /// The fixed-step method behind a solver method, if it is one.
    pub fn of(method: Method) -> Option<StepMethod> {
        match method {
            Method::Euler => Some(StepMethod::Euler),
            Method::Rk4 => Some(StepMethod::Rk4),
            _ => None,
        }
    }
}

/// How a neuron appears in the step program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Place {
    /// State index.
    State(usize),
    /// Input port index.
    Input(usize),
    /// Held neuron index.
    Held(usize),
    /// A dead neuron with an equation: computed at every stage.
    Dead,
}

/// Where every neuron is, and the sizes of the input groups.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    pub place: Vec<Place>,
    pub states: Vec<NeuronId>,
    pub inputs: Vec<NeuronId>,
    pub held: Vec<NeuronId>,
}

impl Layout {
    pub fn new(c: &Circuit) -> Self {
        let states = c.states();
        let inputs = c.inputs();
        let mut place = vec![Place::Dead; c.neurons.len()];
        let mut held = Vec::new();
        for (n, neuron) in c.neurons.iter().enumerate() {
            if neuron.role == Role::Dead && neuron.rhs.is_none() {
                place[n] = Place::Held(held.len());
                held.push(n);
            }
        }
        for (i, &n) in states.iter().enumerate() {
            place[n] = Place::State(i);
        }
        for (j, &n) in inputs.iter().enumerate() {
            place[n] = Place::Input(j);
        }
        Layout { place, states, inputs, held }
    }
}

/// What a step program needs to know about the run.
pub(crate) struct StepSpec<'a> {
    pub method: StepMethod,
    pub h: f64,
    /// The neurons observed at the start of the step.
    pub targets: &'a [NeuronId],
    /// Whether a state's delay follows the trained values (its expression is then computed in
    /// the program, so that it is differentiated; otherwise it is the bound number).
    pub eps_varies: &'a dyn Fn(NeuronId) -> bool,
}

/// The step program of `circuit` bound as `bound` (see the module docs).
pub(crate) fn step_program(c: &Circuit, bound: &Bound, layout: &Layout, spec: &StepSpec) -> Program {
    let mut b = Builder::new(c.params.len());
    let y = b.inputs(layout.states.len());
    let u = b.inputs(layout.inputs.len());
    let held = b.inputs(layout.held.len());
    let mut env = Env { c, layout, u: &u, held: &held };
    // Delays read no neuron (an IR invariant); a stray read would see 0.
    let zero = b.konst(0.0);
    let eps: Vec<ExprId> = layout
        .states
        .iter()
        .map(|&n| {
            if (spec.eps_varies)(n) {
                b.copy(&c.exprs, c.neurons[n].eps, &|_| zero, &mut HashMap::new())
            } else {
                b.konst(bound.eps[n])
            }
        })
        .collect();
    // Euler at h = eps takes the rhs itself (the exact unit delay); every other use reads the drive.
    let unit: Vec<bool> = layout
        .states
        .iter()
        .map(|&n| spec.method == StepMethod::Euler && !(spec.eps_varies)(n) && spec.h / bound.eps[n] == 1.0)
        .collect();
    let first = env.stage(&mut b, &y, &unit);
    let observed_dead = first.dead.clone();
    let next: Vec<ExprId> = match spec.method {
        StepMethod::Euler => (0..y.len())
            .map(|i| match first.rhs[i] {
                Some(rhs) if unit[i] => rhs,
                _ => euler_update(&mut b, y[i], first.drive[i], eps[i], spec.h),
            })
            .collect(),
        StepMethod::Rk4 => {
            // solve::rk4: c1 = (0.5 h) / eps, c3 = h / eps, c4 = (h / 6) / eps; d_s = drive(Y_s);
            // Y2 = y + c1 d1, Y3 = y + c1 d2, Y4 = y + c3 d3;
            // y' = y + c4 ((d1 + 2 (d2 + d3)) + d4).
            use crate::ir::Expr::{Add, Div, Mul};
            let h = spec.h;
            let coefs: Vec<[ExprId; 3]> = (0..y.len())
                .map(|i| {
                    // Plain nodes, not temps: made of constants and params only, so the adjoint
                    // needs no recorded forward value for them.
                    [0.5 * h, h, h / 6.0].map(|num| {
                        let c = b.konst(num);
                        b.node(Div(c, eps[i]))
                    })
                })
                .collect();
            let mut ds: Vec<Vec<ExprId>> = Vec::with_capacity(4);
            let mut stage = first;
            for s in 0..4 {
                let d: Vec<ExprId> = (0..y.len()).map(|i| b.temp(stage.drive[i])).collect();
                if s < 3 {
                    let which = [0, 0, 1][s];
                    let cur: Vec<ExprId> = (0..y.len())
                        .map(|i| {
                            let m = b.node(Mul(coefs[i][which], d[i]));
                            let e = b.node(Add(y[i], m));
                            b.temp(e)
                        })
                        .collect();
                    stage = env.stage(&mut b, &cur, &unit);
                }
                ds.push(d);
            }
            (0..y.len())
                .map(|i| {
                    let inner = b.node(Add(ds[1][i], ds[2][i]));
                    let two = b.konst(2.0);
                    let twice = b.node(Mul(two, inner));
                    let a = b.node(Add(ds[0][i], twice));
                    let all = b.node(Add(a, ds[3][i]));
                    let m = b.node(Mul(coefs[i][2], all));
                    b.node(Add(y[i], m))
                })
                .collect()
        }
    };
    for e in next {
        b.output(e);
    }
    for &t in spec.targets {
        let v = match layout.place[t] {
            Place::State(i) => y[i],
            Place::Input(j) => u[j],
            Place::Held(k) => held[k],
            Place::Dead => observed_dead[&t],
        };
        b.output(v);
    }
    b.finish()
}

/// Euler's `y + alpha * drive` with `alpha = h / eps` (`solve::euler`).
fn euler_update(b: &mut Builder, y: ExprId, drive: ExprId, eps: ExprId, h: f64) -> ExprId {
    use crate::ir::Expr::{Add, Div, Mul};
    let hc = b.konst(h);
    let alpha = b.node(Div(hc, eps));
    let m = b.node(Mul(alpha, drive));
    b.node(Add(y, m))
}

/// The circuit's equations evaluated at one stage.
struct Stage {
    /// Each state's right-hand side, where it is read: by a relaxing drive, or by Euler's unit
    /// delay.
    rhs: Vec<Option<ExprId>>,
    /// Each state's drive `rhs - V` (`ir::Drive`).
    drive: Vec<ExprId>,
    /// Each dead neuron's value (a temp).
    dead: HashMap<NeuronId, ExprId>,
}

struct Env<'a> {
    c: &'a Circuit,
    layout: &'a Layout,
    u: &'a [ExprId],
    held: &'a [ExprId],
}

impl Env<'_> {
    /// The dead neurons (in `dead_order`, each a temp), the drives and the right-hand sides that
    /// are read (`want_rhs`, or a relaxing drive) at state `ys`.
    fn stage(&mut self, b: &mut Builder, ys: &[ExprId], want_rhs: &[bool]) -> Stage {
        let c = self.c;
        let mut dead: HashMap<NeuronId, ExprId> = HashMap::new();
        for &d in &c.dead_order {
            if let Some(r) = c.neurons[d].rhs {
                let e = self.copy(b, r, ys, &dead);
                dead.insert(d, b.temp(e));
            }
        }
        let (mut rhs, mut drive) = (Vec::new(), Vec::new());
        for (i, &n) in self.layout.states.iter().enumerate() {
            let eq = c.neurons[n].rhs;
            let copy_rhs = |b: &mut Builder| eq.map_or(ys[i], |r| self.copy(b, r, ys, &dead));
            let (r, d) = match c.drive(i) {
                Drive::Relax => {
                    // The interpreter's `rhs - V`, after the rhs.
                    let r = copy_rhs(b);
                    (Some(r), b.node(crate::ir::Expr::Sub(r, ys[i])))
                }
                Drive::Folded(d) => (want_rhs[i].then(|| copy_rhs(b)), self.copy(b, d, ys, &dead)),
            };
            rhs.push(r);
            drive.push(d);
        }
        Stage { rhs, drive, dead }
    }

    fn copy(&self, b: &mut Builder, root: ExprId, ys: &[ExprId], dead: &HashMap<NeuronId, ExprId>) -> ExprId {
        let leaf = |n: NeuronId| match self.layout.place[n] {
            Place::State(i) => ys[i],
            Place::Input(j) => self.u[j],
            Place::Held(k) => self.held[k],
            Place::Dead => dead[&n],
        };
        // One memo per equation: the circuit's expressions are trees within an equation.
        b.copy(&self.c.exprs, root, &leaf, &mut HashMap::new())
    }
}
