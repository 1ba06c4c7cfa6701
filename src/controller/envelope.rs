//! The S1 Cartesian envelope (docs/system.md §2, docs/faults.md F12): where the file may be, relative to
//! the registered canal axis, during the automated procedure.

use core::fmt;

use nalgebra::UnitQuaternion;

use super::error::ConfigError;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// The S1 workspace around the canal, in the registered file frame: a cylinder about the
/// registered file axis and a cone of file tilt. The yaw about the file axis (the file's spin) is
/// free.
///
/// The quantities are those of the [module docs](super) (M = ᶠT_B · p_s · p_d⁻¹ · ᴮT_F, the
/// motion of the file that would restore the registered relative pose): depth −t_z (mm, + into
/// the canal), lateral offset √(t_x² + t_y²) (mm) and the tilt between the file axis now and at
/// registration, atan2(√(R₁₃² + R₂₃²), R₃₃) of M's rotation (rad). Limits are inclusive: a value
/// on the boundary is inside.
///
/// ```
/// use endoctl::controller::Envelope;
/// let s1 = Envelope::<f64>::s1();
/// assert!(s1.check(5.0, 1.0, 0.05).is_ok());
/// assert!(s1.check(29.0, 0.0, 0.0).is_err()); // deeper than the 28 mm cylinder
/// assert!(s1.validate().is_ok());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct Envelope<T: Real> {
    /// Cylinder radius about the registered file axis, mm (> 0). S1: 6.5 mm (13 mm diameter).
    pub radius_mm: T,
    /// Shallowest depth, mm (< 0: above the canal entrance). Default −3 mm: the 28 mm cylinder
    /// starts at the entrance, and this margin lets Disengage overshoot the entrance (it ends at
    /// depth ≤ 0) without a halt.
    pub depth_min_mm: T,
    /// Deepest depth, mm (> 0, ≥ the working length). S1: 28 mm (the cylinder's length).
    pub depth_max_mm: T,
    /// Largest tilt of the file axis from the registered axis, rad (in (0, π)). S1: 10°.
    pub tilt_max_rad: T,
}

impl<T: Real> Envelope<T> {
    /// The S1 envelope of docs/system.md §2: 13 mm diameter, depth −3 … 28 mm, tilt ≤ 10°.
    pub fn s1() -> Self {
        Self {
            radius_mm: lit(6.5),
            depth_min_mm: lit(-3.0),
            depth_max_mm: lit(28.0),
            tilt_max_rad: lit(10.0f64.to_radians()),
        }
    }

    /// Checks the limits (F14): finite, radius > 0, depth_min < 0 < depth_max, tilt in (0, π).
    /// Names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.radius_mm.is_finite() && self.radius_mm > T::zero()) {
            return Err(ConfigError::Invalid {
                field: "envelope.radius_mm",
            });
        }
        if !(self.depth_min_mm.is_finite() && self.depth_min_mm < T::zero()) {
            return Err(ConfigError::Invalid {
                field: "envelope.depth_min_mm",
            });
        }
        if !(self.depth_max_mm.is_finite() && self.depth_max_mm > T::zero()) {
            return Err(ConfigError::Invalid {
                field: "envelope.depth_max_mm",
            });
        }
        if !(self.tilt_max_rad > T::zero() && self.tilt_max_rad < T::pi()) {
            return Err(ConfigError::Invalid {
                field: "envelope.tilt_max_rad",
            });
        }
        Ok(())
    }

    /// The tilt of the file axis under the rotation `r` of M, rad in [0, π]: the angle between
    /// z and r·z, independent of the spin about z.
    pub fn tilt_rad(r: &UnitQuaternion<T>) -> T {
        let m = r.to_rotation_matrix();
        let m = m.matrix();
        let (r13, r23, r33) = (m.m13, m.m23, m.m33);
        crate::fastmath::sqrt(r13 * r13 + r23 * r23).atan2(r33)
    }

    /// Whether (depth mm, lateral offset mm, tilt rad) is inside; a non-finite value is outside.
    pub fn check(&self, depth_mm: T, lateral_mm: T, tilt_rad: T) -> Result<(), EnvelopeViolation> {
        let v = |axis, value: T, limit: T| EnvelopeViolation {
            axis,
            value: to_f32(value),
            limit: to_f32(limit),
        };
        if !(depth_mm >= self.depth_min_mm) {
            return Err(v(EnvelopeAxis::Shallow, depth_mm, self.depth_min_mm));
        }
        if !(depth_mm <= self.depth_max_mm) {
            return Err(v(EnvelopeAxis::Deep, depth_mm, self.depth_max_mm));
        }
        if !(lateral_mm <= self.radius_mm) {
            return Err(v(EnvelopeAxis::Lateral, lateral_mm, self.radius_mm));
        }
        if !(tilt_rad <= self.tilt_max_rad) {
            return Err(v(EnvelopeAxis::Tilt, tilt_rad, self.tilt_max_rad));
        }
        Ok(())
    }
}

