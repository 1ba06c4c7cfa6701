//! Host only: the simulated robot itself, a pure state machine stepped by `(state, dt)`. Its
//! joints are the shared arm model ([`ArmModel`], `crate::host::arm`), which it moves with the
//! R3 acceleration limit; it owns activation, homing, errors, pause and the motion queue.
//!
//! [`RobotModel`] knows nothing about sockets or clocks: the server feeds it commands and the
//! elapsed time, and it answers with [`Out`] events and its [`RobotStatus`]. Tests can drive it
//! deterministically with [`RobotModel::step`].
//!
//! Behaviour (`docs/meca500.md`): motion commands are refused with 1005 (not activated), 1006 (not
//! homed) or 1011 (in error); `MoveJointsVel` is queued, clamped to the R3 joint speed limits
//! (the whole vector is scaled so the direction is kept), and followed for the velocity timeout
//! (default 0.050 s) after which the joints ramp to zero; each joint halts
//! [`LIMIT_MARGIN_DEG`](crate::host::arm::LIMIT_MARGIN_DEG) before its limit instead of raising
//! an error; `MoveLinVelWrf` /
//! `MoveLinVelTrf` are clamped to the Cartesian speed limits and followed through the Jacobian
//! ([`joint_velocities_for_twist`]); checkpoints are reached when the queue gets to them and the
//! robot stands still.

use std::collections::VecDeque;
use std::prelude::rust_2024::*;

use crate::meca500::protocol::RobotStatus;
use nalgebra::{Vector3, Vector6};

use crate::host::arm::{Acceleration, ArmModel};
use crate::meca500::{JointSpeedLimits, flange_pose_and_jacobian};
/// Commands the motion queue holds before refusing with `[1000]` (buffer full).
pub const QUEUE_CAPACITY: usize = 1024;
/// Default velocity timeout (s).
pub const DEFAULT_VEL_TIMEOUT_S: f64 = 0.050;
/// Joint acceleration limit, as a multiple of each joint's speed limit per second: full speed is
/// reached (or left) in 1/20 s.
pub const ACCEL_PER_SPEED_LIMIT: f64 = 20.0;
/// Longest time step [`RobotModel::step`] integrates at once (s); longer steps are split.
pub const MAX_SUBSTEP_S: f64 = 0.001;
/// Longest stretch of motion one call to [`RobotModel::step`] integrates (s): bounded work.
pub const MAX_STEP_S: f64 = 10.0;

/// Something the robot reports, in the order it happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Out {
    /// A reply or event with a text payload: `[code][text]`.
    Text(u16, &'static str),
    /// A reply or event with one integer payload: `[code][n]` (checkpoints 3030/3040, E-stop
    /// 3070).
    Number(u16, u32),
}

/// Cartesian speed limits of the R3 (`docs/meca500.md`): linear mm/s, angular deg/s.
pub const CART_SPEED_LIMITS: (f64, f64) = (1000.0, 300.0);

/// A velocity command.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Vel {
    /// Joint velocities, deg/s.
    Joints([f64; 6]),
    /// Flange twist (mm/s, deg/s) in the base (world) frame.
    World([f64; 6]),
    /// Flange twist (mm/s, deg/s) in the flange (tool) frame.
    Tool([f64; 6]),
}

/// Joint velocities (deg/s, within the speed limits) that give the flange twist `twist`
/// (mm/s, deg/s; in the flange frame if `tool`, else the base frame) at joints `q_deg`.
/// Solved with the geometric Jacobian; a singular Jacobian gives zero, near a singularity the
/// joint speed limits scale the whole vector down.
pub fn joint_velocities_for_twist(q_deg: &[f64; 6], twist: &[f64; 6], tool: bool) -> [f64; 6] {
    let [vx, vy, vz, wx, wy, wz] = *twist;
    let (mut v, mut w) = (Vector3::new(vx, vy, vz), Vector3::new(wx, wy, wz));
    let (vmax, wmax) = CART_SPEED_LIMITS;
    if v.norm() > vmax {
        v *= vmax / v.norm();
    }
    if w.norm() > wmax {
        w *= wmax / w.norm();
    }
    let w = w.map(f64::to_radians);
    let (pose, j) = flange_pose_and_jacobian(&q_deg.map(f64::to_radians));
    let (v, w) = if tool {
        (pose.rotation * v, pose.rotation * w)
    } else {
        (v, w)
    };
    let x = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
    match j.lu().solve(&x) {
        Some(qd) if qd.iter().all(|x| x.is_finite()) => JointSpeedLimits::r3_full_speed()
            .clamp(&[qd.x, qd.y, qd.z, qd.w, qd.a, qd.b])
            .qd
            .map(f64::to_degrees),
        _ => [0.0; 6],
    }
}

