//! The anchor-frame gauge: the rigid transform that best maps the nominal anchors onto the
//! identified anchor points (Kabsch / orthogonal Procrustes).
//!
//! nalgebra's SVD is part of its `no_std` build (with `libm`) and is bounded through `try_svd`'s
//! iteration cap, so no hand-written alternative is needed.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::CalibrationError;
use crate::num::Real;
use crate::num::lit;
use crate::ptm::STRINGS;

/// Bound of the 3 × 3 SVD's iteration.
const SVD_ITERATIONS: usize = 200;

/// The proper rigid transform X minimizing Σ ‖X · from_i − to_i‖² (Kabsch, with the reflection
/// excluded by the sign of det).
pub(super) fn fit_rigid<T: Real>(
    from: &[Vector3<T>; STRINGS],
    to: &[Vector3<T>; STRINGS],
) -> Result<Isometry3<T>, CalibrationError> {
    let n: T = lit(STRINGS as f64);
    let cf = from.iter().fold(Vector3::zeros(), |s, v| s + v) / n;
    let ct = to.iter().fold(Vector3::zeros(), |s, v| s + v) / n;
    let mut h = Matrix3::zeros();
    for (f, t) in from.iter().zip(to) {
        h += (f - cf) * (t - ct).transpose();
    }
    let svd = h
        .try_svd(true, true, T::default_epsilon(), SVD_ITERATIONS)
        .ok_or(CalibrationError::Gauge)?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CalibrationError::Gauge);
    };
    let v = v_t.transpose();
    let sign = if (v * u.transpose()).determinant() < T::zero() {
        -T::one()
    } else {
        T::one()
    };
    let d = Matrix3::from_diagonal(&Vector3::new(T::one(), T::one(), sign));
    let r = v * d * u.transpose();
    if !crate::num::all_finite(r.iter()) {
        return Err(CalibrationError::Gauge);
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = ct - rotation * cf;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}
