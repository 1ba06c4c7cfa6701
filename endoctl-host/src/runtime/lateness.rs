//! Lateness statistics of the loop: how late each tick woke, kept without allocating.
//!
//! [`Lateness`] is a fixed-size histogram of integer microseconds plus exact counters:
//! - values below 1,024 µs each have their own 1 µs bucket, so every quantile that falls there
//!   is **exact** (lateness is an integer number of µs);
//! - from 1,024 µs to 2³² µs (71 minutes) each power-of-two octave `[2ⁿ, 2ⁿ⁺¹)` is split into
//!   32 equal buckets of width `2ⁿ⁻⁵`;
//! - anything from 2³² µs on lands in one overflow bucket;
//! - the maximum is kept exactly, apart from the histogram.
//!
//! A quantile is reported as the largest value its bucket can hold, clamped to the exact maximum,
//! so it never understates: with `q` the true nearest-rank quantile and `q̂` the reported one,
//! `q ≤ q̂ ≤ max`, `q̂ = q` below 1,024 µs and `q̂ − q < q / 32` (3.125 %) up to 2³² µs; in the
//! overflow bucket `q̂` is the maximum. The histogram is 1,729 `u64` counters (13.8 KiB), lives
//! inline (no heap), and [`record`](Lateness::record) is O(1) with no allocation; a quantile is
//! one pass over the buckets, meant for reports, not for every tick.

use super::deadline::TickTiming;

/// Values below this have 1 µs buckets.
const LINEAR: u64 = 1 << LINEAR_BITS;
const LINEAR_BITS: u32 = 10;
/// Sub-buckets per octave: 2^SUB_BITS.
const SUB_BITS: u32 = 5;
/// The first value of the overflow bucket: 2^TOP_BITS µs.
const TOP_BITS: u32 = 32;
const OCTAVES: usize = (TOP_BITS - LINEAR_BITS) as usize;
const BUCKETS: usize = LINEAR as usize + (OCTAVES << SUB_BITS) + 1;
const OVERFLOW: usize = BUCKETS - 1;

/// Where a value goes.
fn bucket_of(value_us: u64) -> usize {
    if value_us < LINEAR {
        return value_us as usize;
    }
    if value_us >> TOP_BITS != 0 {
        return OVERFLOW;
    }
    // 10 ≤ octave ≤ 31.
    let octave = u64::BITS - 1 - value_us.leading_zeros();
    let sub = (value_us >> (octave - SUB_BITS)) & ((1 << SUB_BITS) - 1);
    LINEAR as usize + (((octave - LINEAR_BITS) as usize) << SUB_BITS) + sub as usize
}

/// The largest value a bucket holds (`u64::MAX` for the overflow bucket).
fn upper_of(bucket: usize) -> u64 {
    if bucket < LINEAR as usize {
        return bucket as u64;
    }
    if bucket >= OVERFLOW {
        return u64::MAX;
    }
    let rel = bucket - LINEAR as usize;
    let octave = (rel >> SUB_BITS) as u32 + LINEAR_BITS;
    let sub = (rel & ((1 << SUB_BITS) - 1)) as u64;
    let width = 1_u64 << (octave - SUB_BITS);
    (1_u64 << octave) + sub * width + (width - 1)
}

/// The loop's lateness record: counts, overruns, the exact maximum and a histogram for
/// quantiles (see the module docs for the error bound).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lateness {
    buckets: [u64; BUCKETS],
    ticks: u64,
    overruns: u64,
    missed: u64,
    max_us: u64,
}

/// A summary of [`Lateness`]: what the station logs and the monitor shows. All zeros when no
/// tick was recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LatenessReport {
    /// Ticks recorded.
    pub ticks: u64,
    /// Ticks that overran (finished after the next deadline), one per overrun.
    pub overruns: u64,
    /// Deadlines skipped because of overruns.
    pub missed: u64,
    /// Median lateness (µs), never below the true median (module docs).
    pub p50_us: u64,
    /// 99th-percentile lateness (µs), never below the true one (module docs).
    pub p99_us: u64,
    /// Largest lateness (µs), exact.
    pub max_us: u64,
}

impl core::fmt::Display for LatenessReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} ticks, lateness p50 {} µs, p99 {} µs, max {} µs, {} overruns ({} deadlines missed)",
            self.ticks, self.p50_us, self.p99_us, self.max_us, self.overruns, self.missed
        )
    }
}

