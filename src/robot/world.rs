//! The physics of one robot on one terrain: rapier3d bodies, impulse joints with position servos,
//! foot pads, and the per-step readings the sensors and metrics need.
//!
//! Choices (docs/robots.md explains them): impulse joints, not multibody ones, because they step
//! 5–8× faster and hold a motor-driven humanoid at 1 kHz; ForceBased motors so that stiffness and
//! damping are N·m/rad and N·m·s/rad, not mass-scaled, or PD torques computed here, whose stiffness
//! does not depend on the solver iterations ([`ServoModel`]); the robot collides only with the
//! terrain.

use super::metrics::convex_hull;
pub use super::model::ServoModel;
use super::model::{Geometry, JointKind, Pad, RobotModel, Shape};
use super::terrain::Terrain;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

/// Body speeds beyond these mean the simulation has blown up, not that the robot moves.
const MAX_LINEAR_SPEED: f64 = 50.0;
const MAX_ANGULAR_SPEED: f64 = 500.0;
/// Gap between the lowest point of the robot and the ground when it is placed (m).
const DROP_CLEARANCE: f64 = 0.0005;

/// Solver iterations per physics step unless asked otherwise.
pub const DEFAULT_SOLVER_ITERATIONS: u32 = 4;

/// How to simulate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsOptions {
    /// Physics step (s).
    pub dt: f64,
    /// Solver iterations per step (rapier substeps).
    pub solver_iterations: usize,
    /// Coulomb friction between feet and ground.
    pub friction: f64,
    /// The ground.
    pub terrain: Terrain,
    /// Extra height above the ground at which the robot is placed (m), e.g. 0.05 for a drop test.
    pub drop_height: f64,
    /// How the servos make their torque.
    pub servo: ServoModel,
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        PhysicsOptions {
            dt: 1e-3,
            solver_iterations: DEFAULT_SOLVER_ITERATIONS as usize,
            friction: 0.9,
            terrain: Terrain::Flat,
            drop_height: 0.0,
            servo: ServoModel::Motor,
        }
    }
}

/// A physics blow-up: the state stopped being physical.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the physics blew up at t = {t:.4} s: link `{link}` {what}")]
pub struct BlowUp {
    /// Time (s).
    pub t: f64,
    /// The first bad link.
    pub link: String,
    /// What went wrong, e.g. "has a non-finite position".
    pub what: String,
}

/// One motor's servo state.
#[derive(Clone, Copy, Debug)]
struct ServoState {
    /// The (quantised, clamped) goal the circuit asked for.
    goal: f64,
    /// The set point the motor tracks, moving towards `goal` no faster than the speed limit.
    setpoint: f64,
    /// What the rapier motor was last given (set point, velocity, stiffness): touching a joint
    /// marks it modified and costs rapier work, so unchanged motors are left alone.
    applied: (f32, f32, f32),
}

/// A simulated robot in its world.
pub struct World {
    model: RobotModel,
    pw: PhysicsWorld,
    opts: PhysicsOptions,
    /// Rapier body of every link.
    bodies: Vec<RigidBodyHandle>,
    /// For each motor: model joint index and rapier joint.
    motors: Vec<(usize, ImpulseJointHandle)>,
    /// Joint frames in the parent and child bodies (as rapier sees them), per motor.
    frames: Vec<(UnitQuaternion<f64>, UnitQuaternion<f64>)>,
    servos: Vec<ServoState>,
    /// Pad colliders, parallel to `model.pads`.
    pads: Vec<ColliderHandle>,
    /// Normal force on every pad after the last step (N).
    pad_force: Vec<f64>,
    /// The foot (index into `model.feet()`) of every pad, and how many feet there are.
    pad_foot: Vec<usize>,
    n_feet: usize,
    /// Each foot's sole outline, by link: the corners of its pads' contact faces that are corners
    /// of their hull (the others can never be), in the link's frame.
    soles: Vec<Vec<(usize, Vec<Point3<f64>>)>>,
    /// Torque each motor applied in the last step (N·m).
    torque: Vec<f64>,
    /// Velocity of each IMU point before the last step, for the accelerometer.
    imu_vel_prev: Vec<Vector3<f64>>,
    imu_acc: Vec<Vector3<f64>>,
    /// IMU velocities and the time when the sensors were last read: the accelerometer reports
    /// the mean acceleration since then, as a real one's decimation filter does. (One physics
    /// step's velocity difference is dominated by contact chatter.)
    imu_vel_mark: Vec<Vector3<f64>>,
    t_mark: f64,
    t: f64,
    /// The PD servos' torque on every link in this step (world frame, N·m), by link.
    link_torque: Vec<Vector3<f64>>,
}

fn f(v: f64) -> f32 {
    v as f32
}

// rapier is in f32 (glam types); models, kinematics and sensors are in f64 (nalgebra).

fn vec(v: &Vector3<f64>) -> Vector {
    Vector::new(f(v.x), f(v.y), f(v.z))
}

