//! The robot link as the control thread sees it, once per tick and never blocking: the
//! Meca500's feed becomes the controller's joint [`Sample`], its faults become `robot_fault`
//! (F10), and the tick's joint velocities go out within the driver's write budget.
//!
//! # Time
//! The feed carries the robot's own clock (µs). A joint sample is stamped on the controller's
//! clock when it is first seen (`now` of the tick that polled it), and only when the robot's
//! timestamp advanced: a feed whose timestamp stands still keeps its old stamp and ages past
//! `max_age_joints`, which the controller reports as stale (F1). Stamping at receipt rather
//! than mapping the robot's clock keeps the two clocks independent: the age then includes the
//! network and the poll, never less than the truth.
//!
//! # Faults (F10)
//! The first [`DriverError`] (socket closed, reply or feed timeout, motion error, E-stop, safe
//! stop, a write that would block past the budget) is latched here. From that tick on
//! `robot_fault` is true, nothing more is sent on any link, and the faulted driver goes to the
//! [supervisor](super::Supervisor) to be dropped off the control thread. `robot_fault` stays
//! true after the link comes back and is cleared only when the operator's Reset has brought the
//! robot up again ([`RobotLink::reset`], [`RobotLink::poll`]).

use endoctl::host::drivers::meca500::{DriverError, Homed, Meca500};
use endoctl::meca500::DOF;
use endoctl::{Instant, Sample};

use super::supervisor::{Report, Request, SupervisorPort};

const DEG_PER_RAD: f64 = 180.0 / core::f64::consts::PI;

/// What the robot link gives one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotInput {
    /// The measured joints (rad), stamped when first received; `None` before the first.
    pub joints: Option<Sample<[f64; DOF]>>,
    /// The link is lost or faulted, or not yet brought up again after a Reset (F10).
    pub robot_fault: bool,
}

/// Why the robot link is down.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotFault {
    /// The driver's error.
    pub error: DriverError,
    /// When the control thread saw it.
    pub at: Instant,
}

/// Counters of the robot link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RobotStats {
    /// Velocity commands written.
    pub commands: u64,
    /// New feed samples (robot timestamp advanced).
    pub feed_samples: u64,
    /// Polls whose feed timestamp had not advanced.
    pub feed_repeats: u64,
    /// Faults latched.
    pub faults: u32,
    /// Connections handed back by the supervisor after a Reset.
    pub reconnects: u32,
}

/// The control thread's robot link.
#[derive(Debug)]
pub struct RobotLink {
    driver: Option<Box<Meca500<Homed>>>,
    port: SupervisorPort,
    fault: Option<RobotFault>,
    link_up: bool,
    last_robot_us: Option<u64>,
    joints: Option<Sample<[f64; DOF]>>,
    stats: RobotStats,
}

impl RobotLink {
    /// A link around a robot already brought up ([`bring_up`](super::bring_up)), with the
    /// supervisor that will take over on a loss.
    ///
    /// ```
    /// use endoctl::host::drivers::meca500::DriverConfig;
    /// use endoctl::host::meca500_sim::{SimConfig, Simulator};
    /// use endoctl_host::robot::{RobotLink, Supervisor, bring_up};
    /// let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?))?;
    /// let robot = bring_up(sim.local_addr(), DriverConfig::default())?;
    /// let (_sup, port) = Supervisor::start(sim.local_addr(), DriverConfig::default())?;
    /// let mut link = RobotLink::new(robot, port);
    /// assert!(!link.poll(endoctl::Instant::ZERO).robot_fault);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(robot: Meca500<Homed>, port: SupervisorPort) -> Self {
        Self {
            driver: Some(Box::new(robot)),
            port,
            fault: None,
            link_up: true,
            last_robot_us: None,
            joints: None,
            stats: RobotStats::default(),
        }
    }

    /// Reads what arrived (never blocks) and returns this tick's robot input.
    pub fn poll(&mut self, now: Instant) -> RobotInput {
        self.take_reports();
        if let Some(d) = self.driver.as_mut() {
            match d.poll() {
                Ok(()) => {
                    if let Some(j) = d.joints() {
                        if self.last_robot_us.is_none_or(|last| j.t_us > last) {
                            self.last_robot_us = Some(j.t_us);
                            self.joints = Some(Sample {
                                value: j.q_deg.map(|q| q / DEG_PER_RAD),
                                at: now,
                            });
                            self.stats.feed_samples += 1;
                        } else {
                            self.stats.feed_repeats += 1;
                        }
                    }
                }
                Err(e) => self.lose(now, e),
            }
        }
        RobotInput {
            joints: self.joints,
            robot_fault: self.robot_fault(),
        }
    }

    /// Sends this tick's joint velocities (rad/s) — nothing while the link is faulted. The
    /// driver's write waits at most its tick budget ([`DriverError::WriteStalled`] beyond it).
    /// A non-finite velocity is never sent: it latches a fault instead (the controller never
    /// outputs one; this is the last line).
    pub fn command(&mut self, now: Instant, qd_rad_s: &[f64; DOF]) {
        if self.fault.is_some() {
            return;
        }
        let Some(d) = self.driver.as_mut() else {
            return;
        };
        if qd_rad_s.iter().any(|w| !w.is_finite()) {
            // Nothing is written; the robot's velocity timeout stops it.
            self.lose(now, DriverError::InvalidConfig);
            return;
        }
        match d.move_joints_vel(&qd_rad_s.map(|w| w * DEG_PER_RAD)) {
            Ok(()) => self.stats.commands += 1,
            Err(e) => self.lose(now, e),
        }
    }

    /// The operator's Reset: asks the supervisor to bring the robot up again if the link is
    /// faulted. Returns whether the link is usable now (the Reset may go to the controller);
    /// when it is not, the Reset waits for the supervisor ([`RobotLink::poll`] clears the
    /// fault when the robot is back).
    pub fn reset(&mut self) -> bool {
        if self.fault.is_none() {
            return true;
        }
        if self.port.requests.try_send(Request::Reset).is_err() {
            tracing::warn!("robot supervisor queue full: Reset not forwarded");
        }
        false
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<RobotFault> {
        self.fault
    }

    /// Whether a connection is open again after a loss (Reset still needed).
    pub fn link_up(&self) -> bool {
        self.link_up
    }

    /// `robot_fault` as the controller gets it.
    pub fn robot_fault(&self) -> bool {
        self.fault.is_some() || self.driver.is_none()
    }

    /// The counters.
    pub fn stats(&self) -> RobotStats {
        self.stats
    }

    fn lose(&mut self, now: Instant, error: DriverError) {
        if self.fault.is_none() {
            self.fault = Some(RobotFault { error, at: now });
            self.stats.faults += 1;
        }
        self.link_up = false;
        let driver = self.driver.take();
        if let Err(e) = self.port.requests.try_send(Request::Lost(driver)) {
            // The supervisor is gone or its queue full: the driver is dropped here (the socket
            // closes); this happens once per fault.
            drop(e);
        }
    }

    fn take_reports(&mut self) {
        // Bounded: the supervisor sends a few reports per fault.
        for _ in 0..8 {
            match self.port.reports.try_recv() {
                Ok(Report::LinkUp) => self.link_up = true,
                Ok(Report::Ready(d)) => {
                    self.driver = Some(d);
                    self.link_up = true;
                    self.fault = None;
                    self.last_robot_us = None;
                    self.stats.reconnects += 1;
                }
                Ok(Report::Failed(_)) => self.link_up = false,
                Err(_) => return,
            }
        }
    }
}