/// A queued motion-queue entry.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Queued {
    Vel(Vel),
    VelTimeout(f64),
    Checkpoint(u32),
}

/// The simulated arm: activation, homing, error, pause, motion queue and joint integration.
#[derive(Clone, Debug)]
pub struct RobotModel {
    t_us: u64,
    t_frac_s: f64,
    activated: bool,
    homed: bool,
    error: Option<u16>,
    estop: bool,
    paused: bool,
    arm: ArmModel,
    cmd: Vel,
    /// Seconds the current velocity command is still followed.
    cmd_left_s: f64,
    vel_timeout_s: f64,
    queue: VecDeque<Queued>,
    /// Velocity commands received (`MoveJointsVel`, `MoveLinVel*`), accepted or refused.
    velocity_commands: u64,
}

impl Default for RobotModel {
    fn default() -> Self {
        Self::new([0.0; 6])
    }
}

impl RobotModel {
    /// A deactivated, not homed robot at joints `q_deg` (degrees), clock at 0.
    ///
    /// ```
    /// use endoctl::host::meca500_sim::RobotModel;
    /// let robot = RobotModel::new([0.0; 6]);
    /// assert!(!robot.status().activated);
    /// assert_eq!(robot.time_us(), 0);
    /// ```
    pub fn new(q_deg: [f64; 6]) -> Self {
        Self {
            t_us: 0,
            t_frac_s: 0.0,
            activated: false,
            homed: false,
            error: None,
            estop: false,
            paused: false,
            arm: ArmModel::new(
                q_deg.map(f64::to_radians),
                Acceleration::PerSpeedLimit(ACCEL_PER_SPEED_LIMIT),
            ),
            cmd: Vel::Joints([0.0; 6]),
            cmd_left_s: 0.0,
            vel_timeout_s: DEFAULT_VEL_TIMEOUT_S,
            queue: VecDeque::new(),
            velocity_commands: 0,
        }
    }

    /// Velocity commands received so far (`MoveJointsVel`, `MoveLinVelWrf`, `MoveLinVelTrf`),
    /// accepted or refused: what a test counts to show that a host sent nothing.
    ///
    /// ```
    /// use endoctl::host::meca500_sim::RobotModel;
    /// let mut robot = RobotModel::new([0.0; 6]);
    /// robot.move_joints_vel(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut |_| {}); // refused: not activated
    /// assert_eq!(robot.velocity_commands(), 1);
    /// ```
    pub fn velocity_commands(&self) -> u64 {
        self.velocity_commands
    }

    /// Robot clock (µs since the model was built; advanced only by [`step`](Self::step)).
    pub fn time_us(&self) -> u64 {
        self.t_us
    }

    /// Joint positions (degrees). The simulator's target and measured joints are the same.
    pub fn joints_deg(&self) -> [f64; 6] {
        self.arm.joints().map(f64::to_degrees)
    }

    /// Joint velocities (deg/s).
    pub fn joint_velocities_deg_s(&self) -> [f64; 6] {
        self.arm.velocities().map(f64::to_degrees)
    }

    /// The current velocity timeout (s).
    pub fn vel_timeout_s(&self) -> f64 {
        self.vel_timeout_s
    }

    /// The error code the robot is in (3005 motion error, 3070 E-stop, 308x safe stop), if any.
    pub fn error_code(&self) -> Option<u16> {
        self.error
    }

    /// Whether any joint moves.
    pub fn is_moving(&self) -> bool {
        self.arm.is_moving()
    }

    /// The `[2007]` status tuple.
    pub fn status(&self) -> RobotStatus {
        let idle = !self.is_moving() && self.cmd_left_s <= 0.0;
        RobotStatus {
            activated: self.activated,
            homed: self.homed,
            simulation: false,
            error: self.error.is_some(),
            paused: self.paused,
            end_of_block: idle && self.queue.is_empty(),
            end_of_movement: idle,
        }
    }

