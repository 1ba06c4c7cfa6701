//! Meca500 R3 forward kinematics, geometric Jacobian and joint limits (`docs/meca500.md`,
//! "Kinematics" and "Useful commands").
//!
//! # Model
//! Modified Denavit–Hartenberg parameters (Craig): the transform from frame i−1 to frame i is
//! T_i = RotX(α_{i−1}) · TransX(a_{i−1}) · RotZ(θ_i + offset_i) · TransZ(d_i), with the table in
//! [`MDH_R3`]. Frame 0 is the robot base frame (BRF: bottom of the base, on the J1 axis), frame 6
//! is the flange frame (FRF, z normal to the flange). With all joints at zero the flange sits at
//! (190, 0, 308) mm with Mecademic Euler angles (0, 90, 0)°.
//!
//! Because every α and every offset of the R3 is a multiple of 90°, their cosines and sines are
//! stored exactly (0, ±1) instead of being computed: the only trigonometry per call is one
//! `sin_cos` per joint.
//!
//! # Units and frames
//! Joint angles in rad (the `_DEG` constants exist for reading the specification), lengths in mm,
//! everything expressed in the base frame unless stated otherwise.
//!
//! # Jacobian
//! [`jacobian`] is the geometric Jacobian of the flange origin: with z_i the axis of joint i and
//! p_i the origin of MDH frame i (on that axis), both in the base frame, column i is
//! [z_i × (p_flange − p_i); z_i]. Rows 0..3 are the flange-origin velocity (mm/s per rad/s),
//! rows 3..6 the angular velocity of the flange (rad/s per rad/s), both in base axes.
//!
//! # Non-finite input
//! [`flange_pose`] and [`jacobian`] are plain maths: a NaN joint gives a NaN result. Callers at a
//! boundary check their input first ([`check_joints`], docs/faults.md F2) or use
//! [`TwistMapper`](super::TwistMapper), which refuses non-finite input with a typed error.

use core::f64::consts::PI;
use core::fmt;

use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, Vector3, Vector6};

use crate::num::Real;
use crate::num::{lit, to_f32};

/// Number of joints of the Meca500.
pub const DOF: usize = 6;

/// One row of the modified DH table (Craig convention), as printed in `docs/meca500.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MdhRow {
    /// α_{i−1}: rotation about x_{i−1}, degrees.
    pub alpha_prev_deg: f64,
    /// a_{i−1}: translation along x_{i−1}, mm.
    pub a_prev_mm: f64,
    /// d_i: translation along z_i, mm.
    pub d_mm: f64,
    /// Offset added to the joint angle θ_i, degrees.
    pub offset_deg: f64,
}

/// The modified DH table of the Meca500 R3 (rows i = 1..=6 at indices 0..=5).
pub const MDH_R3: [MdhRow; DOF] = [
    MdhRow {
        alpha_prev_deg: 0.0,
        a_prev_mm: 0.0,
        d_mm: 135.0,
        offset_deg: 0.0,
    },
    MdhRow {
        alpha_prev_deg: -90.0,
        a_prev_mm: 0.0,
        d_mm: 0.0,
        offset_deg: -90.0,
    },
    MdhRow {
        alpha_prev_deg: 0.0,
        a_prev_mm: 135.0,
        d_mm: 0.0,
        offset_deg: 0.0,
    },
    MdhRow {
        alpha_prev_deg: -90.0,
        a_prev_mm: 38.0,
        d_mm: 120.0,
        offset_deg: 0.0,
    },
    MdhRow {
        alpha_prev_deg: 90.0,
        a_prev_mm: 0.0,
        d_mm: 0.0,
        offset_deg: 0.0,
    },
    MdhRow {
        alpha_prev_deg: -90.0,
        a_prev_mm: 0.0,
        d_mm: 70.0,
        offset_deg: 180.0,
    },
];

/// Exact (cos, sin) of α_{i−1} and of offset_i for [`MDH_R3`] (all multiples of 90°), plus
/// a_{i−1} and d_i in mm. A unit test checks this table against [`MDH_R3`].
struct Link {
    cos_alpha: f64,
    sin_alpha: f64,
    a_mm: f64,
    d_mm: f64,
    cos_offset: f64,
    sin_offset: f64,
}

