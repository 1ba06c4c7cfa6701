//! Eq. 1 of the paper: a twist of the file frame {F} to Meca500 joint velocities.
//!
//! # The mapping, done exactly for a TCP offset
//! The command is a twist of {F}: (v_x, v_y, v_z) in mm/s, the velocity of the origin of {F}, and
//! (ω_x, ω_y, ω_z) in rad/s, both in {F} axes. With the flange pose (R_GR, p_R) from
//! [`flange_pose`](super::flange_pose) and the TCP calibration ᴿT_F = (R_RF, p_RF) (the file
//! frame in the flange frame), R_GF = R_GR · R_RF and d = R_GR · p_RF (flange origin → file
//! origin, base axes):
//!
//! ω_base = R_GF · ω_F,   v_flange = R_GF · v_F + ω_base × (p_R − p_F) = R_GF · v_F − ω_base × d.
//!
//! The paper's Eq. 1, q̇ = J⁻¹ · blockdiag(ᴿR_F, ᴿR_F) · ᶠṗ, writes only the rotation blocks:
//! that is exact only when the origin of {F} coincides with the flange origin (d = 0). With the
//! file tens of mm from the flange, dropping ω × d would make a pure rotation about the file
//! tip swing the tip by |ω| · |d| mm/s. endoctl keeps the term.
//!
//! # The solve
//! J q̇ = ξ is solved through the block-triangular structure of the spherical wrist (below): the
//! flange twist is moved to the wrist centre, then two 3 × 3 systems are solved with the
//! adjugates that the singularity measure computes anyway — never with an explicitly formed 6 × 6
//! inverse. This replaced a 6 × 6 LU with partial pivoting, which cost more than the Jacobian
//! (benches/meca500_kinematics.rs); the round-trip tests bound the residual ‖J q̇ − ξ‖.
//! L = [`TwistMapperConfig::length_scale_mm`] (100 mm by default, the size of the R3's links)
//! turns mm/s rows into rad/s-equivalents in the singularity measure so both halves weigh alike.
//!
//! # Singularity measure and guard (a documented decision)
//! The measure is s = 1 / ‖J_w,s⁻¹‖_F: the inverse Frobenius norm of the inverse of the scaled
//! Jacobian *of the wrist centre* (the point where the axes of J4, J5, J6 meet; same joint
//! columns, linear rows taken at that point and divided by L). Why this one:
//! - it is a **guaranteed lower bound** of that matrix's smallest singular value:
//!   σ_min / √6 ≤ s ≤ σ_min, so the guard can only err on the safe side (LU-based condition
//!   *estimates* can under-report), and it bounds the joint speed, ‖q̇‖₂ ≤ ‖ξ_w,s‖₂ / s;
//! - with the spherical wrist, J_w = [[A, 0], [B, C]] is block triangular (A: arm, 3 × 3; C: the
//!   three wrist axes), so J_w⁻¹ = [[A⁻¹, 0], [−C⁻¹BA⁻¹, C⁻¹]] and s has a closed form from the
//!   3 × 3 adjugates and determinants (about 150 flops, no iteration, no division by a possibly
//!   zero pivot): s = |det A · det C| / √(‖adj A‖² det C² + ‖adj C‖² det A² + ‖adj C · B · adj A‖²).
//!   An SVD of the 6 × 6 would iterate a data-dependent number of times, and the inverse from
//!   the LU factors costs more than the Jacobian and the solve together;
//! - it is zero exactly where J is singular (J = T · J_w with T unimodular, det J = det A · det C),
//!   and the factors name the cause: det C ∝ sin q5 (wrist: J4 and J6 aligned), det A = 0 at the
//!   elbow (arm stretched, the wrist centre on the line J2–J3) and at the shoulder (wrist centre
//!   on the J1 axis).
//!
//! s is dimensionless (rad/s of rotation, or mm/s / L of wrist-centre translation, per rad/s of
//! joint speed). [`singularity_measure`] computes it for a configuration.
//!
//! Guard: if s < [`TwistMapperConfig::min_singularity`] the mapper **refuses** with
//! [`KinematicsError::NearSingular`] and produces no velocity. Damped least squares was rejected
//! on purpose: near a singularity it changes the direction of the motion, and a file inside a
//! root canal must never move in a direction nobody commanded; the caller answers the error with
//! a Hold/Halt instead (docs/faults.md). The default threshold 0.02 is reached at q5 ≈ 2° (wrist) or
//! about 2.2° of J3 from the elbow singularity, at a typical working configuration (measured in
//! the tests).

