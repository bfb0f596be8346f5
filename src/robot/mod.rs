//! Simulated robots: models read from URDF, rapier3d physics, servos, sensors, terrain, the closed
//! loop with a circuit, gait metrics and the pictures of a run.

pub mod model;
pub mod plot;
pub mod record;
pub mod replay;