const LINKS: [Link; DOF] = [
    Link {
        cos_alpha: 1.0,
        sin_alpha: 0.0,
        a_mm: 0.0,
        d_mm: 135.0,
        cos_offset: 1.0,
        sin_offset: 0.0,
    },
    Link {
        cos_alpha: 0.0,
        sin_alpha: -1.0,
        a_mm: 0.0,
        d_mm: 0.0,
        cos_offset: 0.0,
        sin_offset: -1.0,
    },
    Link {
        cos_alpha: 1.0,
        sin_alpha: 0.0,
        a_mm: 135.0,
        d_mm: 0.0,
        cos_offset: 1.0,
        sin_offset: 0.0,
    },
    Link {
        cos_alpha: 0.0,
        sin_alpha: -1.0,
        a_mm: 38.0,
        d_mm: 120.0,
        cos_offset: 1.0,
        sin_offset: 0.0,
    },
    Link {
        cos_alpha: 0.0,
        sin_alpha: 1.0,
        a_mm: 0.0,
        d_mm: 0.0,
        cos_offset: 1.0,
        sin_offset: 0.0,
    },
    Link {
        cos_alpha: 0.0,
        sin_alpha: -1.0,
        a_mm: 0.0,
        d_mm: 70.0,
        cos_offset: -1.0,
        sin_offset: 0.0,
    },
];

const DEG: f64 = PI / 180.0;

/// Joint limits of the R3 (firmware 9), degrees: `[min, max]` per joint.
pub const JOINT_LIMITS_DEG: [[f64; 2]; DOF] = [
    [-175.0, 175.0],
    [-70.0, 90.0],
    [-135.0, 70.0],
    [-170.0, 170.0],
    [-115.0, 115.0],
    [-36000.0, 36000.0],
];

/// [`JOINT_LIMITS_DEG`] in rad.
pub const JOINT_LIMITS_RAD: [[f64; 2]; DOF] = [
    [-175.0 * DEG, 175.0 * DEG],
    [-70.0 * DEG, 90.0 * DEG],
    [-135.0 * DEG, 70.0 * DEG],
    [-170.0 * DEG, 170.0 * DEG],
    [-115.0 * DEG, 115.0 * DEG],
    [-36000.0 * DEG, 36000.0 * DEG],
];

/// Maximum joint speeds of the R3, °/s (`docs/meca500.md`, "Useful commands").
pub const JOINT_SPEED_LIMITS_DEG_S: [f64; DOF] = [150.0, 150.0, 180.0, 300.0, 300.0, 500.0];

/// [`JOINT_SPEED_LIMITS_DEG_S`] in rad/s.
pub const JOINT_SPEED_LIMITS_RAD_S: [f64; DOF] = [
    150.0 * DEG,
    150.0 * DEG,
    180.0 * DEG,
    300.0 * DEG,
    300.0 * DEG,
    500.0 * DEG,
];

/// Why a kinematics call or a [`TwistMapperConfig`](super::TwistMapperConfig) was refused.
///
/// Joint indices are 0-based (`joint: 0` is J1). Numbers are carried as `f32` whatever the scalar
/// of the computation: they are diagnostics, never control values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum KinematicsError {
    /// An input is NaN or infinite (docs/faults.md F2).
    NonFiniteInput {
        /// Which input (`"q"`, `"twist"`).
        input: &'static str,
        /// Component index within it.
        index: u8,
    },
    /// A joint lies outside its limit [`JOINT_LIMITS_DEG`] (docs/faults.md F12).
    JointLimit {
        /// Joint index (0..=5).
        joint: u8,
        /// The joint value, degrees.
        value_deg: f32,
        /// Lower limit, degrees.
        min_deg: f32,
        /// Upper limit, degrees.
        max_deg: f32,
    },
    /// The arm is too close to a singularity: the singularity measure (see
    /// [`singularity_measure`](super::singularity_measure)) is below the configured threshold.
    /// No joint velocity is produced.
    NearSingular {
        /// The measure at this configuration (dimensionless; 0 for an exactly singular J).
        singularity: f32,
        /// The configured threshold.
        threshold: f32,
    },
    /// The solve produced a non-finite joint velocity (an overflowing twist).
    NonFiniteOutput {
        /// Joint index (0..=5).
        joint: u8,
    },
    /// A configuration value is out of its domain (docs/faults.md F14).
    InvalidConfig {
        /// The field name.
        field: &'static str,
        /// The offending value (NaN if it was NaN; the first bad component for a vector).
        value: f32,
    },
}

