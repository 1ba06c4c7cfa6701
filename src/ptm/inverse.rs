//! A 6 × 6 inverse by Gauss–Jordan elimination with partial pivoting, for the solver's
//! linearization.
//!
//! Hand-written instead of nalgebra's `try_inverse` for two measured reasons (docs/faults.md F15):
//! nalgebra's generic LU leaves index-check panic paths in the control tick (found in the
//! Cortex-M4F disassembly), and its cost there varied between 3,100 and about 17,000
//! instructions with the compiler's inlining decisions in the same firmware. This version works
//! on fixed arrays through iterators and `get`, so it has no panic path and does the same 36
//! pivot-row updates every time.

use nalgebra::Matrix6;

use crate::num::Real;

const N: usize = 6;

/// The inverse of `m`, or `None` when a pivot is zero or non-finite or the result is not finite
/// (singular or non-finite input). Partial pivoting: at each step the row with the largest |entry| in the pivot column.
///
/// The result matches nalgebra's LU inverse to rounding on the solver's Jacobians (tested).
pub(crate) fn invert6<T: Real>(m: &Matrix6<T>) -> Option<Matrix6<T>> {
    // Augmented rows [m | I], row-major.
    let mut a = [[T::zero(); 2 * N]; N];
    for (j, col) in m.as_slice().chunks_exact(N).enumerate() {
        for (row, x) in a.iter_mut().zip(col) {
            if let Some(slot) = row.get_mut(j) {
                *slot = *x;
            }
        }
    }
    for (i, row) in a.iter_mut().enumerate() {
        if let Some(one) = row.get_mut(N + i) {
            *one = T::one();
        }
    }
    for k in 0..N {
        // Pivot: the largest |a[i][k]| for i ≥ k.
        let mut p = k;
        let mut best = T::zero();
        for (i, row) in a.iter().enumerate().skip(k) {
            let v = row.get(k).map_or(T::zero(), |x| x.abs());
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > T::zero() && best.is_finite()) {
            return None;
        }
        if p != k {
            let (lo, hi) = a.split_at_mut_checked(p)?;
            core::mem::swap(lo.get_mut(k)?, hi.first_mut()?);
        }
        // Normalize the pivot row, then clear column k in every other row.
        let pivot_row = a.get_mut(k)?;
        let inv = T::one() / *pivot_row.get(k)?;
        for x in pivot_row.iter_mut() {
            *x *= inv;
        }
        let pivot_row = *pivot_row;
        for (i, row) in a.iter_mut().enumerate() {
            if i == k {
                continue;
            }
            let f = *row.get(k)?;
            if f != T::zero() {
                for (x, pk) in row.iter_mut().zip(pivot_row.iter()) {
                    *x -= f * *pk;
                }
            }
        }
    }
    let mut out = Matrix6::<T>::zeros();
    for (j, col) in out.as_mut_slice().chunks_exact_mut(N).enumerate() {
        for (x, row) in col.iter_mut().zip(a.iter()) {
            *x = *row.get(N + j)?;
        }
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::lit;
    use crate::ptm::{Geometry, kinematics};
    use nalgebra::{Isometry3, Vector3};

    fn matches_lu<T: Real>(tol: f64) {
        let g = Geometry::<T>::posterior();
        for k in 0..50 {
            let x = f64::from(k);
            let pose = Isometry3::new(
                Vector3::new(
                    lit((0.3 * x).sin() * 8.0),
                    lit((0.7 * x).cos() * 8.0),
                    lit(0.2 * x - 5.0),
                ),
                Vector3::new(
                    lit((1.1 * x).sin() * 0.1),
                    lit((0.5 * x).cos() * 0.1),
                    lit(0.05),
                ),
            ) * g.nominal_pose();
            let (_, j) = kinematics::lengths_and_jacobian(&g, &pose);
            let ours = invert6(&j).unwrap();
            let lu = j.try_inverse().unwrap();
            let scale = f64::from(crate::num::to_f32(lu.amax()));
            let diff = f64::from(crate::num::to_f32((ours - lu).amax()));
            assert!(diff <= tol * scale, "pose {k}: {diff} vs {scale}");
            let id = f64::from(crate::num::to_f32((j * ours - Matrix6::identity()).amax()));
            assert!(id <= tol * 10.0, "pose {k}: {id}");
        }
    }

    #[test]
    fn matches_nalgebra_lu_f64() {
        matches_lu::<f64>(1e-12);
    }

    #[test]
    fn matches_nalgebra_lu_f32() {
        matches_lu::<f32>(2e-5);
    }

    #[test]
    fn needs_pivoting() {
        // A permutation with a zero diagonal: fails without row swaps.
        let mut m = Matrix6::<f64>::zeros();
        for i in 0..6 {
            m[(i, (i + 1) % 6)] = f64::from(i as u8 + 1);
        }
        let inv = invert6(&m).unwrap();
        assert!((m * inv - Matrix6::identity()).amax() < 1e-15);
    }

    #[test]
    fn singular_and_non_finite_refused() {
        let mut m = Matrix6::<f64>::identity();
        m[(3, 3)] = 0.0;
        assert!(invert6(&m).is_none());
        let mut m = Matrix6::<f64>::identity();
        m.set_row(4, &m.row(2).clone_owned());
        assert!(invert6(&m).is_none());
        let mut m = Matrix6::<f64>::identity();
        m[(1, 1)] = f64::NAN;
        assert!(invert6(&m).is_none());
        let mut m = Matrix6::<f64>::identity();
        m[(0, 5)] = f64::INFINITY;
        assert!(invert6(&m).is_none());
        assert!(invert6(&Matrix6::<f64>::zeros()).is_none());
    }
}