impl Default for Lateness {
    fn default() -> Self {
        Self::new()
    }
}

impl Lateness {
    /// An empty record.
    ///
    /// ```
    /// use endoctl_host::runtime::{Lateness, LatenessReport};
    /// let mut stats = Lateness::new();
    /// assert_eq!(stats.report(), LatenessReport::default());
    /// stats.record_us(12);
    /// assert_eq!(stats.report().max_us, 12);
    /// ```
    pub const fn new() -> Self {
        Self {
            buckets: [0; BUCKETS],
            ticks: 0,
            overruns: 0,
            missed: 0,
            max_us: 0,
        }
    }

    /// Records one tick: its lateness and, if it followed an overrun, the overrun and the
    /// deadlines it skipped.
    pub fn record(&mut self, timing: &TickTiming) {
        self.record_us(timing.lateness_us);
        if timing.overrun {
            self.overruns = self.overruns.saturating_add(1);
        }
        self.missed = self.missed.saturating_add(timing.missed);
    }

    /// Records one tick's lateness (µs) alone.
    pub fn record_us(&mut self, lateness_us: u64) {
        if let Some(count) = self.buckets.get_mut(bucket_of(lateness_us)) {
            *count = count.saturating_add(1);
        }
        self.ticks = self.ticks.saturating_add(1);
        self.max_us = self.max_us.max(lateness_us);
    }

    /// Adds another record to this one (the result is as if every tick had been recorded here).
    pub fn merge(&mut self, other: &Self) {
        for (mine, theirs) in self.buckets.iter_mut().zip(other.buckets.iter()) {
            *mine = mine.saturating_add(*theirs);
        }
        self.ticks = self.ticks.saturating_add(other.ticks);
        self.overruns = self.overruns.saturating_add(other.overruns);
        self.missed = self.missed.saturating_add(other.missed);
        self.max_us = self.max_us.max(other.max_us);
    }

    /// Ticks recorded.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Overruns recorded.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// The largest lateness recorded (µs), exact; 0 when empty.
    pub fn max_us(&self) -> u64 {
        self.max_us
    }

    /// The nearest-rank quantile `permille / 1000` of the lateness (µs): the smallest recorded
    /// value with at least that share of ticks at or below it, reported per the module docs'
    /// bound. `permille` is clamped to 1..=1000 (1000 is the maximum); 0 when empty.
    pub fn quantile_us(&self, permille: u32) -> u64 {
        if self.ticks == 0 {
            return 0;
        }
        let permille = u128::from(permille.clamp(1, 1_000));
        // rank = ceil(ticks · permille / 1000), in 1..=ticks.
        let rank = (u128::from(self.ticks) * permille).div_ceil(1_000);
        let mut seen: u128 = 0;
        for (bucket, count) in self.buckets.iter().enumerate() {
            seen += u128::from(*count);
            if seen >= rank {
                return upper_of(bucket).min(self.max_us);
            }
        }
        self.max_us
    }