//! # Joint-speed scaling
//! If any |q̇_i| exceeds `speed_fraction ×` [`JOINT_SPEED_LIMITS_RAD_S`](super::JOINT_SPEED_LIMITS_RAD_S)`[i]`, **all** joints are
//! multiplied by the same factor (the largest that brings every joint within its limit), so the
//! direction of the motion is preserved and only its speed drops (the one clamp,
//! [`JointSpeedLimits`]). The factor is reported as
//! [`JointVelocities::scale`] (1 when no scaling was needed).
//!
//! # Faults
//! Non-finite joints or twist components are refused ([`KinematicsError::NonFiniteInput`], F2);
//! a non-finite solve result ([`KinematicsError::NonFiniteOutput`]) is refused too, so a NaN never
//! leaves this module. Joint limits are checked separately by
//! [`check_joints`](super::check_joints) (F12).

use nalgebra::{Isometry3, Matrix3, Vector3, Vector6};

use super::joint_speed::{ClampedSpeeds, JointSpeedLimits};
use super::kinematics::{
    Chain, DOF, Frames, KinematicsError, LinkTable, check_finite_joints, frames, frames_into,
    frames_with,
};
use crate::num::Real;
use crate::num::{first_non_finite, lit, to_f32};

/// Configuration of a [`TwistMapper`]; build with [`TwistMapperConfig::new`], adjust the public
/// fields, then [`TwistMapper::new`] validates it.
///
/// ```
/// use endoctl::meca500::TwistMapperConfig;
/// use endoctl::nalgebra::Isometry3;
/// let mut c = TwistMapperConfig::new(Isometry3::<f64>::translation(0.0, 0.0, 60.0));
/// c.speed_fraction = 0.5;
/// assert!(c.validate().is_ok());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct TwistMapperConfig<T: Real> {
    /// ᴿT_F: the file frame {F} expressed in the flange frame {R} (TCP calibration); translation
    /// in mm, finite.
    pub flange_to_file: Isometry3<T>,
    /// L, mm (finite, > 0): the length that makes translation and rotation rows comparable in the
    /// singularity measure (module docs). Default 100 mm.
    pub length_scale_mm: T,
    /// Threshold on the singularity measure, dimensionless (finite, > 0). Below it the mapper
    /// refuses. Default 0.02.
    pub min_singularity: T,
    /// Fraction of the R3 joint speed limits the output may use (finite, in (0, 1]). Default 1.
    pub speed_fraction: T,
}

impl<T: Real> TwistMapperConfig<T> {
    /// The defaults (L = 100 mm, threshold 0.02, full joint speed) for a TCP calibration
    /// `flange_to_file` (ᴿT_F, mm).
    ///
    /// ```
    /// use endoctl::meca500::TwistMapperConfig;
    /// use endoctl::nalgebra::Isometry3;
    /// let c = TwistMapperConfig::new(Isometry3::<f32>::identity());
    /// assert_eq!(c.min_singularity, 0.02);
    /// ```
    pub fn new(flange_to_file: Isometry3<T>) -> Self {
        Self {
            flange_to_file,
            length_scale_mm: lit(100.0),
            min_singularity: lit(0.02),
            speed_fraction: T::one(),
        }
    }

    /// Checks every field (see the fields for the domains); [`KinematicsError::InvalidConfig`]
    /// names the first bad one (docs/faults.md F14).
    ///
    /// ```
    /// use endoctl::meca500::TwistMapperConfig;
    /// use endoctl::nalgebra::Isometry3;
    /// let mut c = TwistMapperConfig::new(Isometry3::<f64>::identity());
    /// c.speed_fraction = 1.5;
    /// assert!(c.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let bad = |field, value: T| KinematicsError::InvalidConfig {
            field,
            value: to_f32(value),
        };
        let t = &self.flange_to_file.translation.vector;
        if let Some(x) = t.iter().find(|x| !x.is_finite()) {
            return Err(bad("flange_to_file.translation", *x));
        }
        let q = self.flange_to_file.rotation.coords;
        if let Some(x) = q.iter().find(|x| !x.is_finite()) {
            return Err(bad("flange_to_file.rotation", *x));
        }
        let n = q.norm();
        if !((n - T::one()).abs() <= lit(1e-3)) {
            return Err(bad("flange_to_file.rotation", n));
        }
        let l = self.length_scale_mm;
        if !(l.is_finite() && l > T::zero()) {
            return Err(bad("length_scale_mm", l));
        }
        let s = self.min_singularity;
        if !(s.is_finite() && s > T::zero()) {
            return Err(bad("min_singularity", s));
        }
        let f = self.speed_fraction;
        if !(f.is_finite() && f > T::zero() && f <= T::one()) {
            return Err(bad("speed_fraction", f));
        }
        Ok(())
    }
}

