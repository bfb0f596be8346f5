//! The CSR shape's row sums eight rows at a time, with AVX-512 ([`Slices`]).
//!
//! A sparse circuit's rows mostly share one short length. Cut the rows into slices of
//! [`WIDTH`] consecutive rows; where a slice's rows all have `K` terms, its `k`-th terms are
//! stored side by side (weights as one cache line, slots as eight `u32`s), and the slice is
//! summed in one register: `acc = -0.0`, then `acc = acc + w_k * x_k` for `k = 0..K`, which is,
//! lane by lane, the scalar loop's `acc += w * x` in entry order. No multiply–add is fused, so
//! every row's sum has the scalar loop's bits.
//!
//! What the row loop spends its time on is loads: a slot, a weight and a state per term. Here a
//! term of eight rows loads its eight weights at once and its eight states one of three ways
//! ([`Fetch`]): one load when the slots are eight consecutive ones (a relaxing drive's `-V`, say);
//! one load and a permutation when they fall in a window of eight (couplings between neighbours,
//! the sine pairs of an oscillator bank); a gather otherwise. Slices whose rows differ in length,
//! and the last rows when there are not eight, are summed by the scalar loop.

use super::avx512;
use super::lines::Lines;

/// Rows per slice: the f64 lanes of an AVX-512 register.
pub(crate) const WIDTH: usize = 8;

/// How the eight states of one term of a slice are loaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fetch {
    /// The slots are `base..base + 8`: one load.
    Run(u32),
    /// The slots lie in `base..base + 8`: one load, permuted by the term's offsets.
    Window(u32),
    /// Anywhere: a gather by the term's slots.
    Gather,
}

/// The rows of one CSR table in slices, and their weights transposed.
pub(crate) struct Slices {
    /// Slice `s`'s terms are `first[s]..first[s + 1]`; a slice summed by the scalar loop has none.
    first: Vec<u32>,
    /// Whether slice `s` is summed here.
    vector: Vec<bool>,
    /// Per term.
    fetch: Vec<Fetch>,
    /// Per term, eight entries: the slots (gathers) or the offsets in the window (windows).
    cols: Vec<u32>,
    /// Per term, eight entries: the weights, refreshed by [`Slices::reweigh`].
    weights: Lines,
    /// The `values` slots the sums read are below this.
    min_len: usize,
}

impl Slices {
    /// The slices of the CSR table `row_start`/`cols`, whose sums read `values` slots below
    /// `min_len`; `None` when no slice of eight rows has one length, or the CPU has no AVX-512
    /// (or `vector` is false: the tests' way to compare with the scalar loop).
    pub(crate) fn new(row_start: &[u32], cols: &[u32], min_len: usize, vector: bool) -> Option<Slices> {
        if !vector || !avx512() || min_len >= i32::MAX as usize {
            return None;
        }
        let n = row_start.len().saturating_sub(1);
        let mut s = Slices {
            first: vec![0],
            vector: Vec::with_capacity(n / WIDTH),
            fetch: Vec::new(),
            cols: Vec::new(),
            weights: Lines::zeros(0),
            min_len,
        };
        for lo in (0..n / WIDTH).map(|s| s * WIDTH) {
            let start = |l: usize| row_start[lo + l] as usize;
            let k = start(1) - start(0);
            let uniform = k > 0 && (0..WIDTH).all(|l| row_start[lo + l + 1] as usize - start(l) == k);
            s.vector.push(uniform);
            if uniform {
                for j in 0..k {
                    let slots: [u32; WIDTH] = std::array::from_fn(|l| cols[start(l) + j]);
                    s.push_term(slots, min_len);
                }
            }
            s.first.push(s.fetch.len() as u32);
        }
        if !s.vector.iter().any(|&v| v) {
            return None;
        }
        s.weights = Lines::zeros(s.cols.len());
        Some(s)
    }