    /// `ActivateRobot`: `[2000]`, `[2001]` if already active, `[1011]` in error.
    pub fn activate(&mut self, out: &mut impl FnMut(Out)) {
        if self.error.is_some() {
            out(Out::Text(1011, "The robot is in error."));
        } else if self.activated {
            out(Out::Text(2001, "Motors already activated."));
        } else {
            self.activated = true;
            out(Out::Text(2000, "Motors activated."));
        }
    }

    /// `DeactivateRobot`: stops at once, clears the queue, `[2004]`.
    pub fn deactivate(&mut self, out: &mut impl FnMut(Out)) {
        self.stop_now(out);
        self.activated = false;
        self.homed = false;
        self.paused = false;
        out(Out::Text(2004, "Motors deactivated."));
    }

    /// `Home`: `[2002]`, `[2003]` if already homed, `[1005]` if not activated, `[1011]` in error.
    pub fn home(&mut self, out: &mut impl FnMut(Out)) {
        if self.error.is_some() {
            out(Out::Text(1011, "The robot is in error."));
        } else if !self.activated {
            out(Out::Text(1005, "The robot is not activated."));
        } else if self.homed {
            out(Out::Text(2003, "Homing already done."));
        } else {
            self.homed = true;
            out(Out::Text(2002, "Homing done."));
        }
    }

    /// `ResetError`: `[2005]`, or `[2006]` when there is nothing to reset. An E-stop reset also
    /// deactivates the motors (they lost power); the robot never resumes motion by itself.
    pub fn reset_error(&mut self, out: &mut impl FnMut(Out)) {
        if self.error.take().is_some() {
            if self.estop {
                self.estop = false;
                out(Out::Number(3070, 0));
            }
            out(Out::Text(2005, "The error was reset."));
        } else {
            out(Out::Text(2006, "There was no error to reset."));
        }
    }

    /// `PauseMotion`: decelerates to zero and holds the queue, `[2042]`.
    pub fn pause(&mut self, out: &mut impl FnMut(Out)) {
        self.paused = true;
        self.cmd = Vel::Joints([0.0; 6]);
        self.cmd_left_s = 0.0;
        out(Out::Text(2042, "Motion paused."));
    }

    /// `ResumeMotion`: `[2043]`, `[1011]` in error.
    pub fn resume(&mut self, out: &mut impl FnMut(Out)) {
        if self.error.is_some() {
            out(Out::Text(1011, "The robot is in error."));
        } else {
            self.paused = false;
            out(Out::Text(2043, "Motion resumed."));
        }
    }

    /// `ClearMotion`: drops the queue (pending checkpoints are discarded with `[3040]`),
    /// decelerates to zero, `[2044]`.
    pub fn clear_motion(&mut self, out: &mut impl FnMut(Out)) {
        self.discard_queue(out);
        self.cmd = Vel::Joints([0.0; 6]);
        self.cmd_left_s = 0.0;
        out(Out::Text(2044, "The motion was cleared."));
    }

    /// Why a motion command is refused now: 1011 in error, 1005 not activated, 1006 not homed.
    pub fn motion_refusal(&self) -> Option<Out> {
        if self.error.is_some() {
            Some(Out::Text(1011, "The robot is in error."))
        } else if !self.activated {
            Some(Out::Text(1005, "The robot is not activated."))
        } else if !self.homed {
            Some(Out::Text(1006, "The robot is not homed."))
        } else {
            None
        }
    }

    fn enqueue(&mut self, item: Queued, motion: bool, out: &mut impl FnMut(Out)) {
        if let Some(refusal) = self.motion_refusal().filter(|_| motion) {
            out(refusal);
            return;
        }
        if self.queue.len() >= QUEUE_CAPACITY {
            out(Out::Text(1000, "Command buffer is full."));
            return;
        }
        self.queue.push_back(item);
        self.run_queue(out);
    }

    /// `MoveJointsVel(w)` (deg/s): queued; refused with 1005/1006/1011; non-finite values are an
    /// argument error `[1003]`.
    pub fn move_joints_vel(&mut self, w_deg_s: &[f64; 6], out: &mut impl FnMut(Out)) {
        self.velocity_commands += 1;
        if !w_deg_s.iter().all(|w| w.is_finite()) {
            out(Out::Text(1003, "Argument error."));
            return;
        }
        // The arm model clamps to the speed limits as it follows the command.
        self.enqueue(Queued::Vel(Vel::Joints(*w_deg_s)), true, out);
    }

