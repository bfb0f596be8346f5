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

/// The state of the run at one control tick.
#[derive(Clone, Debug, PartialEq)]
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
    /// Torso roll, pitch, yaw (rad).
    pub torso_rpy: [f64; 3],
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
    /// Frames in time order.
    pub frames: Vec<Frame>,
}
