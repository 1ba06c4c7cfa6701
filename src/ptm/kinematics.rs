//! PTM differential kinematics: the analytic Jacobian of the six string lengths and its
//! conditioning.
//!
//! For string i with string vector v_i = R a_i + t − b_i, length l_i = ‖v_i‖ and unit vector
//! u_i = v_i / l_i, a translation increment δt and a rotation increment ω applied on the left
//! (R ← exp(\[ω\]×) R, i.e. about the origin of {A}, axes of {B}) change the length by
//!
//! δl_i = u_iᵀ δt + ((R a_i) × u_i)ᵀ ω.
//!
//! The Jacobian's rows are strings; its columns are (δt_x, δt_y, δt_z) in mm/mm and
//! (ω_x, ω_y, ω_z) in mm/rad.
//!
//! # Conditioning and the mm/rad scaling
//! cond(J_l) mixes mm and rad columns, so its value depends on the unit of rotation. endoctl
//! expresses a rotation as the arc length it sweeps at the anchor's lever arm L
//! ([`Geometry::lever`], the RMS anchor radius, 19 mm for Table I): the rotation columns are divided
//! by L, which makes every column mm per mm. [`condition_number`] is the 2-norm condition of that
//! scaled matrix (by SVD, for analysis); the tracker uses the cheaper 1-norm condition
//! ‖J_s‖₁‖J_s⁻¹‖₁ of the same matrix ([`condition_number_1`]), which lies between 1/6 and 6 times the
//! 2-norm value for a 6 × 6 matrix.

use nalgebra::{ArrayStorage, Isometry3, Matrix6, Vector3};

use super::{Geometry, STRINGS};
use crate::linalg::one_norm;
use crate::num::Real;

/// The analytic Jacobian ∂l/∂(t, ω) at `pose` (see the module docs for the column convention).
///
/// ```
/// use endoctl::nalgebra::{Isometry3, Vector3};
/// use endoctl::ptm::{Geometry, kinematics};
/// let g = Geometry::<f64>::posterior();
/// let pose = Isometry3::translation(1.0, -2.0, 3.0);
/// let j = kinematics::jacobian(&g, &pose);
/// // Moving {A} by 1 µm along x changes each length by about J[(i, 0)] µm.
/// let l0 = g.string_lengths(&pose);
/// let l1 = g.string_lengths(&Isometry3::translation(1.001, -2.0, 3.0));
/// assert!((l1[0] - l0[0] - 0.001 * j[(0, 0)]).abs() < 1e-7);
/// ```
pub fn jacobian<T: Real>(geometry: &Geometry<T>, pose: &Isometry3<T>) -> Matrix6<T> {
    lengths_and_jacobian(geometry, pose).1
}

/// String lengths (mm) and the analytic Jacobian at `pose`, sharing the string vectors.
#[inline]
pub fn lengths_and_jacobian<T: Real>(
    geometry: &Geometry<T>,
    pose: &Isometry3<T>,
) -> ([T; STRINGS], Matrix6<T>) {
    let r = pose.rotation.to_rotation_matrix();
    let rotated = geometry.anchors().map(|a| r * a);
    let (points, lengths) =
        points_and_lengths(&rotated, &pose.translation.vector, geometry.bases());
    let rows = jacobian_rows(&rotated, &points, geometry.bases(), &lengths, T::one());
    // nalgebra stores by columns: the matrix whose columns are J's rows is Jᵀ.
    (lengths, Matrix6::from_data(ArrayStorage(rows)).transpose())
}

/// The anchor points in {B}, p_i = ᴮR_A a_i + t, and the string lengths l_i = ‖p_i − b_i‖ (mm),
/// from the rotated anchors ᴮR_A a_i: a caller evaluating many translations at one orientation
/// (the design tools) rotates the anchors once.
///
/// ```
/// use endoctl::nalgebra::{Isometry3, Vector3};
/// use endoctl::ptm::{Geometry, kinematics};
/// let g = Geometry::<f64>::posterior();
/// let t = Vector3::new(1.0, -2.0, 3.0);
/// let (points, lengths) = kinematics::points_and_lengths(g.anchors(), &t, g.bases());
/// assert_eq!(lengths, g.string_lengths(&Isometry3::from(t)));
/// assert_eq!(points[0], g.anchors()[0] + t);
/// ```
#[inline]
pub fn points_and_lengths<T: Real>(
    rotated_anchors: &[Vector3<T>; STRINGS],
    translation: &Vector3<T>,
    bases: &[Vector3<T>; STRINGS],
) -> ([Vector3<T>; STRINGS], [T; STRINGS]) {
    let mut points = [Vector3::zeros(); STRINGS];
    let mut lengths = [T::zero(); STRINGS];
    for (((p, l), a), b) in points
        .iter_mut()
        .zip(lengths.iter_mut())
        .zip(rotated_anchors)
        .zip(bases)
    {
        *p = a + translation;
        *l = (*p - b).norm();
    }
    (points, lengths)
}

