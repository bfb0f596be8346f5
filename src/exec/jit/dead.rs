//! Running the dead neurons: their table rows ([`plan::DeadRows`]) and their compiled chunks, in
//! the plan's order of segments.

use super::codegen::ChunkFn;
use super::helper::{self, Disjoint};
use super::lanes::{self, Act};
use super::{JitError, plan, run};
use crate::ir::{Arena, Expr, Func};
use std::collections::HashMap;
use std::ops::Range;

/// Where a row entry's weight comes from, resolved once so that re-weighing is a plain loop.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// `±1`.
    One,
    /// A constant (a constant subtree, folded as the interpreter computes it).
    Const(f64),
    /// `params[k]`.
    Param(usize),
    /// Any other neuron-free expression, evaluated as the interpreter would.
    Expr(u32),
}

/// A weight's [`code`]: `params[index]`, or with [`ENTRY`] the evaluated `weights[index]`,
/// negated with [`NEGATE`].
const NEGATE: u32 = 1 << 31;
const ENTRY: u32 = 1 << 30;
const INDEX: u32 = ENTRY - 1;

/// The code of entry `j`'s weight, for [`DeadSums::reweigh`].
fn code(sources: &[(Source, bool)], j: usize) -> Result<u32, JitError> {
    let too_large = || JitError::TooLarge(j);
    let (src, negate) = sources[j];
    let code = match src {
        Source::Param(p) => u32::try_from(p).ok().filter(|&p| p <= INDEX).ok_or_else(too_large)?,
        // Evaluated with its sign into `weights`.
        _ => return u32::try_from(j).ok().filter(|&j| j <= INDEX).map(|j| j | ENTRY).ok_or_else(too_large),
    };
    Ok(if negate { code | NEGATE } else { code })
}

/// Rows summed side by side in a [`Group`]: 32 where there are that many (eight AVX2
/// registers of sums, enough independent additions to hide their latency), then 8, then 4.
const LANES: [usize; 3] = [32, 8, 4];

/// Rows of one segment (32, 8 or 4: [`LANES`]) that read the same slots in the same order (a
/// layer's rows: every gate reads the same inputs): each slot is loaded once for all of them,
/// and their sums, each in its own order, are independent lanes the compiler vectorises. Each
/// lane's additions are its row's, in order, so the bits are the scalar loop's.
#[derive(Clone, Copy, Debug)]
struct Group {
    /// The shared slots are `cols[first..first + len]`.
    first: usize,
    len: usize,
    /// The weights, interleaved: entry k of lane l at `wide[at + k * lanes + l]`.
    at: usize,
    /// The rows, by lane: `lanes` of them from `DeadSums::group_rows[rows]`.
    rows: usize,
    lanes: usize,
    /// Whether only the entries after the first are shared: each lane's first entry reads
    /// its own slot (`DeadSums::lead_cols[rows + lane]`).
    lead: bool,
}

/// One segment: rows summed one by one, groups, the chunks, then the gates.
#[derive(Clone, Debug)]
struct Seg {
    /// The gates, in runs of one function.
    acts: Vec<(Func, Vec<Act>)>,
    single: Vec<u32>,
    groups: Range<usize>,
    /// The groups cut into pieces of about [`PIECE`] weights, for [`helper::split`]; one piece
    /// when the segment's groups are too few to be worth a second core ([`SPLIT`]).
    pieces: Vec<Range<usize>>,
    chunks: Range<usize>,
}

/// The fewest group weights in a segment for its groups to be shared with the helper thread:
/// about 2 µs of sums, against the few hundred nanoseconds that handing over pieces costs.
const SPLIT: usize = 16 * 1024;
/// About how many weights each piece of a shared segment sums.
const PIECE: usize = 4 * 1024;

/// Cuts `groups` into consecutive ranges of about `piece` weights each, or one range if they
/// have fewer than `split` in all.
fn pieces(groups: &[Group], split: usize, piece: usize) -> Vec<Range<usize>> {
    let work = |g: &Group| g.len * g.lanes;
    let total: usize = groups.iter().map(work).sum();
    if total < split {
        return std::iter::once(0..groups.len()).collect();
    }
    let (mut out, mut start, mut acc) = (Vec::new(), 0, 0);
    for (k, g) in groups.iter().enumerate() {
        acc += work(g);
        if acc >= piece {
            out.push(start..k + 1);
            (start, acc) = (k + 1, 0);
        }
    }
    if start < groups.len() {
        out.push(start..groups.len());
    }
    out
}

