//! The loop's clock: where `now` comes from and how the control thread waits for a deadline.
//!
//! [`Clock`] is the one seam between the loop and real time. [`MonotonicClock`] reads the
//! operating system's monotonic clock (never the wall clock, which NTP can step) as integer
//! microseconds since the clock was built; [`FakeClock`] is time that moves only when a test says
//! so, which is what makes every timing test of the runtime deterministic.
//!
//! ## Sleeping to a deadline: sleep most of the way, spin the rest
//! `thread::sleep` on Linux is a `clock_nanosleep` that wakes *after* the requested span: the
//! kernel adds the timer slack (50 µs by default for a normal thread, none for a real-time one)
//! plus the scheduler's wake-up latency. [`MonotonicClock::sleep_until`] therefore sleeps until
//! `spin` before the deadline and busy-waits the last stretch on `std::hint::spin_loop`, reading
//! the clock until the deadline has come. `spin_loop` rather than `thread::yield_now`: under
//! `SCHED_OTHER` a yield can hand the core away for a whole time slice, which is the very
//! lateness the spin is there to avoid. The cost is CPU: a spin window `s` burns `s / period` of
//! one core (100 µs of 2 ms is 5 %). The default window, [`MonotonicClock::DEFAULT_SPIN`], comes
//! from measurements on the development machine: under `SCHED_FIFO` a plain sleep woke 15–18 µs
//! late at the median and 30–49 µs at p99; with a spin of 50 µs or more both were 0 µs in nearly
//! every run. 100 µs is twice the worst p99 overshoot seen. `docs/realtime.md` has the figures
//! and the example that reproduces them (`examples/loop_jitter.rs`).

use endoctl::time::{Duration, Instant};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A monotonic clock in integer microseconds, and a way to wait for an instant on it.
pub trait Clock {
    /// The current instant (µs since the clock's own origin). Never goes backwards on a real
    /// clock; a fake one may be set backwards to test the controller's F9 check.
    fn now(&self) -> Instant;

    /// Returns once `now() >= deadline` (at once if the deadline has passed). May return later
    /// than the deadline, never earlier.
    fn sleep_until(&self, deadline: Instant);
}

/// The operating system's monotonic clock, µs since the moment this value was built, with a
/// sleep that sleeps most of the way and spins the last [`spin`](Self::spin) to the deadline.
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock {
    origin: std::time::Instant,
    spin: Duration,
}

impl MonotonicClock {
    /// The default spin window before a deadline (µs): see the module docs and
    /// `docs/realtime.md` for the measurements behind it.
    pub const DEFAULT_SPIN: Duration = Duration::from_micros(100);

    /// A clock whose origin (0 µs) is now, with the default spin window.
    ///
    /// ```
    /// use endoctl_host::runtime::{Clock, MonotonicClock};
    /// let clock = MonotonicClock::new();
    /// let a = clock.now();
    /// assert!(clock.now() >= a);
    /// ```
    pub fn new() -> Self {
        Self::with_spin(Self::DEFAULT_SPIN)
    }

    /// A clock whose origin is now and which busy-waits the last `spin` before each deadline
    /// (`Duration::ZERO`: only sleep, the cheapest and least precise).
    ///
    /// ```
    /// use endoctl::time::Duration;
    /// use endoctl_host::runtime::{Clock, MonotonicClock};
    /// let clock = MonotonicClock::with_spin(Duration::ZERO);
    /// let deadline = clock.now().saturating_add(Duration::from_micros(500));
    /// clock.sleep_until(deadline);
    /// assert!(clock.now() >= deadline);
    /// ```
    pub fn with_spin(spin: Duration) -> Self {
        Self {
            origin: std::time::Instant::now(),
            spin,
        }
    }

    /// The same clock with its origin (0 µs) at `origin` instead of now: several threads (the
    /// station's control thread, the twin's world) then read one time base.
    ///
    /// ```
    /// use endoctl_host::runtime::{Clock, MonotonicClock};
    /// let epoch = std::time::Instant::now();
    /// let a = MonotonicClock::new().with_origin(epoch);
    /// let b = MonotonicClock::new().with_origin(epoch);
    /// let (ta, tb) = (a.now(), b.now());
    /// assert!(tb >= ta);
    /// ```
    pub fn with_origin(mut self, origin: std::time::Instant) -> Self {
        self.origin = origin;
        self
    }

