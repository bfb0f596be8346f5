//! Every kind of mistake gives a diagnostic with a help, marking the right text.

use super::super::{MAX_DIAGS, code};
use super::{INERTIAL, errors, load, parse, the, with};
use crate::source::Span;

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

    let (map, d) = errors(&with("ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\"", "ixx=\"0.01\" iyy=\"0.01\" izz=\"0.05\""));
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
    let (map, d) = errors(&with("<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/>", "<origin xyz=\"0 0 abc\" rpy=\"0 0 0\"/>"));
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

    let (map, d) = errors(&with("</robot>", "<rnnc:physics servo=\"fast\"/></robot>"));
    let (diag, marked) = the(&map, &d, code::VALUE);
    assert_eq!(marked, "servo=\"fast\"");
    assert!(diag.message.contains("motor and pd"), "{}", diag.message);
    assert!(diag.help.as_deref().is_some_and(|h| h.contains("servo=\"pd\"")));
}

#[test]
fn the_physics_element_names_a_servo_model_with_or_without_iterations() {
    use crate::robot::model::ServoModel;
    let model = |text: &str| {
        let (map, file) = load(text);
        parse(&map, file).unwrap_or_else(|d| panic!("parses: {d:#?}"))
    };
    let m = model(&with("</robot>", "<rnnc:physics servo=\"pd\"/></robot>"));
    assert_eq!((m.servo, m.solver_iterations), (Some(ServoModel::Pd), None));
    let m = model(&with("</robot>", "<rnnc:physics servo=\"motor\" solver_iterations=\"2\"/></robot>"));
    assert_eq!((m.servo, m.solver_iterations), (Some(ServoModel::Motor), Some(2)));
    let m = model(&with("</robot>", "<rnnc:physics solver_iterations=\"8\"/></robot>"));
    assert_eq!((m.servo, m.solver_iterations), (None, Some(8)));
    // Neither: the iterations are what it lacks.
    let (map, d) = errors(&with("</robot>", "<rnnc:physics/></robot>"));
    let (diag, _) = the(&map, &d, code::STRUCTURE);
    assert!(diag.message.contains("solver_iterations"), "{}", diag.message);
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
    let second = "<joint name=\"again\" type=\"fixed\"><parent link=\"base\"/><child link=\"arm\"/></joint></robot>";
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