impl fmt::Display for KinematicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteInput { input, index } => {
                write!(f, "non-finite input {input}[{index}]")
            }
            Self::JointLimit {
                joint,
                value_deg,
                min_deg,
                max_deg,
            } => write!(
                f,
                "joint J{} = {value_deg} deg outside [{min_deg}, {max_deg}] deg",
                u16::from(*joint) + 1
            ),
            Self::NearSingular {
                singularity,
                threshold,
            } => write!(
                f,
                "near a singularity: measure {singularity} below threshold {threshold}"
            ),
            Self::NonFiniteOutput { joint } => write!(
                f,
                "non-finite joint velocity for J{}",
                u16::from(*joint) + 1
            ),
            Self::InvalidConfig { field, value } => {
                write!(f, "invalid kinematics configuration {field} = {value}")
            }
        }
    }
}

impl core::error::Error for KinematicsError {}

/// Checks that every joint angle (rad) is finite.
pub(crate) fn check_finite_joints<T: Real>(q: &[T; DOF]) -> Result<(), KinematicsError> {
    match crate::num::first_non_finite(q) {
        Some(index) => Err(KinematicsError::NonFiniteInput { input: "q", index }),
        None => Ok(()),
    }
}

/// Checks joint angles `q` (rad): finite (F2) and within [`JOINT_LIMITS_RAD`] (F12, limits
/// inclusive). Returns the first offending joint.
///
/// ```
/// use endoctl::meca500::{check_joints, KinematicsError};
/// assert!(check_joints(&[0.0_f64; 6]).is_ok());
/// let q = [0.0, 1.7, 0.0, 0.0, 0.0, 0.0]; // J2 at 97.4°, limit 90°
/// assert!(matches!(check_joints(&q), Err(KinematicsError::JointLimit { joint: 1, .. })));
/// ```
pub fn check_joints<T: Real>(q: &[T; DOF]) -> Result<(), KinematicsError> {
    check_finite_joints(q)?;
    let limits = JOINT_LIMITS_RAD.iter().zip(&JOINT_LIMITS_DEG);
    for (i, (x, ([lo, hi], [lo_deg, hi_deg]))) in q.iter().zip(limits).enumerate() {
        if !(*x >= lit(*lo) && *x <= lit(*hi)) {
            return Err(KinematicsError::JointLimit {
                joint: i as u8,
                value_deg: to_f32(*x) * (180.0 / core::f32::consts::PI),
                min_deg: *lo_deg as f32,
                max_deg: *hi_deg as f32,
            });
        }
    }
    Ok(())
}

/// Joint axes z_i, frame origins p_i (i = 1..=6, both in the base frame, mm) and the flange
/// rotation R_06 (= frame 6), computed in one pass along the chain.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frames<T: Real> {
    pub(crate) z: [Vector3<T>; DOF],
    pub(crate) p: [Vector3<T>; DOF],
    pub(crate) r_flange: Matrix3<T>,
}

impl<T: Real> Frames<T> {
    /// The flange origin in the base frame, mm.
    #[inline]
    pub(crate) fn p_flange(&self) -> Vector3<T> {
        self.p.last().copied().unwrap_or_else(Vector3::zeros)
    }

    /// The wrist centre, mm: the common origin of MDH frames 4 and 5 (a₄ = d₅ = 0), where the
    /// axes of J4, J5 and J6 meet (J6's axis passes through it because frame 6 is 70 mm along
    /// z₆ from it).
    #[inline]
    pub(crate) fn p_wrist(&self) -> Vector3<T> {
        self.p.get(4).copied().unwrap_or_else(Vector3::zeros)
    }
}

/// [`LINKS`] converted to `T` once (a per-call conversion costs a soft-float call per constant on
/// an FPU without double precision).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct LinkTable<T: Real> {
    /// Per link: cos α, sin α, a, d, cos offset, sin offset.
    links: [[T; 6]; DOF],
    /// [`JOINT_LIMITS_RAD`] in `T`.
    pub(crate) limits: [[T; 2]; DOF],
}

impl<T: Real> LinkTable<T> {
    pub(crate) fn new() -> Self {
        Self {
            links: LINKS.map(|l| {
                [
                    l.cos_alpha,
                    l.sin_alpha,
                    l.a_mm,
                    l.d_mm,
                    l.cos_offset,
                    l.sin_offset,
                ]
                .map(lit)
            }),
            limits: JOINT_LIMITS_RAD.map(|[lo, hi]| [lit(lo), lit(hi)]),
        }
    }
}

