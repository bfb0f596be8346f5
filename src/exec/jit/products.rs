//! A program's outputs that are products of two slots (a weight's gradient in one step: a gate's
//! adjoint times an input), as runs of arithmetic progressions: a layer's weights give long runs
//! (consecutive outputs, one factor stepping through the gates' adjoints, the other fixed), which
//! the loop streams through instead of reading three indices per output.

use super::JitError;
use super::helper::{self, Disjoint};
use std::collections::HashMap;
use std::ops::Range;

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

    /// Takes out the products whose outputs are in `range` (cutting a run at its ends), as a
    /// [`Summed`] that sums them over runs; `run` no longer writes them.
    pub(crate) fn take_summed(&mut self, range: Range<usize>) -> Summed {
        let mut kept = Vec::new();
        let mut taken = Vec::new();
        for r in std::mem::take(&mut self.runs) {
            // The parts of `r` before, inside and after `range`.
            let cut = |from: usize, to: usize| {
                let (from, to) = (from.clamp(r.o, r.o + r.len), to.clamp(r.o, r.o + r.len));
                let i = (from - r.o) as isize;
                (to > from).then(|| Run {
                    o: from,
                    a: (r.a as isize + i * r.da) as usize,
                    b: (r.b as isize + i * r.db) as usize,
                    len: to - from,
                    ..r
                })
            };
            kept.extend(cut(r.o, range.start));
            taken.extend(cut(range.start, range.end));
            kept.extend(cut(range.end, r.o + r.len));
        }
        self.runs = kept;
        Summed::new(taken, range)
    }
}

/// Products whose outputs a caller only reads as their sums over many runs (a weight's gradient
/// over a sequence's steps). Each run keeps the slots the products read, and the sums are taken
/// a block of runs at a time: output by output, the runs' products in run order, so every sum
/// gets the bits of adding each run's product as it comes, while the sums are loaded and stored
/// once per block rather than once per run.
#[derive(Clone, Debug, Default)]
pub(crate) struct Summed {
    /// The products, `o` relative to the summed range and `a`, `b` into a kept row.
    runs: Vec<Run>,
    /// The runs with one fixed factor, grouped by their stepping one.
    shared: Vec<Shared>,
    /// The other runs.
    other: Vec<Run>,
    /// The `values` ranges a run keeps, one after another in a row of `width`.
    spans: Vec<Range<usize>>,
    width: usize,
    /// The kept rows, `rows` of them.
    kept: Vec<f64>,
    rows: usize,
    /// Rows kept before a block is summed.
    block: usize,
    /// The sums cut into pieces for [`helper::split`] (one piece when they are few).
    pieces: Vec<Piece>,
    /// One more than the largest output (relative to the summed range).
    out_len: usize,
}

/// A piece of a flush: outputs `from..to` of the runs `outs` of `shared[group]`, or every run
/// of `other`.
#[derive(Clone, Copy, Debug)]
enum Piece {
    All,
    Shared { group: usize, from: usize, to: usize, outs: (usize, usize) },
    Other,
}

/// The fewest outputs for a flush to be shared with the helper thread (with 63 rows, about 2 µs
/// of sums), and about how many outputs each piece sums.
const SPLIT: usize = 2048;
const PIECE: usize = 1024;

/// Runs whose one factor steps through the same slots of a kept row (from `step`, in direction
/// `dir`, `len` of them) while the other stays at a slot of its own.
#[derive(Clone, Debug)]
struct Shared {
    step: usize,
    dir: isize,
    len: usize,
    /// Each run's first output and fixed factor.
    outs: Vec<(usize, usize)>,
}

/// Numbers kept before a block of runs is summed: 512 KiB, so that a seed 001 sequence (63
/// steps of 624 kept numbers) is summed in one block, loading and storing its 46,000 sums once.
const KEPT: usize = 1 << 16;

