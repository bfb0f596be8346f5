//! Many copies of one circuit stepped side by side ([`Wide`]): the lane kernel behind
//! [`crate::exec::Batch`].
//!
//! It serves circuits whose every drive is a CSR row of `weight * state` terms with nothing else
//! in a stage (no dead neurons, inputs or remainders: the CSR shape's `states_only` tables), which
//! covers the linear circuits of sweeps and of the benchmark family. The copies share the rows'
//! structure (one circuit) but not their numbers: each lane has its own weights (the params they
//! come from may differ), delays and state.
//!
//! Lanes are laid out in groups of `L` lanes ([`LANES`], or 4 for a batch of 4 copies or
//! fewer): slot `i` of lane `l` in group `g` is `buf[(g * n + i) * L + l]`, so one row entry's
//! weight and state are `L` adjacent numbers and the lane loop compiles to vector instructions:
//! AVX-512 or AVX2 where the CPU has them, chosen at run time ([`Isa`]). The buffers start on a
//! cache line ([`Lines`]), so one state's 8 lanes are one line, not two halves. Each lane
//! performs exactly the scalar CSR shape's operations in its order (the row sums from `-0.0` in
//! entry order, then `solve::rk4`'s or `solve::euler`'s arithmetic), and IEEE arithmetic lane by
//! lane is the scalar arithmetic: every lane's trajectory is bit for bit its single run's.

use super::Jit;
use super::lines::Lines;
use crate::ir::Bound;
use crate::solve::{Method, StepCoefs};

/// Lanes per group: one AVX-512 register of f64, or two AVX2 ones (measured against 4 and 16 at
/// 8 lanes, docs/performance.md).
pub(crate) const LANES: usize = 8;

/// The group width of a batch of 4 copies or fewer (8 would leave half the lanes idle).
const NARROW: usize = 4;

/// The lane kernel's tables, coefficients and buffers.
pub(crate) struct Wide {
    /// States per lane.
    n: usize,
    /// Lanes in use (the last group is padded with copies of lane 0).
    lanes: usize,
    /// Lanes per group: [`LANES`] or [`NARROW`].
    width: usize,
    groups: usize,
    row_start: Vec<u32>,
    /// See [`Rows::uniform`].
    uniform: Vec<u8>,
    cols: Vec<u32>,
    /// `[group][entry][lane]`, or `[entry]` when every lane has the same weights (`shared`:
    /// a sweep of initial values, say), which keeps them in L1 for every group.
    weights: Lines,
    shared: bool,
    /// `[group][state][lane]`: delays, and the step constants made from them.
    eps: Vec<f64>,
    rk4: StepCoefs,
    rk4_h: Option<f64>,
    /// `rk4`'s `c1`, `c3` and `c4`, aligned as the state is; `[state]` alone when every lane has
    /// the same delays (`eps_shared`: a sweep of a weight or of initial values), which keeps
    /// three of a stage's buffers out of L1.
    coefs: [Lines; 3],
    eps_shared: bool,
    alpha: Lines,
    /// The step the `alpha`s are for, and whether one of them is 1 (a unit delay, which takes
    /// the right-hand side rather than the drive: not this kernel's job).
    alpha_h: Option<(f64, bool)>,
    /// `[group][state][lane]`.
    y: Lines,
    /// One group's stage states, RK4's running sum and its `k2`: `[state][lane]`.
    v0: Lines,
    v1: Lines,
    acc: Lines,
    k2: Lines,
    isa: Isa,
}

