//! The compiled programs of a problem and the buffers they run on: the step with its tape, its
//! adjoint and its tangent.

use super::Problem;
use super::derive::{Derived, TapeEntry, reverse, tangent, with_tape};
use crate::exec::{ProgramBackend, ProgramRunner};
use crate::ir::Bound;

/// Sizes of the step program's groups.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sizes {
    /// State neurons.
    pub states: usize,
    /// Input ports.
    pub inputs: usize,
    /// Held neurons.
    pub held: usize,
    /// Observed neurons.
    pub obs: usize,
    /// Params that follow the trained values.
    pub params: usize,
}

impl Sizes {
    pub fn of(p: &Problem) -> Self {
        let l = p.layout();
        Sizes {
            states: l.states.len(),
            inputs: l.inputs.len(),
            held: l.held.len(),
            obs: p.spec().targets.len(),
            params: p.chain().params.len(),
        }
    }
}

/// The step program, outputting the next state, the observed values and a tape.
pub(crate) struct Forward {
    run: ProgramRunner,
    z: Sizes,
    tape: usize,
}

impl Forward {
    /// The step of `p` recording `tape`.
    pub fn new(p: &Problem, tape: &[TapeEntry], backend: ProgramBackend) -> Result<Self, crate::exec::jit::JitError> {
        let program = with_tape(p.step_program(), tape);
        Ok(Forward { run: ProgramRunner::new(&program, backend)?, z: Sizes::of(p), tape: tape.len() })
    }

    /// Takes the params and held values of `bound`.
    pub fn bind(&mut self, bound: &Bound, held: &[f64]) {
        self.run.params_mut().copy_from_slice(&bound.params);
        let z = self.z;
        self.run.inputs_mut()[z.states + z.inputs..].copy_from_slice(held);
    }

    /// One step from state `y` with inputs `u`.
    pub fn run(&mut self, y: &[f64], u: &[f64]) {
        let z = self.z;
        let inputs = self.run.inputs_mut();
        inputs[..z.states].copy_from_slice(y);
        inputs[z.states..z.states + z.inputs].copy_from_slice(u);
        self.run.run();
    }

    /// The next state.
    pub fn next(&self) -> &[f64] {
        &self.run.outputs()[..self.z.states]
    }

    /// The observed values at the start of the step.
    pub fn observed(&self) -> &[f64] {
        &self.run.outputs()[self.z.states..self.z.states + self.z.obs]
    }

    /// The tape.
    pub fn tape(&self) -> &[f64] {
        let b = self.z.states + self.z.obs;
        &self.run.outputs()[b..b + self.tape]
    }
}

/// The forward program's inputs as given again to a derived program, and its tape.
fn load_env(run: &mut ProgramRunner, d: &Derived, z: Sizes, y: &[f64], u: &[f64], tape: &[f64]) {
    let inputs = run.inputs_mut();
    let e = d.env_base();
    inputs[e..e + z.states].copy_from_slice(y);
    inputs[e + z.states..e + z.states + z.inputs].copy_from_slice(u);
    let t = d.tape_base();
    inputs[t..t + tape.len()].copy_from_slice(tape);
}

fn bind_derived(run: &mut ProgramRunner, d: &Derived, z: Sizes, bound: &Bound, held: &[f64]) {
    run.params_mut().copy_from_slice(&bound.params);
    let e = d.env_base() + z.states + z.inputs;
    run.inputs_mut()[e..e + z.held].copy_from_slice(held);
}

/// The adjoint of the step: from the adjoints of the next state and of the observed values to
/// those of the state, the held values and the followed params.
pub(crate) struct Adjoint {
    run: ProgramRunner,
    d: Derived,
    z: Sizes,
}

impl Adjoint {
    /// The adjoint of `p`'s step.
    pub fn new(p: &Problem, backend: ProgramBackend) -> Result<Self, crate::exec::jit::JitError> {
        let z = Sizes::of(p);
        let wrt_inputs: Vec<usize> = (0..z.states).chain(z.states + z.inputs..z.states + z.inputs + z.held).collect();
        let d = reverse(p.step_program(), &wrt_inputs, &p.chain().params);
        let mut run = ProgramRunner::new(&d.program, backend)?;
        // The held values' and params' adjoints are only ever summed over steps.
        run.sum_outputs(z.states..d.program.outputs.len());
        Ok(Adjoint { run, d, z })
    }

