//! The paper's PTM accuracy test on the bench (Table III), std only: a built
//! [`PtmUnit`] tracked by the [`Tracker`] against the robot's encoders.
//!
//! # The bench
//! The bite block (frame {A}) is fixed in a jig at ᴿT_A; {R} is the ROBOT BASE frame (the
//! simulation's {G}). The robot carries the PTM base {B} through the PTM's workspace along a
//! [`BenchTrajectory`]; its poses ᴿT_B(k) = ᴿT_A · ᴮT_A(k)⁻¹ are exact (the encoders). At each
//! sample the unit's six strings are read ([`PtmUnit::read`], then the 20-bit quantisation of
//! [`PtmSensorConfig`]), passed through the reading correction `correct` (the identity for the
//! raw test; a calibration's inverse model later), and the tracker, which solves with
//! `tracker_geometry` (the NOMINAL Table I geometry for the paper's test), estimates ᴮT_A(k).
//!
//! Registration is what the bench can do: the robot holds the first pose while
//! [`REGISTRATION_SAMPLES`] readings are taken, the tracker is registered on their mean
//! ([`Tracker::register`]) and the jig is taken as ᴿT_A_est = ᴿT_B(0) · ᴮT_A_ptm(0). From then
//! on the PTM-derived robot pose is ᴿT_B_ptm(k) = ᴿT_A_est · ᴮT_A_ptm(k)⁻¹ and it is compared
//! with the encoders' ᴿT_B(k):
//! - translation error e = t_ptm − t_enc, mm, in the axes of {R} (the origin of {B});
//! - rotation error: the rotation vector of R_ptm · R_encᵀ (an error applied on the left, so
//!   also in the axes of {R}), degrees.
//!
//! The figures ([`Figures`]) are the mean absolute value of each component, the mean 3-D norm
//! ("combined") and the largest norm, over every sample after the first (the first is zero by
//! construction). A sample the tracker refuses is counted in [`AccuracyReport::refused`] and
//! left out.
//!
//! # The trajectory ([`TrajectoryConfig::default`], [`bench_trajectory`])
//! ᴮT_A(k) = Trans(ᴮt_A⁰ + d(t)) · Rot(ω(t)) with ᴮT_A⁰ the nominal pose (every string
//! mid-stroke) and six incommensurate sines starting at 0 (a Lissajous figure that fills the
//! box): d = (12 sin 2πf₀t, 8 sin 2π·1.31f₀t, 8 sin 2π·1.73f₀t) mm along x, y, z of {B}
//! and ω = (6° sin 2π·2.27f₀t, 6° sin 2π·2.89f₀t, 6° sin 2π·3.61f₀t) about x, y, z (a
//! rotation vector, about the anchor origin), f₀ = 0.05 Hz, 60 s at 500 Hz (30 000 samples).
//! The jig ᴿT_A is a translation (250, 0, 200) mm: at the start the axes of {R}, {B} and {A}
//! are parallel, so the x, y, z of the figures are those of the PTM (x: out of the base
//! plane, toward the bite block). [`bench_trajectory`] refuses a trajectory that takes a
//! nominal string more than [`TrajectoryConfig::max_excursion_mm`] (default 18 mm, 1 mm inside
//! the ±19 mm stroke to leave room for the unit's own errors) from its start length.

use std::vec::Vec;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::ptm_unit::PtmUnit;
use super::sensors::PtmSensorConfig;
use crate::host::rng::Noise;
use crate::ptm::{Geometry, PtmError, STRINGS, Tracker, TrackerConfig};

/// The bench trajectory's settings (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryConfig {
    /// Amplitudes of the translation along x, y, z of {B}, mm.
    pub translation_mm: [f64; 3],
    /// Amplitudes of the rotation vector's components about x, y, z, degrees.
    pub rotation_deg: [f64; 3],
    /// Base frequency f₀ of the sines, Hz.
    pub base_hz: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// ᴿT_A: the jig's pose of the bite block in the robot base, mm.
    pub jig: Isometry3<f64>,
    /// Largest allowed change of a nominal string from its start length, mm.
    pub max_excursion_mm: f64,
}

