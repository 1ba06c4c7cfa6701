//! The board's motor watchdog, counted in control periods (docs/io-board.md, "The board's
//! duties", 2): the motor is turned off when no valid command has arrived for
//! [`WATCHDOG_PERIODS`] periods. Counting periods rather than microseconds keeps the rule
//! independent of the board's clock: the board's control-period interrupt calls
//! [`CommandWatchdog::end_period`] once per period, after the commands received in it.

use super::WATCHDOG_PERIODS;

/// Periods since the last valid command, and whether one ever came.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CommandWatchdog {
    /// Control periods ended since the last valid command (saturating).
    missed: u64,
    /// A valid command arrived in the current period.
    fed: bool,
    /// A valid command has arrived at least once.
    armed: bool,
}

impl CommandWatchdog {
    /// A watchdog that has seen no command: not tripped, and the motor not allowed to run (the
    /// host initiates).
    ///
    /// ```
    /// use endoctl::board::CommandWatchdog;
    /// let mut w = CommandWatchdog::new();
    /// assert!(!w.allows_motor() && !w.tripped());
    /// w.feed();
    /// w.end_period();
    /// assert!(w.allows_motor());
    /// ```
    pub const fn new() -> Self {
        Self {
            missed: 0,
            fed: false,
            armed: false,
        }
    }

    /// A valid command (decoded, sequence advanced) arrived in this period.
    pub fn feed(&mut self) {
        self.fed = true;
        self.armed = true;
    }

    /// Ends one control period: the count restarts if a command was fed in it, else it grows.
    /// Returns [`tripped`](Self::tripped).
    pub fn end_period(&mut self) -> bool {
        if core::mem::take(&mut self.fed) {
            self.missed = 0;
        } else {
            self.missed = self.missed.saturating_add(1);
        }
        self.tripped()
    }

    /// Whether the watchdog has turned the motor off: a command came once, and none in the last
    /// [`WATCHDOG_PERIODS`] periods (two missed periods are ridden through, the third is not).
    pub const fn tripped(&self) -> bool {
        self.armed && self.missed >= WATCHDOG_PERIODS
    }

    /// Whether the motor may run on the last command: one came, and the watchdog has not tripped.
    pub const fn allows_motor(&self) -> bool {
        self.armed && !self.tripped()
    }

    /// Control periods ended since the last valid command.
    pub const fn missed_periods(&self) -> u64 {
        self.missed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_on_the_third_missed_period() {
        let mut w = CommandWatchdog::new();
        assert!(!w.end_period(), "never armed: not tripped");
        assert!(!w.allows_motor());
        w.feed();
        assert!(!w.end_period());
        assert!(!w.end_period()); // 1 missed
        assert!(!w.end_period()); // 2 missed
        assert!(w.allows_motor());
        assert!(w.end_period()); // 3 missed
        assert!(!w.allows_motor());
        w.feed();
        assert!(!w.end_period());
        assert!(w.allows_motor());
    }
}
