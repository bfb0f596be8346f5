//! Helpers shared by the property tests of the input parsers (URDF, search specs): random damage
//! to a valid text, and the check that every diagnostic's labels lie inside the text.

use crate::diag::Diag;
use crate::source::SourceMap;

/// Applies one random edit at byte `at` (moved back to a character boundary): `kind` 0 deletes
/// up to `len` bytes, 1 inserts `insert`, 2 replaces up to `len` bytes with it, and any other
/// value duplicates them.
pub fn damage(t: &mut String, at: proptest::sample::Index, len: usize, kind: u8, insert: &str) {
    let mut start = at.index(t.len().max(1)).min(t.len());
    while !t.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = (start + len).min(t.len());
    while !t.is_char_boundary(end) {
        end -= 1;
    }
    match kind {
        0 => t.replace_range(start..end, ""),
        1 => t.insert_str(start, insert),
        2 => t.replace_range(start..end, insert),
        _ => {
            let dup = t.get(start..end).unwrap_or("").to_string();
            t.insert_str(start, &dup)
        }
    }
}

/// Every label of `diags` lies inside its file, on character boundaries.
pub fn assert_spans_inside(map: &SourceMap, diags: &[Diag]) {
    for d in diags {
        for l in &d.labels {
            let text = &map.get(l.span.file).text;
            assert!(l.span.start <= l.span.end && l.span.end <= text.len(), "label outside its file: {d:#?}");
            assert!(
                text.is_char_boundary(l.span.start) && text.is_char_boundary(l.span.end),
                "label inside a character: {d:#?}"
            );
        }
    }
}
