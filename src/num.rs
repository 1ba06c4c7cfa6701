//! The one numeric trait of the crate and small scalar helpers, layer 1 (the bottom): this module
//! owns `Real` (the scalar bound of every numeric block), literals in the scalar type and
//! finiteness checks; it uses nothing of the crate, only nalgebra.
//!
//! Every numeric block is generic over `T: Real`, which is `nalgebra::RealField + Copy`
//! (implemented for `f32` and `f64`). On `no_std` nalgebra computes `sqrt`, `sin`, ... through
//! `libm`; with `std` it uses the platform's maths library.

use nalgebra::RealField;

/// The scalar type of every numeric block: `f32` or `f64` (any `RealField + Copy`).
pub trait Real: RealField + Copy {}

impl<T: RealField + Copy> Real for T {}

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
#[inline]
pub(crate) fn all_finite<'a, T: Real>(xs: impl IntoIterator<Item = &'a T>) -> bool {
    xs.into_iter().all(|x| x.is_finite())
}