impl Wide {
    /// The kernel for one lane per bind of `binds`, all of the circuit `jit` was compiled for
    /// (in the CSR shape), or `None` when its drives are not pure table rows. `jit` is rebound
    /// to every bind in turn to read its lane's weights, and left bound to the first.
    pub(crate) fn new(jit: &mut Jit<'_>, binds: &[Bound]) -> Option<Wide> {
        let first_bind = binds.first()?;
        jit.rebind(first_bind);
        let (row_start, cols, first_w) = jit.pure_drive_tables()?;
        let (row_start, cols, first_w) = (row_start.to_vec(), cols.to_vec(), first_w.to_vec());
        let n = jit.states.len();
        let nnz = cols.len();
        let width = if binds.len() <= NARROW { NARROW } else { LANES };
        let groups = binds.len().div_ceil(width);
        let mut weights = vec![0.0; groups * nnz * width];
        let mut eps = vec![0.0; groups * n * width];
        let mut shared = true;
        for g in 0..groups {
            for l in 0..width {
                // Padding lanes repeat lane 0: finite numbers that nobody reads.
                let bind = binds.get(g * width + l).unwrap_or(first_bind);
                jit.rebind(bind);
                let (rs, cs, w) = jit.pure_drive_tables()?;
                if rs != row_start || cs != cols || jit.states.len() != n {
                    return None;
                }
                // Bits compared: lanes share a table only if it is theirs exactly.
                shared &= w.iter().zip(&first_w).all(|(a, b)| a.to_bits() == b.to_bits());
                for (j, &x) in w.iter().enumerate() {
                    weights[(g * nnz + j) * width + l] = x;
                }
                for (i, &e) in jit.state_eps.iter().enumerate() {
                    eps[(g * n + i) * width + l] = e;
                }
            }
        }
        jit.rebind(first_bind);
        if shared {
            weights = first_w;
        }
        let ok = row_start.len() == n + 1
            && row_start.windows(2).all(|w| w[0] <= w[1])
            && row_start.last().is_some_and(|&e| e as usize == nnz)
            && cols.iter().all(|&c| (c as usize) < n);
        if !ok {
            return None;
        }
        let uniform = row_start
            .chunks(BLOCK)
            .enumerate()
            .map(|(b, _)| {
                let lens = row_start[b * BLOCK..=((b + 1) * BLOCK).min(n)].windows(2).map(|w| w[1] - w[0]);
                let mut lens = lens.peekable();
                match lens.peek().copied() {
                    Some(k @ 1..=8) if lens.all(|l| l == k) => k as u8,
                    _ => 0,
                }
            })
            .collect();
        let buf = Lines::zeros(n * width);
        // Every slot's delay is lane 0's of group 0 for its state (bits compared, as for the weights).
        let eps_shared = eps.iter().enumerate().all(|(k, e)| e.to_bits() == eps[(k / width % n) * width].to_bits());
        let coefs_len = if eps_shared { n } else { eps.len() };
        Some(Wide {
            n,
            lanes: binds.len(),
            width,
            groups,
            row_start,
            uniform,
            shared,
            cols,
            weights: Lines::from(&weights),
            coefs: [Lines::zeros(coefs_len), Lines::zeros(coefs_len), Lines::zeros(coefs_len)],
            eps_shared,
            alpha: Lines::zeros(eps.len()),
            y: Lines::zeros(eps.len()),
            eps,
            rk4: StepCoefs::default(),
            rk4_h: None,
            alpha_h: None,
            v0: buf.clone(),
            v1: buf.clone(),
            acc: buf.clone(),
            k2: buf,
            isa: Isa::detect(),
        })
    }

    /// Loads lane `l`'s state.
    pub(crate) fn set_state(&mut self, l: usize, y: &[f64]) {
        let w = self.width;
        let (g, l) = (l / w, l % w);
        for (i, &v) in y.iter().enumerate().take(self.n) {
            self.y[(g * self.n + i) * w + l] = v;
        }
    }

    /// Lane `l`'s state into `y`.
    pub(crate) fn state(&self, l: usize, y: &mut [f64]) {
        let w = self.width;
        let (g, l) = (l / w, l % w);
        for (i, v) in y.iter_mut().enumerate().take(self.n) {
            *v = self.y[(g * self.n + i) * w + l];
        }
    }

    /// Whether [`Wide::step`] can take an Euler step of `h` (no lane has a unit delay at `h`).
    pub(crate) fn euler_ok(&mut self, h: f64) -> bool {
        if self.alpha_h.is_none_or(|(a, _)| a.to_bits() != h.to_bits()) {
            let mut unit = false;
            for (a, &e) in self.alpha.iter_mut().zip(&self.eps) {
                *a = h / e;
                unit |= *a == 1.0;
            }
            self.alpha_h = Some((h, unit));
        }
        self.alpha_h.is_some_and(|(_, unit)| !unit)
    }

