//! `sigmoid` and `tanh` as every back-end computes them.
//!
//! The platform's `tanh` and `exp` are correctly rounded or nearly so, but they are calls the JIT
//! cannot run four at a time, and a gated cell's step spends much of its time in them (500 per
//! step of a 100-unit LSTM). These are written with `+ - * /`, comparisons and bit operations
//! only, in a fixed order, so `exec::jit::lanes` can compute four lanes at once with the very
//! same roundings: the interpreter, the JIT's calls and its AVX2 lanes give the same bits.
//!
//! Both rest on `exp(y)` for `y <= 0`: `y = k ln 2 + r` with `|r| <= ln 2 / 2` (Cody–Waite: the
//! high part of ln 2 has 32 significant bits, so `k * LN2_HI` is exact), `e^r` by its Taylor
//! series to `r^13 / 13!` (truncation below 1e-17 relative), then `2^k` applied as two factors so
//! that results down in the subnormals are still right. Measured against 50-digit references
//! (`scripts/gate_ulps.py`; `docs/performance.md`, "The gates in lanes"), the error is at most
//! 3 units in the last place, where the platform's is at most 2.

/// `log2(e)`.
pub const LOG2E: f64 = std::f64::consts::LOG2_E;
/// The high part of `ln 2` (32 significant bits: its products with `|k| < 2^11` are exact).
pub const LN2_HI: f64 = 0.6931471803691238;
/// `ln 2 - LN2_HI`.
pub const LN2_LO: f64 = 1.9082149292705877e-10;
/// `1.5 * 2^52`: adding it rounds to an integer (ties to even), kept in the low bits.
pub const ROUND: f64 = 6755399441055744.0;
/// Below this, `e^y` is 0 in f64 (`e^-746 < 2^-1075`): arguments are clamped to it, which keeps
/// `k` in range.
pub const EXP_FLOOR: f64 = -746.0;
/// `1 / n!` for `n = 0..=13`: the Taylor series of `e^r`.
pub const EXP_TAYLOR: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    0.16666666666666666,
    0.041666666666666664,
    0.008333333333333333,
    0.001388888888888889,
    0.0001984126984126984,
    2.48015873015873e-05,
    2.7557319223985893e-06,
    2.755731922398589e-07,
    2.505210838544172e-08,
    2.08767569878681e-09,
    1.6059043836821613e-10,
];
/// Below this `|x|`, `tanh` is its Taylor series; at and above it, `(1 - t) / (1 + t)` with
/// `t = e^(-2|x|)`, where `1 - t` loses less than a bit.
pub const TANH_SERIES_BELOW: f64 = 0.375;
/// The Taylor coefficients of `(tanh(x) / x - 1) / z` in `z = x^2`, from `z^0` up to `z^12`
/// (truncation below 1e-17 relative for `|x| < 0.375`).
pub const TANH_TAYLOR: [f64; 13] = [
    -0.3333333333333333,
    0.13333333333333333,
    -0.05396825396825397,
    0.021869488536155203,
    -0.008863235529902197,
    0.003592128036572481,
    -0.0014558343870513183,
    0.000590027440945586,
    -0.00023912911424355248,
    9.691537956929451e-05,
    -3.927832388331683e-05,
    1.5918905069328964e-05,
    -6.451689215655431e-06,
];
/// The sign bit of an f64.
pub const SIGN: u64 = 1 << 63;

