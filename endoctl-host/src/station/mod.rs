//! The station's tick: the devices' newest data and the operator's command → [`Inputs`](endoctl::Inputs) →
//! [`Controller::step`](endoctl::Controller::step) → the robot, the handpiece and one
//! [`Status`] for everything slow. The devices are reached through the three ports ([`RobotPort`], [`WrenchPort`], [`BoardPort`])
//! (the real drivers implement them; tests use fakes), so the same tick runs a real station and
//! the digital twin.

mod ports;
mod prime;
mod status;
mod tick;

pub use ports::{BoardPort, RobotPort, WrenchPort};
pub use prime::PrimeError;
pub use status::Status;
pub use tick::{Station, StationStats};
