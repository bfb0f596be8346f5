//! The rnnc extension elements (`<rnnc:pad>`, `<rnnc:imu>`, `<rnnc:servo>`, `<rnnc:initial>`,
//! `<rnnc:physics>`, `<rnnc:provenance>`): read from the XML, then resolved against the welded
//! bodies and the motors.

use super::raw::{Ext, RawImu, RawInitial, RawJoint, RawKind, RawLink, RawPad, RawServo};
use super::report::{Report, close_names, list, short};
use super::weld::{Merged, default_servo, pad_in_body, pose_in};
use super::xml::Reader;
use super::{DEFAULT_KD_RATIO, code};
use crate::robot::model::{Imu, Pad, Servo, ServoModel};
use crate::source::Span;
use roxmltree::Node;
use std::collections::HashMap;

/// The attributes each rnnc element takes (others are typos worth reporting).
fn ext_attributes(element: &str) -> &'static [&'static str] {
    match element {
        "pad" => &["name", "foot", "link", "xyz", "size"],
        "imu" => &["name", "link"],
        "servo" => &["joint", "kp", "kd", "quantum", "deadband", "armature"],
        "initial" => &["joint", "angle"],
        "physics" => &["solver_iterations", "servo"],
        _ => &[],
    }
}

impl<'t> Reader<'t> {
    /// One rnnc extension element.
    pub(super) fn ext_element<'a>(&mut self, n: &Node<'a, 't>, ext: &mut Ext<'a>) {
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
                let servo = n.attribute("servo");
                // The iterations are optional once a servo model is named.
                if (servo.is_none() || n.attribute("solver_iterations").is_some())
                    && let Some(v) = self.req_num(n, "solver_iterations", help)
                {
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
                if let Some(name) = servo {
                    match name.trim().parse::<ServoModel>() {
                        Ok(m) => ext.servo = Some(m),
                        Err(e) => {
                            let span = self.attr_span(n, "servo");
                            self.error(
                                code::VALUE,
                                span,
                                e,
                                "not a servo model",
                                "give servo=\"motor\" (rapier's joint motor) or servo=\"pd\" (explicit PD torques)"
                                    .to_string(),
                            );
                        }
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
}

/// Checks the rnnc elements' names and, given the merged bodies, places pads and IMUs on them,
/// sets the servos and the initial posture. Returns whether all was well.
pub(super) fn resolve(
    report: &mut Report,
    ext: &Ext,
    links: &[RawLink],
    link_index: &HashMap<&str, usize>,
    joints: &[RawJoint],
    joint_index: &HashMap<&str, usize>,
    mut merged: Option<&mut Merged>,
) -> bool {
    let before = report.count();
    let link_names: Vec<&str> = links.iter().map(|l| l.name).collect();
    let motor_names: Vec<&str> =
        joints.iter().filter(|j| j.kind != Some(RawKind::Fixed) && !j.name.is_empty()).map(|j| j.name).collect();

    let mut pad_names: HashMap<&str, Span> = HashMap::new();
    for p in &ext.pads {
        match pad_names.get(p.name) {
            Some(&first) => report.duplicate("pad", p.name, p.name_span, first),
            None => {
                pad_names.insert(p.name, p.name_span);
            }
        }
        let Some(&l) = link_index.get(p.link.0) else {
            report.unknown("link", p.link.0, p.link.1, &link_names);
            continue;
        };
        let Some(m) = merged.as_deref_mut() else { continue };
        let (Some(&b), Some(f)) = (m.body_of.get(l), m.in_body.get(l).copied()) else { continue };
        let Some(link) = m.new_index.get(b).copied().flatten() else { continue };
        match pad_in_body(&f, p.xyz, p.size) {
            Some((xyz, size)) => {
                m.pads.push(Pad { name: p.name.to_string(), foot: p.foot.to_string(), link, xyz, size })
            }
            None => report.error(
                code::UNSUPPORTED,
                p.tag,
                format!("pad `{}` sits on a link welded at an angle that is not a multiple of 90°", short(p.name)),
                "the pad would be tilted in its body",
                "put the pad on the body link itself, or weld its link with a rotation by multiples of 90°".to_string(),
            ),
        }
    }

    let mut imu_names: HashMap<&str, Span> = HashMap::new();
    for i in &ext.imus {
        match imu_names.get(i.name) {
            Some(&first) => report.duplicate("IMU", i.name, i.name_span, first),
            None => {
                imu_names.insert(i.name, i.name_span);
            }
        }
        let Some(&l) = link_index.get(i.link.0) else {
            report.unknown("link", i.link.0, i.link.1, &link_names);
            continue;
        };
        let Some(m) = merged.as_deref_mut() else { continue };
        let (Some(&b), Some(f)) = (m.body_of.get(l), m.in_body.get(l).copied()) else { continue };
        let Some(link) = m.new_index.get(b).copied().flatten() else { continue };
        m.imus.push(Imu { name: i.name.to_string(), link, origin: pose_in(&f, &i.origin) });
    }

    // A joint named by a servo or an initial angle must be a motor.
    let motor = |r: &mut Report, name: &str, span: Span, what: &str| -> Option<usize> {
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
                format!(
                    "only revolute and continuous joints have a {what}; remove this element or change the joint's type"
                ),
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
                Some(w) => report.duplicate("`*` servo", "*", s.joint_span, w.joint_span),
                None => wildcard = Some(s),
            }
            continue;
        }
        if motor(report, s.joint, s.joint_span, "servo").is_none() {
            continue;
        }
        match specific.get(s.joint) {
            Some(first) => report.duplicate("servo of a joint", s.joint, s.joint_span, first.joint_span),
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
        let Some(ji) = motor(report, i.joint, i.joint_span, "servo to hold an initial angle") else { continue };
        match initial_seen.get(i.joint) {
            Some(&first) => {
                report.duplicate("initial angle of a joint", i.joint, i.joint_span, first);
                continue;
            }
            None => {
                initial_seen.insert(i.joint, i.joint_span);
            }
        }
        let Some(j) = joints.get(ji) else { continue };
        if i.angle < j.lower || i.angle > j.upper {
            report.error(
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
    report.count() == before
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