impl Default for TrajectoryConfig {
    /// The trajectory of the module docs.
    ///
    /// ```
    /// use endoctl::host::sim::ptm_accuracy::TrajectoryConfig;
    /// let c = TrajectoryConfig::default();
    /// assert_eq!(c.translation_mm, [12.0, 8.0, 8.0]);
    /// assert_eq!(c.rate_hz, 500.0);
    /// ```
    fn default() -> Self {
        Self {
            translation_mm: [12.0, 8.0, 8.0],
            rotation_deg: [6.0, 6.0, 6.0],
            base_hz: 0.05,
            duration_s: 60.0,
            rate_hz: 500.0,
            jig: Isometry3::translation(250.0, 0.0, 200.0),
            max_excursion_mm: 18.0,
        }
    }
}

/// Frequency ratios of the six sines (x, y, z, about x, about y, about z).
const RATIOS: [f64; 6] = [1.0, 1.31, 1.73, 2.27, 2.89, 3.61];

/// A trajectory that leaves the stroke ([`bench_trajectory`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrokeExceeded {
    /// Sample index.
    pub sample: usize,
    /// String (0 = s1).
    pub string: usize,
    /// Change of that string from its start length, mm.
    pub excursion_mm: f64,
}

/// The bench's poses: the jig and the anchor in the PTM base at every sample.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchTrajectory {
    /// ᴿT_A, mm.
    pub jig: Isometry3<f64>,
    /// ᴮT_A(k), mm; the first is the start (registration) pose.
    pub anchor_in_base: Vec<Isometry3<f64>>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
}

impl BenchTrajectory {
    /// ᴿT_B(k) = ᴿT_A · ᴮT_A(k)⁻¹: the encoders' pose of the PTM base at sample `k` (mm);
    /// `None` past the end.
    pub fn robot_pose(&self, k: usize) -> Option<Isometry3<f64>> {
        self.anchor_in_base
            .get(k)
            .map(|b_a| self.jig * b_a.inverse())
    }

    /// The largest change of any string of `geometry` from its start length over the
    /// trajectory, mm.
    pub fn max_excursion_mm(&self, geometry: &Geometry<f64>) -> f64 {
        let Some(first) = self.anchor_in_base.first() else {
            return 0.0;
        };
        let l0 = geometry.string_lengths(first);
        self.anchor_in_base
            .iter()
            .flat_map(|p| {
                let l = geometry.string_lengths(p);
                (0..STRINGS).map(move |i| (l.get(i).copied().unwrap_or(0.0), i))
            })
            .map(|(l, i)| (l - l0.get(i).copied().unwrap_or(l)).abs())
            .fold(0.0, f64::max)
    }
}

/// The bench trajectory of `config` about `nominal`'s nominal pose (module docs), or the first
/// sample where a string of `nominal` leaves ± `max_excursion_mm` of its start length.
///
/// ```
/// use endoctl::host::sim::ptm_accuracy::{TrajectoryConfig, bench_trajectory};
/// let g = endoctl::ptm::Geometry::<f64>::posterior();
/// let t = bench_trajectory(&TrajectoryConfig::default(), &g).unwrap();
/// assert_eq!(t.anchor_in_base.len(), 30_000);
/// assert!(t.max_excursion_mm(&g) < 18.0);
/// ```
pub fn bench_trajectory(
    config: &TrajectoryConfig,
    nominal: &Geometry<f64>,
) -> Result<BenchTrajectory, StrokeExceeded> {
    let start = nominal.nominal_pose();
    let l0 = nominal.string_lengths(&start);
    let n = (config.duration_s * config.rate_hz).round().max(1.0) as usize;
    let [ax, ay, az] = config.translation_mm;
    let [rx, ry, rz] = config.rotation_deg.map(f64::to_radians);
    let [f0, f1, f2, f3, f4, f5] = RATIOS.map(|r| core::f64::consts::TAU * r * config.base_hz);
    let mut poses = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 / config.rate_hz;
        let d = Vector3::new(
            ax * (f0 * t).sin(),
            ay * (f1 * t).sin(),
            az * (f2 * t).sin(),
        );
        let w = Vector3::new(
            rx * (f3 * t).sin(),
            ry * (f4 * t).sin(),
            rz * (f5 * t).sin(),
        );
        let pose = Isometry3::from_parts(
            Translation3::from(start.translation.vector + d),
            UnitQuaternion::from_scaled_axis(w) * start.rotation,
        );
        let l = nominal.string_lengths(&pose);
        for (i, (a, b)) in l.iter().zip(&l0).enumerate() {
            if !((a - b).abs() <= config.max_excursion_mm) {
                return Err(StrokeExceeded {
                    sample: k,
                    string: i,
                    excursion_mm: a - b,
                });
            }
        }
        poses.push(pose);
    }
    Ok(BenchTrajectory {
        jig: config.jig,
        anchor_in_base: poses,
        rate_hz: config.rate_hz,
    })
}

