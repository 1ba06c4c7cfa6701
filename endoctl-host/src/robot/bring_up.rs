//! The Meca500 bring-up, blocking (seconds at worst): connect, clear what an earlier session
//! left (`ResetError`, `ResumeMotion`), activate, home. It runs before the control loop starts
//! and later on the [supervisor](super::supervisor)'s thread, never on the control thread.
//!
//! `ResetError` and `ResumeMotion` are operator actions (the driver never calls them itself):
//! the station calls this function at start-up, when the operator starts the station, and after
//! a loss only when the operator sends Reset (`docs/run-on-your-robot.md`). Homing a robot that
//! is already homed does not move it (`[2003]`).

use std::net::SocketAddr;

use endoctl::host::drivers::meca500::{Connected, DriverConfig, DriverError, Homed, Meca500};

/// Connects to `addr` and brings the robot up to [`Homed`].
///
/// ```
/// use endoctl::host::drivers::meca500::DriverConfig;
/// use endoctl::host::meca500_sim::{SimConfig, Simulator};
/// let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?))?;
/// let robot = endoctl_host::robot::bring_up(sim.local_addr(), DriverConfig::default())?;
/// assert!(!robot.is_faulted());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn bring_up(addr: SocketAddr, config: DriverConfig) -> Result<Meca500<Homed>, DriverError> {
    let robot = Meca500::connect(addr, config)?;
    homed(robot)
}

/// Brings an open connection up to [`Homed`] (the second half of [`bring_up`]).
pub fn homed(mut robot: Meca500<Connected>) -> Result<Meca500<Homed>, DriverError> {
    robot.reset_error()?;
    robot.resume_motion()?;
    robot.activate()?.home()
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::host::meca500_sim::{Injection, SimConfig, Simulator};
    use std::time::Duration;

    fn sim() -> endoctl::host::meca500_sim::SimHandle {
        Simulator::start(SimConfig::new("127.0.0.1:0".parse().unwrap())).unwrap()
    }

    /// Polls until the driver latches a fault (1 s at most).
    fn latched(robot: &mut Meca500<Homed>) -> Option<DriverError> {
        for _ in 0..200 {
            if let Err(e) = robot.poll() {
                return Some(e);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        None
    }

    #[test]
    fn a_fresh_robot_comes_up_homed() {
        let sim = sim();
        let robot = bring_up(sim.local_addr(), DriverConfig::default()).unwrap();
        assert!(robot.status().is_some_and(|s| s.activated && s.homed));
    }

    #[test]
    fn f10_a_robot_in_motion_error_comes_up_again_after_a_new_bring_up() {
        let sim = sim();
        let mut robot = bring_up(sim.local_addr(), DriverConfig::default()).unwrap();
        robot
            .move_joints_vel(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        sim.inject(Injection::MotionError);
        let latched = latched(&mut robot);
        assert_eq!(latched, Some(DriverError::MotionError));
        drop(robot);
        let mut again = bring_up(sim.local_addr(), DriverConfig::default()).unwrap();
        again
            .move_joints_vel(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(sim.robot().error_code(), None);
    }

    #[test]
    fn f10_a_dropped_connection_comes_up_again_and_is_not_paused() {
        let sim = sim();
        let mut robot = bring_up(sim.local_addr(), DriverConfig::default()).unwrap();
        robot
            .move_joints_vel(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        sim.inject(Injection::DropConnection);
        let latched = latched(&mut robot);
        assert_eq!(latched, Some(DriverError::Closed));
        drop(robot);
        // The simulator accepts the next client once it has seen the old one go.
        let mut again = None;
        for _ in 0..100 {
            match bring_up(sim.local_addr(), DriverConfig::default()) {
                Ok(r) => {
                    again = Some(r);
                    break;
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        let mut again = again.unwrap();
        again
            .move_joints_vel(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        assert!(!sim.robot().status().paused);
    }
}
