//! Shared helpers of the integration tests: the PTM reference workspace and a deterministic RNG.
#![allow(dead_code)]

use endoctl::Real;
use endoctl::nalgebra::{self, Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::Geometry;

/// xorshift64*: deterministic, seedable, good enough for test trajectories.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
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
