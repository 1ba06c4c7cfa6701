//! Single-precision sine, cosine and square root without double-precision or integer-emulated
//! arithmetic, layer 1: this module owns [`sin_cos_f32`] and [`sqrt_f32`] and uses nothing of the
//! crate but `num` (with nalgebra's maths as the fallback).
//!
//! **Square root.** `libm::sqrtf` (nalgebra's on `no_std`) is a bit-by-bit integer algorithm:
//! about 57 instructions a call on the Cortex-M4F, whose FPU has a square root instruction that
//! safe Rust cannot reach in `core`, and the control tick took 17 of them (about 730
//! instructions). [`sqrt_f32`] starts from the exponent-halving bit estimate (relative error
//! below 3.5 %) and takes three Heron steps y ← (y + x/y)/2 (the error squares each time:
//! 6e-4, 2e-7, then rounding): 16 instructions, within one unit in the last place of the
//! correctly rounded result (tested) for every positive normal input; ±0 returns itself, and
//! subnormals, infinities, negatives and NaN go to `libm`. Used on the tick's paths through
//! the crate-internal `sqrt` and `norm` helpers (f64 keeps the platform's correctly rounded `sqrt`),
//! and in two of nalgebra's algorithms re-stated operation for operation with that square root
//! (`scaled_axis`, the rotation vector; `quaternion_from_matrix`, the flange pose's quaternion):
//! nalgebra's own call libm's `sqrtf` on `no_std`.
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

use crate::num::{Real, lit};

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

/// √x in `f32` (module docs: within one ulp of the correctly rounded value).
///
/// ```
/// let y = endoctl::fastmath::sqrt_f32(2.0);
/// assert!((y - core::f32::consts::SQRT_2).abs() <= f32::EPSILON * 2.0);
/// assert!(endoctl::fastmath::sqrt_f32(-1.0).is_nan());
/// ```
#[inline]
pub fn sqrt_f32(x: f32) -> f32 {
    if !(f32::MIN_POSITIVE..=f32::MAX).contains(&x) {
        // √±0 = ±0 exactly (IEEE 754), without libm's call: a zero lateral force is common.
        return if x == 0.0 { x } else { ComplexField::sqrt(x) };
    }
    // Halving the biased exponent: √x within 3.5 %.
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1fbd_1df5);
    y = 0.5 * (y + x / y);
    y = 0.5 * (y + x / y);
    0.5 * (y + x / y)
}

/// √x for the crate's scalar: [`sqrt_f32`] for `f32`, the platform's (or `libm`'s) `sqrt` for
/// `f64`. The branch is on a constant and disappears after monomorphization.
#[inline]
pub(crate) fn sqrt<T: Real>(x: T) -> T {
    if core::mem::size_of::<T>() == core::mem::size_of::<f32>() {
        T::from_subset(&sqrt_f32(x.to_subset_unchecked()))
    } else {
        x.sqrt()
    }
}

/// The rotation vector θ·axis of `q` (rad), as nalgebra's `UnitQuaternion::scaled_axis` computes
/// it, operation for operation (the same result to the bit in `f64`), with the crate's [`sqrt`]
/// for the one norm it needs: nalgebra's takes the norm of the vector part twice, two software
/// square roots on `no_std` f32 (about 110 instructions a tick on the Cortex-M4F).
#[inline]
pub(crate) fn scaled_axis<T: Real>(q: &nalgebra::UnitQuaternion<T>) -> nalgebra::Vector3<T> {
    let c = &q.quaternion().coords;
    let (w, v) = (c.w, nalgebra::Vector3::new(c.x, c.y, c.z));
    let v = if w >= T::zero() { v } else { -v };
    let squared = v.norm_squared();
    if !(squared > T::zero()) {
        return nalgebra::Vector3::zeros();
    }
    let n = sqrt(squared);
    v.unscale(n) * (n.atan2(w.abs()) * lit(2.0))
}