/// The arm's chain at one joint configuration, computed once and shared by the flange pose and
/// the Jacobian solve of a tick ([`TwistMapper::chain`](super::TwistMapper::chain),
/// [`TwistMapper::joint_velocities_on`](super::TwistMapper::joint_velocities_on)).
///
/// ```
/// use endoctl::meca500::{flange_pose, TwistMapper, TwistMapperConfig};
/// use endoctl::nalgebra::Isometry3;
/// let m = TwistMapper::new(&TwistMapperConfig::<f64>::new(Isometry3::identity())).unwrap();
/// let q = [0.1, 0.2, -0.3, 0.4, 0.5, 0.6];
/// let chain = m.chain(&q);
/// assert!((chain.flange_pose().translation.vector - flange_pose(&q).translation.vector).norm() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Chain<T: Real> {
    pub(crate) frames: Frames<T>,
    /// The first non-finite joint, if any.
    pub(crate) non_finite: Option<u8>,
}

impl<T: Real> Chain<T> {
    /// All zeros (a placeholder until [`TwistMapper::chain_into`](super::TwistMapper::chain_into)
    /// writes a chain into it).
    pub(crate) const fn blank() -> Self {
        let zero = Vector3::new(T::ZERO, T::ZERO, T::ZERO);
        Self {
            frames: Frames {
                z: [zero; DOF],
                p: [zero; DOF],
                r_flange: Matrix3::new(
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                    T::ZERO,
                ),
            },
            non_finite: None,
        }
    }

    /// The flange pose in the base frame (translation mm), as [`flange_pose`].
    pub fn flange_pose(&self) -> Isometry3<T> {
        isometry(&self.frames.r_flange, &self.frames.p_flange())
    }

    /// The geometric Jacobian, as [`jacobian`].
    pub fn jacobian(&self) -> Matrix6<T> {
        jacobian_from_frames(&self.frames)
    }
}

/// Runs the MDH chain for joint angles `q` (rad).
///
/// The rotation is kept as its three columns (x, y, z axes of the current frame, base axes), and
/// each link is applied as column operations: TransX(a) moves the origin by a · x; RotX(α) mixes
/// y and z with the exact (cos α, sin α); RotZ(θ) mixes x and y; TransZ(d) moves by d · z.
#[inline]
pub(crate) fn frames<T: Real>(q: &[T; DOF]) -> Frames<T> {
    frames_with(&LinkTable::new(), q)
}

/// [`frames`] with a converted table.
#[inline]
pub(crate) fn frames_with<T: Real>(table: &LinkTable<T>, q: &[T; DOF]) -> Frames<T> {
    let mut f = Frames {
        z: [Vector3::<T>::zeros(); DOF],
        p: [Vector3::<T>::zeros(); DOF],
        r_flange: Matrix3::identity(),
    };
    frames_into(table, q, &mut f);
    f
}

/// [`frames_with`] written into `f`, every field overwritten: the controller keeps its chain in
/// place, and building a 180-byte `Frames` to copy it there cost a clear and two copies (about
/// 400 instructions a tick on the Cortex-M4F, `docs/firmware.md`).
///
/// The link constants are [`LINKS`], known at compile time and all multiples of 90°: each
/// link's rotations are specialised on them ([`rot_x`], [`offset`]) and a zero a or d is
/// skipped, so the loop, once unrolled, keeps only the products that are not by 0 or ±1
/// (about 200 of the chain's 600 instructions a tick on the Cortex-M4F). The result is that of
/// the general formulas to the bit, up to the sign of zero components (a unit test compares
/// them).
#[inline]
pub(crate) fn frames_into<T: Real>(table: &LinkTable<T>, q: &[T; DOF], f: &mut Frames<T>) {
    let mut s = Axes {
        x: Vector3::x(),
        y: Vector3::y(),
        z: Vector3::z(),
        p: Vector3::zeros(),
    };
    // Written out link by link (a loop is not unrolled, and its tests on the constants would
    // run every tick).
    let [k1, k2, k3, k4, k5, k6] = &LINKS;
    let [t1, t2, t3, t4, t5, t6] = &table.links;
    let [q1, q2, q3, q4, q5, q6] = q;
    let [z1, z2, z3, z4, z5, z6] = &mut f.z;
    let [p1, p2, p3, p4, p5, p6] = &mut f.p;
    link(k1, t1, *q1, &mut s, z1, p1);
    link(k2, t2, *q2, &mut s, z2, p2);
    link(k3, t3, *q3, &mut s, z3, p3);
    link(k4, t4, *q4, &mut s, z4, p4);
    link(k5, t5, *q5, &mut s, z5, p5);
    link(k6, t6, *q6, &mut s, z6, p6);
    f.r_flange = Matrix3::from_columns(&[s.x, s.y, s.z]);
}