/// The result of [`TwistMapper::joint_velocities`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointVelocities<T: Real> {
    /// Joint velocities J1..J6, rad/s, after scaling (within the configured limits).
    pub qd_rad_s: [T; DOF],
    /// The common factor applied to all joints, in (0, 1]; 1 when no joint exceeded its limit.
    pub scale: T,
    /// The singularity measure at this configuration (module docs), dimensionless, ≥ the
    /// configured threshold.
    pub singularity: T,
    /// The joint that set the scale (`Some` only when `scale < 1`), 0-based.
    pub limiting_joint: Option<u8>,
}

/// Maps a twist of the file frame {F} to joint velocities (Eq. 1; module docs). Immutable after
/// construction; [`TwistMapper::joint_velocities`] is the per-tick call.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TwistMapper<T: Real> {
    r_rf: Matrix3<T>,
    p_rf: Vector3<T>,
    inv_length: T,
    min_singularity: T,
    speed_limits: JointSpeedLimits<T>,
    table: LinkTable<T>,
}

impl<T: Real> TwistMapper<T> {
    /// Validates `config` and precomputes the coefficients.
    ///
    /// ```
    /// use endoctl::meca500::{TwistMapper, TwistMapperConfig};
    /// use endoctl::nalgebra::{Isometry3, Vector6};
    /// let m = TwistMapper::new(&TwistMapperConfig::new(Isometry3::translation(0.0, 0.0, 60.0)))?;
    /// let q = [0.0_f64, 0.3, -0.4, 0.2, 0.8, 0.1];
    /// let out = m.joint_velocities(&q, &Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0))?; // 1 mm/s along the file
    /// assert_eq!(out.scale, 1.0);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn new(config: &TwistMapperConfig<T>) -> Result<Self, KinematicsError> {
        config.validate()?;
        let speed_limits = JointSpeedLimits::r3(config.speed_fraction)?;
        Ok(Self {
            r_rf: *config.flange_to_file.rotation.to_rotation_matrix().matrix(),
            p_rf: config.flange_to_file.translation.vector,
            inv_length: T::one() / config.length_scale_mm,
            min_singularity: config.min_singularity,
            speed_limits,
            table: LinkTable::new(),
        })
    }

    /// The arm's chain at joints `q` (rad), with this mapper's converted constants: compute it
    /// once per tick and use it for the flange pose ([`Chain::flange_pose`]) and the solve
    /// ([`joint_velocities_on`](Self::joint_velocities_on)).
    pub fn chain(&self, q: &[T; DOF]) -> Chain<T> {
        Chain {
            frames: frames_with(&self.table, q),
            non_finite: first_non_finite(q),
        }
    }

    /// [`chain`](Self::chain) written into `chain` (the controller's own, kept between ticks:
    /// no 180-byte temporary to copy).
    pub(crate) fn chain_into(&self, q: &[T; DOF], chain: &mut Chain<T>) {
        frames_into(&self.table, q, &mut chain.frames);
        chain.non_finite = first_non_finite(q);
    }

    /// [`check_joints`](super::check_joints) with this mapper's converted limits (same result).
    pub fn check_joints(&self, q: &[T; DOF]) -> Result<(), KinematicsError> {
        check_finite_joints(q)?;
        for (i, (x, [lo, hi])) in q.iter().zip(&self.table.limits).enumerate() {
            if !(*x >= *lo && *x <= *hi) {
                // The error path builds the detailed error (degrees) from the f64 table.
                return Err(match super::check_joints(q) {
                    Err(e) => e,
                    Ok(()) => KinematicsError::JointLimit {
                        joint: i as u8,
                        value_deg: to_f32(*x).to_degrees(),
                        min_deg: to_f32(*lo).to_degrees(),
                        max_deg: to_f32(*hi).to_degrees(),
                    },
                });
            }
        }
        Ok(())
    }

    /// The joint speed limits in use (R3 limits × `speed_fraction`), rad/s.
    ///
    /// ```
    /// use endoctl::meca500::{TwistMapper, TwistMapperConfig};
    /// use endoctl::nalgebra::Isometry3;
    /// let m = TwistMapper::new(&TwistMapperConfig::<f64>::new(Isometry3::identity())).unwrap();
    /// assert!((m.speed_limits_rad_s()[0] - 150f64.to_radians()).abs() < 1e-12);
    /// ```
    pub fn speed_limits_rad_s(&self) -> [T; DOF] {
        self.speed_limits.max()
    }

    /// The flange twist ξ = (v_flange mm/s, ω rad/s), base axes, implied by the file twist
    /// `twist_f` ((v mm/s, ω rad/s) of the {F} origin, {F} axes) at joints `q` (rad).
    ///
    /// ```
    /// use endoctl::meca500::{TwistMapper, TwistMapperConfig};
    /// use endoctl::nalgebra::{Isometry3, Vector6};
    /// let m = TwistMapper::new(&TwistMapperConfig::new(Isometry3::translation(0.0, 0.0, 50.0)))?;
    /// // At zero joints the flange z (and the file axis) is the base x axis and the flange y is
    /// // the base y. Turning the file about its own y at 1 rad/s, about its origin 50 mm out
    /// // from the flange, swings the flange along base z at 50 mm/s.
    /// let xi = m.flange_twist(&[0.0_f64; 6], &Vector6::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0))?;
    /// assert!((xi[2].abs() - 50.0).abs() < 1e-9);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn flange_twist(
        &self,
        q: &[T; DOF],
        twist_f: &Vector6<T>,
    ) -> Result<Vector6<T>, KinematicsError> {
        check_inputs(q, twist_f)?;
        let f = frames(q);
        Ok(self.flange_twist_at(&f.r_flange, twist_f))
    }

    fn flange_twist_at(&self, r_gr: &Matrix3<T>, twist_f: &Vector6<T>) -> Vector6<T> {
        let r_gf = r_gr * self.r_rf;
        // By component, not `fixed_rows`: no run-time view check (F15).
        let v_f = r_gf * Vector3::new(twist_f.x, twist_f.y, twist_f.z);
        let w = r_gf * Vector3::new(twist_f.w, twist_f.a, twist_f.b);
        let d = r_gr * self.p_rf;
        let v = v_f - w.cross(&d);
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Joint velocities (rad/s) that give the {F} origin the twist `twist_f` at joints `q` (rad):
    /// Eq. 1 with the TCP offset term, the singularity guard and the joint-speed scaling (module
    /// docs). `twist_f` = (v_x, v_y, v_z) mm/s and (ω_x, ω_y, ω_z) rad/s, {F} axes.
    ///
    /// ```
    /// use endoctl::meca500::{jacobian, TwistMapper, TwistMapperConfig};
    /// use endoctl::nalgebra::{Isometry3, Vector6};
    /// let m = TwistMapper::new(&TwistMapperConfig::new(Isometry3::identity()))?;
    /// let q = [0.1_f64, 0.2, -0.3, 0.4, 0.9, 0.0];
    /// let xi = Vector6::new(2.0, 0.0, -1.0, 0.0, 0.05, 0.0);
    /// let out = m.joint_velocities(&q, &xi)?;
    /// // Zero offset and identity rotation: J(q) q̇ reproduces the twist in base axes.
    /// let back = jacobian(&q) * Vector6::from(out.qd_rad_s);
    /// assert!((back - m.flange_twist(&q, &xi)?).norm() < 1e-9);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn joint_velocities(
        &self,
        q: &[T; DOF],
        twist_f: &Vector6<T>,
    ) -> Result<JointVelocities<T>, KinematicsError> {
        check_inputs(q, twist_f)?;
        self.joint_velocities_on(&self.chain(q), twist_f)
    }

    /// [`joint_velocities`](Self::joint_velocities) on a chain computed earlier in the tick
    /// ([`chain`](Self::chain)); the same result, without running the chain twice.
    ///
    /// ```
    /// use endoctl::meca500::{TwistMapper, TwistMapperConfig};
    /// use endoctl::nalgebra::{Isometry3, Vector6};
    /// let m = TwistMapper::new(&TwistMapperConfig::new(Isometry3::translation(0.0, 0.0, 60.0)))?;
    /// let q = [0.0_f64, 0.3, -0.4, 0.2, 0.8, 0.1];
    /// let xi = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    /// assert_eq!(m.joint_velocities_on(&m.chain(&q), &xi)?, m.joint_velocities(&q, &xi)?);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn joint_velocities_on(
        &self,
        chain: &Chain<T>,
        twist_f: &Vector6<T>,
    ) -> Result<JointVelocities<T>, KinematicsError> {
        if let Some(index) = chain.non_finite {
            return Err(KinematicsError::NonFiniteInput { input: "q", index });
        }
        if let Some(index) = first_non_finite(twist_f.as_slice()) {
            return Err(KinematicsError::NonFiniteInput {
                input: "twist",
                index,
            });
        }
        let f = &chain.frames;
        let blocks = Blocks::new(f);
        let singularity = blocks.measure(self.inv_length);
        if !(singularity >= self.min_singularity) {
            return Err(KinematicsError::NearSingular {
                singularity: to_f32(singularity),
                threshold: to_f32(self.min_singularity),
            });
        }
        let xi = self.flange_twist_at(&f.r_flange, twist_f);
        let qd = blocks.solve(f, &xi);
        if let Some(joint) = first_non_finite(qd.as_slice()) {
            return Err(KinematicsError::NonFiniteOutput { joint });
        }
        let ClampedSpeeds {
            qd: qd_rad_s,
            scale,
            limiting_joint,
        } = self
            .speed_limits
            .clamp(&[qd.x, qd.y, qd.z, qd.w, qd.a, qd.b]);
        Ok(JointVelocities {
            qd_rad_s,
            scale,
            singularity,
            limiting_joint,
        })
    }
}