/// The rows of the analytic Jacobian (row i: string i) from the rotated anchors ᴮR_A a_i, the
/// anchor points p_i and the lengths of [`points_and_lengths`], with the rotation columns
/// multiplied by `rotation_scale`: `T::one()` gives [`jacobian`] (mm/rad), 1/L the scaled J_s of
/// the module docs. By rows because that is how a caller factoring it with
/// [`Lu6::from_rows`](crate::linalg::Lu6::from_rows) needs it (the design tools).
///
/// Row i is (u_iᵀ, s · ((ᴮR_A a_i) × u_i)ᵀ) with u_i = (p_i − b_i) · (1/l_i). A zero-length
/// string (anchor on its exit point) has no direction: its row is left zero, so the matrix is
/// reported singular instead of dividing by zero.
///
/// ```
/// use endoctl::nalgebra::Isometry3;
/// use endoctl::ptm::{Geometry, kinematics};
/// let g = Geometry::<f64>::posterior();
/// let (p, l) = kinematics::points_and_lengths(g.anchors(), &Default::default(), g.bases());
/// let rows = kinematics::jacobian_rows(g.anchors(), &p, g.bases(), &l, 1.0);
/// let j = kinematics::jacobian(&g, &Isometry3::identity());
/// assert!((0..6).all(|i| (0..6).all(|k| rows[i][k] == j[(i, k)])));
/// ```
#[inline]
pub fn jacobian_rows<T: Real>(
    rotated_anchors: &[Vector3<T>; STRINGS],
    points: &[Vector3<T>; STRINGS],
    bases: &[Vector3<T>; STRINGS],
    lengths: &[T; STRINGS],
    rotation_scale: T,
) -> [[T; 6]; STRINGS] {
    let mut rows = [[T::zero(); 6]; STRINGS];
    for ((((row, a), p), b), l) in rows
        .iter_mut()
        .zip(rotated_anchors)
        .zip(points)
        .zip(bases)
        .zip(lengths)
    {
        if *l > T::zero() {
            let u = (p - b) * (T::one() / *l);
            let w = a.cross(&u) * rotation_scale;
            *row = [u.x, u.y, u.z, w.x, w.y, w.z];
        }
    }
    rows
}

/// The 2-norm condition number of the Jacobian with its rotation columns divided by the geometry's
/// lever (module docs), by singular value decomposition. Infinite when the matrix is singular.
///
/// ```
/// use endoctl::nalgebra::Isometry3;
/// use endoctl::ptm::{Geometry, kinematics};
/// let g = Geometry::<f64>::posterior();
/// let j = kinematics::jacobian(&g, &Isometry3::identity());
/// let c = kinematics::condition_number(&g, &j);
/// assert!(c >= 1.0 && c < 1000.0);
/// ```
pub fn condition_number<T: Real>(geometry: &Geometry<T>, jacobian: &Matrix6<T>) -> T {
    let s = scaled(geometry, jacobian).singular_values();
    let max = s.max();
    let min = s.min();
    if min > T::zero() && max.is_finite() {
        max / min
    } else {
        // The only path to a non-finite value: a singular or non-finite matrix.
        nalgebra::convert(f64::INFINITY)
    }
}

/// The 1-norm condition number ‖J_s‖₁‖J_s⁻¹‖₁ of the scaled Jacobian (module docs), given the
/// inverse of the *unscaled* Jacobian. Between 1/6 and 6 times [`condition_number`].
pub fn condition_number_1<T: Real>(
    geometry: &Geometry<T>,
    jacobian: &Matrix6<T>,
    inverse: &Matrix6<T>,
) -> T {
    let lever = geometry.lever();
    let j_s = scaled(geometry, jacobian);
    // J_s = J · diag(1, 1, 1, 1/L, 1/L, 1/L)  ⇒  J_s⁻¹ = diag(1, 1, 1, L, L, L) · J⁻¹.
    // Rows 3..6 of every column, on the column arrays with constant indices: no run-time view
    // check (F15; nalgebra stores by columns).
    let mut cols = inverse.data.0;
    for col in &mut cols {
        let [_, _, _, a, b, c] = col;
        *a *= lever;
        *b *= lever;
        *c *= lever;
    }
    one_norm(&j_s) * one_norm(&Matrix6::from_data(ArrayStorage(cols)))
}

