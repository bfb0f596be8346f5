//! The one wildcard matcher: `rnnc train`'s param and column patterns and `--probe`'s neuron
//! names. `*` is any run of characters (dots included, so `reflex.*` takes a nested instance's
//! members too), `?` any one character, and every other character is literal, so an array
//! element `x[3]` is named as it is written.

/// Whether `name` matches the glob `pattern`.
pub fn matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // The two-pointer match with one backtrack point (the last `*`): linear in practice and
    // never exponential, whatever the pattern. A `*` in the pattern is always a wildcard, even
    // facing a literal `*` in the name.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || (p[i] != '*' && p[i] == n[j])) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// Whether `s` has a wildcard (and so may match many names, or none without being a typo).
pub fn is_pattern(s: &str) -> bool {
    s.contains(['*', '?'])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stars_and_single_characters_are_the_only_wildcards() {
        for (p, n, want) in [
            ("reflex.*", "reflex.cop", true),
            ("reflex.*", "reflex.inner.fix", true),
            ("reflex.*", "reflex", false),
            ("c_*", "c_h1_r_hip", true),
            ("c_*", "d_h1", false),
            ("*", "", true),
            ("a?c", "abc", true),
            ("a?c", "ac", false),
            ("y?", "y10", false),
            ("*.y*", "osc.y1", true),
            ("*_h1*", "d_h1_h2", true),
            ("w", "w", true),
            ("w", "ww", false),
            ("x[3]", "x[3]", true),
            ("x[3]", "x3", false),
            ("a*b*c", "aXXbYYc", true),
            ("a*b*c", "aXXbYY", false),
            ("*a*b", "xaybzb", true),
            ("*a*b", "xaybz", false),
            // A star facing a literal star still backtracks: `a*` takes all of `a*b`.
            ("a*", "a*b", true),
        ] {
            assert_eq!(matches(p, n), want, "{p} {n}");
        }
        // No exponential backtracking on a hostile pattern.
        assert!(!matches(&"*a".repeat(30), &"a".repeat(29)));
        assert!(is_pattern("w*") && is_pattern("w?") && !is_pattern("w[1]"));
    }
}