/// The singularity measure s (module docs; dimensionless, ≥ 0) at joint angles `q` (rad), with
/// the wrist-centre velocity rows divided by `length_scale_mm` (L, mm). 0 at a singularity;
/// non-finite `q` or L give 0.
///
/// ```
/// use endoctl::meca500::singularity_measure;
/// let s_wrist = singularity_measure(&[0.0_f64, 0.3, -0.4, 0.0, 0.0, 0.0], 100.0); // q5 = 0
/// let s_ok = singularity_measure(&[0.0_f64, 0.3, -0.4, 0.0, 0.8, 0.0], 100.0);
/// assert!(s_wrist < 1e-9 && s_ok > 0.1);
/// ```
pub fn singularity_measure<T: Real>(q: &[T; DOF], length_scale_mm: T) -> T {
    Blocks::new(&frames(q)).measure(T::one() / length_scale_mm)
}

/// Rows of the adjugate of the matrix with columns (m0, m1, m2), and its determinant.
#[inline]
fn adjugate<T: Real>(m0: &Vector3<T>, m1: &Vector3<T>, m2: &Vector3<T>) -> (Matrix3<T>, T) {
    let r0 = m1.cross(m2);
    let det = m0.dot(&r0);
    let adj = Matrix3::from_rows(&[
        r0.transpose(),
        m2.cross(m0).transpose(),
        m0.cross(m1).transpose(),
    ]);
    (adj, det)
}