fn quat(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(f(q.i), f(q.j), f(q.k), f(q.w)).normalize()
}

fn iso(p: &Isometry3<f64>) -> Pose {
    Pose::from_parts(vec(&p.translation.vector), quat(&p.rotation))
}

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn q4(r: &Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64))
}

/// Gravity's specific force at rest (m/s²), world frame: what an accelerometer at rest reads.
fn at_rest() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, 9.81)
}

/// The shortest rotation taking the x axis onto the unit vector `axis`: the quaternion half-way
/// between them, (1 + x·axis, x × axis) normalised, which for the shipped robots' axes is exact
/// (`UnitQuaternion::rotation_between` goes through an arc cosine and lands a bit off). The joint
/// frames, and with them every joint angle read, are built from it.
fn x_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    let x = Vector3::x();
    let d = x.dot(axis);
    if d < -1.0 + 1e-12 {
        // Opposite: half a turn about any axis perpendicular to x.
        return UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    }
    UnitQuaternion::new_normalize(Quaternion::from_parts(1.0 + d, x.cross(axis)))
}

/// The four corners of a pad's contact face (its lowest face), in its link's frame.
fn face_corners(pad: &Pad) -> [Point3<f64>; 4] {
    let (hx, hy) = (pad.size[0] / 2.0, pad.size[1] / 2.0);
    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        .map(|(dx, dy)| Point3::new(pad.xyz[0] + dx, pad.xyz[1] + dy, pad.xyz[2]))
}

/// Foot `foot`'s sole outline by link: the corners of its pads' contact faces on that link that are
/// corners of their convex hull in the link's x-y plane. A foot's pads lie flat under its sole, so
/// the other corners stay inside the hull however the foot turns, and the support polygon needs
/// only these: four a foot on the shipped robots instead of sixteen.
fn sole_outline(model: &RobotModel, pad_foot: &[usize], foot: usize) -> Vec<(usize, Vec<Point3<f64>>)> {
    let mut by_link: Vec<(usize, Vec<Point3<f64>>)> = Vec::new();
    for (pad, _) in model.pads.iter().zip(pad_foot).filter(|(_, f)| **f == foot) {
        let corners = face_corners(pad);
        match by_link.iter_mut().find(|(l, _)| *l == pad.link) {
            Some((_, v)) => v.extend(corners),
            None => by_link.push((pad.link, corners.to_vec())),
        }
    }
    for (_, corners) in &mut by_link {
        let hull = convex_hull(&corners.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>());
        corners.retain(|c| hull.contains(&[c.x, c.y]));
    }
    by_link
}

/// World poses of every link for the given motor angles (by joint index), root at `root`.
pub fn forward_kinematics(model: &RobotModel, angles: &[f64], root: Isometry3<f64>) -> Vec<Isometry3<f64>> {
    let mut poses = vec![Isometry3::identity(); model.links.len()];
    let mut done = vec![false; model.links.len()];
    if let Some(p) = poses.get_mut(model.root) {
        *p = root;
    }
    if let Some(d) = done.get_mut(model.root) {
        *d = true;
    }
    // Joints may come in any order in the file: sweep until every reachable link is placed
    // (at most one sweep per tree level).
    for _ in 0..model.joints.len() + 1 {
        let mut progress = false;
        for (j, joint) in model.joints.iter().enumerate() {
            if done[joint.parent] && !done[joint.child] {
                let q = if joint.kind == JointKind::Revolute { angles.get(j).copied().unwrap_or(0.0) } else { 0.0 };
                // The axis is a unit vector (the URDF reader normalises it).
                let turn = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(Vector3::from(joint.axis)), q);
                poses[joint.child] = poses[joint.parent] * joint.origin.isometry() * turn;
                done[joint.child] = true;
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
    poses
}

/// The corners (or extreme points) of a shape in its link frame.
fn shape_points(s: &Shape) -> Vec<Point3<f64>> {
    let o = s.origin.isometry();
    let local: Vec<Point3<f64>> = match s.geometry {
        Geometry::Box { size } => {
            let h = Vector3::from(size) * 0.5;
            let mut v = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        v.push(Point3::new(sx * h.x, sy * h.y, sz * h.z));
                    }
                }
            }
            v
        }
        Geometry::Sphere { radius } => vec![Point3::new(0.0, 0.0, -radius), Point3::new(0.0, 0.0, radius)],
        Geometry::Cylinder { radius, length } => {
            let mut v = Vec::new();
            for z in [-length / 2.0, length / 2.0] {
                for k in 0..8 {
                    let a = k as f64 * std::f64::consts::FRAC_PI_4;
                    v.push(Point3::new(radius * a.cos(), radius * a.sin(), z));
                }
            }
            v
        }
    };
    local.into_iter().map(|p| o * p).collect()
}

