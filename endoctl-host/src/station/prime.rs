//! Before the loop starts: every device must have delivered once (the last step of the bring-up
//! order, `docs/run-on-your-robot.md`). The board learns where to stream from the host's
//! commands, so motor-off commands go out while waiting.

use endoctl::time::Duration;
use endoctl::workflow::Handpiece;

use super::ports::{BoardPort, RobotPort, WrenchPort};
use super::tick::Station;
use crate::runtime::Clock;

/// The devices that had not delivered when [`Station::prime`] gave up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrimeError {
    /// No joints from the robot's feed.
    pub robot: bool,
    /// No F/T reading.
    pub ft: bool,
    /// No string sample from the board.
    pub board: bool,
    /// How long it waited, ms.
    pub waited_ms: u64,
}

impl core::fmt::Display for PrimeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "after {} ms no data from:", self.waited_ms)?;
        for (silent, name) in [
            (self.robot, "the robot's feed"),
            (self.ft, "the F/T sensor"),
            (self.board, "the PTM board"),
        ] {
            if silent {
                write!(f, " {name};")?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for PrimeError {}

impl<R: RobotPort, F: WrenchPort, B: BoardPort> Station<R, F, B> {
    /// Polls every device each millisecond (the handpiece commanded off) until each has
    /// delivered once, or `timeout`. The controller is not stepped.
    pub fn prime<C: Clock>(&mut self, clock: &C, timeout: Duration) -> Result<(), PrimeError> {
        let start = clock.now();
        let (mut robot, mut ft, mut board) = (false, false, false);
        let off = Handpiece::off();
        loop {
            let now = clock.now();
            let (r, f, b) = self.ports_mut();
            b.handpiece(now, &off);
            robot |= r.poll(now).joints.is_some();
            ft |= f.read(now).is_some();
            board |= b.strings(now).is_some();
            let waited = now.saturating_duration_since(start);
            if robot && ft && board {
                return Ok(());
            }
            if waited >= timeout {
                return Err(PrimeError {
                    robot: !robot,
                    ft: !ft,
                    board: !board,
                    waited_ms: waited.as_micros() / 1_000,
                });
            }
            clock.sleep_until(now.saturating_add(Duration::from_millis(1)));
        }
    }
}