fn scaled<T: Real>(geometry: &Geometry<T>, jacobian: &Matrix6<T>) -> Matrix6<T> {
    let inv_lever = T::one() / geometry.lever();
    // Columns 3..6, on the column arrays by destructuring: no run-time view check (F15).
    let mut cols = jacobian.data.0;
    let [_, _, _, a, b, c] = &mut cols;
    for col in [a, b, c] {
        for x in col {
            *x *= inv_lever;
        }
    }
    Matrix6::from_data(ArrayStorage(cols))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn check_against_finite_differences<T: Real>(h: f64, tol: f64) {
        let g = Geometry::<T>::posterior();
        let pose = Isometry3::from_parts(
            Translation3::new(
                crate::num::lit(1.5),
                crate::num::lit(-3.0),
                crate::num::lit(2.0),
            ),
            UnitQuaternion::from_euler_angles(
                crate::num::lit(0.1),
                crate::num::lit(-0.05),
                crate::num::lit(0.3),
            ),
        );
        let j = jacobian(&g, &pose);
        let h: T = crate::num::lit(h);
        for c in 0..6 {
            let mut d = Vector3::zeros();
            d[c % 3] = h;
            let step = |s: T| {
                if c < 3 {
                    Isometry3::from_parts(
                        Translation3::from(pose.translation.vector + d * s),
                        pose.rotation,
                    )
                } else {
                    Isometry3::from_parts(
                        pose.translation,
                        UnitQuaternion::from_scaled_axis(d * s) * pose.rotation,
                    )
                }
            };
            let lp = g.string_lengths(&step(T::one()));
            let lm = g.string_lengths(&step(-T::one()));
            for i in 0..6 {
                let fd = (lp[i] - lm[i]) / (h + h);
                let err = crate::num::to_f32(fd - j[(i, c)]).abs();
                assert!(
                    f64::from(err) < tol,
                    "row {i} col {c}: fd {fd:?} vs {:?}",
                    j[(i, c)]
                );
            }
        }
    }

    #[test]
    fn analytic_jacobian_matches_central_differences_f64() {
        check_against_finite_differences::<f64>(1e-4, 1e-7);
    }

    #[test]
    fn analytic_jacobian_matches_central_differences_f32() {
        check_against_finite_differences::<f32>(1e-2, 2e-2);
    }

    /// The solver's linearization inverts this Jacobian with `linalg::Lu6`: equal to nalgebra's
    /// LU inverse to rounding along a spread of poses (moved from the former Gauss–Jordan
    /// inverse's tests).
    fn lu_inverse_matches_nalgebra<T: Real>(tol: f64) {
        use crate::linalg::Lu6;
        use crate::num::{lit, to_f32};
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
            let (_, j) = lengths_and_jacobian(&g, &pose);
            let ours = Lu6::new(&j).unwrap().inverse().unwrap();
            let lu = j.try_inverse().unwrap();
            let scale = f64::from(to_f32(lu.amax()));
            let diff = f64::from(to_f32((ours - lu).amax()));
            assert!(diff <= tol * scale, "pose {k}: {diff} vs {scale}");
            let id = f64::from(to_f32((j * ours - Matrix6::identity()).amax()));
            assert!(id <= tol * 10.0, "pose {k}: {id}");
        }
    }

    #[test]
    fn lu_inverse_of_the_jacobian_matches_nalgebra_f64() {
        lu_inverse_matches_nalgebra::<f64>(1e-12);
    }

    #[test]
    fn lu_inverse_of_the_jacobian_matches_nalgebra_f32() {
        lu_inverse_matches_nalgebra::<f32>(2e-5);
    }

    #[test]
    fn one_norm_condition_brackets_two_norm() {
        let g = Geometry::<f64>::posterior();
        for k in 0..20 {
            let x = f64::from(k) - 10.0;
            let pose = Isometry3::from_parts(
                Translation3::new(x, 0.5 * x, -0.3 * x),
                UnitQuaternion::from_euler_angles(0.01 * x, -0.012 * x, 0.05 * x),
            );
            let j = jacobian(&g, &pose);
            let inv = j.try_inverse().unwrap();
            let c2 = condition_number(&g, &j);
            let c1 = condition_number_1(&g, &j, &inv);
            assert!(
                c1 >= c2 / 6.0 - 1e-9 && c1 <= 6.0 * c2 + 1e-9,
                "{c1} vs {c2}"
            );
        }
    }

    #[test]
    fn singular_jacobian_has_infinite_condition() {
        let g = Geometry::<f64>::posterior();
        let mut j = jacobian(&g, &Isometry3::identity());
        let row0 = j.row(0).into_owned();
        j.row_mut(1).copy_from(&row0);
        assert!(condition_number(&g, &j) > 1e12);
        assert_eq!(condition_number(&g, &Matrix6::zeros()), f64::INFINITY);
    }
}
