//! The one direction-preserving joint-speed clamp: when any joint would exceed its limit, the
//! whole joint-velocity vector is scaled by one common factor, so the motion keeps its direction
//! (the flange follows the commanded path, only slower), as the Meca500 does in velocity mode.
//!
//! [`JointSpeedLimits`] is built once from the limits (validated, reciprocals computed once) and
//! [`JointSpeedLimits::clamp`] is O(1) and cannot fail. The same clamp serves the controller's
//! twist mapping ([`TwistMapper`](super::TwistMapper)), the Meca500 protocol simulator and the
//! closed-loop plant (host only). The limits and the velocities share one unit, whichever it is
//! (rad/s in the core, deg/s in the protocol simulator).

use super::kinematics::{DOF, JOINT_SPEED_LIMITS_RAD_S, KinematicsError};
use crate::num::Real;
use crate::num::{lit, to_f32};

/// Per-joint speed limits (> 0, finite; the unit of the velocities they clamp).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointSpeedLimits<T: Real> {
    max: [T; DOF],
    inv_max: [T; DOF],
}

/// The result of [`JointSpeedLimits::clamp`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClampedSpeeds<T: Real> {
    /// The joint velocities after scaling, within the limits (same unit as the limits).
    pub qd: [T; DOF],
    /// The common factor applied to all joints, in [0, 1]: 1 when no joint exceeded its limit,
    /// 0 when the input was not finite.
    pub scale: T,
    /// The joint that set the scale (`Some` only when `0 < scale < 1`), 0-based.
    pub limiting_joint: Option<u8>,
}

impl<T: Real> JointSpeedLimits<T> {
    /// Limits `max` per joint; each must be finite and > 0 (else
    /// [`KinematicsError::InvalidConfig`], F14).
    ///
    /// ```
    /// use endoctl::meca500::JointSpeedLimits;
    /// let limits = JointSpeedLimits::new([1.0_f64; 6])?;
    /// let out = limits.clamp(&[4.0, -2.0, 0.0, 0.5, 0.0, 0.0]);
    /// assert_eq!((out.qd[0], out.qd[1], out.scale, out.limiting_joint), (1.0, -0.5, 0.25, Some(0)));
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn new(max: [T; DOF]) -> Result<Self, KinematicsError> {
        if let Some(x) = max.iter().find(|x| !(x.is_finite() && **x > T::zero())) {
            return Err(KinematicsError::InvalidConfig {
                field: "joint speed limit",
                value: to_f32(*x),
            });
        }
        Ok(Self {
            max,
            inv_max: max.map(|x| T::one() / x),
        })
    }