/// Which S1 limit a pose broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EnvelopeAxis {
    /// Depth below [`Envelope::depth_min_mm`].
    Shallow,
    /// Depth beyond [`Envelope::depth_max_mm`].
    Deep,
    /// Lateral offset beyond [`Envelope::radius_mm`].
    Lateral,
    /// Tilt beyond [`Envelope::tilt_max_rad`].
    Tilt,
}

/// A pose outside the S1 envelope, with the numbers (mm or rad, as the axis).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EnvelopeViolation {
    /// The limit broken.
    pub axis: EnvelopeAxis,
    /// The value (mm, or rad for the tilt).
    pub value: f32,
    /// The limit (same unit).
    pub limit: f32,
}

impl fmt::Display for EnvelopeViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "outside the S1 envelope: {:?} {} beyond {}",
            self.axis, self.value, self.limit
        )
    }
}

impl core::error::Error for EnvelopeViolation {}

impl<T: Real> Envelope<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            radius_mm: T::ZERO,
            depth_min_mm: T::ZERO,
            depth_max_mm: T::ZERO,
            tilt_max_rad: T::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    // F12: each boundary just inside and just outside, for both scalars.
    fn boundaries<T: Real>() {
        let e = Envelope::<T>::s1();
        let x = |v: f64| lit::<T>(v);
        let tilt = 10.0f64.to_radians();
        assert!(e.check(x(28.0), x(6.5), x(tilt * 0.999)).is_ok());
        assert!(e.check(x(-3.0), x(0.0), x(0.0)).is_ok());
        for (d, l, t, axis) in [
            (28.01, 0.0, 0.0, EnvelopeAxis::Deep),
            (-3.01, 0.0, 0.0, EnvelopeAxis::Shallow),
            (1.0, 6.51, 0.0, EnvelopeAxis::Lateral),
            (1.0, 0.0, tilt * 1.01, EnvelopeAxis::Tilt),
        ] {
            let err = e.check(x(d), x(l), x(t)).unwrap_err();
            assert_eq!(err.axis, axis);
        }
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(e.check(x(bad), x(0.0), x(0.0)).is_err());
            assert!(e.check(x(0.0), x(bad), x(0.0)).is_err());
            assert!(e.check(x(0.0), x(0.0), x(bad)).is_err());
        }
    }

    #[test]
    fn boundaries_f64() {
        boundaries::<f64>();
    }

    #[test]
    fn boundaries_f32() {
        boundaries::<f32>();
    }

    #[test]
    fn tilt_ignores_the_spin_about_the_file_axis() {
        let spin = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.5);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
        assert!(Envelope::<f64>::tilt_rad(&spin).abs() < 1e-12);
        for r in [tilt, spin * tilt, tilt * spin] {
            assert!((Envelope::<f64>::tilt_rad(&r) - 0.1).abs() < 1e-12);
        }
        let flip = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 3.0);
        assert!((Envelope::<f64>::tilt_rad(&flip) - 3.0).abs() < 1e-12);
    }

    // F14
    #[test]
    fn validation() {
        assert!(Envelope::<f64>::s1().validate().is_ok());
        let mut e = Envelope::<f64>::s1();
        e.radius_mm = 0.0;
        assert_eq!(
            e.validate(),
            Err(ConfigError::Invalid {
                field: "envelope.radius_mm"
            })
        );
        let mut e = Envelope::<f64>::s1();
        e.depth_min_mm = 0.5;
        assert_eq!(
            e.validate(),
            Err(ConfigError::Invalid {
                field: "envelope.depth_min_mm"
            })
        );
        let mut e = Envelope::<f64>::s1();
        e.depth_max_mm = f64::NAN;
        assert_eq!(
            e.validate(),
            Err(ConfigError::Invalid {
                field: "envelope.depth_max_mm"
            })
        );
        let mut e = Envelope::<f64>::s1();
        e.tilt_max_rad = 4.0;
        assert_eq!(
            e.validate(),
            Err(ConfigError::Invalid {
                field: "envelope.tilt_max_rad"
            })
        );
    }
}
