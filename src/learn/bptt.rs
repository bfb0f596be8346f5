//! Backpropagation through time: the exact gradient of a loss over a whole trajectory.
//!
//! A forward sweep runs the step program from step 0 to the last observed step `K`, adding the
//! loss's terms and keeping their gradients; a backward sweep runs the step's adjoint from `K`
//! down to 0. The adjoint of step `k` reads the state `y_k` and the step's tape, so each step
//! leaves a record of `states + tape` numbers. When all the records fit in the memory budget
//! ([`Checkpoints`]) the forward sweep keeps them; otherwise it keeps only every `L`-th state (a
//! checkpoint) and the backward sweep recomputes one segment of `L` records at a time from its
//! checkpoint: one more forward pass, for memory that grows as `sqrt(steps)`.

use super::engine::{Adjoint, Forward, Sizes};
use super::simulate::Simulation;
use super::{InputRows, LearnError, Loss, Problem};

/// How much of the trajectory the forward sweep keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Checkpoints {
    /// Keep every record if they fit in this many bytes, else checkpoint with segments chosen
    /// to make the peak (checkpoints plus one segment of records) smallest.
    Auto {
        /// The budget for records, in bytes.
        max_bytes: usize,
    },
    /// Checkpoint every this many steps (at least 1), whatever the size.
    Every(usize),
}

impl Default for Checkpoints {
    fn default() -> Self {
        Checkpoints::Auto { max_bytes: 256 << 20 }
    }
}

/// A loss and its gradient.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The loss.
    pub loss: f64,
    /// Its gradient, in the order of the problem's trained values.
    pub grad: Vec<f64>,
}

/// Gradients of a problem by backpropagation through time (programs compiled once).
pub struct Bptt<'p, 'c> {
    problem: &'p Problem<'c>,
    fwd: Forward,
    adj: Adjoint,
    /// The JIT's fused simulation, for the forward sweeps when the adjoint reads no tape.
    sim: Option<Simulation<'c>>,
    z: Sizes,
    tape: usize,
    checkpoints: Checkpoints,
    /// Records `y_k ++ tape_k` of the steps kept.
    records: Vec<f64>,
    /// The checkpointed states.
    saved: Vec<f64>,
    /// The loss's gradient at each observed step, and where each step's is (`u32::MAX`: none).
    seeds: Vec<f64>,
    seed_of: Vec<u32>,
    /// The segment length of the last run (for reports).
    segment: usize,
}

impl<'p, 'c> Bptt<'p, 'c> {
    /// Compiles the step and its adjoint for `problem`.
    pub fn new(problem: &'p Problem<'c>) -> Result<Self, LearnError> {
        let backend = problem.spec().backend;
        let adj = Adjoint::new(problem, backend)?;
        let fwd = Forward::new(problem, adj.tape(), backend)?;
        let tape = adj.tape().len();
        let sim = if tape == 0 && backend == crate::exec::ProgramBackend::Jit {
            Some(Simulation::new(problem, &problem.bind(&problem.theta0())?)?)
        } else {
            None
        };
        Ok(Bptt {
            problem,
            fwd,
            adj,
            sim,
            z: Sizes::of(problem),
            tape,
            checkpoints: Checkpoints::default(),
            records: Vec::new(),
            saved: Vec::new(),
            seeds: Vec::new(),
            seed_of: Vec::new(),
            segment: 0,
        })
    }

    /// Sets how much of the trajectory is kept.
    pub fn set_checkpoints(&mut self, c: Checkpoints) {
        self.checkpoints = c;
    }

    /// Numbers recorded per step: the state and the tape.
    pub fn record_len(&self) -> usize {
        self.z.states + self.tape
    }

    /// The segment length of the last gradient (the number of steps when nothing was
    /// recomputed).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// The loss over `steps` steps from the initial state with trained values `theta`, without
    /// its gradient.
    pub fn loss(
        &mut self,
        theta: &[f64],
        inputs: &InputRows,
        steps: usize,
        loss: &mut dyn Loss,
    ) -> Result<f64, LearnError> {
        let mut e = 0.0;
        let mut grad = vec![0.0; self.z.obs];
        self.observe(theta, inputs, steps, &mut |k, values| {
            if loss.observes(k) {
                e += loss.term(k, values, &mut grad);
            }
        })?;
        Ok(e)
    }

    /// Runs `steps` steps from the initial state with trained values `theta`, calling
    /// `f(k, values)` with the observed values at every step `k` (0 to `steps`): the prediction,
    /// e.g. for a plot of the fit.
    pub fn observe(
        &mut self,
        theta: &[f64],
        inputs: &InputRows,
        steps: usize,
        f: &mut dyn FnMut(usize, &[f64]),
    ) -> Result<(), LearnError> {
        let p = self.problem;
        let bound = p.bind(theta)?;
        p.check_inputs(inputs)?;
        self.bind_forward(&bound);
        let mut y = p.y0(&bound);
        for k in 0..=steps {
            let u = inputs.row(k);
            match &mut self.sim {
                Some(sim) => {
                    sim.set_inputs(u);
                    f(k, sim.observe(k, &y));
                    if k < steps {
                        sim.step(k, &mut y)?;
                    }
                }
                None => {
                    self.fwd.run(&y, u);
                    f(k, self.fwd.observed());
                    if k < steps {
                        y.copy_from_slice(self.fwd.next());
                    }
                }
            }
            p.check_finite(&y, k + 1)?;
        }
        Ok(())
    }

