//! The schedule: absolute deadlines on a fixed grid, and what happens when a tick overruns.
//!
//! Deadline `k` is `start + k·period`, computed from `k` every time, never `now + period`: a
//! loop that adds the period to the time it woke up drifts by its wake-up latency every tick
//! (a 60 µs latency at 500 Hz is 3 % slow, 108 ms a minute); the grid does not drift at all.
//!
//! ## The overrun policy: skip to the next deadline still ahead
//! A tick *overruns* when it finishes after the deadline of the tick that should follow it.
//! [`Periodic::wait_next`] then does not run the missed ticks back to back (a burst of ticks
//! `dt ≈ 0` apart would hand the controller commands that are stale the moment they are sent);
//! it skips every deadline that has already passed and waits for the first one at or after
//! `now`, so the loop stays on its grid. The overrun is counted once, the skipped deadlines are
//! counted one by one, and the tick that follows is flagged ([`TickTiming::overrun`],
//! [`TickTiming::missed`]). The controller sees the gap itself: it is handed the honest `now`
//! ([`TickTiming::woke_at`]), so its dt is the real one and its own overrun check (F9) applies.
//!
//! The price of this policy is up to one more period before the next command after an overrun;
//! running the latest missed tick at once instead would send it sooner but off the grid and
//! with a lateness of up to a period. On the grid, lateness stays what it is meant to measure:
//! how late the thread woke, not how long the previous tick ran.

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
    /// The previous tick overran: it finished after this grid's next deadline, so at least one
    /// deadline was skipped before this tick.
    pub overrun: bool,
    /// How many deadlines were skipped just before this tick (0 unless `overrun`).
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

    /// How many deadlines were skipped so far.
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// Waits for the next deadline still ahead of `clock.now()` (skipping and counting any that
    /// have passed) and returns its timing. O(1): the first deadline at or after `now` is found
    /// by division, not by stepping.
    pub fn wait_next<C: Clock + ?Sized>(&mut self, clock: &C) -> TickTiming {
        let now = clock.now();
        let mut index = self.next;
        if now > self.deadline(index) {
            // The smallest j with start + j·period >= now, never below `next`.
            let since_start = now.saturating_duration_since(self.start).as_micros();
            let period = self.period.as_micros();
            let first_ahead = since_start.div_ceil(period);
            index = first_ahead.max(index);
        }
        let missed = index.saturating_sub(self.next);
        if missed > 0 {
            self.overruns = self.overruns.saturating_add(1);
            self.missed = self.missed.saturating_add(missed);
        }
        let deadline = self.deadline(index);
        clock.sleep_until(deadline);
        let woke_at = clock.now();
        self.next = index.saturating_add(1);
        TickTiming {
            index,
            deadline,
            woke_at,
            lateness_us: woke_at.saturating_duration_since(deadline).as_micros(),
            overrun: missed > 0,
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
    fn a_long_tick_skips_to_the_next_deadline_ahead() {
        let clock = FakeClock::new(Instant::ZERO);
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let t0 = schedule.wait_next(&clock);
        assert_eq!(t0.index, 0);
        // Tick 0 takes 5 ms: deadlines 1 (2 ms) and 2 (4 ms) pass; the next is 3 (6 ms).
        clock.advance(Duration::from_micros(5_000));
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.deadline.as_micros()), (3, 6_000));
        assert!(t.overrun);
        assert_eq!(t.missed, 2);
        assert_eq!(t.lateness_us, 0);
        assert_eq!((schedule.overruns(), schedule.missed()), (1, 2));
        // Finishing exactly on the next deadline is on time.
        clock.advance(PERIOD);
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.overrun, t.missed), (4, false, 0));
        // Finishing 1 µs after it skips that one deadline.
        clock.advance(Duration::from_micros(2_001));
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.overrun, t.missed), (6, true, 1));
        assert_eq!(t.woke_at.as_micros(), 12_000);
        assert_eq!((schedule.overruns(), schedule.missed()), (2, 3));
    }

    #[test]
    fn late_wake_beyond_a_period_is_lateness_then_a_skip() {
        let clock = FakeClock::new(Instant::ZERO);
        let mut schedule = Periodic::new(Instant::ZERO, PERIOD).unwrap();
        let _ = schedule.wait_next(&clock);
        clock.set_wake_latency(Duration::from_micros(2_500));
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.lateness_us, t.overrun), (1, 2_500, false));
        clock.set_wake_latency(Duration::ZERO);
        let t = schedule.wait_next(&clock);
        assert_eq!((t.index, t.overrun, t.missed), (3, true, 1));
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
