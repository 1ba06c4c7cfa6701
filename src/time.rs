//! Monotonic time as integer microseconds, layer 1: this module owns [`Instant`] and
//! [`Duration`] and their overflow-explicit arithmetic, and uses nothing of the crate but the
//! `num` helpers (to turn a duration into seconds of the scalar type).
//!
//! The caller passes time in (smoltcp's shape): blocks never read a clock. [`Instant`] is a
//! point on the application's monotonic clock and [`Duration`] a span, both `u64` microseconds,
//! so the tick path never accumulates floating-point drift. Arithmetic is explicit about overflow:
//! `checked_*` returns `None`, `saturating_*` clamps and `wrapping_*` wraps; there are no
//! operators that could panic.

/// A point on the application's monotonic clock, in microseconds since an arbitrary epoch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Instant {
    micros: u64,
}

/// A span of time in microseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Duration {
    micros: u64,
}

impl Instant {
    /// The epoch of the clock (0 µs).
    pub const ZERO: Self = Self { micros: 0 };

    /// An instant `micros` microseconds after the epoch.
    ///
    /// ```
    /// use endoctl::time::Instant;
    /// let t = Instant::from_micros(2_000);
    /// assert_eq!(t.as_micros(), 2_000);
    /// ```
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// An instant `millis` milliseconds after the epoch, saturating at `u64::MAX` µs.
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// Microseconds since the epoch.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// `self + d`, or `None` on overflow.
    pub const fn checked_add(self, d: Duration) -> Option<Self> {
        match self.micros.checked_add(d.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self - d`, or `None` before the epoch.
    pub const fn checked_sub(self, d: Duration) -> Option<Self> {
        match self.micros.checked_sub(d.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self + d` modulo 2⁶⁴ µs (for free-running hardware counters).
    pub const fn wrapping_add(self, d: Duration) -> Self {
        Self {
            micros: self.micros.wrapping_add(d.micros),
        }
    }

    /// `self + d`, clamped at the largest instant.
    pub const fn saturating_add(self, d: Duration) -> Self {
        Self {
            micros: self.micros.saturating_add(d.micros),
        }
    }

    /// The time from `earlier` to `self`, or `None` if `earlier` is later than `self`
    /// (a clock that went backwards: fault F9).
    ///
    /// ```
    /// use endoctl::time::{Duration, Instant};
    /// let a = Instant::from_micros(1_000);
    /// let b = Instant::from_micros(3_000);
    /// assert_eq!(b.checked_duration_since(a), Some(Duration::from_micros(2_000)));
    /// assert_eq!(a.checked_duration_since(b), None);
    /// ```
    pub const fn checked_duration_since(self, earlier: Self) -> Option<Duration> {
        match self.micros.checked_sub(earlier.micros) {
            Some(micros) => Some(Duration { micros }),
            None => None,
        }
    }

    /// The time from `earlier` to `self`, zero if `earlier` is later.
    pub const fn saturating_duration_since(self, earlier: Self) -> Duration {
        Duration {
            micros: self.micros.saturating_sub(earlier.micros),
        }
    }

    /// The time from `earlier` to `self` modulo 2⁶⁴ µs (for wrapping hardware counters).
    pub const fn wrapping_duration_since(self, earlier: Self) -> Duration {
        Duration {
            micros: self.micros.wrapping_sub(earlier.micros),
        }
    }
}

impl Duration {
    /// No time.
    pub const ZERO: Self = Self { micros: 0 };
    /// The longest representable span.
    pub const MAX: Self = Self { micros: u64::MAX };

    /// A span of `micros` microseconds.
    ///
    /// ```
    /// use endoctl::time::Duration;
    /// assert_eq!(Duration::from_millis(10), Duration::from_micros(10_000));
    /// ```
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// A span of `millis` milliseconds, saturating at `u64::MAX` µs.
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// A span of `secs` seconds, saturating at `u64::MAX` µs.
    pub const fn from_secs(secs: u64) -> Self {
        Self {
            micros: secs.saturating_mul(1_000_000),
        }
    }

    /// The period of a rate in hertz, rounded to the nearest microsecond; `None` for 0 Hz or a
    /// rate above 1 MHz (period below 1 µs).
    ///
    /// ```
    /// use endoctl::time::Duration;
    /// assert_eq!(Duration::from_hz(500), Some(Duration::from_micros(2_000)));
    /// assert_eq!(Duration::from_hz(0), None);
    /// ```
    pub const fn from_hz(hz: u32) -> Option<Self> {
        if hz == 0 || hz > 1_000_000 {
            return None;
        }
        let hz = hz as u64;
        Some(Self {
            micros: (1_000_000 + hz / 2) / hz,
        })
    }

    /// Microseconds in the span.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// The span in seconds as a float (`f32` or `f64`), for dt-dependent maths at build time.
    ///
    /// ```
    /// use endoctl::time::Duration;
    /// let dt: f64 = Duration::from_micros(2_500).as_secs_real();
    /// assert!((dt - 0.0025).abs() < 1e-15);
    /// ```
    pub fn as_secs_real<T: crate::num::Real>(self) -> T {
        // Below a second (every dt of the tick) the split below has secs = 0 and gives exactly
        // this; the 32-bit path skips the 64-bit division and conversion, which an MCU without
        // 64-bit hardware division does in software (hundreds of instructions per call on the M4F).
        if self.micros < 1_000_000 {
            let us = self.micros as u32;
            return crate::num::lit::<T>(f64::from(us)) * crate::num::lit(1e-6);
        }
        // Split to keep f32 exact for spans up to 2^24 s.
        let secs = self.micros / 1_000_000;
        let rem = self.micros % 1_000_000;
        crate::num::lit::<T>(secs as f64) + crate::num::lit::<T>(rem as f64) * crate::num::lit(1e-6)
    }

    /// `self + other`, or `None` on overflow.
    pub const fn checked_add(self, other: Self) -> Option<Self> {
        match self.micros.checked_add(other.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self - other`, or `None` if `other` is longer.
    pub const fn checked_sub(self, other: Self) -> Option<Self> {
        match self.micros.checked_sub(other.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self × k`, or `None` on overflow.
    pub const fn checked_mul(self, k: u64) -> Option<Self> {
        match self.micros.checked_mul(k) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self + other`, clamped at [`Duration::MAX`].
    pub const fn saturating_add(self, other: Self) -> Self {
        Self {
            micros: self.micros.saturating_add(other.micros),
        }
    }

    /// `self - other`, clamped at zero.
    pub const fn saturating_sub(self, other: Self) -> Self {
        Self {
            micros: self.micros.saturating_sub(other.micros),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overflow_is_explicit() {
        let end = Instant::from_micros(u64::MAX);
        assert_eq!(end.checked_add(Duration::from_micros(1)), None);
        assert_eq!(end.wrapping_add(Duration::from_micros(1)), Instant::ZERO);
        assert_eq!(end.saturating_add(Duration::MAX), end);
        assert_eq!(Instant::ZERO.checked_sub(Duration::from_micros(1)), None);
        assert_eq!(Duration::MAX.checked_mul(2), None);
        assert_eq!(Duration::from_secs(u64::MAX), Duration::MAX);
        assert_eq!(
            Instant::ZERO.wrapping_duration_since(end),
            Duration::from_micros(1)
        );
        assert_eq!(Instant::ZERO.saturating_duration_since(end), Duration::ZERO);
    }

    #[test]
    fn rates_round_to_nearest_microsecond() {
        assert_eq!(Duration::from_hz(100), Some(Duration::from_millis(10)));
        assert_eq!(Duration::from_hz(3), Some(Duration::from_micros(333_333)));
        assert_eq!(Duration::from_hz(1_000_000), Some(Duration::from_micros(1)));
        assert_eq!(Duration::from_hz(1_000_001), None);
    }

    #[test]
    fn seconds_conversion_both_scalars() {
        let d = Duration::from_micros(5_000_002_500);
        let s64: f64 = d.as_secs_real();
        let s32: f32 = d.as_secs_real();
        assert!((s64 - 5_000.002_5).abs() < 1e-9);
        assert!((s32 - 5_000.002_5).abs() < 1e-3);
    }
}
