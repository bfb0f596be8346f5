//! A program's outputs that are products of two slots (a weight's gradient in one step: a gate's
//! adjoint times an input), as runs of arithmetic progressions: a layer's weights give long runs
//! (consecutive outputs, one factor stepping through the gates' adjoints, the other fixed), which
//! the loop streams through instead of reading three indices per output.

use super::JitError;

/// `out[o + i] = values[a + i * da] * values[b + i * db]` for `i` in `0..len`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Run {
    o: usize,
    a: usize,
    da: isize,
    b: usize,
    db: isize,
    len: usize,
}

/// The product outputs of a program, checked against its buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Products {
    runs: Vec<Run>,
    /// The buffer lengths the indices were checked against.
    values_len: usize,
    out_len: usize,
}

impl Products {
    /// Runs of `triples` (`(out, a, b)`: `out[out] = values[a] * values[b]`), each index checked
    /// against `out_len` and `values_len`.
    pub(crate) fn new(mut triples: Vec<(u32, u32, u32)>, out_len: usize, values_len: usize) -> Result<Self, JitError> {
        let fits = |k: u32, len: usize| (k as usize) < len;
        if !triples.iter().all(|&(o, a, b)| fits(o, out_len) && fits(a, values_len) && fits(b, values_len)) {
            return Err(JitError::InvalidCircuit("a product reads or writes outside the buffers".into()));
        }
        triples.sort_unstable();
        let mut runs: Vec<Run> = Vec::new();
        for (o, a, b) in triples {
            let (o, a, b) = (o as usize, a as usize, b as usize);
            if let Some(r) = runs.last_mut()
                && r.o + r.len == o
            {
                let n = r.len as isize;
                let (da, db) = (a as isize - r.a as isize, b as isize - r.b as isize);
                // The second entry sets the strides; later ones must keep them.
                let (da, db) = if n == 1 { (da, db) } else { (r.da, r.db) };
                if a as isize == r.a as isize + da * n && b as isize == r.b as isize + db * n {
                    (r.da, r.db) = (da, db);
                    r.len += 1;
                    continue;
                }
            }
            runs.push(Run { o, a, da: 0, b, db: 0, len: 1 });
        }
        Ok(Products { runs, values_len, out_len })
    }

    /// Writes every product into `out`.
    ///
    /// # Panics
    ///
    /// If `values` or `out` is shorter than the lengths `new` checked the indices against.
    pub(crate) fn run(&self, values: &[f64], out: &mut [f64]) {
        assert!(values.len() >= self.values_len && out.len() >= self.out_len, "buffers too short");
        for r in &self.runs {
            let (mut a, mut b) = (r.a as isize, r.b as isize);
            for y in &mut out[r.o..r.o + r.len] {
                // SAFETY: every index of a run is one of the triples `new` checked against
                // `values_len` (asserted above).
                *y = unsafe { values.get_unchecked(a as usize) * values.get_unchecked(b as usize) };
                a += r.da;
                b += r.db;
            }
        }
    }

    /// Number of runs.
    #[cfg(test)]
    fn runs(&self) -> usize {
        self.runs.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Products over `values`, by the triples one by one.
    fn direct(triples: &[(u32, u32, u32)], values: &[f64], out: &mut [f64]) {
        for &(o, a, b) in triples {
            out[o as usize] = values[a as usize] * values[b as usize];
        }
    }

    #[test]
    fn runs_compute_every_triple() {
        let values: Vec<f64> = (0..40).map(|k| 0.37 * k as f64 - 3.1).collect();
        let mut triples = Vec::new();
        // A layer: outputs 0..12 step through a (stride 3) with b fixed; then b steps down.
        for i in 0..12u32 {
            triples.push((i, 1 + 3 * i, 38));
        }
        for i in 0..5u32 {
            triples.push((12 + i, 7, 30 - 2 * i));
        }
        // Steps that fit a run's length but not its stride (4 after 1, 3 after 2: stride 1, then 2).
        triples.extend([(21, 0, 10), (22, 1, 10), (23, 4, 10)]);
        // Isolated ones, out of order.
        triples.extend([(20, 0, 0), (18, 39, 2), (19, 5, 5)]);
        let p = Products::new(triples.clone(), 24, values.len()).unwrap();
        assert!(p.runs() <= 7, "{:?}", p.runs);
        let (mut want, mut got) = (vec![f64::NAN; 24], vec![f64::NAN; 24]);
        direct(&triples, &values, &mut want);
        p.run(&values, &mut got);
        assert_eq!(
            want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            got.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn an_index_outside_the_buffers_is_an_error() {
        assert!(Products::new(vec![(0, 0, 9)], 1, 9).is_err());
        assert!(Products::new(vec![(1, 0, 0)], 1, 9).is_err());
    }
}
