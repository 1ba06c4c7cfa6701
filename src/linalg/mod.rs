//! Dense 6 × 6 linear algebra for the PTM's Jacobians, layer 1: this module owns the crate's one
//! LU factorization with partial pivoting ([`Lu6`]: factor, solve, inverse, exact 1-norm of the
//! inverse and the 1-norm condition number), its typed refusal ([`LinalgError`]) and the matrix 1-norm ([`one_norm`]); it is
//! `no_std`, allocation-free and panic-free (no indexing, no unwrapping: fixed arrays walked by
//! iterators and `get`), generic over `f32`/`f64`, and uses only `num` and nalgebra. It also
//! holds the bounded Levenberg–Marquardt iteration that the crate's fits share (`bounded_lm`,
//! crate-private) and its damping and box-projection rules (`damping`, crate-private).
//!
//! The PTM solver inverts its length Jacobian with it once per re-linearization, and the design
//! tools compute the exact 1-norm condition number ‖J_s‖₁‖J_s⁻¹‖₁ of every evaluated pose from
//! the same factorization. nalgebra's own `lu()` is not used in the core because its index checks
//! leave panic paths in the control tick and its cost on the Cortex-M4F varied with inlining
//! (docs/faults.md F15, docs/measurements.md).
//!
//! ```
//! use endoctl::linalg::{Lu6, one_norm};
//! use endoctl::nalgebra::{Matrix6, Vector6};
//!
//! let a = Matrix6::<f64>::from_fn(|i, j| if i == j { 4.0 } else { 1.0 / (1.0 + (i + j) as f64) });
//! let lu = Lu6::new(&a).unwrap();
//! let x = lu.solve(&Vector6::repeat(1.0)).unwrap();
//! assert!((a * x - Vector6::repeat(1.0)).amax() < 1e-14);
//! let cond = one_norm(&a) * lu.inverse_one_norm().unwrap();
//! assert!(cond >= 1.0 && cond < 10.0);
//! ```

pub(crate) mod bounded_lm;
pub(crate) mod damping;
mod lu;

pub use lu::{Lu6, N};

use core::fmt;

use nalgebra::Matrix6;

use crate::num::Real;

/// Why a matrix was refused. Every refusal is typed: no function of this module returns a NaN or
/// an infinity inside an `Ok`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum LinalgError {
    /// An input entry is NaN or ±∞, or a result overflowed to a non-finite value.
    NonFinite,
    /// The largest candidate pivot of this column (0-based), after the eliminations of the
    /// previous columns, is at or below the relative pivot tolerance times ‖A‖₁: the matrix is
    /// singular or too ill-conditioned to invert in this precision.
    Singular {
        /// Column (elimination step) whose pivot was too small, 0..=5.
        column: u8,
    },
}

impl fmt::Display for LinalgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite => f.write_str("non-finite matrix entry or result"),
            Self::Singular { column } => {
                write!(f, "singular matrix: no usable pivot in column {column}")
            }
        }
    }
}

impl core::error::Error for LinalgError {}

/// The matrix 1-norm ‖m‖₁: the largest absolute column sum. NaN-propagating: a NaN entry makes
/// the result NaN, never a silently smaller maximum.
///
/// ```
/// use endoctl::linalg::one_norm;
/// use endoctl::nalgebra::Matrix6;
/// let mut m = Matrix6::<f32>::identity();
/// m[(0, 3)] = -2.0;
/// assert_eq!(one_norm(&m), 3.0);
/// m[(5, 5)] = f32::NAN;
/// assert!(one_norm(&m).is_nan());
/// ```
#[inline]
pub fn one_norm<T: Real>(m: &Matrix6<T>) -> T {
    let mut best = T::zero();
    for col in m.column_iter() {
        let s = col.iter().fold(T::zero(), |acc, x| acc + x.abs());
        // NaN-sticky: once a column sum is NaN, no later finite sum replaces it.
        if !(s <= best) && best >= T::zero() {
            best = s;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_norm_is_the_largest_column_sum() {
        let m = Matrix6::<f64>::from_fn(|i, j| if j == 2 { -(i as f64) } else { 1.0 });
        assert_eq!(one_norm(&m), 15.0);
        assert_eq!(one_norm(&Matrix6::<f64>::zeros()), 0.0);
    }

    #[test]
    fn one_norm_propagates_nan() {
        let mut m = Matrix6::<f64>::identity() * 100.0;
        m[(2, 0)] = f64::NAN;
        assert!(one_norm(&m).is_nan());
        let mut m = Matrix6::<f32>::identity();
        m[(4, 5)] = f32::INFINITY;
        assert_eq!(one_norm(&m), f32::INFINITY);
    }

    #[test]
    fn error_display() {
        assert_eq!(
            std::format!("{}", LinalgError::Singular { column: 3 }),
            "singular matrix: no usable pivot in column 3"
        );
    }
}
