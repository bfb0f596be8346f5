//! Sensor readings: the physics state turned into the values a circuit's input neurons receive,
//! with optional Gaussian noise from a seeded generator (so noisy runs repeat exactly).

use super::math::rpy_of;
use super::ports::{Ports, Sensor};
use super::world::World;
use nalgebra::Isometry3;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A pad is loaded, and takes part in the CoP, above this force (N); a foot with a loaded pad is in
/// contact, and its sole is part of the support polygon.
pub const CONTACT_FORCE: f64 = 0.05;

/// Noise levels (standard deviations) at `--noise 1`; `--noise S` scales them all by S.
pub const NOISE_ANGLE: f64 = 0.002; // rad: about one AX-12 count
/// Joint velocity noise (rad/s).
pub const NOISE_VELOCITY: f64 = 0.02;
/// Gyro noise (rad/s).
pub const NOISE_GYRO: f64 = 0.01;
/// Accelerometer noise (m/s²).
pub const NOISE_ACC: f64 = 0.05;
/// Pad force noise (N).
pub const NOISE_FORCE: f64 = 0.05;

/// Where the feet press on the ground.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Contact {
    /// Total normal force per foot (N), in [`crate::robot::model::RobotModel::feet`] order.
    pub foot_force: Vec<f64>,
    /// Overall centre of pressure, world x, y.
    pub cop: Option<[f64; 2]>,
    /// World z of the contact surface under the CoP: the force-weighted mean height of the loaded
    /// pads' contact faces (on a stair's tread, the tread's height). `None` with the CoP.
    pub cop_z: Option<f64>,
    /// Whether each foot is in contact (has a loaded pad), same order.
    pub touching: Vec<bool>,
    /// World x, y of the sole outlines of the feet in contact (the corners of their pads' contact
    /// faces that bound them): their convex hull is the support polygon (the shipped robots' pads
    /// sit at the corners of the sole plate).
    pub support: Vec<[f64; 2]>,
}

/// Computes the contact summary from the pads.
pub fn contact(world: &World) -> Contact {
    let mut c = Contact::default();
    contact_into(world, &mut c);
    c
}

/// [`contact`] into buffers that are reused (the robot loop calls it after every physics step).
pub fn contact_into(world: &World, c: &mut Contact) {
    c.foot_force.clear();
    c.foot_force.resize(world.n_feet(), 0.0);
    c.touching.clear();
    c.touching.resize(world.n_feet(), false);
    c.support.clear();
    let (mut fx, mut fy, mut fz, mut total) = (0.0, 0.0, 0.0, 0.0);
    for (p, &force) in world.pad_forces().iter().enumerate() {
        let foot = world.pad_foot(p);
        if let Some(slot) = c.foot_force.get_mut(foot) {
            *slot += force;
        }
        if force > CONTACT_FORCE {
            let at = world.pad_position(p);
            fx += force * at.x;
            fy += force * at.y;
            fz += force * at.z;
            total += force;
            if let Some(t) = c.touching.get_mut(foot) {
                *t = true;
            }
        }
    }
    c.cop = (total > CONTACT_FORCE).then(|| [fx / total, fy / total]);
    c.cop_z = (total > CONTACT_FORCE).then(|| fz / total);
    for (foot, &touching) in c.touching.iter().enumerate() {
        if touching {
            world.sole_outline_into(foot, &mut c.support);
        }
    }
}

/// Reads sensors into a vector in [`Ports::sensors`] order.
pub struct SensorReader {
    kinds: Vec<Sensor>,
    noise: f64,
    rng: ChaCha8Rng,
}

impl SensorReader {
    /// A reader for these ports; `noise` scales the standard deviations (0: exact readings).
    pub fn new(ports: &Ports, noise: f64, seed: u64) -> SensorReader {
        SensorReader { kinds: ports.kinds.clone(), noise: noise.max(0.0), rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// Fills `out` (one value per sensor port).
    pub fn read(&mut self, world: &World, out: &mut [f64]) {
        let model = world.model();
        let root = world.link_pose(model.root);
        let heading = rpy_of(&root.rotation)[2];
        let c = contact(world);
        for (k, slot) in out.iter_mut().enumerate().take(self.kinds.len()) {
            let kind = self.kinds[k];
            let (value, sigma) = match kind {
                Sensor::JointPos(k) => (world.motor_angle(k), NOISE_ANGLE),
                Sensor::JointVel(k) => (world.motor_velocity(k), NOISE_VELOCITY),
                Sensor::Gyro(i, a) => (world.imu_gyro(i)[a], NOISE_GYRO),
                Sensor::Acc(i, a) => (world.imu_acc(i)[a], NOISE_ACC),
                Sensor::Roll(i) => (world.imu_rotation(i).map_or(0.0, |r| rpy_of(&r)[0]), NOISE_ANGLE),
                Sensor::Pitch(i) => (world.imu_rotation(i).map_or(0.0, |r| rpy_of(&r)[1]), NOISE_ANGLE),
                Sensor::Pad(p) => (world.pad_forces()[p], NOISE_FORCE),
                Sensor::FootForce(f) => (c.foot_force.get(f).copied().unwrap_or(0.0), NOISE_FORCE),
                Sensor::FootCopX(f) | Sensor::FootCopY(f) => {
                    let axis = if matches!(kind, Sensor::FootCopX(_)) { 0 } else { 1 };
                    (foot_cop(world, f, axis), 0.0)
                }
                Sensor::CopX | Sensor::CopY => {
                    let v = match c.cop {
                        Some(p) => {
                            // Ahead of / left of the root, in its heading frame.
                            let d = [p[0] - root.translation.x, p[1] - root.translation.y];
                            let (s, co) = heading.sin_cos();
                            if matches!(kind, Sensor::CopX) { co * d[0] + s * d[1] } else { -s * d[0] + co * d[1] }
                        }
                        None => 0.0,
                    };
                    (v, 0.0)
                }
            };
            *slot = value + self.gauss(sigma);
        }
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if self.noise == 0.0 || sigma == 0.0 {
            return 0.0;
        }
        match Normal::new(0.0, sigma * self.noise) {
            Ok(n) => n.sample(&mut self.rng),
            Err(_) => 0.0,
        }
    }
}

/// Foot `foot`'s CoP along axis 0 (x) or 1 (y) of its link frame, from its own pads (0 unloaded).
fn foot_cop(world: &World, foot: usize, axis: usize) -> f64 {
    let model = world.model();
    let (mut m, mut total) = (0.0, 0.0);
    for (p, pad) in model.pads.iter().enumerate() {
        if world.pad_foot(p) == foot {
            let force = world.pad_forces()[p];
            m += force * pad.xyz[axis];
            total += force;
        }
    }
    if total > CONTACT_FORCE { m / total } else { 0.0 }
}

/// The pose of the root link, for records and metrics.
pub fn root_pose(world: &World) -> Isometry3<f64> {
    world.link_pose(world.model().root)
}