    /// `MoveLinVelWrf(v, ω)` (`tool = false`) or `MoveLinVelTrf(v, ω)` (`tool = true`): flange
    /// twist, mm/s and deg/s, in the base or the flange frame; queued like
    /// [`move_joints_vel`](Self::move_joints_vel), clamped to the Cartesian speed limits and
    /// followed through the Jacobian (see [`joint_velocities_for_twist`]).
    pub fn move_lin_vel(&mut self, twist: &[f64; 6], tool: bool, out: &mut impl FnMut(Out)) {
        self.velocity_commands += 1;
        if !twist.iter().all(|w| w.is_finite()) {
            out(Out::Text(1003, "Argument error."));
            return;
        }
        let v = if tool {
            Vel::Tool(*twist)
        } else {
            Vel::World(*twist)
        };
        self.enqueue(Queued::Vel(v), true, out);
    }

    /// `SetVelTimeout(t)` (s): queued; `t` outside 0.001–1 s is an argument error `[1003]`.
    pub fn set_vel_timeout(&mut self, t_s: f64, out: &mut impl FnMut(Out)) {
        if !(0.001..=1.0).contains(&t_s) {
            out(Out::Text(1003, "Argument error."));
            return;
        }
        self.enqueue(Queued::VelTimeout(t_s), false, out);
    }

    /// `SetCheckpoint(n)`: queued; `[3030][n]` when the queue reaches it with the robot still.
    pub fn set_checkpoint(&mut self, n: u32, out: &mut impl FnMut(Out)) {
        self.enqueue(Queued::Checkpoint(n), false, out);
    }

    /// Number of commands waiting in the motion queue.
    pub fn pending_count(&self) -> usize {
        self.queue.len()
    }

    /// Puts the robot in motion error: `[3005]`, the queue is discarded and the joints ramp down.
    pub fn inject_motion_error(&mut self, out: &mut impl FnMut(Out)) {
        self.fault(3005, out);
        out(Out::Text(3005, "Motion error (injected)."));
    }

    /// Presses the E-stop: `[3070][1]`, motors deactivated, joints stop at once.
    pub fn inject_estop(&mut self, out: &mut impl FnMut(Out)) {
        self.fault(3070, out);
        self.estop = true;
        self.stop_now(out);
        self.activated = false;
        out(Out::Number(3070, 1));
    }

    /// A safe-stop condition (3080–3087): `[code][1]`, the queue is discarded and the joints ramp
    /// down. Codes outside 3080–3087 are ignored.
    pub fn inject_safe_stop(&mut self, code: u16, out: &mut impl FnMut(Out)) {
        if (3080..=3087).contains(&code) {
            self.fault(code, out);
            out(Out::Number(code, 1));
        }
    }

    /// The control client went away: pause with a safety stop (`docs/meca500.md`), queue discarded.
    pub fn connection_dropped(&mut self) {
        let was_moving = self.is_moving() || self.cmd_left_s > 0.0;
        self.queue.clear();
        self.cmd = Vel::Joints([0.0; 6]);
        self.cmd_left_s = 0.0;
        if was_moving {
            self.paused = true;
        }
    }

    fn fault(&mut self, code: u16, out: &mut impl FnMut(Out)) {
        if self.error.is_none() {
            self.error = Some(code);
        }
        self.discard_queue(out);
        self.cmd = Vel::Joints([0.0; 6]);
        self.cmd_left_s = 0.0;
    }

    fn stop_now(&mut self, out: &mut impl FnMut(Out)) {
        self.discard_queue(out);
        self.cmd = Vel::Joints([0.0; 6]);
        self.cmd_left_s = 0.0;
        self.arm.stop();
    }

    fn discard_queue(&mut self, out: &mut impl FnMut(Out)) {
        for item in self.queue.drain(..) {
            if let Queued::Checkpoint(n) = item {
                out(Out::Number(3040, n));
            }
        }
    }