    /// One step of `method` (RK4, or Euler where [`Wide::euler_ok`]) of size `h` for every lane.
    /// Returns the first lane and state index holding a non-finite value afterwards.
    pub(crate) fn step(&mut self, method: Method, h: f64) -> Option<(usize, usize)> {
        let rk4 = method == Method::Rk4;
        if rk4 && self.rk4_h.is_none_or(|a| a.to_bits() != h.to_bits()) {
            self.rk4.fill(h, &self.eps);
            let (n, w) = (self.n, self.width);
            for (to, from) in self.coefs.iter_mut().zip([&self.rk4.c1, &self.rk4.c3, &self.rk4.c4]) {
                if self.eps_shared {
                    // Lane 0 of group 0 speaks for every lane.
                    for (i, c) in to.iter_mut().enumerate().take(n) {
                        *c = from[i * w];
                    }
                } else {
                    to.copy_from_slice(from);
                }
            }
            self.rk4_h = Some(h);
        }
        if !rk4 && !self.euler_ok(h) {
            return None;
        }
        match self.width {
            NARROW => self.groups_step::<NARROW>(rk4),
            _ => self.groups_step::<LANES>(rk4),
        }
        self.first_non_finite()
    }

    /// [`Wide::step`]'s work for every group, `L` lanes a group.
    fn groups_step<const L: usize>(&mut self, rk4: bool) {
        let (n, nnz) = (self.n, self.cols.len());
        for g in 0..self.groups {
            let s = g * n * L..(g + 1) * n * L;
            let w = if self.shared { &self.weights[..] } else { &self.weights[g * nnz * L..(g + 1) * nnz * L] };
            let t = Rows::<L> {
                shared: self.shared,
                row_start: &self.row_start,
                uniform: &self.uniform,
                cols: &self.cols,
                weights: w,
            };
            let y = &mut self.y[s.clone()];
            if rk4 {
                let [c1, c3, c4] = &self.coefs;
                let b = [&mut self.v0[..], &mut self.v1[..], &mut self.acc[..], &mut self.k2[..]];
                if self.eps_shared {
                    rk4_on::<L, 1>(self.isa, &t, y, [&c1[..], &c3[..], &c4[..]], b);
                } else {
                    rk4_on::<L, L>(self.isa, &t, y, [&c1[s.clone()], &c3[s.clone()], &c4[s]], b);
                }
            } else {
                let (a, d) = (&self.alpha[s], &mut self.v0[..]);
                match self.isa {
                    // SAFETY: as above.
                    Isa::Avx512 => unsafe { euler_avx512(&t, y, a, d) },
                    // SAFETY: as above.
                    Isa::Avx2 => unsafe { euler_avx2(&t, y, a, d) },
                    Isa::Base => euler_group(&t, y, a, d),
                }
            }
        }
    }

    fn first_non_finite(&self) -> Option<(usize, usize)> {
        let finite = match self.isa {
            // SAFETY: the CPU has the instructions (`Isa::detect`).
            Isa::Avx512 => unsafe { all_finite_avx512(&self.y) },
            // SAFETY: as above.
            Isa::Avx2 => unsafe { all_finite_avx2(&self.y) },
            Isa::Base => all_finite(&self.y),
        };
        if finite {
            return None;
        }
        (0..self.lanes).find_map(|lane| {
            let w = self.width;
            let (g, l) = (lane / w, lane % w);
            (0..self.n).find(|&i| !self.y[(g * self.n + i) * w + l].is_finite()).map(|i| (lane, i))
        })
    }
}

/// One group's rows, `L` lanes: `weights` is `[entry][lane]`, or `[entry]` if `shared`.
struct Rows<'a, const L: usize> {
    shared: bool,
    row_start: &'a [u32],
    /// Per block of [`BLOCK`] rows: the length all its rows have (up to 8), or 0.
    uniform: &'a [u8],
    cols: &'a [u32],
    weights: &'a [f64],
}

