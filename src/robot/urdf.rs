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

use super::model::{Geometry, Imu, Joint, JointKind, Link, Pad, Pose, Provenance, RobotModel, Servo, Shape};
use crate::diag::Diag;
use crate::source::{FileId, SourceMap, Span};
use roxmltree::{Document, Node, ParsingOptions};
use std::collections::HashMap;
use std::collections::VecDeque;
use std::ops::Range;

/// The XML namespace of the rnnc extension elements.
pub const NAMESPACE: &str = "https://rnnc.dev/urdf";

/// The names of the robots shipped with rnnc, for [`builtin`].
pub const BUILTIN: [&str; 3] = ["hoap1", "bioloid", "biped12"];

/// A shipped robot by name: its display file name (`robots/NAME.urdf`) and its URDF text.
///
/// The texts are compiled in, so that `rnnc` works from any directory.
pub fn builtin(name: &str) -> Option<(&'static str, &'static str)> {
    match name {
        "hoap1" => Some(("robots/hoap1.urdf", include_str!("../../robots/hoap1.urdf"))),
        "bioloid" => Some(("robots/bioloid.urdf", include_str!("../../robots/bioloid.urdf"))),
        "biped12" => Some(("robots/biped12.urdf", include_str!("../../robots/biped12.urdf"))),
        _ => None,
    }
}

/// The error (rad) at which a default servo reaches its torque limit: kp = effort / this.
pub const DEFAULT_SATURATION: f64 = 0.2;

/// kd = kp / this for a default servo (a 20 ms damping time constant).
pub const DEFAULT_KD_RATIO: f64 = 50.0;

/// At most this many diagnostics are reported for one file; a last one says how many more there were.
pub const MAX_DIAGS: usize = 100;

/// At most this many XML nodes are read: a large robot has a few thousand, and the limit bounds the
/// memory a hostile file can take.
const NODES_LIMIT: u32 = 500_000;

/// xacro's namespaces: a xacro file is a URDF generator, not a URDF.
const XACRO_NAMESPACES: [&str; 2] = ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro"];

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
/// and continuous joints in file order (never [`JointKind::Fixed`]); `initial` holds the
/// `<rnnc:initial>` angles by joint (0 for the others). `file` must come from `map` (like every
/// [`FileId`]).
pub fn parse(map: &SourceMap, file: FileId) -> Result<RobotModel, Vec<Diag>> {
    let text: &str = map.get(file).text.as_str();
    let mut r = Reader { file, text, diags: Vec::new(), dropped: 0 };
    let opts = ParsingOptions { allow_dtd: false, nodes_limit: NODES_LIMIT, ..ParsingOptions::default() };
    let doc = match Document::parse_with_options(text, opts) {
        Ok(doc) => doc,
        Err(e) => return Err(vec![r.xml_error(&e)]),
    };
    let model = r.robot(doc.root_element());
    match model {
        Some(m) if r.diags.is_empty() => Ok(m),
        _ => Err(r.finish()),
    }
}

// ---------------------------------------------------------------------------------------------
// Rigid-body arithmetic.

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
fn rotation(rpy: V3) -> M3 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// The roll-pitch-yaw angles of a rotation (the inverse of [`rotation`]).
fn rpy_of(m: &M3) -> V3 {
    let sp = (-m[2][0]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    if sp.abs() < 1.0 - 1e-12 {
        [m[2][1].atan2(m[2][2]), pitch, m[1][0].atan2(m[0][0])]
    } else {
        // Gimbal lock: roll and yaw turn about one axis; give it all to yaw.
        [0.0, pitch, (-m[0][1]).atan2(m[1][1])]
    }
}

fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn mat_vec(a: &M3, v: V3) -> V3 {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn transpose(a: &M3) -> M3 {
    [0, 1, 2].map(|i| [a[0][i], a[1][i], a[2][i]])
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// A rigid transform: a point `v` of the inner frame is `rot * v + pos` in the outer one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Frame {
    rot: M3,
    pos: V3,
}

impl Frame {
    const IDENTITY: Frame = Frame { rot: IDENTITY, pos: [0.0; 3] };

    fn of(p: &Pose) -> Frame {
        Frame { rot: rotation(p.rpy), pos: p.xyz }
    }

    /// `self` followed by `inner` (inner's frame expressed through self's).
    fn then(&self, inner: &Frame) -> Frame {
        Frame { rot: mat_mul(&self.rot, &inner.rot), pos: self.point(inner.pos) }
    }

    fn point(&self, v: V3) -> V3 {
        add(self.pos, mat_vec(&self.rot, v))
    }

    /// A pose of the inner frame re-expressed in the outer one. Without a rotation the angles are
    /// kept exactly as written (a round trip through a matrix would perturb them in the last bits).
    fn pose(&self, p: &Pose) -> Pose {
        if self.rot == IDENTITY {
            Pose { xyz: add(self.pos, p.xyz), rpy: p.rpy }
        } else {
            let f = self.then(&Frame::of(p));
            Pose { xyz: f.pos, rpy: rpy_of(&f.rot) }
        }
    }
}

/// `[ixx, iyy, izz, ixy, ixz, iyz]` as a symmetric matrix.
fn inertia_matrix(i: &[f64; 6]) -> M3 {
    [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]]
}

fn inertia_vector(m: &M3) -> [f64; 6] {
    [m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2]]
}

/// R I Rᵀ: an inertia given in rotated axes, in the outer axes.
fn rotate_inertia(r: &M3, i: &M3) -> M3 {
    mat_mul(&mat_mul(r, i), &transpose(r))
}

/// Mass, centre of mass and inertia about it, all in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct MassProps {
    mass: f64,
    com: V3,
    inertia: M3,
}

/// Combines parts into one body: masses add, the centre of mass is their weighted mean and the
/// inertias move to it by the parallel-axis theorem, I += m (|d|² E − d dᵀ).
fn combine(parts: &[MassProps]) -> MassProps {
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let com = if mass > 0.0 {
        let w = parts.iter().fold([0.0; 3], |acc, p| add(acc, p.com.map(|c| c * p.mass)));
        w.map(|c| c / mass)
    } else {
        parts.first().map_or([0.0; 3], |p| p.com)
    };
    let mut inertia = [[0.0; 3]; 3];
    for p in parts {
        let d = sub(p.com, com);
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for (i, row) in inertia.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let delta = if i == j { 1.0 } else { 0.0 };
                *x += p.inertia[i][j] + p.mass * (d2 * delta - d[i] * d[j]);
            }
        }
    }
    MassProps { mass, com, inertia }
}

/// Whether a symmetric matrix can be the inertia of a rigid body: positive semi-definite (the
/// principal minors are not negative) and its diagonal obeys the triangle inequality
/// (Ixx + Iyy ≥ Izz and its rotations). `tol` absorbs rounding in the printed figures.
fn physical_inertia(m: &M3) -> bool {
    let (a, b, c) = (m[0][0], m[1][1], m[2][2]);
    let trace = a + b + c;
    let tol = 1e-6 * trace.abs() + 1e-15;
    let minor = |p: f64, q: f64, r: f64| p * q - r * r;
    let det = a * (b * c - m[1][2] * m[1][2]) - m[0][1] * (m[0][1] * c - m[1][2] * m[0][2])
        + m[0][2] * (m[0][1] * m[1][2] - b * m[0][2]);
    a >= -tol
        && b >= -tol
        && c >= -tol
        && a + b >= c - tol
        && b + c >= a - tol
        && a + c >= b - tol
        && minor(a, b, m[0][1]) >= -tol * tol.max(trace)
        && minor(a, c, m[0][2]) >= -tol * tol.max(trace)
        && minor(b, c, m[1][2]) >= -tol * tol.max(trace)
        && det >= -tol * trace * trace
}

// ---------------------------------------------------------------------------------------------
// What the XML says, before names are resolved.

/// A `<link>` as written (its mass properties already in link axes).
struct RawLink<'a> {
    name: &'a str,
    /// The start tag.
    tag: Span,
    /// The `name` attribute.
    name_span: Span,
    props: MassProps,
    /// A figure of its `<inertial>` was unreadable or invalid (and reported): its body's mass is
    /// then not judged again.
    inertial_error: bool,
    collisions: Vec<Shape>,
    visuals: Vec<Shape>,
}

/// How a joint moves, as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RawKind {
    Revolute,
    Continuous,
    Fixed,
}

/// A `<joint>` as written.
struct RawJoint<'a> {
    /// Empty when the name is missing (reported).
    name: &'a str,
    tag: Span,
    name_span: Span,
    /// `None` for an unsupported or unknown type (reported); the joint still connects its links.
    kind: Option<RawKind>,
    parent: Option<(&'a str, Span)>,
    child: Option<(&'a str, Span)>,
    origin: Pose,
    axis: V3,
    lower: f64,
    upper: f64,
    effort: f64,
    velocity: f64,
    damping: f64,
}

/// A `<rnnc:pad>`.
struct RawPad<'a> {
    name: &'a str,
    name_span: Span,
    foot: &'a str,
    link: (&'a str, Span),
    xyz: V3,
    size: V3,
    tag: Span,
}

/// A `<rnnc:imu>`.
struct RawImu<'a> {
    name: &'a str,
    name_span: Span,
    link: (&'a str, Span),
    origin: Pose,
}

/// A `<rnnc:servo>`; `None` fields fall back to the `*` servo, then to the default.
struct RawServo<'a> {
    joint: &'a str,
    joint_span: Span,
    kp: Option<f64>,
    kd: Option<f64>,
    quantum: Option<f64>,
    deadband: Option<f64>,
    armature: Option<f64>,
}

/// A `<rnnc:initial>`.
struct RawInitial<'a> {
    joint: &'a str,
    joint_span: Span,
    angle: f64,
    angle_span: Span,
}

/// The rnnc extension elements of a file.
#[derive(Default)]
struct Ext<'a> {
    pads: Vec<RawPad<'a>>,
    imus: Vec<RawImu<'a>>,
    servos: Vec<RawServo<'a>>,
    initial: Vec<RawInitial<'a>>,
    provenance: Vec<String>,
    /// `<rnnc:physics solver_iterations>`, if given.
    solver_iterations: Option<usize>,
}

/// The attributes each rnnc element takes (others are typos worth reporting).
fn ext_attributes(element: &str) -> &'static [&'static str] {
    match element {
        "pad" => &["name", "foot", "link", "xyz", "size"],
        "imu" => &["name", "link"],
        "servo" => &["joint", "kp", "kd", "quantum", "deadband", "armature"],
        "initial" => &["joint", "angle"],
        "physics" => &["solver_iterations"],
        _ => &[],
    }
}

// ---------------------------------------------------------------------------------------------
// The reader.

struct Reader<'t> {
    file: FileId,
    text: &'t str,
    diags: Vec<Diag>,
    /// Diagnostics not kept because there were already [`MAX_DIAGS`].
    dropped: usize,
}

/// A value shown inside a message, cut so that a huge attribute does not make a huge line.
fn short(s: &str) -> String {
    const MAX: usize = 40;
    if s.len() <= MAX {
        return s.to_string();
    }
    let mut end = MAX;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}…", s.get(..end).unwrap_or(""))
}

/// `a`, `b` and `c` (at most `max`, then "and N more").
fn list(names: &[&str], max: usize) -> String {
    if names.is_empty() {
        return "none".to_string();
    }
    let shown: Vec<String> = names.iter().take(max).map(|n| format!("`{}`", short(n))).collect();
    let more = if names.len() > max { format!(" and {} more", names.len() - max) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}

/// Up to three of `known` that look like `name` mistyped, best first.
fn close_names<'k>(name: &str, known: &[&'k str]) -> Vec<&'k str> {
    let mut scored: Vec<(f64, &str)> =
        known.iter().map(|k| (strsim::jaro_winkler(name, k), *k)).filter(|(s, _)| *s > 0.75).collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.into_iter().take(3).map(|(_, k)| k).collect()
}

/// Whether an element is a URDF element (not an rnnc one) called `name`.
fn is_urdf(n: &Node, name: &str) -> bool {
    n.is_element() && n.tag_name().name() == name && n.tag_name().namespace() != Some(NAMESPACE)
}

/// An element's name as written in messages (`rnnc:pad` for extension elements).
fn shown_tag(n: &Node) -> String {
    if n.tag_name().namespace() == Some(NAMESPACE) {
        format!("rnnc:{}", n.tag_name().name())
    } else {
        n.tag_name().name().to_string()
    }
}

impl<'t> Reader<'t> {
    fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    /// The start tag of an element (`<link name="x">`): the element's own line, not its children.
    fn tag(&self, n: &Node) -> Span {
        let r = n.range();
        let bytes = self.text.as_bytes();
        let end = r.end.min(bytes.len());
        let mut quote: Option<u8> = None;
        for (i, &b) in bytes.iter().enumerate().take(end).skip(r.start) {
            match quote {
                Some(q) if b == q => quote = None,
                Some(_) => {}
                None if b == b'"' || b == b'\'' => quote = Some(b),
                None if b == b'>' => return Span::new(self.file, r.start, i + 1),
                None => {}
            }
        }
        self.span(r)
    }

    /// An attribute (`name="value"`), or the element's start tag when it is missing.
    fn attr_span(&self, n: &Node, name: &str) -> Span {
        match n.attribute_node(name) {
            Some(a) => self.span(a.range()),
            None => self.tag(n),
        }
    }

    fn push(&mut self, d: Diag) {
        if self.diags.len() >= MAX_DIAGS {
            self.dropped += 1;
        } else {
            self.diags.push(d);
        }
    }

