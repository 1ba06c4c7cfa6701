//! Following-error monitor (docs/faults.md F11): does the robot go where the commands send it?
//!
//! The reference q_ref integrates the joint velocities actually commanded (after every clip and
//! zeroing, so a limit clip is never a following error) and is relaxed toward the measurement
//! with time constant τ, so that a constant benign offset (encoder quantization, the robot's
//! acceleration ramp) does not accumulate:
//!
//! q_ref ← q_ref + q̇_cmd · dt, e = q_meas − q_ref, q_ref ← q_ref + min(dt / τ, 1) · e.
//!
//! Joint i fails when |e_i| > tolerance + max(|q̇_cmd,i|, |q̇_prev,i|) · latency: the latency
//! allowance covers the delay between a command and the measurement that shows it, including the
//! tick after a change of command (q̇_prev is the command checked one tick earlier). A robot that stops dead while
//! commanded at v rad/s shows |e| → v τ, so it is caught when v τ > tolerance + v · latency
//! (with the defaults, v ≥ 4.4 mrad/s, after about tolerance / v); a bumped or slipping joint is
//! caught in the tick it shows.

use core::fmt;

use super::error::ConfigError;
use crate::meca500::DOF;
use crate::num::Real;
use crate::num::{lit, to_f32};
use crate::time::Duration;

/// Following-error limits.
///
/// ```
/// use endoctl::controller::FollowingConfig;
/// let c = FollowingConfig::<f64>::default();
/// assert!(c.validate().is_ok());
/// assert!((c.tolerance_rad - 0.5f64.to_radians()).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct FollowingConfig<T: Real> {
    /// Allowed |q_meas − q_ref| per joint at rest, rad (> 0). Default 0.5° (8.7 mrad).
    pub tolerance_rad: T,
    /// Command-to-measurement delay allowed, added as |q̇_cmd| × latency. Default 20 ms.
    pub latency: Duration,
    /// Relaxation time constant τ of the reference toward the measurement (> 0). Default 2 s.
    pub time_constant: Duration,
}

impl<T: Real> Default for FollowingConfig<T> {
    fn default() -> Self {
        Self {
            tolerance_rad: lit(0.5f64.to_radians()),
            latency: Duration::from_millis(20),
            time_constant: Duration::from_secs(2),
        }
    }
}

impl<T: Real> FollowingConfig<T> {
    /// Checks the limits (F14); names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.tolerance_rad.is_finite() && self.tolerance_rad > T::zero()) {
            return Err(ConfigError::Invalid {
                field: "following.tolerance_rad",
            });
        }
        if self.time_constant.as_micros() == 0 {
            return Err(ConfigError::Invalid {
                field: "following.time_constant",
            });
        }
        Ok(())
    }
}

/// A joint that did not follow its command.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FollowingError {
    /// The joint, 0-based.
    pub joint: u8,
    /// q_meas − q_ref, rad.
    pub error_rad: f32,
    /// The allowance it broke, rad.
    pub allowed_rad: f32,
}

impl fmt::Display for FollowingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "joint {} does not follow: error {} rad beyond {} rad",
            self.joint + 1,
            self.error_rad,
            self.allowed_rad
        )
    }
}

impl core::error::Error for FollowingError {}

/// The monitor's state (module docs).
///
/// ```
/// use endoctl::controller::{FollowingConfig, FollowingMonitor};
/// let mut m = FollowingMonitor::<f64>::new(FollowingConfig::default())?;
/// let q = [0.0; 6];
/// assert!(m.check(&q, &[0.0; 6], 0.002).is_ok()); // the first sample anchors the reference
/// // Commanded at 1 rad/s on joint 1 for 0.1 s but still at 0: not following.
/// let qd = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
/// assert!((0..50).any(|_| m.check(&q, &qd, 0.002).is_err()));
/// # Ok::<(), endoctl::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FollowingMonitor<T: Real> {
    tolerance: T,
    latency_s: T,
    tau_s: T,
    reference: Option<[T; DOF]>,
    previous: [T; DOF],
}