/// Rows per block of a pass: the unit of `uniform` (a block whose rows share a length is unrolled).
const BLOCK: usize = 256;

impl<const L: usize> Rows<'_, L> {
    /// Rows `lo..hi`'s sums, each handed to `fin` as it is made, by code unrolled to their
    /// length `k` where they share one.
    #[inline(always)]
    fn block<const W: usize>(&self, k: u8, v: &[f64], lo: usize, hi: usize, fin: &mut impl FnMut(usize, &[f64; L])) {
        // Sparse circuits' rows mostly share one short length: a block whose rows all have it is
        // summed by code unrolled to it (the same additions in the same order).
        match k {
            1 => self.rows::<1, W>(v, lo, hi, fin),
            2 => self.rows::<2, W>(v, lo, hi, fin),
            3 => self.rows::<3, W>(v, lo, hi, fin),
            4 => self.rows::<4, W>(v, lo, hi, fin),
            5 => self.rows::<5, W>(v, lo, hi, fin),
            6 => self.rows::<6, W>(v, lo, hi, fin),
            7 => self.rows::<7, W>(v, lo, hi, fin),
            8 => self.rows::<8, W>(v, lo, hi, fin),
            _ => self.rows::<0, W>(v, lo, hi, fin),
        }
    }

    /// Rows `lo..hi`'s sums, `fin(row, sums)` after each; `K > 0`: every one of them has `K`
    /// entries. `W` is 1 when the lanes share their weights (one per entry), `L` when each has
    /// its own.
    #[inline(always)]
    fn rows<const K: usize, const W: usize>(
        &self,
        v: &[f64],
        lo: usize,
        hi: usize,
        fin: &mut impl FnMut(usize, &[f64; L]),
    ) {
        for i in lo..hi {
            let mut s = [-0.0; L];
            // SAFETY: `Wide::new` checked that `row_start` ascends to `cols.len()`, that every
            // col is below `n` and that a block's `uniform` length is its rows' length; `v` and
            // `weights` are long enough (asserted by `pass`).
            unsafe {
                let a = *self.row_start.get_unchecked(i) as usize;
                let b = if K > 0 { a + K } else { *self.row_start.get_unchecked(i + 1) as usize };
                for j in a..b {
                    let c = *self.cols.get_unchecked(j) as usize;
                    let w = self.weights.get_unchecked(j * W..(j + 1) * W);
                    let x = *at::<L>(v, c);
                    for l in 0..L {
                        s[l] += w[if W == 1 { 0 } else { l }] * x[l];
                    }
                }
            }
            fin(i, &s);
        }
    }

    /// Every lane's sum of each row in order (`-0.0 + w v + ...` over the row's entries in
    /// order: the scalar CSR sum) on the stage state `v`, each handed to `fin(row, sums)` while
    /// it is in registers (through a buffer of sums, a batch took a third longer). `fin` must not
    /// write `v`.
    #[inline(always)]
    fn pass(&self, v: &[f64], mut fin: impl FnMut(usize, &[f64; L])) {
        let n = self.row_start.len() - 1;
        let w = if self.shared { 1 } else { L };
        assert!(v.len() >= n * L && self.weights.len() >= self.cols.len() * w);
        let mut lo = 0;
        while lo < n {
            let hi = (lo + BLOCK).min(n);
            let k = self.uniform.get(lo / BLOCK).copied().unwrap_or(0);
            if self.shared {
                self.block::<1>(k, v, lo, hi, &mut fin);
            } else {
                self.block::<L>(k, v, lo, hi, &mut fin);
            }
            lo = hi;
        }
    }
}

/// Row `i`'s `L` slots of `x`, which has at least `(i + 1) * L` (the caller checked).
#[inline(always)]
unsafe fn at<const L: usize>(x: &[f64], i: usize) -> &[f64; L] {
    // SAFETY: as the caller promises; `[f64; L]` has `f64`'s alignment.
    unsafe { &*x.as_ptr().add(i * L).cast::<[f64; L]>() }
}

