//! The closed loop: a circuit and a robot stepped in lockstep.
//!
//! Every control tick (e.g. 200 Hz) the sensors are read into the circuit's input neurons, its
//! output neurons are observed and become the servo goals, and then the physics (e.g. 1 kHz) and
//! the circuit (its own `--dt`) both advance to the next tick, the inputs held meanwhile.
//! Dead neurons therefore answer a reading in the same tick; delayed ones integrate over it.

use super::bind::Binding;
use super::math::rpy_of;
use super::metrics::{Accumulator, Metrics, MetricsConfig, Tick};
use super::ports::Ports;
use super::probe::Probes;
use super::record::{Frame, LinkGeom, Recording};
use super::sensors::{self, SensorReader};
use super::world::{BlowUp, World};
use crate::exec::{Backend, Engine, SimError};
use crate::solve::Method;
use nalgebra::{UnitQuaternion, Vector3};

/// How to run the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopOptions {
    /// Simulated time (s).
    pub duration: f64,
    /// Control interval (s): a whole number of physics steps.
    pub control_dt: f64,
    /// The circuit's integration step (s).
    pub circuit_dt: f64,
    /// The circuit's integration method.
    pub method: Method,
    /// Sensor noise scale (0: none).
    pub noise: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Stop this long after a fall (None: run to the end).
    pub stop_after_fall: Option<f64>,
    /// Record every control tick (false: only the metrics are kept).
    pub record: bool,
    /// Move each goal linearly from the last tick's value to this tick's over the physics steps
    /// between them, as a servo given a trajectory does (false: hold each tick's goal).
    pub interpolate_goals: bool,
}

/// Why a run ended early.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The physics left the physical.
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// The circuit diverged.
    #[error(transparent)]
    Circuit(#[from] SimError),
}

/// What a controller that runs beside the circuit sees at a control tick.
pub struct TickView<'a> {
    /// The tick's time (s).
    pub t: f64,
    /// The sensor readings, in [`Ports::sensors`] order (noise included).
    pub readings: &'a [f64],
    /// Whether the robot has fallen (the gait metrics' fall rule) by this tick.
    pub fallen: bool,
}

