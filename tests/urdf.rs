//! The URDF reader through the public API: the shipped robots load, and a broken robot file is
//! reported the way users see it (file:line:col, the marked text, the help).

use rnnc::diag::render;
use rnnc::robot::urdf;
use rnnc::source::SourceMap;

#[test]
fn shipped_robots_load_from_their_names() {
    for name in urdf::BUILTIN {
        let (file_name, text) = urdf::builtin(name).expect("a shipped robot");
        // The compiled-in text is the file in the repository.
        let on_disk = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file_name))
            .expect("the robot file");
        assert_eq!(on_disk, text, "{file_name}");
        let mut map = SourceMap::new();
        let file = map.add(file_name, text);
        let model = urdf::parse(&map, file).unwrap_or_else(|d| panic!("{name}: {d:#?}"));
        assert_eq!(model.name, name);
        assert!(model.links.iter().all(|l| l.mass > 0.0));
        assert_eq!(model.feet(), ["l", "r"]);
        assert!(!model.provenance.text.is_empty());
        let motors = model.motors().count();
        assert_eq!(
            motors,
            match name {
                "hoap1" => 20,
                "bioloid" => 18,
                _ => 12,
            }
        );
    }
}

#[test]
fn a_broken_robot_is_reported_in_place() {
    let (_, text) = urdf::builtin("biped12").expect("biped12");
    let typo = "<parent link=\"l_thihg\"/>";
    let broken = text.replacen("<parent link=\"l_thigh\"/>", typo, 1);
    let mut map = SourceMap::new();
    let file = map.add("broken.urdf", broken.clone());
    let diags = urdf::parse(&map, file).expect_err("a typo in a link name");
    assert_eq!(diags.len(), 1, "{diags:#?}");
    let d = &diags[0];
    assert_eq!(d.code, urdf::code::UNKNOWN_NAME);
    let at = broken.find(typo).expect("the typo") + "<parent ".len();
    let (line, col) = map.line_col(file, at);
    let shown = render(d, &map, false);
    assert!(shown.contains(&format!("broken.urdf:{line}:{col}")), "{shown}");
    assert!(shown.contains("unknown link `l_thihg`"), "{shown}");
    assert!(shown.contains("did you mean `l_thigh`"), "{shown}");
}

#[test]
fn every_problem_of_a_file_is_reported() {
    let text = r#"<robot name="bad" xmlns:rnnc="https://rnnc.dev/urdf">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>
  <link name="arm"><visual><geometry><mesh filename="arm.stl"/></geometry></visual></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="arm"/></joint>
  <rnnc:servo joint="*" kp="fast"/>
</robot>"#;
    let mut map = SourceMap::new();
    let file = map.add("bad.urdf", text);
    let diags = urdf::parse(&map, file).expect_err("four problems");
    let codes: Vec<&str> = diags.iter().map(|d| d.code).collect();
    // The mesh, the prismatic joint, the unreadable kp, and `arm`, which has no mass.
    let want = [urdf::code::UNSUPPORTED, urdf::code::UNSUPPORTED, urdf::code::NUMBER, urdf::code::MASS];
    assert_eq!(codes, want, "{diags:#?}");
    for d in &diags {
        let out = render(d, &map, false);
        assert!(out.contains("bad.urdf:") && d.help.is_some(), "{out}");
    }
}
