//! Simulated Meca500 (std only): joint-velocity mode integrated at the controller rate.
//!
//! A command is applied `latency_ticks` ticks after it was sent (a FIFO), scaled down as a whole
//! when a joint would exceed its R3 speed limit, and stopped when no command has arrived for the
//! velocity timeout (the robot's own `SetVelTimeout` watchdog, default 50 ms). Like the robot's
//! velocity mode, a joint stops 0.5° before its limit instead of passing it. The measured joints
//! are the true joints plus Gaussian encoder noise. Optionally a joint seizes after a number of
//! ticks ([`ArmConfig::stall`]).

use std::collections::VecDeque;

use super::Noise;
use crate::meca500::{DOF, JOINT_LIMITS_RAD, JOINT_SPEED_LIMITS_RAD_S};

/// Arm settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmConfig {
    /// Ticks between sending a command and the robot applying it (≥ 0). Default 1 (2 ms).
    pub latency_ticks: usize,
    /// Standard deviation of the joint encoder noise, rad. Default 1e-7 rad (sub-µm at the file).
    pub encoder_noise_rad: f64,
    /// Velocity timeout, s: with no command for longer, the joints stop. Default 0.050 s.
    pub velocity_timeout_s: f64,
    /// A joint that seizes (index, after this many ticks): it stops moving whatever the
    /// command, as a blocked or faulty axis would (the F11 scenario). Default none.
    pub stall: Option<(usize, u64)>,
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            latency_ticks: 1,
            encoder_noise_rad: 1e-7,
            velocity_timeout_s: 0.050,
            stall: None,
        }
    }
}

/// The simulated arm.
#[derive(Clone, Debug)]
pub struct Arm {
    config: ArmConfig,
    q: [f64; DOF],
    qd: [f64; DOF],
    pipe: VecDeque<Option<[f64; DOF]>>,
    since_command_s: f64,
    ticks: u64,
}

const LIMIT_MARGIN_RAD: f64 = 0.5 * core::f64::consts::PI / 180.0;

impl Arm {
    /// An arm at rest at joints `q` (rad).
    ///
    /// ```
    /// use endoctl::host::sim::arm::{Arm, ArmConfig};
    /// let mut arm = Arm::new(ArmConfig::default(), endoctl::host::sim::Q0);
    /// arm.command(Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]));
    /// arm.advance(0.002); // latency: not applied yet
    /// arm.command(Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]));
    /// arm.advance(0.002);
    /// assert!((arm.joints()[0] - 0.0002).abs() < 1e-12);
    /// ```
    pub fn new(config: ArmConfig, q: [f64; DOF]) -> Self {
        let mut pipe = VecDeque::with_capacity(config.latency_ticks + 1);
        for _ in 0..config.latency_ticks {
            pipe.push_back(None);
        }
        Self {
            config,
            q,
            qd: [0.0; DOF],
            pipe,
            since_command_s: 0.0,
            ticks: 0,
        }
    }

    /// Sends this tick's command (rad/s), or nothing (`None`: the driver sent no command).
    pub fn command(&mut self, qd: Option<[f64; DOF]>) {
        self.pipe.push_back(qd);
    }

    /// Advances by `dt` s: applies the command that has come out of the latency pipe, then
    /// integrates the joints.
    pub fn advance(&mut self, dt: f64) {
        match self.pipe.pop_front().flatten() {
            Some(cmd) => {
                self.qd = clip_speed(cmd);
                self.since_command_s = 0.0;
            }
            None => {
                self.since_command_s += dt;
                if self.since_command_s > self.config.velocity_timeout_s {
                    self.qd = [0.0; DOF];
                }
            }
        }
        self.ticks = self.ticks.saturating_add(1);
        if let Some((joint, after)) = self.config.stall
            && self.ticks > after
            && let Some(v) = self.qd.get_mut(joint)
        {
            *v = 0.0;
        }
        for ((q, qd), lim) in self
            .q
            .iter_mut()
            .zip(self.qd.iter_mut())
            .zip(JOINT_LIMITS_RAD)
        {
            let next = *q + *qd * dt;
            let [lo, hi] = lim;
            if next > hi - LIMIT_MARGIN_RAD || next < lo + LIMIT_MARGIN_RAD {
                *qd = 0.0;
            } else {
                *q = next;
            }
        }
    }

    /// True joints, rad.
    pub fn joints(&self) -> [f64; DOF] {
        self.q
    }

    /// Joint velocities being executed, rad/s.
    pub fn velocities(&self) -> [f64; DOF] {
        self.qd
    }

    /// Puts the arm at rest at `q` (setup only, e.g. after the gravity calibration).
    pub fn reset(&mut self, q: [f64; DOF]) {
        *self = Self::new(self.config, q);
    }

    /// Measured joints: true joints plus encoder noise, rad.
    pub fn measure(&self, noise: &mut Noise) -> [f64; DOF] {
        let s = self.config.encoder_noise_rad;
        self.q.map(|q| q + s * noise.normal())
    }
}

/// Scales a command so that no joint exceeds its R3 speed limit (a non-finite command stops).
fn clip_speed(cmd: [f64; DOF]) -> [f64; DOF] {
    if cmd.iter().any(|x| !x.is_finite()) {
        return [0.0; DOF];
    }
    let ratio = cmd
        .iter()
        .zip(JOINT_SPEED_LIMITS_RAD_S)
        .map(|(x, l)| x.abs() / l)
        .fold(1.0_f64, f64::max);
    cmd.map(|x| x / ratio)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_speed_limit_and_velocity_timeout() {
        let config = ArmConfig {
            latency_ticks: 2,
            ..ArmConfig::default()
        };
        let mut arm = Arm::new(config, [0.0; DOF]);
        // 10 rad/s on J1 is beyond its 150°/s limit: the whole vector is scaled down.
        let cmd = [10.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        for _ in 0..2 {
            arm.command(Some(cmd));
            arm.advance(0.002);
            assert_eq!(arm.velocities(), [0.0; DOF]); // still in the latency pipe
        }
        arm.command(Some(cmd));
        arm.advance(0.002);
        let v = arm.velocities();
        assert!((v[0] - JOINT_SPEED_LIMITS_RAD_S[0]).abs() < 1e-12);
        assert!((v[1] - 0.1 * JOINT_SPEED_LIMITS_RAD_S[0]).abs() < 1e-12);
        // The driver stops sending: the last command runs until the 50 ms timeout, then stops.
        let mut moving_ticks = 0;
        for _ in 0..40 {
            arm.command(None);
            arm.advance(0.002);
            if arm.velocities()[0] != 0.0 {
                moving_ticks += 1;
            }
        }
        assert_eq!(arm.velocities(), [0.0; DOF]);
        // Two commands were still in the pipe, then 25 ticks of 2 ms up to the timeout.
        assert!((26..=28).contains(&moving_ticks), "{moving_ticks}");
    }

    #[test]
    fn joints_stop_before_their_limits_and_non_finite_commands_stop() {
        let mut arm = Arm::new(ArmConfig::default(), [0.0; DOF]);
        for _ in 0..2000 {
            arm.command(Some([0.0, 2.0, 0.0, 0.0, 0.0, 0.0]));
            arm.advance(0.002);
        }
        let q = arm.joints();
        assert!(q[1] < JOINT_LIMITS_RAD[1][1] && q[1] > JOINT_LIMITS_RAD[1][1] - 0.05);
        arm.command(Some([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]));
        arm.advance(0.002);
        arm.command(Some([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]));
        arm.advance(0.002);
        assert_eq!(arm.velocities(), [0.0; DOF]);
    }
}