/// Table III's kind of figures (module docs for the frames and definitions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// Mean absolute translation error along x, y, z of {R}, mm.
    pub e_mm: [f64; 3],
    /// Mean norm of the translation error, mm.
    pub combined_mm: f64,
    /// Largest norm of the translation error, mm.
    pub max_mm: f64,
    /// Mean absolute rotation-vector component about x, y, z of {R}, degrees.
    pub e_deg: [f64; 3],
    /// Mean rotation angle, degrees.
    pub combined_deg: f64,
    /// Largest rotation angle, degrees.
    pub max_deg: f64,
}

/// The paper's Table III (bench, mean absolute errors). The paper gives the largest position
/// error (1.0 mm, at the workspace edge) but no largest rotation: `max_deg` is NaN.
pub const TABLE_III: Figures = Figures {
    e_mm: [0.13, 0.33, 0.26],
    combined_mm: 0.53,
    max_mm: 1.0,
    e_deg: [0.29, 0.30, 0.47],
    combined_deg: 0.73,
    max_deg: f64::NAN,
};

impl Figures {
    /// The mean of each figure over `runs` (all zero for none).
    ///
    /// ```
    /// use endoctl::host::sim::ptm_accuracy::{Figures, TABLE_III};
    /// let mut a = TABLE_III;
    /// a.max_deg = 1.0;
    /// let m = Figures::mean(&[a, a]);
    /// assert!((m.combined_mm - 0.53).abs() < 1e-12);
    /// ```
    pub fn mean(runs: &[Figures]) -> Figures {
        let n = runs.len().max(1) as f64;
        let sum3 = |f: fn(&Figures) -> [f64; 3]| {
            let mut s = [0.0; 3];
            for r in runs {
                for (a, b) in s.iter_mut().zip(f(r)) {
                    *a += b / n;
                }
            }
            s
        };
        let sum = |f: fn(&Figures) -> f64| runs.iter().map(f).sum::<f64>() / n;
        Figures {
            e_mm: sum3(|r| r.e_mm),
            combined_mm: sum(|r| r.combined_mm),
            max_mm: sum(|r| r.max_mm),
            e_deg: sum3(|r| r.e_deg),
            combined_deg: sum(|r| r.combined_deg),
            max_deg: sum(|r| r.max_deg),
        }
    }
}

/// What [`accuracy`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccuracyReport {
    /// The figures over the compared samples.
    pub figures: Figures,
    /// Samples compared (all but the registration sample and the refused ones).
    pub samples: usize,
    /// Samples the tracker refused.
    pub refused: usize,
}

/// Readings at the start pose whose mean the bench registers on (0.5 s at 500 Hz, the robot at
/// rest).
pub const REGISTRATION_SAMPLES: usize = 250;