    /// Whether further diagnostics would be dropped (so costly ones need not be prepared).
    fn full(&self) -> bool {
        self.diags.len() >= MAX_DIAGS
    }

    fn error(&mut self, code: &'static str, span: Span, message: String, label: &str, help: String) {
        self.push(Diag::error(code, message).label(span, label).help(help));
    }

    fn finish(mut self) -> Vec<Diag> {
        if self.dropped > 0 {
            let d = Diag::error(code::TOO_MANY, format!("{} more errors in this file were not shown", self.dropped))
                .help("fix the errors above and read the file again");
            self.diags.push(d);
        }
        self.diags
    }

    /// A syntax error, marked at the character where the XML parser stopped.
    fn xml_error(&self, e: &roxmltree::Error) -> Diag {
        let pos = e.pos();
        let at = self.offset_of(pos.row, pos.col);
        let end = self.text.get(at..).and_then(|s| s.chars().next()).map_or(at, |c| at + c.len_utf8());
        let message = e.to_string().replace(&format!(" at {pos}"), "");
        let help = match e {
            roxmltree::Error::UnknownNamespace(prefix, _) if *prefix == "rnnc" => {
                format!(
                    "declare the rnnc namespace on the root element: <robot name=\"...\" xmlns:rnnc=\"{NAMESPACE}\">"
                )
            }
            roxmltree::Error::UnknownNamespace(prefix, _) => {
                format!("declare the `{prefix}` prefix with xmlns:{prefix}=\"...\" on an enclosing element")
            }
            roxmltree::Error::DtdDetected => "remove the <!DOCTYPE ...> declaration: URDF files need none".to_string(),
            roxmltree::Error::NodesLimitReached => {
                format!("a robot needs far fewer than {NODES_LIMIT} XML nodes; is this the right file?")
            }
            _ => "a URDF file must be well-formed XML: fix the markup at the marked place".to_string(),
        };
        Diag::error(code::XML, format!("XML syntax error: {message}"))
            .label(Span::new(self.file, at, end), "the XML parser stopped here")
            .help(help)
    }

    /// The byte offset of a 1-based row and column (in characters), as roxmltree counts them.
    fn offset_of(&self, row: u32, col: u32) -> usize {
        let mut start = 0;
        for _ in 1..row {
            match self.text.get(start..).and_then(|s| s.find('\n')) {
                Some(i) => start += i + 1,
                None => break,
            }
        }
        let line = self.text.get(start..).unwrap_or("");
        let skip = (col as usize).saturating_sub(1);
        start + line.char_indices().nth(skip).map_or(line.len(), |(i, _)| i)
    }

    // -- attributes --------------------------------------------------------------------------

