//! A circuit bound to a robot, compiled once and run as often as wanted with new values: the one
//! entry point the CLI, the benchmarks, the NP search and the NNM trials share.

use super::bind::{Binding, bind};
use super::model::RobotModel;
use super::ports::Ports;
use super::probe::Probes;
use super::run::{LoopOptions, Outcome, TickHook, run_loop};
use super::world::{PhysicsOptions, World};
use crate::diag::Diag;
use crate::exec::{Engine, EngineOptions, InputSource, Note};
use crate::ir::{Bound, Circuit, NeuronId};

/// A checked circuit, compiled, and a robot whose ports it matches.
pub struct Rollout<'c> {
    model: RobotModel,
    ports: Ports,
    binding: Binding,
    engine: Engine<'c>,
    probes: Probes,
}

impl<'c> Rollout<'c> {
    /// Binds `circuit` to `model` and compiles it with the values of `bound`; every input must be a
    /// sensor of the robot. The errors name the ports the robot lacks.
    pub fn new(
        circuit: &'c Circuit,
        bound: &Bound,
        model: RobotModel,
        opts: &EngineOptions,
    ) -> Result<Rollout<'c>, Vec<Diag>> {
        Self::with_inputs(circuit, bound, model, opts, InputSource::defaults(circuit, bound), &[])
    }

    /// [`Rollout::new`] where the inputs in `given` take their values from `inputs` (constants or
    /// a series) instead of from sensors.
    pub fn with_inputs(
        circuit: &'c Circuit,
        bound: &Bound,
        model: RobotModel,
        opts: &EngineOptions,
        inputs: InputSource,
        given: &[NeuronId],
    ) -> Result<Rollout<'c>, Vec<Diag>> {
        let ports = Ports::of(&model);
        let binding = bind(circuit, &ports, &model.name, given)?;
        let engine = Engine::new(circuit, bound, inputs, opts);
        Ok(Rollout { model, ports, binding, engine, probes: Probes::default() })
    }

    /// The robot.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The robot's ports.
    pub fn ports(&self) -> &Ports {
        &self.ports
    }

    /// Which circuit ports drive and read which robot ports.
    pub fn binding(&self) -> &Binding {
        &self.binding
    }

    /// Records these neurons at every tick of the runs to come ([`crate::robot::probe::select`]
    /// chooses them; none by default).
    pub fn set_probes(&mut self, probes: Probes) {
        self.probes = probes;
    }

    /// What the user should know about how the circuit runs (a JIT fallback).
    pub fn note(&self) -> Option<&Note> {
        self.engine.note()
    }

    /// The note, taken away (to be shown once).
    pub fn take_note(&mut self) -> Option<Note> {
        self.engine.take_note()
    }

    /// Runs once with these values (rebound, never recompiled), from the robot's initial pose.
    pub fn run(&mut self, bound: &Bound, physics: PhysicsOptions, opts: &LoopOptions) -> Outcome {
        self.run_with(bound, physics, opts, None)
    }

    /// [`Rollout::run`] with a controller beside the circuit ([`TickHook`]).
    pub fn run_with(
        &mut self,
        bound: &Bound,
        physics: PhysicsOptions,
        opts: &LoopOptions,
        hook: Option<&mut dyn TickHook>,
    ) -> Outcome {
        self.engine.rebind(bound);
        let world = World::new(self.model.clone(), physics);
        run_loop(&mut self.engine, &self.binding, &self.ports, world, opts, &self.probes, hook)
    }
}
