//! The board as the station's [`BoardPort`]: the tick's strings, emergency stop and handpiece
//! command over [`UdpBoard`] or [`SerialBoard`], whichever [`Board`] holds.

use endoctl::ptm::STRINGS;
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

use super::PtmSource;
use super::error::BoardLinkError;
use super::serial::SerialBoard;
use super::stats::BoardStats;
use super::udp::UdpBoard;
use crate::station::BoardPort;

/// Every board transport is the station's board: the strings of [`PtmSource::poll`], the
/// emergency-stop bit of the last fresh sample (latched while no fresh sample comes: the silence
/// itself is the tracker's F1 to judge), and the handpiece command sent without waiting.
impl<B: PtmSource> BoardPort for B {
    fn strings(&mut self, now: Instant) -> Option<Sample<[f64; STRINGS]>> {
        self.poll(now)
    }

    fn estop(&self) -> bool {
        self.last_status().is_some_and(|s| s.estop())
    }

    fn handpiece(&mut self, now: Instant, command: &Handpiece<f64>) {
        // A failed send is counted in the stats; the board's watchdog covers the lost command.
        let _ = self.send(now, command);
    }
}

/// The station's board on the transport its configuration names (`[devices.board]`: `addr` for
/// UDP, `serial` for a serial port).
#[derive(Debug)]
pub enum Board {
    /// Over UDP.
    Udp(UdpBoard),
    /// Over a serial port.
    Serial(SerialBoard),
}

impl PtmSource for Board {
    fn poll(&mut self, now: Instant) -> Option<Sample<[f64; STRINGS]>> {
        match self {
            Self::Udp(b) => b.poll(now),
            Self::Serial(b) => b.poll(now),
        }
    }

    fn send(&mut self, now: Instant, handpiece: &Handpiece<f64>) -> Result<(), BoardLinkError> {
        match self {
            Self::Udp(b) => b.send(now, handpiece),
            Self::Serial(b) => b.send(now, handpiece),
        }
    }

    fn stats(&self) -> BoardStats {
        match self {
            Self::Udp(b) => b.stats(),
            Self::Serial(b) => b.stats(),
        }
    }

    fn last_status(&self) -> Option<endoctl::board::BoardStatus> {
        match self {
            Self::Udp(b) => b.last_status(),
            Self::Serial(b) => b.last_status(),
        }
    }
}
