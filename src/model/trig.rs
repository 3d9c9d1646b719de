//! Sine and cosine of one angle together, for the solver's inner loops.
//!
//! The element assembly and the position quadrature evaluate `(sin θ, cos θ)` about 5,000 times
//! per case-study evaluation; libm's `sincos` spent about 115 instructions on each (callgrind), a
//! fifth of an evaluation. Here the argument is reduced once by a three-part π/2 (Cody–Waite) and
//! both kernels are the minimax polynomials of fdlibm's `__kernel_sin`/`__kernel_cos` on
//! [−π/4, π/4], with no branches on the common path. The result is within a few units in the last
//! place of libm's (tested), far below the solver's tolerances. Arguments beyond
//! [`REDUCED_RANGE`] (a beam turned through more than 10⁵ rad) and non-finite ones go to libm.

use std::f64::consts::FRAC_2_PI;

/// |x| up to which the three-part reduction is used: n = round(2x/π) < 2¹⁷, so n times the
/// 33-bit leading parts of π/2 is exact.
pub const REDUCED_RANGE: f64 = 1e5;

// π/2 = PIO2_1 + PIO2_2 + PIO2_3 (fdlibm's pio2_1, pio2_2, pio2_2t): the first two have 33
// significant bits.
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E03_7073);

// sin r ≈ r + r³ (S1 + r² S2 + … + r¹⁰ S6) on |r| ≤ π/4 (fdlibm k_sin.c).
const S1: f64 = -0.166_666_666_666_666_32;
const S2: f64 = 0.008_333_333_333_322_49;
const S3: f64 = -0.000_198_412_698_298_579_5;
const S4: f64 = 2.755_731_370_707_006_8e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;

// cos r ≈ 1 − r²/2 + r⁴ (C1 + r² C2 + … + r¹⁰ C6) on |r| ≤ π/4 (fdlibm k_cos.c).
const C1: f64 = 0.041_666_666_666_666_6;
const C2: f64 = -0.001_388_888_888_887_411;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// 1.5 · 2⁵²: adding it rounds a double of magnitude below 2⁵¹ to the nearest integer, which then
/// sits in the low bits of the sum's mantissa.
const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= REDUCED_RANGE || !x.is_finite() {
        return x.sin_cos();
    }
    reduced(x)
}

/// `(sin x, cos x)` for finite |x| < [`REDUCED_RANGE`]: the common path of [`sin_cos`] and of
/// every lane of [`sin_cos_lanes`].
#[inline(always)]
fn reduced(x: f64) -> (f64, f64) {
    let shifted = x * FRAC_2_PI + ROUNDING;
    let n = shifted - ROUNDING;
    // n mod 4 sits in the low bits of the mantissa (two's complement: right for negative n too).
    let quadrant = shifted.to_bits();
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = r * r;
    let sin_r = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let cos_r = (1.0 - 0.5 * z) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    // sin(r + nπ/2) and cos(r + nπ/2): swapped for odd n, signs by quadrant. Selected with bit
    // masks rather than branches, which the quadrant of a sweep of angles would mispredict (and
    // which vectorise across lanes).
    let swap = 0u64.wrapping_sub(quadrant & 1);
    let (sin_bits, cos_bits) = (sin_r.to_bits(), cos_r.to_bits());
    let sin = (sin_bits & !swap) | (cos_bits & swap);
    let cos = (cos_bits & !swap) | (sin_bits & swap);
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = (quadrant.wrapping_add(1) & 2) << 62;
    (f64::from_bits(sin ^ sin_sign), f64::from_bits(cos ^ cos_sign))
}

/// [`sin_cos`] of every lane: the same operations lane by lane, written so that the compiler
/// can run the lanes in SIMD registers (the assembly's Gauss points of one element). Bit for bit
/// the scalar results.
#[inline]
pub fn sin_cos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    lanes_body(x)
}

/// How the lanes are compiled: a value of this type is passed down the hot loops, so that the
/// AVX2 build of a loop calls the AVX2 build of [`sin_cos_lanes`] (which the compiler does not
/// inline well: kept as its own function, four lanes to a register).
pub trait Lanes: Copy {
    fn sin_cos<const N: usize>(self, x: [f64; N]) -> ([f64; N], [f64; N]);
}

/// The baseline x86-64 (or any other) CPU.
#[derive(Clone, Copy)]
pub struct Baseline;

impl Lanes for Baseline {
    #[inline]
    fn sin_cos<const N: usize>(self, x: [f64; N]) -> ([f64; N], [f64; N]) {
        sin_cos_lanes(x)
    }
}

/// A CPU with AVX2: only [`Avx2::detect`] makes one.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Avx2 {
    _detected: (),
}

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    pub fn detect() -> Option<Self> {
        std::arch::is_x86_feature_detected!("avx2").then_some(Self { _detected: () })
    }
}

