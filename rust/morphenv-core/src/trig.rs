//! `sin_cos` for the integrator's hot path.
//!
//! Every right-hand-side evaluation needs the sines and cosines of five angles, which made libm's
//! `sincos` the largest single cost of a step. The angles of a flying vehicle are almost always
//! inside `[-pi/4, pi/4]`, where the fdlibm kernel polynomials (as in musl's `__sin`/`__cos`) are
//! accurate to about one ulp without any range reduction. Larger arguments (the disturbance
//! tones' `w t + phase`) take a Cody-Waite reduction by `pi/2` into the same kernel, which unlike
//! libm's call can share SIMD registers across tones; beyond [`REDUCTION_LIMIT`] we defer to libm.

#![allow(
    clippy::excessive_precision,
    reason = "fdlibm's constants digit for digit, so they can be checked against its source (the f64s are the same)"
)]
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(|x| < limit)` sends NaN to the cold path in the one comparison the hot path can afford"
)]

use std::f64::consts::{FRAC_2_PI, FRAC_PI_4};

/// Largest `|x|` reduced here. The quotient `n = round(x 2 / pi)` then has at most 20 bits, so
/// `n P1` and `n P2` (33-bit halves of `pi/2`) are exact products.
pub const REDUCTION_LIMIT: f64 = 5.0e5;
/// `pi/2` as `P1 + P2 + P2T`: fdlibm's `pio2_1`, `pio2_2` and `pio2_2t`.
const P1: f64 = 1.570_796_326_734_125_614_17e+00;
const P2: f64 = 6.077_100_506_303_965_976_60e-11;
const P2T: f64 = 2.022_266_248_795_950_631_54e-21;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer (ties to even).
const ROUNDING_SHIFT: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`, within about one ulp of libm.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > FRAC_PI_4 {
        return if x.abs() < REDUCTION_LIMIT { reduced(x) } else { x.sin_cos() };
    }
    kernel(x)
}

/// `sin_cos` through the reduction, for `|x| < REDUCTION_LIMIT`; exactly [`kernel`] for
/// `|x| <= pi/4` (the quotient is then 0).
#[inline(always)]
fn reduced(x: f64) -> (f64, f64) {
    let shifted = x * FRAC_2_PI + ROUNDING_SHIFT;
    let n = shifted - ROUNDING_SHIFT;
    // The low bits of the shifted sum are n in two's complement.
    let quadrant = shifted.to_bits();
    let r = ((x - n * P1) - n * P2) - n * P2T;
    let (s, c) = kernel(r);
    // Quadrant q: (s, c), (c, -s), (-s, -c), (-c, s), without branches (so lanes stay in SIMD
    // registers): odd q swaps, and the sign bits flip by q's bit 1 and (q + 1)'s bit 1.
    let swap = quadrant & 1 == 1;
    let (sin, cos) = if swap { (c, s) } else { (s, c) };
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = (quadrant.wrapping_add(1) & 2) << 62;
    (f64::from_bits(sin.to_bits() ^ sin_sign), f64::from_bits(cos.to_bits() ^ cos_sign))
}

/// [`sin_cos`] of `N` arguments of any size below [`REDUCTION_LIMIT`], lane by lane.
#[inline(always)]
pub fn sin_cos_reduced_lanes<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    if x.iter().any(|v| !(v.abs() < REDUCTION_LIMIT)) {
        for i in 0..N {
            (sin[i], cos[i]) = sin_cos_cold(x[i]);
        }
        return (sin, cos);
    }
    for i in 0..N {
        (sin[i], cos[i]) = reduced(x[i]);
    }
    (sin, cos)
}

/// The fdlibm kernel polynomials, for `|x| <= pi/4`.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    let z = x * x;
    let w = z * z;
    let r = (z * w).mul_add(z.mul_add(S6, S5), z.mul_add(z.mul_add(S4, S3), S2));
    let sin = (z * x).mul_add(z.mul_add(r, S1), x);
    let rc = (w * w).mul_add(z.mul_add(z.mul_add(C6, C5), C4), z * z.mul_add(z.mul_add(C3, C2), C1));
    let hz = 0.5 * z;
    let one_minus_hz = 1.0 - hz;
    let cos = one_minus_hz + (((1.0 - one_minus_hz) - hz) + z * rc);
    (sin, cos)
}