    /// The loss over `steps` steps and its gradient with respect to the trained values at
    /// `theta`.
    pub fn gradient(
        &mut self,
        theta: &[f64],
        inputs: &InputRows,
        steps: usize,
        loss: &mut dyn Loss,
    ) -> Result<Evaluation, LearnError> {
        let p = self.problem;
        let z = self.z;
        let bound = p.bind(theta)?;
        p.check_inputs(inputs)?;
        let held = p.held(&bound);
        self.bind_forward(&bound);
        self.adj.bind(&bound, &held);
        let jac = p.jacobian(&bound);
        let y0 = p.y0(&bound);
        let Some(last) = (0..=steps).rev().find(|&k| loss.observes(k)) else {
            return Ok(Evaluation { loss: 0.0, grad: vec![0.0; p.spec().wrt.len()] });
        };
        let n = last + 1;
        let rec = self.record_len();
        let seg = self.segment_for(n, rec)?;
        self.segment = seg;
        let stored = seg.min(n);
        self.records.clear();
        self.records.resize(stored.checked_mul(rec).ok_or(LearnError::TooLong { steps })?, 0.0);
        // Every buffer is sized here: the sweeps below allocate nothing.
        self.saved.clear();
        self.saved.reserve(if seg < n { n.div_ceil(seg) * z.states } else { 0 });
        self.seeds.clear();
        self.seeds.reserve((0..n).filter(|&k| loss.observes(k)).count() * z.obs);
        self.seed_of.clear();
        self.seed_of.resize(n, u32::MAX);

        // Forward: the loss, its gradients, and the records (all of them, or checkpoints).
        let mut e = 0.0;
        let mut y = y0.clone();
        let mut grad = vec![0.0; z.obs];
        for k in 0..n {
            if seg < n && k % seg == 0 {
                self.saved.extend_from_slice(&y);
            }
            let u = inputs.row(k);
            let observed = match &mut self.sim {
                Some(sim) => {
                    if seg >= n {
                        record(&mut self.records[k * rec..(k + 1) * rec], &y, &[]);
                    }
                    sim.set_inputs(u);
                    sim.observe(k, &y)
                }
                None => {
                    self.fwd.run(&y, u);
                    if seg >= n {
                        record(&mut self.records[k * rec..(k + 1) * rec], &y, self.fwd.tape());
                    }
                    self.fwd.observed()
                }
            };
            if loss.observes(k) {
                e += loss.term(k, observed, &mut grad);
                self.seed_of[k] = (self.seeds.len() / z.obs.max(1)) as u32;
                self.seeds.extend_from_slice(&grad);
            }
            if k < last {
                match &mut self.sim {
                    Some(sim) => sim.step(k, &mut y)?,
                    None => y.copy_from_slice(self.fwd.next()),
                }
                p.check_finite(&y, k + 1)?;
            }
        }

        // Backward, segment by segment from the end.
        let mut lambda = vec![0.0; z.states];
        // Sums left by a sweep that failed part way are dropped.
        let mut sums = vec![0.0; z.held + z.params];
        self.adj.take_sums(&mut sums);
        let segments = n.div_ceil(seg);
        for s in (0..segments).rev() {
            let (a, b) = (s * seg, ((s + 1) * seg).min(n));
            if seg < n {
                y.copy_from_slice(&self.saved[s * z.states..(s + 1) * z.states]);
                for k in a..b {
                    let i = k - a;
                    let r = &mut self.records[i * rec..(i + 1) * rec];
                    match &mut self.sim {
                        Some(sim) => {
                            record(r, &y, &[]);
                            sim.set_inputs(inputs.row(k));
                            sim.step(k, &mut y)?;
                        }
                        None => {
                            self.fwd.run(&y, inputs.row(k));
                            record(r, &y, self.fwd.tape());
                            y.copy_from_slice(self.fwd.next());
                        }
                    }
                }
            }
            for k in (a..b).rev() {
                let i = if seg < n { k - a } else { k };
                let r = &self.records[i * rec..(i + 1) * rec];
                let obs = match self.seed_of[k] {
                    u32::MAX => None,
                    j => Some(&self.seeds[j as usize * z.obs..(j as usize + 1) * z.obs]),
                };
                let next = if k == last { None } else { Some(&lambda[..]) };
                self.adj.run(next, obs, &r[..z.states], inputs.row(k), &r[z.states..]);
                lambda.copy_from_slice(self.adj.state());
                self.adj.add_to_sums();
            }
        }
        self.adj.take_sums(&mut sums);
        let (dheld, dparams) = sums.split_at(z.held);
        let grad = p.gradient(&jac, dparams, dheld, &lambda);
        Ok(Evaluation { loss: e, grad })
    }

    /// Binds whichever runs the forward sweeps.
    fn bind_forward(&mut self, bound: &crate::ir::Bound) {
        match &mut self.sim {
            Some(sim) => sim.bind(bound),
            None => self.fwd.bind(bound, &self.problem.held(bound)),
        }
    }

    /// The segment length for `n` steps of `rec` numbers each.
    fn segment_for(&self, n: usize, rec: usize) -> Result<usize, LearnError> {
        let bytes = n.checked_mul(rec).and_then(|x| x.checked_mul(8)).ok_or(LearnError::TooLong { steps: n })?;
        Ok(match self.checkpoints {
            Checkpoints::Every(l) => l.max(1),
            Checkpoints::Auto { max_bytes } if bytes <= max_bytes => n,
            Checkpoints::Auto { .. } => {
                // Checkpoints (n / L states) plus one segment (L records): smallest at
                // L = sqrt(n * states / rec).
                let l = ((n as f64) * (self.z.states.max(1) as f64) / (rec.max(1) as f64)).sqrt();
                (l.round() as usize).clamp(1, n)
            }
        })
    }
}

/// Writes a record: the state, then the tape.
fn record(r: &mut [f64], y: &[f64], tape: &[f64]) {
    r[..y.len()].copy_from_slice(y);
    r[y.len()..].copy_from_slice(tape);
}