fn collider_for(shape: &Shape) -> ColliderBuilder {
    let o = shape.origin.isometry();
    match shape.geometry {
        Geometry::Box { size } => {
            ColliderBuilder::cuboid(f(size[0] / 2.0), f(size[1] / 2.0), f(size[2] / 2.0)).position(iso(&o))
        }
        Geometry::Sphere { radius } => ColliderBuilder::ball(f(radius)).position(iso(&o)),
        Geometry::Cylinder { radius, length } => {
            // rapier's cylinders run along y, URDF's along z.
            let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            ColliderBuilder::cylinder(f(length / 2.0), f(radius)).position(iso(&(o * turn)))
        }
    }
}

const TERRAIN_GROUP: Group = Group::GROUP_1;
const ROBOT_GROUP: Group = Group::GROUP_2;

impl World {
    /// Builds the robot in its initial posture, standing on the terrain at the origin facing +x.
    pub fn new(model: RobotModel, opts: PhysicsOptions) -> World {
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, 0.0, -9.81);
        pw.integration_parameters.dt = f(opts.dt);
        pw.integration_parameters.num_solver_iterations = opts.solver_iterations.max(1);
        // The defaults are tuned for metre-sized objects: a 5 mm slop is large against a 2 cm sole.
        pw.integration_parameters.length_unit = 0.1;
        // PD servos, the fast option, go without continuous collision detection: the links move
        // at most a few m/s, under 5 mm a step at 1 kHz, and CCD's sweep tests cost 5 % of a
        // HOAP-1 step. The motors keep it so that their figures stay: HOAP-1's walks on the flat
        // and the stairs are bit-identical without it, but the Bioloid's chattering stand at 4
        // iterations falls at 2.3 s instead of 2.9 (docs/robots.md §9).
        if opts.servo == ServoModel::Pd {
            pw.integration_parameters.max_ccd_substeps = 0;
        }

        let ground = pw.bodies.insert(RigidBodyBuilder::fixed());
        for b in opts.terrain.boxes() {
            let c = ColliderBuilder::cuboid(f(b.half[0]), f(b.half[1]), f(b.half[2]))
                .position(iso(&Isometry3::from_parts(Translation3::from(b.center), b.rotation)))
                .friction(f(opts.friction))
                .collision_groups(InteractionGroups::new(TERRAIN_GROUP, ROBOT_GROUP, InteractionTestMode::And));
            pw.colliders.insert_with_parent(c, ground, &mut pw.bodies);
        }

        // Place the robot: initial posture, then lift so that its lowest point clears the ground.
        let poses0 = forward_kinematics(&model, &model.initial, Isometry3::identity());
        let mut lowest = f64::INFINITY;
        for (l, link) in model.links.iter().enumerate() {
            for s in &link.collisions {
                for p in shape_points(s) {
                    lowest = lowest.min((poses0[l] * p).z);
                }
            }
        }
        for pad in &model.pads {
            lowest = lowest.min((poses0[pad.link] * Point3::from(pad.xyz)).z);
        }
        if !lowest.is_finite() {
            lowest = 0.0;
        }
        let ground_z = opts.terrain.height_at(0.0);
        let lift = Isometry3::translation(0.0, 0.0, ground_z - lowest + DROP_CLEARANCE + opts.drop_height);
        let poses: Vec<Isometry3<f64>> = poses0.iter().map(|p| lift * p).collect();

        let groups = InteractionGroups::new(ROBOT_GROUP, TERRAIN_GROUP, InteractionTestMode::And);
        let mut bodies = Vec::with_capacity(model.links.len());
        for (l, link) in model.links.iter().enumerate() {
            let i = link.inertia;
            let inertia = Mat3::from_cols(
                Vector::new(f(i[0]), f(i[3]), f(i[4])),
                Vector::new(f(i[3]), f(i[1]), f(i[5])),
                Vector::new(f(i[4]), f(i[5]), f(i[2])),
            );
            // The armature of the servo that turns this link. rapier's impulse joints have no
            // joint-space inertia, so it is added about all three axes of the link: about the
            // joint axis it is the rotor's; about the other two it stands for the servo body
            // the link carries. It also keeps the solver's mass ratios in range: HOAP-1's 33 g
            // hip-yaw links, with nothing added, let a stance hip give way by 0.18 rad in
            // single support (docs/robots.md §9).
            let armature: f64 = model
                .joints
                .iter()
                .filter(|j| j.child == l && j.kind == JointKind::Revolute)
                .map(|j| j.servo.armature)
                .sum();
            let inertia = inertia + Mat3::IDENTITY * f(armature);
            let mprops = MassProperties::with_inertia_matrix(vec(&Vector3::from(link.com)), f(link.mass), inertia);
            let rb =
                RigidBodyBuilder::dynamic().pose(iso(&poses[l])).additional_mass_properties(mprops).can_sleep(false);
            let h = pw.bodies.insert(rb);
            for s in &link.collisions {
                let c = collider_for(s).density(0.0).friction(f(opts.friction)).collision_groups(groups);
                pw.colliders.insert_with_parent(c, h, &mut pw.bodies);
            }
            bodies.push(h);
        }
        let mut pads = Vec::with_capacity(model.pads.len());
        for pad in &model.pads {
            let half = Vector3::from(pad.size) * 0.5;
            let centre = Vector3::new(pad.xyz[0], pad.xyz[1], pad.xyz[2] + half.z);
            let c = ColliderBuilder::cuboid(f(half.x), f(half.y), f(half.z))
                .translation(vec(&centre))
                .density(0.0)
                .friction(f(opts.friction))
                .collision_groups(groups);
            pads.push(pw.colliders.insert_with_parent(c, bodies[pad.link], &mut pw.bodies));
        }