    /// Executes queue entries that can run now (bounded by the queue length).
    fn run_queue(&mut self, out: &mut impl FnMut(Out)) {
        if self.paused || self.error.is_some() {
            return;
        }
        for _ in 0..QUEUE_CAPACITY {
            let Some(front) = self.queue.front().copied() else {
                return;
            };
            match front {
                Queued::Vel(v) => {
                    self.cmd = v;
                    self.cmd_left_s = self.vel_timeout_s;
                }
                Queued::VelTimeout(t) => self.vel_timeout_s = t,
                Queued::Checkpoint(n) => {
                    if self.is_moving() || self.cmd_left_s > 0.0 {
                        return;
                    }
                    out(Out::Number(3030, n));
                }
            }
            self.queue.pop_front();
        }
    }

    /// Advances the robot by `dt_s` seconds: follows the velocity command until its timeout,
    /// ramps to zero after it, integrates the joints (trapezoid) with the acceleration and joint
    /// limits, and runs the queue. A non-finite or negative `dt_s` does nothing; motion beyond
    /// [`MAX_STEP_S`] of one step is not integrated (the clock still advances).
    ///
    /// ```
    /// use endoctl::host::meca500_sim::RobotModel;
    /// let mut robot = RobotModel::new([0.0; 6]);
    /// let mut sink = |_| {};
    /// robot.activate(&mut sink);
    /// robot.home(&mut sink);
    /// robot.move_joints_vel(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut sink);
    /// robot.step(0.04, &mut sink); // within the 0.05 s velocity timeout
    /// assert!((robot.joints_deg()[0] - 0.4).abs() < 0.03); // less the 3 ms acceleration ramp
    /// robot.step(1.0, &mut sink); // the timeout ran out: the joint stopped
    /// assert!(!robot.is_moving());
    /// ```
    pub fn step(&mut self, dt_s: f64, out: &mut impl FnMut(Out)) {
        if !(dt_s > 0.0) {
            self.run_queue(out);
            return;
        }
        // Robot clock: integer µs, carrying the fraction; it follows the whole `dt_s` (capped
        // at a year); the motion only the first MAX_STEP_S of it (bounded work; with a 1 s
        // velocity timeout at most, the robot is long still by then).
        let total = self.t_frac_s + dt_s.min(3.2e7) * 1e6;
        let whole = total.floor();
        self.t_frac_s = total - whole;
        self.t_us = self.t_us.saturating_add(whole as u64);

        let mut left = dt_s.min(MAX_STEP_S);
        let max_sub = (MAX_STEP_S / MAX_SUBSTEP_S) as u32 + 2;
        for _ in 0..max_sub {
            if !(left > 0.0) {
                break;
            }
            let h = left.min(MAX_SUBSTEP_S);
            left -= h;
            self.substep(h);
            self.run_queue(out);
        }
    }

