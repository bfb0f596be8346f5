//! Welding: links joined by fixed joints become one body. Masses add, centres of mass average,
//! inertias combine by the parallel-axis theorem, and shapes, joints, pads and IMUs of a welded
//! link are re-expressed in its body's frame.

use super::code;
use super::inertia::{MassProps, combine, inertia_vector, rotate_inertia};
use super::raw::{RawJoint, RawKind, RawLink};
use super::report::{Report, list, short};
use super::tree::parent_joints;
use super::{DEFAULT_KD_RATIO, DEFAULT_SATURATION};
use crate::robot::model::{Imu, Joint, JointKind, Link, Pad, Pose, Servo, Shape};
use nalgebra::{IsometryMatrix3, Point3, Rotation3, Translation3, Vector3};
use std::collections::VecDeque;

/// Where a link sits in its body: a point `v` of the link is `rotation * v + translation` in the
/// body. The rotation is kept as a matrix, which inertias and the pad check need.
pub(super) type Frame = IsometryMatrix3<f64>;

/// The frame a URDF origin describes.
pub(super) fn frame_of(p: &Pose) -> Frame {
    let [roll, pitch, yaw] = p.rpy;
    Frame::from_parts(Translation3::from(p.xyz), Rotation3::from_euler_angles(roll, pitch, yaw))
}

/// A pose given in frame `f`, re-expressed in the frame `f` is given in. Without a rotation the
/// angles are kept exactly as written (a round trip through a matrix would perturb them in the
/// last bits).
pub(super) fn pose_in(f: &Frame, p: &Pose) -> Pose {
    if f.rotation == Rotation3::identity() {
        Pose { xyz: (f.translation.vector + Vector3::from(p.xyz)).into(), rpy: p.rpy }
    } else {
        let g = f * frame_of(p);
        let (roll, pitch, yaw) = g.rotation.euler_angles();
        Pose { xyz: g.translation.vector.into(), rpy: [roll, pitch, yaw] }
    }
}

/// Welds fixed children into their parents: the bodies (links with mass), the revolute joints
/// between them, and where each original link sits in its body. A massless body is reported
/// and clears `ok`.
pub(super) fn merge(
    report: &mut Report,
    links: &[RawLink],
    joints: &[RawJoint],
    ends: &[Option<(usize, usize)>],
) -> Option<Merged> {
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
    let mut in_body: Vec<Frame> = vec![Frame::identity(); n];
    let mut queue = VecDeque::from([root]);
    while let Some(p) = queue.pop_front() {
        let pb = body_of.get(p).copied().unwrap_or(p);
        let pf = in_body.get(p).copied().unwrap_or_else(Frame::identity);
        for &ji in children.get(p).map(Vec::as_slice).unwrap_or(&[]) {
            let (Some(j), Some(Some((_, c)))) = (joints.get(ji), ends.get(ji)) else { continue };
            if j.kind == Some(RawKind::Fixed)
                && let (Some(b), Some(f)) = (body_of.get_mut(*c), in_body.get_mut(*c))
            {
                *b = pb;
                *f = pf * frame_of(&j.origin);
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
            let f = in_body.get(l).copied().unwrap_or_else(Frame::identity);
            if l != b {
                welded.push(raw.name);
            }
            parts.push(MassProps {
                mass: raw.props.mass,
                com: f.transform_point(&raw.props.com.into()).coords,
                inertia: rotate_inertia(&f.rotation, &raw.props.inertia),
            });
            collisions
                .extend(raw.collisions.iter().map(|s| Shape { origin: pose_in(&f, &s.origin), geometry: s.geometry }));
            visuals.extend(raw.visuals.iter().map(|s| Shape { origin: pose_in(&f, &s.origin), geometry: s.geometry }));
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
            report.error(
                code::MASS,
                body.tag,
                format!("link `{}` has no mass{with}", short(body.name)),
                "no <inertial> with a positive <mass>",
                "give it an <inertial> with a positive <mass> and an <inertia>, or weld it to a neighbour with a \
                 fixed joint so that the two move as one body"
                    .to_string(),
            );
        } else if props.inertia.diagonal().iter().any(|&i| i <= 0.0) {
            ok = false;
            report.error(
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
            com: props.com.into(),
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
        let pf = in_body.get(p).copied().unwrap_or_else(Frame::identity);
        let parent = body_of.get(p).and_then(|&b| new_index.get(b).copied().flatten());
        let (Some(parent), Some(child)) = (parent, new_index.get(c).copied().flatten()) else { continue };
        out_joints.push(Joint {
            name: j.name.to_string(),
            kind: JointKind::Revolute,
            parent,
            child,
            origin: pose_in(&pf, &j.origin),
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

/// The bodies of a robot after welding, and where each original link went.
pub(super) struct Merged {
    pub(super) links: Vec<Link>,
    pub(super) joints: Vec<Joint>,
    pub(super) root: usize,
    /// For each original link, the original link whose body it belongs to.
    pub(super) body_of: Vec<usize>,
    /// For each original link, its frame in its body's frame.
    pub(super) in_body: Vec<Frame>,
    /// For each original link that is a body, its index among the bodies.
    pub(super) new_index: Vec<Option<usize>>,
    pub(super) imus: Vec<Imu>,
    pub(super) pads: Vec<Pad>,
    pub(super) initial: Vec<f64>,
    /// False when a body has no mass (already reported).
    pub(super) ok: bool,
}

/// The servo of a joint that no `<rnnc:servo>` covers (see the module documentation).
pub(super) fn default_servo(effort: f64) -> Servo {
    let kp = effort / DEFAULT_SATURATION;
    Servo { kp, kd: kp / DEFAULT_KD_RATIO, quantum: 0.0, deadband: 0.0, armature: 0.0 }
}

/// A pad of a welded link in its body's frame. Pads are boxes aligned with their link, so the
/// weld may only permute the axes (rotations by multiples of 90°); the lowest face is found again
/// in the body's axes. `None` for any other rotation.
pub(super) fn pad_in_body(f: &Frame, xyz: [f64; 3], size: [f64; 3]) -> Option<([f64; 3], [f64; 3])> {
    if f.rotation == Rotation3::identity() {
        return Some(((f.translation.vector + Vector3::from(xyz)).into(), size));
    }
    let mut new_size = [0.0; 3];
    for (i, slot) in new_size.iter_mut().enumerate() {
        let row = f.rotation.matrix().row(i);
        let big: Vec<usize> = (0..3).filter(|&j| row[j].abs() > 1.0 - 1e-9).collect();
        let small = (0..3).filter(|&j| row[j].abs() < 1e-9).count();
        match big.as_slice() {
            [j] if small == 2 => *slot = size[*j],
            _ => return None,
        }
    }
    let centre = f.transform_point(&Point3::new(xyz[0], xyz[1], xyz[2] + size[2] / 2.0));
    Some(([centre.x, centre.y, centre.z - new_size[2] / 2.0], new_size))
}
