//! The schedule: absolute deadlines on a fixed grid, and what happens when a tick overruns.
//!
//! Deadline `k` is `start + k·period`, computed from `k` every time, never `now + period`: a
//! loop that adds the period to the time it woke up drifts by its wake-up latency every tick
//! (a 60 µs latency at 500 Hz is 3 % slow, 108 ms a minute); the grid does not drift at all.
//!
//! ## The overrun policy: run the latest due tick at once, then back on the grid
//! A tick *overruns* when it finishes after the deadline of the tick that should follow it.
//! [`Periodic::wait_next`] then neither sleeps nor replays the missed ticks back to back (a burst
//! of ticks `dt ≈ 0` apart would hand the controller commands that are stale the moment they are
//! sent): it runs at once the tick of the *latest deadline that has passed*, counts the overrun
//! once and every deadline left without a tick ([`TickTiming::missed`]), and the tick after that
//! is on the grid again. A tick that ends 1 µs past the next deadline thus costs 1 µs of
//! lateness, not a period; a 5 ms tick at 2 ms runs the loop back to back at the body's pace,
//! each tick as late as the previous one made it. The controller sees the gap itself: it is
//! handed the honest `now` ([`TickTiming::woke_at`]), so its dt is the real one and its own
//! overrun check (F9) applies.
//!
//! (The first version skipped to the next deadline *ahead* instead. On the real clock it counted
//! an overrun on every start, because `now` is a few µs past deadline 0 when the first wait
//! begins, and it turned any overshoot, however small, into a lost period. The first tick after
//! building the schedule is never an overrun: there is no previous tick.)
//!
//! Lateness (`woke_at − deadline`) therefore measures how late a tick started, whether the
//! thread woke late or the previous tick ran long; it is always below one period plus the wake
//! latency.

use super::clock::Clock;
use endoctl::time::{Duration, Instant};

/// Why a schedule could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScheduleError {
    /// The period was zero µs.
    ZeroPeriod,
}

impl core::fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ZeroPeriod => write!(f, "the loop period is 0 µs; it must be at least 1 µs"),
        }
    }
}

impl core::error::Error for ScheduleError {}

/// When one tick was due and when its thread actually woke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickTiming {
    /// The tick's place on the grid: `deadline = start + index·period`. Skipped deadlines leave
    /// gaps in the indices.
    pub index: u64,
    /// When the tick was due (µs, the clock's time base).
    pub deadline: Instant,
    /// The clock's reading when the wait returned: the honest `now` to hand the controller (µs).
    pub woke_at: Instant,
    /// `woke_at − deadline` (µs), 0 if the clock read earlier than the deadline (a fake clock
    /// set backwards).
    pub lateness_us: u64,
    /// The previous tick overran: it finished after the deadline that followed it, so this tick
    /// started at once, late (never set on the first tick).
    pub overrun: bool,
    /// How many deadlines were left without a tick just before this one.
    pub missed: u64,
}

/// A periodic schedule on absolute deadlines `start + k·period` (see the module docs for the
/// overrun policy).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Periodic {
    start: Instant,
    period: Duration,
    next: u64,
    overruns: u64,
    missed: u64,
}

impl Periodic {
    /// A schedule whose first deadline (index 0) is `start` and which then fires every `period`.
    /// Fails for a zero period.
    ///
    /// ```
    /// use endoctl::time::{Duration, Instant};
    /// use endoctl_host::runtime::{FakeClock, Periodic};
    /// let clock = FakeClock::new(Instant::ZERO);
    /// let mut schedule = Periodic::new(Instant::ZERO, Duration::from_micros(2_000))?;
    /// assert_eq!(schedule.wait_next(&clock).deadline, Instant::ZERO);
    /// assert_eq!(schedule.wait_next(&clock).deadline, Instant::from_micros(2_000));
    /// # Ok::<(), endoctl_host::runtime::ScheduleError>(())
    /// ```
    pub fn new(start: Instant, period: Duration) -> Result<Self, ScheduleError> {
        if period == Duration::ZERO {
            return Err(ScheduleError::ZeroPeriod);
        }
        Ok(Self {
            start,
            period,
            next: 0,
            overruns: 0,
            missed: 0,
        })
    }

    /// The period (µs).
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Deadline 0 (µs).
    pub fn start(&self) -> Instant {
        self.start
    }

    /// Deadline `index`: `start + index·period`, clamped at the largest instant (585,000 years
    /// out).
    pub fn deadline(&self, index: u64) -> Instant {
        let offset = self.period.checked_mul(index).unwrap_or(Duration::MAX);
        self.start.saturating_add(offset)
    }

    /// The index of the next deadline [`wait_next`](Self::wait_next) will consider.
    pub fn next_index(&self) -> u64 {
        self.next
    }

