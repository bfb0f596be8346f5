//! A run as an MCAP file (<https://mcap.dev>) for the viewers roboticists already use: Foxglove
//! opens it with the robot moving, and ROS 2 tooling reads its JSON messages by their schema names.
//!
//! Every message is JSON with a JSON Schema (MCAP's `json` / `jsonschema` encodings), stamped
//! with the run time (ns from the start). The topics:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/robot_description` | `std_msgs/msg/String` | the robot's URDF, once at t = 0 |
//! | `/tf` | `foxglove.FrameTransforms` | `world` → root link, and parent → child link of every joint |
//! | `/base_pose` | `foxglove.PoseInFrame` | the root link in `world` |
//! | `/joint_states` | `sensor_msgs/msg/JointState` | measured angles (rad) and rates (rad/s) |
//! | `/joint_goals` | `sensor_msgs/msg/JointState` | the goals the circuit set (rad) |
//! | `/imu` | `sensor_msgs/msg/Imu` | torso orientation, gyro (rad/s), accelerometer (m/s²) |
//! | `/feet` | `rnnc.msg.FootContacts` | each foot's normal force (N) and contact |
//! | `/cop` | `foxglove.PoseInFrame` | the centre of pressure on the contact surface, when there is one |
//! | `/torso_rpy` | `rnnc.msg.RollPitchYaw` | torso roll, pitch and yaw (rad) |
//! | `/neuron/NAME` | `rnnc.msg.Neuron` | each probed neuron's value (`null` if not finite) |
//!
//! The URDF is also attached (`NAME.urdf`), and a metadata record `rnnc` names the robot.
//! Chunks are zstd-compressed.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;

use ::mcap::records::MessageHeader;
use ::mcap::{Attachment, Compression, WriteOptions, Writer};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::{Value, json};

use super::model::RobotModel;
use super::record::{Frame, Recording};

/// What the file says about where it came from, besides the recording.
pub struct Source<'a> {
    /// The robot model the run used (for the joint tree of `/tf`).
    pub model: &'a RobotModel,
    /// Its URDF text, embedded as it is.
    pub urdf: &'a str,
    /// What ran: the circuit file, say.
    pub title: &'a str,
}

/// The run as the bytes of an MCAP file; an error only if the MCAP writer fails (it writes to
/// memory, so in practice never).
pub fn to_mcap(rec: &Recording, src: &Source<'_>) -> Result<Vec<u8>, String> {
    write(rec, src).map_err(|e| format!("cannot write the MCAP data: {e}"))
}

/// A number for JSON: not-finite values become `null` (JSON has no NaN).
fn n(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// Run time (s) as nanoseconds, the MCAP log time; negative or broken times clamp to 0.
fn ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

/// A foxglove `Time` and a ROS 2 `builtin_interfaces/Time` for one log time.
fn stamps(log_time: u64) -> (Value, Value) {
    let (sec, nsec) = (log_time / 1_000_000_000, log_time % 1_000_000_000);
    (json!({ "sec": sec, "nsec": nsec }), json!({ "sec": sec, "nanosec": nsec }))
}

fn pose_of(a: &[f64; 7]) -> Isometry3<f64> {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(a[3], a[4], a[5], a[6]));
    Isometry3::from_parts(Translation3::new(a[0], a[1], a[2]), q)
}

/// A pose component to 7 significant digits: the physics runs in f32, so the rest is noise, and
/// noise does not compress (a walk's `/tf` is most of the file).
fn p7(v: f64) -> Value {
    if !v.is_finite() {
        return Value::Null;
    }
    format!("{v:.6e}").parse::<f64>().map_or(Value::Null, |r| json!(r))
}

fn vec3(v: [f64; 3]) -> Value {
    json!({ "x": p7(v[0]), "y": p7(v[1]), "z": p7(v[2]) })
}

fn quat(q: &UnitQuaternion<f64>) -> Value {
    json!({ "x": p7(q.i), "y": p7(q.j), "z": p7(q.k), "w": p7(q.w) })
}

fn pose_json(p: &Isometry3<f64>) -> Value {
    json!({ "position": vec3(p.translation.vector.into()), "orientation": quat(&p.rotation) })
}

// JSON Schemas of the messages, as Foxglove's and ROS 2's definitions give the fields.
fn schema_time() -> Value {
    json!({ "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } })
}
fn schema_vec3() -> Value {
    let num = json!({ "type": "number" });
    json!({ "type": "object", "properties": { "x": num, "y": num, "z": num } })
}
fn schema_quat() -> Value {
    let num = json!({ "type": "number" });
    json!({ "type": "object", "properties": { "x": num, "y": num, "z": num, "w": num } })
}
fn schema_header() -> Value {
    json!({ "type": "object", "properties": {
        "stamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nanosec": { "type": "integer" } } },
        "frame_id": { "type": "string" } } })
}
fn schema_pose_in_frame() -> Value {
    json!({ "title": "foxglove.PoseInFrame", "type": "object", "properties": {
        "timestamp": schema_time(), "frame_id": { "type": "string" },
        "pose": { "type": "object", "properties": { "position": schema_vec3(), "orientation": schema_quat() } } } })
}
fn schema_joint_state() -> Value {
    let nums = json!({ "type": "array", "items": { "type": "number" } });
    json!({ "title": "sensor_msgs/msg/JointState", "type": "object", "properties": {
        "header": schema_header(), "name": { "type": "array", "items": { "type": "string" } },
        "position": nums, "velocity": nums, "effort": nums } })
}

