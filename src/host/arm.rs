//! The one simulated Meca500 R3 arm (host only): joint positions and velocities integrated over
//! a time step, the R3 joint speed limits through the core's direction-preserving clamp
//! ([`JointSpeedLimits`]), the joint limits with one stop margin ([`LIMIT_MARGIN_DEG`]), an
//! optional acceleration limit, and a joint that can seize. Both the Meca500 protocol simulator
//! ([`crate::host::meca500_sim::RobotModel`]) and the closed-loop plant
//! ([`crate::host::sim::arm::Arm`]) move this model; they add only what is theirs (the motion
//! queue and protocol states; the command latency, velocity watchdog and encoder noise). It uses
//! the core's `meca500` constants and clamp, and std through its callers only.
//!
//! Units: rad and rad/s, like the core's kinematics.
//!
//! # The stop margin
//! Like the robot in velocity mode, a joint that would pass its limit halts
//! [`LIMIT_MARGIN_DEG`] inside it (the position is clamped to that stop, its velocity set to
//! zero) instead of raising an error. One margin serves both simulators: 0.1°, the margin the
//! protocol simulator (the one clients compare with the robot) already used. The plant's former
//! 0.5° only guarded its old rule of stopping a joint one step *before* it would cross (up to
//! 0.3° short at 150°/s and 2 ms); with the position clamped to the stop, the margin no longer has
//! to cover a step's travel, only keep a stopped joint strictly inside the range the controller
//! checks (F12), which 0.1° does with a wide margin over rounding.

use core::f64::consts::PI;

use crate::meca500::{DOF, JOINT_LIMITS_RAD, JointSpeedLimits};

/// A joint in velocity mode halts this far (degrees) inside its limit (module docs).
pub const LIMIT_MARGIN_DEG: f64 = 0.1;
/// [`LIMIT_MARGIN_DEG`] in radians.
pub const LIMIT_MARGIN_RAD: f64 = LIMIT_MARGIN_DEG * PI / 180.0;

/// How fast a joint's velocity may change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Acceleration {
    /// The velocity jumps to the command at the start of the step (the plant's velocity mode at
    /// the controller rate): the joint moves `v · h`.
    Unlimited,
    /// At most this multiple of the joint's speed limit per second (e.g. 20: full speed in
    /// 1/20 s); the velocity ramps over the step and the joint moves `(v₀ + v₁) / 2 · h`.
    PerSpeedLimit(f64),
}

/// The simulated arm's joints.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmModel {
    q: [f64; DOF],
    qd: [f64; DOF],
    acceleration: Acceleration,
    speed_limits: JointSpeedLimits<f64>,
    seized: Option<usize>,
}

/// Joint `i`'s position `q` (rad) clamped to its stops (the limits less the margin), and whether
/// it was clamped.
pub fn clamp_to_stops(i: usize, q: f64) -> (f64, bool) {
    let [lo, hi] = JOINT_LIMITS_RAD.get(i).copied().unwrap_or([0.0, 0.0]);
    let (lo, hi) = (lo + LIMIT_MARGIN_RAD, hi - LIMIT_MARGIN_RAD);
    if q > hi {
        (hi, true)
    } else if q < lo {
        (lo, true)
    } else {
        (q, false)
    }
}

impl ArmModel {
    /// An arm at rest at joints `q` (rad; each clamped to its stops, a non-finite one set to 0).
    ///
    /// ```
    /// use endoctl::host::arm::{Acceleration, ArmModel};
    /// let mut arm = ArmModel::new([0.0; 6], Acceleration::Unlimited);
    /// arm.step(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 0.002);
    /// assert!((arm.joints()[0] - 0.0002).abs() < 1e-15);
    /// ```
    pub fn new(q: [f64; DOF], acceleration: Acceleration) -> Self {
        let mut q = q;
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = if qi.is_finite() {
                clamp_to_stops(i, *qi).0
            } else {
                0.0
            };
        }
        Self {
            q,
            qd: [0.0; DOF],
            acceleration,
            speed_limits: JointSpeedLimits::r3_full_speed(),
            seized: None,
        }
    }

    /// Joint positions, rad.
    pub fn joints(&self) -> [f64; DOF] {
        self.q
    }

    /// Joint velocities being executed, rad/s.
    pub fn velocities(&self) -> [f64; DOF] {
        self.qd
    }

    /// Whether any joint moves.
    pub fn is_moving(&self) -> bool {
        self.qd.iter().any(|v| *v != 0.0)
    }

    /// Joint `joint` (0-based) seizes from now on: it stops whatever the command, as a blocked
    /// or faulty axis would (the F11 scenario). An index ≥ 6 does nothing.
    pub fn seize(&mut self, joint: usize) {
        if joint < DOF {
            self.seized = Some(joint);
        }
    }

    /// Stops every joint at once (no deceleration: E-stop, deactivation).
    pub fn stop(&mut self) {
        self.qd = [0.0; DOF];
    }

    /// Advances by `h` s towards the joint velocities `target` (rad/s): the target is clamped to
    /// the R3 speed limits as a whole (direction kept; non-finite stops), a seized joint's target
    /// is zero, the acceleration limit applies, and a joint reaching its stop halts there.
    pub fn step(&mut self, target: &[f64; DOF], h: f64) {
        let target = self.speed_limits.clamp(target).qd;
        let vmax = self.speed_limits.max();
        for (i, (((q, v), t), vmax)) in self
            .q
            .iter_mut()
            .zip(self.qd.iter_mut())
            .zip(target)
            .zip(vmax)
            .enumerate()
        {
            let t = if self.seized == Some(i) { 0.0 } else { t };
            let (v_new, dq) = match self.acceleration {
                Acceleration::Unlimited => (t, t * h),
                Acceleration::PerSpeedLimit(a) => {
                    let dv_max = a * vmax * h;
                    let v_new = *v + (t - *v).clamp(-dv_max, dv_max);
                    (v_new, 0.5 * (*v + v_new) * h)
                }
            };
            let (q_new, hit) = clamp_to_stops(i, *q + dq);
            *q = q_new;
            *v = if hit { 0.0 } else { v_new };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meca500::JOINT_SPEED_LIMITS_RAD_S;

    #[test]
    fn halts_at_the_stop_and_keeps_direction() {
        let mut arm = ArmModel::new([0.0; DOF], Acceleration::Unlimited);
        for _ in 0..2000 {
            arm.step(&[0.0, 2.0, 0.0, 0.0, 0.0, 0.0], 0.002);
        }
        let hi = JOINT_LIMITS_RAD[1][1];
        assert!((arm.joints()[1] - (hi - LIMIT_MARGIN_RAD)).abs() < 1e-12);
        assert_eq!(arm.velocities()[1], 0.0);
        arm.step(&[10.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.002);
        let v = arm.velocities();
        assert!((v[0] - JOINT_SPEED_LIMITS_RAD_S[0]).abs() < 1e-12);
        arm.step(&[f64::NAN; DOF], 0.002);
        assert!(!arm.is_moving());
    }

    #[test]
    fn acceleration_limit_and_seizing() {
        let mut arm = ArmModel::new([0.0; DOF], Acceleration::PerSpeedLimit(20.0));
        arm.step(&[1.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.001);
        let dv = 20.0 * JOINT_SPEED_LIMITS_RAD_S[0] * 0.001;
        assert!((arm.velocities()[0] - dv).abs() < 1e-12);
        arm.seize(1);
        arm.step(&[1.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.001);
        assert!(arm.velocities()[1] < dv);
    }
}
