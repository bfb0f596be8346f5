//! The standard library: the circuits of stdlib/*.rnn, embedded in the binary.
//!
//! Each file holds one circuit named like the file (`sine`, `lag`, `pid`...). A program may
//! `inst` any of them by name without a file of its own; the front end looks names up here
//! after the circuits of the program itself. docs/stdlib.md lists params, ports and solutions.

/// One embedded stdlib file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StdFile {
    /// The circuit's name, which is also the file's stem (`stdlib/<name>.rnn`).
    pub name: &'static str,
    /// The file's text.
    pub source: &'static str,
}

macro_rules! std_files {
    ($($name:literal),* $(,)?) => {
        &[$(StdFile { name: $name, source: include_str!(concat!("../stdlib/", $name, ".rnn")) }),*]
    };
}

/// Every stdlib file, sorted by name.
pub const FILES: &[StdFile] = std_files![
    "delay",
    "dense",
    "differentiator",
    "gru",
    "integrator",
    "lag",
    "lstm",
    "mathieu",
    "pd",
    "pid",
    "play",
    "poly",
    "sine",
    "switch",
    "threshold",
];

/// The stdlib file defining circuit `name`.
pub fn get(name: &str) -> Option<&'static StdFile> {
    FILES.iter().find(|f| f.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_sorted_unique_and_match_their_circuit() {
        assert!(FILES.windows(2).all(|w| w[0].name < w[1].name));
        for f in FILES {
            assert!(f.source.contains(&format!("circuit {} {{", f.name)), "{}", f.name);
            assert_eq!(get(f.name), Some(f));
        }
        assert_eq!(get("nope"), None);
    }
}