/// The axes and origin of the frame reached so far along the chain.
struct Axes<T: Real> {
    x: Vector3<T>,
    y: Vector3<T>,
    z: Vector3<T>,
    p: Vector3<T>,
}

/// One link of [`frames_into`]: `k` its constants, `t` the same in `T`, `qi` its joint angle;
/// writes the joint's axis and origin.
#[inline(always)]
fn link<T: Real>(
    k: &Link,
    t: &[T; 6],
    qi: T,
    s: &mut Axes<T>,
    zi: &mut Vector3<T>,
    pi: &mut Vector3<T>,
) {
    let [_, _, a_mm, d_mm, _, _] = *t;
    let (st, ct) = crate::fastmath::sin_cos(qi);
    // θ + offset by the angle-sum identities.
    let (c, sn) = offset(k, ct, st);
    // TransX(a_{i−1}) along the previous x.
    if k.a_mm != 0.0 {
        s.p += s.x * a_mm;
    }
    // RotX(α_{i−1}): R · Rx(α) has columns (x, ca·y + sa·z, ca·z − sa·y).
    let (y1, z1) = rot_x(k, s.y, s.z);
    s.z = z1;
    // RotZ(θ): columns (c·x + s·y1, c·y1 − s·x, z).
    let x2 = s.x * c + y1 * sn;
    s.y = y1 * c - s.x * sn;
    s.x = x2;
    // TransZ(d_i) along the new z (the joint axis).
    if k.d_mm != 0.0 {
        s.p += s.z * d_mm;
    }
    *zi = s.z;
    *pi = s.p;
}

/// (ca·y + sa·z, ca·z − sa·y) for link `k`'s α, with the products by 0 and ±1 left out.
#[inline(always)]
fn rot_x<T: Real>(k: &Link, y: Vector3<T>, z: Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    match (k.cos_alpha, k.sin_alpha) {
        (1.0, 0.0) => (y, z),
        (0.0, 1.0) => (z, -y),
        (0.0, -1.0) => (-z, y),
        (ca, sa) => {
            let (ca, sa): (T, T) = (lit(ca), lit(sa));
            (y * ca + z * sa, z * ca - y * sa)
        }
    }
}

/// (cos, sin) of θ + offset from (cos θ, sin θ) for link `k`'s offset, with the products by 0
/// and ±1 left out.
#[inline(always)]
fn offset<T: Real>(k: &Link, ct: T, st: T) -> (T, T) {
    match (k.cos_offset, k.sin_offset) {
        (1.0, 0.0) => (ct, st),
        (0.0, -1.0) => (st, -ct),
        (0.0, 1.0) => (-st, ct),
        (-1.0, 0.0) => (-ct, -st),
        (co, so) => {
            let (co, so): (T, T) = (lit(co), lit(so));
            (ct * co - st * so, st * co + ct * so)
        }
    }
}

/// Fills the geometric Jacobian of the flange origin from the chain's axes and origins.
#[inline]
pub(crate) fn jacobian_from_frames<T: Real>(f: &Frames<T>) -> Matrix6<T> {
    let pe = f.p_flange();
    let mut j = Matrix6::<T>::zeros();
    // Whole columns, not `fixed_rows_mut` views: no run-time view check (F15).
    for ((mut col, z), p) in j.column_iter_mut().zip(&f.z).zip(&f.p) {
        let v = z.cross(&(pe - p));
        col.copy_from(&Vector6::new(v.x, v.y, v.z, z.x, z.y, z.z));
    }
    j
}