#[cfg(target_arch = "x86_64")]
impl Lanes for Avx2 {
    #[inline]
    fn sin_cos<const N: usize>(self, x: [f64; N]) -> ([f64; N], [f64; N]) {
        // SAFETY: an `Avx2` exists only where `detect` found AVX2.
        unsafe { sin_cos_lanes_avx2(x) }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn sin_cos_lanes_avx2<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    lanes_body(x)
}

#[inline(always)]
fn lanes_body<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    if x.iter().any(|v| v.abs() >= REDUCED_RANGE || v.is_nan()) {
        let mut out = ([0.0; N], [0.0; N]);
        for (i, &v) in x.iter().enumerate() {
            (out.0[i], out.1[i]) = sin_cos(v);
        }
        return out;
    }
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    for i in 0..N {
        (sin[i], cos[i]) = reduced(x[i]);
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn worst_error(xs: impl Iterator<Item = f64>) -> f64 {
        xs.map(|x| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            (s - s0).abs().max((c - c0).abs())
        })
        .fold(0.0, f64::max)
    }

    #[test]
    fn agrees_with_libm_to_a_few_ulp_over_the_reduced_range() {
        // A dense sweep of small angles, every quadrant boundary's neighbourhood, and a sparse
        // sweep out to the end of the reduced range.
        let small = (-200_000..=200_000).map(|k| k as f64 * 1e-4);
        assert!(worst_error(small) < 4.5e-16);
        let boundaries = (-4_000..=4_000).flat_map(|k| {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            [x - 1e-9, x, x + 1e-9, x + 0.785, x - 0.785]
        });
        assert!(worst_error(boundaries) < 4.5e-16);
        let large = (0..=100_000).map(|k| -REDUCED_RANGE + k as f64 * 1.999_99);
        assert!(worst_error(large) < 4.5e-16);
    }

    #[test]
    fn lanes_give_the_scalar_bits_including_the_libm_fallback() {
        let angles: Vec<f64> = (-3_000..3_000).map(|k| k as f64 * 0.781 + 1e-3).collect();
        for chunk in angles.chunks_exact(4) {
            let x: [f64; 4] = chunk.try_into().unwrap();
            let (sines, cosines) = sin_cos_lanes(x);
            for i in 0..4 {
                let (s, c) = sin_cos(x[i]);
                assert_eq!((sines[i].to_bits(), cosines[i].to_bits()), (s.to_bits(), c.to_bits()));
            }
        }
        // One lane out of the reduced range, or not finite, sends the others through libm's
        // path too: still the scalar bits lane by lane.
        for odd in [2e5, f64::NAN, f64::INFINITY, -REDUCED_RANGE] {
            let x = [0.3, odd, -1.2, 7.0, 1e-300];
            let (sines, cosines) = sin_cos_lanes(x);
            for i in 0..5 {
                let (s, c) = sin_cos(x[i]);
                assert_eq!(sines[i].to_bits(), s.to_bits(), "sin({}) beside {odd}", x[i]);
                assert_eq!(cosines[i].to_bits(), c.to_bits(), "cos({}) beside {odd}", x[i]);
            }
        }
    }

    #[test]
    fn the_coefficients_are_fdlibms_to_the_bit() {
        let sin = [S1, S2, S3, S4, S5, S6].map(f64::to_bits);
        let cos = [C1, C2, C3, C4, C5, C6].map(f64::to_bits);
        assert_eq!(
            sin,
            [
                0xBFC5_5555_5555_5549,
                0x3F81_1111_1110_F8A6,
                0xBF2A_01A0_19C1_61D5,
                0x3EC7_1DE3_57B1_FE7D,
                0xBE5A_E5E6_8A2B_9CEB,
                0x3DE5_D93A_5ACF_D57C
            ]
        );
        assert_eq!(
            cos,
            [
                0x3FA5_5555_5555_554C,
                0xBF56_C16C_16C1_5177,
                0x3EFA_01A0_19CB_1590,
                0xBE92_7E4F_809C_52AD,
                0x3E21_EE9E_BDB4_B1C4,
                0xBDA8_FAE9_BE88_38D4
            ]
        );
    }

    #[test]
    fn exact_at_zero_and_odd_and_even_like_libm() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        for x in [0.3, 1.9, 3.5, 7.7, 123.4] {
            let (s, c) = sin_cos(x);
            let (sm, cm) = sin_cos(-x);
            assert_eq!((s, c), (-sm, cm), "at {x}");
        }
    }

    #[test]
    fn falls_back_to_libm_beyond_the_range_and_for_non_finite_input() {
        for x in [REDUCED_RANGE, -3e5, 1e12] {
            assert_eq!(sin_cos(x), x.sin_cos());
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
}