/// The dead neurons' rows, runnable, and the segments that order them with the chunks.
pub(crate) struct DeadSums {
    row_start: Vec<u32>,
    cols: Vec<u32>,
    dest: Vec<u32>,
    weights: Vec<f64>,
    sources: Vec<(Source, bool)>,
    segments: Vec<Seg>,
    groups: Vec<Group>,
    /// The groups' rows (see [`Group::rows`]).
    group_rows: Vec<u32>,
    /// The slot each group row's first entry reads (see [`Group::lead`]).
    lead_cols: Vec<u32>,
    /// The groups' weights (see [`Group::at`]).
    wide: Vec<f64>,
    /// Where each of `wide`'s weights comes from (see [`code`]), so that re-weighing a layer
    /// is one pass over `wide`.
    wide_code: Vec<u32>,
    /// The entries whose weight goes to `weights`: those of the rows summed one by one, and
    /// every entry of a weight that is not a param.
    evaluated: Vec<u32>,
    exprs: Arena,
    /// One more than the largest slot the rows read or write.
    min_len: usize,
    /// Whether the groups run as AVX2 code ([`super::avx2`]).
    avx2: bool,
}

impl DeadSums {
    /// Checks `rows` against buffers of `values_len` slots and `n_chunks` dead chunks (the sums
    /// index without bounds checks) and resolves the weights' sources.
    pub(crate) fn new(
        rows: plan::DeadRows,
        exprs: &Arena,
        folded: &[Option<f64>],
        values_len: usize,
        n_chunks: usize,
    ) -> Result<DeadSums, JitError> {
        let n = rows.dest.len();
        let ok = rows.row_start.len() == n + 1
            && rows.row_start.windows(2).all(|w| w[0] <= w[1])
            && rows.row_start.last().is_some_and(|&e| e as usize == rows.cols.len())
            && rows.weights.len() == rows.cols.len()
            && rows.cols.iter().chain(&rows.dest).all(|&c| (c as usize) < values_len)
            && rows.segments.iter().all(|s| s.rows.start <= s.rows.end && s.rows.end <= n)
            && rows.segments.iter().all(|s| s.chunks.start <= s.chunks.end && s.chunks.end <= n_chunks)
            && rows.segments.iter().all(|s| s.acts.start <= s.acts.end && s.acts.end <= rows.acts.len())
            && rows.acts.iter().all(|(f, a)| lanes::handles(*f) && (a.from.max(a.to) as usize) < values_len);
        if !ok {
            return Err(JitError::InvalidCircuit("inconsistent dead-neuron rows".into()));
        }
        let sources: Vec<(Source, bool)> = rows
            .weights
            .iter()
            .map(|w| {
                let src = match w.coef {
                    None => Source::One,
                    Some(c) => match (folded.get(c as usize).copied().flatten(), exprs.get(c)) {
                        (Some(v), _) => Source::Const(v),
                        (None, Expr::Param(p)) => Source::Param(p),
                        (None, _) => Source::Expr(c),
                    },
                };
                (src, w.negate)
            })
            .collect();
        let needs_exprs = rows.weights.iter().any(|w| w.coef.is_some());
        let (mut segments, mut groups, mut wide_len) = (Vec::new(), Vec::new(), 0);
        let (mut group_rows, mut lead_cols) = (Vec::new(), Vec::new());
        for s in &rows.segments {
            // Rows by the slots they read, in order of first appearance; then the rows left
            // over by the slots after their first (a lead that differs from lane to lane: an
            // adjoint's own first term, then a layer's terms).
            let (mut single, g0) = (Vec::new(), groups.len());
            let mut left: Vec<u32> = s.rows.clone().map(|r| r as u32).collect();
            for lead in [false, true] {
                let mut by_cols: HashMap<&[u32], Vec<u32>> = HashMap::new();
                let mut order: Vec<&[u32]> = Vec::new();
                let mut rest_rows = Vec::new();
                for &r in &left {
                    let (a, b) = (rows.row_start[r as usize] as usize, rows.row_start[r as usize + 1] as usize);
                    if lead && b - a < 2 {
                        rest_rows.push(r);
                        continue;
                    }
                    let c = &rows.cols[a + lead as usize..b];
                    by_cols
                        .entry(c)
                        .or_insert_with(|| {
                            order.push(c);
                            Vec::new()
                        })
                        .push(r);
                }
                for c in order {
                    let mut rest: &[u32] = &by_cols[c];
                    for lanes in LANES {
                        let mut chunks = rest.chunks_exact(lanes);
                        for lane in chunks.by_ref() {
                            groups.push(Group {
                                first: rows.row_start[lane[0] as usize] as usize,
                                len: c.len() + lead as usize,
                                at: wide_len,
                                rows: group_rows.len(),
                                lanes,
                                lead,
                            });
                            group_rows.extend_from_slice(lane);
                            lead_cols.extend(lane.iter().map(|&r| rows.cols[rows.row_start[r as usize] as usize]));
                            wide_len += (c.len() + lead as usize) * lanes;
                        }
                        rest = chunks.remainder();
                    }
                    rest_rows.extend_from_slice(rest);
                }
                left = rest_rows;
            }
            single.extend_from_slice(&left);
            single.sort_unstable();
            let pieces = pieces(&groups[g0..], SPLIT, PIECE);
            let mut acts: Vec<(Func, Vec<Act>)> = Vec::new();
            for &(f, a) in &rows.acts[s.acts.clone()] {
                match acts.last_mut() {
                    Some((g, run)) if *g == f => run.push(a),
                    _ => acts.push((f, vec![a])),
                }
            }
            segments.push(Seg { acts, single, groups: g0..groups.len(), pieces, chunks: s.chunks.clone() });
        }
        let mut wide_code = vec![0; wide_len];
        let mut in_group = vec![false; rows.cols.len()];
        for g in &groups {
            for (l, &r) in group_rows[g.rows..g.rows + g.lanes].iter().enumerate() {
                let a = rows.row_start[r as usize] as usize;
                for k in 0..g.len {
                    wide_code[g.at + k * g.lanes + l] = code(&sources, a + k)?;
                    in_group[a + k] = true;
                }
            }
        }
        let evaluated = (0..rows.cols.len())
            .filter(|&j| !in_group[j] || !matches!(sources[j].0, Source::Param(_)))
            .map(|j| j as u32)
            .collect();
        let act_slots = rows.acts.iter().flat_map(|(_, a)| [a.from, a.to]);
        let min_len =
            rows.cols.iter().chain(&rows.dest).copied().chain(act_slots).map(|c| c as usize + 1).max().unwrap_or(0);
        Ok(DeadSums {
            wide_code,
            evaluated,
            group_rows,
            lead_cols,
            min_len,
            weights: vec![0.0; rows.cols.len()],
            row_start: rows.row_start,
            cols: rows.cols,
            dest: rows.dest,
            sources,
            segments,
            groups,
            wide: vec![0.0; wide_len],
            exprs: if needs_exprs { exprs.clone() } else { Arena::default() },
            avx2: super::avx2(),
        })
    }

