//! Mecademic Euler angles: mobile XYZ, R = Rx(α) · Ry(β) · Rz(γ) (`docs/meca500.md`, "Kinematics").
//!
//! This is the convention of the robot's `GetPose`, `MovePose` and real-time pose data: a pose is
//! (x, y, z) in mm and (α, β, γ) in degrees. Each rotation is about an axis of the frame moved by
//! the previous ones (intrinsic x, then y′, then z″).
//!
//! # Extraction and gimbal lock
//! β = atan2(R₀₂, √(R₀₀² + R₀₁²)) ∈ [−90°, 90°] (the same as asin(R₀₂), better conditioned near
//! ±90°), α = atan2(−R₁₂, R₂₂), γ = atan2(−R₀₁, R₀₀), with α, γ ∈ (−180°, 180°].
//!
//! At β = ±90° only a combination of α and γ is defined: R = Ry(±90°) · Rz(γ ± α) for
//! β = ±90°. The extraction then reports **α = 0** and lets **γ carry γ + α (β = +90°) or
//! γ − α (β = −90°)**, read from γ = atan2(R₁₀, R₁₁) (Mecademic's own choice). It switches to
//! that branch when cos β = √(R₀₀² + R₀₁²) < [`gimbal_threshold`] = √ε of the scalar
//! (1.5 · 10⁻⁸ for f64, i.e. β within 8.5 · 10⁻⁷° of ±90°; 3.5 · 10⁻⁴ for f32, 0.02°). That
//! threshold balances the two errors: the general formulas lose accuracy as ε / cos β, the
//! degenerate one ignores a part of size cos β (the rebuilt rotation is off by at most
//! 2 cos β < 2√ε rad). The rotation rebuilt from the angles is therefore within about 2√ε rad of
//! the input everywhere (3 · 10⁻⁸ rad for f64, 7 · 10⁻⁴ rad = 0.04° for f32 in the worst case
//! next to the threshold, far better elsewhere; the tests check 0.05° for f32).
//!
//! Non-finite angles give a non-finite rotation (plain maths; check at the boundary).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::num::Real;
use crate::num::lit;

/// cos β below which the extraction reports α = 0 (module docs): √ε of `T`.
///
/// ```
/// let t: f64 = endoctl::meca500::gimbal_threshold();
/// assert!((t - f64::EPSILON.sqrt()).abs() < 1e-20);
/// ```
pub fn gimbal_threshold<T: Real>() -> T {
    T::default_epsilon().sqrt()
}

/// The rotation R = Rx(α) · Ry(β) · Rz(γ) for `[α, β, γ]` in rad.
///
/// ```
/// use endoctl::meca500::rotation_from_euler_xyz;
/// use endoctl::nalgebra::Vector3;
/// // β = 90°: the frame's z axis points along the base x axis (the zero pose of the flange).
/// let r = rotation_from_euler_xyz(&[0.0_f64, core::f64::consts::FRAC_PI_2, 0.0]);
/// assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
/// ```
pub fn rotation_from_euler_xyz<T: Real>(angles_rad: &[T; 3]) -> Rotation3<T> {
    let [a, b, g] = *angles_rad;
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    let (sg, cg) = g.sin_cos();
    #[rustfmt::skip]
    let m = Matrix3::new(
        cb * cg,                 -cb * sg,                 sb,
        sa * sb * cg + ca * sg,  -sa * sb * sg + ca * cg,  -sa * cb,
        -ca * sb * cg + sa * sg, ca * sb * sg + sa * cg,   ca * cb,
    );
    Rotation3::from_matrix_unchecked(m)
}

/// Mecademic Euler angles `[α, β, γ]` (rad) of a rotation; see the module docs for the ranges and
/// for β = ±90° (α = 0 reported, γ carries γ ± α).
///
/// ```
/// use endoctl::meca500::{euler_xyz_from_rotation, rotation_from_euler_xyz};
/// let e = euler_xyz_from_rotation(&rotation_from_euler_xyz(&[0.3_f64, -0.2, 1.1]));
/// assert!((e[0] - 0.3).abs() < 1e-12 && (e[1] + 0.2).abs() < 1e-12 && (e[2] - 1.1).abs() < 1e-12);
/// ```
pub fn euler_xyz_from_rotation<T: Real>(r: &Rotation3<T>) -> [T; 3] {
    let m = r.matrix();
    let cb = m.m11.hypot(m.m12);
    let beta = m.m13.atan2(cb);
    if cb < gimbal_threshold() {
        [T::zero(), beta, m.m21.atan2(m.m22)]
    } else {
        [(-m.m23).atan2(m.m33), beta, (-m.m12).atan2(m.m11)]
    }
}

/// [`rotation_from_euler_xyz`] with `[α, β, γ]` in degrees.
///
/// ```
/// use endoctl::meca500::rotation_from_euler_xyz_deg;
/// let r = rotation_from_euler_xyz_deg(&[90.0_f64, 0.0, 0.0]);
/// assert!((r.angle() - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn rotation_from_euler_xyz_deg<T: Real>(angles_deg: &[T; 3]) -> Rotation3<T> {
    let k = deg::<T>();
    rotation_from_euler_xyz(&angles_deg.map(|x| x * k))
}

