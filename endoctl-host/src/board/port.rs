//! The board as the station's [`BoardPort`]: the tick's strings, emergency stop and handpiece
//! command over [`UdpBoard`].

use endoctl::ptm::STRINGS;
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

use super::PtmSource;
use super::udp::UdpBoard;
use crate::station::BoardPort;

impl BoardPort for UdpBoard {
    fn strings(&mut self, now: Instant) -> Option<Sample<[f64; STRINGS]>> {
        self.poll(now)
    }

    /// The emergency-stop bit of the last fresh sample: latched while no fresh sample comes
    /// (the silence itself is the tracker's F1 to judge).
    fn estop(&self) -> bool {
        self.last_status().is_some_and(|s| s.estop())
    }

    fn handpiece(&mut self, now: Instant, command: &Handpiece<f64>) {
        // A failed send is counted in the stats; the board's watchdog covers the lost command.
        let _ = self.send(now, command);
    }
}
