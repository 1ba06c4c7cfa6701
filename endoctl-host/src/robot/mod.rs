//! The Meca500 side of the station: the blocking [`bring_up`], the control thread's
//! non-blocking [`RobotLink`] (feed → joint sample, faults → `robot_fault`, F10), and the
//! [`Supervisor`] thread that reconnects and, on the operator's Reset, brings the robot up again.

mod bring_up;
mod link;
mod supervisor;

pub use bring_up::{bring_up, homed};
pub use link::{RobotFault, RobotInput, RobotLink, RobotStats};
pub use supervisor::{RECONNECT_EVERY, Report, Request, Supervisor, SupervisorPort};
