//! The plant's Meca500 (host only): the shared arm model ([`ArmModel`]) in joint-velocity mode,
//! integrated at the controller rate, with what the closed loop adds around it.
//!
//! A command is applied `latency_ticks` ticks after it was sent (a FIFO), and stopped when no
//! command has arrived for the velocity timeout (the robot's own `SetVelTimeout` watchdog,
//! default 50 ms). The arm model scales a command down as a whole when a joint would exceed its
//! R3 speed limit and halts a joint [`LIMIT_MARGIN_DEG`](crate::host::arm::LIMIT_MARGIN_DEG)
//! inside its limit. The measured joints are the true joints plus Gaussian encoder noise.
//! Optionally a joint seizes after a number of ticks ([`ArmConfig::stall`]).

use std::collections::VecDeque;

use crate::host::arm::{Acceleration, ArmModel};
use crate::host::rng::Noise;
use crate::meca500::DOF;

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
    model: ArmModel,
    /// The command being executed (rad/s), before the model's speed clamp.
    held: [f64; DOF],
    pipe: VecDeque<Option<[f64; DOF]>>,
    since_command_s: f64,
    ticks: u64,
}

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
            model: ArmModel::new(q, Acceleration::Unlimited),
            held: [0.0; DOF],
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
                self.held = cmd;
                self.since_command_s = 0.0;
            }
            None => {
                self.since_command_s += dt;
                if self.since_command_s > self.config.velocity_timeout_s {
                    self.held = [0.0; DOF];
                }
            }
        }
        self.ticks = self.ticks.saturating_add(1);
        if let Some((joint, after)) = self.config.stall
            && self.ticks > after
        {
            self.model.seize(joint);
        }
        self.model.step(&self.held, dt);
    }

    /// Joint `joint` (0-based) seizes from now on, whatever the command (an injected F11
    /// fault); an index ≥ 6 does nothing.
    pub fn seize(&mut self, joint: usize) {
        self.model.seize(joint);
    }

    /// True joints, rad.
    pub fn joints(&self) -> [f64; DOF] {
        self.model.joints()
    }

    /// Joint velocities being executed, rad/s.
    pub fn velocities(&self) -> [f64; DOF] {
        self.model.velocities()
    }

    /// Puts the arm at rest at `q` (setup only, e.g. after the gravity calibration).
    pub fn reset(&mut self, q: [f64; DOF]) {
        *self = Self::new(self.config, q);
    }

    /// Measured joints: true joints plus encoder noise, rad.
    pub fn measure(&self, noise: &mut Noise) -> [f64; DOF] {
        let s = self.config.encoder_noise_rad;
        self.model.joints().map(|q| q + s * noise.normal())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meca500::{JOINT_LIMITS_RAD, JOINT_SPEED_LIMITS_RAD_S};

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
