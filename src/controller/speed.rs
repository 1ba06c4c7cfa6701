//! The patient-speed estimate of F8: the anchor position in the robot base differenced over a
//! window of samples, then smoothed.
//!
//! A difference between consecutive 2 ms samples turns the PTM's position noise into speed:
//! with σ per coordinate, |Δp|/dt has a mean of about 1.6 √2 σ / dt, so the sensor's 3.3 µm
//! (10 µm repeatability taken as ±3σ) read about 10 mm/s for a still patient in the closed-loop
//! simulation and halted every procedure (S3 limit 2.5 mm/s). Differencing over a window of n
//! samples divides that by n: over 50 ms (25 samples at 500 Hz) the same noise reads about
//! 0.4 mm/s, and a real 2.5 mm/s motion shows after the window and the smoothing (about
//! 50 + 20 ms). The estimate then goes through v ← v + α (m − v), where m is the median of the
//! last three window speeds.
//!
//! The default window is 80 ms (40 samples), not 50 ms: the fault campaign (docs/campaign.md)
//! found that Table VI's patient motion peaks at 2.24–2.26 mm/s, only 0.25 mm/s below the S3
//! limit, and that the 50 ms estimate, whose error had a standard deviation of 0.08–0.15 mm/s
//! and peaks of 0.3 mm/s, crossed 2.5 mm/s in 8 % of fault-free procedures (a false Halt). With
//! 80 ms the estimate's peaks on the same procedures fell from 2.48–2.50 to 2.36–2.40 mm/s and
//! 1,000 campaign runs had no such halt, while a 3 mm/s motion from rest still halts within
//! 88 ms (`tests/controller.rs`, F8: the window crosses 2.5 mm/s after 5/6 of its length, the
//! median and the filter add about 20 ms).
//!
//! The median is there for one-sample glitches (F3/F4, docs/faults.md F8): a glitch of Δ in one
//! position sample appears in exactly one window difference when it is the newest sample and in
//! one more when it is the oldest, each time as an isolated value of Δ / window. Smoothed directly,
//! a 1.25 mm glitch would add α × 25 mm/s = 2.5 mm/s over a 50 ms window and read as S3 speed; the median of three
//! consecutive window speeds never passes an isolated value through, and costs a real motion one
//! sample (2 ms). The tracker refuses the larger glitches before they get here
//! ([`PtmError::ImplausibleRate`](crate::ptm::PtmError::ImplausibleRate)); a refused sample never
//! enters the window.

use nalgebra::Vector3;

use super::error::ConfigError;
use crate::num::Real;
use crate::time::{Duration, Instant};

/// Largest window, in samples (the ring's capacity).
pub const SPEED_WINDOW_CAPACITY: usize = 64;

/// The estimator's state: a ring of (time, position) and the smoothed speed.
///
/// ```
/// use endoctl::controller::SpeedEstimator;
/// use endoctl::nalgebra::Vector3;
/// use endoctl::Instant;
/// let mut s = SpeedEstimator::<f64>::new(25, 1.0).unwrap();
/// for k in 0..100u64 {
///     // 2 mm/s along x, sampled at 500 Hz.
///     s.update(Instant::from_micros(2_000 * k), &Vector3::new(0.004 * k as f64, 0.0, 0.0));
/// }
/// assert!((s.speed() - 2.0).abs() < 1e-9);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct SpeedEstimator<T: Real> {
    window: usize,
    alpha: T,
    ring: [(Instant, Vector3<T>); SPEED_WINDOW_CAPACITY],
    /// Next slot to write.
    head: usize,
    /// Samples in the ring since the last reset (saturates at the window + 1).
    count: usize,
    /// The last three window speeds, mm/s, newest last.
    recent: [T; MEDIAN_OF],
    /// Window speeds in `recent` since the last reset (saturates at [`MEDIAN_OF`]).
    recent_count: usize,
    speed: T,
}

/// The smoothing filter takes the median of this many consecutive window speeds.
const MEDIAN_OF: usize = 3;

/// The median of three values (none is NaN: the caller only stores finite speeds).
fn median3<T: Real>([a, b, c]: [T; MEDIAN_OF]) -> T {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    if c <= lo {
        lo
    } else if c >= hi {
        hi
    } else {
        c
    }
}

