//! What a robot run leaves behind: the trajectory at the control rate, enough to replay, plot and
//! write as CSV without the physics.

use super::model::Shape;
use nalgebra::{UnitQuaternion, Vector3};

/// A static box of the terrain, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerrainBox {
    /// Centre (m).
    pub center: Vector3<f64>,
    /// Half side lengths (m).
    pub half: Vector3<f64>,
    /// Orientation.
    pub rotation: UnitQuaternion<f64>,
}

/// The drawable shapes of one link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkGeom {
    /// Link name.
    pub name: String,
    /// Shapes in the link frame.
    pub shapes: Vec<Shape>,
}

/// One foot: the pads that share a `foot` name, and the outline of its sole.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FootGeom {
    /// The pads' foot name (`l`, `r` on the shipped robots).
    pub name: String,
    /// The link the pads are on (the first pad's link, for a foot spread over several).
    pub link: usize,
    /// The sole's outline in that link's frame (x, y): the convex hull of the pads' contact faces,
    /// anticlockwise.
    pub sole: Vec<[f64; 2]>,
}

/// A limb's joints, for a plot panel of their own.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Limb {
    /// What to call it: "left leg", "right arm", ...
    pub name: String,
    /// Indices into [`Recording::joints`].
    pub joints: Vec<usize>,
}

/// The state of the run at one control tick.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Time (s).
    pub t: f64,
    /// World pose of every link frame: `[x, y, z, qw, qx, qy, qz]`, the layout of the CSV and the
    /// replay page.
    pub links: Vec<[f64; 7]>,
    /// Joint angles (rad), in [`Recording::joints`] order.
    pub angles: Vec<f64>,
    /// Joint targets the circuit asked for (rad), same order.
    pub targets: Vec<f64>,
    /// Sensor readings as the circuit saw them, in [`Recording::sensors`] order.
    pub sensors: Vec<f64>,
    /// Overall centre of pressure on the ground (world x, y), `None` when no pad is loaded.
    pub cop: Option<[f64; 2]>,
    /// Height (world z) of the contact surface under the CoP: the force-weighted mean height of
    /// the loaded pads' contact faces. `None` with the CoP.
    pub cop_z: Option<f64>,
    /// Torso roll, pitch, yaw (rad).
    pub torso_rpy: [f64; 3],
    /// Total normal force on each foot (N), in [`Recording::feet`] order.
    pub foot_force: Vec<f64>,
    /// Whether each foot touches the ground (one of its pads carries more than
    /// [`crate::robot::sensors::CONTACT_FORCE`]), same order.
    pub touching: Vec<bool>,
    /// The probed neurons' values at this tick, in [`Recording::probes`] order: what the circuit
    /// computed from this tick's readings (dead neurons) or had integrated until now.
    pub probes: Vec<f64>,
}

/// A whole run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Robot name.
    pub robot: String,
    /// Every link's shapes, in model link order (as [`Frame::links`]).
    pub links: Vec<LinkGeom>,
    /// The ground and any stairs or slope.
    pub terrain: Vec<TerrainBox>,
    /// Motor (revolute joint) names.
    pub joints: Vec<String>,
    /// Sensor port names.
    pub sensors: Vec<String>,
    /// The root link's index (into [`Recording::links`] and [`Frame::links`]): the base.
    pub root: usize,
    /// The torso link's index: the first IMU's link, else the root.
    pub torso: usize,
    /// The robot's mass (kg).
    pub mass: f64,
    /// The feet, in [`crate::robot::model::RobotModel::feet`] order.
    pub feet: Vec<FootGeom>,
    /// The joints by limb: every joint in exactly one.
    pub limbs: Vec<Limb>,
    /// The probed neurons' names (dotted instance members as `reflex.cop`).
    pub probes: Vec<String>,
    /// Frames in time order.
    pub frames: Vec<Frame>,
}
