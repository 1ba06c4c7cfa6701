//! The one numeric trait of the crate and small scalar helpers, layer 1 (the bottom): this module
//! owns `Real` (the scalar bound of every numeric block), literals in the scalar type and
//! finiteness checks; it uses nothing of the crate, only nalgebra.
//!
//! Every numeric block is generic over `T: Real`, which is `nalgebra::RealField + Copy` with
//! the constants zero and one usable in a `const fn` (implemented for `f32` and `f64`). On
//! `no_std` nalgebra computes `sqrt`, `sin`, ... through `libm`; with `std` it uses the
//! platform's maths library.
//!
//! The two constants exist for the `const` constructors of the blocks (a `Controller` built in
//! a `static`, `Controller::uninit`): `RealField`'s `zero()` and `one()` are not `const`.

use nalgebra::{
    ArrayStorage, Isometry3, Matrix3, Quaternion, RealField, SMatrix, Translation3, Unit, Vector3,
};

/// The scalar type of every numeric block: `f32` or `f64`.
pub trait Real: RealField + Copy {
    /// 0, usable in a `const fn`.
    const ZERO: Self;
    /// 1, usable in a `const fn`.
    const ONE: Self;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
}

/// The zero matrix, in a `const fn`.
#[inline]
pub(crate) const fn zeros_const<T: Real, const R: usize, const C: usize>() -> SMatrix<T, R, C> {
    SMatrix::from_array_storage(ArrayStorage([[T::ZERO; R]; C]))
}

/// The zero 3-vector, in a `const fn`.
#[inline]
pub(crate) const fn zero3<T: Real>() -> Vector3<T> {
    zeros_const()
}

/// The 3 × 3 identity, in a `const fn`.
#[inline]
pub(crate) const fn identity3<T: Real>() -> Matrix3<T> {
    let (o, z) = (T::ONE, T::ZERO);
    Matrix3::from_array_storage(ArrayStorage([[o, z, z], [z, o, z], [z, z, o]]))
}

/// The identity isometry, in a `const fn`.
#[inline]
pub(crate) const fn identity_isometry<T: Real>() -> Isometry3<T> {
    let q = Quaternion::new(T::ONE, T::ZERO, T::ZERO, T::ZERO);
    Isometry3::from_parts(Translation3 { vector: zero3() }, Unit::new_unchecked(q))
}

/// Converts an `f64` constant into `T` (exact for `f64`, rounded to nearest for `f32`).
#[inline]
pub(crate) fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Converts a scalar to `f32` for diagnostics carried in error values (never used for control).
#[inline]
pub(crate) fn to_f32<T: Real>(x: T) -> f32 {
    // `RealField` implies `SupersetOf<f64>`; the conversion cannot fail for f32/f64.
    let wide: f64 = x.to_subset_unchecked();
    wide as f32
}

/// Returns `true` when every component of the iterator is finite.
///
/// Branch-free: x · 0 is ±0 for a finite x and NaN for ±∞ and NaN, so the sum of the products is
/// 0 exactly when every component is finite. On the Cortex-M4F that is one multiply-accumulate a
/// component where `is_finite` is an absolute value, a compare, a flag transfer and a branch
/// (the checks run on every input and output of the tick).
#[inline]
pub(crate) fn all_finite<'a, T: Real>(xs: impl IntoIterator<Item = &'a T>) -> bool {
    let zero = T::zero();
    let mut sum = zero;
    for x in xs {
        sum += *x * zero;
    }
    sum == zero
}

/// The index of the first component that is not finite, if any: [`all_finite`] first, the
/// search only when it fails (the cold path).
#[inline]
pub(crate) fn first_non_finite<T: Real>(xs: &[T]) -> Option<u8> {
    if all_finite(xs) {
        None
    } else {
        xs.iter().position(|x| !x.is_finite()).map(|i| i as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::{all_finite, first_non_finite};

    /// F2: the branch-free sum refuses exactly the non-finite components (the largest finite
    /// values and −0 included among the finite), and the index is that of the first one.
    #[test]
    fn f2_all_finite_and_first_non_finite_in_f32_and_f64() {
        fn check<T: super::Real + From<f32>>(special: [f32; 3]) {
            let finite = [
                0.0f32,
                -0.0,
                1.0,
                -1.0,
                f32::MAX,
                f32::MIN,
                f32::MIN_POSITIVE,
                1e-45,
            ];
            let finite: [T; 8] = finite.map(T::from);
            assert!(all_finite(&finite));
            assert_eq!(first_non_finite(&finite), None);
            for bad in special.map(T::from) {
                for i in 0..finite.len() {
                    let mut xs = finite;
                    xs[i] = bad;
                    assert!(!all_finite(&xs), "{i}");
                    assert_eq!(first_non_finite(&xs), Some(i as u8));
                    xs[finite.len() - 1] = bad;
                    assert_eq!(first_non_finite(&xs), Some(i as u8));
                }
            }
        }
        let special = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        check::<f32>(special);
        check::<f64>(special);
        assert!(all_finite(&[f64::MAX, f64::MIN, 5e-324]));
    }
}
