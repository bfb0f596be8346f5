//! Name suggestions for typos: the one "did you mean `y2`?" of every unknown-name message.
//!
//! Names are compared after [`normalize`] (case folded, the separators `_`, `-` and `.` dropped),
//! by the optimal-string-alignment distance, in which swapping two neighbouring characters is
//! one edit (`tahn` → `tanh`). So `y_2`, `Y2` and `yy2` all find `y2`. How many edits a name
//! may be away grows with its length ([`max_edits`]): names of one or two characters must match
//! up to case and separators, so `x` never suggests `y` nor `y3` `y1` (a help listing the names
//! serves better there), and unrelated names suggest nothing.

/// How many edits a name of `len` characters (after [`normalize`]) may be from a suggestion.
fn max_edits(len: usize) -> usize {
    match len {
        0..=2 => 0,
        3..=4 => 1,
        5..=8 => 2,
        _ => 3,
    }
}

/// The name as it is compared: lower case, without `_`, `-` and `.`.
pub fn normalize(name: &str) -> String {
    name.chars().filter(|c| !is_separator(*c)).flat_map(char::to_lowercase).collect()
}

fn is_separator(c: char) -> bool {
    matches!(c, '_' | '-' | '.')
}

/// Up to `max` of `candidates` close enough to `name` to be what was meant, best first: fewest
/// edits, then the highest Jaro–Winkler similarity of the names as written, then the order given.
/// A candidate equal to `name` itself is not a suggestion.
pub fn close_names<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>, max: usize) -> Vec<&'a str> {
    let key = normalize(name);
    let key_len = key.chars().count();
    let limit = max_edits(key_len);
    let mut other = String::new();
    let mut scored: Vec<(usize, f64, usize, &str)> = Vec::new();
    for (i, c) in candidates.into_iter().enumerate() {
        if c == name {
            continue;
        }
        other.clear();
        other.extend(c.chars().filter(|c| !is_separator(*c)).flat_map(char::to_lowercase));
        // Names whose lengths differ by more than the limit are further than it: skip the
        // distance (a scope may hold 100,000 names).
        if other.chars().count().abs_diff(key_len) > limit {
            continue;
        }
        let d = strsim::osa_distance(&key, &other);
        if d <= limit {
            scored.push((d, strsim::jaro_winkler(name, c), i, c));
        }
    }
    scored.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
    let mut out: Vec<&str> = Vec::new();
    for (_, _, _, c) in scored {
        if out.len() == max {
            break;
        }
        // The same name listed twice (a circuit's members, say) is one suggestion.
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// The closest of `candidates` to `name`, if it is close enough to be a likely typo.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    close_names(name, candidates, 1).first().map(|c| c.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(name: &str, candidates: &[&str]) -> Option<String> {
        suggest(name, candidates.iter().copied())
    }

    #[test]
    fn case_separators_and_one_extra_letter_find_the_name() {
        let names = ["y1", "y2", "osc", "tau"];
        for typo in ["y_2", "Y2", "yy2", "y-2", "Y_2"] {
            assert_eq!(s(typo, &names).as_deref(), Some("y2"), "{typo}");
        }
    }

    #[test]
    fn a_transposition_is_one_edit() {
        assert_eq!(s("tahn", &["tanh", "exp", "abs"]).as_deref(), Some("tanh"));
        assert_eq!(s("qiut", &["quit", "help", "run"]).as_deref(), Some("quit"));
        // Plain Levenshtein counts the swap twice: `ab` would be two edits from `ba`, too many
        // for a name this short.
        assert_eq!(strsim::levenshtein("tahn", "tanh"), 2);
    }

    #[test]
    fn dots_and_underscores_are_interchangeable() {
        assert_eq!(s("osc_y1", &["osc.y1", "osc.y2"]).as_deref(), Some("osc.y1"));
        assert_eq!(s("oscy1", &["osc.y1"]).as_deref(), Some("osc.y1"));
    }

    #[test]
    fn unrelated_names_suggest_nothing() {
        let names = ["y1", "y2", "osc", "tau", "sigmoid"];
        for other in ["x", "foo", "speed", "z9", "bar", "log", "omega"] {
            assert_eq!(s(other, &names), None, "{other}");
        }
        // A one-letter name is never "corrected" to another letter, nor `y3` to `y1`.
        assert_eq!(s("a", &["b", "c"]), None);
        assert_eq!(s("y3", &["y1", "y2"]), None);
        assert_eq!(s("A", &["a", "b"]).as_deref(), Some("a"));
        assert_eq!(s("y2", &[]), None);
    }

    #[test]
    fn the_name_itself_is_no_suggestion() {
        assert_eq!(s("y2", &["y2"]), None);
        assert_eq!(s("y2", &["y2", "Y2"]).as_deref(), Some("Y2"));
    }

    #[test]
    fn fewest_edits_win_then_similarity_then_order() {
        // `y2` is 0 edits from `Y2` and 1 from `y3`.
        assert_eq!(s("Y2", &["y3", "y2"]).as_deref(), Some("y2"));
        // Equal distance: Jaro–Winkler prefers the shared prefix.
        assert_eq!(close_names("kneee", ["knee", "kneel"], 3), vec!["knee", "kneel"]);
        assert_eq!(close_names("abc", ["abd", "abe"], 3), vec!["abd", "abe"]);
        assert_eq!(close_names("yx1", ["yx2", "yx2", "yx3"], 3), vec!["yx2", "yx3"]);
        assert_eq!(close_names("yx1", ["yx2", "yx3", "yx4"], 2), vec!["yx2", "yx3"]);
    }

    #[test]
    fn longer_names_allow_more_edits() {
        assert_eq!(s("sigmod", &["sigmoid"]).as_deref(), Some("sigmoid"));
        assert_eq!(s("left_hip_pich", &["left_hip_pitch", "right_hip_pitch"]).as_deref(), Some("left_hip_pitch"));
        assert_eq!(s("integratr", &["integrator", "differentiator"]).as_deref(), Some("integrator"));
        assert_eq!(s("amplitude", &["phase", "omega"]), None);
    }
}
