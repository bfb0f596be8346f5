//! `sigmoid` and `tanh` four at a time: a layer's gates, applied after the code that computes
//! their arguments ([`plan::DeadRows::acts`](super::plan::DeadRows)).
//!
//! With AVX2 each lane does the operations of [`crate::ir::math`] in the same order (the two
//! branches of `tanh` are both computed and one is selected), so every lane has the bits of the
//! scalar function the interpreter applies. Without AVX2 the scalar function is applied.

use crate::ir::Func;
use crate::ir::math;

/// A gate: `values[to] = f(values[from])`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Act {
    pub from: u32,
    pub to: u32,
}

/// The builtins this module applies.
pub(crate) fn handles(f: Func) -> bool {
    matches!(f, Func::Sigmoid | Func::Tanh)
}

/// Applies `f` (one that [`handles`]) to every act, scalar or, with `avx2` (which the caller
/// sets only when the CPU has AVX2), four lanes at a time. Every `from` and `to` is in bounds of
/// `values` (checked when the plan is made).
pub(crate) fn apply(f: Func, acts: &[Act], values: &mut [f64], avx2: bool) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the caller checked that the CPU has AVX2.
        done = unsafe { avx2::apply(f, acts, values) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    let scalar = |x: f64| if f == Func::Sigmoid { math::sigmoid(x) } else { math::tanh(x) };
    for a in &acts[done..] {
        values[a.to as usize] = scalar(values[a.from as usize]);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Act, Func, math};
    use std::arch::x86_64::*;

    /// Applies `f` to the acts four at a time; returns how many it did (a multiple of 4).
    #[target_feature(enable = "avx2")]
    pub(super) fn apply(f: Func, acts: &[Act], values: &mut [f64]) -> usize {
        let lanes = |values: &[f64], a: &[Act]| {
            _mm256_set_pd(
                values[a[3].from as usize],
                values[a[2].from as usize],
                values[a[1].from as usize],
                values[a[0].from as usize],
            )
        };
        let store = |values: &mut [f64], a: &[Act], y: __m256d| {
            let mut out = [0.0; 4];
            // SAFETY: `out` holds four f64s.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), y) };
            for (act, v) in a.iter().zip(out) {
                values[act.to as usize] = v;
            }
        };
        let g = |x: __m256d| if f == Func::Sigmoid { sigmoid(x) } else { tanh(x) };
        // Two vectors at a time: independent chains for the core to overlap.
        let mut pairs = acts.chunks_exact(8);
        for a in &mut pairs {
            let (x0, x1) = (lanes(values, &a[..4]), lanes(values, &a[4..]));
            let (y0, y1) = (g(x0), g(x1));
            store(values, &a[..4], y0);
            store(values, &a[4..], y1);
        }
        let rest = pairs.remainder();
        let mut done = acts.len() - rest.len();
        if rest.len() >= 4 {
            let y = g(lanes(values, &rest[..4]));
            store(values, &rest[..4], y);
            done += 4;
        }
        done
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn splat(v: f64) -> __m256d {
        _mm256_set1_pd(v)
    }

    /// `c0 + c1 x`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn line(c0: f64, c1: f64, x: __m256d) -> __m256d {
        _mm256_add_pd(splat(c0), _mm256_mul_pd(splat(c1), x))
    }

    /// `a + b m`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn fold(a: __m256d, b: __m256d, m: __m256d) -> __m256d {
        _mm256_add_pd(a, _mm256_mul_pd(b, m))
    }

    /// [`math::estrin14`] in four lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn estrin14(c: &[f64; 14], x: __m256d) -> __m256d {
        let (x2, p6) = (_mm256_mul_pd(x, x), line(c[12], c[13], x));
        let x4 = _mm256_mul_pd(x2, x2);
        let x8 = _mm256_mul_pd(x4, x4);
        let q0 = fold(line(c[0], c[1], x), line(c[2], c[3], x), x2);
        let q1 = fold(line(c[4], c[5], x), line(c[6], c[7], x), x2);
        let q2 = fold(line(c[8], c[9], x), line(c[10], c[11], x), x2);
        fold(fold(q0, q1, x4), fold(q2, p6, x4), x8)
    }

    /// [`math::estrin13`] in four lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn estrin13(c: &[f64; 13], x: __m256d) -> __m256d {
        let x2 = _mm256_mul_pd(x, x);
        let x4 = _mm256_mul_pd(x2, x2);
        let x8 = _mm256_mul_pd(x4, x4);
        let q0 = fold(line(c[0], c[1], x), line(c[2], c[3], x), x2);
        let q1 = fold(line(c[4], c[5], x), line(c[6], c[7], x), x2);
        let q2 = fold(line(c[8], c[9], x), line(c[10], c[11], x), x2);
        fold(fold(q0, q1, x4), fold(q2, splat(c[12]), x4), x8)
    }

    /// [`math::exp_nonpositive`] in four lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn exp_nonpositive(y: __m256d) -> __m256d {
        // MAXPD(a, b) is `a > b ? a : b`: a NaN `y` stays, as in the scalar comparison.
        let y = _mm256_max_pd(splat(math::EXP_FLOOR), y);
        let shifted = _mm256_add_pd(_mm256_mul_pd(y, splat(math::LOG2E)), splat(math::ROUND));
        let kf = _mm256_sub_pd(shifted, splat(math::ROUND));
        let r = _mm256_sub_pd(
            _mm256_sub_pd(y, _mm256_mul_pd(kf, splat(math::LN2_HI))),
            _mm256_mul_pd(kf, splat(math::LN2_LO)),
        );
        let p = estrin14(&math::EXP_TAYLOR, r);
        let k = _mm256_sub_epi64(_mm256_castpd_si256(shifted), _mm256_set1_epi64x(math::ROUND.to_bits() as i64));
        let k1 = _mm256_sub_epi64(
            _mm256_srli_epi64::<1>(_mm256_add_epi64(k, _mm256_set1_epi64x(2048))),
            _mm256_set1_epi64x(1024),
        );
        let k2 = _mm256_sub_epi64(k, k1);
        let bias = _mm256_set1_epi64x(1023);
        let s1 = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(k1, bias)));
        let s2 = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(k2, bias)));
        _mm256_mul_pd(_mm256_mul_pd(p, s1), s2)
    }

    /// [`math::sigmoid`] in four lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) fn sigmoid(x: __m256d) -> __m256d {
        let sign = splat(f64::from_bits(math::SIGN));
        let a = _mm256_andnot_pd(sign, x);
        let e = exp_nonpositive(_mm256_xor_pd(a, sign));
        let one = splat(1.0);
        let nonneg = _mm256_cmp_pd::<_CMP_GE_OQ>(x, _mm256_setzero_pd());
        let num = _mm256_blendv_pd(e, one, nonneg);
        _mm256_div_pd(num, _mm256_add_pd(one, e))
    }

    /// [`math::tanh`] in four lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) fn tanh(x: __m256d) -> __m256d {
        let sign = splat(f64::from_bits(math::SIGN));
        let a = _mm256_andnot_pd(sign, x);
        let z = _mm256_mul_pd(a, a);
        let q = estrin13(&math::TANH_TAYLOR, z);
        let series = _mm256_add_pd(a, _mm256_mul_pd(a, _mm256_mul_pd(z, q)));
        let t = exp_nonpositive(_mm256_mul_pd(splat(-2.0), a));
        let one = splat(1.0);
        let ratio = _mm256_div_pd(_mm256_sub_pd(one, t), _mm256_add_pd(one, t));
        let small = _mm256_cmp_pd::<_CMP_LT_OQ>(a, splat(math::TANH_SERIES_BELOW));
        let y = _mm256_blendv_pd(ratio, series, small);
        _mm256_or_pd(y, _mm256_and_pd(x, sign))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every lane has the scalar function's bits (NaN for NaN), over ranges, both branches of
    /// `tanh`, its switch point, and the special values, with the lanes in every position.
    #[test]
    fn the_lanes_have_the_bits_of_the_scalar_functions() {
        let mut xs: Vec<f64> = (0..40_000).map(|k| -30.0 + k as f64 * 1.5e-3).collect();
        let mut m = 1e-310;
        while m < 1e300 {
            xs.extend([m, -m]);
            m *= 1.37;
        }
        let t = math::TANH_SERIES_BELOW;
        xs.extend([t, -t, f64::from_bits(t.to_bits() - 1), 0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
        xs.extend([-745.5, -746.0, -800.0, 709.0, 710.0, 1e-320]);
        // An odd count, so that the scalar remainder runs too.
        xs.push(0.25);
        for f in [Func::Sigmoid, Func::Tanh] {
            let n = xs.len();
            let mut values = xs.clone();
            values.extend(std::iter::repeat_n(0.0, n));
            // Reversed destinations: lanes land in other positions than they were read from.
            let acts: Vec<Act> = (0..n).map(|k| Act { from: k as u32, to: (2 * n - 1 - k) as u32 }).collect();
            apply(f, &acts, &mut values, super::super::avx2());
            for (k, &x) in xs.iter().enumerate() {
                let want = f.apply([x, 0.0, 0.0]);
                let got = values[2 * n - 1 - k];
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "{f:?}({x}): {got} against {want}"
                );
            }
        }
    }
}