/// The unit quaternion of a rotation matrix, as nalgebra's `UnitQuaternion::from_rotation_matrix`
/// computes it (the same four branches on the trace and the diagonal, operation for operation:
/// the same result to the bit in `f64`), with the crate's [`sqrt`]: nalgebra's is libm's software
/// `sqrtf` on `no_std` f32 (the arm's flange pose, once a tick).
#[inline]
pub(crate) fn quaternion_from_matrix<T: Real>(
    m: &nalgebra::Matrix3<T>,
) -> nalgebra::UnitQuaternion<T> {
    let (m00, m01, m02) = (m.m11, m.m12, m.m13);
    let (m10, m11, m12) = (m.m21, m.m22, m.m23);
    let (m20, m21, m22) = (m.m31, m.m32, m.m33);
    let tr = m00 + m11 + m22;
    let quarter: T = lit(0.25);
    let two: T = lit(2.0);
    let q = if tr > T::zero() {
        let denom = sqrt(tr + T::one()) * two;
        nalgebra::Quaternion::new(
            quarter * denom,
            (m21 - m12) / denom,
            (m02 - m20) / denom,
            (m10 - m01) / denom,
        )
    } else if m00 > m11 && m00 > m22 {
        let denom = sqrt(T::one() + m00 - m11 - m22) * two;
        nalgebra::Quaternion::new(
            (m21 - m12) / denom,
            quarter * denom,
            (m01 + m10) / denom,
            (m02 + m20) / denom,
        )
    } else if m11 > m22 {
        let denom = sqrt(T::one() + m11 - m00 - m22) * two;
        nalgebra::Quaternion::new(
            (m02 - m20) / denom,
            (m01 + m10) / denom,
            quarter * denom,
            (m12 + m21) / denom,
        )
    } else {
        let denom = sqrt(T::one() + m22 - m00 - m11) * two;
        nalgebra::Quaternion::new(
            (m10 - m01) / denom,
            (m02 + m20) / denom,
            (m12 + m21) / denom,
            quarter * denom,
        )
    };
    nalgebra::UnitQuaternion::new_unchecked(q)
}

/// The Euclidean norm of a vector with [`sqrt`].
#[inline]
pub(crate) fn norm<T: Real, const R: usize>(v: &nalgebra::SVector<T, R>) -> T {
    sqrt(v.norm_squared())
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
    fn quaternion_from_matrix_is_nalgebras_to_the_bit_in_f64() {
        use nalgebra::{Rotation3, UnitQuaternion, Vector3};
        // The four branches: a positive trace, and each of the three diagonal maxima.
        let axes = [
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(1.0, 0.1, -0.1),
            Vector3::new(0.1, 1.0, 0.2),
            Vector3::new(-0.1, 0.2, 1.0),
        ];
        for (axis, angle) in axes.iter().zip([0.7, 3.0, 3.0, 3.0]) {
            let r = Rotation3::new(axis.normalize() * angle);
            let ours = super::quaternion_from_matrix(r.matrix());
            let theirs = UnitQuaternion::from_rotation_matrix(&r);
            assert_eq!(ours.coords, theirs.coords, "axis {axis:?} angle {angle}");
        }
    }

    /// Within one ulp of the correctly rounded square root (std's) over the positive normal
    /// range, and libm's answer for the special values.
    #[test]
    fn sqrt_f32_within_one_ulp() {
        let mut x = f32::MIN_POSITIVE;
        let mut n = 0u32;
        while x < f32::MAX / 1.001 {
            for k in 0..8 {
                let v = x * (1.0 + k as f32 * 0.123_456_7);
                let want = v.sqrt();
                let got = sqrt_f32(v);
                let ulps = (got.to_bits() as i64 - want.to_bits() as i64).abs();
                assert!(ulps <= 1, "{v}: {got} vs {want}");
                n += 1;
            }
            x *= 1.000_7;
        }
        assert!(n > 100_000);
        for v in [0.0f32, -0.0, 1e-40, f32::INFINITY] {
            assert_eq!(sqrt_f32(v).to_bits(), v.sqrt().to_bits());
        }
        assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
        assert_eq!(sqrt(4.0f64), 2.0);
        assert_eq!(sqrt(4.0f32), 2.0);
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