impl Summed {
    fn new(runs: Vec<Run>, range: Range<usize>) -> Summed {
        // Each run's operands lie in one span of `values`; spans that touch are merged.
        let mut spans: Vec<Range<usize>> = Vec::new();
        let ends = |start: usize, step: isize, len: usize| {
            let last = (start as isize + step * (len as isize - 1)) as usize;
            start.min(last)..start.max(last) + 1
        };
        let mut all: Vec<Range<usize>> =
            runs.iter().flat_map(|r| [ends(r.a, r.da, r.len), ends(r.b, r.db, r.len)]).collect();
        all.sort_unstable_by_key(|s| s.start);
        for s in all {
            match spans.last_mut() {
                Some(t) if s.start <= t.end => t.end = t.end.max(s.end),
                _ => spans.push(s),
            }
        }
        // A slot's place in a kept row: its span's offset plus its place in the span.
        let mut offsets = Vec::with_capacity(spans.len());
        let mut width = 0;
        for s in &spans {
            offsets.push(width);
            width += s.len();
        }
        let place = |k: usize| {
            let j = spans.partition_point(|s| s.end <= k);
            offsets[j] + (k - spans[j].start)
        };
        let runs: Vec<Run> =
            runs.into_iter().map(|r| Run { o: r.o - range.start, a: place(r.a), b: place(r.b), ..r }).collect();
        // Runs of one layer step through the same factors (a gate's adjoints) against
        // different fixed ones (the inputs): grouped, their blocks are summed together, so a
        // block's stepping factors are read from L1 for every run after the first.
        let mut by_step: HashMap<(usize, isize, usize), usize> = HashMap::new();
        let (mut shared, mut other) = (Vec::<Shared>::new(), Vec::new());
        for r in &runs {
            let key = match (r.da, r.db) {
                (1 | -1, 0) => (r.a, r.da, r.len, r.b),
                (0, 1 | -1) => (r.b, r.db, r.len, r.a),
                _ => {
                    other.push(*r);
                    continue;
                }
            };
            let (step, dir, len, fixed) = key;
            let g = *by_step.entry((step, dir, len)).or_insert_with(|| {
                shared.push(Shared { step, dir, len, outs: Vec::new() });
                shared.len() - 1
            });
            shared[g].outs.push((r.o, fixed));
        }
        let out_len = runs.iter().map(|r| r.o + r.len).max().unwrap_or(0);
        let pieces = pieces(&runs, &shared, !other.is_empty(), SPLIT, PIECE);
        Summed {
            runs,
            shared,
            other,
            spans,
            width,
            kept: Vec::new(),
            rows: 0,
            block: (KEPT / width.max(1)).max(1),
            pieces,
            out_len,
        }
    }

    /// The outputs summed here (relative to the summed range).
    pub(crate) fn outputs(&self) -> impl Iterator<Item = usize> + '_ {
        self.runs.iter().flat_map(|r| r.o..r.o + r.len)
    }

    /// Whether there is no product.
    pub(crate) fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Keeps this run's operands from `values` (checked against the spans by the slicing), and
    /// sums the block into `sums` when it is full.
    pub(crate) fn keep(&mut self, values: &[f64], sums: &mut [f64]) {
        for s in &self.spans {
            self.kept.extend_from_slice(&values[s.clone()]);
        }
        self.rows += 1;
        if self.rows >= self.block {
            self.flush(sums);
        }
    }

    /// Adds the kept runs' products to `sums` (indexed like the summed range) and forgets them.
    ///
    /// # Panics
    ///
    /// If `sums` is shorter than the summed range.
    pub(crate) fn flush(&mut self, sums: &mut [f64]) {
        assert!(sums.len() >= self.out_len, "sums too short");
        if self.rows > 0 {
            let rows = &self.kept[..self.rows * self.width];
            let (s, out, avx2) = (&*self, Disjoint::new(sums), super::avx2());
            let piece = |k: usize| {
                let piece = s.pieces[k];
                // SAFETY: `sums` has `out_len` slots (asserted above), and pieces write
                // disjoint outputs.
                if avx2 {
                    // SAFETY: the CPU has AVX2.
                    unsafe { flush_avx2(s, piece, rows, out) }
                } else {
                    unsafe { flush(s, piece, rows, out) }
                }
            };
            match self.pieces.len() {
                1 => piece(0),
                n => helper::split(n, &piece),
            }
        }
        self.kept.clear();
        self.rows = 0;
    }
}

/// Outputs summed side by side: enough independent additions to hide their latency.
const WIDE: usize = 32;
/// The blocks of a run's tail.
const NARROW: usize = 8;