/// Row `i`'s step constants for `L` lanes from `x`, which has `E` of them a row: one for every
/// lane (`E == 1`) or one each (`E == L`); `x` has at least `(i + 1) * E` (the caller checked).
#[inline(always)]
unsafe fn coef<const L: usize, const E: usize>(x: &[f64], i: usize) -> [f64; L] {
    if E == 1 {
        // SAFETY: as the caller promises.
        [unsafe { *x.get_unchecked(i) }; L]
    } else {
        // SAFETY: as the caller promises, with `E == L`.
        unsafe { *at::<L>(x, i) }
    }
}

/// [`at`], to write.
#[inline(always)]
unsafe fn at_mut<const L: usize>(x: &mut [f64], i: usize) -> &mut [f64; L] {
    // SAFETY: as [`at`].
    unsafe { &mut *x.as_mut_ptr().add(i * L).cast::<[f64; L]>() }
}

/// One group's scratch: two stage states, RK4's running sum and its `k2`.
type Scratch<'a> = [&'a mut [f64]; 4];

/// `solve::rk4` for one group, lane by lane.
#[inline(always)]
fn rk4_group<const L: usize, const E: usize>(
    t: &Rows<L>,
    y: &mut [f64],
    [c1, c3, c4]: [&[f64]; 3],
    [v0, v1, acc, k2]: Scratch,
) {
    // Each row's stage update is made from its sums while they are in registers. The closures
    // are inlined so that they are compiled for the kernel's instruction set (a closure keeps
    // the features of the function it is written in, which here has none: left out of line,
    // they ran two numbers to an instruction, a fifth of the batch's time). Each loads its
    // inputs into arrays, computes, then stores: with loads and stores interleaved, the
    // compiler cannot tell the buffers apart and leaves the lanes scalar (2.6 times slower).
    assert!(E == 1 || E == L, "step constants are shared or per lane");
    let n = t.row_start.len() - 1;
    let len = n * L;
    assert!([&*y, &*v0, &*v1, &*acc, &*k2].iter().all(|x| x.len() >= len), "lane buffers too short");
    assert!([c1, c3, c4].iter().all(|x| x.len() >= n * E), "step constants too short");
    // SAFETY (every `at` and `at_mut` below): `pass` calls `fin` with rows below `n`, and every
    // buffer has `n * L` slots (asserted above).
    t.pass(
        y,
        #[inline(always)]
        |i, d| unsafe {
            let (y, c) = (*at::<L>(y, i), coef::<L, E>(c1, i));
            *at_mut::<L>(acc, i) = *d;
            *at_mut::<L>(v1, i) = std::array::from_fn(|l| y[l] + c[l] * d[l]);
        },
    );
    t.pass(
        v1,
        #[inline(always)]
        |i, d| unsafe {
            let (y, c) = (*at::<L>(y, i), coef::<L, E>(c1, i));
            *at_mut::<L>(k2, i) = *d;
            *at_mut::<L>(v0, i) = std::array::from_fn(|l| y[l] + c[l] * d[l]);
        },
    );
    t.pass(
        v0,
        #[inline(always)]
        |i, d| unsafe {
            let (y, c, k, a) = (*at::<L>(y, i), coef::<L, E>(c3, i), *at::<L>(k2, i), *at::<L>(acc, i));
            *at_mut::<L>(acc, i) = std::array::from_fn(|l| a[l] + 2.0 * (k[l] + d[l]));
            *at_mut::<L>(v1, i) = std::array::from_fn(|l| y[l] + c[l] * d[l]);
        },
    );
    t.pass(
        v1,
        #[inline(always)]
        |i, d| unsafe {
            let (y0, c, a) = (*at::<L>(y, i), coef::<L, E>(c4, i), *at::<L>(acc, i));
            *at_mut::<L>(y, i) = std::array::from_fn(|l| y0[l] + c[l] * (a[l] + d[l]));
        },
    );
}

/// `solve::euler`'s `y + alpha * drive` for one group (no unit delays), lane by lane. The
/// sums read the state before the step, so the drives go to `d` first.
#[inline(always)]
fn euler_group<const L: usize>(t: &Rows<L>, y: &mut [f64], alpha: &[f64], d: &mut [f64]) {
    let n = t.row_start.len() - 1;
    assert!(d.len() >= n * L, "lane buffer too short");
    // SAFETY: `pass` calls `fin` with rows below `n`, and `d` has `n * L` slots.
    t.pass(
        y,
        #[inline(always)]
        |i, s| unsafe { *at_mut::<L>(d, i) = *s },
    );
    for ((y, &a), &d) in y.iter_mut().zip(alpha).zip(&*d) {
        *y += a * d;
    }
}