/// `c[0] + c[1] x + ... + c[13] x^13` by Estrin's scheme: pairs, then pairs of pairs, so the
/// chain of dependent operations is 4 deep rather than 13 (the lanes overlap far better).
#[inline]
pub fn estrin14(c: &[f64; 14], x: f64) -> f64 {
    let (x2, p6) = (x * x, c[12] + c[13] * x);
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q0 = (c[0] + c[1] * x) + (c[2] + c[3] * x) * x2;
    let q1 = (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2;
    let q2 = (c[8] + c[9] * x) + (c[10] + c[11] * x) * x2;
    (q0 + q1 * x4) + (q2 + p6 * x4) * x8
}

/// `c[0] + c[1] x + ... + c[12] x^12` by Estrin's scheme (see [`estrin14`]).
#[inline]
pub fn estrin13(c: &[f64; 13], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q0 = (c[0] + c[1] * x) + (c[2] + c[3] * x) * x2;
    let q1 = (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2;
    let q2 = (c[8] + c[9] * x) + (c[10] + c[11] * x) * x2;
    (q0 + q1 * x4) + (q2 + c[12] * x4) * x8
}

/// `e^y` for `y <= 0` (and NaN for NaN). Larger `y` are not its job: the callers only ask for
/// `e^(-|x|)` and `e^(-2|x|)`.
#[inline]
pub fn exp_nonpositive(y: f64) -> f64 {
    // `max` would turn a NaN into the floor; this comparison keeps it (as MAXPD does).
    let y = if EXP_FLOOR > y { EXP_FLOOR } else { y };
    let shifted = y * LOG2E + ROUND;
    let kf = shifted - ROUND;
    let r = (y - kf * LN2_HI) - kf * LN2_LO;
    let p = estrin14(&EXP_TAYLOR, r);
    // k in -1076..=0, as an integer from the low bits; 2^k as 2^k1 * 2^k2, both normal.
    let k = (shifted.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let k1 = ((k.wrapping_add(2048) as u64) >> 1) as i64 - 1024;
    let k2 = k.wrapping_sub(k1);
    let s1 = f64::from_bits((k1.wrapping_add(1023) as u64) << 52);
    let s2 = f64::from_bits((k2.wrapping_add(1023) as u64) << 52);
    p * s1 * s2
}

/// The logistic function `1 / (1 + e^-x)`, as `e / (1 + e)` with `e = e^x` for negative `x`
/// (no overflow, and tiny results keep their relative accuracy).
#[inline]
pub fn sigmoid(x: f64) -> f64 {
    let e = exp_nonpositive(-f64::from_bits(x.to_bits() & !SIGN));
    let num = if x >= 0.0 { 1.0 } else { e };
    num / (1.0 + e)
}

/// The hyperbolic tangent.
#[inline]
pub fn tanh(x: f64) -> f64 {
    let bits = x.to_bits();
    let a = f64::from_bits(bits & !SIGN);
    let y = if a < TANH_SERIES_BELOW {
        let z = a * a;
        let q = estrin13(&TANH_TAYLOR, z);
        a + a * (z * q)
    } else {
        let t = exp_nonpositive(-2.0 * a);
        (1.0 - t) / (1.0 + t)
    };
    f64::from_bits(y.to_bits() | (bits & SIGN))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (both finite, same sign or zero).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let i = v.to_bits() as i64;
            if i < 0 { i64::MIN - i } else { i }
        };
        key(a).abs_diff(key(b))
    }

    /// Arguments spread over every range the functions treat apart: a dense grid near 0,
    /// exponentially spaced magnitudes up to overflow, both signs.
    fn arguments() -> Vec<f64> {
        let mut xs = Vec::new();
        for k in 0..200_000 {
            xs.push(-25.0 + k as f64 * 2.5e-4);
        }
        let mut m = 1e-300;
        while m < 1e300 {
            xs.extend([m, -m]);
            m *= 1.013;
        }
        xs
    }

    #[test]
    fn tanh_is_within_three_ulps_of_the_platform_and_keeps_its_special_values() {
        let worst = arguments().into_iter().map(|x| ulps(tanh(x), x.tanh())).max().unwrap_or(0);
        assert!(worst <= 3, "{worst} ulps");
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert_eq!(tanh(f64::MIN_POSITIVE / 8.0), f64::MIN_POSITIVE / 8.0);
        assert!(tanh(f64::NAN).is_nan());
        // Odd, exactly.
        for x in [0.1, 0.375, 0.7, 3.0, 19.0] {
            assert_eq!(tanh(-x), -tanh(x));
        }
    }

    #[test]
    fn sigmoid_is_within_three_ulps_of_the_platform_formula_down_to_the_subnormals() {
        for x in arguments() {
            // The platform's reference, written so that it is accurate for both signs.
            let want = if x >= 0.0 { 1.0 / (1.0 + (-x).exp()) } else { x.exp() / (1.0 + x.exp()) };
            if want < f64::MIN_POSITIVE {
                // Subnormal results: the two-factor scaling rounds twice.
                assert!((sigmoid(x) - want).abs() <= 2.0 * 4.9e-324, "sigmoid({x}) = {} against {want}", sigmoid(x));
            } else {
                let d = ulps(sigmoid(x), want);
                assert!(d <= 3, "sigmoid({x}): {d} ulps ({} against {want})", sigmoid(x));
            }
        }
        assert_eq!(sigmoid(0.0), 0.5);
        assert_eq!(sigmoid(-0.0), 0.5);
        assert_eq!(sigmoid(f64::INFINITY), 1.0);
        assert_eq!(sigmoid(f64::NEG_INFINITY), 0.0);
        assert_eq!(sigmoid(-800.0), 0.0);
        assert!(sigmoid(f64::NAN).is_nan());
    }

    #[test]
    fn exp_nonpositive_is_within_two_ulps_of_the_platform() {
        let mut worst = 0;
        for k in 0..400_000 {
            let y = -(k as f64) * 1.8e-3;
            let want = y.exp();
            if want >= f64::MIN_POSITIVE {
                worst = worst.max(ulps(exp_nonpositive(y), want));
            }
        }
        assert!(worst <= 2, "{worst} ulps");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
    }
}