/// [`euler_xyz_from_rotation`] in degrees: α, γ ∈ (−180°, 180°], β ∈ [−90°, 90°].
///
/// ```
/// use endoctl::meca500::{euler_xyz_deg_from_rotation, rotation_from_euler_xyz_deg};
/// // Gimbal lock: (10, 90, 20) and (0, 90, 30) are the same rotation; α = 0 is reported.
/// let e = euler_xyz_deg_from_rotation(&rotation_from_euler_xyz_deg(&[10.0_f64, 90.0, 20.0]));
/// assert!(e[0] == 0.0 && (e[1] - 90.0).abs() < 1e-6 && (e[2] - 30.0).abs() < 1e-9);
/// ```
pub fn euler_xyz_deg_from_rotation<T: Real>(r: &Rotation3<T>) -> [T; 3] {
    let k = T::one() / deg::<T>();
    euler_xyz_from_rotation(r).map(|x| x * k)
}

/// A pose from Mecademic's representation: position (x, y, z) in mm and Euler angles
/// (α, β, γ) in degrees.
///
/// ```
/// use endoctl::meca500::{flange_pose, pose_from_mecademic};
/// let p = pose_from_mecademic(&[190.0_f64, 0.0, 308.0], &[0.0, 90.0, 0.0]);
/// assert!((p.inverse() * flange_pose(&[0.0; 6])).rotation.angle() < 1e-12);
/// ```
pub fn pose_from_mecademic<T: Real>(xyz_mm: &[T; 3], euler_deg: &[T; 3]) -> Isometry3<T> {
    let [x, y, z] = *xyz_mm;
    Isometry3::from_parts(
        Translation3::from(Vector3::new(x, y, z)),
        UnitQuaternion::from_rotation_matrix(&rotation_from_euler_xyz_deg(euler_deg)),
    )
}

/// Mecademic's representation of a pose: ((x, y, z) mm, (α, β, γ) degrees).
///
/// ```
/// use endoctl::meca500::{flange_pose, mecademic_from_pose};
/// let (xyz, euler) = mecademic_from_pose(&flange_pose(&[0.0_f64; 6]));
/// assert!((xyz[0] - 190.0).abs() < 1e-9 && (xyz[2] - 308.0).abs() < 1e-9);
/// assert!((euler[1] - 90.0).abs() < 1e-6);
/// ```
pub fn mecademic_from_pose<T: Real>(pose: &Isometry3<T>) -> ([T; 3], [T; 3]) {
    let t = pose.translation.vector;
    (
        [t.x, t.y, t.z],
        euler_xyz_deg_from_rotation(&pose.rotation.to_rotation_matrix()),
    )
}

fn deg<T: Real>() -> T {
    lit(core::f64::consts::PI / 180.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::num::to_f32;

    fn wrap_deg(x: f64) -> f64 {
        let y = (x + 180.0).rem_euclid(360.0) - 180.0;
        if y == -180.0 { 180.0 } else { y }
    }

    /// Rotation angle between two rotations, degrees, from ‖Ra − Rb‖_F = 2√2 sin(θ/2) (exact
    /// for small angles, unlike acos of the trace).
    fn rot_err_deg<T: Real>(a: &Rotation3<T>, b: &Rotation3<T>) -> f64 {
        let d = f64::from(to_f32((a.matrix() - b.matrix()).norm()));
        (2.0 * (d / 8f64.sqrt()).min(1.0).asin()).to_degrees()
    }

    fn matches_nalgebra_composition<T: Real>(tol: f64) {
        let e = [0.4, -1.1, 2.5].map(lit::<T>);
        let r = rotation_from_euler_xyz(&e);
        let r2 = Rotation3::from_axis_angle(&Vector3::x_axis(), e[0])
            * Rotation3::from_axis_angle(&Vector3::y_axis(), e[1])
            * Rotation3::from_axis_angle(&Vector3::z_axis(), e[2]);
        assert!(rot_err_deg(&r, &r2) < tol);
    }

    #[test]
    fn matches_nalgebra_composition_f64() {
        matches_nalgebra_composition::<f64>(1e-12);
    }

    #[test]
    fn matches_nalgebra_composition_f32() {
        matches_nalgebra_composition::<f32>(1e-4);
    }

    fn gimbal_lock<T: Real>(tol_deg: f64) {
        for (a, b, g) in [
            (10.0, 90.0, 20.0),
            (-35.0, -90.0, 50.0),
            (170.0, 90.0, 60.0),
        ] {
            let e = [a, b, g].map(lit::<T>);
            let r = rotation_from_euler_xyz_deg(&e);
            let out = euler_xyz_deg_from_rotation(&r).map(|x| f64::from(to_f32(x)));
            assert_eq!(out[0], 0.0, "α reported as 0");
            assert!((out[1] - b).abs() < tol_deg, "{out:?}");
            let carried = if b > 0.0 { g + a } else { g - a };
            assert!((wrap_deg(out[2] - carried)).abs() < tol_deg, "{out:?}");
            let back = rotation_from_euler_xyz_deg(&[out[0], out[1], out[2]].map(lit::<T>));
            assert!(rot_err_deg(&r, &back) < tol_deg);
        }
    }

    #[test]
    fn gimbal_lock_f64() {
        gimbal_lock::<f64>(1e-6);
    }

    #[test]
    fn gimbal_lock_f32() {
        gimbal_lock::<f32>(0.05);
    }

    #[test]
    fn threshold_per_scalar() {
        assert!((f64::from(gimbal_threshold::<f32>()) - 3.4527e-4).abs() < 1e-7);
        assert!(gimbal_threshold::<f64>() < 1.5e-8);
    }
}
