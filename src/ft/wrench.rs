//! The wrench type and its change of frame (Eq. 3).

use nalgebra::{Isometry3, Vector3, Vector6};

use crate::num::Real;

/// A force and a torque acting at the origin of some frame, expressed in that frame.
///
/// Units: force in N, torque in N·mm (numerically equal to mN·m, the paper's torque unit), so that
/// `r × f` with `r` in mm is a torque in the same unit. Sign: endoctl's wrenches are the wrench the
/// environment applies *to the tool* (what a force/torque sensor reports after gravity and bias
/// compensation). Pushing the file into the canal along +z of {F} therefore reads f_z < 0.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Wrench<T: Real> {
    /// Force, N.
    pub force: Vector3<T>,
    /// Torque about the frame's origin, N·mm (= mN·m).
    pub torque: Vector3<T>,
}

impl<T: Real> Wrench<T> {
    /// A wrench from its force (N) and torque (N·mm).
    ///
    /// ```
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::Vector3;
    /// let w = Wrench::new(Vector3::new(0.1, 0.0, -0.4), Vector3::zeros());
    /// assert_eq!(w.force.z, -0.4);
    /// ```
    pub fn new(force: Vector3<T>, torque: Vector3<T>) -> Self {
        Self { force, torque }
    }

    /// The zero wrench.
    pub const fn zero() -> Self {
        Self {
            force: crate::num::zero3(),
            torque: crate::num::zero3(),
        }
    }

    /// The lateral force √(f_x² + f_y²), N: the force across the frame's z axis. In {F} this is
    /// the force across the file, the quantity S2 limits to 3.9 N (docs/faults.md F7).
    ///
    /// ```
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::Vector3;
    /// let w = Wrench::new(Vector3::new(3.0, -4.0, -0.4), Vector3::zeros());
    /// assert_eq!(w.lateral_force(), 5.0);
    /// ```
    pub fn lateral_force(&self) -> T {
        crate::fastmath::sqrt(self.force.x * self.force.x + self.force.y * self.force.y)
    }

    /// `(f_x, f_y, f_z, τ_x, τ_y, τ_z)` in N and N·mm.
    pub fn to_vector(&self) -> Vector6<T> {
        Vector6::new(
            self.force.x,
            self.force.y,
            self.force.z,
            self.torque.x,
            self.torque.y,
            self.torque.z,
        )
    }

    /// The inverse of [`Wrench::to_vector`].
    pub fn from_vector(v: &Vector6<T>) -> Self {
        Self {
            force: Vector3::new(v.x, v.y, v.z),
            torque: Vector3::new(v.w, v.a, v.b),
        }
    }

    /// Whether all six components are finite (F2).
    pub fn is_finite(&self) -> bool {
        crate::num::all_finite(self.force.as_slice())
            && crate::num::all_finite(self.torque.as_slice())
    }

    /// Eq. 3: the same physical wrench expressed in another frame {F}, given the pose of the
    /// current frame {S} in {F} (`f_from_s` = ᶠT_S, translation in mm):
    /// ᶠf = ᶠR_S ˢf and ᶠτ = ᶠR_S ˢτ + ᶠt_S × ᶠf.
    ///
    /// ```
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::{Isometry3, Vector3};
    /// // The sensor origin sits 30 mm above the file frame along −z of {F}.
    /// let f_from_s = Isometry3::translation(0.0, 0.0, -30.0);
    /// let w = Wrench::<f64>::new(Vector3::new(1.0, 0.0, 0.0), Vector3::zeros()).to_frame(&f_from_s);
    /// assert!((w.torque.y - -30.0).abs() < 1e-12); // (0, 0, −30) × (1, 0, 0)
    /// ```
    pub fn to_frame(&self, f_from_s: &Isometry3<T>) -> Self {
        let force = f_from_s.rotation * self.force;
        let torque = f_from_s.rotation * self.torque + f_from_s.translation.vector.cross(&force);
        Self { force, torque }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn check<T: Real>(tol: f64) {
        let l = crate::num::lit::<T>;
        let w = Wrench::new(
            Vector3::new(l(0.3), l(-0.2), l(1.0)),
            Vector3::new(l(2.0), l(0.5), l(-1.0)),
        );
        let pose = Isometry3::from_parts(
            Translation3::new(l(5.0), l(-3.0), l(40.0)),
            UnitQuaternion::from_euler_angles(l(0.3), l(-0.2), l(1.1)),
        );
        let there = w.to_frame(&pose);
        // Power is frame-independent: for any rigid motion the virtual work f·v + τ·ω is equal.
        // Equivalently, mapping back with the inverse pose recovers the wrench.
        let back = there.to_frame(&pose.inverse());
        assert!((back.to_vector() - w.to_vector()).norm() < l(tol));
        // Same point of application: the torque about the new origin of a pure force through the
        // old origin is t × f.
        let pure = Wrench::new(w.force, Vector3::zeros()).to_frame(&pose);
        let expected = pose.translation.vector.cross(&(pose.rotation * w.force));
        assert!((pure.torque - expected).norm() < l(tol));
        assert_eq!(Wrench::from_vector(&w.to_vector()), w);
    }

    #[test]
    fn change_of_frame_round_trips_f64() {
        check::<f64>(1e-12);
    }

    #[test]
    fn change_of_frame_round_trips_f32() {
        check::<f32>(1e-4);
    }

    #[test]
    fn finiteness() {
        let mut w = Wrench::<f64>::zero();
        assert!(w.is_finite());
        w.torque.y = f64::NAN;
        assert!(!w.is_finite());
    }
}
