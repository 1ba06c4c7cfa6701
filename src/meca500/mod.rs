//! The Mecademic Meca500 R3 arm: kinematics (modified DH, geometric Jacobian, the twist → joint
//! velocity mapping of Eq. 1) and the text protocol codec, both `no_std`.
//!
//! Facts about the robot (DH table, joint limits, protocol codes) are collected in the project's
//! `meca500.md` specification; each file cites what it uses.

pub mod protocol;

pub use protocol::{Command, Message, MessageParser, Payload, RobotStatus};

#[cfg(feature = "std")]
pub mod driver;
#[cfg(feature = "std")]
pub mod sim;