    /// Whether there is no row.
    pub(crate) fn is_empty(&self) -> bool {
        self.dest.is_empty()
    }

    /// Number of row entries.
    pub(crate) fn entries(&self) -> usize {
        self.cols.len()
    }

    /// Number of gates (builtins applied in lanes after the code).
    pub(crate) fn gates(&self) -> usize {
        self.segments.iter().flat_map(|s| &s.acts).map(|(_, a)| a.len()).sum()
    }

    /// Evaluates every weight under `params`, as the interpreter evaluates the expressions.
    pub(crate) fn reweigh(&mut self, params: &[f64]) {
        for &j in &self.evaluated {
            let (src, negate) = self.sources[j as usize];
            let v = match src {
                Source::One => 1.0,
                Source::Const(c) => c,
                Source::Param(p) => params.get(p).copied().unwrap_or(f64::NAN),
                Source::Expr(e) => self.exprs.eval(e, &[], params),
            };
            self.weights[j as usize] = if negate { -v } else { v };
        }
        let weights = &self.weights;
        let pieces: Vec<_> = self.wide.chunks_mut(PIECE).zip(self.wide_code.chunks(PIECE)).collect();
        helper::split_each(pieces, |(wide, codes): (&mut [f64], &[u32])| {
            for (w, &c) in wide.iter_mut().zip(codes) {
                let k = (c & INDEX) as usize;
                let v = if c & ENTRY != 0 { weights.get(k).copied() } else { params.get(k).copied() };
                let v = v.unwrap_or(f64::NAN);
                *w = if c & NEGATE != 0 { -v } else { v };
            }
        });
    }

