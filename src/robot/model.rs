//! A robot as data: links, joints, servos and sensors, as read from a URDF file.
//!
//! Frames follow URDF: every link has its own frame; a joint's `origin` places the child link's
//! frame in the parent link's frame at joint angle 0, and `axis` is expressed in the child frame.
//! The world is z-up, x forward, y to the robot's left, in metres, kilograms and seconds.
//!
//! The figures are kept as the file gives them (arrays, roll-pitch-yaw); the kinematics works on
//! nalgebra types, which [`Pose::isometry`] converts to.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// A rigid transform given as a translation and roll-pitch-yaw angles (URDF `origin`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Translation (m).
    pub xyz: [f64; 3],
    /// Fixed-axis roll, pitch, yaw (rad): R = Rz(yaw) * Ry(pitch) * Rx(roll).
    pub rpy: [f64; 3],
}

impl Pose {
    /// The transform: rotate, then translate. URDF's roll-pitch-yaw is nalgebra's Euler angle
    /// convention (roll about x first, then pitch about y, then yaw about z, all fixed axes).
    pub fn isometry(&self) -> Isometry3<f64> {
        let [roll, pitch, yaw] = self.rpy;
        Isometry3::from_parts(Translation3::from(self.xyz), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
    }
}

/// The shape of a collision or visual element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// A box with full side lengths `size` (URDF `<box size>`).
    Box {
        /// Full side lengths (m).
        size: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A cylinder along the element's local z axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length (m).
        length: f64,
    },
}

/// A shape placed in its link's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Where the shape sits in the link frame.
    pub origin: Pose,
    /// What it is.
    pub geometry: Geometry,
}

/// A rigid body of the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// Mass (kg); every link of a simulated robot has a positive mass.
    pub mass: f64,
    /// Centre of mass in the link frame (m); the inertia's frame is assumed axis-aligned with it.
    pub com: [f64; 3],
    /// Inertia about the centre of mass: `[ixx, iyy, izz, ixy, ixz, iyz]` (kg·m²).
    pub inertia: [f64; 6],
    /// Shapes that touch the ground (URDF `<collision>`).
    pub collisions: Vec<Shape>,
    /// Shapes that are drawn (URDF `<visual>`; the collisions when there are none).
    pub visuals: Vec<Shape>,
}

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// One rotational degree of freedom, driven by a position servo.
    Revolute,
    /// Welded: the child moves with the parent.
    Fixed,
}

/// The position servo that drives a revolute joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Stiffness (N·m/rad).
    pub kp: f64,
    /// Damping (N·m·s/rad).
    pub kd: f64,
    /// Goal positions are rounded to multiples of this (rad); 0 means continuous.
    pub quantum: f64,
    /// Errors smaller than this produce no torque (rad), like the AX-12's compliance margin.
    pub deadband: f64,
    /// The servo's armature (kg·m²): its geared rotor's inertia as the joint feels it, N²·J_rotor.
    /// The physics adds it to the moving link's inertia (see `World::new`).
    pub armature: f64,
}

/// How the physics makes a servo's torque (docs/robots.md §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ServoModel {
    /// A rapier joint motor (ForceBased), solved with the joints: it is as stiff as kp only with
    /// enough solver iterations (17 % softer at 4, 47 % at 2; docs/robots.md §9).
    #[default]
    Motor,
    /// An explicit PD torque that rnnc computes from the joint's angle and rate before every
    /// physics step and applies as equal and opposite torques on the joint's two links: it is
    /// as stiff as kp whatever the solver iterations, so fewer of them can do.
    Pd,
}

impl ServoModel {
    /// The name `--servo` and `<rnnc:physics servo>` take.
    pub fn name(self) -> &'static str {
        match self {
            ServoModel::Motor => "motor",
            ServoModel::Pd => "pd",
        }
    }
}

impl std::str::FromStr for ServoModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "motor" => Ok(ServoModel::Motor),
            "pd" => Ok(ServoModel::Pd),
            _ => Err(format!("no servo model `{s}`: the models are motor and pd")),
        }
    }
}

/// A joint between two links.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name; a revolute joint's name is also its motor port.
    pub name: String,
    /// Revolute or fixed.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// The child frame in the parent frame at angle 0.
    pub origin: Pose,
    /// Unit rotation axis in the child frame.
    pub axis: [f64; 3],
    /// Lower limit (rad).
    pub lower: f64,
    /// Upper limit (rad).
    pub upper: f64,
    /// Torque limit (N·m), URDF `limit effort`.
    pub effort: f64,
    /// Speed limit (rad/s), URDF `limit velocity`.
    pub velocity: f64,
    /// Viscous friction (N·m·s/rad), URDF `dynamics damping`.
    pub damping: f64,
    /// The servo (for revolute joints).
    pub servo: Servo,
}

/// An inertial measurement unit: gyro and accelerometer fixed to a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// Port prefix, e.g. `chest` gives `chest_gyro_x` ... `chest_acc_z`.
    pub name: String,
    /// The link it is fixed to.
    pub link: usize,
    /// Where it sits in the link frame.
    pub origin: Pose,
}

/// A force pad (pressure sensor) under a foot: a small box that is the foot's contact with the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Pad {
    /// Port name of the pad's normal force (N).
    pub name: String,
    /// The foot it belongs to (`l` or `r` on the shipped robots); CoP ports are named after it.
    pub foot: String,
    /// The link it is fixed to.
    pub link: usize,
    /// Centre of the pad's contact face (its lowest face) in the link frame.
    pub xyz: [f64; 3],
    /// Full side lengths of the pad (m).
    pub size: [f64; 3],
}

/// Where a figure came from: kept so that `rnnc robot NAME` can say it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    /// Free text from the file's `<rnnc:provenance>` element.
    pub text: String,
}

/// A whole robot.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// URDF robot name.
    pub name: String,
    /// Links; `links[root]` is the floating base.
    pub links: Vec<Link>,
    /// Joints, in file order.
    pub joints: Vec<Joint>,
    /// The link no joint has as its child.
    pub root: usize,
    /// IMUs.
    pub imus: Vec<Imu>,
    /// Foot pads.
    pub pads: Vec<Pad>,
    /// Joint angles (rad) of the initial posture, by joint index (0 when the file gives none).
    pub initial: Vec<f64>,
    /// Where the figures came from.
    pub provenance: Provenance,
    /// Physics solver iterations this robot needs (`<rnnc:physics>`), when the default is not enough.
    pub solver_iterations: Option<usize>,
    /// The servo model this robot asks for (`<rnnc:physics servo>`), if any.
    pub servo: Option<ServoModel>,
}

impl RobotModel {
    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }

    /// The revolute joints (the motors), in file order.
    pub fn motors(&self) -> impl Iterator<Item = (usize, &Joint)> {
        self.joints.iter().enumerate().filter(|(_, j)| j.kind == JointKind::Revolute)
    }

    /// Index of the link called `name`.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the joint called `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The feet (distinct pad groups) in order of first appearance.
    pub fn feet(&self) -> Vec<String> {
        let mut feet: Vec<String> = Vec::new();
        for p in &self.pads {
            if !feet.contains(&p.foot) {
                feet.push(p.foot.clone());
            }
        }
        feet
    }
}