        let mut motors = Vec::new();
        let mut frames = Vec::new();
        let mut servos = Vec::new();
        for (j, joint) in model.joints.iter().enumerate() {
            let (b1, b2) = (bodies[joint.parent], bodies[joint.child]);
            // rapier turns a revolute joint about its frames' x axis: align x with the URDF axis.
            let align = x_onto(&Vector3::from(joint.axis));
            let origin = joint.origin.isometry();
            let frame1 = Isometry3::from_parts(origin.translation, origin.rotation * align);
            let frame2 = Isometry3::from_parts(Translation3::identity(), align);
            let mut g = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(iso(&frame1))
                .local_frame2(iso(&frame2))
                .contacts_enabled(false);
            if joint.kind == JointKind::Fixed {
                g = GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
                    .local_frame1(iso(&frame1))
                    .local_frame2(iso(&frame2))
                    .contacts_enabled(false);
                pw.impulse_joints.insert(b1, b2, g, true);
                continue;
            }
            if joint.lower.is_finite() && joint.upper.is_finite() {
                g = g.limits(JointAxis::AngX, [f(joint.lower), f(joint.upper)]);
            }
            let q0 = model.initial.get(j).copied().unwrap_or(0.0);
            // A PD servo's joint has no motor: its torque comes as link torques (`drive_pd`).
            if opts.servo == ServoModel::Motor {
                g = g
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .set_motor(JointAxis::AngX, f(q0), 0.0, f(joint.servo.kp), f(joint.servo.kd + joint.damping))
                    .motor_max_force(JointAxis::AngX, f(joint.effort));
            }
            let h = pw.impulse_joints.insert(b1, b2, g, true);
            motors.push((j, h));
            frames.push((frame1.rotation, frame2.rotation));
            servos.push(ServoState { goal: q0, setpoint: q0, applied: (f(q0), 0.0, f(joint.servo.kp)) });
        }
        let n_motors = motors.len();
        let n_links = model.links.len();
        let n_imus = model.imus.len();
        let n_pads = model.pads.len();
        let feet = model.feet();
        let pad_foot: Vec<usize> =
            model.pads.iter().map(|p| feet.iter().position(|f| *f == p.foot).unwrap_or(0)).collect();
        let n_feet = feet.len();
        let soles = (0..n_feet).map(|f| sole_outline(&model, &pad_foot, f)).collect();
        let mut world = World {
            model,
            pw,
            opts,
            bodies,
            motors,
            frames,
            servos,
            pads,
            pad_force: vec![0.0; n_pads],
            pad_foot,
            n_feet,
            soles,
            torque: vec![0.0; n_motors],
            imu_vel_prev: vec![Vector3::zeros(); n_imus],
            imu_acc: vec![at_rest(); n_imus],
            imu_vel_mark: vec![Vector3::zeros(); n_imus],
            t_mark: 0.0,
            t: 0.0,
            link_torque: vec![Vector3::zeros(); n_links],
        };
        // At rest before the first step: the accelerometer reads +g.
        for i in 0..n_imus {
            world.imu_acc[i] = world.imu_rotation(i).map_or(at_rest(), |r| r.inverse_transform_vector(&at_rest()));
        }
        world
    }

    /// The model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The options it was built with.
    pub fn options(&self) -> &PhysicsOptions {
        &self.opts
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Number of motors.
    pub fn n_motors(&self) -> usize {
        self.motors.len()
    }

    /// Sets the servo goals (rad), one per motor in model motor order. Goals are clamped to the
    /// joint limits and quantised as the servo's position register is; non-finite goals are ignored.
    pub fn set_goals(&mut self, goals: &[f64]) {
        for (k, &g) in goals.iter().enumerate().take(self.motors.len()) {
            if !g.is_finite() {
                continue;
            }
            let joint = &self.model.joints[self.motors[k].0];
            let (lo, hi) = (joint.lower.min(joint.upper), joint.upper.max(joint.lower));
            let mut g = g.clamp(lo, hi);
            let q = joint.servo.quantum;
            if q > 0.0 {
                // A whole count, but never one past a limit (the register's angle limits are counts too).
                g = (g / q).round() * q;
                if g > hi {
                    g -= q;
                } else if g < lo {
                    g += q;
                }
            }
            self.servos[k].goal = g;
        }
    }

    /// The current goals (rad).
    pub fn goals(&self) -> Vec<f64> {
        self.servos.iter().map(|s| s.goal).collect()
    }

    /// Advances one physics step.
    pub fn step(&mut self) -> Result<(), BlowUp> {
        match self.opts.servo {
            ServoModel::Motor => self.drive_motors(),
            ServoModel::Pd => self.drive_pd(),
        }
        for i in 0..self.model.imus.len() {
            self.imu_vel_prev[i] = self.imu_velocity(i);
        }
        self.pw.step();
        let dt = self.opts.dt;
        self.t += dt;
        self.check()?;
        if self.opts.servo == ServoModel::Motor {
            let substeps = self.pw.integration_parameters.num_solver_iterations as f64;
            for (k, &(_, h)) in self.motors.iter().enumerate() {
                let impulse =
                    self.pw.impulse_joints.get(h).map_or(0.0, |j| j.data.motors[JointAxis::AngX as usize].impulse);
                // rapier writes back the impulse of the last substep: scale to the whole step.
                self.torque[k] = impulse as f64 * substeps / dt;
            }
        }
        for (p, &c) in self.pads.iter().enumerate() {
            self.pad_force[p] = self
                .pw
                .narrow_phase
                .contact_pairs_with(c)
                .map(|pair| pair.total_impulse_magnitude() as f64)
                .sum::<f64>()
                / dt;
        }
        for i in 0..self.model.imus.len() {
            let v = self.imu_velocity(i);
            let a = (v - self.imu_vel_prev[i]) * (1.0 / dt);
            let specific = a + at_rest();
            self.imu_acc[i] = match self.imu_rotation(i) {
                Some(r) => r.inverse_transform_vector(&specific),
                None => specific,
            };
        }
        Ok(())
    }

    /// Moves servo k's set point towards its goal, at most at the rated speed, and returns the
    /// step it took (rad) and the stiffness to use (0 inside the dead band).
    fn slew(&mut self, k: usize, angle: f64) -> (f64, f64) {
        let joint = &self.model.joints[self.motors[k].0];
        let s = &mut self.servos[k];
        let max_step = joint.velocity * self.opts.dt;
        let delta = (s.goal - s.setpoint).clamp(-max_step, max_step);
        s.setpoint += delta;
        let kp = if (s.goal - angle).abs() < joint.servo.deadband { 0.0 } else { joint.servo.kp };
        (delta, kp)
    }

    /// rapier's motors: each is handed its set point when it changed (touching a joint costs
    /// rapier a rebuild of its joint constraints).
    fn drive_motors(&mut self) {
        let dt = self.opts.dt;
        for k in 0..self.motors.len() {
            let angle = self.motor_angle(k);
            let (delta, kp) = self.slew(k, angle);
            let (j, h) = self.motors[k];
            let joint = &self.model.joints[j];
            let s = &mut self.servos[k];
            let applied = (f(s.setpoint), f(delta / dt), f(kp));
            if applied != s.applied {
                s.applied = applied;
                if let Some(ij) = self.pw.impulse_joints.get_mut(h, false) {
                    ij.data.set_motor(
                        JointAxis::AngX,
                        applied.0,
                        applied.1,
                        applied.2,
                        f(joint.servo.kd + joint.damping),
                    );
                }
            }
        }
    }

    /// PD servos: τ = kp (set point − angle) + kd (set-point rate − rate), capped at the effort
    /// limit, from the state at the start of the step and held over it, as equal and opposite
    /// torques about the joint axis on the child and the parent link. Explicit, so stable only
    /// while kd·dt and kp·dt² are small against the inertia the joint moves (HOAP-1's armature
    /// keeps kd·dt/I ≤ 0.6); its stiffness is kp exactly, whatever the solver iterations.
    fn drive_pd(&mut self) {
        let dt = self.opts.dt;
        self.link_torque.iter_mut().for_each(|t| *t = Vector3::zeros());
        for k in 0..self.motors.len() {
            let angle = self.motor_angle(k);
            let rate = self.motor_velocity(k);
            let (delta, kp) = self.slew(k, angle);
            let joint = &self.model.joints[self.motors[k].0];
            let kd = joint.servo.kd + joint.damping;
            let tau =
                (kp * (self.servos[k].setpoint - angle) + kd * (delta / dt - rate)).clamp(-joint.effort, joint.effort);
            self.torque[k] = tau;
            let axis = self.link_pose(joint.child).rotation * Vector3::from(joint.axis);
            self.link_torque[joint.child] += axis * tau;
            self.link_torque[joint.parent] -= axis * tau;
        }
        // rapier keeps user torques from step to step: each link's is replaced, not added to.
        for (l, &h) in self.bodies.iter().enumerate() {
            if let Some(b) = self.pw.bodies.get_mut(h) {
                b.reset_torques(false);
                b.add_torque(vec(&self.link_torque[l]), false);
            }
        }
    }

    fn check(&self) -> Result<(), BlowUp> {
        for (l, &h) in self.bodies.iter().enumerate() {
            let Some(b) = self.pw.bodies.get(h) else { continue };
            let p = v3(b.translation());
            let bad = |what: &str| BlowUp { t: self.t, link: self.model.links[l].name.clone(), what: what.to_string() };
            if p.iter().any(|x| !x.is_finite()) || q4(b.rotation()).coords.iter().any(|x| !x.is_finite()) {
                return Err(bad("has a non-finite pose"));
            }
            let v = v3(b.linvel()).norm();
            let w = v3(b.angvel()).norm();
            // NaN speeds fail both tests below, as they should.
            if v.is_nan() || v > MAX_LINEAR_SPEED {
                return Err(bad(&format!("moves at {v:.3e} m/s (over {MAX_LINEAR_SPEED} m/s)")));
            }
            if w.is_nan() || w > MAX_ANGULAR_SPEED {
                return Err(bad(&format!("spins at {w:.3e} rad/s (over {MAX_ANGULAR_SPEED} rad/s)")));
            }
        }
        Ok(())
    }

    /// World pose of a link frame.
    pub fn link_pose(&self, link: usize) -> Isometry3<f64> {
        match self.bodies.get(link).and_then(|&h| self.pw.bodies.get(h)) {
            Some(b) => Isometry3::from_parts(Translation3::from(v3(b.translation())), q4(b.rotation())),
            None => Isometry3::identity(),
        }
    }

    /// World linear and angular velocity of a link (at its frame origin).
    pub fn link_velocity(&self, link: usize) -> (Vector3<f64>, Vector3<f64>) {
        match self.bodies.get(link).and_then(|&h| self.pw.bodies.get(h)) {
            Some(b) => (v3(b.velocity_at_point(b.translation())), v3(b.angvel())),
            None => (Vector3::zeros(), Vector3::zeros()),
        }
    }

    /// Joint angle of motor k (rad), measured as rapier's revolute joint measures it.
    pub fn motor_angle(&self, k: usize) -> f64 {
        let (j, _) = self.motors[k];
        let joint = &self.model.joints[j];
        let (f1, f2) = self.frames[k];
        let r1 = self.link_pose(joint.parent).rotation * f1;
        let r2 = self.link_pose(joint.child).rotation * f2;
        let rel = r1.inverse() * r2;
        // The sign of the 4-D dot product tells which of the double cover's two halves rel is in.
        let dotq = r1.coords.dot(&r2.coords);
        let a = rel.i.clamp(-1.0, 1.0).asin() * 2.0;
        if dotq < 0.0 { -a } else { a }
    }

    /// Joint angular velocity of motor k (rad/s).
    pub fn motor_velocity(&self, k: usize) -> f64 {
        let (j, _) = self.motors[k];
        let joint = &self.model.joints[j];
        let (_, w1) = self.link_velocity(joint.parent);
        let (_, w2) = self.link_velocity(joint.child);
        let axis = self.link_pose(joint.child).rotation * Vector3::from(joint.axis);
        (w2 - w1).dot(&axis)
    }

    /// Torque motor k applied in the last step (N·m).
    pub fn motor_torque(&self, k: usize) -> f64 {
        self.torque[k]
    }

    /// Normal force on every pad after the last step (N).
    pub fn pad_forces(&self) -> &[f64] {
        &self.pad_force
    }

    /// The foot of pad p, as an index into [`RobotModel::feet`].
    pub fn pad_foot(&self, p: usize) -> usize {
        self.pad_foot.get(p).copied().unwrap_or(0)
    }

    /// Number of feet (distinct pad groups).
    pub fn n_feet(&self) -> usize {
        self.n_feet
    }

    /// World position of the centre of pad p's contact face.
    pub fn pad_position(&self, p: usize) -> Point3<f64> {
        let pad = &self.model.pads[p];
        self.link_pose(pad.link) * Point3::from(pad.xyz)
    }

    /// Appends the world x, y of foot `foot`'s sole outline to `out`: the corners of its pads'
    /// contact faces, of which the convex hull is the sole.
    pub fn sole_outline_into(&self, foot: usize, out: &mut Vec<[f64; 2]>) {
        for (link, corners) in self.soles.get(foot).map(Vec::as_slice).unwrap_or(&[]) {
            let pose = self.link_pose(*link);
            out.extend(corners.iter().map(|c| {
                let q = pose * c;
                [q.x, q.y]
            }));
        }
    }

    fn imu_pose(&self, i: usize) -> Option<Isometry3<f64>> {
        let imu = self.model.imus.get(i)?;
        Some(self.link_pose(imu.link) * imu.origin.isometry())
    }

    /// World orientation of IMU i.
    pub fn imu_rotation(&self, i: usize) -> Option<UnitQuaternion<f64>> {
        self.imu_pose(i).map(|p| p.rotation)
    }

    fn imu_velocity(&self, i: usize) -> Vector3<f64> {
        let Some(p) = self.imu_pose(i) else { return Vector3::zeros() };
        let link = self.model.imus[i].link;
        match self.bodies.get(link).and_then(|&h| self.pw.bodies.get(h)) {
            Some(b) => v3(b.velocity_at_point(vec(&p.translation.vector))),
            None => Vector3::zeros(),
        }
    }

    /// Angular rate of IMU i in its own frame (rad/s).
    pub fn imu_gyro(&self, i: usize) -> Vector3<f64> {
        let link = self.model.imus[i].link;
        let (_, w) = self.link_velocity(link);
        match self.imu_rotation(i) {
            Some(r) => r.inverse_transform_vector(&w),
            None => w,
        }
    }

    /// Specific force of IMU i in its own frame (m/s²): the mean since [`World::mark_sensors`]
    /// (or over the last step, right after a mark).
    pub fn imu_acc(&self, i: usize) -> Vector3<f64> {
        let span = self.t - self.t_mark;
        if span <= 0.0 {
            return self.imu_acc[i];
        }
        let a = (self.imu_velocity(i) - self.imu_vel_mark[i]) * (1.0 / span);
        let specific = a + at_rest();
        match self.imu_rotation(i) {
            Some(r) => r.inverse_transform_vector(&specific),
            None => specific,
        }
    }

    /// Starts a new averaging window for the accelerometers (call after reading the sensors).
    pub fn mark_sensors(&mut self) {
        for i in 0..self.model.imus.len() {
            self.imu_vel_mark[i] = self.imu_velocity(i);
        }
        self.t_mark = self.t;
    }

    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.model.mass()
    }

    /// Gives a link a velocity kick (for tests of the sensors).
    pub fn set_link_angvel(&mut self, link: usize, w: Vector3<f64>) {
        if let Some(b) = self.bodies.get(link).and_then(|&h| self.pw.bodies.get_mut(h)) {
            b.set_angvel(vec(&w), true);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::model::{Joint, Link, Pad, Pose, Provenance, Servo};

    fn link(name: &str, mass: f64, size: [f64; 3], at: [f64; 3]) -> Link {
        let [a, b, c] = size;
        let shape = Shape { origin: Pose { xyz: at, rpy: [0.0; 3] }, geometry: Geometry::Box { size } };
        Link {
            name: name.into(),
            mass,
            com: at,
            inertia: [
                mass * (b * b + c * c) / 12.0,
                mass * (a * a + c * c) / 12.0,
                mass * (a * a + b * b) / 12.0,
                0.0,
                0.0,
                0.0,
            ],
            collisions: vec![shape],
            visuals: vec![shape],
        }
    }

    /// A 2 kg block on four pads, with an arm on a +y hinge at its top.
    pub(super) fn block() -> RobotModel {
        let base = link("base", 2.0, [0.2, 0.1, 0.05], [0.0, 0.0, 0.025]);
        let arm = link("arm", 0.1, [0.02, 0.02, 0.1], [0.0, 0.0, 0.05]);
        let pads = [("fl", 0.09, 0.04), ("fr", 0.09, -0.04), ("rl", -0.09, 0.04), ("rr", -0.09, -0.04)]
            .iter()
            .map(|&(n, x, y)| Pad {
                name: n.into(),
                foot: "f".into(),
                link: 0,
                xyz: [x, y, -0.002],
                size: [0.01, 0.01, 0.004],
            })
            .collect();
        let joint = Joint {
            name: "hinge".into(),
            kind: JointKind::Revolute,
            parent: 0,
            child: 1,
            origin: Pose { xyz: [0.0, 0.0, 0.05], rpy: [0.0; 3] },
            axis: [0.0, 1.0, 0.0],
            lower: -1.5,
            upper: 1.5,
            effort: 5.0,
            velocity: 5.0,
            damping: 0.0,
            servo: Servo { kp: 20.0, kd: 0.2, quantum: 0.0, deadband: 0.0, armature: 0.0 },
        };
        RobotModel {
            name: "block".into(),
            links: vec![base, arm],
            joints: vec![joint],
            root: 0,
            imus: vec![],
            pads,
            initial: vec![0.0],
            provenance: Provenance::default(),
            solver_iterations: None,
            servo: None,
        }
    }

    #[test]
    fn x_turns_onto_every_axis() {
        let h = 1.0 / 2f64.sqrt();
        for axis in [Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::x(), Vector3::new(0.6, -0.8, 0.0)] {
            let q = x_onto(&axis);
            assert!((q * Vector3::x() - axis).norm() < 1e-15, "{axis:?}: {q:?}");
        }
        // A quarter turn about z: (1, 0, 0, 1) / √2, to the last bit.
        let q = x_onto(&Vector3::y());
        assert_eq!((q.w, q.i, q.j, q.k), (h, 0.0, 0.0, h));
    }

    #[test]
    fn a_resting_block_weighs_m_g_on_its_pads_and_its_cop_is_its_centre() {
        let mut w = World::new(block(), PhysicsOptions::default());
        for _ in 0..1000 {
            w.step().expect("no blow-up");
        }
        let total: f64 = w.pad_forces().iter().sum();
        let mg = 2.1 * 9.81;
        assert!((total - mg).abs() < 0.02 * mg, "{total} vs {mg}");
        let c = crate::robot::sensors::contact(&w);
        let cop = c.cop.expect("loaded");
        assert!(cop[0].abs() < 2e-3 && cop[1].abs() < 2e-3, "{cop:?}");
        // The block's outline: the outer corner of each of its four corner pads.
        assert_eq!((c.touching.as_slice(), c.support.len()), ([true].as_slice(), 4));
        let hull = crate::robot::metrics::convex_hull(&c.support);
        let area2: f64 = (0..4).map(|i| hull[i][0] * hull[(i + 1) % 4][1] - hull[i][1] * hull[(i + 1) % 4][0]).sum();
        assert!((area2 / 2.0 - 0.19 * 0.09).abs() < 1e-6, "the sole is 0.19 x 0.09 m: {hull:?}");
    }

    #[test]
    fn the_servo_reaches_its_goal_with_the_right_sign() {
        let mut w = World::new(block(), PhysicsOptions::default());
        w.set_goals(&[0.5]);
        for _ in 0..1000 {
            w.step().expect("no blow-up");
        }
        let a = w.motor_angle(0);
        assert!((a - 0.5).abs() < 0.02, "angle {a}");
        // +0.5 about +y swings the arm's top towards +x.
        let tip = w.link_pose(1) * Point3::new(0.0, 0.0, 0.1);
        let base = w.link_pose(0) * Point3::new(0.0, 0.0, 0.05);
        assert!(tip.x - base.x > 0.04, "{tip:?} {base:?}");
        // Goals beyond the limit are clamped to it.
        w.set_goals(&[9.0]);
        assert_eq!(w.goals(), vec![1.5]);
    }

    /// The test arm held at a goal of 1 rad for 2 s: its angle, the servo's reported torque,
    /// and the gravity torque m g r sin(angle) about the hinge that it balances at rest.
    fn held_arm(opts: PhysicsOptions) -> (f64, f64, f64) {
        let mut w = World::new(block(), opts);
        w.set_goals(&[1.0]);
        for _ in 0..2000 {
            w.step().expect("no blow-up");
        }
        let a = w.motor_angle(0);
        (a, w.motor_torque(0), 0.1 * 9.81 * 0.05 * a.sin())
    }

    #[test]
    fn the_reported_torque_holds_the_arm_against_gravity() {
        for (iterations, softer) in [(2, 1.47), (4, 1.17), (8, 1.06)] {
            let (a, tau, gravity) =
                held_arm(PhysicsOptions { solver_iterations: iterations, ..PhysicsOptions::default() });
            assert!((tau.abs() - gravity).abs() < 0.03 * gravity, "{iterations} iterations: {tau} vs {gravity}");
            // The servo's own law: the angle sits past the goal by about torque / kp. rapier's
            // soft constraint makes the joint a little softer than kp, less so with more
            // iterations: 47 % at 2, 17 % at 4, 6 % at 8 (docs/robots.md §9).
            let ratio = (a - 1.0) / (gravity / 20.0);
            assert!((ratio - softer).abs() < 0.01, "{iterations} iterations: deflection {ratio} × torque/kp");
        }
    }

    #[test]
    fn a_pd_servo_is_as_stiff_as_kp_at_any_iterations() {
        // The held arm of the test above, with the torque computed by rnnc instead of rapier's
        // motor: the deflection is torque / kp to 0.1 %, one iteration or eight.
        for iterations in [1, 2, 4, 8] {
            let opts =
                PhysicsOptions { solver_iterations: iterations, servo: ServoModel::Pd, ..PhysicsOptions::default() };
            let (a, tau, gravity) = held_arm(opts);
            assert!((tau.abs() - gravity).abs() < 0.003 * gravity, "{iterations} iterations: {tau} vs {gravity}");
            let ratio = (a - 1.0) / (gravity / 20.0);
            assert!((ratio - 1.0).abs() < 0.001, "{iterations} iterations: deflection {ratio} × torque/kp");
        }
        // The goal's sign and the speed limit hold as for the motor: 0.5 rad in 0.1 s at 5 rad/s.
        let opts = PhysicsOptions { servo: ServoModel::Pd, ..PhysicsOptions::default() };
        let mut w = World::new(block(), opts);
        w.set_goals(&[0.5]);
        for _ in 0..50 {
            w.step().expect("no blow-up");
        }
        assert!(w.motor_angle(0) < 0.26, "halfway at most after 50 ms: {}", w.motor_angle(0));
        for _ in 0..950 {
            w.step().expect("no blow-up");
        }
        assert!((w.motor_angle(0) - 0.5).abs() < 0.02, "angle {}", w.motor_angle(0));
    }
}