impl<T: Real> FollowingMonitor<T> {
    /// A monitor with no reference yet (the first measurement anchors it); refuses a
    /// configuration that [`FollowingConfig::validate`] refuses (F14).
    ///
    /// ```
    /// use endoctl::controller::{FollowingConfig, FollowingMonitor};
    /// assert!(FollowingMonitor::<f64>::new(FollowingConfig::default()).is_ok());
    /// let mut bad = FollowingConfig::<f64>::default();
    /// bad.tolerance_rad = f64::NAN;
    /// assert!(FollowingMonitor::new(bad).is_err());
    /// ```
    pub fn new(config: FollowingConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            tolerance: config.tolerance_rad,
            latency_s: config.latency.as_secs_real(),
            tau_s: config.time_constant.as_secs_real(),
            reference: None,
            previous: [T::zero(); DOF],
        })
    }

    /// Forgets the reference: the next measurement anchors it (no command to follow, e.g. while
    /// halted, or after a gap in the measurements of unknown length).
    pub fn reanchor(&mut self) {
        self.reference = None;
        self.previous = [T::zero(); DOF];
    }

    /// The current reference q_ref, rad.
    pub fn reference(&self) -> Option<&[T; DOF]> {
        self.reference.as_ref()
    }

    /// One tick: `q` measured now (rad), `qd` the command sent since the previous check (rad/s),
    /// `dt_s` the time since it (s, ≥ 0). A non-finite input re-anchors and is not an error here
    /// (the controller's F2 check owns it).
    pub fn check(&mut self, q: &[T; DOF], qd: &[T; DOF], dt_s: T) -> Result<(), FollowingError> {
        let finite = crate::num::all_finite(q)
            && crate::num::all_finite(qd)
            && dt_s.is_finite()
            && dt_s >= T::zero();
        let Some(mut r) = self.reference.filter(|_| finite) else {
            self.reference = finite.then_some(*q);
            self.previous = [T::zero(); DOF];
            return Ok(());
        };
        let leak = dt_s / self.tau_s;
        // A comparison rather than `min` (a libm call on no_std); NaN cannot reach here.
        let leak = if leak < T::one() { leak } else { T::one() };
        let mut worst: Option<FollowingError> = None;
        let mut worst_abs = T::zero();
        let joints = r
            .iter_mut()
            .zip(q.iter())
            .zip(qd.iter())
            .zip(self.previous.iter());
        for (i, (((ri, qi), vi), pi)) in joints.enumerate() {
            *ri += *vi * dt_s;
            let e = *qi - *ri;
            let (va, pa) = (vi.abs(), pi.abs());
            let allowed = self.tolerance + (if va > pa { va } else { pa }) * self.latency_s;
            if !(e.abs() <= allowed) && e.abs() > worst_abs {
                worst_abs = e.abs();
                worst = Some(FollowingError {
                    joint: i as u8,
                    error_rad: to_f32(e),
                    allowed_rad: to_f32(allowed),
                });
            }
            *ri += leak * e;
        }
        self.reference = Some(r);
        self.previous = *qd;
        match worst {
            Some(w) => Err(w),
            None => Ok(()),
        }
    }
}

impl<T: Real> FollowingConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            tolerance_rad: T::ZERO,
            latency: Duration::ZERO,
            time_constant: Duration::ZERO,
        }
    }
}

impl<T: Real> FollowingMonitor<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            tolerance: T::ZERO,
            latency_s: T::ZERO,
            tau_s: T::ZERO,
            reference: None,
            previous: [T::ZERO; DOF],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor<T: Real>() -> FollowingMonitor<T> {
        FollowingMonitor::new(FollowingConfig::default()).unwrap()
    }

    // F11: a robot that follows (with a 2-tick latency and quantization) never trips.
    fn follows<T: Real>() {
        let mut m = monitor::<T>();
        let dt = 0.002;
        let mut q = [0.0f64; DOF];
        let mut history = [[0.0f64; DOF]; 3];
        for k in 0..5_000 {
            let t = k as f64 * dt;
            let qd: [f64; DOF] = core::array::from_fn(|i| 0.5 * (t * (1.0 + i as f64)).sin());
            // The robot applies the command two ticks late.
            let applied = history[0];
            history.rotate_left(1);
            history[2] = qd;
            for (qi, vi) in q.iter_mut().zip(applied) {
                *qi += vi * dt;
            }
            let quantized = q.map(|x| lit::<T>((x / 1e-5).round() * 1e-5));
            let r = m.check(&quantized, &qd.map(lit::<T>), lit(dt));
            assert!(r.is_ok(), "tick {k}: {r:?}");
        }
    }

    #[test]
    fn follows_f64() {
        follows::<f64>();
    }

    #[test]
    fn follows_f32() {
        follows::<f32>();
    }

    // F11: a frozen robot commanded at 0.05 rad/s is caught, within the bound of the docs.
    #[test]
    fn frozen_robot_is_caught() {
        let mut m = monitor::<f64>();
        let q = [0.1; DOF];
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
        let mut qd = [0.0; DOF];
        qd[2] = 0.05;
        let tick = (1..1_000)
            .find(|_| m.check(&q, &qd, 0.002).is_err())
            .unwrap();
        // tolerance / v = 0.175 s = 87 ticks; the leak and the latency allowance add a little.
        assert!((87..=110).contains(&tick), "{tick}");
        let e = m.check(&q, &qd, 0.002).unwrap_err();
        assert_eq!(e.joint, 2);
        assert!(e.error_rad < 0.0);
    }

    // F11: a joint bumped by 1° is caught in that tick; the worst joint is reported.
    #[test]
    fn bump_is_caught_at_once() {
        let mut m = monitor::<f64>();
        let mut q = [0.0; DOF];
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
        q[4] = 1.0f64.to_radians();
        q[1] = 0.6f64.to_radians();
        let e = m.check(&q, &[0.0; DOF], 0.002).unwrap_err();
        assert_eq!(e.joint, 4);
        // Re-anchoring accepts the new position.
        m.reanchor();
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
    }

    // F2: non-finite inputs re-anchor instead of poisoning the reference.
    #[test]
    fn non_finite_inputs_reanchor() {
        let mut m = monitor::<f64>();
        assert!(m.check(&[0.0; DOF], &[0.0; DOF], 0.002).is_ok());
        let mut q = [0.0; DOF];
        q[0] = f64::NAN;
        assert!(m.check(&q, &[0.0; DOF], 0.002).is_ok());
        assert!(m.reference().is_none());
        assert!(m.check(&[0.2; DOF], &[0.0; DOF], 0.002).is_ok());
        assert_eq!(m.reference(), Some(&[0.2; DOF]));
    }

    // F14
    #[test]
    fn validation() {
        let c = FollowingConfig::<f64> {
            tolerance_rad: f64::NAN,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ConfigError::Invalid {
                field: "following.tolerance_rad"
            })
        );
        let c = FollowingConfig::<f64> {
            time_constant: Duration::ZERO,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ConfigError::Invalid {
                field: "following.time_constant"
            })
        );
    }
}
