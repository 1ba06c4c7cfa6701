//! The one random-number family of the host code (host only): seeded ChaCha8 streams from
//! `rand_chacha`, identical for identical seeds on every platform and with any number of
//! threads. The closed-loop simulation draws from one stream per seed ([`Noise::new`]); the
//! design tools give each Monte Carlo draw or trajectory its own stream ([`Noise::stream`]), so
//! results do not depend on how work is split between threads. Uses rand, rand_chacha and
//! rand_distr (std-only dependencies).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A seeded random source (ChaCha8).
#[derive(Clone, Debug)]
pub struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    /// A source from a seed (stream 0).
    ///
    /// ```
    /// use endoctl::host::rng::Noise;
    /// let (mut a, mut b) = (Noise::new(7), Noise::new(7));
    /// assert_eq!(a.normal(), b.normal());
    /// ```
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Stream `index` of a run seeded with `seed`: independent of every other index, and
    /// [`Noise::new`]`(seed)` is stream 0.
    ///
    /// ```
    /// use endoctl::host::rng::Noise;
    /// assert_eq!(Noise::stream(7, 0).unit(), Noise::new(7).unit());
    /// assert_ne!(Noise::stream(7, 1).unit(), Noise::stream(7, 2).unit());
    /// ```
    pub fn stream(seed: u64, index: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        Self { rng }
    }

    /// A standard normal draw.
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// A uniform draw in [0, 1) (53 random bits).
    pub fn unit(&mut self) -> f64 {
        rand::RngExt::random(&mut self.rng)
    }

    /// A uniform draw in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u: f64 = rand::RngExt::random(&mut self.rng);
        lo + (hi - lo) * u
    }

    /// A direction uniform on the unit sphere (rejection from the cube; bounded in expectation,
    /// about 1.9 tries).
    pub fn direction(&mut self) -> nalgebra::Vector3<f64> {
        loop {
            let v = nalgebra::Vector3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 1e-3 && n <= 1.0 {
                return v / n;
            }
        }
    }

    /// 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| Noise::stream(7, 3).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            Noise::stream(7, 3).next_u64(),
            Noise::stream(7, 4).next_u64()
        );
        assert_ne!(
            Noise::stream(7, 3).next_u64(),
            Noise::stream(8, 3).next_u64()
        );
        let mut r = Noise::stream(1, 0);
        let mean = (0..100_000).map(|_| r.unit()).sum::<f64>() / 100_000.0;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!((0..1000).all(|_| (0.0..0.4).contains(&r.uniform(0.0, 0.4))));
        assert!((r.direction().norm() - 1.0).abs() < 1e-12);
    }
}