    /// The forward values it reads.
    pub fn tape(&self) -> &[TapeEntry] {
        &self.d.tape
    }

    /// Takes the params and held values of `bound`.
    pub fn bind(&mut self, bound: &Bound, held: &[f64]) {
        bind_derived(&mut self.run, &self.d, self.z, bound, held);
    }

    /// Runs the adjoint of the step taken from `y` with inputs `u` (its record `tape`):
    /// `next` is the adjoint of the next state (`None`: 0), `obs` that of the observed values.
    pub fn run(&mut self, next: Option<&[f64]>, obs: Option<&[f64]>, y: &[f64], u: &[f64], tape: &[f64]) {
        let z = self.z;
        let inputs = self.run.inputs_mut();
        match next {
            Some(l) => inputs[..z.states].copy_from_slice(l),
            None => inputs[..z.states].fill(0.0),
        }
        match obs {
            Some(g) => inputs[z.states..z.states + z.obs].copy_from_slice(g),
            None => inputs[z.states..z.states + z.obs].fill(0.0),
        }
        load_env(&mut self.run, &self.d, z, y, u, tape);
        self.run.run();
    }

    /// The adjoint of the state.
    pub fn state(&self) -> &[f64] {
        &self.run.outputs()[..self.z.states]
    }

    /// Adds the last run's adjoints of the held values and the followed params to their sums.
    pub fn add_to_sums(&mut self) {
        self.run.add_to_sums();
    }

    /// The sums of the adjoints of the held values and of the followed params over the runs
    /// since the last call, written into `sums` (held values first: `held + params` long);
    /// they start again at 0.
    pub fn take_sums(&mut self, sums: &mut [f64]) {
        self.run.take_sums(sums);
    }
}

/// The tangent of the step: from the tangents of the state, held values and followed params to
/// those of the next state and of the observed values.
pub(crate) struct Tangent {
    run: ProgramRunner,
    d: Derived,
    z: Sizes,
}

impl Tangent {
    /// The tangent of `p`'s step.
    pub fn new(p: &Problem, backend: ProgramBackend) -> Result<Self, crate::exec::jit::JitError> {
        let z = Sizes::of(p);
        let seeded: Vec<usize> = (0..z.states).chain(z.states + z.inputs..z.states + z.inputs + z.held).collect();
        let outputs: Vec<usize> = (0..z.states + z.obs).collect();
        let d = tangent(p.step_program(), &seeded, &p.chain().params, &outputs);
        Ok(Tangent { run: ProgramRunner::new(&d.program, backend)?, d, z })
    }

    /// The forward values it reads.
    pub fn tape(&self) -> &[TapeEntry] {
        &self.d.tape
    }

    /// Takes the params and held values of `bound`.
    pub fn bind(&mut self, bound: &Bound, held: &[f64]) {
        bind_derived(&mut self.run, &self.d, self.z, bound, held);
    }

    /// Loads the step's point (state `y`, inputs `u`, record `tape`) for the directions to come.
    pub fn load(&mut self, y: &[f64], u: &[f64], tape: &[f64]) {
        load_env(&mut self.run, &self.d, self.z, y, u, tape);
    }

    /// The seed slots: the state's tangent, the held values', the followed params'.
    pub fn seeds_mut(&mut self) -> &mut [f64] {
        let n = self.d.seeds;
        &mut self.run.inputs_mut()[..n]
    }

    /// Runs one direction.
    pub fn run(&mut self) {
        self.run.run();
    }

    /// The next state's tangent.
    pub fn next(&self) -> &[f64] {
        &self.run.outputs()[..self.z.states]
    }

    /// The observed values' tangent.
    pub fn observed(&self) -> &[f64] {
        &self.run.outputs()[self.z.states..]
    }
}