/// The pieces of a flush of `runs` (grouped as `shared`, and `other` runs or not): one if they
/// have fewer than `split` outputs, else spans of whole [`WIDE`] blocks of each group's
/// outputs, about `piece` outputs each, and the other runs in one.
fn pieces(runs: &[Run], shared: &[Shared], other: bool, split: usize, piece: usize) -> Vec<Piece> {
    if runs.iter().map(|r| r.len).sum::<usize>() < split {
        return vec![Piece::All];
    }
    let mut pieces = Vec::new();
    for (group, g) in shared.iter().enumerate() {
        // Whole WIDE blocks of outputs, all the runs if that is few enough, else a WIDE block
        // of some of them.
        let n = g.outs.len().max(1);
        let (span, per) =
            if n * WIDE <= piece { ((piece / n).div_ceil(WIDE) * WIDE, n) } else { (WIDE, (piece / WIDE).max(1)) };
        let mut from = 0;
        while from < g.len {
            let to = if g.len - from < span + WIDE { g.len } else { from + span };
            let mut first = 0;
            while first < g.outs.len() {
                let last = if g.outs.len() - first < per + per / 2 { g.outs.len() } else { first + per };
                pieces.push(Piece::Shared { group, from, to, outs: (first, last) });
                first = last;
            }
            from = to;
        }
    }
    if other {
        pieces.push(Piece::Other);
    }
    pieces
}

/// `sums[o + i] += a_t[i] * b_t[i]` for the rows `t` in order, for the outputs of `piece`:
/// blocks of outputs in registers, each output's additions in row order.
///
/// # Safety
/// `sums` has `s.out_len` slots, and no other thread touches the piece's outputs now.
#[inline(always)]
unsafe fn flush(s: &Summed, piece: Piece, rows: &[f64], sums: Disjoint) {
    // SAFETY (all three): the caller's promise.
    match piece {
        Piece::All => {
            for g in &s.shared {
                unsafe { flush_shared(g, 0, g.len, &g.outs, s.width, rows, sums) };
            }
            unsafe { flush_other(&s.other, s.width, rows, sums) };
        }
        Piece::Shared { group, from, to, outs } => {
            let g = &s.shared[group];
            unsafe { flush_shared(g, from, to, &g.outs[outs.0..outs.1], s.width, rows, sums) }
        }
        Piece::Other => unsafe { flush_other(&s.other, s.width, rows, sums) },
    }
}

/// [`flush`] of outputs `from..to` of the runs `outs` of `g`.
///
/// # Safety
/// As [`flush`], for these outputs.
#[inline(always)]
unsafe fn flush_shared(
    g: &Shared,
    from: usize,
    to: usize,
    outs: &[(usize, usize)],
    width: usize,
    rows: &[f64],
    sums: Disjoint,
) {
    let mut i = from;
    while i + WIDE <= to {
        for &(o, fixed) in outs {
            // SAFETY: every output is below `out_len`; the caller's promise for the rest.
            block::<WIDE>(unsafe { sums.slice(o + i, WIDE) }, rows, width, g.step, i, g.dir, fixed);
        }
        i += WIDE;
    }
    while i + NARROW <= to {
        for &(o, fixed) in outs {
            // SAFETY: as above.
            block::<NARROW>(unsafe { sums.slice(o + i, NARROW) }, rows, width, g.step, i, g.dir, fixed);
        }
        i += NARROW;
    }
    for &(o, fixed) in outs {
        // SAFETY: as above.
        let sums = unsafe { sums.slice(o + i, to - i) };
        for (i, x) in (i..to).zip(sums) {
            let a = (g.step as isize + i as isize * g.dir) as usize;
            for row in rows.chunks_exact(width) {
                *x += row[a] * row[fixed];
            }
        }
    }
}

/// [`flush`] of the runs `other`.
///
/// # Safety
/// As [`flush`], for these outputs.
#[inline(always)]
unsafe fn flush_other(other: &[Run], width: usize, rows: &[f64], sums: Disjoint) {
    for r in other {
        // SAFETY: every output is below `out_len`; the caller's promise for the rest.
        let sums = unsafe { sums.slice(r.o, r.len) };
        for (i, x) in sums.iter_mut().enumerate() {
            let (a, b) = ((r.a as isize + i as isize * r.da) as usize, (r.b as isize + i as isize * r.db) as usize);
            for row in rows.chunks_exact(width) {
                *x += row[a] * row[b];
            }
        }
    }
}

