//! Reading robots from URDF files.
//!
//! [`parse`] turns a URDF text into a [`RobotModel`]. It reads the standard elements a rigid-body
//! simulation needs: `<link>` with `<inertial>`, `<collision>` and `<visual>` (box, sphere and
//! cylinder geometry), and `<joint>` of type revolute, continuous (a revolute joint without
//! limits) or fixed. Everything else URDF allows (`<material>`, `<transmission>`, `<gazebo>`,
//! `<mimic>`, ...) is ignored, because a simulation of servo-driven rigid bodies has no use for it.
//!
//! The rnnc extension lives in the namespace [`NAMESPACE`] (`xmlns:rnnc="https://rnnc.dev/urdf"`
//! on `<robot>`), as children of `<robot>`:
//!
//! - `<rnnc:pad name="l_pad_fl" foot="l" link="l_foot" xyz="x y z" size="sx sy sz"/>`: a force
//!   pad, a small box whose lowest face is centred at `xyz` in the link frame;
//! - `<rnnc:imu name="chest" link="torso"><origin xyz=".." rpy=".."/></rnnc:imu>`: a gyro and an
//!   accelerometer fixed to a link;
//! - `<rnnc:servo joint="*" kp=".." kd=".." quantum=".." deadband=".." armature=".."/>`: the
//!   position servo of every revolute joint (`joint="*"`) or of one (`joint="NAME"`, whose
//!   attributes override the `*` ones); every attribute is optional; `armature` (kg·m²) is the
//!   geared rotor's inertia as the joint feels it;
//! - `<rnnc:initial joint="NAME" angle=".."/>`: the joint angle of the initial posture;
//! - `<rnnc:physics solver_iterations=".." servo="motor|pd"/>`: the solver iterations the robot
//!   needs and its servo model (docs/robots.md §4), either or both;
//! - `<rnnc:provenance>...</rnnc:provenance>`: where the figures came from.
//!
//! **Fixed joints are merged.** A link welded to its parent by a fixed joint becomes part of the
//! parent's body: masses add, the centre of mass is the mass-weighted mean and the inertias combine
//! by the parallel-axis theorem; shapes, pads and IMUs are re-expressed in the parent's frame and
//! joints hanging from the welded link start from the parent instead. So the model has only
//! revolute joints, and every link of it is a body with mass (massless bodies make physics engines
//! misbehave, which is why a body without mass is an error, not a default). A body keeps the name
//! of its topmost link; massless links are fine as long as they are welded to a body with mass.
//!
//! **Default servo.** A revolute joint that no `<rnnc:servo>` covers gets kp = effort / 0.2 rad
//! (the servo reaches its torque limit at an error of 0.2 rad, stiff enough to hold a pose, soft
//! enough not to saturate on every small error) and kd = kp / 50 (a damping time constant of 20 ms,
//! short against a gait's 50–100 ms samples); see [`DEFAULT_SATURATION`] and [`DEFAULT_KD_RATIO`].
//! An attribute missing from every `<rnnc:servo>` that covers a joint takes the same default (kd
//! then being kp / 50 of the kp in force); quantum, deadband and armature default to 0.
//!
//! **Errors.** Every problem is a [`Diag`] with a code under `rnnc::urdf::` (see [`code`]), a label
//! on the offending element (its start tag) or attribute, a one-line message and a help saying how
//! to fix it. All errors of a file are collected, up to [`MAX_DIAGS`]. No input makes the reader
//! panic or recurse: the XML tree is walked to a fixed depth and the link tree by iteration.
//!
//! **Phases.** [`xml`] reads attributes and spans with roxmltree; [`elements`] and the reading
//! half of [`ext`] turn the elements into their [`raw`] form; [`tree`] resolves the joints' link
//! names and checks that the links form one tree; [`weld`] merges fixed joints (with the
//! [`inertia`] arithmetic); the other half of [`ext`] places pads, IMUs, servos and the initial
//! posture on the welded bodies. Every phase reports through [`report`].

mod elements;
mod ext;
mod inertia;
mod raw;
mod report;
mod tree;
mod weld;
mod xml;

#[cfg(test)]
mod tests;

use super::model::{Provenance, RobotModel};
use crate::diag::Diag;
use crate::source::{FileId, SourceMap};
use raw::RawRobot;
use report::Report;
use roxmltree::{Document, ParsingOptions};
use xml::{NODES_LIMIT, Reader};

pub use report::MAX_DIAGS;

/// The XML namespace of the rnnc extension elements.
pub const NAMESPACE: &str = "https://rnnc.dev/urdf";

/// The names of the robots shipped with rnnc, for [`builtin`].
pub const BUILTIN: [&str; 3] = ["hoap1", "bioloid", "biped12"];