    /// The Meca500 R3's joint speed limits × `fraction` (in (0, 1]), rad/s.
    ///
    /// ```
    /// use endoctl::meca500::JointSpeedLimits;
    /// let limits = JointSpeedLimits::<f64>::r3(0.5)?;
    /// assert!((limits.max()[0] - 75f64.to_radians()).abs() < 1e-12);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn r3(fraction: T) -> Result<Self, KinematicsError> {
        if !(fraction.is_finite() && fraction > T::zero() && fraction <= T::one()) {
            return Err(KinematicsError::InvalidConfig {
                field: "speed_fraction",
                value: to_f32(fraction),
            });
        }
        Self::new(JOINT_SPEED_LIMITS_RAD_S.map(|x| lit::<T>(x) * fraction))
    }

    /// The Meca500 R3's joint speed limits at full speed, rad/s (the table is valid, so this
    /// cannot fail; `r3(1)` gives the same limits).
    ///
    /// ```
    /// use endoctl::meca500::JointSpeedLimits;
    /// assert_eq!(Ok(JointSpeedLimits::<f64>::r3_full_speed()), JointSpeedLimits::r3(1.0));
    /// ```
    pub fn r3_full_speed() -> Self {
        let max = JOINT_SPEED_LIMITS_RAD_S.map(lit::<T>);
        Self {
            max,
            inv_max: max.map(|x| T::one() / x),
        }
    }

    /// The limits, per joint.
    pub fn max(&self) -> [T; DOF] {
        self.max
    }

    /// Scales `qd` by one common factor so that no joint exceeds its limit (the direction is
    /// kept); a velocity within the limits comes back unchanged, bit for bit. A non-finite
    /// component stops every joint (all zero, scale 0).
    ///
    /// ```
    /// use endoctl::meca500::JointSpeedLimits;
    /// let limits = JointSpeedLimits::new([2.0_f64; 6])?;
    /// assert_eq!(limits.clamp(&[1.0, -2.0, 0.0, 0.0, 0.0, 0.5]).qd, [1.0, -2.0, 0.0, 0.0, 0.0, 0.5]);
    /// assert_eq!(limits.clamp(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).qd, [0.0; 6]);
    /// # Ok::<(), endoctl::meca500::KinematicsError>(())
    /// ```
    pub fn clamp(&self, qd: &[T; DOF]) -> ClampedSpeeds<T> {
        if !crate::num::all_finite(qd) {
            return ClampedSpeeds {
                qd: [T::zero(); DOF],
                scale: T::zero(),
                limiting_joint: None,
            };
        }
        let mut ratio = T::one();
        let mut limiting_joint = None;
        for (i, (x, inv)) in qd.iter().zip(&self.inv_max).enumerate() {
            let r = x.abs() * *inv;
            if r > ratio {
                ratio = r;
                limiting_joint = Some(i as u8);
            }
        }
        let scale = if limiting_joint.is_some() {
            T::one() / ratio
        } else {
            T::one()
        };
        let mut out = [T::zero(); DOF];
        for ((o, x), lim) in out.iter_mut().zip(qd.iter()).zip(&self.max) {
            // The clamp only absorbs the last rounding of x · scale or of |x| / lim (|x · scale| ≤
            // lim exactly in real arithmetic); both operands are finite here.
            // Comparisons rather than `max`/`min` (libm calls on no_std), finite operands.
            let v = *x * scale;
            let v = if v > -*lim { v } else { -*lim };
            *o = if v < *lim { v } else { *lim };
        }
        ClampedSpeeds {
            qd: out,
            scale,
            limiting_joint,
        }
    }
}

impl<T: Real> JointSpeedLimits<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            max: [T::ZERO; DOF],
            inv_max: [T::ZERO; DOF],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keeps_direction<T: Real>(tol: f64) {
        let limits = JointSpeedLimits::<T>::r3(T::one()).unwrap();
        let qd = [10.0, 1.0, -0.5, 0.0, 2.0, -3.0].map(lit::<T>);
        let out = limits.clamp(&qd);
        assert_eq!(out.limiting_joint, Some(0));
        for ((o, x), l) in out.qd.iter().zip(&qd).zip(&limits.max()) {
            assert!(o.abs() <= *l);
            let e = f64::from(to_f32((*o - *x * out.scale).abs()));
            assert!(e < tol, "{e}");
        }
        let within = [0.1, -0.2, 0.3, 0.0, 0.0, 0.0].map(lit::<T>);
        assert_eq!(limits.clamp(&within).qd, within);
        assert_eq!(limits.clamp(&within).scale, T::one());
    }

    #[test]
    fn keeps_direction_f64() {
        keeps_direction::<f64>(1e-12);
    }

    #[test]
    fn keeps_direction_f32() {
        keeps_direction::<f32>(1e-5);
    }

    #[test]
    fn refuses_bad_limits() {
        assert!(JointSpeedLimits::new([1.0, 1.0, 0.0, 1.0, 1.0, 1.0]).is_err());
        assert!(JointSpeedLimits::new([f64::NAN; 6]).is_err());
        assert!(JointSpeedLimits::<f64>::r3(1.5).is_err());
    }
}
