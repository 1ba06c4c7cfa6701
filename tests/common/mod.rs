//! Shared helpers of the integration tests: the PTM reference workspace and a deterministic RNG.
#![allow(dead_code)]

use endoctl::Real;
use endoctl::nalgebra::{self, Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::Geometry;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A seeded ChaCha8 stream (rand_chacha, the crate's one random-number family): deterministic,
/// identical on every platform.
pub struct Rng(ChaCha8Rng);

impl Rng {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }
    pub fn next_u64(&mut self) -> u64 {
        rand::Rng::next_u64(&mut self.0)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

pub fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// A pose of {A} in {B} from a translation (mm) and roll/pitch/yaw (degrees), in f64.
pub fn pose_deg(t: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_euler_angles(
            rpy_deg[0].to_radians(),
            rpy_deg[1].to_radians(),
            rpy_deg[2].to_radians(),
        ),
    )
}

/// Nominal pose composed with an offset: translation added in {B}, rotation applied after.
pub fn around_nominal(g: &Geometry<f64>, t: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
    let n = g.nominal_pose();
    let d = pose_deg(t, rpy_deg);
    Isometry3::from_parts(
        Translation3::from(n.translation.vector + d.translation.vector),
        d.rotation * n.rotation,
    )
}

pub fn cast_pose<T: Real>(p: &Isometry3<f64>) -> Isometry3<T> {
    nalgebra::convert(*p)
}

/// Translation error (mm) and rotation error (degrees), evaluated in f64.
pub fn pose_error<T: Real>(est: &Isometry3<T>, truth: &Isometry3<f64>) -> (f64, f64) {
    let e: Isometry3<f64> = nalgebra::convert_unchecked(*est);
    let dt = (e.translation.vector - truth.translation.vector).norm();
    let da = e.rotation.angle_to(&truth.rotation).to_degrees();
    (dt, da)
}

/// Largest |l − l_ref| over the six strings, mm.
pub fn stroke_used(g: &Geometry<f64>, pose: &Isometry3<f64>) -> f64 {
    let l = g.string_lengths(pose);
    let l0 = g.string_lengths(&g.nominal_pose());
    l.iter()
        .zip(&l0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Unit vector in a uniformly random direction.
pub fn direction(rng: &mut Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// The paper's trajectory test motion: the origin of {A} wanders through the required cylinder
/// (28 mm along x of {B}, 13 mm across, centred on the nominal pose) with roll and pitch within
/// ±10°, along smooth segments between random waypoints. Each segment uses the smoothstep profile
/// 3τ² − 2τ³, whose peak speed is 1.5 × its mean, with the mean at most `max_speed / 1.5`: the speed
/// never exceeds `max_speed` (mm/s).
pub struct CylinderWalk {
    rng: Rng,
    nominal: Isometry3<f64>,
    max_speed: f64,
    from: ([f64; 3], [f64; 2]),
    to: ([f64; 3], [f64; 2]),
    t0: f64,
    duration: f64,
}

impl CylinderWalk {
    pub fn new(g: &Geometry<f64>, seed: u64, max_speed: f64) -> Self {
        let w = Self {
            rng: Rng::new(seed),
            nominal: g.nominal_pose(),
            max_speed,
            from: ([0.0; 3], [0.0; 2]),
            to: ([0.0; 3], [0.0; 2]),
            t0: 0.0,
            duration: 1.0,
        };
        // Starts at the nominal (registered) pose.
        w
    }

    fn waypoint(&mut self) -> ([f64; 3], [f64; 2]) {
        let x = self.rng.range(-14.0, 14.0);
        let (y, z) = loop {
            let y = self.rng.range(-6.5, 6.5);
            let z = self.rng.range(-6.5, 6.5);
            if y * y + z * z <= 6.5 * 6.5 {
                break (y, z);
            }
        };
        (
            [x, y, z],
            [self.rng.range(-10.0, 10.0), self.rng.range(-10.0, 10.0)],
        )
    }

    /// The pose at time `t` (s); `t` must not decrease between calls.
    pub fn pose(&mut self, t: f64) -> Isometry3<f64> {
        while t >= self.t0 + self.duration {
            self.t0 += self.duration;
            self.from = self.to;
            self.to = self.waypoint();
            let d: f64 = (0..3)
                .map(|i| (self.to.0[i] - self.from.0[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            let mean = self.rng.range(0.1, 1.0) * self.max_speed / 1.5;
            self.duration = (d / mean).max(0.5);
        }
        let tau = ((t - self.t0) / self.duration).clamp(0.0, 1.0);
        let s = tau * tau * (3.0 - 2.0 * tau);
        let lerp = |a: f64, b: f64| a + (b - a) * s;
        let p = [0, 1, 2].map(|i| lerp(self.from.0[i], self.to.0[i]));
        let rp = [0, 1].map(|i| lerp(self.from.1[i], self.to.1[i]));
        around_nominal_of(&self.nominal, p, [rp[0], rp[1], 0.0])
    }
}

fn around_nominal_of(n: &Isometry3<f64>, t: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
    let d = pose_deg(t, rpy_deg);
    Isometry3::from_parts(
        Translation3::from(n.translation.vector + d.translation.vector),
        d.rotation * n.rotation,
    )
}
pub mod rig;
