//! The runner: one periodic loop that owns the schedule and the lateness record and calls the
//! station's tick body once per period with an honest `now`.
//!
//! Each turn of [`run_loop`] is, in order: stop if asked to; wait for the next deadline
//! ([`Periodic::wait_next`], which skips and counts deadlines an overrun has missed); stop if
//! asked to while waiting; record the tick's lateness; call the body with the tick's
//! [`TickTiming`] (its `woke_at` is the clock's reading on waking, the `now` to hand
//! `Controller::step`); stop if the body says so or the tick budget is spent. The runner itself
//! does not allocate, lock or do I/O; whatever the body does is the body's business (the
//! station's body pushes telemetry into [`queue`](super::queue) and never waits).
//!
//! A stop flag set from another thread ends the loop within one period: the flag is read
//! before each wait and again on waking, so the longest it can go unseen is one sleep. Setting
//! it from the tick body ends the loop before the next wait.

use super::clock::Clock;
use super::deadline::{Periodic, ScheduleError, TickTiming};
use super::lateness::{Lateness, LatenessReport};
use endoctl::time::Duration;
use std::sync::atomic::{AtomicBool, Ordering};

/// What the tick body asks of the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopControl {
    /// Run the next tick on schedule.
    Continue,
    /// End the loop now (the report counts this tick).
    Stop,
}

/// When the loop ends, besides the body returning [`LoopControl::Stop`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Until<'a> {
    max_ticks: Option<u64>,
    stop: Option<&'a AtomicBool>,
}

impl<'a> Until<'a> {
    /// Only when the body says [`LoopControl::Stop`].
    ///
    /// ```
    /// use endoctl_host::runtime::Until;
    /// let until = Until::body_stops();
    /// assert_eq!(until.max_ticks(), None);
    /// ```
    pub const fn body_stops() -> Self {
        Self {
            max_ticks: None,
            stop: None,
        }
    }

    /// After `ticks` ticks (0: none at all).
    ///
    /// ```
    /// use endoctl_host::runtime::Until;
    /// assert_eq!(Until::ticks(5_000).max_ticks(), Some(5_000));
    /// ```
    pub const fn ticks(ticks: u64) -> Self {
        Self {
            max_ticks: Some(ticks),
            stop: None,
        }
    }

    /// When `stop` reads `true` (set by any thread; read with `Acquire`).
    ///
    /// ```
    /// use std::sync::atomic::AtomicBool;
    /// use endoctl_host::runtime::Until;
    /// let stop = AtomicBool::new(false);
    /// let until = Until::flag(&stop).and_ticks(100);
    /// assert_eq!(until.max_ticks(), Some(100));
    /// ```
    pub const fn flag(stop: &'a AtomicBool) -> Self {
        Self {
            max_ticks: None,
            stop: Some(stop),
        }
    }

    /// The same, and also after `ticks` ticks.
    pub const fn and_ticks(self, ticks: u64) -> Self {
        Self {
            max_ticks: Some(ticks),
            stop: self.stop,
        }
    }

    /// The tick budget, if any.
    pub const fn max_ticks(&self) -> Option<u64> {
        self.max_ticks
    }

    fn stop_requested(&self) -> bool {
        self.stop.is_some_and(|flag| flag.load(Ordering::Acquire))
    }
}