/// The topics and their schemas: (topic, schema name, schema).
fn topics() -> Vec<(&'static str, &'static str, Value)> {
    vec![
        (
            "/robot_description",
            "std_msgs/msg/String",
            json!({ "title": "std_msgs/msg/String", "type": "object", "properties": { "data": { "type": "string" } } }),
        ),
        (
            "/tf",
            "foxglove.FrameTransforms",
            json!({ "title": "foxglove.FrameTransforms", "type": "object", "properties": { "transforms": {
                "type": "array", "items": { "type": "object", "properties": {
                    "timestamp": schema_time(), "parent_frame_id": { "type": "string" },
                    "child_frame_id": { "type": "string" }, "translation": schema_vec3(), "rotation": schema_quat() } } } } }),
        ),
        ("/base_pose", "foxglove.PoseInFrame", schema_pose_in_frame()),
        ("/joint_states", "sensor_msgs/msg/JointState", schema_joint_state()),
        ("/joint_goals", "sensor_msgs/msg/JointState", schema_joint_state()),
        (
            "/imu",
            "sensor_msgs/msg/Imu",
            json!({ "title": "sensor_msgs/msg/Imu", "type": "object", "properties": {
                "header": schema_header(), "orientation": schema_quat(),
                "angular_velocity": schema_vec3(), "linear_acceleration": schema_vec3() } }),
        ),
        (
            "/feet",
            "rnnc.msg.FootContacts",
            json!({ "title": "rnnc.msg.FootContacts", "type": "object", "properties": {
                "timestamp": schema_time(), "feet": { "type": "array", "items": { "type": "object", "properties": {
                    "name": { "type": "string" }, "force": { "type": "number", "description": "normal force (N)" },
                    "touching": { "type": "boolean" } } } } } }),
        ),
        ("/cop", "foxglove.PoseInFrame", schema_pose_in_frame()),
        (
            "/torso_rpy",
            "rnnc.msg.RollPitchYaw",
            json!({ "title": "rnnc.msg.RollPitchYaw", "type": "object", "properties": {
                "timestamp": schema_time(), "roll": { "type": "number" }, "pitch": { "type": "number" },
                "yaw": { "type": "number" } } }),
        ),
    ]
}

fn neuron_schema() -> Value {
    json!({ "title": "rnnc.msg.Neuron", "type": "object", "properties": {
        "timestamp": schema_time(), "value": { "type": ["number", "null"] } } })
}

/// Where in [`Recording::sensors`] the named ports are, for the joint rates and the IMU.
fn sensor_index(rec: &Recording, name: &str) -> Option<usize> {
    rec.sensors.iter().position(|s| s == name)
}

struct Out {
    writer: Writer<Cursor<Vec<u8>>>,
    seq: BTreeMap<u16, u32>,
}

impl Out {
    fn put(&mut self, channel: u16, log_time: u64, msg: &Value) -> ::mcap::McapResult<()> {
        let seq = self.seq.entry(channel).or_insert(0);
        *seq += 1;
        let header = MessageHeader { channel_id: channel, sequence: *seq, log_time, publish_time: log_time };
        self.writer.write_to_known_channel(&header, msg.to_string().as_bytes())
    }
}