impl<T: Real> SpeedEstimator<T> {
    /// A window of `window` sample intervals (1 ≤ window < [`SPEED_WINDOW_CAPACITY`]) and the
    /// smoothing factor `alpha` ∈ (0, 1]; outside those ranges the error names the field as
    /// the controller's configuration does (`speed_window`, `speed_filter_alpha`).
    pub fn new(window: usize, alpha: T) -> Result<Self, ConfigError> {
        let mut s = Self::blank();
        s.configure(window, alpha)?;
        Ok(s)
    }

    /// [`SpeedEstimator::new`] in place (the controller's `init`): validates, then empties the
    /// window and the filter without building a new ring (its slots are only read below the
    /// count, which restarts at zero). On error nothing changes.
    pub(crate) fn configure(&mut self, window: usize, alpha: T) -> Result<(), ConfigError> {
        if !(1..SPEED_WINDOW_CAPACITY).contains(&window) {
            return Err(ConfigError::Invalid {
                field: "speed_window",
            });
        }
        if !(alpha > T::zero() && alpha <= T::one()) {
            return Err(ConfigError::Invalid {
                field: "speed_filter_alpha",
            });
        }
        self.window = window;
        self.alpha = alpha;
        self.head = 0;
        self.count = 0;
        self.recent = [T::zero(); MEDIAN_OF];
        self.recent_count = 0;
        self.speed = T::zero();
        Ok(())
    }

    /// The window in samples for a time `window` at tick `period` (rounded down, at least 1).
    pub fn samples_for(window: Duration, period: Duration) -> usize {
        let p = period.as_micros().max(1);
        usize::try_from(window.as_micros() / p)
            .unwrap_or(usize::MAX)
            .max(1)
    }

    /// Forgets the positions (a gap in the PTM samples: no speed across it); keeps the speed.
    pub fn reset(&mut self) {
        self.count = 0;
        self.recent_count = 0;
    }

    /// The smoothed speed, mm/s.
    pub fn speed(&self) -> T {
        self.speed
    }

    /// Adds the position `p` (mm) sampled at `now` and returns the smoothed speed (mm/s). Until
    /// the window has filled since the last reset and three window speeds are known the speed is
    /// unchanged. A non-finite position resets the window.
    pub fn update(&mut self, now: Instant, p: &Vector3<T>) -> T {
        if !crate::num::all_finite(p.iter()) {
            self.reset();
            return self.speed;
        }
        if let Some(slot) = self.ring.get_mut(self.head) {
            *slot = (now, *p);
        }
        let newest = self.head;
        self.head = (self.head + 1)
            .checked_rem(SPEED_WINDOW_CAPACITY)
            .unwrap_or(0);
        self.count = (self.count + 1).min(self.window + 1);
        if self.count > self.window {
            let oldest = (newest + SPEED_WINDOW_CAPACITY - self.window)
                .checked_rem(SPEED_WINDOW_CAPACITY)
                .unwrap_or(0);
            if let Some((t0, p0)) = self.ring.get(oldest)
                && let Some(dt) = now.checked_duration_since(*t0)
                && dt.as_micros() > 0
            {
                let v = crate::fastmath::norm(&(p - p0)) / dt.as_secs_real::<T>();
                if v.is_finite() {
                    let [_, b, c] = self.recent;
                    self.recent = [b, c, v];
                    self.recent_count = (self.recent_count + 1).min(MEDIAN_OF);
                    if self.recent_count == MEDIAN_OF {
                        self.speed += self.alpha * (median3(self.recent) - self.speed);
                    }
                }
            }
        }
        self.speed
    }
}