    /// Computes the dead neurons into `values`: each segment's rows, its chunks, then its gates.
    pub(crate) fn run(&self, chunks: &[ChunkFn], values: &mut [f64], params: &[f64]) {
        assert!(values.len() >= self.min_len, "values buffer too short");
        for s in &self.segments {
            self.sums(&s.single, values);
            let groups = &self.groups[s.groups.clone()];
            let slots = Disjoint::new(values);
            let piece = |k: usize| {
                let groups = &groups[s.pieces[k].clone()];
                // SAFETY: `values` has `min_len` slots (asserted above), and the pieces of a
                // segment write only their own rows' dests, which no row of it reads.
                if self.avx2 {
                    // SAFETY: `avx2` is set only when the CPU has AVX2.
                    unsafe { groups_avx2(self, groups, slots) }
                } else {
                    unsafe { self.groups(groups, slots) }
                }
            };
            match s.pieces.len() {
                1 => piece(0),
                n => helper::split(n, &piece),
            }
            run(&chunks[s.chunks.clone()], values, params, &mut []);
            for (f, acts) in &s.acts {
                lanes::apply(*f, acts, values, self.avx2);
            }
        }
    }

    /// `values[dest[r]]` = row r's sum, `-0.0 + w_a * v_a + ...` in entry order (the
    /// expression's own order: `linear.rs`), for the rows `rows`. `values` has `min_len` slots.
    #[inline]
    fn sums(&self, rows: &[u32], values: &mut [f64]) {
        for &r in rows {
            let r = r as usize;
            // SAFETY: `new` checked that `row_start` ascends to `cols.len()` (== `weights.len()`)
            // and that the cols and dests are below `min_len` (<= `values.len()`, asserted by
            // `run`); `r` is a row of a segment, below `dest.len()` by the segments' check.
            unsafe {
                let (a, b) = (*self.row_start.get_unchecked(r) as usize, *self.row_start.get_unchecked(r + 1) as usize);
                let mut acc = -0.0;
                for j in a..b {
                    acc += self.weights.get_unchecked(j) * values.get_unchecked(*self.cols.get_unchecked(j) as usize);
                }
                *values.get_unchecked_mut(*self.dest.get_unchecked(r) as usize) = acc;
            }
        }
    }

    /// The sums of the rows of `groups` (see [`Group`]).
    ///
    /// # Safety
    /// `values` has `min_len` slots, and no other thread touches these rows' dests now.
    #[inline(always)]
    unsafe fn groups(&self, groups: &[Group], values: Disjoint) {
        for g in groups {
            // SAFETY: the caller's promise.
            unsafe { self.group(g, values) }
        }
    }

    /// The sums of group `g`'s rows, lane by lane (see [`Group`]).
    ///
    /// # Safety
    /// As [`DeadSums::groups`].
    #[inline(always)]
    unsafe fn group(&self, g: &Group, values: Disjoint) {
        // SAFETY: the caller's promise.
        unsafe {
            match (g.lanes, g.lead) {
                (32, false) => self.group_of::<32, false>(g, values),
                (8, false) => self.group_of::<8, false>(g, values),
                (_, false) => self.group_of::<4, false>(g, values),
                (32, true) => self.group_of::<32, true>(g, values),
                (8, true) => self.group_of::<8, true>(g, values),
                (_, true) => self.group_of::<4, true>(g, values),
            }
        }
    }