    /// A required, non-empty string attribute.
    fn req_str<'a>(&mut self, n: &Node<'a, '_>, name: &str) -> Option<&'a str> {
        let tag = shown_tag(n);
        match n.attribute(name) {
            Some(v) if !v.trim().is_empty() => Some(v),
            Some(_) => {
                let span = self.attr_span(n, name);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("the `{name}` of <{tag}> is empty"),
                    "empty",
                    format!("give the <{tag}> a {name}"),
                );
                None
            }
            None => {
                let span = self.tag(n);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("<{tag}> has no `{name}` attribute"),
                    &format!("`{name}` is missing"),
                    format!("add {name}=\"...\" to the <{tag}>"),
                );
                None
            }
        }
    }

    /// An optional number: `Ok(None)` when absent, `Err(())` when present but unreadable (reported).
    fn opt_num(&mut self, n: &Node, name: &str) -> Result<Option<f64>, ()> {
        let Some(a) = n.attribute_node(name) else { return Ok(None) };
        let value = a.value();
        let span = self.span(a.range());
        match value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            Ok(_) => {
                self.error(
                    code::NUMBER,
                    span,
                    format!("`{name}` is not a finite number: `{}`", short(value)),
                    "not finite",
                    "give a finite decimal number such as 0.5 (infinities and NaN are not allowed)".to_string(),
                );
                Err(())
            }
            Err(_) => {
                self.bad_number(span, name, value);
                Err(())
            }
        }
    }

    fn bad_number(&mut self, span: Span, name: &str, value: &str) {
        let help = if value.contains("${") || value.contains("$(") {
            "xacro expressions are not expanded: run `xacro` on the file and read its output".to_string()
        } else {
            "write a decimal number such as 0.5, -1.2e-3 or 10".to_string()
        };
        self.error(code::NUMBER, span, format!("`{name}` is not a number: `{}`", short(value)), "not a number", help);
    }

    /// A required number; `help` says what it means, for the "missing" diagnostic.
    fn req_num(&mut self, n: &Node, name: &str, help: &str) -> Option<f64> {
        match self.opt_num(n, name) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                let tag = shown_tag(n);
                let span = self.tag(n);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("<{tag}> has no `{name}` attribute"),
                    &format!("`{name}` is missing"),
                    help.to_string(),
                );
                None
            }
            Err(()) => None,
        }
    }

    /// An optional vector of three numbers.
    fn opt_vec(&mut self, n: &Node, name: &str) -> Result<Option<V3>, ()> {
        let Some(a) = n.attribute_node(name) else { return Ok(None) };
        let value = a.value();
        let span = self.span(a.range());
        let mut out = [0.0; 3];
        let mut count = 0;
        for word in value.split_whitespace() {
            match word.parse::<f64>() {
                Ok(v) if v.is_finite() => {
                    if let Some(slot) = out.get_mut(count) {
                        *slot = v;
                    }
                }
                Ok(_) => {
                    self.error(
                        code::NUMBER,
                        span,
                        format!("`{name}` holds a number that is not finite: `{}`", short(word)),
                        "not finite",
                        "give three finite decimal numbers such as \"0 0 0.1\"".to_string(),
                    );
                    return Err(());
                }
                Err(_) => {
                    self.bad_number(span, name, word);
                    return Err(());
                }
            }
            count += 1;
        }
        if count != 3 {
            self.error(
                code::NUMBER,
                span,
                format!("`{name}` needs 3 numbers, found {count}"),
                "not 3 numbers",
                "write three numbers separated by spaces, such as \"0 0 0.1\"".to_string(),
            );
            return Err(());
        }
        Ok(Some(out))
    }

    /// A required vector of three numbers.
    fn req_vec(&mut self, n: &Node, name: &str, help: &str) -> Option<V3> {
        match self.opt_vec(n, name) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                let tag = shown_tag(n);
                let span = self.tag(n);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("<{tag}> has no `{name}` attribute"),
                    &format!("`{name}` is missing"),
                    help.to_string(),
                );
                None
            }
            Err(()) => None,
        }
    }

    /// Reports a number that must be positive (or, with `zero_ok`, not negative).
    fn check_positive(&mut self, n: &Node, name: &str, v: f64, zero_ok: bool, help: &str) -> bool {
        let ok = if zero_ok { v >= 0.0 } else { v > 0.0 };
        if !ok {
            let span = self.attr_span(n, name);
            let want = if zero_ok { "must not be negative" } else { "must be positive" };
            let tag = shown_tag(n);
            self.error(code::VALUE, span, format!("`{name}` of <{tag}> {want}, not {v}"), want, help.to_string());
        }
        ok
    }

    // -- elements ----------------------------------------------------------------------------

    /// The one URDF child element `name` of `parent`, if any; a second one is reported.
    fn single<'a, 'i>(&mut self, parent: &Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
        let mut found = parent.children().filter(|c| is_urdf(c, name));
        let first = found.next();
        if let Some(second) = found.next() {
            let span = self.tag(&second);
            let outer = shown_tag(parent);
            self.error(
                code::DUPLICATE,
                span,
                format!("more than one <{name}> in <{outer}>"),
                "a second one",
                format!("a <{outer}> has at most one <{name}>: keep one"),
            );
        }
        first
    }

    /// The `<origin>` of an element (identity when absent).
    fn origin(&mut self, parent: &Node) -> Pose {
        let Some(o) = self.single(parent, "origin") else { return Pose::default() };
        let xyz = self.opt_vec(&o, "xyz").ok().flatten().unwrap_or([0.0; 3]);
        let rpy = self.opt_vec(&o, "rpy").ok().flatten().unwrap_or([0.0; 3]);
        Pose { xyz, rpy }
    }

    fn robot<'a>(&mut self, robot: Node<'a, 't>) -> Option<RobotModel> {
        if let Some(x) =
            robot.descendants().find(|d| d.tag_name().namespace().is_some_and(|ns| XACRO_NAMESPACES.contains(&ns)))
        {
            let span = self.tag(&x);
            self.error(
                code::UNSUPPORTED,
                span,
                "this is a xacro file, not a URDF".to_string(),
                "a xacro element",
                "run `xacro FILE > FILE.urdf` and read the URDF it writes".to_string(),
            );
            return None;
        }
        if robot.tag_name().name() != "robot" || robot.tag_name().namespace() == Some(NAMESPACE) {
            let span = self.tag(&robot);
            self.error(
                code::STRUCTURE,
                span,
                format!("the root element is <{}>, not <robot>", shown_tag(&robot)),
                "expected <robot>",
                "a URDF file has one <robot name=\"...\"> element around its links and joints".to_string(),
            );
            return None;
        }
        let name = self.req_str(&robot, "name").unwrap_or("").to_string();
        let mut links = Vec::new();
        let mut joints = Vec::new();
        let mut ext = Ext::default();
        let mut wrong_prefix_reported = false;
        for c in robot.children().filter(Node::is_element) {
            let tn = c.tag_name();
            if tn.namespace() == Some(NAMESPACE) {
                self.ext_element(&c, &mut ext);
                continue;
            }
            if let Some(ns) = tn.namespace()
                && !wrong_prefix_reported
                && c.lookup_prefix(ns) == Some("rnnc")
            {
                wrong_prefix_reported = true;
                let span = self.tag(&c);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("the `rnnc:` prefix is bound to `{}`, not to the rnnc namespace", short(ns)),
                    "not read as an rnnc element",
                    format!("declare xmlns:rnnc=\"{NAMESPACE}\" on <robot>"),
                );
                continue;
            }
            match tn.name() {
                "link" => links.extend(self.link(&c)),
                "joint" => joints.push(self.joint(&c)),
                // <material>, <transmission>, <gazebo> and the like mean nothing to the simulation.
                _ => {}
            }
        }
        if links.is_empty() {
            let span = self.tag(&robot);
            self.error(
                code::STRUCTURE,
                span,
                "the robot has no links".to_string(),
                "no <link> inside",
                "add <link name=\"...\"> elements with an <inertial> each".to_string(),
            );
            return None;
        }
        self.assemble(name, links, joints, ext)
    }

    fn link<'a>(&mut self, n: &Node<'a, 't>) -> Option<RawLink<'a>> {
        let name = self.req_str(n, "name")?;
        let tag = self.tag(n);
        let name_span = self.attr_span(n, "name");
        let mut props = MassProps { mass: 0.0, com: [0.0; 3], inertia: [[0.0; 3]; 3] };
        let before = self.count();
        if let Some(inertial) = self.single(n, "inertial") {
            let pose = self.origin(&inertial);
            props.com = pose.xyz;
            match self.single(&inertial, "mass") {
                Some(m) => {
                    if let Some(v) = self.req_num(&m, "value", "give the mass in kg: <mass value=\"0.1\"/>")
                        && self.check_positive(&m, "value", v, true, "a mass is in kg and cannot be negative")
                    {
                        props.mass = v;
                    }
                }
                None => {
                    let span = self.tag(&inertial);
                    self.error(
                        code::STRUCTURE,
                        span,
                        format!("the <inertial> of link `{}` has no <mass>", short(name)),
                        "no <mass> inside",
                        "add <mass value=\"...\"/> (kg)".to_string(),
                    );
                }
            }
            match self.single(&inertial, "inertia") {
                Some(i) => {
                    if let Some(m) = self.inertia(&i) {
                        // The inertia is given in the axes of the inertial origin: turn it into link axes.
                        props.inertia = rotate_inertia(&rotation(pose.rpy), &m);
                    }
                }
                None if props.mass > 0.0 => {
                    let span = self.tag(&inertial);
                    self.error(
                        code::STRUCTURE,
                        span,
                        format!("the <inertial> of link `{}` has no <inertia>", short(name)),
                        "no <inertia> inside",
                        "add <inertia ixx=\"..\" iyy=\"..\" izz=\"..\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/>; for a box of mass m \
                         and sides a b c: ixx = m(b²+c²)/12, iyy = m(a²+c²)/12, izz = m(a²+b²)/12"
                            .to_string(),
                    );
                }
                None => {}
            }
        }
        let inertial_error = self.count() > before;
        let collisions = self.shapes(n, "collision");
        let mut visuals = self.shapes(n, "visual");
        if visuals.is_empty() {
            // Drawn as they collide: the model promises visuals, and boxes are what rnnc draws anyway.
            visuals = collisions.clone();
        }
        Some(RawLink { name, tag, name_span, props, inertial_error, collisions, visuals })
    }

    /// An `<inertia>` element as a matrix, if it is complete and physical.
    fn inertia(&mut self, n: &Node) -> Option<M3> {
        let help = "give ixx, iyy and izz (kg·m²) about the centre of mass; for a box of mass m and sides a b c: \
                    ixx = m(b²+c²)/12, iyy = m(a²+c²)/12, izz = m(a²+b²)/12";
        let ixx = self.req_num(n, "ixx", help);
        let iyy = self.req_num(n, "iyy", help);
        let izz = self.req_num(n, "izz", help);
        let ixy = self.opt_num(n, "ixy");
        let ixz = self.opt_num(n, "ixz");
        let iyz = self.opt_num(n, "iyz");
        let (Some(ixx), Some(iyy), Some(izz), Ok(ixy), Ok(ixz), Ok(iyz)) = (ixx, iyy, izz, ixy, ixz, iyz) else {
            return None;
        };
        let v = [ixx, iyy, izz, ixy.unwrap_or(0.0), ixz.unwrap_or(0.0), iyz.unwrap_or(0.0)];
        let m = inertia_matrix(&v);
        if !physical_inertia(&m) {
            let span = self.tag(n);
            self.error(
                code::MASS,
                span,
                "no rigid body has this inertia".to_string(),
                "not a valid inertia tensor",
                "the moments must not be negative, each must be at most the sum of the other two, and the matrix \
                 must be positive semi-definite; for a box of mass m and sides a b c: ixx = m(b²+c²)/12, \
                 iyy = m(a²+c²)/12, izz = m(a²+b²)/12"
                    .to_string(),
            );
            return None;
        }
        Some(m)
    }

    /// The `<collision>` or `<visual>` shapes of a link.
    fn shapes(&mut self, link: &Node, which: &str) -> Vec<Shape> {
        let mut out = Vec::new();
        for el in link.children().filter(|c| is_urdf(c, which)) {
            let origin = self.origin(&el);
            let Some(g) = self.single(&el, "geometry") else {
                let span = self.tag(&el);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("<{which}> has no <geometry>"),
                    "no <geometry> inside",
                    "add <geometry><box size=\"x y z\"/></geometry>".to_string(),
                );
                continue;
            };
            if let Some(geometry) = self.geometry(&g) {
                out.push(Shape { origin, geometry });
            }
        }
        out
    }

    fn geometry(&mut self, g: &Node) -> Option<Geometry> {
        let shapes: Vec<Node> = g.children().filter(Node::is_element).collect();
        let Some(s) = shapes.first() else {
            let span = self.tag(g);
            self.error(
                code::STRUCTURE,
                span,
                "<geometry> holds no shape".to_string(),
                "empty",
                "put one <box size=\"x y z\"/>, <sphere radius=\"r\"/> or <cylinder radius=\"r\" length=\"l\"/> in it"
                    .to_string(),
            );
            return None;
        };
        if let Some(second) = shapes.get(1) {
            let span = self.tag(second);
            self.error(
                code::STRUCTURE,
                span,
                "more than one shape in <geometry>".to_string(),
                "a second shape",
                "a <geometry> holds one shape; give each shape its own <collision> or <visual>".to_string(),
            );
        }
        let positive = "sizes are full lengths in metres and must be positive";
        match s.tag_name().name() {
            "box" => {
                let size = self.req_vec(s, "size", "give the full side lengths: <box size=\"x y z\"/> (m)")?;
                if size.iter().any(|&x| x <= 0.0) {
                    let span = self.attr_span(s, "size");
                    self.error(
                        code::VALUE,
                        span,
                        "a box side is not positive".to_string(),
                        "must be positive",
                        positive.to_string(),
                    );
                    return None;
                }
                Some(Geometry::Box { size })
            }
            "sphere" => {
                let radius = self.req_num(s, "radius", "give the radius: <sphere radius=\"0.05\"/> (m)")?;
                self.check_positive(s, "radius", radius, false, positive).then_some(Geometry::Sphere { radius })
            }
            "cylinder" => {
                let radius = self.req_num(s, "radius", "give the radius: <cylinder radius=\"..\" length=\"..\"/> (m)");
                let length = self.req_num(s, "length", "give the length: <cylinder radius=\"..\" length=\"..\"/> (m)");
                let (radius, length) = (radius?, length?);
                let ok_r = self.check_positive(s, "radius", radius, false, positive);
                let ok_l = self.check_positive(s, "length", length, false, positive);
                (ok_r && ok_l).then_some(Geometry::Cylinder { radius, length })
            }
            "mesh" => {
                let span = self.tag(s);
                self.error(
                    code::UNSUPPORTED,
                    span,
                    "meshes are not supported".to_string(),
                    "a mesh",
                    "replace the mesh by a <box size=\"x y z\"/> that bounds it: rnnc collides and draws boxes, \
                     spheres and cylinders only"
                        .to_string(),
                );
                None
            }
            other => {
                let span = self.tag(s);
                self.error(
                    code::UNSUPPORTED,
                    span,
                    format!("unknown shape <{}>", short(other)),
                    "not a URDF shape rnnc reads",
                    "use <box size=\"x y z\"/>, <sphere radius=\"r\"/> or <cylinder radius=\"r\" length=\"l\"/>"
                        .to_string(),
                );
                None
            }
        }
    }

    /// The `link` attribute of a joint's `<parent>` or `<child>`.
    fn link_ref<'a>(&mut self, joint: &Node<'a, 't>, which: &str, joint_name: &str) -> Option<(&'a str, Span)> {
        let Some(el) = self.single(joint, which) else {
            let span = self.tag(joint);
            self.error(
                code::STRUCTURE,
                span,
                format!("joint `{}` has no <{which}>", short(joint_name)),
                &format!("no <{which}> inside"),
                format!("add <{which} link=\"...\"/> naming the {which} link"),
            );
            return None;
        };
        let name = self.req_str(&el, "link")?;
        Some((name, self.attr_span(&el, "link")))
    }

    fn joint<'a>(&mut self, n: &Node<'a, 't>) -> RawJoint<'a> {
        let name = self.req_str(n, "name");
        let ty = self.req_str(n, "type");
        let shown = name.unwrap_or("?");
        let kind = match ty {
            Some("revolute") => Some(RawKind::Revolute),
            Some("continuous") => Some(RawKind::Continuous),
            Some("fixed") => Some(RawKind::Fixed),
            Some(t @ ("prismatic" | "planar" | "floating")) => {
                let span = self.attr_span(n, "type");
                self.error(
                    code::UNSUPPORTED,
                    span,
                    format!("{t} joints are not supported"),
                    "not simulated",
                    "rnnc drives rotary servos: use a revolute or continuous joint, or a fixed one to weld the links"
                        .to_string(),
                );
                None
            }
            Some(t) => {
                let span = self.attr_span(n, "type");
                self.error(
                    code::VALUE,
                    span,
                    format!("unknown joint type `{}`", short(t)),
                    "not a URDF joint type",
                    "rnnc reads the URDF joint types revolute, continuous and fixed".to_string(),
                );
                None
            }
            None => None,
        };
        let parent = self.link_ref(n, "parent", shown);
        let child = self.link_ref(n, "child", shown);
        let origin = self.origin(n);
        let mut axis = [1.0, 0.0, 0.0]; // URDF's default axis
        if let Some(a) = self.single(n, "axis")
            && let Ok(Some(v)) = self.opt_vec(&a, "xyz")
        {
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if len > 1e-12 && len.is_finite() {
                axis = v.map(|x| x / len);
            } else {
                let span = self.attr_span(&a, "xyz");
                self.error(
                    code::VALUE,
                    span,
                    format!("the axis of joint `{}` is zero", short(shown)),
                    "no direction",
                    "give the rotation axis in the child frame, such as xyz=\"0 1 0\"".to_string(),
                );
            }
        }
        let (mut lower, mut upper, mut effort, mut velocity) = (0.0, 0.0, 1.0, 1.0);
        if matches!(kind, Some(RawKind::Revolute | RawKind::Continuous)) {
            match self.single(n, "limit") {
                Some(l) => {
                    let help_e = "give the servo's torque limit in N·m: effort=\"1.5\"";
                    let help_v = "give the servo's speed limit in rad/s: velocity=\"6\"";
                    if let Some(e) = self.req_num(&l, "effort", help_e) {
                        effort = e;
                        self.check_positive(
                            &l,
                            "effort",
                            e,
                            false,
                            "effort is the servo's torque limit (N·m); without torque it cannot move the joint",
                        );
                    }
                    if let Some(v) = self.req_num(&l, "velocity", help_v) {
                        velocity = v;
                        self.check_positive(
                            &l,
                            "velocity",
                            v,
                            false,
                            "velocity is the servo's speed limit (rad/s); at zero it cannot move the joint",
                        );
                    }
                    if kind == Some(RawKind::Revolute) {
                        let help = "give the joint range in radians: lower=\"-1.57\" upper=\"1.57\" (or make it a continuous joint)";
                        let lo = self.req_num(&l, "lower", help);
                        let hi = self.req_num(&l, "upper", help);
                        if let (Some(lo), Some(hi)) = (lo, hi) {
                            if lo > hi {
                                let span = self.tag(&l);
                                self.error(
                                    code::VALUE,
                                    span,
                                    format!(
                                        "the lower limit {lo} of joint `{}` is above its upper limit {hi}",
                                        short(shown)
                                    ),
                                    "lower > upper",
                                    "swap lower and upper (radians, lower ≤ upper)".to_string(),
                                );
                            }
                            (lower, upper) = (lo, hi);
                        }
                    } else {
                        // URDF ignores the range of a continuous joint: it turns freely.
                        (lower, upper) = (f64::NEG_INFINITY, f64::INFINITY);
                    }
                }
                None => {
                    let span = self.tag(n);
                    self.error(
                        code::STRUCTURE,
                        span,
                        format!("joint `{}` has no <limit>", short(shown)),
                        "no <limit> inside",
                        "add <limit lower=\"-1.57\" upper=\"1.57\" effort=\"2\" velocity=\"6\"/> (rad, N·m, rad/s): \
                         the servo needs its torque and speed limits"
                            .to_string(),
                    );
                }
            }
        }
        let mut damping = 0.0;
        if let Some(d) = self.single(n, "dynamics")
            && let Ok(Some(v)) = self.opt_num(&d, "damping")
            && self.check_positive(
                &d,
                "damping",
                v,
                true,
                "damping is viscous friction in N·m·s/rad and cannot be negative",
            )
        {
            damping = v;
        }
        RawJoint {
            // Without a name (reported) the joint still connects its links, so that the tree checks
            // do not report its child as a second root.
            name: name.unwrap_or(""),
            tag: self.tag(n),
            name_span: self.attr_span(n, "name"),
            kind,
            parent,
            child,
            origin,
            axis,
            lower,
            upper,
            effort,
            velocity,
            damping,
        }
    }

    /// One rnnc extension element.
    fn ext_element<'a>(&mut self, n: &Node<'a, 't>, ext: &mut Ext<'a>) {
        let element = n.tag_name().name();
        let allowed = ext_attributes(element);
        if !allowed.is_empty() {
            for a in n.attributes() {
                if a.namespace().is_none() && !allowed.contains(&a.name()) {
                    let close = close_names(a.name(), allowed);
                    let help = match close.first() {
                        Some(c) => format!("did you mean `{c}`?"),
                        None => format!("<rnnc:{element}> takes {}", list(allowed, 8)),
                    };
                    let span = self.span(a.range());
                    self.error(
                        code::STRUCTURE,
                        span,
                        format!("unknown attribute `{}` on <rnnc:{element}>", short(a.name())),
                        "unknown attribute",
                        help,
                    );
                }
            }
        }
        match element {
            "pad" => {
                let name = self.req_str(n, "name");
                let foot = self.req_str(n, "foot");
                let link = self.req_str(n, "link");
                let xyz = self.req_vec(
                    n,
                    "xyz",
                    "give the centre of the pad's lowest face in the link frame: xyz=\"x y z\" (m)",
                );
                let size = self.req_vec(n, "size", "give the pad's full side lengths: size=\"0.01 0.01 0.004\" (m)");
                if let Some(s) = size
                    && s.iter().any(|&x| x <= 0.0)
                {
                    let span = self.attr_span(n, "size");
                    self.error(
                        code::VALUE,
                        span,
                        "a pad side is not positive".to_string(),
                        "must be positive",
                        "sizes are full lengths in metres and must be positive".to_string(),
                    );
                    return;
                }
                if let (Some(name), Some(foot), Some(link), Some(xyz), Some(size)) = (name, foot, link, xyz, size) {
                    let link = (link, self.attr_span(n, "link"));
                    ext.pads.push(RawPad {
                        name,
                        name_span: self.attr_span(n, "name"),
                        foot,
                        link,
                        xyz,
                        size,
                        tag: self.tag(n),
                    });
                }
            }
            "imu" => {
                let name = self.req_str(n, "name");
                let link = self.req_str(n, "link");
                let origin = self.origin(n);
                if let (Some(name), Some(link)) = (name, link) {
                    let link = (link, self.attr_span(n, "link"));
                    ext.imus.push(RawImu { name, name_span: self.attr_span(n, "name"), link, origin });
                }
            }
            "servo" => {
                let joint = self.req_str(n, "joint");
                let field = |r: &mut Self, name: &str, help: &str| -> Option<f64> {
                    let v = r.opt_num(n, name).ok().flatten()?;
                    r.check_positive(n, name, v, true, help).then_some(v)
                };
                let kp = field(self, "kp", "kp is a stiffness in N·m/rad and cannot be negative");
                let kd = field(self, "kd", "kd is a damping in N·m·s/rad and cannot be negative");
                let quantum = field(self, "quantum", "quantum is a step in rad (0 for continuous goals)");
                let deadband = field(self, "deadband", "deadband is an angle in rad (0 for none)");
                let armature =
                    field(self, "armature", "armature is the rotor's reflected inertia in kg·m² (0 for none)");
                if let Some(joint) = joint {
                    let joint_span = self.attr_span(n, "joint");
                    ext.servos.push(RawServo { joint, joint_span, kp, kd, quantum, deadband, armature });
                }
            }
            "initial" => {
                let joint = self.req_str(n, "joint");
                let angle = self.req_num(n, "angle", "give the joint angle in radians: angle=\"0.5\"");
                if let (Some(joint), Some(angle)) = (joint, angle) {
                    let joint_span = self.attr_span(n, "joint");
                    ext.initial.push(RawInitial { joint, joint_span, angle, angle_span: self.attr_span(n, "angle") });
                }
            }
            "physics" => {
                let help = "give a whole number of solver iterations from 1 to 64: solver_iterations=\"8\"";
                if let Some(v) = self.req_num(n, "solver_iterations", help) {
                    if v.fract() == 0.0 && (1.0..=64.0).contains(&v) {
                        ext.solver_iterations = Some(v as usize);
                    } else {
                        let span = self.attr_span(n, "solver_iterations");
                        self.error(
                            code::VALUE,
                            span,
                            format!("{v} solver iterations"),
                            "not a whole number in 1..=64",
                            help.to_string(),
                        );
                    }
                }
            }
            "provenance" => {
                let text: String = n.descendants().filter(Node::is_text).filter_map(|t| t.text()).collect();
                ext.provenance.push(paragraphs(&text));
            }
            other => {
                let span = self.tag(n);
                self.error(
                    code::STRUCTURE,
                    span,
                    format!("unknown rnnc element <rnnc:{}>", short(other)),
                    "not an rnnc element",
                    "the rnnc elements are <rnnc:pad>, <rnnc:imu>, <rnnc:servo>, <rnnc:initial>, <rnnc:physics> and <rnnc:provenance>"
                        .to_string(),
                );
            }
        }
    }

    /// Reports a name that is defined twice.
    fn duplicate(&mut self, what: &str, name: &str, second: Span, first: Span) {
        let d = Diag::error(code::DUPLICATE, format!("two {what}s are called `{}`", short(name)))
            .label(second, "defined again here")
            .label(first, "first defined here")
            .help(format!("give each {what} its own name"));
        self.push(d);
    }

    /// Reports a reference to a name that is not defined, with the likely intended ones.
    fn unknown(&mut self, what: &str, name: &str, span: Span, known: &[&str]) {
        if self.full() {
            self.dropped += 1;
            return;
        }
        let close = close_names(name, known);
        let help = if close.is_empty() {
            format!("the {what}s are {}", list(known, 12))
        } else {
            let shown: Vec<String> = close.iter().map(|c| format!("`{c}`")).collect();
            format!("did you mean {}?", shown.join(" or "))
        };
        let label = format!("no {what} is called this");
        self.error(code::UNKNOWN_NAME, span, format!("unknown {what} `{}`", short(name)), &label, help);
    }

    /// How many problems have been found so far (kept or dropped).
    fn count(&self) -> usize {
        self.diags.len() + self.dropped
    }

    /// Resolves names, checks the tree, merges fixed joints and builds the model.
    fn assemble(&mut self, name: String, links: Vec<RawLink>, joints: Vec<RawJoint>, ext: Ext) -> Option<RobotModel> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        let mut duplicate_links = false;
        for (i, l) in links.iter().enumerate() {
            match link_index.get(l.name).and_then(|&f| links.get(f)) {
                Some(first) => {
                    duplicate_links = true;
                    self.duplicate("link", l.name, l.name_span, first.name_span);
                }
                None => {
                    link_index.insert(l.name, i);
                }
            }
        }
        let link_names: Vec<&str> = links.iter().map(|l| l.name).collect();
        let mut joint_index: HashMap<&str, usize> = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            if j.name.is_empty() {
                continue; // a missing name was reported already
            }
            match joint_index.get(j.name).and_then(|&f| joints.get(f)) {
                Some(first) => self.duplicate("joint", j.name, j.name_span, first.name_span),
                None => {
                    joint_index.insert(j.name, i);
                }
            }
        }

        // Parent and child link of every joint; `None` where an end is missing or unknown.
        let mut ends: Vec<Option<(usize, usize)>> = Vec::with_capacity(joints.len());
        for j in &joints {
            let resolve = |r: &mut Self, end: Option<(&str, Span)>| -> Option<usize> {
                let (n, span) = end?;
                let found = link_index.get(n).copied();
                if found.is_none() {
                    r.unknown("link", n, span, &link_names);
                }
                found
            };
            let p = resolve(self, j.parent);
            let c = resolve(self, j.child);
            ends.push(p.zip(c));
        }

        // The tree can only be judged when every joint's ends are known and every link name means
        // one link (a second `arm` would otherwise show up as a second root).
        let tree_ok = !duplicate_links && ends.iter().all(Option::is_some) && self.check_tree(&links, &joints, &ends);
        let mut merged = if tree_ok { self.merge(&links, &joints, &ends) } else { None };
        let provenance = Provenance { text: ext.provenance.join("\n\n") };
        let ext_ok = self.resolve_ext(&ext, &links, &link_index, &joints, &joint_index, merged.as_mut());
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
        })
    }

    /// Reports links with two parents, self-attached links, several roots and cycles. Returns
    /// whether the links form one tree. Every joint end must be resolved.
    fn check_tree(&mut self, links: &[RawLink], joints: &[RawJoint], ends: &[Option<(usize, usize)>]) -> bool {
        let before = self.count();
        let parents = parent_joints(links.len(), ends);
        for (ji, (j, e)) in joints.iter().zip(ends).enumerate() {
            let Some((p, c)) = *e else { continue };
            let child_name = links.get(c).map_or("", |l| l.name);
            if p == c {
                self.error(
                    code::TREE,
                    j.tag,
                    format!("joint `{}` attaches link `{}` to itself", short(j.name), short(child_name)),
                    "parent and child are the same link",
                    "a joint connects two different links".to_string(),
                );
                continue;
            }
            // `parents` keeps the first joint naming each child; any later one is a second parent.
            if let Some(first) = parents.get(c).copied().flatten()
                && first != ji
            {
                let second_span = j.child.map_or(j.tag, |(_, s)| s);
                let first_span = joints.get(first).and_then(|f| f.child).map_or(j.tag, |(_, s)| s);
                let d = Diag::error(code::TREE, format!("link `{}` has two parents", short(child_name)))
                    .label(second_span, format!("joint `{}` makes it a child again", short(j.name)))
                    .label(first_span, "first made a child here")
                    .help("a link hangs from one joint: remove one of the joints, or attach it to another link");
                self.push(d);
            }
        }
        if self.count() > before {
            return false;
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&l| parents.get(l).copied().flatten().is_none()).collect();
        if roots.len() > 1 {
            let names: Vec<&str> = roots.iter().filter_map(|&l| links.get(l)).map(|l| l.name).collect();
            let mut d = Diag::error(
                code::TREE,
                format!("{} links have no parent joint: {}", roots.len(), list(&names, 6)),
            )
            .help("a robot is one tree with one root link: connect the others to it with joints (a fixed joint welds)");
            for (k, l) in roots.iter().filter_map(|&l| links.get(l)).take(6).enumerate() {
                d = d.label(l.tag, if k == 0 { "a root" } else { "another root" });
            }
            self.push(d);
            return false;
        }
        // With one parent per link, links the root does not reach lie on a cycle or hang below
        // one: walk up from each until a link repeats.
        let reach = reachable(roots.first().copied(), links.len(), ends);
        let mut done = vec![false; links.len()];
        for start in 0..links.len() {
            if reach.get(start).copied().unwrap_or(true) || done.get(start).copied().unwrap_or(true) {
                continue;
            }
            let mut seen_at: HashMap<usize, usize> = HashMap::new();
            let mut path: Vec<usize> = Vec::new(); // joints walked, child to parent
            let mut l = start;
            // Each step visits a new link, so this ends within `links.len()` steps.
            loop {
                if done.get(l).copied().unwrap_or(true) {
                    break; // joined a walk that has been reported already
                }
                if let Some(&at) = seen_at.get(&l) {
                    let cycle = path.get(at..).unwrap_or(&[]);
                    let names: Vec<&str> = cycle.iter().filter_map(|&j| joints.get(j)).map(|j| j.name).collect();
                    let mut d = Diag::error(code::TREE, format!("the joints {} form a cycle", list(&names, 6)))
                        .help("URDF links form a tree: remove one joint of the cycle");
                    for j in cycle.iter().filter_map(|&j| joints.get(j)).take(6) {
                        d = d.label(j.tag, "on the cycle");
                    }
                    self.push(d);
                    break;
                }
                seen_at.insert(l, path.len());
                let Some(j) = parents.get(l).copied().flatten() else { break };
                let Some((p, _)) = ends.get(j).copied().flatten() else { break };
                path.push(j);
                l = p;
            }
            for &k in seen_at.keys() {
                if let Some(d) = done.get_mut(k) {
                    *d = true;
                }
            }
        }
        self.count() == before
    }

    /// Welds fixed children into their parents: the bodies (links with mass), the revolute joints
    /// between them, and where each original link sits in its body. A massless body is reported
    /// and clears `ok`.
    fn merge(&mut self, links: &[RawLink], joints: &[RawJoint], ends: &[Option<(usize, usize)>]) -> Option<Merged> {
        let n = links.len();
        let parents = parent_joints(n, ends);
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (ji, e) in ends.iter().enumerate() {
            if let Some((p, _)) = *e
                && let Some(list) = children.get_mut(p)
            {
                list.push(ji);
            }
        }
        let root = (0..n).find(|&l| parents.get(l).copied().flatten().is_none())?;
        // Breadth-first from the root, so that a link's parent is placed before the link.
        let mut body_of: Vec<usize> = (0..n).collect();
        let mut in_body: Vec<Frame> = vec![Frame::IDENTITY; n];
        let mut queue = VecDeque::from([root]);
        while let Some(p) = queue.pop_front() {
            let pb = body_of.get(p).copied().unwrap_or(p);
            let pf = in_body.get(p).copied().unwrap_or(Frame::IDENTITY);
            for &ji in children.get(p).map(Vec::as_slice).unwrap_or(&[]) {
                let (Some(j), Some(Some((_, c)))) = (joints.get(ji), ends.get(ji)) else { continue };
                if j.kind == Some(RawKind::Fixed)
                    && let (Some(b), Some(f)) = (body_of.get_mut(*c), in_body.get_mut(*c))
                {
                    *b = pb;
                    *f = pf.then(&Frame::of(&j.origin));
                }
                queue.push_back(*c);
            }
        }
        let bodies: Vec<usize> = (0..n).filter(|&l| body_of.get(l) == Some(&l)).collect();
        let mut new_index: Vec<Option<usize>> = vec![None; n];
        for (k, &b) in bodies.iter().enumerate() {
            if let Some(slot) = new_index.get_mut(b) {
                *slot = Some(k);
            }
        }
        // The links of each body, in file order (grouped once: a body-by-link scan would be
        // quadratic in a file with many links).
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (l, &b) in body_of.iter().enumerate() {
            if let Some(list) = members.get_mut(b) {
                list.push(l);
            }
        }
        let mut out_links = Vec::with_capacity(bodies.len());
        let mut ok = true;
        for &b in &bodies {
            let Some(body) = links.get(b) else { continue };
            let mut parts = Vec::new();
            let mut collisions = Vec::new();
            let mut visuals = Vec::new();
            let mut welded = Vec::new();
            let mut reported = false;
            for &l in members.get(b).map(Vec::as_slice).unwrap_or(&[]) {
                let Some(raw) = links.get(l) else { continue };
                reported |= raw.inertial_error;
                let f = in_body.get(l).copied().unwrap_or(Frame::IDENTITY);
                if l != b {
                    welded.push(raw.name);
                }
                parts.push(MassProps {
                    mass: raw.props.mass,
                    com: f.point(raw.props.com),
                    inertia: rotate_inertia(&f.rot, &raw.props.inertia),
                });
                collisions
                    .extend(raw.collisions.iter().map(|s| Shape { origin: f.pose(&s.origin), geometry: s.geometry }));
                visuals.extend(raw.visuals.iter().map(|s| Shape { origin: f.pose(&s.origin), geometry: s.geometry }));
            }
            // A lone link keeps its figures exactly as written.
            let props = match parts.as_slice() {
                [one] => *one,
                _ => combine(&parts),
            };
            let with = if welded.is_empty() {
                String::new()
            } else {
                format!(" (with the links welded to it: {})", list(&welded, 6))
            };
            if reported {
                ok = false;
            } else if props.mass <= 0.0 || props.mass.is_nan() {
                ok = false;
                self.error(
                    code::MASS,
                    body.tag,
                    format!("link `{}` has no mass{with}", short(body.name)),
                    "no <inertial> with a positive <mass>",
                    "give it an <inertial> with a positive <mass> and an <inertia>, or weld it to a neighbour with a \
                     fixed joint so that the two move as one body"
                        .to_string(),
                );
            } else if props.inertia[0][0] <= 0.0 || props.inertia[1][1] <= 0.0 || props.inertia[2][2] <= 0.0 {
                ok = false;
                self.error(
                    code::MASS,
                    body.tag,
                    format!("link `{}` has a zero moment of inertia{with}", short(body.name)),
                    "ixx, iyy and izz must be positive",
                    "a simulated body needs positive ixx, iyy and izz; for a box of mass m and sides a b c: \
                     ixx = m(b²+c²)/12, iyy = m(a²+c²)/12, izz = m(a²+b²)/12"
                        .to_string(),
                );
            }
            out_links.push(Link {
                name: body.name.to_string(),
                mass: props.mass,
                com: props.com,
                inertia: inertia_vector(&props.inertia),
                collisions,
                visuals,
            });
        }
        let mut out_joints = Vec::new();
        for (j, e) in joints.iter().zip(ends) {
            let Some((p, c)) = *e else { continue };
            if j.kind == Some(RawKind::Fixed) {
                continue;
            }
            let pf = in_body.get(p).copied().unwrap_or(Frame::IDENTITY);
            let parent = body_of.get(p).and_then(|&b| new_index.get(b).copied().flatten());
            let (Some(parent), Some(child)) = (parent, new_index.get(c).copied().flatten()) else { continue };
            out_joints.push(Joint {
                name: j.name.to_string(),
                kind: JointKind::Revolute,
                parent,
                child,
                origin: pf.pose(&j.origin),
                axis: j.axis,
                lower: j.lower,
                upper: j.upper,
                effort: j.effort,
                velocity: j.velocity,
                damping: j.damping,
                // Set from the <rnnc:servo> elements (or the default) by `resolve_ext`.
                servo: default_servo(j.effort),
            });
        }
        let root = new_index.get(root).copied().flatten()?;
        let initial = vec![0.0; out_joints.len()];
        Some(Merged {
            links: out_links,
            joints: out_joints,
            root,
            body_of,
            in_body,
            new_index,
            imus: Vec::new(),
            pads: Vec::new(),
            initial,
            ok,
        })
    }

    /// Checks the rnnc elements' names and, given the merged bodies, places pads and IMUs on them,
    /// sets the servos and the initial posture. Returns whether all was well.
    fn resolve_ext(
        &mut self,
        ext: &Ext,
        links: &[RawLink],
        link_index: &HashMap<&str, usize>,
        joints: &[RawJoint],
        joint_index: &HashMap<&str, usize>,
        mut merged: Option<&mut Merged>,
    ) -> bool {
        let before = self.count();
        let link_names: Vec<&str> = links.iter().map(|l| l.name).collect();
        let motor_names: Vec<&str> =
            joints.iter().filter(|j| j.kind != Some(RawKind::Fixed) && !j.name.is_empty()).map(|j| j.name).collect();

        let mut pad_names: HashMap<&str, Span> = HashMap::new();
        for p in &ext.pads {
            match pad_names.get(p.name) {
                Some(&first) => self.duplicate("pad", p.name, p.name_span, first),
                None => {
                    pad_names.insert(p.name, p.name_span);
                }
            }
            let Some(&l) = link_index.get(p.link.0) else {
                self.unknown("link", p.link.0, p.link.1, &link_names);
                continue;
            };
            let Some(m) = merged.as_deref_mut() else { continue };
            let (Some(&b), Some(f)) = (m.body_of.get(l), m.in_body.get(l).copied()) else { continue };
            let Some(link) = m.new_index.get(b).copied().flatten() else { continue };
            match pad_in_body(&f, p.xyz, p.size) {
                Some((xyz, size)) => {
                    m.pads.push(Pad { name: p.name.to_string(), foot: p.foot.to_string(), link, xyz, size })
                }
                None => self.error(
                    code::UNSUPPORTED,
                    p.tag,
                    format!("pad `{}` sits on a link welded at an angle that is not a multiple of 90°", short(p.name)),
                    "the pad would be tilted in its body",
                    "put the pad on the body link itself, or weld its link with a rotation by multiples of 90°"
                        .to_string(),
                ),
            }
        }

        let mut imu_names: HashMap<&str, Span> = HashMap::new();
        for i in &ext.imus {
            match imu_names.get(i.name) {
                Some(&first) => self.duplicate("IMU", i.name, i.name_span, first),
                None => {
                    imu_names.insert(i.name, i.name_span);
                }
            }
            let Some(&l) = link_index.get(i.link.0) else {
                self.unknown("link", i.link.0, i.link.1, &link_names);
                continue;
            };
            let Some(m) = merged.as_deref_mut() else { continue };
            let (Some(&b), Some(f)) = (m.body_of.get(l), m.in_body.get(l).copied()) else { continue };
            let Some(link) = m.new_index.get(b).copied().flatten() else { continue };
            m.imus.push(Imu { name: i.name.to_string(), link, origin: f.pose(&i.origin) });
        }

        // A joint named by a servo or an initial angle must be a motor.
        let motor = |r: &mut Self, name: &str, span: Span, what: &str| -> Option<usize> {
            let Some(&ji) = joint_index.get(name) else {
                r.unknown("joint", name, span, &motor_names);
                return None;
            };
            if joints.get(ji).is_some_and(|j| j.kind == Some(RawKind::Fixed)) {
                r.error(
                    code::VALUE,
                    span,
                    format!("joint `{}` is fixed: it has no {what}", short(name)),
                    "a fixed joint",
                    format!("only revolute and continuous joints have a {what}; remove this element or change the joint's type"),
                );
                return None;
            }
            Some(ji)
        };

        let mut wildcard: Option<&RawServo> = None;
        let mut specific: HashMap<&str, &RawServo> = HashMap::new();
        for s in &ext.servos {
            if s.joint == "*" {
                match wildcard {
                    Some(w) => self.duplicate("`*` servo", "*", s.joint_span, w.joint_span),
                    None => wildcard = Some(s),
                }
                continue;
            }
            if motor(self, s.joint, s.joint_span, "servo").is_none() {
                continue;
            }
            match specific.get(s.joint) {
                Some(first) => self.duplicate("servo of a joint", s.joint, s.joint_span, first.joint_span),
                None => {
                    specific.insert(s.joint, s);
                }
            }
        }
        if let Some(m) = merged.as_deref_mut() {
            for j in &mut m.joints {
                let own = specific.get(j.name.as_str()).copied();
                let pick = |f: fn(&RawServo) -> Option<f64>| own.and_then(f).or_else(|| wildcard.and_then(f));
                let base = default_servo(j.effort);
                let kp = pick(|s| s.kp).unwrap_or(base.kp);
                j.servo = Servo {
                    kp,
                    kd: pick(|s| s.kd).unwrap_or(kp / DEFAULT_KD_RATIO),
                    quantum: pick(|s| s.quantum).unwrap_or(base.quantum),
                    deadband: pick(|s| s.deadband).unwrap_or(base.deadband),
                    armature: pick(|s| s.armature).unwrap_or(base.armature),
                };
            }
        }

        let model_joint: HashMap<String, usize> = merged
            .as_deref()
            .map(|m| m.joints.iter().enumerate().map(|(k, j)| (j.name.clone(), k)).collect())
            .unwrap_or_default();
        let mut initial_seen: HashMap<&str, Span> = HashMap::new();
        for i in &ext.initial {
            let Some(ji) = motor(self, i.joint, i.joint_span, "servo to hold an initial angle") else { continue };
            match initial_seen.get(i.joint) {
                Some(&first) => {
                    self.duplicate("initial angle of a joint", i.joint, i.joint_span, first);
                    continue;
                }
                None => {
                    initial_seen.insert(i.joint, i.joint_span);
                }
            }
            let Some(j) = joints.get(ji) else { continue };
            if i.angle < j.lower || i.angle > j.upper {
                self.error(
                    code::VALUE,
                    i.angle_span,
                    format!("the initial angle {} of joint `{}` is outside its limits", i.angle, short(i.joint)),
                    "out of range",
                    format!("give an angle within [{}, {}] rad, the joint's <limit>", j.lower, j.upper),
                );
                continue;
            }
            if let Some(m) = merged.as_deref_mut()
                && let Some(&k) = model_joint.get(i.joint)
                && let Some(slot) = m.initial.get_mut(k)
            {
                *slot = i.angle;
            }
        }
        self.count() == before
    }
}