/// `(sin(a + d), cos(a + d))` from `(sin a, cos a)` for a small increment `d`: angle addition with
/// `sin d`, `1 - cos d` as Taylor series, to `d^5` and `d^6` for `|d| <= SMALL_SHIFT` (an RK4
/// stage's usual increment) and to `d^9` and `d^10` up to `1/8`, each truncated below rounding
/// (first omitted term under 5e-17 relative to `d` and `d^2/2`); beyond, a direct evaluation.
// Always inlined, with the rare direct evaluation kept out of line: the RK4 stages make 15 calls a
// step, and a call cost about as much as the series.
#[inline(always)]
pub fn shifted((sin_a, cos_a): (f64, f64), a_plus_d: f64, d: f64) -> (f64, f64) {
    if d.abs() <= SMALL_SHIFT {
        return short_shift_series(sin_a, cos_a, d);
    }
    if d.abs() > 0.125 {
        return sin_cos_cold(a_plus_d);
    }
    shift_series(sin_a, cos_a, d)
}

/// Largest increment [`short_shift_series`] takes: `2^-7` rad.
pub const SMALL_SHIFT: f64 = 0.007_812_5;

/// [`shift_series`] to `d^5` and `d^6`, for `|d| <= SMALL_SHIFT`: the omitted `d^7 / 7!` is then
/// below `4.5e-17 |d|` and `d^8 / 8!` below `1.1e-17 d^2 / 2`.
#[inline(always)]
fn short_shift_series(sin_a: f64, cos_a: f64, d: f64) -> (f64, f64) {
    apply_shift(sin_a, cos_a, short_shift_terms(d))
}

/// `(sin d, 1 - cos d)` as the series of [`short_shift_series`].
#[inline(always)]
fn short_shift_terms(d: f64) -> (f64, f64) {
    const F3: f64 = 1.0 / 6.0;
    const F5: f64 = 1.0 / 120.0;
    const F4: f64 = 1.0 / 24.0;
    const F6: f64 = 1.0 / 720.0;
    let d2 = d * d;
    let sin_d = (-(d * d2)).mul_add((-d2).mul_add(F5, F3), d);
    let one_minus_cos_d = d2 * (-d2).mul_add((-d2).mul_add(F6, F4), 0.5);
    (sin_d, one_minus_cos_d)
}

/// The angle-addition series of [`shifted`], without the range check.
#[inline(always)]
fn shift_series(sin_a: f64, cos_a: f64, d: f64) -> (f64, f64) {
    apply_shift(sin_a, cos_a, shift_terms(d))
}

/// `(sin d, 1 - cos d)` as the Taylor series to `d^9` and `d^10` of [`shifted`], for `|d| <= 1/8`.
#[inline(always)]
fn shift_terms(d: f64) -> (f64, f64) {
    // Horner in d^2 on the reciprocal factorials: 19 flops for the pair.
    const F3: f64 = 1.0 / 6.0;
    const F5: f64 = 1.0 / 120.0;
    const F7: f64 = 1.0 / 5040.0;
    const F9: f64 = 1.0 / 362_880.0;
    const F4: f64 = 1.0 / 24.0;
    const F6: f64 = 1.0 / 720.0;
    const F8: f64 = 1.0 / 40_320.0;
    const F10: f64 = 1.0 / 3_628_800.0;
    let d2 = d * d;
    let sin_d = (-(d * d2)).mul_add((-d2).mul_add((-d2).mul_add((-d2).mul_add(F9, F7), F5), F3), d);
    let one_minus_cos_d = d2 * (-d2).mul_add((-d2).mul_add((-d2).mul_add((-d2).mul_add(F10, F8), F6), F4), 0.5);
    (sin_d, one_minus_cos_d)
}

/// `(sin(a + d), cos(a + d))` from `(sin a, cos a)` and `(sin d, 1 - cos d)`.
#[inline(always)]
fn apply_shift(sin_a: f64, cos_a: f64, (sin_d, one_minus_cos_d): (f64, f64)) -> (f64, f64) {
    (
        sin_a + cos_a.mul_add(sin_d, -(sin_a * one_minus_cos_d)),
        cos_a - cos_a.mul_add(one_minus_cos_d, sin_a * sin_d),
    )
}

/// [`shift_terms`] of `N` increments, as `(sines, one minus cosines)`; `None` when one of them
/// is beyond `1/8` (or not finite).
#[inline]
pub fn shift_terms_lanes<const N: usize>(d: &[f64; N]) -> Option<([f64; N], [f64; N])> {
    if d.iter().any(|v| !(v.abs() <= 0.125)) {
        return None;
    }
    let mut sin_d = [0.0; N];
    let mut one_minus_cos_d = [0.0; N];
    for i in 0..N {
        (sin_d[i], one_minus_cos_d[i]) = shift_terms(d[i]);
    }
    Some((sin_d, one_minus_cos_d))
}

