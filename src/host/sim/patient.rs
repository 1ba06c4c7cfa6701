//! Simulated patient motion (std only): the Stewart-platform trajectories of the paper.
//!
//! The motion moves the canal frame {P} away from its pose at t = 0, ᴳT_P0:
//! ᴳT_P(t) = ᴳT_P0 · Trans(p(t)) · Trans(c) · R(t) · Trans(−c), with p (mm) and the rotation R
//! (roll φ, pitch ψ, yaw θ about the x, y, z axes of {P0}) given in the axes of {P0} and c the
//! rotation pivot in {P0} (mm). Every trajectory starts at the identity (no jump at t = 0).
//!
//! - [`Motion::SlantedCircle`] (Table V): a circle of radius r in a plane tilted about x of
//!   {P0} so that its extent along the canal axis z is the given depth (r = 20, depth 20 →
//!   30° tilt); constant speed v, so the mean speed is v. Roll, pitch and yaw are sinusoids of
//!   the given amplitude A with the circle's period T and phases α_φ, α_ψ, α_θ,
//!   A (sin(2πt/T + α) − sin α), so that every angle starts at 0. The paper gives the amplitude
//!   and the mean speed only; [`Motion::table_v`] takes the phases 0, 120°, 240°, and the Table
//!   V bench identifies them ([`Motion::table_v_bench`], `sim::bench`).
//! - [`Motion::Random`] (Table VI): a smooth random curve (three sinusoids per axis, seeded)
//!   scaled into a cube of the given edge, travelled with a local speed proportional to the
//!   square root of the raw curve's (clamped to 0.3–1.25 of its mean: the motion slows down in
//!   tight turns), normalized so that the mean speed is v̄; with ±1.5° smooth random rotations
//!   about the canal entrance.
//! - [`Jerk`]: a sudden displacement d over a time T with a cosine profile, peak speed
//!   π|d|/(2T), added to any motion.

use std::boxed::Box;
use std::vec::Vec;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::host::rng::Noise;

/// A trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// The patient does not move.
    Still,
    /// Table V's slanted circle (module docs).
    SlantedCircle {
        /// Radius, mm.
        radius_mm: f64,
        /// Extent along the canal axis, mm (≤ 2 × radius).
        depth_mm: f64,
        /// Speed along the circle, mm/s.
        speed_mm_s: f64,
        /// Amplitude of the roll/pitch/yaw sinusoids, degrees.
        rotation_deg: f64,
        /// Rotation pivot in {P0}, mm (the platform centre below the tooth).
        pivot_mm: Vector3<f64>,
        /// Phases α of the roll, pitch and yaw sinusoids relative to the circle, degrees.
        phases_deg: [f64; 3],
    },
    /// Table VI's smooth random motion (module docs), built by [`Motion::random`].
    Random(Box<RandomPath>),
}

/// A precomputed random path (arc-length table).
#[derive(Clone, Debug, PartialEq)]
pub struct RandomPath {
    mean_speed_mm_s: f64,
    /// (amplitude mm, frequency rad per unit u, phase rad) × 3 per axis.
    terms: [[(f64, f64, f64); 3]; 3],
    rot_terms: [(f64, f64, f64); 3],
    scale: f64,
    du: f64,
    /// Time at which the path reaches u = k du, s.
    arc: Vec<f64>,
}

/// A sudden patient movement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jerk {
    /// Start, s.
    pub at_s: f64,
    /// Duration, s (> 0).
    pub duration_s: f64,
    /// Displacement in {P0}, mm.
    pub displacement_mm: Vector3<f64>,
}

impl Jerk {
    /// Peak speed of the jerk, mm/s.
    ///
    /// ```
    /// use endoctl::nalgebra::Vector3;
    /// let j = endoctl::host::sim::patient::Jerk { at_s: 1.0, duration_s: 0.5, displacement_mm: Vector3::new(0.0, 4.0, 0.0) };
    /// assert!((j.peak_speed_mm_s() - 4.0 * std::f64::consts::PI).abs() < 1e-12);
    /// ```
    pub fn peak_speed_mm_s(&self) -> f64 {
        core::f64::consts::PI * self.displacement_mm.norm() / (2.0 * self.duration_s)
    }

    fn offset(&self, t: f64) -> Vector3<f64> {
        let tau = (t - self.at_s) / self.duration_s;
        if !(tau > 0.0) {
            Vector3::zeros()
        } else if tau >= 1.0 {
            self.displacement_mm
        } else {
            self.displacement_mm * (0.5 * (1.0 - (core::f64::consts::PI * tau).cos()))
        }
    }
}