    /// [`DeadSums::group`] for a group of `L` lanes, with a lead entry or not ([`Group::lead`]):
    /// one copy of the loop each, so that the sums stay in registers.
    ///
    /// # Safety
    /// As [`DeadSums::groups`].
    #[inline(always)]
    unsafe fn group_of<const L: usize, const LEAD: bool>(&self, g: &Group, values: Disjoint) {
        let mut acc = [-0.0f64; L];
        let wide = &self.wide[g.at..g.at + g.len * L];
        let mut from = 0;
        if LEAD {
            // The first entry, each lane's own slot: `-0.0 + w * x` as the scalar loop starts.
            for ((a, &w), &c) in acc.iter_mut().zip(&wide[..L]).zip(&self.lead_cols[g.rows..g.rows + L]) {
                // SAFETY: every col is below `min_len`.
                *a += w * unsafe { values.get(c as usize) };
            }
            from = 1;
        }
        let cols = &self.cols[g.first + from..g.first + g.len];
        for (&c, w) in cols.iter().zip(wide[from * L..].chunks_exact(L)) {
            // SAFETY: every col is below `min_len`.
            let x = unsafe { values.get(c as usize) };
            for (a, &w) in acc.iter_mut().zip(w) {
                *a += w * x;
            }
        }
        for (&r, &a) in self.group_rows[g.rows..g.rows + L].iter().zip(&acc) {
            // SAFETY: every dest is below `min_len`, and only this row writes it.
            unsafe { values.set(self.dest[r as usize] as usize, a) };
        }
    }
}

/// [`DeadSums::groups`] in AVX2: four lanes to a register, each lane's sum `-0.0 + w * x + ...`
/// in entry order with a separate multiply and add (no FMA), so the bits are the scalar loop's.
/// Written with intrinsics so that every group's sums stay in registers whatever the compiler
/// makes of the generic loop.
///
/// # Safety
/// The CPU has AVX2, and as [`DeadSums::groups`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn groups_avx2(s: &DeadSums, groups: &[Group], values: Disjoint) {
    for g in groups {
        // SAFETY: the caller's promise.
        unsafe {
            match (g.lanes, g.lead) {
                (32, false) => group_avx2::<8, false>(s, g, values),
                (8, false) => group_avx2::<2, false>(s, g, values),
                (_, false) => group_avx2::<1, false>(s, g, values),
                (32, true) => group_avx2::<8, true>(s, g, values),
                (8, true) => group_avx2::<2, true>(s, g, values),
                (_, true) => group_avx2::<1, true>(s, g, values),
            }
        }
    }
}