/// `sin(a + d)` lane by lane from `(sin a, cos a)` for one increment `d` shared by every lane:
/// [`shifted`]'s sines, bit for bit, with its series evaluated once. `None` when `|d| > 1/8` (or
/// `d` is not finite), where [`shifted`] evaluates `sin(a + d)` directly.
#[inline(always)]
pub fn shifted_sines_by<const N: usize>(sin_a: &[f64; N], cos_a: &[f64; N], d: f64) -> Option<[f64; N]> {
    let terms = if d.abs() <= SMALL_SHIFT {
        short_shift_terms(d)
    } else if d.abs() <= 0.125 {
        shift_terms(d)
    } else {
        return None;
    };
    Some(std::array::from_fn(|i| apply_shift(sin_a[i], cos_a[i], terms).0))
}

/// `sin(a + d)` lane by lane from `(sin a, cos a)` and the terms of [`shift_terms_lanes`].
#[inline(always)]
pub fn apply_shift_lanes<const N: usize>(sin_a: &[f64; N], cos_a: &[f64; N], terms: &([f64; N], [f64; N])) -> [f64; N] {
    std::array::from_fn(|i| apply_shift(sin_a[i], cos_a[i], (terms.0[i], terms.1[i])).0)
}

/// [`sin_cos`] of `N` angles at once, as `(sines, cosines)`: the same kernel lane by lane, so
/// the compiler can evaluate it in SIMD registers (bit-identical to `N` calls).
#[inline(always)]
pub fn sin_cos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    if x.iter().any(|v| !(v.abs() <= FRAC_PI_4)) {
        return sin_cos_lanes_cold(x);
    }
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    for i in 0..N {
        (sin[i], cos[i]) = kernel(x[i]);
    }
    (sin, cos)
}

with_x86_64_v3! {
    #[cold]
    #[inline(never)]
    fn sin_cos_lanes_cold<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
        let mut sin = [0.0; N];
        let mut cos = [0.0; N];
        for i in 0..N {
            (sin[i], cos[i]) = sin_cos(x[i]);
        }
        (sin, cos)
    }
}

/// [`shifted`] for `N` angles at once: `(sin, cos)` of `a + d` from those of `a`. The lanes share
/// one series, the one their largest increment needs, so when some are within [`SMALL_SHIFT`] and
/// some not, those within get the longer series: the same values to rounding, not bit for bit.
/// Beyond `1/8` they go one by one, out of line, bit-identical to [`shifted`].
#[inline(always)]
pub fn shifted_lanes<const N: usize>(sin_a: &[f64; N], cos_a: &[f64; N], a_plus_d: &[f64; N], d: &[f64; N]) -> ([f64; N], [f64; N]) {
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    if d.iter().all(|v| v.abs() <= SMALL_SHIFT) {
        for i in 0..N {
            (sin[i], cos[i]) = short_shift_series(sin_a[i], cos_a[i], d[i]);
        }
        return (sin, cos);
    }
    if d.iter().all(|v| v.abs() <= 0.125) {
        for i in 0..N {
            (sin[i], cos[i]) = shift_series(sin_a[i], cos_a[i], d[i]);
        }
        return (sin, cos);
    }
    shifted_lanes_cold(sin_a, cos_a, a_plus_d, d)
}

with_x86_64_v3! {
    #[cold]
    #[inline(never)]
    fn shifted_lanes_cold<const N: usize>(sin_a: &[f64; N], cos_a: &[f64; N], a_plus_d: &[f64; N], d: &[f64; N]) -> ([f64; N], [f64; N]) {
        let mut sin = [0.0; N];
        let mut cos = [0.0; N];
        for i in 0..N {
            (sin[i], cos[i]) = shifted((sin_a[i], cos_a[i]), a_plus_d[i], d[i]);
        }
        (sin, cos)
    }
}

