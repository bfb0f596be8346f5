//! Simulated robots: models read from URDF, rapier3d physics, servos, sensors, terrain, the closed
//! loop with a circuit, gait metrics and the pictures of a run.
//!
//! Data flows one way: [`urdf`] reads a [`model::RobotModel`]; [`world`] builds its physics on a
//! [`terrain`]; [`ports`] names its motors and sensors and [`bind`] matches them with a circuit's
//! outputs and inputs; [`run`] steps circuit and physics in lockstep, reading [`sensors`] and
//! accumulating [`metrics`] into a [`record::Recording`], which [`replay`] and [`plot`] draw.
//! [`rollout`] packages all of that for the CLI, the benchmarks and the NP search.

pub mod bind;
pub mod limbs;
pub mod math;
pub mod mcap_file;
pub mod metrics;
pub mod model;
pub mod percentile;
pub mod plot;
pub mod ports;
pub mod probe;
pub mod record;
pub mod replay;
pub mod rollout;
pub mod run;
pub mod sensors;
pub mod settings;
pub mod terrain;
pub mod urdf;
pub mod world;
