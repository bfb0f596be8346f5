//! A circuit bound to a robot, ready to be run as often as wanted: the one entry point the CLI,
//! the benchmarks and the NP search share.

use super::bind::{Binding, bind};
use super::model::RobotModel;
use super::ports::Ports;
use super::run::{LoopOptions, Outcome, TickHook, run_loop};
use super::world::{PhysicsOptions, World};
use crate::diag::Diag;
use crate::exec::jit::{Jit, JitError};
use crate::exec::{Backend, Interp, SharedInputs};
use crate::ir::{Bound, Circuit};

/// Which evaluator runs the circuit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Evaluator {
    /// Native code (cranelift).
    Jit,
    /// The reference interpreter.
    Interp,
}

/// A checked circuit and a robot whose ports it matches.
pub struct Rollout<'c> {
    circuit: &'c Circuit,
    model: RobotModel,
    ports: Ports,
    binding: Binding,
}

impl<'c> Rollout<'c> {
    /// Binds `circuit` to `model`; the errors name the ports the robot lacks.
    pub fn new(circuit: &'c Circuit, model: RobotModel) -> Result<Rollout<'c>, Vec<Diag>> {
        let ports = Ports::of(&model);
        let binding = bind(circuit, &ports, &model.name)?;
        Ok(Rollout { circuit, model, ports, binding })
    }

    /// The robot.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The robot's ports.
    pub fn ports(&self) -> &Ports {
        &self.ports
    }

    /// Runs once with these param values. The JIT compiles afresh here; `Err` only when it cannot
    /// (the caller may retry with [`Evaluator::Interp`]).
    pub fn run(
        &self,
        bound: &Bound,
        physics: PhysicsOptions,
        opts: &LoopOptions,
        evaluator: Evaluator,
    ) -> Result<Outcome, JitError> {
        self.run_with(bound, physics, opts, evaluator, None)
    }

    /// [`Rollout::run`] with a controller beside the circuit ([`TickHook`]).
    pub fn run_with(
        &self,
        bound: &Bound,
        physics: PhysicsOptions,
        opts: &LoopOptions,
        evaluator: Evaluator,
        hook: Option<&mut dyn TickHook>,
    ) -> Result<Outcome, JitError> {
        let inputs = SharedInputs::new(self.circuit.inputs().iter().map(|&i| bound.init[i]).collect());
        let mut backend: Box<dyn Backend + '_> = match evaluator {
            Evaluator::Interp => Box::new(Interp::new(self.circuit, bound, Box::new(inputs.clone()))),
            Evaluator::Jit => Box::new(Jit::new(self.circuit, bound, Box::new(inputs.clone()))?),
        };
        let world = World::new(self.model.clone(), physics);
        Ok(run_loop(self.circuit, backend.as_mut(), &inputs, &self.binding, &self.ports, world, opts, hook))
    }
}
