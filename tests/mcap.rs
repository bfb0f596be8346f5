//! `rnnc run --robot ... --mcap`: the file read back by an independent reader, the Python `mcap`
//! package (PyPI, installed at test time into cargo's scratch directory). Without `python3 -m pip`
//! or the network to fetch the package, this test fails: it never passes without reading the file.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The reader's version: the one the file format was checked with.
const PY_MCAP: &str = "mcap==1.6.0";

/// A directory holding the Python `mcap` package, installed on first use.
fn python_mcap() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("py-mcap-1.6.0");
    if dir.join("mcap").join("__init__.py").is_file() {
        return dir;
    }
    let out = Command::new("python3")
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-input", "--target"])
        .arg(&dir)
        .arg(PY_MCAP)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `python3 -m pip` ({e}): the MCAP test needs Python 3 with pip"));
    assert!(
        out.status.success() && dir.join("mcap").join("__init__.py").is_file(),
        "`python3 -m pip install --target {} {PY_MCAP}` failed; the MCAP file cannot be checked without the \
         independent reader:\n{}{}",
        dir.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// Reads the file with the Python package and prints what the test checks, as JSON.
const READER: &str = r#"
import json, sys
from mcap.reader import make_reader
out = {"channels": {}, "attachments": [], "metadata": {}, "compression": [], "messages": {}}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    out["profile"] = r.get_header().profile
    out["library"] = r.get_header().library
    for cid, c in s.channels.items():
        sc = s.schemas[c.schema_id]
        out["channels"][c.topic] = {"schema": sc.name, "schema_encoding": sc.encoding, "encoding": c.message_encoding,
            "count": s.statistics.channel_message_counts.get(cid, 0), "schema_json": json.loads(sc.data)}
    out["compression"] = sorted({ci.compression for ci in s.chunk_indexes})
    for a in r.iter_attachments():
        out["attachments"].append([a.name, a.media_type, a.data.decode("utf-8")])
    for m in r.iter_metadata():
        out["metadata"][m.name] = dict(m.metadata)
    for schema, channel, message in r.iter_messages(log_time_order=True):
        msgs = out["messages"].setdefault(channel.topic, [])
        msgs.append({"log_time": message.log_time, "data": json.loads(message.data)})
json.dump(out, sys.stdout)
"#;

#[test]
fn the_mcap_file_reads_back_with_the_python_package() {
    let py = python_mcap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mcap-readback");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let (mcap, csv) = (dir.join("r.mcap"), dir.join("r.csv"));
    let out = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "circuits/bioloid/reflex.rnn", "--robot", "bioloid", "--duration", "1", "--probe", "reflex.*"])
        .arg("--mcap")
        .arg(&mcap)
        .arg("--out")
        .arg(&csv)
        .output()
        .expect("run rnnc");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = dir.join("read.py");
    std::fs::write(&script, READER).expect("write the reader");
    let read = Command::new("python3").env("PYTHONPATH", &py).arg(&script).arg(&mcap).output().expect("run python3");
    assert!(read.status.success(), "the Python reader failed:\n{}", String::from_utf8_lossy(&read.stderr));
    let got: serde_json::Value = serde_json::from_slice(&read.stdout).expect("the reader's JSON");

    // The CSV of the same run: one row per control tick.
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let rows: Vec<Vec<Option<f64>>> = lines.map(|l| l.split(',').map(|v| v.parse().ok()).collect()).collect();
    let col = |name: &str| -> Vec<Option<f64>> {
        let k = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
        rows.iter().map(|r| r[k]).collect()
    };
    let ticks = rows.len();
    assert_eq!(ticks, 201);

    let ch = &got["channels"];
    let count = |topic: &str| ch[topic]["count"].as_u64().unwrap_or_else(|| panic!("no channel {topic}: {ch}"));
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/base_pose", "foxglove.PoseInFrame"),
        ("/joint_states", "sensor_msgs/msg/JointState"),
        ("/joint_goals", "sensor_msgs/msg/JointState"),
        ("/imu", "sensor_msgs/msg/Imu"),
        ("/feet", "rnnc.msg.FootContacts"),
        ("/torso_rpy", "rnnc.msg.RollPitchYaw"),
        ("/neuron/reflex.cop_in", "rnnc.msg.Neuron"),
        ("/neuron/reflex.cop", "rnnc.msg.Neuron"),
        ("/neuron/reflex.fix", "rnnc.msg.Neuron"),
    ] {
        assert_eq!(ch[topic]["schema"], schema, "{topic}");
        assert_eq!(ch[topic]["encoding"], "json", "{topic}");
        assert_eq!(ch[topic]["schema_encoding"], "jsonschema", "{topic}");
        assert_eq!(count(topic), ticks as u64, "{topic}: one message per control tick");
    }
    assert_eq!(count("/robot_description"), 1);
    assert_eq!(ch["/robot_description"]["schema"], "std_msgs/msg/String");
    let with_cop = col("cop_world_x").iter().filter(|v| v.is_some()).count();
    assert_eq!(count("/cop"), with_cop as u64, "a CoP message at every tick with a CoP");
    let topics: Vec<&String> = ch.as_object().map(|m| m.keys().collect()).unwrap_or_default();
    assert_eq!(topics.len(), 12, "nine channels and one per probe, no other: {topics:?}");
    assert_eq!(got["compression"], serde_json::json!(["zstd"]));
    assert_eq!(got["library"], "rnnc");

    // The URDF, as a message and as an attachment, is the robot's file.
    let urdf =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/bioloid.urdf")).expect("urdf");
    let msgs = &got["messages"];
    assert_eq!(msgs["/robot_description"][0]["data"]["data"].as_str(), Some(urdf.as_str()));
    let att = &got["attachments"][0];
    assert_eq!(
        (att[0].as_str(), att[1].as_str(), att[2].as_str()),
        (Some("bioloid.urdf"), Some("application/xml"), Some(urdf.as_str()))
    );
    assert_eq!(got["metadata"]["rnnc"]["robot"], "bioloid");
    assert_eq!(got["metadata"]["rnnc"]["probes"], "reflex.cop_in,reflex.cop,reflex.fix");

    // Values: the probes and the joints as the CSV has them, at the CSV's times.
    let t = col("t");
    let fix = col("probe:reflex.fix");
    let knee = col("l_knee");
    let knee_goal = col("l_knee_target");
    for (i, m) in msgs["/neuron/reflex.fix"].as_array().expect("messages").iter().enumerate() {
        let at = m["log_time"].as_f64().expect("a time") * 1e-9;
        assert!((at - t[i].expect("t")).abs() < 1e-9, "tick {i}: {at}");
        let v = m["data"]["value"].as_f64().expect("a value");
        assert_eq!(Some(v), fix[i], "tick {i}");
        let stamp = &m["data"]["timestamp"];
        let (s, ns) = (stamp["sec"].as_u64().expect("sec"), stamp["nsec"].as_u64().expect("nsec"));
        assert_eq!(s * 1_000_000_000 + ns, m["log_time"].as_u64().expect("ns"));
    }
    let joints = msgs["/joint_states"].as_array().expect("messages");
    let k = joints[0]["data"]["name"].as_array().expect("names").iter().position(|n| n == "l_knee").expect("l_knee");
    for (i, m) in joints.iter().enumerate() {
        assert_eq!(m["data"]["position"][k].as_f64(), knee[i], "tick {i}");
        assert!(m["data"]["velocity"][k].is_number(), "a rate from l_knee_vel");
        assert_eq!(msgs["/joint_goals"][i]["data"]["position"][k].as_f64(), knee_goal[i], "tick {i}");
    }
    // /tf: the world to the root, then every joint's child in its parent: the 18 motors.
    let tf = msgs["/tf"][0]["data"]["transforms"].as_array().expect("transforms");
    assert_eq!(tf.len(), 19);
    assert_eq!(tf[0]["parent_frame_id"], "world");
    assert!(urdf.contains(&format!("link name=\"{}\"", tf[0]["child_frame_id"].as_str().expect("a frame"))));
    let base_z = col("base_z")[0].expect("base_z");
    assert!((tf[0]["translation"]["z"].as_f64().expect("z") - base_z).abs() < 1e-6 * base_z.abs());
    for t in tf {
        for frame in [&t["parent_frame_id"], &t["child_frame_id"]] {
            let name = frame.as_str().expect("a frame id");
            assert!(name == "world" || urdf.contains(&format!("link name=\"{name}\"")), "{name} is no URDF link");
        }
    }
    // The IMU reads what the circuit's sensors read.
    let gyro = col("torso_gyro_y");
    for (i, m) in msgs["/imu"].as_array().expect("imu").iter().enumerate().step_by(50) {
        assert_eq!(m["data"]["angular_velocity"]["y"].as_f64(), gyro[i], "tick {i}");
    }
    let feet = msgs["/feet"][100]["data"]["feet"].as_array().expect("feet");
    assert_eq!(feet.len(), 2);
    let force: f64 = feet.iter().map(|f| f["force"].as_f64().expect("a force")).sum();
    let csv_force = col("l_force")[100].expect("l_force") + col("r_force")[100].expect("r_force");
    assert!((force - csv_force).abs() < 1e-9 * csv_force.max(1.0), "{force} vs {csv_force}");
    let _ = std::fs::remove_dir_all(&dir);
}