    /// Appends one term of a slice: its eight slots.
    fn push_term(&mut self, slots: [u32; WIDTH], min_len: usize) {
        let lowest = slots.iter().copied().min().unwrap_or(0) as usize;
        // A window must lie inside the slots the sums may read.
        let base = lowest.min(min_len.saturating_sub(WIDTH));
        let run = (0..WIDTH).all(|l| slots[l] as usize == lowest + l);
        let fits = min_len >= WIDTH && slots.iter().all(|&c| (c as usize) < base + WIDTH);
        let fetch = match (run, fits) {
            (true, _) => Fetch::Run(lowest as u32),
            (false, true) => Fetch::Window(base as u32),
            (false, false) => Fetch::Gather,
        };
        self.fetch.push(fetch);
        self.cols.extend(slots.iter().map(|&c| if fits { c - base as u32 } else { c }));
    }

    /// Copies the weights of the CSR table the slices were made from (`row_start` its rows,
    /// `weights` indexed as its `cols`) into the slices.
    pub(crate) fn reweigh(&mut self, row_start: &[u32], weights: &[f64]) {
        for (s, _) in self.vector.iter().enumerate().filter(|&(_, &v)| v) {
            let (a, b) = (self.first[s] as usize, self.first[s + 1] as usize);
            for (j, t) in (a..b).enumerate() {
                for l in 0..WIDTH {
                    self.weights[t * WIDTH + l] = weights[row_start[s * WIDTH + l] as usize + j];
                }
            }
        }
    }

    /// `r[i - lo]` = the sum of row `i` for the rows `lo..lo + r.len()` (`lo` a multiple of
    /// [`WIDTH`]); the rows not in a summed slice go to `scalar(first row, their sums)`.
    #[inline(always)]
    pub(crate) fn sums(&self, v: &[f64], r: &mut [f64], lo: usize, scalar: impl FnMut(usize, &mut [f64])) {
        assert!(lo.is_multiple_of(WIDTH), "a block of rows starts inside a slice");
        assert!(v.len() >= self.min_len, "stage state too short");
        // SAFETY: `new` returns slices only where the CPU has AVX-512; `v` holds every slot the
        // table reads (below `min_len`, asserted), and `new` kept windows below it too.
        unsafe { self.sums_avx512(v, r, lo, scalar) }
    }

    #[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx512f"))]
    unsafe fn sums_avx512(&self, v: &[f64], r: &mut [f64], lo: usize, mut scalar: impl FnMut(usize, &mut [f64])) {
        let hi = lo + r.len();
        // The rows since the last summed slice, not yet summed.
        let mut pending = lo;
        let mut s = lo / WIDTH;
        while (s + 1) * WIDTH <= hi && s < self.vector.len() {
            if self.vector[s] {
                let row = s * WIDTH;
                if pending < row {
                    scalar(pending, &mut r[pending - lo..row - lo]);
                }
                let out = &mut r[row - lo..][..WIDTH];
                // SAFETY: as `sums` says.
                unsafe { self.slice(s, v, out) };
                pending = row + WIDTH;
            }
            s += 1;
        }
        if pending < hi {
            scalar(pending, &mut r[pending - lo..]);
        }
    }