/// A shipped robot by name: its display file name (`robots/NAME.urdf`) and its URDF text.
///
/// The texts are compiled in, so that `rnnc` works from any directory.
pub fn builtin(name: &str) -> Option<(&'static str, &'static str)> {
    match name {
        "hoap1" => Some(("robots/hoap1.urdf", include_str!("../../../robots/hoap1.urdf"))),
        "bioloid" => Some(("robots/bioloid.urdf", include_str!("../../../robots/bioloid.urdf"))),
        "biped12" => Some(("robots/biped12.urdf", include_str!("../../../robots/biped12.urdf"))),
        _ => None,
    }
}

/// The error (rad) at which a default servo reaches its torque limit: kp = effort / this.
pub const DEFAULT_SATURATION: f64 = 0.2;

/// kd = kp / this for a default servo (a 20 ms damping time constant).
pub const DEFAULT_KD_RATIO: f64 = 50.0;

/// The diagnostic codes of the URDF reader.
pub mod code {
    /// The text is not well-formed XML.
    pub const XML: &str = "rnnc::urdf::xml";
    /// An element or attribute is missing, misplaced or unknown.
    pub const STRUCTURE: &str = "rnnc::urdf::structure";
    /// A number cannot be read, is not finite, or a vector has the wrong length.
    pub const NUMBER: &str = "rnnc::urdf::number";
    /// A number is out of its range (negative mass, zero axis, lower limit above upper, ...).
    pub const VALUE: &str = "rnnc::urdf::value";
    /// A URDF feature rnnc does not simulate (meshes, prismatic joints, xacro, ...).
    pub const UNSUPPORTED: &str = "rnnc::urdf::unsupported";
    /// Two links, joints, pads, IMUs, servos or initial angles share a name.
    pub const DUPLICATE: &str = "rnnc::urdf::duplicate";
    /// A reference to a link or joint that does not exist.
    pub const UNKNOWN_NAME: &str = "rnnc::urdf::unknown_name";
    /// The links do not form one tree (several roots, two parents, a cycle).
    pub const TREE: &str = "rnnc::urdf::tree";
    /// A body without mass, or an inertia no rigid body can have.
    pub const MASS: &str = "rnnc::urdf::mass";
    /// More diagnostics than [`super::MAX_DIAGS`]: the rest were dropped.
    pub const TOO_MANY: &str = "rnnc::urdf::too_many";
}

/// Reads the URDF text of `file` into a robot model, or returns every problem found.
///
/// The model's links are the bodies left after welding, in file order; its joints are the revolute
/// and continuous joints in file order (never [`JointKind::Fixed`](super::model::JointKind::Fixed));
/// `initial` holds the `<rnnc:initial>` angles by joint (0 for the others). `file` must come from
/// `map` (like every [`FileId`]).
pub fn parse(map: &SourceMap, file: FileId) -> Result<RobotModel, Vec<Diag>> {
    let text: &str = map.get(file).text.as_str();
    let mut r = Reader::new(file, text);
    let opts = ParsingOptions { allow_dtd: false, nodes_limit: NODES_LIMIT, ..ParsingOptions::default() };
    let doc = match Document::parse_with_options(text, opts) {
        Ok(doc) => doc,
        Err(e) => return Err(vec![r.xml_error(&e)]),
    };
    let raw = r.robot(doc.root_element());
    let mut report = r.report;
    let model = raw.and_then(|raw| assemble(&mut report, raw));
    match model {
        Some(m) if report.is_empty() => Ok(m),
        _ => Err(report.finish()),
    }
}

/// Resolves names, checks the tree, merges fixed joints and builds the model.
fn assemble(report: &mut Report, raw: RawRobot) -> Option<RobotModel> {
    let RawRobot { name, links, joints, ext } = raw;
    let names = tree::resolve(report, &links, &joints);
    // The tree can only be judged when every joint's ends are known and every link name means
    // one link (a second `arm` would otherwise show up as a second root).
    let tree_ok = !names.duplicate_links
        && names.ends.iter().all(Option::is_some)
        && tree::check(report, &links, &joints, &names.ends);
    let mut merged = if tree_ok { weld::merge(report, &links, &joints, &names.ends) } else { None };
    let provenance = Provenance { text: ext.provenance.join("\n\n") };
    let ext_ok = ext::resolve(report, &ext, &links, &names.link_index, &joints, &names.joint_index, merged.as_mut());
    let m = merged?;
    if !(m.ok && ext_ok) {
        return None;
    }
    Some(RobotModel {
        name,
        links: m.links,
        joints: m.joints,
        root: m.root,
        imus: m.imus,
        pads: m.pads,
        initial: m.initial,
        provenance,
        solver_iterations: ext.solver_iterations,
        servo: ext.servo,
    })
}