/// `L` outputs from `i` of a run whose stepping factor starts at `step` and goes `dir` (±1),
/// the other factor at `fixed`: `sums[l] += row[step ± (i + l)] * row[fixed]`, row by row.
#[inline(always)]
fn block<const L: usize>(
    sums: &mut [f64],
    rows: &[f64],
    width: usize,
    step: usize,
    i: usize,
    dir: isize,
    fixed: usize,
) {
    // Going down, output l reads `step - i - l`: the block's sums are taken in reverse, so
    // that every row is read upwards (a reversed load would cost a shuffle per vector per row).
    let (lo, down) = if dir > 0 { (step + i, false) } else { (step + 1 - i - L, true) };
    let mut x = [0.0; L];
    x.copy_from_slice(sums);
    if down {
        x.reverse();
    }
    for row in rows.chunks_exact(width) {
        let f = row[fixed];
        for (x, &v) in x.iter_mut().zip(&row[lo..lo + L]) {
            *x += v * f;
        }
    }
    if down {
        x.reverse();
    }
    sums.copy_from_slice(&x);
}

/// [`flush`] compiled for AVX2.
///
/// # Safety
/// The CPU has AVX2, and as [`flush`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn flush_avx2(s: &Summed, piece: Piece, rows: &[f64], sums: Disjoint) {
    // SAFETY: the caller's promise.
    unsafe { flush(s, piece, rows, sums) }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn flush_avx2(s: &Summed, piece: Piece, rows: &[f64], sums: Disjoint) {
    // SAFETY: the caller's promise.
    unsafe { flush(s, piece, rows, sums) }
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

    /// Products a layer's gradient has: runs stepping up and down against a fixed factor on
    /// either side, strides of other sizes, single products; outputs 0..n.
    fn layer_triples() -> (Vec<(u32, u32, u32)>, usize) {
        let mut t = Vec::new();
        let mut o = 0;
        // 5 inputs (slots 200..205) times 109 gate adjoints stored downwards (slots 199 down to
        // 91): WIDE, NARROW and scalar tails; then 40 of the same gates upwards on the other side.
        for i in 0..5u32 {
            for g in 0..109u32 {
                t.push((o, 199 - g, 200 + i));
                o += 1;
            }
        }
        for i in 0..3u32 {
            for g in 0..40u32 {
                t.push((o, 205 + i, 91 + g));
                o += 1;
            }
        }
        // Strides 3 and 2 together, and a few lone products.
        for k in 0..7u32 {
            t.push((o, 3 * k, 2 * k + 1));
            o += 1;
        }
        t.extend([(o, 7, 7), (o + 1, 0, 210), (o + 2, 210, 0)]);
        (t, o as usize + 3)
    }

    #[test]
    fn summed_products_have_the_bits_of_adding_each_run_in_turn() {
        let (triples, n) = layer_triples();
        let values_len = 211;
        // Outputs 10..n-2 are summed; the rest stay per run (and cut the runs they end).
        let range = 10..n - 2;
        let mut p = Products::new(triples.clone(), n, values_len).unwrap();
        let mut summed = p.take_summed(range.clone());
        summed.block = 4;
        // Small pieces, so that the helper thread may take some.
        summed.pieces = pieces(&summed.runs, &summed.shared, !summed.other.is_empty(), 1, 8);
        // The long group's outputs in three pieces, the last with the NARROW and scalar tails.
        assert!(summed.pieces.len() >= 6, "{:?}", summed.pieces);
        let mut sums = vec![0.0; range.len()];
        let mut want = vec![0.0; range.len()];
        let (mut each, mut out) = (vec![0.0; n], vec![f64::NAN; n]);
        for run in 0..11 {
            let values: Vec<f64> =
                (0..values_len).map(|k| ((k * 37 + run * 101) % 97) as f64 / 7.0 - 6.5 + 1e-9 * run as f64).collect();
            direct(&triples, &values, &mut each);
            for (w, &d) in want.iter_mut().zip(&each[range.clone()]) {
                *w += d;
            }
            // The products outside the range are still written, run by run.
            out.fill(f64::NAN);
            p.run(&values, &mut out);
            for k in (0..n).filter(|k| !range.contains(k)) {
                assert_eq!(out[k].to_bits(), each[k].to_bits(), "output {k}");
            }
            summed.keep(&values, &mut sums);
        }
        summed.flush(&mut sums);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&sums), bits(&want));
        // Flushed twice, nothing is added again.
        summed.flush(&mut sums);
        assert_eq!(bits(&sums), bits(&want));
        assert_eq!(summed.outputs().count(), range.len());
    }

    #[test]
    fn an_index_outside_the_buffers_is_an_error() {
        assert!(Products::new(vec![(0, 0, 9)], 1, 9).is_err());
        assert!(Products::new(vec![(1, 0, 0)], 1, 9).is_err());
    }
}