/// The bodies of a robot after welding, and where each original link went.
struct Merged {
    links: Vec<Link>,
    joints: Vec<Joint>,
    root: usize,
    /// For each original link, the original link whose body it belongs to.
    body_of: Vec<usize>,
    /// For each original link, its frame in its body's frame.
    in_body: Vec<Frame>,
    /// For each original link that is a body, its index among the bodies.
    new_index: Vec<Option<usize>>,
    imus: Vec<Imu>,
    pads: Vec<Pad>,
    initial: Vec<f64>,
    /// False when a body has no mass (already reported).
    ok: bool,
}

/// The servo of a joint that no `<rnnc:servo>` covers (see the module documentation).
fn default_servo(effort: f64) -> Servo {
    let kp = effort / DEFAULT_SATURATION;
    Servo { kp, kd: kp / DEFAULT_KD_RATIO, quantum: 0.0, deadband: 0.0, armature: 0.0 }
}

/// For each link, the first joint (in file order) that has it as its child.
fn parent_joints(n: usize, ends: &[Option<(usize, usize)>]) -> Vec<Option<usize>> {
    let mut parents = vec![None; n];
    for (ji, e) in ends.iter().enumerate() {
        if let Some((p, c)) = *e
            && p != c
            && let Some(slot) = parents.get_mut(c)
            && slot.is_none()
        {
            *slot = Some(ji);
        }
    }
    parents
}