/// Pose of the flange frame (FRF) in the robot base frame (BRF) for joint angles `q` (rad):
/// translation in mm.
///
/// ```
/// use endoctl::meca500::flange_pose;
/// let pose = flange_pose(&[0.0_f64; 6]);
/// let t = pose.translation.vector;
/// assert!((t.x - 190.0).abs() < 1e-9 && t.y.abs() < 1e-9 && (t.z - 308.0).abs() < 1e-9);
/// ```
pub fn flange_pose<T: Real>(q: &[T; DOF]) -> Isometry3<T> {
    let f = frames(q);
    isometry(&f.r_flange, &f.p_flange())
}

/// Geometric Jacobian of the flange origin in the base frame at joint angles `q` (rad).
///
/// Rows: v_x, v_y, v_z of the flange origin (mm/s) and ω_x, ω_y, ω_z of the flange (rad/s), per
/// rad/s of each joint (columns J1..J6). See the module docs for the construction.
///
/// ```
/// use endoctl::meca500::jacobian;
/// let j = jacobian(&[0.0_f64; 6]);
/// // J1 spins about the base z axis; the flange origin, 190 mm out along x, moves along +y.
/// assert!((j[(1, 0)] - 190.0).abs() < 1e-9);
/// assert!((j[(5, 0)] - 1.0).abs() < 1e-12);
/// ```
pub fn jacobian<T: Real>(q: &[T; DOF]) -> Matrix6<T> {
    jacobian_from_frames(&frames(q))
}

/// [`flange_pose`] and [`jacobian`] from one pass along the chain (half the cost of two calls).
///
/// ```
/// use endoctl::meca500::{flange_pose, flange_pose_and_jacobian, jacobian};
/// let q = [0.1_f64, 0.2, -0.3, 0.4, 0.5, 0.6];
/// let (pose, j) = flange_pose_and_jacobian(&q);
/// assert_eq!(j, jacobian(&q));
/// assert!((pose.translation.vector - flange_pose(&q).translation.vector).norm() < 1e-12);
/// ```
pub fn flange_pose_and_jacobian<T: Real>(q: &[T; DOF]) -> (Isometry3<T>, Matrix6<T>) {
    let f = frames(q);
    (
        isometry(&f.r_flange, &f.p_flange()),
        jacobian_from_frames(&f),
    )
}

fn isometry<T: Real>(r: &Matrix3<T>, p: &Vector3<T>) -> Isometry3<T> {
    Isometry3::from_parts(
        Translation3::from(*p),
        crate::fastmath::quaternion_from_matrix(r),
    )
}

