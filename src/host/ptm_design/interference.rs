//! String interference along a random trajectory (Fig. 7b; std only), with the paper's
//! trajectory test (warm-started forward kinematics along the same motion) on the side.
//!
//! The file tip wanders through the required cylinder with the file tilted within the cone,
//! along smooth segments between random waypoints: each segment follows the smoothstep profile
//! 3τ² − 2τ³, whose peak speed is 1.5 × its mean, and lasts long enough that the tip speed never
//! exceeds `max_speed_mm_s` and the tilt rate never exceeds `max_tilt_rate_deg_s`. At every sample
//! the 24 distances of Eq. 10 are computed, and the pose is solved from the six lengths starting
//! at the previous estimate.

use std::vec::Vec;

use nalgebra::{Isometry3, Vector3};

use super::{DesignError, DesignModel, Handpiece, PAIRS, Pair, Placement, PoseSetSpec, positive};
use crate::host::rng::Noise;
use crate::ptm::{Geometry, STRINGS, Solver};

/// Trajectory parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct TrajectorySpec {
    /// Duration, s. Paper: 5000 s.
    pub duration_s: f64,
    /// Sample period, s. Paper: 0.01 s.
    pub dt_s: f64,
    /// Largest tip speed, mm/s. Paper: 2.5 mm/s.
    pub max_speed_mm_s: f64,
    /// Largest tilt rate, deg/s.
    pub max_tilt_rate_deg_s: f64,
    /// The region (cylinder and tilt cone; the steps are not used).
    pub region: PoseSetSpec,
    /// Seed of the waypoints.
    pub seed: u64,
    /// Newton tolerance, mm. Paper: 1e-10.
    pub tolerance_mm: f64,
    /// Keep one point of the distance series every this many samples (≥ 1).
    pub series_every: usize,
}

impl TrajectorySpec {
    /// The paper's test: 5000 s at 100 Hz, ≤ 2.5 mm/s, tilt rate ≤ 5°/s, the S1 cylinder and cone.
    ///
    /// ```
    /// let s = endoctl::host::ptm_design::TrajectorySpec::paper();
    /// assert_eq!((s.duration_s / s.dt_s).round() as usize, 500_000);
    /// ```
    pub fn paper() -> Self {
        Self {
            duration_s: 5000.0,
            dt_s: 0.01,
            max_speed_mm_s: 2.5,
            max_tilt_rate_deg_s: 5.0,
            region: PoseSetSpec::paper(),
            seed: 1,
            tolerance_mm: 1e-10,
            series_every: 100,
        }
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(self.duration_s, "TrajectorySpec::duration_s")?;
        positive(self.dt_s, "TrajectorySpec::dt_s")?;
        positive(self.max_speed_mm_s, "TrajectorySpec::max_speed_mm_s")?;
        positive(
            self.max_tilt_rate_deg_s,
            "TrajectorySpec::max_tilt_rate_deg_s",
        )?;
        positive(self.tolerance_mm, "TrajectorySpec::tolerance_mm")?;
        if self.series_every == 0 {
            return Err(DesignError::InvalidParameter {
                field: "TrajectorySpec::series_every",
            });
        }
        self.region.validate()
    }
}

/// A finished interference run.
#[derive(Clone, Debug, PartialEq)]
pub struct InterferenceReport {
    /// Samples taken.
    pub samples: usize,
    /// Smallest distance of each pair over the run, mm, in the order of [`PAIRS`].
    pub pair_min_mm: [f64; 24],
    /// Smallest string/handpiece-edge distance, mm, and its pair.
    pub min_string_handpiece: (f64, Pair),
    /// Smallest string/string distance, mm, and its pair.
    pub min_string_string: (f64, Pair),
    /// Samples at which a string passed through the prism.
    pub penetrations: usize,
    /// Decimated series (time s, smallest string/edge distance mm, smallest string/string mm).
    pub series: Vec<(f64, f64, f64)>,
    /// Largest position error of the warm-started solver along the run, mm.
    pub fk_max_error_mm: f64,
    /// Largest orientation error, deg.
    pub fk_max_error_deg: f64,
    /// Samples where the solver failed.
    pub fk_failures: usize,
    /// Mean Newton iterations per sample.
    pub fk_mean_iterations: f64,
    /// Largest tip speed actually sampled, mm/s.
    pub max_speed_mm_s: f64,
}

#[derive(Clone, Copy)]
struct Waypoint {
    tip: Vector3<f64>,
    roll: f64,
    pitch: f64,
}

fn waypoint(rng: &mut Noise, r: &PoseSetSpec) -> Waypoint {
    let tip = loop {
        let x = rng.uniform(-r.radius_mm, r.radius_mm);
        let y = rng.uniform(-r.radius_mm, r.radius_mm);
        if x * x + y * y <= r.radius_mm * r.radius_mm {
            break Vector3::new(x, y, rng.uniform(r.depth_min_mm, r.depth_max_mm));
        }
    };
    let t = r.tilt_max_deg.to_radians();
    let (roll, pitch) = loop {
        let a = rng.uniform(-t, t);
        let b = rng.uniform(-t, t);
        if a * a + b * b <= t * t {
            break (a, b);
        }
    };
    Waypoint { tip, roll, pitch }
}