/// Whether every number of `y` is finite: `v * 0` is 0 for every finite `v` and NaN
/// otherwise, summed in lanes so that the loop vectorises, four registers' worth of them so
/// that the additions are four chains, not one (one was 8 % of a batch's time).
#[inline(always)]
fn all_finite(y: &[f64]) -> bool {
    const SUMS: usize = 4 * LANES;
    let mut sum = [0.0; SUMS];
    let chunks = y.chunks_exact(SUMS);
    let tail = chunks.remainder();
    for c in chunks {
        for l in 0..SUMS {
            sum[l] += c[l] * 0.0;
        }
    }
    sum.iter().chain(tail).all(|&s| s * 0.0 == 0.0)
}

/// `rk4_group`, `euler_group` and `all_finite` compiled for the CPU feature `$feature` (on other
/// architectures, plain: [`Isa::detect`] never picks them there).
macro_rules! kernels_for {
    ($feature:literal, $rk4:ident, $euler:ident, $finite:ident) => {
        #[cfg_attr(target_arch = "x86_64", target_feature(enable = $feature))]
        unsafe fn $rk4<const L: usize, const E: usize>(t: &Rows<L>, y: &mut [f64], c: [&[f64]; 3], b: Scratch) {
            rk4_group::<L, E>(t, y, c, b)
        }

        #[cfg_attr(target_arch = "x86_64", target_feature(enable = $feature))]
        unsafe fn $euler<const L: usize>(t: &Rows<L>, y: &mut [f64], alpha: &[f64], d: &mut [f64]) {
            euler_group(t, y, alpha, d)
        }

        #[cfg_attr(target_arch = "x86_64", target_feature(enable = $feature))]
        unsafe fn $finite(y: &[f64]) -> bool {
            all_finite(y)
        }
    };
}

kernels_for!("avx2", rk4_avx2, euler_avx2, all_finite_avx2);
kernels_for!("avx512f", rk4_avx512, euler_avx512, all_finite_avx512);

/// [`rk4_group`] in the instruction set `isa`.
#[inline(always)]
fn rk4_on<const L: usize, const E: usize>(isa: Isa, t: &Rows<L>, y: &mut [f64], c: [&[f64]; 3], b: Scratch) {
    match isa {
        // SAFETY: `isa` is what the CPU has (`Isa::detect`).
        Isa::Avx512 => unsafe { rk4_avx512::<L, E>(t, y, c, b) },
        // SAFETY: as above.
        Isa::Avx2 => unsafe { rk4_avx2::<L, E>(t, y, c, b) },
        Isa::Base => rk4_group::<L, E>(t, y, c, b),
    }
}

/// The vector instructions the lane kernel is compiled for, the widest the CPU has (each lane's
/// arithmetic is the same IEEE operations whatever the width: no FMA is formed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Isa {
    Avx512,
    Avx2,
    Base,
}