    /// The summary: ticks, overruns, p50, p99 and the maximum.
    pub fn report(&self) -> LatenessReport {
        LatenessReport {
            ticks: self.ticks,
            overruns: self.overruns,
            missed: self.missed,
            p50_us: self.quantile_us(500),
            p99_us: self.quantile_us(990),
            max_us: self.max_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::time::Instant;

    /// The exact nearest-rank quantile of sorted values.
    fn exact(sorted: &[u64], permille: u64) -> u64 {
        let n = sorted.len() as u64;
        let rank = (n * permille).div_ceil(1_000).max(1);
        sorted[(rank - 1) as usize]
    }

    fn check_bound(values: &mut [u64]) {
        let mut stats = Lateness::new();
        for v in values.iter() {
            stats.record_us(*v);
        }
        values.sort_unstable();
        for permille in [1_u32, 100, 500, 900, 990, 999, 1_000] {
            let q = exact(values, u64::from(permille));
            let got = stats.quantile_us(permille);
            assert!(got >= q, "permille {permille}: {got} < {q}");
            assert!(got <= *values.last().unwrap());
            if q < 1_024 {
                assert_eq!(got, q, "permille {permille}");
            } else if q < 1 << 32 {
                assert!((got - q) * 32 < q, "permille {permille}: {got} vs {q}");
            } else {
                assert_eq!(got, stats.max_us());
            }
        }
    }

    #[test]
    fn empty_report_is_all_zeros() {
        let stats = Lateness::new();
        assert_eq!(stats.report(), LatenessReport::default());
        assert_eq!(stats.quantile_us(0), 0);
        assert_eq!(stats.quantile_us(5_000), 0);
        let json = serde_json::to_string(&stats.report()).unwrap();
        assert_eq!(
            json,
            r#"{"ticks":0,"overruns":0,"missed":0,"p50_us":0,"p99_us":0,"max_us":0}"#
        );
    }

    #[test]
    fn uniform_below_a_millisecond_is_exact() {
        let mut stats = Lateness::new();
        for v in 0..1_000_u64 {
            stats.record_us(v);
        }
        let r = stats.report();
        assert_eq!(
            (r.ticks, r.p50_us, r.p99_us, r.max_us),
            (1_000, 499, 989, 999)
        );
        assert_eq!(stats.quantile_us(1), 0);
        assert_eq!(stats.quantile_us(1_000), 999);
    }

    #[test]
    fn a_skewed_distribution_with_a_long_tail() {
        // 98 % at 40 µs, 1.5 % at 700 µs, 0.5 % spread to 80 ms.
        let mut values = Vec::new();
        values.extend(std::iter::repeat_n(40, 9_800));
        values.extend(std::iter::repeat_n(700, 150));
        values.extend((0..50_u64).map(|i| 1_500 + i * 1_600));
        check_bound(&mut values.clone());
        let mut stats = Lateness::new();
        values.iter().for_each(|v| stats.record_us(*v));
        let r = stats.report();
        assert_eq!((r.p50_us, r.p99_us), (40, 700));
        assert_eq!(r.max_us, 1_500 + 49 * 1_600);
    }

    #[test]
    fn log_buckets_keep_the_relative_bound() {
        // A geometric sweep through every octave and beyond the top.
        let mut values: Vec<u64> = (0..2_000_u32)
            .map(|i| (1.02_f64.powi(i as i32 / 2) * 900.0) as u64)
            .collect();
        check_bound(&mut values);
        let mut wide: Vec<u64> = (0..600_u64).map(|i| 1_024 + i * i * 997).collect();
        check_bound(&mut wide);
        let mut top = vec![5, 1 << 33, (1 << 33) + 7, u64::MAX];
        check_bound(&mut top);
    }

    #[test]
    fn a_constant_is_reported_exactly_thanks_to_the_max() {
        let mut stats = Lateness::new();
        for _ in 0..100 {
            stats.record_us(5_000);
        }
        let r = stats.report();
        assert_eq!((r.p50_us, r.p99_us, r.max_us), (5_000, 5_000, 5_000));
    }

    #[test]
    fn buckets_tile_the_range() {
        // Every bucket's upper edge maps back to it and the next value to the next bucket.
        for bucket in 0..OVERFLOW {
            let upper = upper_of(bucket);
            assert_eq!(bucket_of(upper), bucket);
            assert_eq!(bucket_of(upper + 1), bucket + 1);
        }
        assert_eq!(bucket_of(u64::MAX), OVERFLOW);
        assert_eq!(upper_of(OVERFLOW), u64::MAX);
    }

    #[test]
    fn merge_equals_recording_everything_in_one() {
        let mut a = Lateness::new();
        let mut b = Lateness::new();
        let mut all = Lateness::new();
        for v in (0..5_000_u64).map(|i| (i * 7_919) % 3_001) {
            if v % 3 == 0 { &mut a } else { &mut b }.record_us(v);
            all.record_us(v);
        }
        a.merge(&b);
        assert_eq!(a, all);
        assert_eq!(a.report(), all.report());
    }

    #[test]
    fn overruns_and_missed_deadlines_are_counted() {
        let mut stats = Lateness::new();
        let mut timing = TickTiming {
            index: 0,
            deadline: Instant::ZERO,
            woke_at: Instant::from_micros(3),
            lateness_us: 3,
            overrun: false,
            missed: 0,
        };
        stats.record(&timing);
        timing.overrun = true;
        timing.missed = 2;
        stats.record(&timing);
        let r = stats.report();
        assert_eq!((r.ticks, r.overruns, r.missed, r.max_us), (2, 1, 2, 3));
        assert_eq!(stats.ticks(), 2);
        assert_eq!(stats.overruns(), 1);
        assert!(r.to_string().contains("1 overruns (2 deadlines missed)"));
    }
}