/// Runs the trajectory for `geometry` with the file placed by `placement` and the `handpiece`.
///
/// ```
/// use endoctl::ptm::Geometry;
/// use endoctl::host::ptm_design::{interference, Handpiece, Placement, TrajectorySpec};
/// let mut spec = TrajectorySpec::paper();
/// spec.duration_s = 20.0;
/// let g = Geometry::<f64>::posterior();
/// let r = interference(&g, &Placement::table_i(), &Handpiece::table_i_default(), &spec).unwrap();
/// assert_eq!(r.samples, 2001);
/// assert!(r.min_string_handpiece.0 > 0.0 && r.fk_failures == 0);
/// ```
pub fn interference(
    geometry: &Geometry<f64>,
    placement: &Placement,
    handpiece: &Handpiece,
    spec: &TrajectorySpec,
) -> Result<InterferenceReport, DesignError> {
    spec.validate()?;
    let region = &spec.region;
    let registered = placement.anchor_pose(&region.centre(), 0.0, 0.0);
    let model = DesignModel::new(geometry, handpiece, &registered)?;
    let mut rng = Noise::stream(spec.seed, 0);
    let mut from = Waypoint {
        tip: region.centre(),
        roll: 0.0,
        pitch: 0.0,
    };
    let mut to = waypoint(&mut rng, region);
    let duration = |a: &Waypoint, b: &Waypoint| {
        let d = (b.tip - a.tip).norm() / (spec.max_speed_mm_s / 1.5);
        let ang = ((b.roll - a.roll).powi(2) + (b.pitch - a.pitch).powi(2))
            .sqrt()
            .to_degrees();
        (d.max(ang / (spec.max_tilt_rate_deg_s / 1.5))).max(spec.dt_s)
    };
    let mut t0 = 0.0;
    let mut seg = duration(&from, &to);
    let samples = (spec.duration_s / spec.dt_s).round() as usize + 1;
    let mut pair_min = [f64::INFINITY; 24];
    let mut penetrations = 0;
    let mut series = Vec::new();
    let mut solver = Solver::new();
    let mut estimate = registered;
    let (mut max_mm, mut max_deg, mut failures, mut iters) = (0.0f64, 0.0f64, 0usize, 0u64);
    let mut prev_tip: Option<Vector3<f64>> = None;
    let mut max_speed = 0.0f64;
    for k in 0..samples {
        let t = k as f64 * spec.dt_s;
        while t >= t0 + seg {
            t0 += seg;
            from = to;
            to = waypoint(&mut rng, region);
            seg = duration(&from, &to);
        }
        let tau = ((t - t0) / seg).clamp(0.0, 1.0);
        let s = tau * tau * (3.0 - 2.0 * tau);
        let tip = from.tip + (to.tip - from.tip) * s;
        let roll = from.roll + (to.roll - from.roll) * s;
        let pitch = from.pitch + (to.pitch - from.pitch) * s;
        if let Some(p) = prev_tip {
            max_speed = max_speed.max((tip - p).norm() / spec.dt_s);
        }
        prev_tip = Some(tip);
        let pose: Isometry3<f64> = placement.anchor_pose(&tip, roll, pitch);
        let r = pose.rotation.to_rotation_matrix().into_inner();
        let ra = model.rotate(&r);
        let (p, l, _) = model.strings(&ra, &pose.translation.vector);
        let (d, pen) = model.all_distances(&p);
        penetrations += usize::from(pen);
        for (m, x) in pair_min.iter_mut().zip(&d) {
            *m = m.min(*x);
        }
        if k % spec.series_every == 0 {
            let (ss, sh) = d.split_at(6);
            let f = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
            series.push((t, f(sh), f(ss)));
        }
        let lengths: [f64; STRINGS] = l;
        match solver.solve(geometry, &lengths, &estimate, spec.tolerance_mm, 50) {
            Ok(sol) => {
                estimate = sol.pose;
                iters += u64::from(sol.iterations);
                max_mm = max_mm.max((sol.pose.translation.vector - pose.translation.vector).norm());
                max_deg = max_deg.max(
                    (sol.pose.rotation * pose.rotation.inverse())
                        .angle()
                        .to_degrees(),
                );
            }
            Err(_) => {
                failures += 1;
                estimate = pose;
            }
        }
    }
    let pick = |range: core::ops::Range<usize>| {
        let mut best = (f64::INFINITY, Pair::Strings(0, 1));
        for (d, p) in pair_min
            .iter()
            .zip(PAIRS)
            .skip(range.start)
            .take(range.len())
        {
            if *d < best.0 {
                best = (*d, p);
            }
        }
        best
    };
    Ok(InterferenceReport {
        samples,
        pair_min_mm: pair_min,
        min_string_handpiece: pick(6..24),
        min_string_string: pick(0..6),
        penetrations,
        series,
        fk_max_error_mm: max_mm,
        fk_max_error_deg: max_deg,
        fk_failures: failures,
        fk_mean_iterations: iters as f64 / samples.max(1) as f64,
        max_speed_mm_s: max_speed,
    })
}