with_x86_64_v3! {
    #[cold]
    #[inline(never)]
    fn sin_cos_cold(x: f64) -> (f64, f64) {
        sin_cos(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    #[test]
    fn agrees_with_libm_to_two_ulps_over_the_kernel_range() {
        let n = 200_000;
        for i in 0..=n {
            let x = -FRAC_PI_4 + 2.0 * FRAC_PI_4 * i as f64 / n as f64;
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            if x != 0.0 {
                assert!(ulps(s, s_ref) <= 2.0, "sin({x}) = {s}, libm {s_ref}");
            }
            assert!(ulps(c, c_ref) <= 2.0, "cos({x}) = {c}, libm {c_ref}");
        }
    }

    #[test]
    fn shifted_agrees_with_direct_evaluation() {
        for a in [-1.2, -0.3, 0.0, 0.05, 0.7, 2.5] {
            for d in [
                -0.125,
                -0.015,
                -SMALL_SHIFT,
                -1e-3,
                -1e-9,
                0.0,
                1e-6,
                4e-3,
                0.0078,
                0.0156,
                0.05,
                0.1,
                0.3,
            ] {
                let (s, c) = shifted(sin_cos(a), a + d, d);
                let (s_ref, c_ref) = (a + d).sin_cos();
                assert!(
                    (s - s_ref).abs() < 4.0 * f64::EPSILON && (c - c_ref).abs() < 4.0 * f64::EPSILON,
                    "{a} + {d}"
                );
            }
        }
    }

    #[test]
    fn reduction_agrees_with_libm_to_two_ulps_of_one() {
        // Absolute error in units of 2^-52: about the result's ulp for values near 1, and the honest
        // measure near a zero of sin or cos, where the reduced argument's rounding dominates.
        let mut rng = crate::rng::StableRng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for i in 0..400_000 {
            let scale = [1.0, 10.0, 1e3, 1e5, REDUCTION_LIMIT][i % 5];
            let x = scale * (2.0 * rng.uniform() - 1.0);
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            worst = worst.max((s - s_ref).abs().max((c - c_ref).abs()) / f64::EPSILON);
        }
        assert!(worst <= 2.0, "worst error {worst} x 2^-52");
        for x in [FRAC_PI_4, -FRAC_PI_4, 0.3, -1e-300, 0.0] {
            assert_eq!(reduced(x), kernel(x), "{x}");
        }
    }

    #[test]
    fn reduced_lanes_are_bit_identical_to_one_call_per_argument() {
        for x in [
            [0.1, -3.0, 40.0, 1e4],
            [7.0, 2e5, -REDUCTION_LIMIT, f64::NAN],
            [1.0, 2.0, 3.0, 1e300],
        ] {
            let (s, c) = sin_cos_reduced_lanes(&x);
            for i in 0..4 {
                let one = sin_cos(x[i]);
                assert_eq!((one.0.to_bits(), one.1.to_bits()), (s[i].to_bits(), c[i].to_bits()), "{}", x[i]);
            }
        }
    }

    #[test]
    fn falls_back_outside_the_reduction_range_and_keeps_tiny_angles_exact() {
        for x in [REDUCTION_LIMIT, -1e6, 1e300, f64::INFINITY] {
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            assert_eq!((s.to_bits(), c.to_bits()), (s_ref.to_bits(), c_ref.to_bits()), "{x}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(1e-300).0, 1e-300);
    }

    #[test]
    fn lanes_agree_with_one_call_per_angle() {
        let angles = [[-0.7, -1e-3, 0.0, 0.2, 0.78], [0.1, 0.9, -2.0, 1e-300, f64::NAN]];
        let steps = [
            [0.01, -0.1, 0.3, 1e-9, 0.0],
            [4e-3, -1e-6, 0.0, SMALL_SHIFT, -7e-3],
            [0.01, -0.1, 0.125, -0.0079, 0.05],
        ];
        for (x, d) in angles.iter().flat_map(|x| steps.iter().map(move |d| (*x, *d))) {
            let (s, c) = sin_cos_lanes(x);
            let a_plus_d: [f64; 5] = std::array::from_fn(|i| x[i] + d[i]);
            let (s2, c2) = shifted_lanes(&s, &c, &a_plus_d, &d);
            for i in 0..5 {
                assert_eq!(sin_cos(x[i]).0.to_bits(), s[i].to_bits());
                assert_eq!(sin_cos(x[i]).1.to_bits(), c[i].to_bits());
                let one = shifted(sin_cos(x[i]), a_plus_d[i], d[i]);
                let small = d.iter().filter(|v| v.abs() <= SMALL_SHIFT).count();
                if small == 0 || small == d.len() || d.iter().any(|v| v.abs() > 0.125) {
                    assert_eq!(
                        (one.0.to_bits(), one.1.to_bits()),
                        (s2[i].to_bits(), c2[i].to_bits()),
                        "{x:?} + {d:?}"
                    );
                } else if !x[i].is_nan() {
                    // One series for a mixed group: equal to rounding.
                    assert!(
                        (one.0 - s2[i]).abs() <= f64::EPSILON && (one.1 - c2[i]).abs() <= f64::EPSILON,
                        "{x:?} + {d:?}"
                    );
                }
            }
        }
    }
}