/// A pad of a welded link in its body's frame. Pads are boxes aligned with their link, so the
/// weld may only permute the axes (rotations by multiples of 90°); the lowest face is found again
/// in the body's axes. `None` for any other rotation.
fn pad_in_body(f: &Frame, xyz: V3, size: V3) -> Option<(V3, V3)> {
    if f.rot == IDENTITY {
        return Some((add(f.pos, xyz), size));
    }
    let mut new_size = [0.0; 3];
    for (i, row) in f.rot.iter().enumerate() {
        let big: Vec<usize> = (0..3).filter(|&j| row[j].abs() > 1.0 - 1e-9).collect();
        let small = (0..3).filter(|&j| row[j].abs() < 1e-9).count();
        match big.as_slice() {
            [j] if small == 2 => new_size[i] = size[*j],
            _ => return None,
        }
    }
    let centre = f.point([xyz[0], xyz[1], xyz[2] + size[2] / 2.0]);
    Some(([centre[0], centre[1], centre[2] - new_size[2] / 2.0], new_size))
}

/// Which links can be reached from `root` along joints (iteratively, breadth-first).
fn reachable(root: Option<usize>, n: usize, ends: &[Option<(usize, usize)>]) -> Vec<bool> {
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(p, c) in ends.iter().flatten() {
        if let Some(list) = children.get_mut(p) {
            list.push(c);
        }
    }
    let mut seen = vec![false; n];
    let Some(root) = root else { return seen };
    let mut queue = VecDeque::from([root]);
    if let Some(s) = seen.get_mut(root) {
        *s = true;
    }
    while let Some(l) = queue.pop_front() {
        for &c in children.get(l).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(s) = seen.get_mut(c)
                && !*s
            {
                *s = true;
                queue.push_back(c);
            }
        }
    }
    seen
}