    fn substep(&mut self, h: f64) {
        let q_deg = self.joints_deg();
        let target = if self.cmd_left_s > 0.0 && !self.paused && self.error.is_none() {
            match self.cmd {
                Vel::Joints(w) => w,
                Vel::World(t) => joint_velocities_for_twist(&q_deg, &t, false),
                Vel::Tool(t) => joint_velocities_for_twist(&q_deg, &t, true),
            }
        } else {
            [0.0; 6]
        };
        self.cmd_left_s = (self.cmd_left_s - h).max(0.0);
        self.arm.step(&target.map(f64::to_radians), h);
        if self.cmd_left_s <= 0.0 && !self.is_moving() {
            self.cmd = Vel::Joints([0.0; 6]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::arm::LIMIT_MARGIN_DEG;
    use crate::meca500::{JOINT_LIMITS_DEG, JOINT_SPEED_LIMITS_DEG_S};

    fn ready() -> (RobotModel, Vec<Out>) {
        let mut log = Vec::new();
        let mut robot = RobotModel::new([0.0; 6]);
        robot.activate(&mut |o| log.push(o));
        robot.home(&mut |o| log.push(o));
        (robot, log)
    }

    #[test]
    fn refuses_motion_before_activation_and_homing() {
        let mut robot = RobotModel::new([0.0; 6]);
        let mut log = Vec::new();
        robot.move_joints_vel(&[1.0; 6], &mut |o| log.push(o));
        robot.activate(&mut |o| log.push(o));
        robot.move_joints_vel(&[1.0; 6], &mut |o| log.push(o));
        let codes: Vec<u16> = log
            .iter()
            .map(|o| match o {
                Out::Text(c, _) | Out::Number(c, _) => *c,
            })
            .collect();
        assert_eq!(codes, vec![1005, 2000, 1006]);
        assert_eq!(robot.pending_count(), 0);
    }

    #[test]
    fn follows_velocity_for_the_timeout_then_stops() {
        let (mut robot, _) = ready();
        let mut sink = |_| {};
        let w = [10.0, -20.0, 5.0, 0.0, 30.0, -50.0];
        // 1 s of commands every 10 ms.
        for _ in 0..100 {
            robot.move_joints_vel(&w, &mut sink);
            robot.step(0.01, &mut sink);
        }
        let q1 = robot.joints_deg();
        for (q, wi) in q1.iter().zip(w.iter()) {
            assert!(
                (q - wi * 1.0).abs() < 0.05 * wi.abs().max(1.0),
                "{q} vs {wi}"
            );
        }
        assert!(robot.is_moving());
        robot.step(DEFAULT_VEL_TIMEOUT_S + 0.1, &mut sink);
        assert!(!robot.is_moving());
        assert!(robot.status().end_of_block);
        let q2 = robot.joints_deg();
        for (a, (b, wi)) in q2.iter().zip(q1.iter().zip(w.iter())) {
            // At most the timeout plus the ramp of extra motion.
            assert!((a - b).abs() <= wi.abs() * (DEFAULT_VEL_TIMEOUT_S + 0.01));
        }
    }

    // A huge time step (a host that slept for an hour) integrates at most MAX_STEP_S of motion:
    // bounded work, a finite state, the joints within their limits (the fuzz target leaves it
    // out because of its cost).
    #[test]
    fn an_hour_long_step_is_bounded() {
        let (mut robot, _) = ready();
        let mut sink = |_| {};
        robot.set_vel_timeout(1.0, &mut sink);
        robot.move_joints_vel(&[0.0, 0.0, 0.0, 0.0, 0.0, 100.0], &mut sink);
        let q0 = robot.joints_deg()[5];
        robot.step(3600.0, &mut sink);
        let q = robot.joints_deg();
        assert!(q.iter().all(|x| x.is_finite()));
        // At most 1 s of the 100 °/s command (the velocity timeout), within MAX_STEP_S.
        assert!((q[5] - q0).abs() <= 100.0 * 1.0 + 1e-6, "{}", q[5] - q0);
        assert!(!robot.is_moving());
        const { assert!(MAX_STEP_S < 3600.0) };
    }

    #[test]
    fn clamps_speed_and_halts_before_the_limit() {
        let (mut robot, _) = ready();
        let mut sink = |_| {};
        robot.set_vel_timeout(1.0, &mut sink);
        for _ in 0..10 {
            robot.move_joints_vel(&[1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut sink);
            robot.step(0.5, &mut sink);
        }
        let [_, hi] = JOINT_LIMITS_DEG[0];
        assert!((robot.joints_deg()[0] - (hi - LIMIT_MARGIN_DEG)).abs() < 1e-9);
        assert!(robot.joint_velocities_deg_s()[0] == 0.0);
        robot.move_joints_vel(&[1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut sink);
        robot.step(0.0005, &mut sink);
        assert!(robot.joint_velocities_deg_s()[0] <= JOINT_SPEED_LIMITS_DEG_S[0]);
    }

    #[test]
    fn cartesian_velocity_moves_the_flange_straight() {
        use crate::meca500::{flange_pose, mecademic_from_pose};
        let q0 = [10.0, 0.0, 15.0, 0.0, -20.0, -50.0];
        let pose = |q: &[f64; 6]| mecademic_from_pose(&flange_pose(&q.map(f64::to_radians)));
        for tool in [false, true] {
            let mut robot = RobotModel::new(q0);
            let mut sink = |_| {};
            robot.activate(&mut sink);
            robot.home(&mut sink);
            for _ in 0..50 {
                robot.move_lin_vel(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], tool, &mut sink);
                robot.step(0.01, &mut sink);
            }
            robot.step(0.5, &mut sink);
            let (p0, e0) = pose(&q0);
            let (p1, e1) = pose(&robot.joints_deg());
            let d = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            // 0.5 s of commands plus up to one velocity timeout, at 10 mm/s.
            assert!((4.9..=5.6).contains(&len), "{len}");
            if !tool {
                assert!(d[0] / len > 0.999, "{d:?}");
            }
            for (a, b) in e0.iter().zip(e1.iter()) {
                assert!((a - b).abs() < 0.01, "orientation kept: {e0:?} {e1:?}");
            }
        }
    }

    #[test]
    fn checkpoint_waits_for_standstill() {
        let (mut robot, _) = ready();
        let mut log = Vec::new();
        robot.move_joints_vel(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut |o| log.push(o));
        robot.set_checkpoint(7, &mut |o| log.push(o));
        assert!(log.is_empty());
        robot.step(0.02, &mut |o| log.push(o));
        assert!(log.is_empty());
        robot.step(0.2, &mut |o| log.push(o));
        assert_eq!(log, vec![Out::Number(3030, 7)]);
    }

    #[test]
    fn motion_error_stops_and_refuses_until_reset() {
        let (mut robot, _) = ready();
        let mut log = Vec::new();
        robot.set_vel_timeout(1.0, &mut |o| log.push(o));
        robot.move_joints_vel(&[10.0; 6], &mut |o| log.push(o));
        robot.step(0.1, &mut |o| log.push(o));
        robot.inject_motion_error(&mut |o| log.push(o));
        robot.step(0.2, &mut |o| log.push(o));
        assert!(!robot.is_moving());
        assert!(robot.status().error);
        robot.move_joints_vel(&[10.0; 6], &mut |o| log.push(o));
        assert_eq!(log.last(), Some(&Out::Text(1011, "The robot is in error.")));
        robot.reset_error(&mut |o| log.push(o));
        robot.step(0.2, &mut |o| log.push(o));
        assert!(!robot.is_moving(), "no resume after reset");
    }

    #[test]
    fn estop_deactivates() {
        let (mut robot, _) = ready();
        let mut log = Vec::new();
        robot.move_joints_vel(&[10.0; 6], &mut |o| log.push(o));
        robot.step(0.01, &mut |o| log.push(o));
        robot.inject_estop(&mut |o| log.push(o));
        assert!(!robot.is_moving());
        assert!(!robot.status().activated);
        assert_eq!(robot.error_code(), Some(3070));
        assert_eq!(log.last(), Some(&Out::Number(3070, 1)));
    }

    proptest::proptest! {
        /// Any sequence of commands and time steps: joints stay inside the limits, speeds inside
        /// the R3 limits, the clock never goes back, and nothing panics.
        #[test]
        fn limits_hold_for_any_sequence(
            ops in proptest::collection::vec((0u8..10, proptest::array::uniform6(-2000.0f64..2000.0), 0.0f64..0.3), 1..60)
        ) {
            let mut robot = RobotModel::new([0.0; 6]);
            let mut sink = |_| {};
            let mut t = 0;
            for (op, w, dt) in ops {
                match op {
                    0 => robot.activate(&mut sink),
                    1 => robot.home(&mut sink),
                    2 => robot.pause(&mut sink),
                    3 => robot.resume(&mut sink),
                    4 => robot.clear_motion(&mut sink),
                    5 => robot.inject_motion_error(&mut sink),
                    6 => robot.reset_error(&mut sink),
                    7 => robot.set_vel_timeout(dt + 0.001, &mut sink),
                    _ => robot.move_joints_vel(&w, &mut sink),
                }
                robot.step(dt, &mut sink);
                proptest::prop_assert!(robot.time_us() >= t);
                t = robot.time_us();
                for i in 0..6 {
                    let [lo, hi] = JOINT_LIMITS_DEG[i];
                    let q = robot.joints_deg()[i];
                    proptest::prop_assert!(q >= lo && q <= hi);
                    proptest::prop_assert!(robot.joint_velocities_deg_s()[i].abs() <= JOINT_SPEED_LIMITS_DEG_S[i] + 1e-9);
                }
            }
        }
    }

    #[test]
    fn clock_is_integer_microseconds() {
        let mut robot = RobotModel::new([0.0; 6]);
        let mut sink = |_| {};
        for _ in 0..3 {
            robot.step(1.0 / 3.0 * 1e-3, &mut sink);
        }
        assert!(robot.time_us() == 999 || robot.time_us() == 1000);
        robot.step(f64::NAN, &mut sink);
        robot.step(-1.0, &mut sink);
        assert!(robot.time_us() <= 1000);
    }
}