/// Runs `tick` once per `period` on absolute deadlines starting at `clock.now()`, until `until`
/// or the body says stop, and returns the loop's lateness report. Fails only for a zero period.
///
/// ```
/// use endoctl::time::{Duration, Instant};
/// use endoctl_host::runtime::{run_loop, FakeClock, LoopControl, Until};
/// let clock = FakeClock::new(Instant::ZERO);
/// let mut nows = Vec::new();
/// let report = run_loop(&clock, Duration::from_micros(2_000), Until::ticks(3), |t| {
///     nows.push(t.woke_at.as_micros());
///     LoopControl::Continue
/// })?;
/// assert_eq!(nows, [0, 2_000, 4_000]);
/// assert_eq!(report.ticks, 3);
/// # Ok::<(), endoctl_host::runtime::ScheduleError>(())
/// ```
pub fn run_loop<C, F>(
    clock: &C,
    period: Duration,
    until: Until<'_>,
    mut tick: F,
) -> Result<LatenessReport, ScheduleError>
where
    C: Clock + ?Sized,
    F: FnMut(&TickTiming) -> LoopControl,
{
    let mut schedule = Periodic::new(clock.now(), period)?;
    let mut stats = Lateness::new();
    loop {
        if until.max_ticks.is_some_and(|max| stats.ticks() >= max) || until.stop_requested() {
            break;
        }
        let timing = schedule.wait_next(clock);
        if until.stop_requested() {
            break;
        }
        stats.record(&timing);
        if tick(&timing) == LoopControl::Stop {
            break;
        }
    }
    Ok(stats.report())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::clock::FakeClock;
    use endoctl::time::Instant;

    const PERIOD: Duration = Duration::from_micros(2_000);

    #[test]
    fn a_thousand_ticks_sit_exactly_on_the_grid() {
        let start = Instant::from_micros(123_456);
        let clock = FakeClock::new(start);
        clock.set_wake_latency(Duration::from_micros(40));
        let work = clock.clone();
        let mut seen = Vec::new();
        let report = run_loop(&clock, PERIOD, Until::ticks(1_000), |t| {
            seen.push(*t);
            // Every tick body takes 300 µs.
            work.advance(Duration::from_micros(300));
            LoopControl::Continue
        })
        .unwrap();
        assert_eq!(seen.len(), 1_000);
        for (k, t) in seen.iter().enumerate() {
            let k = k as u64;
            assert_eq!(t.index, k);
            assert_eq!(t.deadline.as_micros(), 123_456 + k * 2_000);
            let latency = if k == 0 { 0 } else { 40 };
            assert_eq!(t.woke_at.as_micros(), t.deadline.as_micros() + latency);
        }
        assert_eq!(report.ticks, 1_000);
        assert_eq!((report.overruns, report.missed), (0, 0));
        assert_eq!((report.p50_us, report.p99_us, report.max_us), (40, 40, 40));
    }

    #[test]
    fn five_millisecond_ticks_overrun_and_run_at_the_bodys_pace() {
        let clock = FakeClock::new(Instant::ZERO);
        let work = clock.clone();
        let mut seen = Vec::new();
        let report = run_loop(&clock, PERIOD, Until::ticks(10), |t| {
            seen.push(*t);
            work.advance(Duration::from_micros(5_000));
            LoopControl::Continue
        })
        .unwrap();
        // Each tick ends 5 ms after it started, past the next deadline: the latest due tick runs
        // at once, so ticks start every 5 ms, each on the latest 2 ms grid point before it.
        for (k, t) in seen.iter().enumerate() {
            let k = k as u64;
            assert_eq!(t.woke_at.as_micros(), k * 5_000);
            assert_eq!(t.index, k * 5_000 / 2_000);
            assert_eq!(t.lateness_us, k * 5_000 % 2_000);
            assert_eq!(t.overrun, k > 0);
        }
        assert_eq!(report.ticks, 10);
        assert_eq!(report.overruns, 9);
        // Ticks got indices 0, 2, 5, 7, 10, 12, 15, 17, 20, 22: 13 deadlines without a tick.
        assert_eq!(report.missed, 13);
        // Lateness alternates 0 and 1,000 µs: the nearest-rank median is the fifth of ten, 0.
        assert_eq!(
            (report.p50_us, report.p99_us, report.max_us),
            (0, 1_000, 1_000)
        );
    }

    #[test]
    fn one_slow_tick_among_fast_ones() {
        let clock = FakeClock::new(Instant::ZERO);
        let work = clock.clone();
        let mut indices = Vec::new();
        let report = run_loop(&clock, PERIOD, Until::ticks(6), |t| {
            indices.push((t.index, t.overrun, t.missed, t.lateness_us));
            let busy = if t.index == 2 { 4_500 } else { 100 };
            work.advance(Duration::from_micros(busy));
            LoopControl::Continue
        })
        .unwrap();
        assert_eq!(
            indices,
            [
                (0, false, 0, 0),
                (1, false, 0, 0),
                (2, false, 0, 0),
                (4, true, 1, 500),
                (5, false, 0, 0),
                (6, false, 0, 0)
            ]
        );
        assert_eq!((report.overruns, report.missed), (1, 1));
    }

    #[test]
    fn a_stop_flag_ends_the_loop_within_one_period() {
        let clock = FakeClock::new(Instant::ZERO);
        let stop = AtomicBool::new(false);
        let mut count = 0_u64;
        let report = run_loop(&clock, PERIOD, Until::flag(&stop), |t| {
            count += 1;
            if t.index == 10 {
                stop.store(true, Ordering::Release);
            }
            LoopControl::Continue
        })
        .unwrap();
        assert_eq!((count, report.ticks), (11, 11));
        // Ended at tick 10's wake-up: no further sleep.
        assert_eq!(clock.now().as_micros(), 20_000);

        // A flag raised by another thread while the loop sleeps: modelled by a clock whose
        // sleep raises it. The loop must not run the tick it woke for.
        struct RaisingClock<'a> {
            inner: FakeClock,
            stop: &'a AtomicBool,
            raise_at: Instant,
        }
        impl Clock for RaisingClock<'_> {
            fn now(&self) -> Instant {
                self.inner.now()
            }
            fn sleep_until(&self, deadline: Instant) {
                if deadline >= self.raise_at {
                    self.stop.store(true, Ordering::Release);
                }
                self.inner.sleep_until(deadline);
            }
        }
        let stop = AtomicBool::new(false);
        let clock = RaisingClock {
            inner: FakeClock::new(Instant::ZERO),
            stop: &stop,
            raise_at: Instant::from_micros(6_000),
        };
        let report = run_loop(&clock, PERIOD, Until::flag(&stop), |_| {
            LoopControl::Continue
        })
        .unwrap();
        assert_eq!(report.ticks, 3);
        assert_eq!(clock.now().as_micros(), 6_000);
    }

    #[test]
    fn stopping_before_starting_and_by_the_body() {
        let clock = FakeClock::new(Instant::ZERO);
        let stop = AtomicBool::new(true);
        let mut called = false;
        let report = run_loop(&clock, PERIOD, Until::flag(&stop).and_ticks(5), |_| {
            called = true;
            LoopControl::Continue
        })
        .unwrap();
        assert!(!called);
        assert_eq!(report, LatenessReport::default());

        let report = run_loop(&clock, PERIOD, Until::body_stops(), |t| {
            if t.index == 4 {
                LoopControl::Stop
            } else {
                LoopControl::Continue
            }
        })
        .unwrap();
        assert_eq!(report.ticks, 5);
        let report = run_loop(&clock, PERIOD, Until::ticks(0), |_| LoopControl::Continue).unwrap();
        assert_eq!(report.ticks, 0);
        assert_eq!(
            run_loop(&clock, Duration::ZERO, Until::ticks(1), |_| {
                LoopControl::Continue
            }),
            Err(ScheduleError::ZeroPeriod)
        );
    }

    #[test]
    fn a_real_clock_loop_ends_when_another_thread_raises_the_flag() {
        // Asserts only that the loop ends and ran; never how long anything took.
        let stop = AtomicBool::new(false);
        let report = std::thread::scope(|s| {
            let runner = s.spawn(|| {
                let clock = crate::runtime::clock::MonotonicClock::new();
                run_loop(&clock, PERIOD, Until::flag(&stop), |_| {
                    LoopControl::Continue
                })
            });
            std::thread::sleep(std::time::Duration::from_millis(20));
            stop.store(true, Ordering::Release);
            runner.join().unwrap()
        })
        .unwrap();
        assert!(report.ticks >= 1);
    }
}
