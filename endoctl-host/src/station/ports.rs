//! What the station's tick needs from each device, called once per tick on the control thread
//! and never blocking: the robot link, the F/T sensor and the PTM acquisition board (which also
//! drives the handpiece motor). The library's drivers are wrapped by the types that implement
//! these ([`RobotLink`], [`FtInput`], the board's UDP link).

use endoctl::meca500::DOF;
use endoctl::ptm::STRINGS;
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample, WrenchSample};

use crate::ft::FtInput;
use crate::robot::{RobotInput, RobotLink};

/// The robot.
pub trait RobotPort {
    /// The newest joints and whether the link is faulted (F10).
    fn poll(&mut self, now: Instant) -> RobotInput;
    /// This tick's joint velocities, rad/s (nothing is sent while the link is faulted).
    fn command(&mut self, now: Instant, qd_rad_s: &[f64; DOF]);
    /// The operator's Reset: `true` if the link is usable and the Reset may go to the
    /// controller now; `false` if the robot must first be brought up again (the station keeps
    /// the Reset until `poll` reports no fault).
    fn reset(&mut self) -> bool;
}

/// The F/T sensor.
pub trait WrenchPort {
    /// This tick's reading (the last valid one with its old time when nothing new came).
    fn read(&mut self, now: Instant) -> Option<WrenchSample<f64>>;
}

/// The PTM acquisition board.
pub trait BoardPort {
    /// The newest valid string lengths (mm), stamped at receipt.
    fn strings(&mut self, now: Instant) -> Option<Sample<[f64; STRINGS]>>;
    /// Whether the board reports its emergency stop pressed.
    fn estop(&self) -> bool;
    /// This tick's handpiece command (never blocks; a failed send is counted by the port).
    fn handpiece(&mut self, now: Instant, command: &Handpiece<f64>);
}

impl RobotPort for RobotLink {
    fn poll(&mut self, now: Instant) -> RobotInput {
        RobotLink::poll(self, now)
    }
    fn command(&mut self, now: Instant, qd_rad_s: &[f64; DOF]) {
        RobotLink::command(self, now, qd_rad_s);
    }
    fn reset(&mut self) -> bool {
        RobotLink::reset(self)
    }
}

impl WrenchPort for FtInput {
    fn read(&mut self, now: Instant) -> Option<WrenchSample<f64>> {
        FtInput::read(self, now)
    }
}
