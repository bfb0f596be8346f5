//! Tests of the URDF reader: the shipped robots' figures, welding, and a diagnostic for every
//! kind of mistake, each pointing at the right place.

mod builtins;
mod errors;
mod welding;

use super::{BUILTIN, builtin, parse};
use crate::diag::Diag;
use crate::robot::model::RobotModel;
use crate::source::{FileId, SourceMap};
use proptest::prelude::*;

pub(super) fn load(text: &str) -> (SourceMap, FileId) {
    let mut map = SourceMap::new();
    let file = map.add("test.urdf", text);
    (map, file)
}

pub(super) fn builtin_model(name: &str) -> RobotModel {
    let (file_name, text) = builtin(name).expect("a builtin robot");
    let mut map = SourceMap::new();
    let file = map.add(file_name, text);
    match parse(&map, file) {
        Ok(m) => m,
        Err(diags) => {
            let shown: Vec<String> = diags.iter().map(|d| crate::diag::render(d, &map, false)).collect();
            panic!("{name} does not parse:\n{}", shown.join("\n"));
        }
    }
}

/// The diagnostics of a text that must not parse.
pub(super) fn errors(text: &str) -> (SourceMap, Vec<Diag>) {
    let (map, file) = load(text);
    match parse(&map, file) {
        Ok(_) => panic!("parsed, but should not have:\n{text}"),
        Err(d) => (map, d),
    }
}

/// The one diagnostic with this code, and the text its primary label marks.
pub(super) fn the<'m>(map: &'m SourceMap, diags: &[Diag], code: &str) -> (Diag, &'m str) {
    let found: Vec<&Diag> = diags.iter().filter(|d| d.code == code).collect();
    let [d] = found.as_slice() else { panic!("expected one `{code}` diagnostic, got {diags:#?}") };
    let span = d.primary().expect("a label");
    assert!(d.help.is_some(), "no help: {d:#?}");
    ((*d).clone(), map.snippet(span))
}

pub(super) fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

pub(super) const INERTIAL: &str =
    r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial>"#;

/// A valid two-link robot; tests break it by replacing pieces of it.
pub(super) fn base() -> String {
    format!(
        r#"<robot name="t" xmlns:rnnc="https://rnnc.dev/urdf">
  <link name="base">{INERTIAL}</link>
  <link name="arm">{INERTIAL}</link>
  <joint name="elbow" type="revolute">
<parent link="base"/>
<child link="arm"/>
<origin xyz="0 0 0.1" rpy="0 0 0"/>
<axis xyz="0 1 0"/>
<limit lower="-1" upper="1" effort="2" velocity="3"/>
  </joint>
</robot>
"#
    )
}

pub(super) fn with(old: &str, new: &str) -> String {
    let b = base();
    assert!(b.contains(old), "the base robot has no `{old}`");
    b.replacen(old, new, 1)
}

/// Every diagnostic's spans lie inside the text, on character boundaries.
fn check_any(text: &str) {
    let (map, file) = load(text);
    if let Err(d) = parse(&map, file) {
        assert!(!d.is_empty());
        crate::fuzz::assert_spans_inside(&map, &d);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,400}") {
        check_any(&text);
    }

    #[test]
    fn random_markup_never_panics(text in "[<>/=\" a-z0-9.:\\-\n]{0,300}") {
        check_any(&format!("<robot name=\"r\" xmlns:rnnc=\"https://rnnc.dev/urdf\">{text}</robot>"));
    }

    #[test]
    fn mangled_robots_never_panic(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..40, 0u8..4, "[<>/=\"' a-z0-9.\\-é]{0,8}"), 1..6),
    ) {
        let (_, text) = builtin(BUILTIN[which]).expect("builtin");
        let mut t = text.to_string();
        for (at, len, kind, insert) in edits {
            crate::fuzz::damage(&mut t, at, len, kind, &insert);
        }
        check_any(&t);
    }
}