impl Isa {
    fn detect() -> Isa {
        if super::avx512() {
            Isa::Avx512
        } else if super::avx2() {
            Isa::Avx2
        } else {
            Isa::Base
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::jit::{JitOptions, Shape};
    use crate::exec::{Engine, EngineOptions, InputSource};
    use crate::ir::Circuit;

    fn compile(src: &str) -> Circuit {
        let mut map = crate::source::SourceMap::new();
        let id = map.add("t.rnn", src);
        crate::sema::compile(&mut map, id, None).unwrap_or_else(|d| panic!("{d:?}"))
    }

    /// Every lane's state bits after 40 RK4 steps and 40 Euler steps on `isa`, and whether the
    /// lanes shared their weights and their delays.
    fn run(c: &Circuit, binds: &[Bound], isa: Isa) -> (Vec<u64>, bool, bool) {
        let opts =
            EngineOptions { jit: JitOptions { shape: Some(Shape::Csr), ..Default::default() }, ..Default::default() };
        let mut engine = Engine::new(c, &binds[0], InputSource::defaults(c, &binds[0]), &opts);
        let jit = engine.jit_mut().expect("the JIT");
        let mut wide = Wide::new(jit, binds).expect("table rows only");
        wide.isa = isa;
        let states = c.states();
        for (l, b) in binds.iter().enumerate() {
            let y: Vec<f64> = states.iter().map(|&n| b.init[n]).collect();
            wide.set_state(l, &y);
        }
        for _ in 0..40 {
            assert_eq!(wide.step(Method::Rk4, 1e-3), None);
        }
        for _ in 0..40 {
            assert_eq!(wide.step(Method::Euler, 2e-3), None);
        }
        let mut out = Vec::new();
        let mut y = vec![0.0; states.len()];
        for l in 0..binds.len() {
            wide.state(l, &mut y);
            out.extend(y.iter().map(|v| v.to_bits()));
        }
        (out, wide.shared, wide.eps_shared)
    }

    /// The states of single runs of each bind, by the JIT's scalar code (a circuit without
    /// inputs is the same at every time, so each step runs from 0 to `h`: exactly `h`).
    fn single(c: &Circuit, binds: &[Bound]) -> Vec<u64> {
        let mut out = Vec::new();
        for b in binds {
            let mut engine = Engine::new(c, b, InputSource::defaults(c, b), &EngineOptions::default());
            let mut y: Vec<f64> = c.states().iter().map(|&n| b.init[n]).collect();
            for (m, h) in [(Method::Rk4, 1e-3), (Method::Euler, 2e-3)] {
                engine.set_method(m);
                let mut stepper = engine.stepper();
                for _ in 0..40 {
                    engine.advance(&mut stepper, &mut y, 0.0, h, h).expect("finite");
                }
            }
            out.extend(y.iter().map(|v| v.to_bits()));
        }
        out
    }

    #[test]
    fn every_instruction_set_gives_the_single_runs_bits() {
        // `g` weighs most terms, so that each lane has its own weights; `e` is a delay.
        for src in ["g * 0.99 * a + g * b - 0.1 * d", "g * 0.99 * a + (g * g) * b - 0.1 * d"] {
            let c = compile(&format!(
                "circuit t {{ param g = 1.0; param e = 0.2;
                   var a(e) = 0.0; var b(0.3) = 1.0; var d(0.05) = 0.5;
                   a := {src};
                   b := -a + g * 0.97 * b;
                   d := 0.5 * a + 0.5 * b; }}"
            ));
            let bind = |g: f64, e: f64, a: f64| {
                let set = [("g".to_string(), g), ("e".to_string(), e), ("a".to_string(), a)];
                c.bind(&crate::sema::overrides(&c, &set).expect("known names")).expect("binds")
            };
            let isas: Vec<Isa> = [Isa::Base, Isa::Avx2, Isa::Avx512]
                .into_iter()
                .filter(|&i| match i {
                    Isa::Base => true,
                    Isa::Avx2 => super::super::avx2(),
                    Isa::Avx512 => Isa::detect() == Isa::Avx512,
                })
                .collect();
            for lanes in [3, 9] {
                for (by_param, by_eps) in [(false, false), (true, false), (true, true)] {
                    let binds: Vec<Bound> = (0..lanes)
                        .map(|k| {
                            let k = k as f64;
                            let g = if by_param { 1.0 - 0.01 * k } else { 1.0 };
                            bind(g, if by_eps { 0.2 + 0.01 * k } else { 0.2 }, 0.1 * k)
                        })
                        .collect();
                    let want = single(&c, &binds);
                    for &isa in &isas {
                        let (bits, shared, eps_shared) = run(&c, &binds, isa);
                        let at = format!("{src}: {isa:?}, {lanes} lanes, params {by_param}, delays {by_eps}");
                        assert_eq!((shared, eps_shared), (!by_param, !by_eps), "{at}");
                        assert_eq!(bits, want, "{at}");
                    }
                }
            }
        }
    }
}