impl Motion {
    /// Table V's circle at mean speed `speed_mm_s`: radius 20 mm, depth 20 mm, 5° rotations about
    /// a pivot 30 mm beyond the entrance along the canal axis.
    pub fn table_v(speed_mm_s: f64) -> Self {
        Self::table_v_pivot(speed_mm_s, 30.0)
    }

    /// [`Motion::table_v`] with its rotation pivot `pivot_mm` beyond the entrance along the canal
    /// axis (the paper does not give the Stewart platform's centre).
    ///
    /// ```
    /// use endoctl::host::sim::patient::Motion;
    /// assert_eq!(Motion::table_v_pivot(2.5, 30.0), Motion::table_v(2.5));
    /// ```
    pub fn table_v_pivot(speed_mm_s: f64, pivot_mm: f64) -> Self {
        Self::table_v_bench(speed_mm_s, pivot_mm, [0.0, 120.0, 240.0])
    }

    /// [`Motion::table_v_pivot`] with the roll, pitch and yaw sinusoids at the phases
    /// `phases_deg` (degrees; module docs): the paper gives neither the platform's centre nor
    /// these phases, so the Table V bench identifies both.
    ///
    /// ```
    /// use endoctl::host::sim::patient::Motion;
    /// assert_eq!(Motion::table_v_bench(2.5, 30.0, [0.0, 120.0, 240.0]), Motion::table_v(2.5));
    /// // Every angle starts at 0, whatever its phase.
    /// let m = Motion::table_v_bench(2.5, 30.0, [90.0, 200.0, 300.0]);
    /// assert!(m.offset(0.0).rotation.angle() < 1e-12);
    /// ```
    pub fn table_v_bench(speed_mm_s: f64, pivot_mm: f64, phases_deg: [f64; 3]) -> Self {
        Self::SlantedCircle {
            radius_mm: 20.0,
            depth_mm: 20.0,
            speed_mm_s,
            rotation_deg: 5.0,
            pivot_mm: Vector3::new(0.0, 0.0, pivot_mm),
            phases_deg,
        }
    }

    /// Table VI's random motion: cube edge `cube_mm`, mean speed `mean_speed_mm_s`, long enough
    /// for `horizon_s` seconds, from `noise`.
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::patient::Motion};
    /// let m = Motion::random(20.0, 1.8, 100.0, &mut Noise::new(1));
    /// let p = |t: f64| m.offset(t).translation.vector;
    /// let (mut sum, mut max) = (0.0_f64, 0.0_f64);
    /// for k in 0..1000 {
    ///     let v = (p(0.1 * (k + 1) as f64) - p(0.1 * k as f64)).norm() / 0.1;
    ///     sum += v;
    ///     max = max.max(v);
    /// }
    /// assert!((sum / 1000.0 - 1.8).abs() < 0.15 && max < 2.5, "{} {max}", sum / 1000.0);
    /// ```
    pub fn random(cube_mm: f64, mean_speed_mm_s: f64, horizon_s: f64, noise: &mut Noise) -> Self {
        let mut terms = [[(0.0, 0.0, 0.0); 3]; 3];
        for axis in terms.iter_mut() {
            for t in axis.iter_mut() {
                *t = (
                    noise.uniform(0.5, 1.0),
                    noise.uniform(0.15, 0.6),
                    noise.uniform(0.0, core::f64::consts::TAU),
                );
            }
        }
        let mut rot_terms = [(0.0, 0.0, 0.0); 3];
        for r in rot_terms.iter_mut() {
            *r = (
                1.5_f64.to_radians(),
                core::f64::consts::TAU / noise.uniform(40.0, 90.0),
                noise.uniform(0.0, core::f64::consts::TAU),
            );
        }
        let mut path = RandomPath {
            mean_speed_mm_s,
            terms,
            rot_terms,
            scale: 1.0,
            du: 0.01,
            arc: Vec::new(),
        };
        // Scale the raw curve into the cube over the part that will be travelled (iterate: the
        // scale changes the arc length).
        let needed = mean_speed_mm_s * horizon_s * 1.5 + 1.0;
        for _ in 0..2 {
            // Table step: about 0.25 mm of arc, from the mean raw speed over a first stretch.
            let probe = 200.0;
            let mut length = 0.0;
            let mut prev = path.raw(0.0);
            for k in 1..=2000 {
                let p = path.raw(f64::from(k) * probe / 2000.0);
                length += (p - prev).norm();
                prev = p;
            }
            path.du = (0.25 * probe / length.max(1e-9)).clamp(1e-4, 1.0);
            path.build_arc(needed);
            let mut max = 1e-9_f64;
            for k in (0..path.arc.len()).step_by(10) {
                let p = path.raw(k as f64 * path.du);
                max = max.max(p.x.abs()).max(p.y.abs()).max(p.z.abs());
            }
            path.scale *= 0.5 * cube_mm / max;
        }
        path.build_arc(needed);
        Self::Random(Box::new(path))
    }

    /// The motion D(t) = ᴾ⁰T_P(t) at time `t_s` (module docs).
    pub fn offset(&self, t_s: f64) -> Isometry3<f64> {
        match self {
            Self::Still => Isometry3::identity(),
            Self::SlantedCircle {
                radius_mm,
                depth_mm,
                speed_mm_s,
                rotation_deg,
                pivot_mm,
                phases_deg,
            } => {
                let w = speed_mm_s / radius_mm;
                let tilt = (depth_mm / (2.0 * radius_mm)).clamp(-1.0, 1.0).asin();
                let (s, c) = (w * t_s).sin_cos();
                let p = Vector3::new(
                    radius_mm * (c - 1.0),
                    radius_mm * s * tilt.cos(),
                    radius_mm * s * tilt.sin(),
                );
                let a = rotation_deg.to_radians();
                let ang = |phase_deg: f64| {
                    let phase = phase_deg.to_radians();
                    a * ((w * t_s + phase).sin() - phase.sin())
                };
                let [roll, pitch, yaw] = phases_deg.map(ang);
                let r = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                about_pivot(p, r, *pivot_mm)
            }
            Self::Random(path) => {
                let p = path.position(t_s);
                let ang = |(a, w, ph): (f64, f64, f64)| a * ((w * t_s + ph).sin() - ph.sin());
                let [rx, ry, rz] = path.rot_terms;
                let r = UnitQuaternion::from_euler_angles(ang(rx), ang(ry), ang(rz));
                Isometry3::from_parts(Translation3::from(p), r)
            }
        }
    }

    /// The motion with the jerks added (their displacement in {P0}).
    pub fn offset_with(&self, t_s: f64, jerks: &[Jerk]) -> Isometry3<f64> {
        let mut d = self.offset(t_s);
        for j in jerks {
            d.translation.vector += j.offset(t_s);
        }
        d
    }
}