fn write(rec: &Recording, src: &Source<'_>) -> ::mcap::McapResult<Vec<u8>> {
    let opts = WriteOptions::new().compression(Some(Compression::Zstd)).profile("").library("rnnc");
    let writer = opts.create(Cursor::new(Vec::new()))?;
    let mut out = Out { writer, seq: BTreeMap::new() };
    let none = BTreeMap::new();
    let mut ids = BTreeMap::new();
    for (topic, name, schema) in topics() {
        let sid = out.writer.add_schema(name, "jsonschema", schema.to_string().as_bytes())?;
        ids.insert(topic, out.writer.add_channel(sid, topic, "json", &none)?);
    }
    let nsid = out.writer.add_schema("rnnc.msg.Neuron", "jsonschema", neuron_schema().to_string().as_bytes())?;
    let mut probe_channels = Vec::with_capacity(rec.probes.len());
    for name in &rec.probes {
        probe_channels.push(out.writer.add_channel(nsid, &format!("/neuron/{name}"), "json", &none)?);
    }
    let id = |t: &str| ids.get(t).copied().unwrap_or(0);

    out.put(id("/robot_description"), 0, &json!({ "data": src.urdf }))?;
    let links: Vec<&str> = rec.links.iter().map(|l| l.name.as_str()).collect();
    let link_name = |k: usize| links.get(k).copied().unwrap_or("");
    let vel: Vec<Option<usize>> = rec.joints.iter().map(|j| sensor_index(rec, &format!("{j}_vel"))).collect();
    let imu_name = rec.sensors.iter().find_map(|s| s.strip_suffix("_gyro_x")).map(str::to_string);
    let imu = |axis: &str| imu_name.as_ref().and_then(|i| sensor_index(rec, &format!("{i}_{axis}")));
    let gyro = [imu("gyro_x"), imu("gyro_y"), imu("gyro_z")];
    let acc = [imu("acc_x"), imu("acc_y"), imu("acc_z")];
    let frame_id = imu_name.clone().unwrap_or_else(|| link_name(rec.torso).to_string());

    for f in &rec.frames {
        let lt = ns(f.t);
        let (time, ros_time) = stamps(lt);
        let pose = |k: usize| f.links.get(k).map(pose_of);
        // /tf: the root in the world, then every joint's child in its parent.
        let mut transforms = Vec::with_capacity(src.model.joints.len() + 1);
        let tf = |parent: &str, child: &str, p: &Isometry3<f64>| {
            json!({ "timestamp": time, "parent_frame_id": parent, "child_frame_id": child,
                    "translation": vec3(p.translation.vector.into()), "rotation": quat(&p.rotation) })
        };
        if let Some(root) = pose(rec.root) {
            transforms.push(tf("world", link_name(rec.root), &root));
            out.put(
                id("/base_pose"),
                lt,
                &json!({ "timestamp": time, "frame_id": "world", "pose": pose_json(&root) }),
            )?;
        }
        for j in &src.model.joints {
            if let (Some(p), Some(c)) = (pose(j.parent), pose(j.child)) {
                transforms.push(tf(link_name(j.parent), link_name(j.child), &(p.inverse() * c)));
            }
        }
        out.put(id("/tf"), lt, &json!({ "transforms": transforms }))?;

        let header = json!({ "stamp": ros_time, "frame_id": "" });
        let at = |k: Option<usize>| k.and_then(|k| f.sensors.get(k)).copied().map_or(Value::Null, n);
        let angles: Vec<Value> = f.angles.iter().map(|&v| n(v)).collect();
        let rates: Vec<Value> = vel.iter().map(|&k| at(k)).collect();
        out.put(
            id("/joint_states"),
            lt,
            &json!({ "header": header, "name": rec.joints, "position": angles, "velocity": rates, "effort": [] }),
        )?;
        let goals: Vec<Value> = f.targets.iter().map(|&v| n(v)).collect();
        out.put(
            id("/joint_goals"),
            lt,
            &json!({ "header": header, "name": rec.joints, "position": goals, "velocity": [], "effort": [] }),
        )?;
        if let Some(torso) = pose(rec.torso) {
            let xyz = |k: [Option<usize>; 3]| json!({ "x": at(k[0]), "y": at(k[1]), "z": at(k[2]) });
            out.put(
                id("/imu"),
                lt,
                &json!({ "header": { "stamp": ros_time, "frame_id": frame_id }, "orientation": quat(&torso.rotation),
                         "angular_velocity": xyz(gyro), "linear_acceleration": xyz(acc) }),
            )?;
        }
        out.put(id("/feet"), lt, &feet_json(rec, f, &time))?;
        if let (Some([x, y]), Some(z)) = (f.cop, f.cop_z) {
            let p = json!({ "position": vec3([x, y, z]), "orientation": { "x": 0, "y": 0, "z": 0, "w": 1 } });
            out.put(id("/cop"), lt, &json!({ "timestamp": time, "frame_id": "world", "pose": p }))?;
        }
        let [roll, pitch, yaw] = f.torso_rpy;
        out.put(
            id("/torso_rpy"),
            lt,
            &json!({ "timestamp": time, "roll": n(roll), "pitch": n(pitch), "yaw": n(yaw) }),
        )?;
        for (k, &ch) in probe_channels.iter().enumerate() {
            let v = f.probes.get(k).copied().map_or(Value::Null, n);
            out.put(ch, lt, &json!({ "timestamp": time, "value": v }))?;
        }
    }

    out.writer.attach(&Attachment {
        log_time: 0,
        create_time: 0,
        name: format!("{}.urdf", src.model.name),
        media_type: "application/xml".into(),
        data: Cow::Borrowed(src.urdf.as_bytes()),
    })?;
    let mut meta = BTreeMap::new();
    meta.insert("robot".to_string(), rec.robot.clone());
    meta.insert("title".to_string(), src.title.to_string());
    meta.insert("probes".to_string(), rec.probes.join(","));
    out.writer.write_metadata(&::mcap::records::Metadata { name: "rnnc".into(), metadata: meta })?;
    out.writer.finish()?;
    Ok(out.writer.into_inner().into_inner())
}

fn feet_json(rec: &Recording, f: &Frame, time: &Value) -> Value {
    let feet: Vec<Value> = rec
        .feet
        .iter()
        .enumerate()
        .map(|(k, foot)| {
            json!({ "name": foot.name, "force": f.foot_force.get(k).copied().map_or(Value::Null, n),
                    "touching": f.touching.get(k).copied().unwrap_or(false) })
        })
        .collect();
    json!({ "timestamp": time, "feet": feet })
}