    /// The busy-wait window before each deadline (µs).
    pub fn spin(&self) -> Duration {
        self.spin
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> Instant {
        // u128 µs fits u64 for 584,000 years of uptime; saturate rather than wrap all the same.
        let micros = u64::try_from(self.origin.elapsed().as_micros()).unwrap_or(u64::MAX);
        Instant::from_micros(micros)
    }

    fn sleep_until(&self, deadline: Instant) {
        loop {
            let now = self.now();
            let remaining = deadline.saturating_duration_since(now);
            if remaining == Duration::ZERO {
                return;
            }
            if remaining > self.spin {
                // A sleep can end early (a signal) or late: either way the loop reads the clock
                // again and decides afresh.
                let sleep = remaining.saturating_sub(self.spin);
                std::thread::sleep(std::time::Duration::from_micros(sleep.as_micros()));
            } else {
                while self.now() < deadline {
                    std::hint::spin_loop();
                }
                return;
            }
        }
    }
}

/// Time for tests: it moves only on [`advance`](Self::advance), [`set`](Self::set) or
/// [`sleep_until`](Clock::sleep_until) (which jumps to the deadline, plus the wake latency if one
/// is set). Clones share the same time, so a tick body can hold a clone and make the tick "take"
/// a given time.
#[derive(Clone, Debug, Default)]
pub struct FakeClock {
    shared: Arc<FakeTime>,
}

#[derive(Debug, Default)]
struct FakeTime {
    micros: AtomicU64,
    wake_latency_us: AtomicU64,
}

impl FakeClock {
    /// A fake clock reading `start`, with no wake latency.
    ///
    /// ```
    /// use endoctl::time::{Duration, Instant};
    /// use endoctl_host::runtime::{Clock, FakeClock};
    /// let clock = FakeClock::new(Instant::from_micros(10));
    /// clock.advance(Duration::from_micros(5));
    /// clock.sleep_until(Instant::from_micros(100));
    /// assert_eq!(clock.now(), Instant::from_micros(100));
    /// ```
    pub fn new(start: Instant) -> Self {
        let clock = Self::default();
        clock.set(start);
        clock
    }

    /// Moves time forward by `d` (saturating at the largest instant).
    pub fn advance(&self, d: Duration) {
        let _ = self
            .shared
            .micros
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |t| {
                Some(t.saturating_add(d.as_micros()))
            });
    }

    /// Sets the time to `t`, backwards too (to test what a caller does with a bad clock).
    pub fn set(&self, t: Instant) {
        self.shared.micros.store(t.as_micros(), Ordering::SeqCst);
    }

    /// From now on every [`sleep_until`](Clock::sleep_until) wakes `latency` after its deadline,
    /// like a real sleep that overshoots.
    pub fn set_wake_latency(&self, latency: Duration) {
        self.shared
            .wake_latency_us
            .store(latency.as_micros(), Ordering::SeqCst);
    }
}

impl Clock for FakeClock {
    fn now(&self) -> Instant {
        Instant::from_micros(self.shared.micros.load(Ordering::SeqCst))
    }

    fn sleep_until(&self, deadline: Instant) {
        if self.now() >= deadline {
            return;
        }
        let latency = Duration::from_micros(self.shared.wake_latency_us.load(Ordering::SeqCst));
        self.set(deadline.saturating_add(latency));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fake_clock_moves_only_when_told() {
        let clock = FakeClock::new(Instant::from_micros(1_000));
        assert_eq!(clock.now(), Instant::from_micros(1_000));
        assert_eq!(clock.now(), Instant::from_micros(1_000));
        clock.advance(Duration::from_micros(250));
        assert_eq!(clock.now(), Instant::from_micros(1_250));
        // A deadline in the past does not move time.
        clock.sleep_until(Instant::from_micros(1_000));
        assert_eq!(clock.now(), Instant::from_micros(1_250));
        clock.sleep_until(Instant::from_micros(3_000));
        assert_eq!(clock.now(), Instant::from_micros(3_000));
        clock.set(Instant::from_micros(5));
        assert_eq!(clock.now(), Instant::from_micros(5));
    }

    #[test]
    fn fake_clock_clones_share_time_and_latency_applies() {
        let clock = FakeClock::new(Instant::ZERO);
        let handle = clock.clone();
        handle.advance(Duration::from_micros(7));
        assert_eq!(clock.now(), Instant::from_micros(7));
        clock.set_wake_latency(Duration::from_micros(30));
        clock.sleep_until(Instant::from_micros(2_000));
        assert_eq!(handle.now(), Instant::from_micros(2_030));
    }

    #[test]
    fn fake_clock_saturates() {
        let clock = FakeClock::new(Instant::from_micros(u64::MAX - 1));
        clock.advance(Duration::from_micros(10));
        assert_eq!(clock.now(), Instant::from_micros(u64::MAX));
    }

    #[test]
    fn monotonic_clock_never_returns_before_the_deadline() {
        // No assertion on how late: only the contract "never early", on the clock's own reading.
        for spin in [Duration::ZERO, Duration::from_micros(100)] {
            let clock = MonotonicClock::with_spin(spin);
            assert_eq!(clock.spin(), spin);
            let mut previous = clock.now();
            for step in [0_u64, 1, 50, 300, 1_200] {
                let deadline = clock.now().saturating_add(Duration::from_micros(step));
                clock.sleep_until(deadline);
                let now = clock.now();
                assert!(now >= deadline);
                assert!(now >= previous);
                previous = now;
            }
        }
    }
}