/// Free text with its layout normalised: lines of a paragraph joined by spaces, paragraphs (blank
/// line between) by a blank line.
fn paragraphs(text: &str) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut current: Vec<&str> = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.is_empty() {
            if !current.is_empty() {
                out.push(current.join(" "));
                current.clear();
            }
        } else {
            current.push(line);
        }
    }
    if !current.is_empty() {
        out.push(current.join(" "));
    }
    out.join("\n\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn load(text: &str) -> (SourceMap, FileId) {
        let mut map = SourceMap::new();
        let file = map.add("test.urdf", text);
        (map, file)
    }

    fn builtin_model(name: &str) -> RobotModel {
        let (file_name, text) = builtin(name).expect("a builtin robot");
        let mut map = SourceMap::new();
        let file = map.add(file_name, text);
        match parse(&map, file) {
            Ok(m) => m,
            Err(diags) => {
                let shown: Vec<String> = diags.iter().map(|d| crate::diag::render(d, &map, false)).collect();
                panic!("{name} does not parse:\n{}", shown.join("\n"));
            }
        }
    }

    /// The diagnostics of a text that must not parse.
    fn errors(text: &str) -> (SourceMap, Vec<Diag>) {
        let (map, file) = load(text);
        match parse(&map, file) {
            Ok(_) => panic!("parsed, but should not have:\n{text}"),
            Err(d) => (map, d),
        }
    }

    /// The one diagnostic with this code, and the text its primary label marks.
    fn the<'m>(map: &'m SourceMap, diags: &[Diag], code: &str) -> (Diag, &'m str) {
        let found: Vec<&Diag> = diags.iter().filter(|d| d.code == code).collect();
        let [d] = found.as_slice() else { panic!("expected one `{code}` diagnostic, got {diags:#?}") };
        let span = d.primary().expect("a label");
        assert!(d.help.is_some(), "no help: {d:#?}");
        ((*d).clone(), map.snippet(span))
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial>"#;

    /// A valid two-link robot; tests break it by replacing pieces of it.
    fn base() -> String {
        format!(
            r#"<robot name="t" xmlns:rnnc="https://rnnc.dev/urdf">
  <link name="base">{INERTIAL}</link>
  <link name="arm">{INERTIAL}</link>
  <joint name="elbow" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="3"/>
  </joint>
</robot>
"#
        )
    }

    fn with(old: &str, new: &str) -> String {
        let b = base();
        assert!(b.contains(old), "the base robot has no `{old}`");
        b.replacen(old, new, 1)
    }

    // -- the shipped robots ----------------------------------------------------------------

    #[test]
    fn builtins_parse() {
        for name in BUILTIN {
            let m = builtin_model(name);
            assert_eq!(m.name, name);
            assert!(builtin(name).is_some_and(|(file, _)| file == format!("robots/{name}.urdf")));
        }
        assert!(builtin("asimo").is_none());
    }

    fn leg_names(side: &str) -> Vec<String> {
        ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"]
            .iter()
            .map(|j| format!("{side}_{j}"))
            .collect()
    }

    fn motor_names(m: &RobotModel) -> Vec<String> {
        m.motors().map(|(_, j)| j.name.clone()).collect()
    }

    #[test]
    fn hoap1_figures() {
        let m = builtin_model("hoap1");
        assert!(close(m.mass(), 6.0, 1e-9), "mass {}", m.mass());
        assert_eq!(m.motors().count(), 20);
        assert_eq!(m.joints.len(), 20);
        let mut want = leg_names("l");
        want.extend(leg_names("r"));
        for side in ["l", "r"] {
            want.extend(["shoulder_pitch", "shoulder_roll", "arm_yaw", "elbow"].iter().map(|j| format!("{side}_{j}")));
        }
        assert_eq!(motor_names(&m), want);
        assert_eq!(m.links.get(m.root).map(|l| l.name.as_str()), Some("torso"));
        assert_eq!(m.imus.len(), 1);
        assert_eq!(m.imus.first().map(|i| (i.name.as_str(), i.link)), Some(("chest", m.root)));
        assert_eq!(m.pads.len(), 8);
        assert_eq!(m.feet(), vec!["l".to_string(), "r".to_string()]);
        for j in &m.joints {
            assert_eq!((j.effort, j.velocity), (9.0, 5.0), "{}", j.name);
            assert_eq!((j.servo.kp, j.servo.kd, j.servo.quantum, j.servo.deadband), (60.0, 0.6, 0.0, 0.0));
        }
        let origin = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.origin.xyz).expect(n);
        assert!(close(origin("l_knee")[2], -0.1, 1e-12) && close(origin("l_ankle_pitch")[2], -0.1, 1e-12));
        assert!(close(origin("l_hip_yaw")[1] - origin("r_hip_yaw")[1], 0.078, 1e-12));
        // 48 cm from the soles to the top of the head, standing straight.
        let sole = m.pads.iter().map(|p| p.xyz[2]).fold(f64::INFINITY, f64::min)
            + origin("l_knee")[2] * 2.0
            + origin("l_hip_yaw")[2];
        let top = m.links.get(m.root).map_or(0.0, |l| top_of(&l.collisions));
        assert!(close(top - sole, 0.48, 1e-9), "height {}", top - sole);
        // The sole plate is 0.094 x 0.062.
        let (dx, dy) = pad_extent(&m, "l");
        assert!(close(dx, 0.094, 1e-9) && close(dy, 0.062, 1e-9), "sole {dx} x {dy}");
    }

    fn top_of(shapes: &[Shape]) -> f64 {
        shapes
            .iter()
            .map(|s| match s.geometry {
                Geometry::Box { size } => s.origin.xyz[2] + size[2] / 2.0,
                Geometry::Sphere { radius } => s.origin.xyz[2] + radius,
                Geometry::Cylinder { length, .. } => s.origin.xyz[2] + length / 2.0,
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The outer size of one foot's pad layout (x and y).
    fn pad_extent(m: &RobotModel, foot: &str) -> (f64, f64) {
        let pads: Vec<&Pad> = m.pads.iter().filter(|p| p.foot == foot).collect();
        let lo = |k: usize| pads.iter().map(|p| p.xyz[k] - p.size[k] / 2.0).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| pads.iter().map(|p| p.xyz[k] + p.size[k] / 2.0).fold(f64::NEG_INFINITY, f64::max);
        (hi(0) - lo(0), hi(1) - lo(1))
    }

    #[test]
    fn bioloid_figures() {
        let m = builtin_model("bioloid");
        assert_eq!(m.motors().count(), 18);
        let mut want = leg_names("l");
        want.extend(leg_names("r"));
        for side in ["l", "r"] {
            want.extend(["shoulder_pitch", "shoulder_roll", "elbow"].iter().map(|j| format!("{side}_{j}")));
        }
        assert_eq!(motor_names(&m), want);
        assert!(close(m.mass(), 1.7, 1e-9), "mass {}", m.mass());
        let count = (300.0_f64).to_radians() / 1023.0;
        for j in &m.joints {
            assert_eq!((j.effort, j.velocity), (1.5, 6.2), "{}", j.name);
            assert!(close(j.servo.quantum, count, 1e-15) && close(j.servo.deadband, count, 1e-15));
            // The torque saturates at about 0.1 rad of error.
            assert!(close(j.effort / j.servo.kp, 0.1, 1e-12));
            assert!(j.servo.kd > 0.0 && j.servo.kd < 0.05 * j.servo.kp);
            // Inside the AX-12's 300° of travel.
            assert!(j.lower >= -150f64.to_radians() && j.upper <= 150f64.to_radians(), "{}", j.name);
        }
        assert_eq!(m.links.get(m.root).map(|l| l.name.as_str()), Some("torso"));
        assert_eq!(m.imus.first().map(|i| i.name.as_str()), Some("torso"));
        assert_eq!(m.pads.len(), 8);
        let (dx, dy) = pad_extent(&m, "r");
        assert!(close(dx, 0.101, 1e-9) && close(dy, 0.061, 1e-9), "sole {dx} x {dy}");
    }

    #[test]
    fn biped12_figures() {
        let m = builtin_model("biped12");
        assert_eq!(m.motors().count(), 12);
        let mut want = leg_names("l");
        want.extend(leg_names("r"));
        assert_eq!(motor_names(&m), want);
        assert!(close(m.mass(), 1.744, 1e-3), "mass {}", m.mass());
        // The torso box is welded onto the waist: no fixed joint and no `body` link remain.
        assert!(m.joints.iter().all(|j| j.kind == JointKind::Revolute));
        assert_eq!(m.links.len(), 13);
        assert!(m.link("body").is_none());
        let root = m.links.get(m.root).expect("root");
        assert_eq!(root.name, "waist");
        assert!(close(root.mass, 0.916, 1e-12));
        assert!(close(root.com[2], 0.8 * 0.092 / 0.916, 1e-12));
        assert_eq!(
            m.imus.first().map(|i| (i.name.as_str(), i.link, i.origin.xyz)),
            Some(("torso", m.root, [0.0, 0.0, 0.092]))
        );
        let origin = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.origin.xyz).expect(n);
        let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for side in ["l", "r"] {
            assert!(close(len(origin(&format!("{side}_knee"))), 0.110, 1e-12), "thigh");
            assert!(close(len(origin(&format!("{side}_ankle_pitch"))), 0.110, 1e-12), "shank");
        }
        assert!(close(origin("l_hip_yaw")[1] - origin("r_hip_yaw")[1], 0.0705, 1e-12));
        for j in &m.joints {
            assert_eq!((j.effort, j.velocity), (2.0, 10.0), "{}", j.name);
        }
    }

    #[test]
    fn axes_follow_the_convention() {
        for name in BUILTIN {
            let m = builtin_model(name);
            for j in &m.joints {
                let want = if j.name.ends_with("yaw") {
                    [0.0, 0.0, 1.0]
                } else if j.name.ends_with("roll") {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0] // pitch, knee, elbow
                };
                assert_eq!(j.axis, want, "{name}: {}", j.name);
                assert_eq!(j.origin.rpy, [0.0; 3], "{name}: {}", j.name);
            }
            // Left leg, right leg, then the arms.
            let names = motor_names(&m);
            assert!(
                names.iter().take(6).all(|n| n.starts_with("l_"))
                    && names.iter().skip(6).take(6).all(|n| n.starts_with("r_"))
            );
        }
    }

    #[test]
    fn every_link_is_a_plausible_body() {
        for name in BUILTIN {
            let m = builtin_model(name);
            for l in &m.links {
                assert!(l.mass > 0.0, "{name}: {}", l.name);
                let [ixx, iyy, izz, ..] = l.inertia;
                assert!(ixx > 0.0 && iyy > 0.0 && izz > 0.0, "{name}: {}", l.name);
                assert!(physical_inertia(&inertia_matrix(&l.inertia)), "{name}: {}", l.name);
                assert!(!l.visuals.is_empty(), "{name}: {} is not drawn", l.name);
                // A centre of mass within 0.15 m of the link frame.
                assert!(l.com.iter().all(|c| c.abs() < 0.15), "{name}: {}", l.name);
            }
        }
    }

    #[test]
    fn pads_sit_two_millimetres_below_their_sole() {
        for name in BUILTIN {
            let m = builtin_model(name);
            let names: Vec<&str> = m.pads.iter().map(|p| p.name.as_str()).collect();
            let want: Vec<String> =
                ["l", "r"].iter().flat_map(|s| ["fl", "fr", "rl", "rr"].map(|c| format!("{s}_pad_{c}"))).collect();
            assert_eq!(names, want, "{name}");
            for p in &m.pads {
                let link = m.links.get(p.link).expect("pad link");
                assert_eq!(link.name, format!("{}_foot", p.foot), "{name}: {}", p.name);
                assert_eq!(p.size, [0.01, 0.01, 0.004]);
                // The sole is the lowest collision box of the foot.
                let sole = link
                    .collisions
                    .iter()
                    .filter_map(|s| match s.geometry {
                        Geometry::Box { size } => Some((s.origin.xyz, size)),
                        _ => None,
                    })
                    .min_by(|a, b| (a.0[2] - a.1[2] / 2.0).total_cmp(&(b.0[2] - b.1[2] / 2.0)))
                    .expect("a sole box");
                let bottom = sole.0[2] - sole.1[2] / 2.0;
                assert!(close(p.xyz[2], bottom - 0.002, 1e-12), "{name}: {} at {} vs sole {bottom}", p.name, p.xyz[2]);
                // Inside the sole's outline, at its corners.
                for k in 0..2 {
                    let (c, half) = (sole.0[k], sole.1[k] / 2.0);
                    assert!(p.xyz[k] - p.size[k] / 2.0 >= c - half - 1e-12, "{name}: {}", p.name);
                    assert!(p.xyz[k] + p.size[k] / 2.0 <= c + half + 1e-12, "{name}: {}", p.name);
                    assert!(
                        close((p.xyz[k] - c).abs(), half - p.size[k] / 2.0, 1e-12),
                        "{name}: {} not at a corner",
                        p.name
                    );
                }
                let fl = p.name.ends_with("fl") || p.name.ends_with("fr");
                let left = p.name.ends_with("fl") || p.name.ends_with("rl");
                assert_eq!(p.xyz[0] > sole.0[0], fl, "{name}: {}", p.name);
                assert_eq!(p.xyz[1] > sole.0[1], left, "{name}: {}", p.name);
            }
        }
    }

    /// Rotation by `angle` about the unit `axis` (Rodrigues).
    fn axis_angle(axis: V3, angle: f64) -> M3 {
        let (s, c) = angle.sin_cos();
        let [x, y, z] = axis;
        let t = 1.0 - c;
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    }

    /// Every link's frame in the root frame, at the given joint angles.
    fn forward(m: &RobotModel, angles: &[f64]) -> Vec<Frame> {
        let mut frames: Vec<Option<Frame>> = vec![None; m.links.len()];
        frames[m.root] = Some(Frame::IDENTITY);
        for _ in 0..m.links.len() {
            for (j, a) in m.joints.iter().zip(angles) {
                if let (Some(p), None) = (frames[j.parent], frames[j.child]) {
                    let turn = Frame { rot: axis_angle(j.axis, *a), pos: [0.0; 3] };
                    frames[j.child] = Some(p.then(&Frame::of(&j.origin)).then(&turn));
                }
            }
        }
        frames.into_iter().map(|f| f.expect("every link reached")).collect()
    }

    #[test]
    fn initial_posture_stands_on_flat_soles() {
        for name in BUILTIN {
            let m = builtin_model(name);
            assert_eq!(m.initial.len(), m.joints.len());
            let at = |n: &str| m.joint(n).and_then(|i| m.initial.get(i).copied()).expect(n);
            for side in ["l", "r"] {
                let a = -at(&format!("{side}_hip_pitch"));
                assert!((0.2..=0.3).contains(&a), "{name}: crouch {a}");
                assert!(close(at(&format!("{side}_knee")), 2.0 * a, 1e-12));
                assert!(close(at(&format!("{side}_ankle_pitch")), -a, 1e-12));
            }
            for (j, a) in m.joints.iter().zip(&m.initial) {
                assert!(j.lower <= *a && *a <= j.upper, "{name}: {}", j.name);
            }
            let frames = forward(&m, &m.initial);
            // Both feet level and all eight pads at one height.
            for p in &m.pads {
                let f = frames[p.link];
                for (r, e) in f.rot.iter().flatten().zip(IDENTITY.iter().flatten()) {
                    assert!(close(*r, *e, 1e-12), "{name}: {} is tilted", p.name);
                }
            }
            let pads: Vec<V3> = m.pads.iter().map(|p| frames[p.link].point(p.xyz)).collect();
            let ground = pads.first().expect("pads")[2];
            assert!(pads.iter().all(|p| close(p[2], ground, 1e-12)), "{name}: pads not level");
            // The centre of mass is above the support rectangle, with a margin.
            let mass = m.mass();
            let com = m
                .links
                .iter()
                .zip(&frames)
                .fold([0.0; 3], |acc, (l, f)| add(acc, f.point(l.com).map(|c| c * l.mass / mass)));
            let (lo_x, hi_x) =
                pads.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
            let (lo_y, hi_y) =
                pads.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
            assert!(com[0] > lo_x + 0.01 && com[0] < hi_x - 0.01, "{name}: com x {} outside [{lo_x}, {hi_x}]", com[0]);
            assert!(com[1].abs() < 1e-9 && lo_y < -0.02 && hi_y > 0.02, "{name}: com y {}", com[1]);
            println!(
                "{name}: root frame {:.4} m above the ground; com {:.4} above the ground, x {:.4}",
                -ground,
                com[2] - ground,
                com[0]
            );
        }
    }

    #[test]
    fn only_neighbours_touch_in_the_initial_posture() {
        // Collision boxes of links that no joint connects stay apart (checked with their world
        // bounding boxes, which over-approximate), so a simulation that ignores contacts between
        // a joint's two links sees no self-contact at rest.
        for name in BUILTIN {
            let m = builtin_model(name);
            let frames = forward(&m, &m.initial);
            let boxes: Vec<(usize, V3, V3)> = m
                .links
                .iter()
                .enumerate()
                .flat_map(|(l, link)| {
                    let f = frames[l];
                    link.collisions.iter().filter_map(move |s| {
                        let Geometry::Box { size } = s.geometry else { return None };
                        let g = f.then(&Frame::of(&s.origin));
                        let half = [0, 1, 2].map(|i| (0..3).map(|j| g.rot[i][j].abs() * size[j] / 2.0).sum::<f64>());
                        Some((l, sub(g.pos, half), add(g.pos, half)))
                    })
                })
                .collect();
            let joined = |a: usize, b: usize| {
                m.joints.iter().any(|j| (j.parent, j.child) == (a, b) || (j.parent, j.child) == (b, a))
            };
            for (i, (la, lo_a, hi_a)) in boxes.iter().enumerate() {
                for (lb, lo_b, hi_b) in boxes.iter().skip(i + 1) {
                    if la == lb || joined(*la, *lb) {
                        continue;
                    }
                    let overlap = (0..3).all(|k| lo_a[k] < hi_b[k] - 1e-9 && lo_b[k] < hi_a[k] - 1e-9);
                    assert!(!overlap, "{name}: {} and {} overlap", m.links[*la].name, m.links[*lb].name);
                }
            }
        }
    }

    // -- merging fixed joints ----------------------------------------------------------------

    const WELDED: &str = r#"<robot name="w" xmlns:rnnc="https://rnnc.dev/urdf">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.02" izz="0.03"/></inertial></link>
  <link name="plate">
    <inertial><origin xyz="0 0 0.1"/><mass value="3"/><inertia ixx="0.004" iyy="0.004" izz="0.004"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
  </link>
  <link name="marker"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="base"/><child link="plate"/><origin xyz="0.2 0 0" rpy="WELD_RPY"/></joint>
  <joint name="mark" type="fixed"><parent link="plate"/><child link="marker"/><origin xyz="0 0 0.3"/></joint>
  <joint name="j" type="revolute"><parent link="marker"/><child link="arm"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 2 0"/><limit lower="-1" upper="1" effort="2" velocity="3"/></joint>
  <rnnc:pad name="p" foot="f" link="plate" xyz="0.01 0.02 -0.03" size="0.01 0.02 0.004"/>
  <rnnc:imu name="i" link="marker"><origin xyz="0 0 0.05"/></rnnc:imu>
</robot>"#;

    #[test]
    fn fixed_joints_merge_mass_com_and_inertia() {
        let text = WELDED.replace("WELD_RPY", "0 0 0");
        let (map, file) = load(&text);
        let m = parse(&map, file).expect("parses");
        // base + plate (+ the massless marker) are one body; arm is the other.
        assert_eq!(m.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "arm"]);
        assert!(close(m.mass(), 5.0, 1e-12));
        let b = m.links.first().expect("base");
        assert!(close(b.mass, 4.0, 1e-12));
        // Hand-computed: com = (1·(0,0,0) + 3·(0.2,0,0.1)) / 4.
        assert!(close(b.com[0], 0.15, 1e-12) && close(b.com[1], 0.0, 1e-12) && close(b.com[2], 0.075, 1e-12));
        // Parallel axes: base d = (-0.15, 0, -0.075), plate d = (0.05, 0, 0.025).
        let want = [0.0215, 0.0615, 0.064, 0.0, -0.015, 0.0];
        for (got, want) in b.inertia.iter().zip(want) {
            assert!(close(*got, want, 1e-12), "inertia {:?}", b.inertia);
        }
        let j = m.joints.first().expect("joint");
        assert_eq!((j.parent, j.child, j.name.as_str()), (0, 1, "j"));
        assert!(close(j.origin.xyz[0], 0.2, 1e-12) && close(j.origin.xyz[2], 0.8, 1e-12));
        assert_eq!(j.axis, [0.0, 1.0, 0.0]);
        let p = m.pads.first().expect("pad");
        assert_eq!(p.link, 0);
        assert!(close(p.xyz[0], 0.21, 1e-12) && close(p.xyz[1], 0.02, 1e-12) && close(p.xyz[2], -0.03, 1e-12));
        let i = m.imus.first().expect("imu");
        assert_eq!(i.link, 0);
        assert!(close(i.origin.xyz[0], 0.2, 1e-12) && close(i.origin.xyz[2], 0.35, 1e-12));
        let s = b.collisions.first().expect("shape");
        assert!(close(s.origin.xyz[0], 0.2, 1e-12) && close(s.origin.xyz[2], 0.1, 1e-12));
        assert_eq!(b.visuals, b.collisions);
    }

    #[test]
    fn rotated_welds_turn_shapes_and_pads() {
        let quarter = std::f64::consts::FRAC_PI_2;
        let text = WELDED.replace("WELD_RPY", &format!("0 0 {quarter}"));
        let (map, file) = load(&text);
        let m = parse(&map, file).expect("parses");
        let b = m.links.first().expect("base");
        // The plate's centre of mass (0, 0, 0.1) is on the turning axis: unchanged, so the
        // combined one is too; its x and y moments swap (equal here).
        assert!(close(b.com[0], 0.15, 1e-12) && close(b.com[2], 0.075, 1e-12));
        // The pad's x (0.01) becomes y, its y (0.02) becomes -x; its size swaps x and y.
        let p = m.pads.first().expect("pad");
        assert!(close(p.xyz[0], 0.2 - 0.02, 1e-12) && close(p.xyz[1], 0.01, 1e-12) && close(p.xyz[2], -0.03, 1e-12));
        assert!(close(p.size[0], 0.02, 1e-12) && close(p.size[1], 0.01, 1e-12) && close(p.size[2], 0.004, 1e-12));
        let s = b.collisions.first().expect("shape");
        assert!(close(s.origin.rpy[2], quarter, 1e-12));
        // At 45° a pad cannot stay a box aligned with its body.
        let text = WELDED.replace("WELD_RPY", "0 0 0.785398");
        let (map, d) = errors(&text);
        let (_, marked) = the(&map, &d, code::UNSUPPORTED);
        assert!(marked.starts_with("<rnnc:pad name=\"p\""));
    }

    #[test]
    fn rpy_round_trips() {
        for rpy in [[0.1, 0.2, 0.3], [-2.0, 1.2, 3.0], [3.1, -1.5, -0.4], [0.0, std::f64::consts::FRAC_PI_2, 0.7]] {
            let back = rotation(rpy_of(&rotation(rpy)));
            for (a, b) in back.iter().flatten().zip(rotation(rpy).iter().flatten()) {
                assert!(close(*a, *b, 1e-9), "{rpy:?}");
            }
        }
    }

    // -- defaults -----------------------------------------------------------------------------

    #[test]
    fn default_and_overridden_servos() {
        let (map, file) = load(&base());
        let m = parse(&map, file).expect("parses");
        let s = m.joints.first().expect("joint").servo;
        assert_eq!((s.kp, s.kd, s.quantum, s.deadband), (2.0 / 0.2, 2.0 / 0.2 / 50.0, 0.0, 0.0));
        assert_eq!(m.initial, vec![0.0]);
        assert_eq!(m.provenance.text, "");

        let text = with(
            "</robot>",
            r#"<link name="hand">INERTIAL</link>
  <joint name="wrist" type="continuous"><parent link="arm"/><child link="hand"/><limit effort="4" velocity="1"/></joint>
  <rnnc:servo joint="*" kp="5" quantum="0.01"/>
  <rnnc:servo joint="elbow" kd="0.3" armature="0.002"/>
  <rnnc:initial joint="elbow" angle="-0.5"/>
  <rnnc:provenance>
    First line,
    second line.

    Another paragraph.
  </rnnc:provenance>
</robot>"#,
        )
        .replace("INERTIAL", INERTIAL);
        let (map, file) = load(&text);
        let m = parse(&map, file).expect("parses");
        let servo = |n: &str| m.joint(n).and_then(|i| m.joints.get(i)).map(|j| j.servo).expect(n);
        assert_eq!(servo("elbow"), Servo { kp: 5.0, kd: 0.3, quantum: 0.01, deadband: 0.0, armature: 0.002 });
        assert_eq!(servo("wrist"), Servo { kp: 5.0, kd: 0.1, quantum: 0.01, deadband: 0.0, armature: 0.0 });
        let wrist = m.joint("wrist").and_then(|i| m.joints.get(i)).expect("wrist");
        assert_eq!((wrist.lower, wrist.upper), (f64::NEG_INFINITY, f64::INFINITY));
        assert_eq!(wrist.axis, [1.0, 0.0, 0.0]);
        assert_eq!(m.initial, vec![-0.5, 0.0]);
        assert_eq!(m.provenance.text, "First line, second line.\n\nAnother paragraph.");
    }

    // -- errors: each one names the right place -------------------------------------------

    #[test]
    fn xml_syntax_errors_point_at_their_position() {
        let (map, d) = errors("<robot name=\"t\">\n  <link name=\"a\">\n</robot>\n");
        let (diag, _) = the(&map, &d, code::XML);
        let span = diag.primary().expect("span");
        assert_eq!(map.line_col(0, span.start).0, 3, "{diag:#?}");
        assert!(diag.message.starts_with("XML syntax error"));
        assert!(!diag.message.contains(" at 3:"), "{}", diag.message);

        let (map, d) = errors("<robot name=\"t\"><rnnc:pad/></robot>");
        let (diag, _) = the(&map, &d, code::XML);
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("xmlns:rnnc=\"https://rnnc.dev/urdf\"")));

        let (map, d) = errors("");
        the(&map, &d, code::XML);
        let (map, d) = errors("<!DOCTYPE robot><robot name=\"t\"/>");
        the(&map, &d, code::XML);
        // A multi-byte character before the error: the span stays on character boundaries.
        let (map, d) = errors("<robot name=\"ü\">\n <é></robot>");
        let (diag, _) = the(&map, &d, code::XML);
        let text = &map.get(0).text;
        let span = diag.primary().expect("span");
        assert!(text.is_char_boundary(span.start) && text.is_char_boundary(span.end));
    }

    #[test]
    fn unsupported_features() {
        let (map, d) = errors(&with(
            "<link name=\"arm\">",
            "<link name=\"arm\"><visual><geometry><mesh filename=\"arm.stl\"/></geometry></visual>",
        ));
        let (diag, marked) = the(&map, &d, code::UNSUPPORTED);
        assert_eq!(marked, "<mesh filename=\"arm.stl\"/>");
        assert!(diag.message.contains("mesh") && diag.help.as_deref().is_some_and(|h| h.contains("<box")));

        let (map, d) = errors(&with("type=\"revolute\"", "type=\"prismatic\""));
        let (_, marked) = the(&map, &d, code::UNSUPPORTED);
        assert_eq!(marked, "type=\"prismatic\"");
        // The unsupported joint still connects its links: no "two roots" on top.
        assert_eq!(d.len(), 1, "{d:#?}");

        let (map, d) = errors(&with(
            "<robot name=\"t\"",
            "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=\"t\"><xacro:property name=\"pi\" value=\"3.14\"/></robot><robot",
        ));
        assert!(d.iter().any(|x| x.code == code::XML || x.code == code::UNSUPPORTED));
        let (map2, d2) =
            errors("<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=\"t\"><xacro:macro name=\"m\"/></robot>");
        let (_, marked) = the(&map2, &d2, code::UNSUPPORTED);
        assert_eq!(marked, "<xacro:macro name=\"m\"/>");
        drop(map);
    }

    #[test]
    fn unknown_links_suggest_close_names() {
        let (map, d) = errors(&with("<parent link=\"base\"/>", "<parent link=\"bsae\"/>"));
        let (diag, marked) = the(&map, &d, code::UNKNOWN_NAME);
        assert_eq!(marked, "link=\"bsae\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("`base`")), "{diag:#?}");

        let (map, d) = errors(&with("</robot>", "<rnnc:imu name=\"i\" link=\"zzz\"/></robot>"));
        let (diag, marked) = the(&map, &d, code::UNKNOWN_NAME);
        assert_eq!(marked, "link=\"zzz\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("`arm`") && h.contains("`base`")), "{diag:#?}");

        let (map, d) = errors(&with(
            "</robot>",
            "<rnnc:pad name=\"p\" foot=\"l\" link=\"amr\" xyz=\"0 0 0\" size=\"0.01 0.01 0.004\"/></robot>",
        ));
        let (_, marked) = the(&map, &d, code::UNKNOWN_NAME);
        assert_eq!(marked, "link=\"amr\"");

        let (map, d) = errors(&with("</robot>", "<rnnc:servo joint=\"elbo\" kp=\"1\"/></robot>"));
        let (diag, marked) = the(&map, &d, code::UNKNOWN_NAME);
        assert_eq!(marked, "joint=\"elbo\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("`elbow`")));
    }

    #[test]
    fn bodies_need_mass() {
        let (map, d) = errors(&with(&format!("<link name=\"arm\">{INERTIAL}</link>"), "<link name=\"arm\"></link>"));
        let (diag, marked) = the(&map, &d, code::MASS);
        assert_eq!(marked, "<link name=\"arm\">");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("fixed joint")));

        let (map, d) = errors(&with("<mass value=\"1\"/>", "<mass value=\"0\"/>"));
        let (_, marked) = the(&map, &d, code::MASS);
        assert_eq!(marked, "<link name=\"base\">");

        let (map, d) = errors(&with("<mass value=\"1\"/>", "<mass value=\"-1\"/>"));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "value=\"-1\"");

        let (map, d) =
            errors(&with("ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\"", "ixx=\"0.01\" iyy=\"0.01\" izz=\"0.05\""));
        let (_, marked) = the(&map, &d, code::MASS);
        assert_eq!(marked, "<inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.05\"/>");

        // A massless link welded to one with mass is fine.
        let text = with(
            "</robot>",
            "<link name=\"tip\"/><joint name=\"w\" type=\"fixed\"><parent link=\"arm\"/><child link=\"tip\"/></joint></robot>",
        );
        let (map, file) = load(&text);
        assert!(parse(&map, file).is_ok());
    }

    #[test]
    fn bad_numbers_point_at_the_attribute() {
        let (map, d) =
            errors(&with("<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/>", "<origin xyz=\"0 0 abc\" rpy=\"0 0 0\"/>"));
        let (_, marked) = the(&map, &d, code::NUMBER);
        assert_eq!(marked, "xyz=\"0 0 abc\"");

        let (map, d) = errors(&with("rpy=\"0 0 0\"", "rpy=\"0 0\""));
        let (diag, marked) = the(&map, &d, code::NUMBER);
        assert_eq!(marked, "rpy=\"0 0\"");
        assert!(diag.message.contains("found 2"));

        for bad in ["inf", "NaN", "1e999", "-infinity"] {
            let (map, d) = errors(&with("effort=\"2\"", &format!("effort=\"{bad}\"")));
            let (_, marked) = the(&map, &d, code::NUMBER);
            assert_eq!(marked, format!("effort=\"{bad}\""));
        }

        let (map, d) = errors(&with("upper=\"1\"", "upper=\"${pi/2}\""));
        let (diag, _) = the(&map, &d, code::NUMBER);
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("xacro")));
    }

    #[test]
    fn joint_values_are_checked() {
        let (map, d) = errors(&with("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 0\"/>"));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "xyz=\"0 0 0\"");

        let (map, d) = errors(&with("lower=\"-1\" upper=\"1\"", "lower=\"1\" upper=\"-1\""));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "<limit lower=\"1\" upper=\"-1\" effort=\"2\" velocity=\"3\"/>");

        let (map, d) = errors(&with("effort=\"2\"", "effort=\"0\""));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "effort=\"0\"");

        let (map, d) = errors(&with("velocity=\"3\"", "velocity=\"-3\""));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "velocity=\"-3\"");

        let (map, d) = errors(&with("<limit lower=\"-1\" upper=\"1\" effort=\"2\" velocity=\"3\"/>", ""));
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<joint name=\"elbow\" type=\"revolute\">");

        let (map, d) = errors(&with("</robot>", "<rnnc:servo joint=\"*\" armature=\"-0.001\"/></robot>"));
        let (diag, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "armature=\"-0.001\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("kg·m²")));

        let (map, d) = errors(&with("type=\"revolute\"", "type=\"hinge\""));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "type=\"hinge\"");

        let (map, d) = errors(&with("</robot>", "<rnnc:initial joint=\"elbow\" angle=\"5\"/></robot>"));
        let (diag, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "angle=\"5\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("[-1, 1]")));
    }

    #[test]
    fn duplicates_are_reported_at_the_second() {
        let text = with("<link name=\"arm\">", &format!("<link name=\"arm\">{INERTIAL}</link>\n  <link name=\"arm\">"));
        let (map, d) = errors(&text);
        assert_eq!(d.len(), 1, "{d:#?}");
        let (diag, marked) = the(&map, &d, code::DUPLICATE);
        assert_eq!(marked, "name=\"arm\"");
        let spans: Vec<Span> = diag.labels.iter().map(|l| l.span).collect();
        assert!(spans.len() == 2 && spans[0].start > spans[1].start, "{diag:#?}");

        let (map, d) = errors(&with("</robot>", "<rnnc:servo joint=\"*\"/><rnnc:servo joint=\"*\" kp=\"1\"/></robot>"));
        the(&map, &d, code::DUPLICATE);

        let (map, d) = errors(&with("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 1 0\"/><axis xyz=\"1 0 0\"/>"));
        let (_, marked) = the(&map, &d, code::DUPLICATE);
        assert_eq!(marked, "<axis xyz=\"1 0 0\"/>");
    }

    #[test]
    fn the_links_must_form_one_tree() {
        // Two roots.
        let (map, d) = errors(&with("</robot>", &format!("<link name=\"loose\">{INERTIAL}</link></robot>")));
        let (diag, marked) = the(&map, &d, code::TREE);
        assert_eq!(marked, "<link name=\"base\">");
        assert_eq!(diag.labels.get(1).map(|l| map.snippet(l.span)), Some("<link name=\"loose\">"));

        // Two parents.
        let second =
            "<joint name=\"again\" type=\"fixed\"><parent link=\"base\"/><child link=\"arm\"/></joint></robot>";
        let (map, d) = errors(&with("</robot>", second));
        let (diag, marked) = the(&map, &d, code::TREE);
        assert_eq!(marked, "link=\"arm\"");
        assert!(diag.labels.first().is_some_and(|l| l.span.start > map.get(0).text.find("again").unwrap_or(0)));

        // A cycle beside the tree.
        let cycle = format!(
            "<link name=\"x\">{INERTIAL}</link><link name=\"y\">{INERTIAL}</link>
  <joint name=\"xy\" type=\"fixed\"><parent link=\"x\"/><child link=\"y\"/></joint>
  <joint name=\"yx\" type=\"fixed\"><parent link=\"y\"/><child link=\"x\"/></joint></robot>"
        );
        let (map, d) = errors(&with("</robot>", &cycle));
        let (diag, _) = the(&map, &d, code::TREE);
        assert!(diag.message.contains("`xy`") && diag.message.contains("`yx`"), "{diag:#?}");
        assert_eq!(diag.labels.len(), 2);

        // A joint attaching a link to itself.
        let (map, d) = errors(&with("<child link=\"arm\"/>", "<child link=\"base\"/>"));
        assert!(d.iter().any(|x| x.code == code::TREE), "{d:#?}");
        drop(map);
    }

    #[test]
    fn rnnc_elements_are_checked() {
        let (map, d) = errors(&with("</robot>", "<rnnc:pedal name=\"x\"/></robot>"));
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<rnnc:pedal name=\"x\"/>");

        let (map, d) = errors(&with("</robot>", "<rnnc:servo joint=\"*\" Kp=\"3\"/></robot>"));
        let (diag, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "Kp=\"3\"");
        assert!(diag.help.as_deref().is_some_and(|h| h.contains("`kp`")));

        let (map, d) = errors(&with(
            "</robot>",
            "<rnnc:pad name=\"p\" foot=\"l\" link=\"arm\" xyz=\"0 0 0\" size=\"0 0.01 0.004\"/></robot>",
        ));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "size=\"0 0.01 0.004\"");

        let (map, d) = errors(&with("</robot>", "<rnnc:servo joint=\"*\" kd=\"-1\"/></robot>"));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "kd=\"-1\"");

        let fixed =
            "<link name=\"tip\"/><joint name=\"w\" type=\"fixed\"><parent link=\"arm\"/><child link=\"tip\"/></joint>";
        let (map, d) = errors(&with("</robot>", &format!("{fixed}<rnnc:initial joint=\"w\" angle=\"0\"/></robot>")));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "joint=\"w\"");

        let (map, d) = errors(
            &with(
                "<robot name=\"t\" xmlns:rnnc=\"https://rnnc.dev/urdf\">",
                "<robot name=\"t\" xmlns:rnnc=\"https://rnnc.dev/urdf/\">",
            )
            .replace("</robot>", "<rnnc:imu name=\"i\" link=\"base\"/></robot>"),
        );
        the(&map, &d, code::STRUCTURE);
    }

    #[test]
    fn structure_errors() {
        let (map, d) = errors("<robt name=\"t\"/>");
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<robt name=\"t\"/>");

        let (map, d) = errors("<robot name=\"t\"></robot>");
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<robot name=\"t\">");

        let (map, d) =
            errors(&with("<link name=\"arm\">", "<link name=\"arm\"><collision><origin xyz=\"0 0 0\"/></collision>"));
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<collision>");

        let (map, d) = errors(&with(
            "<link name=\"arm\">",
            "<link name=\"arm\"><collision><geometry><box size=\"1 1 -1\"/></geometry></collision>",
        ));
        let (_, marked) = the(&map, &d, code::VALUE);
        assert_eq!(marked, "size=\"1 1 -1\"");

        let (map, d) = errors(&with(
            "<link name=\"arm\">",
            "<link name=\"arm\"><collision><geometry><cylinder radius=\"0.1\"/></geometry></collision>",
        ));
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<cylinder radius=\"0.1\"/>");

        // A '>' inside an attribute value does not end the start tag.
        let (map, d) = errors(&with("<link name=\"arm\">", "<link name=\"arm\" note=\"a > b\"><collision/>"));
        let (_, marked) = the(&map, &d, code::STRUCTURE);
        assert_eq!(marked, "<collision/>");
        drop(map);
    }

    #[test]
    fn all_errors_are_collected() {
        let text = with("type=\"revolute\"", "type=\"planar\"")
            .replace("<origin xyz=\"0 0 0.1\"", "<origin xyz=\"0 0 x\"")
            .replace(
                "<link name=\"arm\">",
                "<link name=\"arm\"><visual><geometry><mesh filename=\"m.dae\"/></geometry></visual>",
            );
        let (_, d) = errors(&text);
        let codes: Vec<&str> = d.iter().map(|x| x.code).collect();
        assert!(
            codes.iter().filter(|c| **c == code::UNSUPPORTED).count() == 2 && codes.contains(&code::NUMBER),
            "{codes:?}"
        );

        // Thousands of errors are cut at MAX_DIAGS plus one summary.
        let many: String =
            (0..5000).map(|i| format!("<link name=\"l{i}\"><inertial><mass value=\"x\"/></inertial></link>")).collect();
        let (_, d) = errors(&format!("<robot name=\"t\">{many}</robot>"));
        assert_eq!(d.len(), MAX_DIAGS + 1);
        assert_eq!(d.last().map(|x| x.code), Some(code::TOO_MANY));
    }

    #[test]
    fn large_robots_are_read_in_linear_time() {
        // 20000 links in one chain, each with a servo and an initial angle, plus 20000 welded
        // markers: quadratic work would take minutes here.
        let n = 20_000;
        let mut t = String::from("<robot name=\"big\" xmlns:rnnc=\"https://rnnc.dev/urdf\">");
        for i in 0..n {
            t += &format!("<link name=\"l{i}\">{INERTIAL}</link><link name=\"m{i}\"/>");
            t += &format!("<joint name=\"w{i}\" type=\"fixed\"><parent link=\"l{i}\"/><child link=\"m{i}\"/></joint>");
            if i > 0 {
                let p = i - 1;
                t += &format!(
                    "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"m{p}\"/><child link=\"l{i}\"/>\
                     <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\
                     <rnnc:servo joint=\"j{i}\" kp=\"3\"/><rnnc:initial joint=\"j{i}\" angle=\"0.5\"/>"
                );
            }
        }
        t += "</robot>";
        let start = std::time::Instant::now();
        let (map, file) = load(&t);
        let m = parse(&map, file).expect("parses");
        assert_eq!((m.links.len(), m.joints.len()), (n, n - 1));
        assert!(m.initial.iter().all(|&a| a == 0.5) && m.joints.iter().all(|j| j.servo.kp == 3.0));
        assert!(start.elapsed().as_secs() < 20, "took {:?}", start.elapsed());
    }

    #[test]
    fn deep_nesting_does_not_overflow() {
        let n = 100_000;
        let text = format!("<robot name=\"t\">{}{}</robot>", "<link>".repeat(n), "</link>".repeat(n));
        let (map, file) = load(&text);
        assert!(parse(&map, file).is_err());
    }

    /// Every diagnostic's spans lie inside the text, on character boundaries.
    fn check_any(text: &str) {
        let (map, file) = load(text);
        if let Err(d) = parse(&map, file) {
            assert!(!d.is_empty());
            crate::fuzz::assert_spans_inside(&map, &d);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,400}") {
            check_any(&text);
        }

        #[test]
        fn random_markup_never_panics(text in "[<>/=\" a-z0-9.:\\-\n]{0,300}") {
            check_any(&format!("<robot name=\"r\" xmlns:rnnc=\"https://rnnc.dev/urdf\">{text}</robot>"));
        }

        #[test]
        fn mangled_robots_never_panic(
            which in 0usize..3,
            edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..40, 0u8..4, "[<>/=\"' a-z0-9.\\-é]{0,8}"), 1..6),
        ) {
            let (_, text) = builtin(BUILTIN[which]).expect("builtin");
            let mut t = text.to_string();
            for (at, len, kind, insert) in edits {
                crate::fuzz::damage(&mut t, at, len, kind, &insert);
            }
            check_any(&t);
        }
    }
}
