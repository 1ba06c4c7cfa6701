//! The Hold of docs/faults.md: zero velocity with the last safe setpoint for at most the hold
//! time, then Halt. [`HoldTimer`] is the one place that measures how long a Hold has lasted;
//! [`HoldCause`] remembers why this tick holds, which picks the halting event when the Hold
//! times out. Uses only `time` and the workflow's [`Event`].

use crate::time::{Duration, Instant};
use crate::workflow::Event;

/// Since when the controller has been holding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct HoldTimer {
    since: Option<Instant>,
}

impl HoldTimer {
    /// Not holding.
    pub(crate) const fn new() -> Self {
        Self { since: None }
    }

    /// Marks `now` as a Hold tick (the first one starts the timer); returns whether the Hold
    /// has now lasted longer than `limit`.
    pub(crate) fn hold(&mut self, now: Instant, limit: Duration) -> bool {
        let since = *self.since.get_or_insert(now);
        now.saturating_duration_since(since) > limit
    }

    /// A tick that did not hold ends the Hold.
    pub(crate) fn release(&mut self) {
        self.since = None;
    }
}

/// Why a tick holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct HoldCause {
    /// No usable joint sample.
    pub(crate) joints: bool,
    /// dt = 0, a backwards clock or an overrun (F9).
    pub(crate) timing: bool,
    /// No usable wrench, or no PTM pose in the automated states.
    pub(crate) sensor: bool,
}

impl HoldCause {
    /// Whether the tick holds.
    pub(crate) fn any(self) -> bool {
        self.joints || self.timing || self.sensor
    }

    /// The event that halts a Hold which lasted too long: stale joints are a robot fault, bad
    /// timing an overrun, anything else a sensor fault.
    pub(crate) fn event(self) -> Event {
        if self.joints {
            Event::RobotFault
        } else if self.timing {
            Event::Overrun
        } else {
            Event::SensorFault
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timer_runs_from_the_first_hold_tick_and_restarts_after_a_release() {
        let t = Instant::from_micros;
        let limit = Duration::from_millis(20);
        let mut h = HoldTimer::default();
        assert!(!h.hold(t(1_000), limit));
        assert!(!h.hold(t(21_000), limit)); // exactly the limit: still holding
        assert!(h.hold(t(21_001), limit));
        h.release();
        assert!(!h.hold(t(40_000), limit));
    }

    #[test]
    fn the_halting_event_follows_the_cause() {
        let c = |joints, timing, sensor| HoldCause {
            joints,
            timing,
            sensor,
        };
        assert!(!c(false, false, false).any());
        assert_eq!(c(true, true, true).event(), Event::RobotFault);
        assert_eq!(c(false, true, true).event(), Event::Overrun);
        assert_eq!(c(false, false, true).event(), Event::SensorFault);
    }
}
