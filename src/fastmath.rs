//! Single-precision sine and cosine without double-precision arithmetic, layer 1: this module
//! owns [`sin_cos_f32`] and uses nothing of the crate but `num` (with nalgebra's maths as the
//! fallback).
//!
//! Hand-written because no well-kept `no_std` crate offers it: `libm::sinf`/`cosf` evaluate in
//! `f64` internally, which a Cortex-M4F has no hardware for (about 1,200 instructions per call
//! under QEMU, and the arm chain needs six sines and six cosines per tick), and `micromath`'s
//! approximations are far less accurate (its `sqrt` is off by up to 6 %). This one is a
//! Cody–Waite reduction by π/2 with a three-part constant, then minimax polynomials on
//! |r| ≤ π/4 (the Cephes `sinf`/`cosf` coefficients), all in `f32`: 39–51 instructions for the
//! pair on the M4F.
//!
//! Accuracy (tested in this file, against `f64`): |error| ≤ 1.2e-7 on [−2π, 2π] — `libm`'s `f32`
//! functions reach 3.0e-8 there — and ≤ 2e-7 up to |x| = 400. On the arm's chain that is a
//! position error below 0.1 µm over the 500 mm reach. Beyond |x| = 400 rad (never a joint angle)
//! and for non-finite input it defers to `libm`.

use nalgebra::ComplexField;

use crate::num::Real;

// π/2 in three parts: PIO2_1 has 8 significant bits, so k · PIO2_1 is exact for |k| < 2^16, and
// the reduction x − k·(PIO2_1 + PIO2_2 + PIO2_3) keeps about 24 + 11 + … bits.
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;
/// Largest |x| handled by the reduction here.
const MAX_REDUCED: f32 = 400.0;

/// (sin x, cos x) in `f32` (module docs for the accuracy).
///
/// ```
/// let (s, c) = endoctl::fastmath::sin_cos_f32(0.5);
/// assert!((s - 0.5f32.sin()).abs() < 2e-7 && (c - 0.5f32.cos()).abs() < 2e-7);
/// ```
#[inline]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    if !(x.abs() <= MAX_REDUCED) {
        return (ComplexField::sin(x), ComplexField::cos(x));
    }
    let half = if x >= 0.0 { 0.5 } else { -0.5 };
    // |x · 2/π| ≤ 255: the conversion cannot saturate.
    let k = (x * core::f32::consts::FRAC_2_PI + half) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let z = r * r;
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// (sin x, cos x) for the crate's scalar: [`sin_cos_f32`] for `f32`, the platform's (or `libm`'s)
/// `sin_cos` for `f64`. The branch is on a constant and disappears after monomorphization.
#[inline]
pub(crate) fn sin_cos<T: Real>(x: T) -> (T, T) {
    if core::mem::size_of::<T>() == core::mem::size_of::<f32>() {
        // T is f32: both conversions are the identity.
        let (s, c) = sin_cos_f32(x.to_subset_unchecked());
        (T::from_subset(&s), T::from_subset(&c))
    } else {
        x.sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_error(lo: f64, hi: f64, n: u32) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..=n {
            let x = (lo + (hi - lo) * f64::from(i) / f64::from(n)) as f32;
            let (s, c) = sin_cos_f32(x);
            let xd = f64::from(x);
            worst = worst
                .max((f64::from(s) - xd.sin()).abs())
                .max((f64::from(c) - xd.cos()).abs());
        }
        worst
    }

    #[test]
    fn accuracy_on_joint_angles() {
        let tau = core::f64::consts::TAU;
        let e = max_error(-tau, tau, 200_000);
        assert!(e <= 1.2e-7, "{e}");
        let e = max_error(-400.0, 400.0, 200_000);
        assert!(e <= 2e-7, "{e}");
    }

    #[test]
    fn quadrant_boundaries_and_special_values() {
        for k in -8..=8 {
            let x = k as f32 * core::f32::consts::FRAC_PI_2;
            let (s, c) = sin_cos_f32(x);
            let xd = f64::from(x);
            assert!((f64::from(s) - xd.sin()).abs() < 2e-7, "{k}");
            assert!((f64::from(c) - xd.cos()).abs() < 2e-7, "{k}");
        }
        assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
        let (s, c) = sin_cos_f32(f32::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos_f32(f32::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        // Beyond the reduced range: libm.
        let (s, c) = sin_cos_f32(1.0e4);
        assert_eq!((s, c), (1.0e4f32.sin(), 1.0e4f32.cos()));
    }

    #[test]
    fn generic_dispatch() {
        let (s, c) = sin_cos(0.7f64);
        assert_eq!((s, c), 0.7f64.sin_cos());
        assert_eq!(sin_cos(0.7f32), sin_cos_f32(0.7));
    }
}
