//! The robot's ports: motors the circuit's outputs drive, and sensors that feed its inputs.
//! One list, [`Ports::of`], fixes the names, units, ranges and the order of the sensor vector.

use super::model::RobotModel;

/// What one sensor port measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// Joint angle of motor k (index into the motor list).
    JointPos(usize),
    /// Joint angular velocity of motor k.
    JointVel(usize),
    /// Angular rate about an IMU axis (imu index, axis 0..3), in the IMU frame.
    Gyro(usize, usize),
    /// Specific force (acceleration minus gravity) along an IMU axis, in the IMU frame.
    Acc(usize, usize),
    /// IMU roll relative to the world (an ideal attitude estimate).
    Roll(usize),
    /// IMU pitch relative to the world.
    Pitch(usize),
    /// Normal force on a pad (pad index).
    Pad(usize),
    /// Total normal force on a foot (foot index).
    FootForce(usize),
    /// Foot CoP along the foot's x axis, in the foot link frame (0 when unloaded).
    FootCopX(usize),
    /// Foot CoP along the foot's y axis.
    FootCopY(usize),
    /// Overall CoP ahead of the root link, in its heading frame.
    CopX,
    /// Overall CoP to the left of the root link.
    CopY,
}

/// A named port with its unit and range.
#[derive(Clone, Debug, PartialEq)]
pub struct Port {
    /// The name a circuit uses.
    pub name: String,
    /// Unit, e.g. `rad`.
    pub unit: &'static str,
    /// Lower end of the range (may be -inf).
    pub lower: f64,
    /// Upper end of the range (may be inf).
    pub upper: f64,
    /// One line on what it is.
    pub what: String,
}

/// All ports of a robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Ports {
    /// Motors, in model motor order: output neurons with these names set the joint targets.
    pub motors: Vec<Port>,
    /// Sensors: input neurons with these names receive the readings.
    pub sensors: Vec<Port>,
    /// What each sensor port measures, parallel to `sensors`.
    pub kinds: Vec<Sensor>,
}

impl Ports {
    /// The ports of `model`.
    pub fn of(model: &RobotModel) -> Ports {
        let inf = f64::INFINITY;
        let mut motors = Vec::new();
        let mut sensors = Vec::new();
        let mut kinds = Vec::new();
        let mut push = |name: String, unit, lower, upper, what: String, kind| {
            sensors.push(Port { name, unit, lower, upper, what });
            kinds.push(kind);
        };
        for (k, (_, j)) in model.motors().enumerate() {
            motors.push(Port {
                name: j.name.clone(),
                unit: "rad",
                lower: j.lower,
                upper: j.upper,
                what: format!("target angle; servo up to {} N·m, {} rad/s", j.effort, j.velocity),
            });
            push(
                format!("{}_pos", j.name),
                "rad",
                j.lower,
                j.upper,
                format!("angle of {}", j.name),
                Sensor::JointPos(k),
            );
            push(
                format!("{}_vel", j.name),
                "rad/s",
                -j.velocity,
                j.velocity,
                format!("angular velocity of {}", j.name),
                Sensor::JointVel(k),
            );
        }
        let axes = ["x", "y", "z"];
        for (i, imu) in model.imus.iter().enumerate() {
            for (a, ax) in axes.iter().enumerate() {
                push(
                    format!("{}_gyro_{ax}", imu.name),
                    "rad/s",
                    -inf,
                    inf,
                    format!("angular rate about the IMU {ax} axis"),
                    Sensor::Gyro(i, a),
                );
            }
            for (a, ax) in axes.iter().enumerate() {
                push(
                    format!("{}_acc_{ax}", imu.name),
                    "m/s²",
                    -inf,
                    inf,
                    format!("specific force along the IMU {ax} axis (+9.81 on z at rest)"),
                    Sensor::Acc(i, a),
                );
            }
            let pi = std::f64::consts::PI;
            push(
                format!("{}_roll", imu.name),
                "rad",
                -pi,
                pi,
                "roll relative to the world (ideal attitude)".into(),
                Sensor::Roll(i),
            );
            push(
                format!("{}_pitch", imu.name),
                "rad",
                -pi / 2.0,
                pi / 2.0,
                "pitch relative to the world (ideal attitude)".into(),
                Sensor::Pitch(i),
            );
        }
        for (i, pad) in model.pads.iter().enumerate() {
            push(
                pad.name.clone(),
                "N",
                0.0,
                inf,
                format!("normal force on a pad of foot {}", pad.foot),
                Sensor::Pad(i),
            );
        }
        for (f, foot) in model.feet().iter().enumerate() {
            push(
                format!("{foot}_force"),
                "N",
                0.0,
                inf,
                format!("total normal force on foot {foot}"),
                Sensor::FootForce(f),
            );
            push(
                format!("{foot}_cop_x"),
                "m",
                -inf,
                inf,
                format!("CoP of foot {foot} along its x axis (foot frame; 0 unloaded)"),
                Sensor::FootCopX(f),
            );
            push(
                format!("{foot}_cop_y"),
                "m",
                -inf,
                inf,
                format!("CoP of foot {foot} along its y axis (foot frame; 0 unloaded)"),
                Sensor::FootCopY(f),
            );
        }
        if !model.pads.is_empty() {
            push(
                "cop_x".into(),
                "m",
                -inf,
                inf,
                "overall CoP ahead of the root link (its heading frame)".into(),
                Sensor::CopX,
            );
            push(
                "cop_y".into(),
                "m",
                -inf,
                inf,
                "overall CoP left of the root link (its heading frame)".into(),
                Sensor::CopY,
            );
        }
        Ports { motors, sensors, kinds }
    }

    /// The `rnnc robot NAME --ports` table.
    pub fn table(&self) -> String {
        fn range(p: &Port) -> String {
            let f = |v: f64| {
                if v.is_infinite() {
                    if v > 0.0 { "inf".to_string() } else { "-inf".to_string() }
                } else {
                    format!("{v:.4}")
                }
            };
            format!("[{}, {}]", f(p.lower), f(p.upper))
        }
        let width = self.motors.iter().chain(&self.sensors).map(|p| p.name.len()).max().unwrap_or(4).max(4);
        let mut s = String::new();
        for (title, ports) in [("motors (output neurons)", &self.motors), ("sensors (input neurons)", &self.sensors)] {
            s.push_str(&format!("{title}: {}\n", ports.len()));
            s.push_str(&format!("  {:<width$}  {:<6}  {:<20}  {}\n", "name", "unit", "range", "what"));
            for p in ports {
                s.push_str(&format!("  {:<width$}  {:<6}  {:<20}  {}\n", p.name, p.unit, range(p), p.what));
            }
        }
        s
    }
}