    /// Sums slice `s` into `out`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn slice(&self, s: usize, v: &[f64], out: &mut [f64]) {
        use std::arch::x86_64::*;
        let (a, b) = (self.first[s] as usize, self.first[s + 1] as usize);
        let vp = v.as_ptr();
        // SAFETY: the terms `a..b` have eight entries each in `cols` and `weights`; every slot
        // a term reads (a run's, a window's, a gather's) is below `min_len <= v.len()`; `out`
        // has eight numbers.
        unsafe {
            let mut acc = _mm512_set1_pd(-0.0);
            for t in a..b {
                let e = t * WIDTH;
                let w = _mm512_load_pd(self.weights.as_ptr().add(e));
                let idx = _mm256_loadu_si256(self.cols.as_ptr().add(e).cast());
                let x = match *self.fetch.get_unchecked(t) {
                    Fetch::Run(base) => _mm512_loadu_pd(vp.add(base as usize)),
                    Fetch::Window(base) => {
                        _mm512_permutexvar_pd(_mm512_cvtepu32_epi64(idx), _mm512_loadu_pd(vp.add(base as usize)))
                    }
                    Fetch::Gather => _mm512_i32gather_pd::<8>(idx, vp),
                };
                acc = _mm512_add_pd(acc, _mm512_mul_pd(w, x));
            }
            _mm512_storeu_pd(out.as_mut_ptr(), acc);
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn slice(&self, _s: usize, _v: &[f64], _out: &mut [f64]) {
        unreachable!("slices are only made where the CPU has AVX-512")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (the test needs variety, not quality).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self, n: usize) -> usize {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 33) as usize) % n
        }
    }

    /// Rows of every kind: slices of one length whose terms are runs, windows or gathers;
    /// slices whose rows differ in length; empty rows; and a tail of fewer than eight rows.
    fn table(n: usize, slots: usize, g: &mut Lcg) -> (Vec<u32>, Vec<u32>) {
        let (mut row_start, mut cols) = (vec![0u32], Vec::new());
        for s in 0..n.div_ceil(WIDTH) {
            let kind = g.next(4);
            let k = 1 + g.next(6);
            for l in 0..WIDTH.min(n - s * WIDTH) {
                let len = if kind == 3 { g.next(4) } else { k };
                for j in 0..len {
                    let c = match (kind, j % 3) {
                        (0, _) | (_, 0) => (s * WIDTH + l) % slots,
                        (1, _) | (_, 1) => (s * WIDTH + g.next(WIDTH)) % slots,
                        _ => g.next(slots),
                    };
                    cols.push(c as u32);
                }
                row_start.push(cols.len() as u32);
            }
        }
        (row_start, cols)
    }

    /// What the scalar loop computes: `-0.0 + w * x + ...` in entry order.
    fn scalar(row_start: &[u32], cols: &[u32], weights: &[f64], v: &[f64], first: usize, r: &mut [f64]) {
        for (i, r) in r.iter_mut().enumerate() {
            let (a, b) = (row_start[first + i] as usize, row_start[first + i + 1] as usize);
            let mut acc = -0.0;
            for j in a..b {
                acc += weights[j] * v[cols[j] as usize];
            }
            *r = acc;
        }
    }

    #[test]
    fn slices_give_the_scalar_loops_bits() {
        if !avx512() {
            eprintln!("this CPU has no AVX-512: the slices are not used here, nothing to compare");
            return;
        }
        let special = [0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e-310, -1e308];
        let mut g = Lcg(7);
        let mut kinds = (false, false, false, false);
        for case in 0..40 {
            let n = 1 + g.next(300);
            let slots = n.max(1) + g.next(20);
            let (row_start, cols) = table(n, slots, &mut g);
            let min_len = cols.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
            let weights: Vec<f64> = (0..cols.len())
                .map(|j| if j % 37 == 5 { special[g.next(special.len())] } else { g.next(2001) as f64 / 997.0 - 1.0 })
                .collect();
            let v: Vec<f64> = (0..min_len)
                .map(|i| if i % 41 == 3 { special[g.next(special.len())] } else { g.next(4001) as f64 / 1999.0 - 1.0 })
                .collect();
            assert!(Slices::new(&row_start, &cols, min_len, false).is_none());
            let Some(mut s) = Slices::new(&row_start, &cols, min_len, true) else { continue };
            s.reweigh(&row_start, &weights);
            kinds.0 |= s.vector.iter().any(|&v| !v);
            for f in &s.fetch {
                match f {
                    Fetch::Run(_) => kinds.1 = true,
                    Fetch::Window(_) => kinds.2 = true,
                    Fetch::Gather => kinds.3 = true,
                }
            }
            // Blocks as the stage cuts them, and the whole table at once.
            for block in [16, 256, n.next_multiple_of(WIDTH)] {
                let mut lo = 0;
                while lo < n {
                    let hi = (lo + block).min(n);
                    let mut want = vec![0.0; hi - lo];
                    scalar(&row_start, &cols, &weights, &v, lo, &mut want);
                    let mut got = vec![f64::NAN; hi - lo];
                    s.sums(&v, &mut got, lo, |first, r| scalar(&row_start, &cols, &weights, &v, first, r));
                    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                        assert!(
                            g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()),
                            "case {case}, row {}: {g:?} against the scalar loop's {w:?}",
                            lo + i
                        );
                    }
                    lo = hi;
                }
            }
        }
        assert_eq!(kinds, (true, true, true, true), "the cases did not cover every kind of slice and term");
    }
}