/// The 3 × 3 blocks of the wrist-centre Jacobian J_w = [[A, 0], [B, C]] (module docs), with the
/// adjugates and determinants of A and C. Computed once per call and shared by the singularity
/// measure and the solve.
struct Blocks<T: Real> {
    /// Wrist-centre velocity per rad/s of J1..J3, mm/s (unscaled A).
    adj_a: Matrix3<T>,
    det_a: T,
    /// Axes of J1..J3 (B).
    b: Matrix3<T>,
    adj_c: Matrix3<T>,
    det_c: T,
}

impl<T: Real> Blocks<T> {
    #[inline]
    fn new(f: &Frames<T>) -> Self {
        let c = f.p_wrist();
        let [z1, z2, z3, z4, z5, z6] = &f.z;
        let [p1, p2, p3, ..] = &f.p;
        let a = |z: &Vector3<T>, p: &Vector3<T>| z.cross(&(c - p));
        let (adj_a, det_a) = adjugate(&a(z1, p1), &a(z2, p2), &a(z3, p3));
        let (adj_c, det_c) = adjugate(z4, z5, z6);
        Self {
            adj_a,
            det_a,
            b: Matrix3::from_columns(&[*z1, *z2, *z3]),
            adj_c,
            det_c,
        }
    }

    /// s = 1 / ‖J_w,s⁻¹‖_F in closed form (module docs). With A_s = A / L:
    /// adj A_s = adj A / L² and det A_s = det A / L³.
    #[inline]
    fn measure(&self, inv_length: T) -> T {
        let inv_l2 = inv_length * inv_length;
        let adj_a = self.adj_a * inv_l2;
        let det_a = self.det_a * inv_l2 * inv_length;
        let det_c = self.det_c;
        let coupling = self.adj_c * self.b * adj_a;
        let den = crate::fastmath::sqrt(
            adj_a.norm_squared() * det_c * det_c
                + self.adj_c.norm_squared() * det_a * det_a
                + coupling.norm_squared(),
        );
        let s = (det_a * det_c).abs() / den;
        // den = 0 only for a rank ≤ 1 matrix (0/0); NaN from non-finite input: both give 0.
        if s.is_finite() { s } else { T::zero() }
    }

