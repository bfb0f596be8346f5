//! The seed's data set: Table I's Walk1–3 grid, 864 sequences of 64 samples × 12 joint angles,
//! split 734 / 130 by a seeded shuffle (docs/walk.md §4).
//!
//! Each sequence is two gait cycles of the steady walk from the right step ([`gait::sequence`]),
//! so its second cycle repeats its first: the seed's "(16, 12) right leg forward, then left leg
//! forward (32, 12), again for the second gait cycle: (64, 12)".

use super::gait::{self, JOINTS};
use super::ik::{Leg, OutOfReach};
use super::params::{NAMES, Params, WALKS};
use crate::diag::Diag;
use crate::ir::format_number;
use crate::job::{io_diag, write_atomic};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::path::Path;

/// Rows per sequence: two gait cycles of 32 samples.
pub const ROWS: usize = 64;
/// Sequences in the grid (108 + 108 + 648).
pub const SEQUENCES: usize = 864;
/// Training sequences: the seed's 85 % (734 of 864; 864 × 0.85 = 734.4, rounded down).
pub const TRAIN: usize = 734;
/// Test sequences (the other 130).
pub const TEST: usize = SEQUENCES - TRAIN;

/// Which part of the split a sequence is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Training.
    Train,
    /// Testing.
    Test,
}

impl Split {
    /// `train` or `test`: the folder and the index's word.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// One sequence of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// Its number in the grid, 0–863 (Walk1, then Walk2, then Walk3; each in
    /// [`super::params::WalkSet::grid`] order).
    pub id: usize,
    /// `walk1`, `walk2` or `walk3`.
    pub walk: &'static str,
    /// Its parameters.
    pub params: Params,
    /// Which part of the split it is in.
    pub split: Split,
    /// [`ROWS`] rows of the 12 angles (rad), [`JOINTS`] order.
    pub rows: Vec<[f64; 12]>,
}

impl Sequence {
    /// Its file name, `walkW_NNN.csv`.
    pub fn file_name(&self) -> String {
        format!("{}_{:03}.csv", self.walk, self.id)
    }

    /// Its path below the data folder: `train/…` or `test/…`.
    pub fn path(&self) -> String {
        format!("{}/{}", self.split.name(), self.file_name())
    }

    /// The CSV: header `t,<joints>`, then one row per sample, `t` the sample number; numbers
    /// are written in their shortest form that reads back to the same `f64`.
    pub fn csv(&self) -> String {
        let mut s = String::from("t");
        for j in JOINTS {
            s.push(',');
            s.push_str(j);
        }
        s.push('\n');
        for (n, row) in self.rows.iter().enumerate() {
            s.push_str(&n.to_string());
            for v in row {
                s.push(',');
                s.push_str(&format_number(*v));
            }
            s.push('\n');
        }
        s
    }
}

/// For each sequence id, whether it is in the test part: the ids shuffled by Fisher–Yates with
/// ChaCha8 seeded by `seed` (from the last position down, swapping with position
/// `next_u64 % (i + 1)`); the first [`TRAIN`] of the shuffled order train, the rest test.
pub fn split(seed: u64) -> Vec<Split> {
    let mut order: Vec<usize> = (0..SEQUENCES).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in (1..SEQUENCES).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let mut out = vec![Split::Train; SEQUENCES];
    for &id in &order[TRAIN..] {
        out[id] = Split::Test;
    }
    out
}

/// The whole grid with its split, the angles from the inverse kinematics of `leg`.
pub fn build(leg: &Leg, seed: u64) -> Result<Vec<Sequence>, Box<(Params, OutOfReach)>> {
    let parts = split(seed);
    let mut out = Vec::with_capacity(SEQUENCES);
    for w in WALKS {
        for params in w.grid() {
            let id = out.len();
            let rows = gait::sequence(&params, leg, ROWS).map_err(|e| Box::new((params, e)))?;
            out.push(Sequence { id, walk: w.name, params, split: parts[id], rows });
        }
    }
    Ok(out)
}

/// `index.csv`: one row per sequence: `id,walk,split,file`, then every parameter ([`NAMES`]).
pub fn index_csv(seqs: &[Sequence]) -> String {
    let mut s = String::from("id,walk,split,file");
    for n in NAMES {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for q in seqs {
        s.push_str(&format!("{},{},{},{}", q.id, q.walk, q.split.name(), q.path()));
        for (_, v) in q.params.pairs() {
            s.push(',');
            s.push_str(&format_number(v));
        }
        s.push('\n');
    }
    s
}

/// Writes `seqs` into `dir`: `train/` and `test/` (made if missing) with one CSV per sequence,
/// and `index.csv`, every file atomically. A sequence file left in the other part by an earlier
/// run with another seed is removed, so that the folders hold exactly this split; no other file
/// is touched.
pub fn write(dir: &Path, seqs: &[Sequence]) -> Result<(), Diag> {
    if dir.exists() && !dir.is_dir() {
        return Err(Diag::error("rnnc::io", format!("`{}` is a file, not a folder", dir.display()))
            .help("--data names the folder that gets train/, test/ and index.csv"));
    }
    for part in [Split::Train, Split::Test] {
        let sub = dir.join(part.name());
        std::fs::create_dir_all(&sub).map_err(|e| {
            Diag::error("rnnc::io", format!("cannot make the folder `{}`: {e}", sub.display()))
                .help("choose a --data folder you can write to")
        })?;
    }
    for q in seqs {
        let other = match q.split {
            Split::Train => Split::Test,
            Split::Test => Split::Train,
        };
        let stale = dir.join(other.name()).join(q.file_name());
        if stale.exists() {
            std::fs::remove_file(&stale).map_err(|e| io_diag(&stale, e))?;
        }
        write_atomic(&dir.join(q.path()), q.csv().as_bytes())?;
    }
    write_atomic(&dir.join("index.csv"), index_csv(seqs).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEG: Leg = Leg { thigh: 0.11, shank: 0.11 };

    #[test]
    fn the_split_is_734_and_130_and_depends_on_the_seed() {
        let a = split(0);
        assert_eq!(a.iter().filter(|s| **s == Split::Test).count(), TEST);
        assert_eq!(TEST, 130);
        assert_eq!(a, split(0));
        assert_ne!(a, split(1));
    }

    #[test]
    fn the_csv_reads_back_exactly() {
        let seqs = build(&LEG, 0).unwrap();
        let q = &seqs[500];
        let text = q.csv();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap().split(',').count(), 13);
        for (n, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells[0], n.to_string());
            for (k, c) in cells[1..].iter().enumerate() {
                assert_eq!(c.parse::<f64>().unwrap().to_bits(), q.rows[n][k].to_bits());
            }
        }
        let index = index_csv(&seqs);
        assert_eq!(index.lines().count(), SEQUENCES + 1);
        assert!(index.lines().nth(1).unwrap().starts_with("0,walk1,"));
    }
}