/// Runs the bench test of the module docs: `unit` read along `trajectory` (noise from `noise`,
/// six normals per sample), each reading quantised to the 20-bit step of [`PtmSensorConfig`]
/// and passed through `correct`, tracked with `tracker_geometry` and the default
/// [`TrackerConfig`], registered on the mean of [`REGISTRATION_SAMPLES`] readings at the first pose. An error only if the registration
/// solve fails (or the trajectory is empty).
///
/// ```
/// use endoctl::host::{rng::Noise, sim::{ptm_accuracy::*, ptm_unit::{PtmUnit, PtmUnitErrors}}};
/// let g = endoctl::ptm::Geometry::<f64>::posterior();
/// let mut c = TrajectoryConfig::default();
/// c.duration_s = 2.0;
/// let t = bench_trajectory(&c, &g).unwrap();
/// let mut n = Noise::new(1);
/// let unit = PtmUnit::draw(&g, &PtmUnitErrors::none(), 0, &mut n);
/// let r = accuracy(&unit, &g, |x| *x, &t, &mut n).unwrap();
/// assert_eq!(r.refused, 0);
/// assert!(r.figures.max_mm < 1e-3);
/// ```
pub fn accuracy(
    unit: &PtmUnit,
    tracker_geometry: &Geometry<f64>,
    correct: impl Fn(&[f64; STRINGS]) -> [f64; STRINGS],
    trajectory: &BenchTrajectory,
    noise: &mut Noise,
) -> Result<AccuracyReport, PtmError> {
    accuracy_with(
        unit,
        tracker_geometry,
        correct,
        trajectory,
        &TestProtocol::continuous(),
        noise,
    )
}

/// How the bench test samples its trajectory: every pose with one reading
/// ([`continuous`](Self::continuous), the Table III test of [`accuracy`]), or every n-th pose
/// held while several readings are averaged ([`held`](Self::held), a static test in the manner
/// of ISO 9283's pose accuracy, measured at rest). Averaging k readings divides the strings'
/// white noise by √k, so the held test resolves errors below the continuous test's noise floor.
/// Between the compared poses the tracker follows the trajectory on single readings, as on the
/// continuous test (fed only the compared poses, its 2 mm, 2° jump check would refuse a unit's
/// pose 100 samples on); only the compared poses count in the figures and in `refused`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TestProtocol {
    /// Poses of the trajectory between two compared poses (1: every pose); ≥ 1.
    pub pose_every: usize,
    /// Readings averaged at each compared pose (1: a single reading); ≥ 1.
    pub readings_per_pose: usize,
}

impl TestProtocol {
    /// Every pose, one reading each.
    ///
    /// ```
    /// use endoctl::host::sim::ptm_accuracy::TestProtocol;
    /// assert_eq!(TestProtocol::continuous().readings_per_pose, 1);
    /// ```
    pub const fn continuous() -> Self {
        Self {
            pose_every: 1,
            readings_per_pose: 1,
        }
    }

    /// Every `pose_every`-th pose, held for `readings_per_pose` readings whose mean is tracked.
    ///
    /// ```
    /// use endoctl::host::sim::ptm_accuracy::TestProtocol;
    /// let p = TestProtocol::held(100, 100);
    /// assert_eq!((p.pose_every, p.readings_per_pose), (100, 100));
    /// ```
    pub const fn held(pose_every: usize, readings_per_pose: usize) -> Self {
        Self {
            pose_every,
            readings_per_pose,
        }
    }
}

