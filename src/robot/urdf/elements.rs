//! The URDF elements: `<robot>`, `<link>` (inertial, collision and visual shapes) and `<joint>`,
//! read into their [`super::raw`] form. Names are not resolved here.

use super::inertia::{MassProps, inertia_matrix, physical_inertia, rotate_inertia};
use super::raw::{Ext, RawJoint, RawKind, RawLink, RawRobot};
use super::report::short;
use super::xml::{Reader, is_urdf, shown_tag};
use super::{NAMESPACE, code};
use crate::robot::model::{Geometry, Shape};
use crate::source::Span;
use nalgebra::{Matrix3, Rotation3};
use roxmltree::Node;

/// xacro's namespaces: a xacro file is a URDF generator, not a URDF.
const XACRO_NAMESPACES: [&str; 2] = ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro"];

impl<'t> Reader<'t> {
    /// The root element and everything in it; `None` when it is not a robot at all (reported).
    pub(super) fn robot<'a>(&mut self, robot: Node<'a, 't>) -> Option<RawRobot<'a>> {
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
        Some(RawRobot { name, links, joints, ext })
    }

    fn link<'a>(&mut self, n: &Node<'a, 't>) -> Option<RawLink<'a>> {
        let name = self.req_str(n, "name")?;
        let tag = self.tag(n);
        let name_span = self.attr_span(n, "name");
        let mut props = MassProps::zero();
        let before = self.report.count();
        if let Some(inertial) = self.single(n, "inertial") {
            let pose = self.origin(&inertial);
            props.com = pose.xyz.into();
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
                        let [roll, pitch, yaw] = pose.rpy;
                        props.inertia = rotate_inertia(&Rotation3::from_euler_angles(roll, pitch, yaw), &m);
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
        let inertial_error = self.report.count() > before;
        let collisions = self.shapes(n, "collision");
        let mut visuals = self.shapes(n, "visual");
        if visuals.is_empty() {
            // Drawn as they collide: the model promises visuals, and boxes are what rnnc draws anyway.
            visuals = collisions.clone();
        }
        Some(RawLink { name, tag, name_span, props, inertial_error, collisions, visuals })
    }

    /// An `<inertia>` element as a matrix, if it is complete and physical.
    fn inertia(&mut self, n: &Node) -> Option<Matrix3<f64>> {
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
}
