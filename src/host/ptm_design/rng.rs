//! A small deterministic random number generator (std only; SplitMix64), so that seeded runs give
//! the same numbers on every machine and with any number of threads: each Monte Carlo draw or
//! trajectory seeds its own stream from (seed, index).

/// SplitMix64 (Steele, Lea, Flood 2014): 64-bit state, one multiply-xorshift output per call.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    /// A stream for item `index` of a run seeded with `seed`.
    pub(crate) fn new(seed: u64, index: u64) -> Self {
        let mut s = Self(seed ^ 0x6a09_e667_f3bc_c909);
        let base = s.next_u64();
        Self(base ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15))
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// A direction uniform on the unit sphere (rejection from the cube).
    pub(crate) fn direction(&mut self) -> nalgebra::Vector3<f64> {
        loop {
            let v = nalgebra::Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 1e-3 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| SplitMix64::new(7, 3).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            SplitMix64::new(7, 3).next_u64(),
            SplitMix64::new(7, 4).next_u64()
        );
        assert_ne!(
            SplitMix64::new(7, 3).next_u64(),
            SplitMix64::new(8, 3).next_u64()
        );
        let mut r = SplitMix64::new(1, 0);
        let mean = (0..100_000).map(|_| r.unit()).sum::<f64>() / 100_000.0;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!((0..1000).all(|_| (0.0..0.4).contains(&r.range(0.0, 0.4))));
    }
}