/// [`accuracy`] with a [`TestProtocol`]; `continuous()` gives exactly [`accuracy`]'s figures. A
/// zero in the protocol is [`PtmError::InvalidConfig`] naming it.
///
/// ```
/// use endoctl::host::{rng::Noise, sim::{ptm_accuracy::*, ptm_unit::{PtmUnit, PtmUnitErrors}}};
/// let g = endoctl::ptm::Geometry::<f64>::posterior();
/// let mut c = TrajectoryConfig::default();
/// c.duration_s = 4.0;
/// let t = bench_trajectory(&c, &g).unwrap();
/// let unit = PtmUnit::draw(&g, &PtmUnitErrors::none().with_noise(0.0033), 0, &mut Noise::new(1));
/// let run = |p: &TestProtocol| accuracy_with(&unit, &g, |x| *x, &t, p, &mut Noise::new(2));
/// let continuous = run(&TestProtocol::continuous()).unwrap().figures.combined_mm;
/// let held = run(&TestProtocol::held(20, 100)).unwrap().figures.combined_mm;
/// assert!(held < 0.2 * continuous, "{held} {continuous}");
/// assert!(run(&TestProtocol::held(0, 10)).is_err());
/// ```
pub fn accuracy_with(
    unit: &PtmUnit,
    tracker_geometry: &Geometry<f64>,
    correct: impl Fn(&[f64; STRINGS]) -> [f64; STRINGS],
    trajectory: &BenchTrajectory,
    protocol: &TestProtocol,
    noise: &mut Noise,
) -> Result<AccuracyReport, PtmError> {
    if protocol.pose_every == 0 {
        return Err(PtmError::InvalidConfig {
            field: "protocol.pose_every",
        });
    }
    if protocol.readings_per_pose == 0 {
        return Err(PtmError::InvalidConfig {
            field: "protocol.readings_per_pose",
        });
    }
    let quantum = PtmSensorConfig::default().quantum_mm;
    let measure = |pose: &Isometry3<f64>, noise: &mut Noise| {
        let raw = unit
            .read(pose, noise)
            .map(|x| (x / quantum).round() * quantum);
        correct(&raw)
    };
    let mut tracker = Tracker::new(
        *tracker_geometry,
        TrackerConfig::default(),
        tracker_geometry.nominal_pose(),
    )?;
    let (Some(first), Some(r_b0)) = (trajectory.anchor_in_base.first(), trajectory.robot_pose(0))
    else {
        return Err(PtmError::InvalidConfig {
            field: "trajectory",
        });
    };
    // The bench holds the start pose for REGISTRATION_SAMPLES readings and registers on their
    // mean: one noisy sample would make its noise a constant pose error of the whole run.
    let mut mean = [0.0; STRINGS];
    for _ in 0..REGISTRATION_SAMPLES {
        for (m, l) in mean.iter_mut().zip(measure(first, noise)) {
            *m += l / REGISTRATION_SAMPLES as f64;
        }
    }
    let registered = tracker.register(&mean)?;
    let r_a_est = r_b0 * registered.pose;
    let mut sum_mm = [0.0; 3];
    let mut sum_deg = [0.0; 3];
    let (mut sum_norm, mut sum_angle, mut max_mm, mut max_deg) = (0.0, 0.0, 0.0_f64, 0.0_f64);
    let (mut samples, mut refused) = (0usize, 0usize);
    for (b_a, k) in trajectory.anchor_in_base.iter().zip(0usize..).skip(1) {
        // Between the compared poses the tracker follows the moving robot on single readings,
        // as it does on the continuous test; those samples are not compared.
        let compared = (k - 1) % protocol.pose_every == 0;
        if !compared {
            let _ = tracker.update(&measure(b_a, noise));
            continue;
        }
        let lengths = if protocol.readings_per_pose == 1 {
            measure(b_a, noise)
        } else {
            let k_readings = protocol.readings_per_pose as f64;
            let mut mean = [0.0; STRINGS];
            for _ in 0..protocol.readings_per_pose {
                for (m, l) in mean.iter_mut().zip(measure(b_a, noise)) {
                    *m += l / k_readings;
                }
            }
            mean
        };
        let Ok(est) = tracker.update(&lengths) else {
            refused += 1;
            continue;
        };
        let Some(r_b) = trajectory.robot_pose(k) else {
            continue;
        };
        let r_b_ptm = r_a_est * est.pose.inverse();
        let e = r_b_ptm.translation.vector - r_b.translation.vector;
        let w = (r_b_ptm.rotation * r_b.rotation.inverse())
            .scaled_axis()
            .map(f64::to_degrees);
        for (s, x) in sum_mm.iter_mut().zip(e.iter()) {
            *s += x.abs();
        }
        for (s, x) in sum_deg.iter_mut().zip(w.iter()) {
            *s += x.abs();
        }
        sum_norm += e.norm();
        sum_angle += w.norm();
        max_mm = max_mm.max(e.norm());
        max_deg = max_deg.max(w.norm());
        samples += 1;
    }
    let n = samples.max(1) as f64;
    Ok(AccuracyReport {
        figures: Figures {
            e_mm: sum_mm.map(|s| s / n),
            combined_mm: sum_norm / n,
            max_mm,
            e_deg: sum_deg.map(|s| s / n),
            combined_deg: sum_angle / n,
            max_deg,
        },
        samples,
        refused,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::sim::ptm_unit::PtmUnitErrors;

    fn short() -> BenchTrajectory {
        let c = TrajectoryConfig {
            duration_s: 20.0,
            rate_hz: 50.0,
            ..TrajectoryConfig::default()
        };
        bench_trajectory(&c, &Geometry::posterior()).unwrap()
    }

    #[test]
    fn the_default_trajectory_stays_in_the_stroke_and_covers_the_workspace() {
        let g = Geometry::<f64>::posterior();
        let t = bench_trajectory(&TrajectoryConfig::default(), &g).unwrap();
        assert!(t.max_excursion_mm(&g) <= 18.0);
        let start = g.nominal_pose();
        let (mut dx, mut angle) = (0.0_f64, 0.0_f64);
        for p in &t.anchor_in_base {
            dx = dx.max((p.translation.vector - start.translation.vector).x.abs());
            angle = angle.max(p.rotation.angle().to_degrees());
        }
        assert!(dx > 11.0 && angle > 6.0, "{dx} {angle}");
        // ᴿT_B(0) · ᴮT_A(0) is the jig.
        let r_b0 = t.robot_pose(0).unwrap();
        assert!(
            (r_b0 * start)
                .translation
                .vector
                .metric_distance(&t.jig.translation.vector)
                < 1e-9
        );
        let too_far = TrajectoryConfig {
            translation_mm: [30.0, 0.0, 0.0],
            ..TrajectoryConfig::default()
        };
        assert!(bench_trajectory(&too_far, &g).is_err());
    }

    #[test]
    fn an_exact_unit_measures_the_noise_and_a_built_unit_clearly_more() {
        let g = Geometry::<f64>::posterior();
        let t = short();
        let mut n = Noise::new(21);
        let exact = PtmUnit::draw(&g, &PtmUnitErrors::none().with_noise(0.0033), 0, &mut n);
        let r = accuracy(&exact, &g, |x| *x, &t, &mut n).unwrap();
        assert_eq!(r.refused, 0);
        assert_eq!(r.samples, t.anchor_in_base.len() - 1);
        // 3.3 µm string noise (in every sample and in the registration): some 0.03 mm and
        // 0.06°.
        assert!(r.figures.combined_mm < 0.05, "{:?}", r.figures);
        assert!(r.figures.combined_deg < 0.1, "{:?}", r.figures);
        let built = PtmUnit::draw(&g, &PtmUnitErrors::default(), 1, &mut n);
        let b = accuracy(&built, &g, |x| *x, &t, &mut n).unwrap();
        assert_eq!(b.refused, 0);
        assert!(
            b.figures.combined_mm > 5.0 * r.figures.combined_mm,
            "{:?} {:?}",
            b.figures,
            r.figures
        );
        assert!(b.figures.combined_deg > 5.0 * r.figures.combined_deg);
        // The unit's own geometry and an inverse reading model undo its errors (down to the
        // unmodelled cyclic term and the noise).
        let inverse = |raw: &[f64; STRINGS]| {
            let mut l = [0.0; STRINGS];
            for (i, (li, r)) in l.iter_mut().zip(raw).enumerate() {
                let (o, gi, c, m) = (
                    built.offset_mm()[i],
                    built.gain()[i],
                    built.quadratic_per_mm()[i],
                    built.reference_mm()[i],
                );
                // Three Newton steps on o + g l + c (l − m)² = r.
                let mut x = (r - o) / gi;
                for _ in 0..3 {
                    let f = o + gi * x + c * (x - m).powi(2) - r;
                    x -= f / (gi + 2.0 * c * (x - m));
                }
                *li = x;
            }
            l
        };
        let cal = accuracy(&built, &built.true_geometry(), inverse, &t, &mut n).unwrap();
        assert!(
            cal.figures.combined_mm < 0.2 * b.figures.combined_mm,
            "{:?}",
            cal.figures
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_report() {
        let g = Geometry::<f64>::posterior();
        let t = short();
        let run = || {
            let mut n = Noise::new(5);
            let u = PtmUnit::draw(&g, &PtmUnitErrors::default(), 3, &mut n);
            accuracy(&u, &g, |x| *x, &t, &mut n).unwrap()
        };
        assert_eq!(run(), run());
    }
}