impl<T: Real> LinkTable<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            links: [[T::ZERO; 6]; DOF],
            limits: [[T::ZERO; 2]; DOF],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_link_table_matches_the_mdh_table() {
        for (row, link) in MDH_R3.iter().zip(&LINKS) {
            let a = row.alpha_prev_deg.to_radians();
            let o = row.offset_deg.to_radians();
            assert!((a.cos() - link.cos_alpha).abs() < 1e-15);
            assert!((a.sin() - link.sin_alpha).abs() < 1e-15);
            assert!((o.cos() - link.cos_offset).abs() < 1e-15);
            assert!((o.sin() - link.sin_offset).abs() < 1e-15);
            assert_eq!(row.a_prev_mm, link.a_mm);
            assert_eq!(row.d_mm, link.d_mm);
        }
        for i in 0..DOF {
            for k in 0..2 {
                assert!(
                    (JOINT_LIMITS_DEG[i][k].to_radians() - JOINT_LIMITS_RAD[i][k]).abs() < 1e-12
                );
            }
            assert!(
                (JOINT_SPEED_LIMITS_DEG_S[i].to_radians() - JOINT_SPEED_LIMITS_RAD_S[i]).abs()
                    < 1e-12
            );
        }
    }

    /// The chain written the slow, literal way: products of 4 × 4 homogeneous transforms with
    /// the angles from [`MDH_R3`] in degrees (an independent check of the exact-trig shortcut).
    fn literal_fk(q: &[f64; 6]) -> nalgebra::Matrix4<f64> {
        use nalgebra::Matrix4;
        let rx = |a: f64| {
            let (s, c) = a.sin_cos();
            Matrix4::new(
                1.0, 0.0, 0.0, 0.0, 0.0, c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0,
            )
        };
        let rz = |a: f64| {
            let (s, c) = a.sin_cos();
            Matrix4::new(
                c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            )
        };
        let tr = |x: f64, z: f64| Matrix4::new_translation(&Vector3::new(x, 0.0, z));
        let mut t = Matrix4::identity();
        for (row, qi) in MDH_R3.iter().zip(q) {
            t = t
                * rx(row.alpha_prev_deg.to_radians())
                * tr(row.a_prev_mm, 0.0)
                * rz(qi + row.offset_deg.to_radians())
                * tr(0.0, row.d_mm);
        }
        t
    }

    /// The chain with the general formulas (every product by cos α, sin α, the offset's cos and
    /// sin, a and d taken): what `frames_into` computed before it was specialised on [`LINKS`].
    fn general_frames<T: Real>(q: &[T; DOF]) -> Frames<T> {
        let table = LinkTable::<T>::new();
        let (mut x, mut y, mut z) = (Vector3::<T>::x(), Vector3::<T>::y(), Vector3::<T>::z());
        let mut p = Vector3::<T>::zeros();
        let mut f = Frames {
            z: [Vector3::zeros(); DOF],
            p: [Vector3::zeros(); DOF],
            r_flange: Matrix3::identity(),
        };
        for (i, qi) in q.iter().enumerate() {
            let [ca, sa, a_mm, d_mm, co, so] = table.links[i];
            let (st, ct) = crate::fastmath::sin_cos(*qi);
            let c = ct * co - st * so;
            let s = st * co + ct * so;
            p += x * a_mm;
            let y1 = y * ca + z * sa;
            z = z * ca - y * sa;
            let x2 = x * c + y1 * s;
            y = y1 * c - x * s;
            x = x2;
            p += z * d_mm;
            f.z[i] = z;
            f.p[i] = p;
        }
        f.r_flange = Matrix3::from_columns(&[x, y, z]);
        f
    }

    fn specialised_chain_is_the_general_one_to_the_bit<T: Real>() {
        let mut configurations = vec![[T::zero(); DOF]];
        for k in 0..200 {
            let x = f64::from(k);
            let q = [
                (0.7 * x).sin() * 2.9,
                (1.1 * x).cos() * 1.2,
                (0.3 * x).sin() * 1.5,
                (1.7 * x).cos() * 2.9,
                (2.3 * x).sin() * 1.9,
                (0.9 * x).cos() * 6.0,
            ];
            configurations.push(q.map(lit::<T>));
        }
        // Right angles, where components are exactly zero.
        configurations.push([0.0, 1.0, -1.0, 0.5, 0.0, 3.0].map(|c| lit::<T>(c * PI / 2.0)));
        for q in &configurations {
            let general = general_frames(q);
            let mut fast = Frames {
                z: [Vector3::repeat(T::one()); DOF],
                p: [Vector3::repeat(T::one()); DOF],
                r_flange: Matrix3::zeros(),
            };
            frames_into(&LinkTable::new(), q, &mut fast);
            // `==` on floats: equal values, +0 and −0 alike.
            assert!(fast.z == general.z, "axes at {q:?}");
            assert!(fast.p == general.p, "origins at {q:?}");
            assert!(fast.r_flange == general.r_flange, "flange at {q:?}");
        }
    }

    #[test]
    fn specialised_chain_is_the_general_one_to_the_bit_f64() {
        specialised_chain_is_the_general_one_to_the_bit::<f64>();
    }

    #[test]
    fn specialised_chain_is_the_general_one_to_the_bit_f32() {
        specialised_chain_is_the_general_one_to_the_bit::<f32>();
    }

    fn fk_matches_literal_chain<T: Real>(tol_mm: f64, tol_rot: f64) {
        for k in 0..50 {
            let x = f64::from(k);
            let q64 = [
                (0.7 * x).sin() * 2.5,
                (1.1 * x).cos() * 1.2,
                (0.3 * x).sin() * 1.5,
                (1.7 * x).cos() * 2.5,
                (2.3 * x).sin() * 1.9,
                (0.9 * x).cos() * 6.0,
            ];
            let t = literal_fk(&q64);
            let pose = flange_pose(&q64.map(lit::<T>));
            let m = pose.to_homogeneous();
            for i in 0..3 {
                let dp = f64::from(to_f32(m[(i, 3)])) - t[(i, 3)];
                assert!(dp.abs() < tol_mm, "k {k} p[{i}] off by {dp}");
                for c in 0..3 {
                    let dr = f64::from(to_f32(m[(i, c)])) - t[(i, c)];
                    assert!(dr.abs() < tol_rot, "k {k} R[{i}{c}] off by {dr}");
                }
            }
        }
    }

    #[test]
    fn fk_matches_literal_chain_f64() {
        // The comparison goes through f32 diagnostics: 308 mm has an f32 ulp of 3e-5 mm.
        fk_matches_literal_chain::<f64>(1e-4, 1e-6);
    }

    #[test]
    fn fk_matches_literal_chain_f32() {
        fk_matches_literal_chain::<f32>(2e-3, 2e-5);
    }

    fn zero_pose<T: Real>(tol: f64) {
        let pose = flange_pose(&[T::zero(); 6]);
        let t = pose.translation.vector;
        let expect = [190.0, 0.0, 308.0];
        for (x, e) in t.iter().zip(expect) {
            assert!((f64::from(to_f32(*x)) - e).abs() < tol);
        }
        // Euler (0, 90, 0): R = Ry(90°), flange z along base +x.
        let z = pose.rotation * Vector3::z();
        assert!((f64::from(to_f32(z.x)) - 1.0).abs() < tol);
    }

    #[test]
    fn zero_pose_f64() {
        zero_pose::<f64>(1e-9);
    }

    #[test]
    fn zero_pose_f32() {
        zero_pose::<f32>(1e-4);
    }

    fn jacobian_zero_config<T: Real>(tol: f64) {
        let j = jacobian(&[T::zero(); 6]);
        let g = |r: usize, c: usize| f64::from(to_f32(j[(r, c)]));
        // Wrist centre at (120 + 70 → flange) : J6 axis along base x through the flange.
        assert!(g(0, 5).abs() < tol && g(1, 5).abs() < tol && g(2, 5).abs() < tol);
        assert!((g(3, 5) - 1.0).abs() < tol);
        // J1 about base z, flange at x = 190 mm: v = z × (190, 0, 308 − 0) = (0, 190, 0).
        assert!((g(1, 0) - 190.0).abs() < tol * 190.0);
        assert!((g(5, 0) - 1.0).abs() < tol);
    }

    #[test]
    fn jacobian_zero_config_f64() {
        jacobian_zero_config::<f64>(1e-12);
    }

    #[test]
    fn jacobian_zero_config_f32() {
        jacobian_zero_config::<f32>(1e-6);
    }

    fn joint_limits<T: Real>() {
        assert!(check_joints(&[T::zero(); 6]).is_ok());
        // F12: each joint just beyond either limit is refused with its index.
        for i in 0..DOF {
            for (k, sign) in [(0, -1.0), (1, 1.0)] {
                let mut q = [T::zero(); 6];
                q[i] = lit(JOINT_LIMITS_RAD[i][k] + sign * 1e-3);
                match check_joints(&q) {
                    Err(KinematicsError::JointLimit {
                        joint,
                        min_deg,
                        max_deg,
                        ..
                    }) => {
                        assert_eq!(usize::from(joint), i);
                        assert_eq!(f64::from(min_deg), JOINT_LIMITS_DEG[i][0]);
                        assert_eq!(f64::from(max_deg), JOINT_LIMITS_DEG[i][1]);
                    }
                    other => panic!("joint {i}: {other:?}"),
                }
                q[i] = lit(JOINT_LIMITS_RAD[i][k] - sign * 1e-3);
                assert!(check_joints(&q).is_ok());
            }
        }
        // F2: NaN and infinities are refused (never treated as in range).
        for bad in [
            lit::<T>(f64::NAN),
            T::one() / T::zero(),
            -T::one() / T::zero(),
        ] {
            let mut q = [T::zero(); 6];
            q[3] = bad;
            assert_eq!(
                check_joints(&q),
                Err(KinematicsError::NonFiniteInput {
                    input: "q",
                    index: 3
                })
            );
        }
    }

    #[test]
    fn joint_limits_f64() {
        joint_limits::<f64>(); // F12, F2
    }

    #[test]
    fn joint_limits_f32() {
        joint_limits::<f32>(); // F12, F2
    }

    #[test]
    fn error_display() {
        let e = KinematicsError::JointLimit {
            joint: 1,
            value_deg: 95.0,
            min_deg: -70.0,
            max_deg: 90.0,
        };
        assert_eq!(format!("{e}"), "joint J2 = 95 deg outside [-70, 90] deg");
    }
}