    /// Solves J q̇ = ξ for a flange twist ξ by the block structure: the wrist joints do not move
    /// the wrist centre, so v_c = ξ_v + ω × (c − p_flange) = A q̇_arm and ω = B q̇_arm + C q̇_wrist.
    /// Two 3 × 3 solves by the adjugates (Cramer's rule), exact in real arithmetic; the caller has
    /// refused near-singular configurations (s ≥ the guard), so both determinants are bounded
    /// away from zero. Replaces a 6 × 6 LU (measured: about half the cost of the whole call).
    #[inline]
    fn solve(&self, f: &Frames<T>, xi: &Vector6<T>) -> Vector6<T> {
        // By component, not `fixed_rows`: no run-time view check (F15).
        let v = Vector3::new(xi.x, xi.y, xi.z);
        let w = Vector3::new(xi.w, xi.a, xi.b);
        let v_c = v + w.cross(&(f.p_wrist() - f.p_flange()));
        let q_arm = self.adj_a * v_c / self.det_a;
        let q_wrist = self.adj_c * (w - self.b * q_arm) / self.det_c;
        Vector6::new(q_arm.x, q_arm.y, q_arm.z, q_wrist.x, q_wrist.y, q_wrist.z)
    }
}

fn check_inputs<T: Real>(q: &[T; DOF], twist_f: &Vector6<T>) -> Result<(), KinematicsError> {
    check_finite_joints(q)?;
    match first_non_finite(twist_f.as_slice()) {
        Some(index) => Err(KinematicsError::NonFiniteInput {
            input: "twist",
            index,
        }),
        None => Ok(()),
    }
}

impl<T: Real> TwistMapperConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            flange_to_file: crate::num::identity_isometry(),
            length_scale_mm: T::ZERO,
            min_singularity: T::ZERO,
            speed_fraction: T::ZERO,
        }
    }
}

