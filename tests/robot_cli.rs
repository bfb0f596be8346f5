//! `rnnc robot` and `rnnc run --robot` from the outside: ports, outputs, and every bad input
//! turned into a diagnostic with the right exit code.

mod common;

use common::{remove_temp, rnnc, write_temp};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn robot_ports_lists_every_joint_and_sensor_with_units_and_limits() {
    let out = rnnc(&["robot", "hoap1", "--ports"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("robot `hoap1`: 21 links, 20 motors"), "{s}");
    assert!(s.contains("6.000 kg"), "{s}");
    for needle in [
        "l_hip_yaw",
        "r_elbow",
        "l_knee_pos",
        "chest_gyro_x",
        "chest_acc_z",
        "l_pad_fl",
        "r_cop_y",
        "cop_x",
        "rad/s",
        "m/s²",
        "[-0.0175, 2.2689]",
    ] {
        assert!(s.contains(needle), "missing {needle} in\n{s}");
    }
    for robot in ["bioloid", "biped12"] {
        let out = rnnc(&["robot", robot, "--ports"]);
        assert!(out.status.success(), "{robot}: {}", text(&out.stderr));
    }
    let s = text(&rnnc(&["robot", "bioloid"]).stdout);
    assert!(s.contains("18 motors") && s.contains("provenance"), "{s}");
    let s = text(&rnnc(&["robot", "biped12"]).stdout);
    assert!(s.contains("12 motors") && s.contains("1.744 kg"), "{s}");
}

#[test]
fn an_unknown_robot_or_a_broken_urdf_is_a_diagnostic() {
    let out = rnnc(&["robot", "asimo"]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("there is no robot `asimo`") && e.contains("hoap1, bioloid, biped12"), "{e}");
    let bad = write_temp(
        "bad_robot.urdf",
        "<robot name=\"x\">\n  <link name=\"a\"><inertial><mass value=\"-1\"/></inertial></link>\n</robot>\n",
    );
    let out = rnnc(&["robot", bad.to_str().expect("utf-8 path")]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("bad_robot.urdf:2:"), "points into the file: {e}");
    remove_temp(&bad);
}

#[test]
fn a_robot_run_prints_the_metrics_and_writes_json_csv_and_pictures() {
    let dir = std::env::temp_dir().join(format!("rnnc_robot_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (json, csv, html, svg) = (dir.join("m.json"), dir.join("t.csv"), dir.join("r.html"), dir.join("p.svg"));
    let p = |x: &std::path::Path| x.to_str().expect("utf-8").to_string();
    let args = [
        "run",
        "circuits/biped12/stand.rnn",
        "--robot",
        "biped12",
        "--duration",
        "1",
        "--metrics",
        &p(&json),
        "--out",
        &p(&csv),
        "--replay",
        &p(&html),
        "--plot",
        &p(&svg),
    ];
    let out = rnnc(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    for row in [
        "fell",
        "distance",
        "steps",
        "torso roll RMS",
        "CoP margin min",
        "CoP margin p5",
        "cost of transport",
        "torque saturation",
    ] {
        assert!(table.contains(row), "{row} missing from\n{table}");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid JSON");
    for key in [
        "fell",
        "time_to_fall_s",
        "distance_m",
        "lateral_drift_m",
        "steps",
        "torso_roll_rms_deg",
        "torso_pitch_rms_deg",
        "torso_tilt_max_deg",
        "cop_margin_min_m",
        "cop_margin_p5_m",
        "energy_j",
        "cost_of_transport",
        "torque_saturation_s",
    ] {
        assert!(m.get(key).is_some(), "{key} missing from {m}");
    }
    assert_eq!(m["fell"], serde_json::Value::Bool(false));
    let csv = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = csv.lines();
    let header = lines.next().expect("a header");
    assert!(header.starts_with("t,base_x,base_y,base_z,base_qw"), "{header}");
    assert!(
        header.contains(",l_knee,l_knee_target,") && header.contains(",l_pad_fl,") && header.ends_with("cop_world_y"),
        "{header}"
    );
    let width = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 201, "200 Hz for 1 s, both ends");
    assert!(rows.iter().all(|r| r.split(',').count() == width));
    let page = std::fs::read_to_string(&html).expect("html");
    assert!(page.contains("<canvas"));
    assert!(std::fs::read_to_string(&svg).expect("svg").starts_with("<svg"));
    // The page holds 60 frames per second of run time, or as few as --replay-fps asks for.
    let frames = |page: &str| -> usize {
        let times = page.split("\"t\":[").nth(1).and_then(|rest| rest.split(']').next()).expect("a t array");
        times.split(',').count()
    };
    assert_eq!(frames(&page), 61, "1 s at 60 frames a second, both ends");
    let thin = dir.join("thin.html");
    let out = rnnc(&[
        "run",
        "circuits/biped12/stand.rnn",
        "--robot",
        "biped12",
        "--duration",
        "1",
        "--replay",
        &p(&thin),
        "--replay-fps",
        "10",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(frames(&std::fs::read_to_string(&thin).expect("html")), 11, "1 s at 10 frames a second");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_circuit_with_ports_the_robot_lacks_points_at_them_and_lists_the_valid_names() {
    let f = write_temp("wrong_ports.rnn", "circuit c {\n    input chest_pich;\n    output l_knees(0) = 0.5;\n}\n");
    let out = rnnc(&["run", f.to_str().expect("utf-8"), "--robot", "hoap1", "--duration", "1"]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("hoap1 has no sensor `chest_pich`") && e.contains("wrong_ports.rnn:2:11"), "{e}");
    assert!(e.contains("did you mean `chest_pitch`"), "{e}");
    assert!(e.contains("hoap1 has no joint `l_knees`") && e.contains("wrong_ports.rnn:3:12"), "{e}");
    assert!(e.contains("l_ankle_pitch, l_ankle_roll"), "the valid motor names: {e}");
    remove_temp(&f);
}

#[test]
fn bad_robot_options_are_usage_errors_or_diagnostics() {
    let f = "circuits/biped12/stand.rnn";
    // clap: a bad terrain, a robot option without --robot → exit 2.
    for args in [
        vec!["run", f, "--robot", "biped12", "--terrain", "hill"],
        vec!["run", f, "--robot", "biped12", "--terrain", "stairs:0.02"],
        vec!["run", f, "--terrain", "flat"],
        vec!["run", f, "--metrics", "m.json"],
        vec!["run", f, "--robot", "biped12", "--control-rate", "0"],
        vec!["run", f, "--robot", "biped12", "--solver-iterations", "0"],
        vec!["run", f, "--robot", "biped12", "--replay", "r.html", "--replay-fps", "0"],
        vec!["run", f, "--robot", "biped12", "--replay", "r.html", "--replay-fps", "61"],
        vec!["run", f, "--robot", "biped12", "--replay-fps", "10"],
        vec!["run", f, "--robot", "biped12", "--armature", "-0.001"],
        vec!["run", f, "--armature", "0.001"],
    ] {
        let out = rnnc(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
    }
    // Options that do not fit together, checked by rnnc (`robot::settings`) → exit 2 with a help
    // line, as clap's own usage errors; a file that cannot be written → exit 1.
    for (args, needle, code) in [
        (
            vec!["run", f, "--robot", "biped12", "--physics-rate", "1000", "--control-rate", "300"],
            "not a whole multiple",
            2,
        ),
        (vec!["run", f, "--robot", "biped12", "--dt", "0.01"], "longer than a control tick", 2),
        (vec!["run", f, "--robot", "biped12", "--duration", "1e9"], "physics steps", 2),
        (
            vec!["run", f, "--robot", "biped12", "--duration", "0.1", "--out", "/nonexistent/dir/t.csv"],
            "cannot write",
            1,
        ),
    ] {
        let out = rnnc(&args);
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        let e = text(&out.stderr);
        assert!(e.contains(needle) && e.contains("help"), "{args:?}: {e}");
    }
}

#[test]
fn armature_changes_the_robot_that_a_circuit_runs() {
    // The servos' armature is inertia the physics adds to each link: the same stand, other motion.
    let base = ["run", "circuits/biped12/stand.rnn", "--robot", "biped12", "--duration", "0.3", "--sample", "0.1"];
    let plain = rnnc(&base);
    let heavy = rnnc(&[&base[..], &["--armature", "0.01"]].concat());
    assert!(plain.status.success() && heavy.status.success(), "{}", text(&heavy.stderr));
    assert_ne!(plain.stdout, heavy.stdout, "--armature made no difference");
}

#[test]
fn a_users_own_urdf_runs_like_a_built_in_robot() {
    let text_of = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/biped12.urdf")).expect("urdf");
    let own = write_temp("my_biped.urdf", &text_of.replace("<robot name=\"biped12\"", "<robot name=\"mybot\""));
    let out =
        rnnc(&["run", "circuits/biped12/stand.rnn", "--robot", own.to_str().expect("utf-8"), "--duration", "0.5"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("fell                   no"), "{}", text(&out.stdout));
    remove_temp(&own);
}

#[test]
fn terrains_are_built_and_the_robot_stands_on_a_gentle_slope() {
    for terrain in ["flat", "stairs:0.02:0.12", "slope:3"] {
        let out =
            rnnc(&["run", "circuits/hoap1/stand.rnn", "--robot", "hoap1", "--duration", "1", "--terrain", terrain]);
        assert!(out.status.success(), "{terrain}: {}", text(&out.stderr));
    }
}

#[test]
fn a_run_that_stops_early_still_writes_what_it_recorded() {
    let f = write_temp(
        "boom_robot.rnn",
        "circuit boom {\n    var x(0.01) = 1;\n    x := 3 * x;\n    output l_knee(0) = 0.5;\n    l_knee := 0.5 + 0 * x;\n}\n",
    );
    let csv = std::env::temp_dir().join(format!("rnnc_boom_{}.csv", std::process::id()));
    let out = rnnc(&[
        "run",
        f.to_str().expect("utf-8"),
        "--robot",
        "biped12",
        "--duration",
        "5",
        "--out",
        csv.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(
        e.contains("the run stopped early") && e.contains("`x`") && e.contains("what was recorded up to then is in"),
        "{e}"
    );
    let rows = std::fs::read_to_string(&csv).expect("the partial trajectory").lines().count();
    assert!(rows > 10 && rows < 1000, "{rows} rows");
    assert!(text(&out.stdout).contains("fell"), "the metrics up to the stop are printed");
    let _ = std::fs::remove_file(&csv);
    remove_temp(&f);
}

/// The columns of a CSV by name, empty cells as `None`.
fn columns(csv: &str) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().expect("a header").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().ok()).collect()).collect();
    (header, rows)
}

#[test]
fn probes_record_the_circuits_neurons_at_every_tick() {
    let dir = std::env::temp_dir().join(format!("rnnc_probe_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("t.csv");
    let out = rnnc(&[
        "run",
        "circuits/bioloid/reflex.rnn",
        "--robot",
        "bioloid",
        "--duration",
        "0.5",
        "--probe",
        "l_knee",
        "--probe",
        "reflex.*",
        "--out",
        csv.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (header, rows) = columns(&std::fs::read_to_string(&csv).expect("csv"));
    let probes: Vec<&str> = header.iter().filter(|h| h.starts_with("probe:")).map(String::as_str).collect();
    // Declaration order, not the order asked for; the output `l_knee` is a column apart from the
    // joint's own `l_knee` (its angle).
    assert_eq!(probes, ["probe:reflex.cop_in", "probe:reflex.cop", "probe:reflex.fix", "probe:l_knee"]);
    assert!(header.iter().any(|h| h == "l_knee"));
    assert_eq!(rows.len(), 101, "every control tick of 0.5 s at 200 Hz");
    let col = |name: &str| header.iter().position(|h| h == name).expect("a column");
    let (cop_x, cop_in, cop, fix, knee) = (
        col("cop_x"),
        col("probe:reflex.cop_in"),
        col("probe:reflex.cop"),
        col("probe:reflex.fix"),
        col("probe:l_knee"),
    );
    let mut moved = false;
    for r in &rows {
        let v = |k: usize| r[k].expect("a number");
        // The reflex's input is the sensor as the circuit read it, and `fix` is dead: -k * cop in
        // the same tick.
        assert_eq!(v(cop_in), v(cop_x), "{r:?}");
        assert!((v(fix) + 15.0 * v(cop)).abs() <= 1e-12 * v(fix).abs().max(1e-300), "{r:?}");
        assert_eq!(v(knee), 0.5, "the knee's output is 2a");
        moved |= v(cop) != 0.0;
    }
    assert!(moved, "the lagged CoP reading follows the sensor");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn probe_all_takes_every_neuron_and_a_probe_that_matches_nothing_is_a_diagnostic() {
    let dir = std::env::temp_dir().join(format!("rnnc_probe_all_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("all.csv");
    let base = ["run", "circuits/bioloid/reflex.rnn", "--robot", "bioloid", "--duration", "0.05"];
    let out = rnnc(&[&base[..], &["--probe-all", "--out", csv.to_str().expect("utf-8")]].concat());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (header, _) = columns(&std::fs::read_to_string(&csv).expect("csv"));
    // The input cop_x, the reflex's three neurons and the six outputs.
    assert_eq!(header.iter().filter(|h| h.starts_with("probe:")).count(), 10, "{header:?}");
    for (pattern, phrases) in [
        ("nosuch", vec!["--probe `nosuch` matches no neuron of circuit `reflex_stand`", "`reflex.fix`"]),
        ("reflex.fx", vec!["did you mean `reflex.fix`?"]),
        ("zz*", vec!["--probe `zz*` matches no neuron", "`*` matches any characters"]),
    ] {
        let out = rnnc(&[&base[..], &["--probe", pattern, "--out", csv.to_str().expect("utf-8")]].concat());
        assert_eq!(out.status.code(), Some(1), "{pattern}: {}", text(&out.stderr));
        let e = common::unwrapped(&out.stderr);
        for phrase in phrases {
            assert!(e.contains(phrase), "{pattern}: no {phrase:?} in {e}");
        }
        assert!(!e.contains("panicked"), "{e}");
    }
    // Without a robot there is nothing to probe: a usage error.
    let out = rnnc(&["run", "circuits/bioloid/reflex.rnn", "--probe", "x"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