/// One group of `4 * N` lanes (see [`groups_avx2`]).
///
/// # Safety
/// As [`groups_avx2`], and `g.lanes == 4 * N`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn group_avx2<const N: usize, const LEAD: bool>(s: &DeadSums, g: &Group, values: Disjoint) {
    use std::arch::x86_64::*;
    let lanes = 4 * N;
    let wide = &s.wide[g.at..g.at + g.len * lanes];
    let rows = &s.group_rows[g.rows..g.rows + lanes];
    let mut acc = [_mm256_set1_pd(-0.0); N];
    let mut from = 0;
    if LEAD {
        // The first entry, each lane's own slot.
        let lead = &s.lead_cols[g.rows..g.rows + lanes];
        for (v, a) in acc.iter_mut().enumerate() {
            let c = &lead[4 * v..4 * v + 4];
            // SAFETY: every col is below `min_len`; `wide` holds `lanes` weights per entry.
            unsafe {
                let x = _mm256_set_pd(
                    values.get(c[3] as usize),
                    values.get(c[2] as usize),
                    values.get(c[1] as usize),
                    values.get(c[0] as usize),
                );
                *a = _mm256_add_pd(*a, _mm256_mul_pd(_mm256_loadu_pd(wide.as_ptr().add(4 * v)), x));
            }
        }
        from = 1;
    }
    let cols = &s.cols[g.first + from..g.first + g.len];
    for (&c, w) in cols.iter().zip(wide[from * lanes..].chunks_exact(lanes)) {
        // SAFETY: every col is below `min_len`; each chunk of `w` holds `lanes` weights.
        unsafe {
            let x = _mm256_set1_pd(values.get(c as usize));
            for (v, a) in acc.iter_mut().enumerate() {
                *a = _mm256_add_pd(*a, _mm256_mul_pd(_mm256_loadu_pd(w.as_ptr().add(4 * v)), x));
            }
        }
    }
    let mut out = [0.0f64; 4];
    for (v, a) in acc.iter().enumerate() {
        // SAFETY: `out` holds four numbers; every dest is below `min_len`, and only this row
        // writes it.
        unsafe {
            _mm256_storeu_pd(out.as_mut_ptr(), *a);
            for (&r, &x) in rows[4 * v..4 * v + 4].iter().zip(&out) {
                values.set(s.dest[r as usize] as usize, x);
            }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn groups_avx2(s: &DeadSums, groups: &[Group], values: Disjoint) {
    // SAFETY: the caller's promise.
    unsafe { s.groups(groups, values) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::jit::linear::Weight;
    use crate::ir::Expr;

    /// Rows of every kind a segment can hold: 37 that read the same slots (groups of 32 and 4,
    /// one left over), 13 that share all but their first slot (a lead group of 8, one of 4,
    /// one left over), and a short one; weights from params, some negated, some 1.
    #[test]
    fn groups_and_lead_groups_have_the_bits_of_the_scalar_sums() {
        let mut exprs = Arena::default();
        let n_params = 40;
        let param: Vec<u32> = (0..n_params).map(|k| exprs.push(Expr::Param(k))).collect();
        let folded = vec![None; exprs.len()];
        let mut rows = plan::DeadRows { row_start: vec![0], ..plan::DeadRows::default() };
        let shared: Vec<u32> = (0..20).collect();
        let mut push = |cols: Vec<u32>, r: usize| {
            for (k, c) in cols.into_iter().enumerate() {
                rows.cols.push(c);
                let coef = (!(r * 7 + k * 3).is_multiple_of(5)).then(|| param[(r + k) % n_params]);
                rows.weights.push(Weight { negate: (r + k).is_multiple_of(3), coef });
            }
            rows.row_start.push(rows.cols.len() as u32);
            rows.dest.push(200 + r as u32);
        };
        let mut r = 0;
        for _ in 0..37 {
            push(shared.clone(), r);
            r += 1;
        }
        for _ in 0..13 {
            push([vec![100 + r as u32], shared.clone()].concat(), r);
            r += 1;
        }
        push(vec![3, 5], r);
        r += 1;
        rows.segments.push(plan::Segment { rows: 0..r, chunks: 0..0, acts: 0..0 });
        let mut sums = DeadSums::new(rows.clone(), &exprs, &folded, 300, 0).unwrap();
        // A piece per group, so that the helper thread may take some.
        sums.segments[0].pieces = pieces(&sums.groups, 1, 1);
        assert_eq!(sums.segments[0].pieces.len(), 4);
        assert_eq!(sums.groups.iter().filter(|g| g.lead).count(), 2);
        assert_eq!(sums.groups.iter().filter(|g| !g.lead).count(), 2);
        let params: Vec<f64> = (0..n_params).map(|k| 0.37 * k as f64 - 6.1).collect();
        sums.reweigh(&params);
        let before: Vec<f64> = (0..300).map(|k| ((k * 29) % 31) as f64 / 3.0 - 5.0).collect();
        // AVX2 (where the CPU has it) and the generic loop alike.
        for avx2 in [sums.avx2, false] {
            sums.avx2 = avx2;
            let mut values = before.clone();
            sums.run(&[], &mut values, &params);
            for row in 0..r {
                let (a, b) = (rows.row_start[row] as usize, rows.row_start[row + 1] as usize);
                let mut acc = -0.0;
                for j in a..b {
                    let w = rows.weights[j];
                    let v = w.coef.map_or(1.0, |c| match exprs.get(c) {
                        Expr::Param(p) => params[p],
                        _ => unreachable!(),
                    });
                    let v = if w.negate { -v } else { v };
                    acc += v * before[rows.cols[j] as usize];
                }
                let got = values[rows.dest[row] as usize];
                assert_eq!(got.to_bits(), acc.to_bits(), "row {row}, avx2 {avx2}: {got} against {acc}");
            }
        }
    }
}