impl<T: Real> TwistMapper<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            r_rf: crate::num::identity3(),
            p_rf: crate::num::zero3(),
            inv_length: T::ZERO,
            min_singularity: T::ZERO,
            speed_limits: JointSpeedLimits::blank(),
            table: LinkTable::blank(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meca500::jacobian;
    use nalgebra::{Translation3, UnitQuaternion};

    fn tcp<T: Real>() -> Isometry3<T> {
        Isometry3::from_parts(
            Translation3::new(lit(5.0), lit(-12.0), lit(62.0)),
            UnitQuaternion::from_euler_angles(lit(0.3), lit(-0.2), lit(0.7)),
        )
    }

    fn q_ok<T: Real>() -> [T; 6] {
        [0.2, 0.3, -0.5, 0.4, 0.9, -0.3].map(lit)
    }

    fn mapper<T: Real>() -> TwistMapper<T> {
        TwistMapper::new(&TwistMapperConfig::new(tcp())).unwrap()
    }

    fn round_trip<T: Real>(tol: f64) {
        let m = mapper::<T>();
        let q = q_ok::<T>();
        let tw = Vector6::new(1.0, -2.0, 0.5, 0.01, 0.02, -0.03).map(lit::<T>);
        let out = m.joint_velocities(&q, &tw).unwrap();
        assert_eq!(out.scale, T::one());
        assert!(out.limiting_joint.is_none());
        let xi = m.flange_twist(&q, &tw).unwrap();
        let back = jacobian(&q) * Vector6::from(out.qd_rad_s);
        let err = f64::from(to_f32((back - xi).norm() / xi.norm()));
        assert!(err < tol, "relative error {err}");
    }

    #[test]
    fn round_trip_f64() {
        round_trip::<f64>(1e-12);
    }

    #[test]
    fn round_trip_f32() {
        round_trip::<f32>(1e-4);
    }

    fn offset_term<T: Real>(tol: f64) {
        // A pure rotation of {F} about its own origin: the file origin must stay put, so the
        // flange translates by −ω × d (the term the paper's Eq. 1 omits).
        let m = mapper::<T>();
        let q = q_ok::<T>();
        let tw = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.1, 0.0).map(lit::<T>);
        let xi = m.flange_twist(&q, &tw).unwrap();
        let pose = crate::meca500::flange_pose(&q);
        let d = pose.rotation * tcp::<T>().translation.vector;
        let w = Vector3::new(xi[3], xi[4], xi[5]);
        let v_file = Vector3::new(xi[0], xi[1], xi[2]) + w.cross(&d);
        assert!(f64::from(to_f32(v_file.norm())) < tol);
        assert!(f64::from(to_f32(Vector3::new(xi[0], xi[1], xi[2]).norm())) > 1.0);
    }

    #[test]
    fn offset_term_f64() {
        offset_term::<f64>(1e-12);
    }

    #[test]
    fn offset_term_f32() {
        offset_term::<f32>(1e-5);
    }

    fn speed_scaling<T: Real>(tol: f64) {
        let mut c = TwistMapperConfig::new(tcp::<T>());
        c.speed_fraction = lit(0.5);
        let m = TwistMapper::new(&c).unwrap();
        let q = q_ok::<T>();
        let small = Vector6::new(1.0, -2.0, 0.5, 0.01, 0.02, -0.03).map(lit::<T>);
        let base = m.joint_velocities(&q, &small).unwrap();
        let big = small * lit::<T>(1000.0);
        let out = m.joint_velocities(&q, &big).unwrap();
        assert!(out.scale < lit(0.1) && out.scale > T::zero());
        let lim = m.speed_limits_rad_s();
        let k = out.limiting_joint.unwrap() as usize;
        for (i, ((x, b), l)) in out
            .qd_rad_s
            .iter()
            .zip(&base.qd_rad_s)
            .zip(&lim)
            .enumerate()
        {
            assert!(x.abs() <= *l);
            // Same direction: out = base × 1000 × scale.
            let expect = *b * lit(1000.0) * out.scale;
            let e = f64::from(to_f32((*x - expect).abs() / *l));
            assert!(e < tol, "joint {i}: {e}");
        }
        let at_limit = f64::from(to_f32(out.qd_rad_s[k].abs() / lim[k]));
        assert!((at_limit - 1.0).abs() < tol);
        assert!((lim[0] - lit(75f64.to_radians())).abs() < lit(1e-6));
    }

    #[test]
    fn speed_scaling_f64() {
        speed_scaling::<f64>(1e-12);
    }

    #[test]
    fn speed_scaling_f32() {
        speed_scaling::<f32>(1e-5);
    }

    fn guard_sides<T: Real>() {
        let m = mapper::<T>();
        let tw = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0).map(lit::<T>);
        let mut q = q_ok::<T>();
        // Wrist singularity, q5 = 0: refused.
        q[4] = T::zero();
        assert!(matches!(
            m.joint_velocities(&q, &tw),
            Err(KinematicsError::NearSingular { threshold, .. }) if threshold == 0.02
        ));
        // 10° away: accepted, and the reported measure clears the threshold.
        q[4] = lit(10f64.to_radians());
        let out = m.joint_velocities(&q, &tw).unwrap();
        assert!(out.singularity >= lit(0.02));
    }

    #[test]
    fn guard_sides_f64() {
        guard_sides::<f64>();
    }

    #[test]
    fn guard_sides_f32() {
        guard_sides::<f32>();
    }

    fn non_finite_refused<T: Real>() {
        // F2
        let m = mapper::<T>();
        let inf = T::one() / T::zero();
        for bad in [lit::<T>(f64::NAN), inf, -inf] {
            for i in 0..6 {
                let mut q = q_ok::<T>();
                q[i] = bad;
                let tw = Vector6::repeat(T::one());
                assert_eq!(
                    m.joint_velocities(&q, &tw),
                    Err(KinematicsError::NonFiniteInput {
                        input: "q",
                        index: i as u8
                    })
                );
                let mut tw = Vector6::repeat(T::one());
                tw[i] = bad;
                assert_eq!(
                    m.joint_velocities(&q_ok(), &tw),
                    Err(KinematicsError::NonFiniteInput {
                        input: "twist",
                        index: i as u8
                    })
                );
                assert!(m.flange_twist(&q_ok(), &tw).is_err());
            }
        }
        // A finite but overflowing twist never yields a NaN/inf velocity.
        let huge = Vector6::repeat(T::max_value().unwrap());
        match m.joint_velocities(&q_ok(), &huge) {
            Ok(out) => assert!(out.qd_rad_s.iter().all(|x| x.is_finite())),
            Err(e) => assert!(matches!(e, KinematicsError::NonFiniteOutput { .. })),
        }
    }

    #[test]
    fn non_finite_refused_f64() {
        non_finite_refused::<f64>(); // F2
    }

    #[test]
    fn non_finite_refused_f32() {
        non_finite_refused::<f32>(); // F2
    }

    fn config_validation<T: Real>() {
        // F14
        let ok = TwistMapperConfig::new(tcp::<T>());
        assert!(ok.validate().is_ok());
        let nan = lit::<T>(f64::NAN);
        type Setter<T> = fn(&mut TwistMapperConfig<T>, T);
        let cases: [(&str, Setter<T>); 4] = [
            ("length_scale_mm", |c, v| c.length_scale_mm = v),
            ("min_singularity", |c, v| c.min_singularity = v),
            ("speed_fraction", |c, v| c.speed_fraction = v),
            ("flange_to_file.translation", |c, v| {
                c.flange_to_file.translation.vector.x = v
            }),
        ];
        for (name, set) in cases {
            for v in [nan, T::zero(), -T::one()] {
                let mut c = ok;
                set(&mut c, v);
                if name == "flange_to_file.translation" && v.is_finite() {
                    continue;
                }
                match TwistMapper::new(&c) {
                    Err(KinematicsError::InvalidConfig { field, .. }) => assert_eq!(field, name),
                    other => panic!("{name} = {v:?}: {other:?}"),
                }
            }
        }
        let mut c = ok;
        c.speed_fraction = lit(1.01);
        assert!(c.validate().is_err());
        c.speed_fraction = T::one();
        c.flange_to_file.rotation = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
            lit(2.0),
            T::zero(),
            T::zero(),
            T::zero(),
        ));
        assert!(matches!(
            c.validate(),
            Err(KinematicsError::InvalidConfig {
                field: "flange_to_file.rotation",
                ..
            })
        ));
    }

    #[test]
    fn config_validation_f64() {
        config_validation::<f64>();
    }

    #[test]
    fn config_validation_f32() {
        config_validation::<f32>();
    }

    /// The scaled wrist-centre Jacobian built column by column, for the checks below.
    fn wrist_jacobian(q: &[f64; 6], l: f64) -> nalgebra::Matrix6<f64> {
        let f = frames(q);
        let c = f.p_wrist();
        let mut j = nalgebra::Matrix6::zeros();
        for i in 0..6 {
            let v = f.z[i].cross(&(c - f.p[i])) / l;
            for r in 0..3 {
                j[(r, i)] = v[r];
                j[(r + 3, i)] = f.z[i][r];
            }
        }
        j
    }

    #[test]
    fn measure_is_the_inverse_frobenius_norm_and_bounds_sigma_min() {
        for k in 0..60 {
            let x = f64::from(k);
            let q = [
                (0.7 * x).sin() * 2.5,
                (1.1 * x).cos() * 1.2,
                (0.3 * x).sin() * 1.5 - 0.5,
                (1.7 * x).cos() * 2.5,
                (2.3 * x).sin() * 1.9,
                (0.9 * x).cos() * 6.0,
            ];
            let jw = wrist_jacobian(&q, 100.0);
            // The spherical wrist: J4..J6 do not move the wrist centre.
            assert!(jw.fixed_view::<3, 3>(0, 3).norm() < 1e-12);
            let s = singularity_measure(&q, 100.0);
            let smin = jw.singular_values().min();
            // (k = 0 has q5 = 0: both are ~0 there.)
            assert!(s <= smin * (1.0 + 1e-9) + 1e-12, "{k}: {s} vs {smin}");
            assert!(
                s >= smin / 6f64.sqrt() * (1.0 - 1e-9) - 1e-12,
                "{k}: {s} vs {smin}"
            );
            if let Some(inv) = jw.try_inverse() {
                let direct = 1.0 / inv.norm();
                assert!(
                    (s - direct).abs() <= 1e-9 * direct + 1e-14,
                    "{k}: {s} vs {direct}"
                );
            }
            // f32 agrees.
            let q32 = q.map(|x| x as f32);
            let s32 = singularity_measure(&q32, 100.0);
            assert!((f64::from(s32) - s).abs() < 1e-4, "{k}: {s32} vs {s}");
            // The factors: zero exactly where det J is zero.
            let det = jacobian(&q).determinant();
            assert!(s > 1e-6 || det.abs() < 1e-3, "{k}: s {s}, det {det}");
        }
        assert_eq!(singularity_measure(&[0.0_f64; 6], f64::NAN), 0.0);
        assert_eq!(singularity_measure(&[f64::NAN; 6], 100.0), 0.0);
    }
}