    /// How many ticks overran so far (one per overrun, however many deadlines it cost).
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// How many deadlines were left without a tick so far.
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// Waits for the next deadline and returns its timing; if that deadline has already passed,
    /// returns at once with the latest passed deadline instead, counting the overrun and the
    /// deadlines skipped (module docs). O(1): the deadline is found by division, not by stepping.
    pub fn wait_next<C: Clock + ?Sized>(&mut self, clock: &C) -> TickTiming {
        let now = clock.now();
        let (index, overrun) = if now > self.deadline(self.next) {
            // The largest j with start + j·period <= now, never below `next`.
            let since_start = now.saturating_duration_since(self.start).as_micros();
            let latest_due = since_start / self.period.as_micros();
            (latest_due.max(self.next), self.next > 0)
        } else {
            (self.next, false)
        };
        let missed = index.saturating_sub(self.next);
        if overrun {
            self.overruns = self.overruns.saturating_add(1);
        }
        self.missed = self.missed.saturating_add(missed);
        let deadline = self.deadline(index);
        clock.sleep_until(deadline);
        let woke_at = clock.now();
        self.next = index.saturating_add(1);
        TickTiming {
            index,
            deadline,
            woke_at,
            lateness_us: woke_at.saturating_duration_since(deadline).as_micros(),
            overrun,
            missed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::clock::FakeClock;

    const PERIOD: Duration = Duration::from_micros(2_000);

    #[test]
    fn zero_period_is_refused() {
        assert_eq!(
            Periodic::new(Instant::ZERO, Duration::ZERO),
            Err(ScheduleError::ZeroPeriod)
        );
        assert!(ScheduleError::ZeroPeriod.to_string().contains("0 µs"));
    }

    #[test]
    fn deadlines_sit_on_the_grid_despite_wake_latency() {
        let start = Instant::from_micros(500);
        let clock = FakeClock::new(start);
        clock.set_wake_latency(Duration::from_micros(137));
        let mut schedule = Periodic::new(start, PERIOD).unwrap();
        for k in 0..1_000_u64 {
            let t = schedule.wait_next(&clock);
            assert_eq!(t.index, k);
            assert_eq!(t.deadline.as_micros(), 500 + k * 2_000);
            // The first deadline is now: no sleep, no latency.
            let expected = if k == 0 { 0 } else { 137 };
            assert_eq!(t.lateness_us, expected);
            assert_eq!(t.woke_at.as_micros(), t.deadline.as_micros() + expected);
            assert!(!t.overrun);
        }
        assert_eq!(schedule.overruns(), 0);
        assert_eq!(schedule.missed(), 0);
    }

    #[test]
    fn a_long_tick_runs_the_latest_due_tick_at_once() {
        let clock = FakeClock::new(Instant::ZERO);
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let t0 = schedule.wait_next(&clock);
        assert_eq!(t0.index, 0);
        // Tick 0 takes 5 ms: deadlines 1 (2 ms) and 2 (4 ms) pass; 2 is run at once, 1 is missed.
        clock.advance(Duration::from_micros(5_000));
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.deadline.as_micros()), (2, 4_000));
        assert_eq!(t.woke_at.as_micros(), 5_000);
        assert!(t.overrun);
        assert_eq!(t.missed, 1);
        assert_eq!(t.lateness_us, 1_000);
        assert_eq!((schedule.overruns(), schedule.missed()), (1, 1));
        // Back on the grid: the next tick waits for deadline 3.
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.woke_at.as_micros(), t.overrun),
            (3, 6_000, false)
        );
        // Finishing exactly on the next deadline is on time.
        clock.advance(PERIOD);
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.overrun, t.missed, t.lateness_us),
            (4, false, 0, 0)
        );
        // Finishing 1 µs after it is an overrun that costs 1 µs, not a period.
        clock.advance(Duration::from_micros(2_001));
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.overrun, t.missed, t.lateness_us),
            (5, true, 0, 1)
        );
        assert_eq!(t.woke_at.as_micros(), 10_001);
        assert_eq!((schedule.overruns(), schedule.missed()), (2, 1));
    }

    #[test]
    fn the_first_tick_is_never_an_overrun() {
        // The clock has moved a few µs between building the schedule and the first wait.
        let clock = FakeClock::new(Instant::from_micros(7));
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.lateness_us, t.overrun, t.missed),
            (0, 7, false, 0)
        );
        // A schedule started long ago: its passed deadlines are missed, still no overrun.
        let clock = FakeClock::new(Instant::from_micros(7_500));
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.lateness_us, t.overrun, t.missed),
            (3, 1_500, false, 3)
        );
        assert_eq!((schedule.overruns(), schedule.missed()), (0, 3));
    }

    #[test]
    fn late_wake_beyond_a_period_is_lateness_then_an_overrun() {
        let clock = FakeClock::new(Instant::ZERO);
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let _ = schedule.wait_next(&clock);
        clock.set_wake_latency(Duration::from_micros(2_500));
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.lateness_us, t.overrun), (1, 2_500, false));
        clock.set_wake_latency(Duration::ZERO);
        // Tick 1 ended (4.5 ms) after deadline 2 (4 ms): that one runs at once.
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.overrun, t.missed, t.lateness_us),
            (2, true, 0, 500)
        );
    }

    #[test]
    fn a_clock_behind_the_start_waits_and_a_backwards_clock_does_not_rewind() {
        let clock = FakeClock::new(Instant::ZERO);
        let mut schedule = Periodic::new(Instant::from_micros(10_000), PERIOD).unwrap();
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.woke_at.as_micros()), (0, 10_000));
        clock.set(Instant::from_micros(3_000));
        // The fake sleep jumps to deadline 1; the grid index never goes back.
        let t = schedule.wait_next(&clock);
        assert_eq!(
            (t.index, t.woke_at.as_micros(), t.overrun),
            (1, 12_000, false)
        );
    }

    #[test]
    fn far_future_deadlines_saturate() {
        let schedule = Periodic::new(Instant::from_micros(5), Duration::MAX).unwrap();
        assert_eq!(schedule.deadline(2), Instant::from_micros(u64::MAX));
        assert_eq!(schedule.period(), Duration::MAX);
        assert_eq!(schedule.start(), Instant::from_micros(5));
        assert_eq!(schedule.next_index(), 0);
    }
}