fn about_pivot(p: Vector3<f64>, r: UnitQuaternion<f64>, c: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p + c - r * c), r)
}

impl RandomPath {
    fn raw(&self, u: f64) -> Vector3<f64> {
        let mut p = Vector3::zeros();
        for (i, axis) in self.terms.iter().enumerate() {
            let mut x = 0.0;
            for (a, w, ph) in axis {
                x += a * ((w * u + ph).sin() - ph.sin());
            }
            if let Some(pi) = p.get_mut(i) {
                *pi = x * self.scale;
            }
        }
        p
    }

    fn build_arc(&mut self, needed_mm: f64) {
        // Step lengths along the raw curve.
        let mut steps = Vec::new();
        let mut total = 0.0;
        let mut prev = self.raw(0.0);
        let mut k = 1u32;
        while total < needed_mm && k < 50_000_000 {
            let p = self.raw(f64::from(k) * self.du);
            let ds = (p - prev).norm();
            total += ds;
            steps.push(ds);
            prev = p;
            k += 1;
        }
        // Local speed ∝ √(raw speed), clamped: the path slows down in its tight turns instead of
        // turning sharply at full speed. Normalized so that the mean speed is v̄.
        let mean = total / (steps.len().max(1) as f64);
        let mut clock = Vec::with_capacity(steps.len() + 1);
        clock.push(0.0);
        let mut t = 0.0;
        for ds in &steps {
            let g = (ds / mean.max(1e-12)).sqrt().clamp(0.3, 1.25);
            t += ds / g;
            clock.push(t);
        }
        let scale = if t > 0.0 {
            total / (self.mean_speed_mm_s * t)
        } else {
            1.0
        };
        for c in clock.iter_mut() {
            *c *= scale;
        }
        self.arc = clock;
    }

    fn position(&self, t: f64) -> Vector3<f64> {
        let s = t;
        if !(s > 0.0) {
            return Vector3::zeros();
        }
        let k = self.arc.partition_point(|a| *a < s);
        let (Some(hi), Some(lo)) = (
            self.arc.get(k),
            k.checked_sub(1).and_then(|j| self.arc.get(j)),
        ) else {
            let last = self.arc.len().saturating_sub(1);
            return self.raw(last as f64 * self.du);
        };
        let frac = if hi > lo { (s - lo) / (hi - lo) } else { 0.0 };
        self.raw(((k - 1) as f64 + frac) * self.du)
    }
}