impl<T: Real> SpeedEstimator<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            window: 0,
            alpha: T::ZERO,
            ring: [(Instant::ZERO, crate::num::zero3()); SPEED_WINDOW_CAPACITY],
            head: 0,
            count: 0,
            recent: [T::ZERO; MEDIAN_OF],
            recent_count: 0,
            speed: T::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(k: u64) -> Instant {
        Instant::from_micros(2_000 * k)
    }

    // F8: a still patient with 3.3 µm noise per coordinate reads well below the 2.5 mm/s limit
    // with the window; a single-interval difference (window 1) reads several mm/s.
    #[test]
    fn noise_is_not_speed() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1234_5678);
        let mut gauss = || {
            // Sum of 12 uniforms − 6: unit variance.
            let mut s = 0.0;
            for _ in 0..12 {
                s += rng.random::<f64>();
            }
            s - 6.0
        };
        let sigma = 0.0033;
        let mut windowed = SpeedEstimator::<f64>::new(25, 0.1).unwrap();
        let mut single = SpeedEstimator::<f64>::new(1, 0.1).unwrap();
        let (mut max_w, mut max_s) = (0.0f64, 0.0f64);
        for k in 0..5_000 {
            let p = Vector3::new(gauss(), gauss(), gauss()) * sigma;
            let w = windowed.update(t(k), &p);
            let s = single.update(t(k), &p);
            if k > 200 {
                max_w = max_w.max(w);
                max_s = max_s.max(s);
            }
        }
        assert!(max_w < 0.8, "windowed {max_w} mm/s");
        assert!(max_s > 4.0, "single-interval {max_s} mm/s");
    }

    // F8: a real motion just above the limit is seen within the window plus the smoothing.
    #[test]
    fn real_motion_is_seen() {
        let mut s = SpeedEstimator::<f64>::new(25, 0.1).unwrap();
        let mut first_over = None;
        for k in 0..500u64 {
            let v = s.update(t(k), &Vector3::new(0.0, 0.006 * k as f64, 0.0)); // 3 mm/s
            if v > 2.5 && first_over.is_none() {
                first_over = Some(k);
            }
        }
        let k = first_over.unwrap();
        // 25 samples to fill the window, 2 more for the median, then the filter:
        // (1 − 0.1)^n < 1 − 2.5/3 → n ≥ 18.
        assert_eq!(k, 44);
    }

    // F8 (and F3/F4): one position sample off by 1.5 mm, the glitch of docs/faults.md F8, never
    // reads as patient speed: neither as the newest sample of a window nor 25 samples later as
    // the oldest. Without the median the smoothed speed would reach 0.1 × 1.5 / 0.05 = 3 mm/s.
    #[test]
    fn a_one_sample_glitch_is_not_speed() {
        for glitch_mm in [1.25, 1.5, 2.0, 10.0] {
            let mut s = SpeedEstimator::<f64>::new(25, 0.1).unwrap();
            let mut max = 0.0f64;
            for k in 0..200u64 {
                let y = if k == 100 { glitch_mm } else { 0.0 };
                max = max.max(s.update(t(k), &Vector3::new(0.0, y, 0.0)));
            }
            assert_eq!(max, 0.0, "{glitch_mm} mm");
        }
        // Two glitches in a row do pass (the median is of three), which the tracker's rate check
        // refuses before (F3).
        let mut s = SpeedEstimator::<f64>::new(25, 0.1).unwrap();
        let mut max = 0.0f64;
        for k in 0..110u64 {
            let y = if k == 100 || k == 101 { 1.5 } else { 0.0 };
            max = max.max(s.update(t(k), &Vector3::new(0.0, y, 0.0)));
        }
        assert!(max > 2.5, "{max}");
    }

    #[test]
    fn gaps_and_bad_input_reset_the_window() {
        let mut s = SpeedEstimator::<f32>::new(5, 1.0).unwrap();
        for k in 0..10 {
            s.update(t(k), &Vector3::new(0.004 * k as f32, 0.0, 0.0));
        }
        assert!((s.speed() - 2.0).abs() < 1e-3);
        s.reset();
        // A jump across the gap is never differenced.
        for k in 10..14 {
            assert!((s.update(t(k), &Vector3::new(100.0, 0.0, 0.0)) - 2.0).abs() < 1e-3);
        }
        s.update(t(14), &Vector3::new(f32::NAN, 0.0, 0.0));
        assert!((s.speed() - 2.0).abs() < 1e-3);
        assert!(SpeedEstimator::<f64>::new(0, 0.1).is_err());
        assert!(SpeedEstimator::<f64>::new(SPEED_WINDOW_CAPACITY - 1, 0.1).is_ok());
        assert!(SpeedEstimator::<f64>::new(SPEED_WINDOW_CAPACITY, 0.1).is_err());
        assert!(SpeedEstimator::<f64>::new(5, 0.0).is_err());
        assert_eq!(
            SpeedEstimator::<f64>::samples_for(Duration::from_millis(50), Duration::from_millis(2)),
            25
        );
    }
}