/// A controller beside the circuit (the neuronal network model of seed 002, say): every control
/// tick, after the circuit's outputs have become the servo goals, it may change them. It sees the
/// robot only through its ports, as a circuit does.
pub trait TickHook {
    /// Adjusts `goals` (in [`Ports::motors`] order) for this tick; `false` ends the run here.
    fn tick(&mut self, view: &TickView<'_>, goals: &mut [f64]) -> bool;
}

/// What a run produced; on an early end, everything recorded until then.
pub struct Outcome {
    /// The trajectory.
    pub recording: Recording,
    /// Gait metrics up to the end (or the fall).
    pub metrics: Metrics,
    /// Physics steps taken.
    pub physics_steps: u64,
    /// Why the run stopped early, if it did.
    pub error: Option<LoopError>,
    /// Every neuron's value at the last tick observed (declaration order): what user-written
    /// advice neurons, such as an integrator of squared torso pitch, have accumulated.
    pub final_values: Vec<f64>,
}

/// The torso: the link of the first IMU, else the root.
fn torso_link(world: &World) -> usize {
    world.model().imus.first().map_or(world.model().root, |i| i.link)
}

fn tilt_of(r: &UnitQuaternion<f64>) -> f64 {
    let up = r * Vector3::z();
    up.z.clamp(-1.0, 1.0).acos()
}

/// Runs the circuit of `engine` on `world` as `binding` says, recording the `probes` neurons at
/// every tick; `hook`, if any, adjusts the goals every tick after the circuit. Ctrl-C ends the run
/// at the next tick, with what was recorded.
pub fn run_loop(
    engine: &mut Engine<'_>,
    binding: &Binding,
    ports: &Ports,
    mut world: World,
    opts: &LoopOptions,
    probes: &Probes,
    mut hook: Option<&mut dyn TickHook>,
) -> Outcome {
    let model = world.model().clone();
    let physics_dt = world.options().dt;
    let per_tick = ((opts.control_dt / physics_dt).round() as u64).max(1);
    let control_dt = per_tick as f64 * physics_dt;
    let n_ticks = (opts.duration / control_dt - 1e-9).ceil().max(0.0) as u64;
    let torso = torso_link(&world);
    let limits: Vec<f64> = model.motors().map(|(_, j)| j.effort).collect();

    let mut reader = SensorReader::new(ports, opts.noise, opts.seed);
    let mut readings = vec![0.0; ports.sensors.len()];
    engine.set_method(opts.method);
    let mut values = vec![0.0; engine.n_neurons()];
    let mut y = engine.initial_state();
    let mut stepper = engine.stepper();
    let mut goals = world.goals();
    // The goals the physics steps move away from (the last tick's, as computed) and the ones
    // they pass through, with `interpolate_goals`.
    let mut from = goals.clone();
    let mut between = goals.clone();

    let mut recording = Recording {
        robot: model.name.clone(),
        links: model
            .links
            .iter()
            .map(|l| LinkGeom { name: l.name.clone(), shapes: display_shapes(&model, l) })
            .collect(),
        terrain: world.options().terrain.boxes(),
        joints: model.motors().map(|(_, j)| j.name.clone()).collect(),
        sensors: ports.sensors.iter().map(|p| p.name.clone()).collect(),
        root: model.root,
        torso,
        mass: model.mass(),
        feet: super::limbs::feet(&model),
        limbs: super::limbs::limbs(&model),
        probes: probes.names.clone(),
        frames: Vec::new(),
    };

    let mut torque = vec![0.0; goals.len()];
    let mut vel = vec![0.0; goals.len()];
    // Filled after every physics step: the buffers are reused, nothing allocates per step.
    let mut c = sensors::Contact::default();
    let tick_of = |world: &World, torque: &mut [f64], vel: &mut [f64], c: &mut sensors::Contact| {
        for k in 0..world.n_motors() {
            torque[k] = world.motor_torque(k);
            vel[k] = world.motor_velocity(k);
        }
        sensors::contact_into(world, c);
        (sensors::root_pose(world), world.link_pose(torso).rotation)
    };
    let (root0, tr0) = tick_of(&world, &mut torque, &mut vel, &mut c);
    let c0 = c.clone();
    let standing = root0.translation.z - world.options().terrain.height_at(root0.translation.x);
    let first = Tick {
        t: 0.0,
        dt: physics_dt,
        base: root0.translation.vector.into(),
        torso_rpy: rpy_of(&tr0),
        torso_tilt: tilt_of(&tr0),
        joint_torque: &torque,
        joint_vel: &vel,
        torque_limit: &limits,
        foot_force: &c0.foot_force,
        cop: c0.cop,
        support: &c0.support,
    };
    let mut acc = Accumulator::new(MetricsConfig::new(model.mass(), standing), &first);

    let mut error: Option<LoopError> = None;
    let mut steps = 0u64;
    let mut fall_time: Option<f64> = None;
    for tick in 0..=n_ticks {
        let t = tick as f64 * control_dt;
        // Sense, then think: the circuit sees the readings of this instant.
        reader.read(&world, &mut readings);
        world.mark_sensors();
        let held = engine.held_inputs();
        for &(j, k) in &binding.inputs {
            held[j] = readings[k];
        }
        if let Err(e) = engine.observe_checked(t, &y, &mut values) {
            error = Some(LoopError::Circuit(e));
            break;
        }
        for &(id, k) in &binding.outputs {
            goals[k] = values[id];
        }
        let mut hook_stop = false;
        if let Some(h) = hook.as_deref_mut() {
            let view = TickView { t, readings: &readings, fallen: fall_time.is_some() };
            hook_stop = !h.tick(&view, &mut goals);
        }
        if !opts.interpolate_goals {
            world.set_goals(&goals);
        }
        if opts.record {
            let mut f = frame(&world, t, torso, &readings);
            f.probes = probes.ids.iter().map(|&id| values.get(id).copied().unwrap_or(f64::NAN)).collect();
            recording.frames.push(f);
        }
        if tick == n_ticks || hook_stop {
            break;
        }
        if crate::interrupt::requested() {
            error = Some(LoopError::Circuit(SimError::Interrupted { t }));
            break;
        }
        if let (Some(tf), Some(after)) = (fall_time, opts.stop_after_fall)
            && t >= tf + after
        {
            break;
        }
        // Act: physics to the next tick ...
        for s in 1..=per_tick {
            if opts.interpolate_goals {
                if s == per_tick {
                    // The tick's own goals at the end, exactly.
                    world.set_goals(&goals);
                } else {
                    let w = s as f64 / per_tick as f64;
                    for k in 0..goals.len() {
                        between[k] = from[k] + w * (goals[k] - from[k]);
                    }
                    world.set_goals(&between);
                }
            }
            if let Err(e) = world.step() {
                error = Some(LoopError::BlowUp(e));
                break;
            }
            steps += 1;
            let (root, tr) = tick_of(&world, &mut torque, &mut vel, &mut c);
            acc.push(&Tick {
                t: world.time(),
                dt: physics_dt,
                base: root.translation.vector.into(),
                torso_rpy: rpy_of(&tr),
                torso_tilt: tilt_of(&tr),
                joint_torque: &torque,
                joint_vel: &vel,
                torque_limit: &limits,
                foot_force: &c.foot_force,
                cop: c.cop,
                support: &c.support,
            });
        }
        if error.is_some() {
            break;
        }
        from.copy_from_slice(&goals);
        if fall_time.is_none() {
            fall_time = acc.finish().time_to_fall_s;
        }
        // ... and the circuit with it.
        if let Err(e) = engine.advance(&mut stepper, &mut y, t, t + control_dt, opts.circuit_dt) {
            error = Some(LoopError::Circuit(e));
            break;
        }
    }
    Outcome { recording, metrics: acc.finish(), physics_steps: steps, error, final_values: values }
}

/// A link's drawn shapes, with its pads added so that the feet show where they touch.
fn display_shapes(model: &super::model::RobotModel, link: &super::model::Link) -> Vec<super::model::Shape> {
    let mut shapes = link.visuals.clone();
    if let Some(l) = model.link(&link.name) {
        for pad in model.pads.iter().filter(|p| p.link == l) {
            shapes.push(super::model::Shape {
                origin: super::model::Pose {
                    xyz: [pad.xyz[0], pad.xyz[1], pad.xyz[2] + pad.size[2] / 2.0],
                    rpy: [0.0; 3],
                },
                geometry: super::model::Geometry::Box { size: pad.size },
            });
        }
    }
    shapes
}

fn frame(world: &World, t: f64, torso: usize, readings: &[f64]) -> Frame {
    let model = world.model();
    let links = (0..model.links.len())
        .map(|l| {
            let pose = world.link_pose(l);
            let (p, r) = (pose.translation, pose.rotation);
            [p.x, p.y, p.z, r.w, r.i, r.j, r.k]
        })
        .collect();
    let c = sensors::contact(world);
    Frame {
        t,
        links,
        angles: (0..world.n_motors()).map(|k| world.motor_angle(k)).collect(),
        targets: world.goals(),
        sensors: readings.to_vec(),
        cop: c.cop,
        cop_z: c.cop_z,
        torso_rpy: rpy_of(&world.link_pose(torso).rotation),
        foot_force: c.foot_force,
        touching: c.touching,
        probes: Vec::new(),
    }
}
