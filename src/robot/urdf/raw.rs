//! What the XML says, before names are resolved: the elements as written, with the spans that
//! later phases point their diagnostics at.

use super::inertia::MassProps;
use crate::robot::model::{Pose, Shape};
use crate::source::Span;

/// A `<robot>` as written.
pub(super) struct RawRobot<'a> {
    pub(super) name: String,
    pub(super) links: Vec<RawLink<'a>>,
    pub(super) joints: Vec<RawJoint<'a>>,
    pub(super) ext: Ext<'a>,
}

/// A `<link>` as written (its mass properties already in link axes).
pub(super) struct RawLink<'a> {
    pub(super) name: &'a str,
    /// The start tag.
    pub(super) tag: Span,
    /// The `name` attribute.
    pub(super) name_span: Span,
    pub(super) props: MassProps,
    /// A figure of its `<inertial>` was unreadable or invalid (and reported): its body's mass is
    /// then not judged again.
    pub(super) inertial_error: bool,
    pub(super) collisions: Vec<Shape>,
    pub(super) visuals: Vec<Shape>,
}

/// How a joint moves, as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RawKind {
    Revolute,
    Continuous,
    Fixed,
}

/// A `<joint>` as written.
pub(super) struct RawJoint<'a> {
    /// Empty when the name is missing (reported).
    pub(super) name: &'a str,
    pub(super) tag: Span,
    pub(super) name_span: Span,
    /// `None` for an unsupported or unknown type (reported); the joint still connects its links.
    pub(super) kind: Option<RawKind>,
    pub(super) parent: Option<(&'a str, Span)>,
    pub(super) child: Option<(&'a str, Span)>,
    pub(super) origin: Pose,
    /// Unit length.
    pub(super) axis: [f64; 3],
    pub(super) lower: f64,
    pub(super) upper: f64,
    pub(super) effort: f64,
    pub(super) velocity: f64,
    pub(super) damping: f64,
}

/// A `<rnnc:pad>`.
pub(super) struct RawPad<'a> {
    pub(super) name: &'a str,
    pub(super) name_span: Span,
    pub(super) foot: &'a str,
    pub(super) link: (&'a str, Span),
    pub(super) xyz: [f64; 3],
    pub(super) size: [f64; 3],
    pub(super) tag: Span,
}

/// A `<rnnc:imu>`.
pub(super) struct RawImu<'a> {
    pub(super) name: &'a str,
    pub(super) name_span: Span,
    pub(super) link: (&'a str, Span),
    pub(super) origin: Pose,
}

/// A `<rnnc:servo>`; `None` fields fall back to the `*` servo, then to the default.
pub(super) struct RawServo<'a> {
    pub(super) joint: &'a str,
    pub(super) joint_span: Span,
    pub(super) kp: Option<f64>,
    pub(super) kd: Option<f64>,
    pub(super) quantum: Option<f64>,
    pub(super) deadband: Option<f64>,
    pub(super) armature: Option<f64>,
}

/// A `<rnnc:initial>`.
pub(super) struct RawInitial<'a> {
    pub(super) joint: &'a str,
    pub(super) joint_span: Span,
    pub(super) angle: f64,
    pub(super) angle_span: Span,
}

/// The rnnc extension elements of a file.
#[derive(Default)]
pub(super) struct Ext<'a> {
    pub(super) pads: Vec<RawPad<'a>>,
    pub(super) imus: Vec<RawImu<'a>>,
    pub(super) servos: Vec<RawServo<'a>>,
    pub(super) initial: Vec<RawInitial<'a>>,
    pub(super) provenance: Vec<String>,
    /// `<rnnc:physics solver_iterations>`, if given.
    pub(super) solver_iterations: Option<usize>,
    /// `<rnnc:physics servo>`, if given.
    pub(super) servo: Option<crate::robot::model::ServoModel>,
}
