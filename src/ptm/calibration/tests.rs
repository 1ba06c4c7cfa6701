//! Synthetic units: a generator of built PTMs (perturbed points, offsets, gains, quadratic terms,
//! 3.3 µm pot noise), bench poses within ±15 mm / ±10° of the nominal pose inside the ±19 mm
//! stroke, identification, and the tracker error with and without the calibration.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::ptm::Solver;

/// A test pose: (ᴮT_A of the true unit, ᴿT_B).
type Pose = (Isometry3<f64>, Isometry3<f64>);

const SIGMA_MM: f64 = 0.0033;
const HALF_STROKE_MM: f64 = 19.0;

/// SplitMix64 with Box–Muller: a tiny deterministic generator (no std needed).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn normal(&mut self) -> f64 {
        let u = self.unit().max(1e-300);
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (core::f64::consts::TAU * v).cos()
    }
    fn vector(&mut self, half: f64) -> Vector3<f64> {
        Vector3::new(
            self.uniform(-half, half),
            self.uniform(-half, half),
            self.uniform(-half, half),
        )
    }
}

/// A built unit: its true geometry (in the true {A}), reading model and jig pose.
#[derive(Clone, Copy, Debug)]
struct Unit {
    truth: Geometry<f64>,
    offset: [f64; 6],
    gain: [f64; 6],
    quad: [f64; 6],
    reference: [f64; 6],
    jig: Isometry3<f64>,
    /// The jig's drawing: the true jig pose off by about 0.5 mm / 0.3°.
    jig_guess: Isometry3<f64>,
    /// Amplitude of an unmodelled periodic linearity error of the pots, mm (period 7 mm).
    ripple_mm: f64,
}

fn make_unit(seed: u64, quadratic: bool) -> Unit {
    let mut rng = Rng(seed);
    let nominal = Geometry::<f64>::posterior();
    let anchors = nominal.anchors().map(|a| a + rng.vector(0.3));
    let bases = nominal.bases().map(|b| b + rng.vector(0.3));
    let truth = Geometry::new(anchors, bases).unwrap();
    let offset = core::array::from_fn(|_| rng.uniform(-0.2, 0.2));
    let gain = core::array::from_fn(|_| 1.0 + rng.uniform(-0.003, 0.003));
    let quad = core::array::from_fn(|_| {
        if quadratic {
            rng.uniform(-2e-4, 2e-4)
        } else {
            0.0
        }
    });
    let jig = Isometry3::from_parts(
        Translation3::new(320.0, -40.0, 180.0),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0),
    );
    let err = Isometry3::from_parts(
        Translation3::from(rng.vector(0.3)),
        UnitQuaternion::from_scaled_axis(rng.vector(0.3f64.to_radians())),
    );
    Unit {
        truth,
        offset,
        gain,
        quad,
        reference: nominal.string_lengths(&nominal.nominal_pose()),
        jig,
        jig_guess: jig * err,
        ripple_mm: 0.0,
    }
}

impl Unit {
    /// Raw readings at a base pose (robot frame) with pot noise σ.
    fn raw(&self, base: &Isometry3<f64>, rng: &mut Rng, sigma: f64) -> [f64; 6] {
        core::array::from_fn(|i| {
            let p = self.jig * nalgebra::Point3::from(self.truth.anchors()[i]);
            let b = base * nalgebra::Point3::from(self.truth.bases()[i]);
            let d = (p - b).norm();
            let e = d - self.reference[i];
            let ripple = self.ripple_mm * (core::f64::consts::TAU * d / 7.0).sin();
            self.offset[i] + self.gain[i] * d + self.quad[i] * e * e + ripple + sigma * rng.normal()
        })
    }

    /// Anchor points in the robot frame (gauge-free).
    fn points(&self) -> [Vector3<f64>; 6] {
        self.truth
            .anchors()
            .map(|a| (self.jig * nalgebra::Point3::from(a)).coords)
    }

    /// Base poses ᴿT_B within ±15 mm / ±10° (per axis) of the nominal pose whose strings stay
    /// inside the stroke (with 0.5 mm margin).
    fn poses(&self, rng: &mut Rng, n: usize) -> Vec<Pose> {
        let l0 = self.truth.string_lengths(&self.truth.nominal_pose());
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let r = 10f64.to_radians();
            let rel = self.truth.nominal_pose()
                * Isometry3::from_parts(
                    Translation3::from(rng.vector(15.0)),
                    UnitQuaternion::from_euler_angles(
                        rng.uniform(-r, r),
                        rng.uniform(-r, r),
                        rng.uniform(-r, r),
                    ),
                );
            let l = self.truth.string_lengths(&rel);
            if l.iter()
                .zip(&l0)
                .all(|(a, b)| (a - b).abs() < HALF_STROKE_MM - 0.5)
            {
                out.push((rel, self.jig * rel.inverse()));
            }
        }
        out
    }

    fn samples(&self, poses: &[Pose], rng: &mut Rng, sigma: f64) -> Vec<CalibrationSample<f64>> {
        poses
            .iter()
            .map(|(_, base)| CalibrationSample::new(*base, self.raw(base, rng, sigma)))
            .collect()
    }
}

/// Tracker error over test poses: the tooth (the true {A} origin) located in {B} through the
/// estimated base pose ᴿT_B = jig · (ᴮT_A)⁻¹ against the truth: (mean 3-D error mm, max mm,
/// mean rotation error deg).
fn tracker_error(
    unit: &Unit,
    geometry: &Geometry<f64>,
    jig: &Isometry3<f64>,
    correct: &dyn Fn(&[f64; 6]) -> [f64; 6],
    tests: &[Pose],
    rng: &mut Rng,
    sigma: f64,
) -> (f64, f64, f64) {
    let tooth = nalgebra::Point3::from(unit.jig.translation.vector);
    let mut solver = Solver::new();
    let (mut sum, mut max, mut deg) = (0.0, 0.0f64, 0.0);
    for (_, base) in tests {
        let lengths = correct(&unit.raw(base, rng, sigma));
        let s = solver
            .solve(geometry, &lengths, &geometry.nominal_pose(), 1e-10, 50)
            .unwrap();
        let est = jig * s.pose.inverse();
        let e = (est.inverse() * tooth - base.inverse() * tooth).norm();
        sum += e;
        max = max.max(e);
        deg += est.rotation.angle_to(&base.rotation).to_degrees();
    }
    let n = tests.len() as f64;
    (sum / n, max, deg / n)
}

/// Largest recovery errors: (points across their string mm, points along their string mm,
/// offsets mm, gains, quadratic 1/mm). Anchor points are compared in the robot frame (gauge-free),
/// base points in {B}; "along" is the nominal string direction at the nominal pose, the weakly
/// observable direction (module docs), "across" the two others.
fn recovery(unit: &Unit, cal: &Calibration<f64>) -> (f64, f64, f64, f64, f64) {
    let nominal = Geometry::<f64>::posterior();
    let dirs = nominal
        .string_vectors(&nominal.nominal_pose())
        .map(|v| v.normalize());
    let (mut across, mut along) = (0.0f64, 0.0f64);
    let mut add = |err: Vector3<f64>, u: Vector3<f64>| {
        let a = err.dot(&u);
        along = along.max(a.abs());
        across = across.max((err - u * a).norm());
    };
    for (i, (a, p)) in cal.geometry.anchors().iter().zip(unit.points()).enumerate() {
        // The string direction in the robot frame: {B} → robot through the nominal base pose.
        let base = unit.jig * nominal.nominal_pose().inverse();
        add(
            (cal.jig * nalgebra::Point3::from(*a)).coords - p,
            base.rotation * dirs[i],
        );
    }
    for (i, (b, t)) in cal
        .geometry
        .bases()
        .iter()
        .zip(unit.truth.bases())
        .enumerate()
    {
        add(b - t, dirs[i]);
    }
    let worst = |a: &[f64; 6], b: &[f64; 6]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    (
        across,
        along,
        worst(&cal.offset_mm, &unit.offset),
        worst(&cal.gain, &unit.gain),
        worst(&cal.quadratic_per_mm, &unit.quad),
    )
}

fn greedy(
    unit: &Unit,
    candidates: &[Pose],
    n: usize,
    options: &CalibrationOptions<f64>,
) -> Vec<Pose> {
    let bases: Vec<_> = candidates.iter().map(|c| c.1).collect();
    let mut idx = vec![0usize; n];
    let got = select_poses(
        &bases,
        &Geometry::posterior(),
        &unit.jig_guess,
        options,
        &mut idx,
    )
    .unwrap();
    assert_eq!(got, n);
    idx.iter().map(|&i| candidates[i]).collect()
}

fn check_unit(seed: u64, quadratic: bool, n: usize, verbose: bool) {
    let unit = make_unit(seed, quadratic);
    let nominal = Geometry::<f64>::posterior();
    let mut options = CalibrationOptions::default();
    if quadratic {
        options.quadratic_half_width_per_mm = 1e-3;
    }
    let mut rng = Rng(seed ^ 0xABCD);
    let candidates = unit.poses(&mut rng, 400);
    let chosen = greedy(&unit, &candidates, n, &options);
    let samples = unit.samples(&chosen, &mut rng, SIGMA_MM);
    let cal = calibrate(&samples, &nominal, &unit.jig_guess, &options).unwrap();
    let (across, along, off, gain, quad) = recovery(&unit, &cal);
    let tests = unit.poses(&mut rng, 100);
    let calibrated = tracker_error(
        &unit,
        &cal.geometry,
        &cal.jig,
        &|raw| cal.correct(raw).unwrap(),
        &tests,
        &mut rng,
        SIGMA_MM,
    );
    let exact = tracker_error(
        &unit,
        &cal.geometry,
        &cal.jig,
        &|raw| cal.correct(raw).unwrap(),
        &tests,
        &mut rng,
        0.0,
    );
    let drawing = tracker_error(
        &unit,
        &nominal,
        &unit.jig_guess,
        &|raw| *raw,
        &tests,
        &mut rng,
        SIGMA_MM,
    );
    // The noise floor: the true geometry and reading model, the same 3.3 µm noise.
    let mut oracle = cal;
    oracle.geometry = unit.truth;
    oracle.offset_mm = unit.offset;
    oracle.gain = unit.gain;
    oracle.quadratic_per_mm = unit.quad;
    oracle.jig = unit.jig;
    let floor = tracker_error(
        &unit,
        &oracle.geometry,
        &oracle.jig,
        &|raw| oracle.correct(raw).unwrap(),
        &tests,
        &mut rng,
        SIGMA_MM,
    );
    let obs = observability(
        &chosen.iter().map(|c| c.1).collect::<Vec<_>>(),
        &nominal,
        &unit.jig_guess,
        &options,
    );
    if verbose {
        eprintln!(
            "seed {seed} quad {quadratic} N {n}: obs {obs:.3e} points across {across:.4} along {along:.4} mm offsets {off:.4} mm \
             gains {gain:.2e} quad {quad:.2e} residual {:.4} mm iterations {:?} converged {} | \
             tracker calibrated mean {:.4} max {:.4} mm {:.4} deg (noise-free readings: mean {:.4} max {:.4} mm); \
             nominal mean {:.4} max {:.4} mm {:.4} deg; truth (noise floor) mean {:.4} max {:.4} mm",
            cal.residual_mm,
            cal.iterations,
            cal.converged,
            calibrated.0,
            calibrated.1,
            calibrated.2,
            exact.0,
            exact.1,
            drawing.0,
            drawing.1,
            drawing.2,
            floor.0,
            floor.1,
        );
    }
    assert!(cal.converged, "{cal:?}");
    assert!(across < 0.02, "points across {across}");
    assert!(along < 0.15, "points along {along}");
    assert!(off < 0.15, "offsets {off}");
    assert!(gain < 5e-4, "gains {gain}");
    assert!(quad < 5e-5, "quad {quad}");
    assert!(
        cal.residual_mm > 0.8 * SIGMA_MM && cal.residual_mm < 1.2 * SIGMA_MM,
        "residual {}",
        cal.residual_mm
    );
    for r in cal.string_rms_mm {
        assert!(r < 1.5 * SIGMA_MM, "{r}");
    }
    assert!(calibrated.0 <= 0.05, "calibrated {calibrated:?}");
    assert!(exact.0 <= 0.01, "calibrated, noise-free {exact:?}");
    assert!(
        drawing.0 >= 10.0 * calibrated.0,
        "nominal {drawing:?} calibrated {calibrated:?}"
    );
}

#[test]
fn recovers_a_synthetic_unit() {
    check_unit(1, false, 64, true);
}

#[test]
fn recovers_a_unit_with_quadratic_terms() {
    check_unit(2, true, 64, true);
}

/// Identification error and the criterion against N (greedily chosen from 400 candidates, one
/// unit, 3.3 µm noise); run with `--nocapture` for the table.
#[test]
fn poses_needed() {
    let unit = make_unit(3, false);
    let nominal = Geometry::<f64>::posterior();
    let options = CalibrationOptions::default();
    let mut rng = Rng(77);
    let candidates = unit.poses(&mut rng, 400);
    let tests = unit.poses(&mut rng, 100);
    let mut greedy_obs = 0.0;
    for n in [8usize, 9, 12, 16, 24, 32, 48, 64, 96, 128] {
        for (label, chosen) in [
            ("greedy", greedy(&unit, &candidates, n, &options)),
            ("random", candidates[..n].to_vec()),
        ] {
            let bases: Vec<_> = chosen.iter().map(|c| c.1).collect();
            let obs = observability(&bases, &nominal, &unit.jig_guess, &options);
            let samples = unit.samples(&chosen, &mut rng, SIGMA_MM);
            match calibrate(&samples, &nominal, &unit.jig_guess, &options) {
                Ok(cal) => {
                    let (across, along, off, gain, _) = recovery(&unit, &cal);
                    let correct = |raw: &[f64; 6]| cal.correct(raw).unwrap();
                    let track = |rng: &mut Rng, sigma| {
                        tracker_error(&unit, &cal.geometry, &cal.jig, &correct, &tests, rng, sigma)
                    };
                    let (mean, max, deg) = track(&mut rng, SIGMA_MM);
                    let (exact, _, _) = track(&mut rng, 0.0);
                    eprintln!(
                        "N {n:3} {label}: obs {obs:.2e} across {across:.4} along {along:.4} offsets {off:.4} \
                         gains {gain:.1e} residual {:.4} tracker mean {mean:.4} max {max:.4} mm {deg:.4} deg \
                         noise-free mean {exact:.4} mm",
                        cal.residual_mm
                    );
                    if label == "greedy" && n >= 64 {
                        assert!(mean <= 0.05, "{n}: {mean}");
                    }
                }
                Err(e) => eprintln!("N {n:3} {label}: obs {obs:.2e} refused: {e}"),
            }
            if label == "greedy" {
                greedy_obs = obs;
            } else {
                // D-optimal selection conditions the problem better than a random draw.
                assert!(greedy_obs > obs, "{n}: greedy {greedy_obs} random {obs}");
            }
        }
    }
}

/// The calibration of `unit` from `n` greedy poses, with noise σ.
fn calibrate_unit(
    unit: &Unit,
    jig_guess: &Isometry3<f64>,
    n: usize,
    sigma: f64,
    seed: u64,
) -> (Calibration<f64>, Vec<Pose>) {
    let mut rng = Rng(seed);
    let options = CalibrationOptions::default();
    let candidates = unit.poses(&mut rng, 300);
    let chosen = greedy(unit, &candidates, n, &options);
    let samples = unit.samples(&chosen, &mut rng, sigma);
    let cal = calibrate(&samples, &Geometry::posterior(), jig_guess, &options).unwrap();
    (cal, chosen)
}

/// Predicted ᴿT_B of a calibration for the noise-free readings of a base pose.
fn predict_base(cal: &Calibration<f64>, unit: &Unit, base: &Isometry3<f64>) -> Isometry3<f64> {
    let lengths = cal.correct(&unit.raw(base, &mut Rng(0), 0.0)).unwrap();
    let s = Solver::new()
        .solve(
            &cal.geometry,
            &lengths,
            &cal.geometry.nominal_pose(),
            1e-11,
            50,
        )
        .unwrap();
    cal.jig * s.pose.inverse()
}

#[test]
fn gauge_is_invariant() {
    let unit = make_unit(4, false);
    // Two drawings of the jig 1 mm / 0.5° apart: the same points, the same {A}, the same poses.
    let other = unit.jig_guess
        * Isometry3::from_parts(
            Translation3::new(0.6, -0.5, 0.6),
            UnitQuaternion::from_euler_angles(0.005, -0.006, 0.004),
        );
    let (a, chosen) = calibrate_unit(&unit, &unit.jig_guess, 40, SIGMA_MM, 9);
    let (b, _) = calibrate_unit(&unit, &other, 40, SIGMA_MM, 9);
    for (x, y) in a.geometry.anchors().iter().zip(b.geometry.anchors()) {
        assert!(x.metric_distance(y) < 1e-6, "{x} {y}");
    }
    assert!(
        a.jig
            .translation
            .vector
            .metric_distance(&b.jig.translation.vector)
            < 1e-6
    );
    // A different gauge X (anchors X a_i, jig · X⁻¹) predicts the same base poses.
    let x = Isometry3::from_parts(
        Translation3::new(2.0, -1.0, 0.5),
        UnitQuaternion::from_euler_angles(0.05, 0.02, -0.03),
    );
    let mut c = a;
    c.geometry = Geometry::new(
        a.geometry
            .anchors()
            .map(|p| (x * nalgebra::Point3::from(p)).coords),
        *a.geometry.bases(),
    )
    .unwrap();
    c.jig = a.jig * x.inverse();
    let mut worst = 0.0f64;
    for (_, base) in chosen.iter().take(20) {
        let (pa, pb, pc) = (
            predict_base(&a, &unit, base),
            predict_base(&b, &unit, base),
            predict_base(&c, &unit, base),
        );
        for p in [pb, pc] {
            worst = worst.max(p.translation.vector.metric_distance(&pa.translation.vector));
            worst = worst.max(p.rotation.angle_to(&pa.rotation) * 100.0);
        }
    }
    assert!(worst < 1e-6, "{worst}");
    // The calibrated {A} is the drawing's to within the unit's build errors (≈ 0.3 mm).
    let drift = a.jig.inverse() * unit.jig;
    assert!(drift.translation.vector.norm() < 0.5, "{drift}");
}

#[test]
fn noiseless_recovery_is_exact() {
    let unit = make_unit(5, false);
    let (cal, _) = calibrate_unit(&unit, &unit.jig_guess, 30, 0.0, 3);
    let (across, along, off, gain, _) = recovery(&unit, &cal);
    assert!(cal.converged && cal.residual_mm < 1e-9, "{cal:?}");
    assert!(across < 1e-6 && along < 1e-6 && off < 1e-6 && gain < 1e-8);
}

#[test]
fn refuses_bad_input() {
    let unit = make_unit(6, false);
    let nominal = Geometry::<f64>::posterior();
    let options = CalibrationOptions::default();
    let mut rng = Rng(1);
    let poses = unit.poses(&mut rng, 20);
    let samples = unit.samples(&poses, &mut rng, SIGMA_MM);
    let jig = unit.jig_guess;
    assert_eq!(
        calibrate(&samples[..7], &nominal, &jig, &options),
        Err(CalibrationError::TooFewSamples {
            samples: 7,
            needed: 8
        })
    );
    assert_eq!(
        calibrate(&[], &nominal, &jig, &options),
        Err(CalibrationError::TooFewSamples {
            samples: 0,
            needed: 8
        })
    );
    let quad = CalibrationOptions {
        quadratic_half_width_per_mm: 1e-3,
        ..options
    };
    assert_eq!(
        calibrate(&samples[..8], &nominal, &jig, &quad),
        Err(CalibrationError::TooFewSamples {
            samples: 8,
            needed: 9
        })
    );
    for field in 0..3 {
        let mut bad = samples.clone();
        match field {
            0 => bad[5].lengths_mm[2] = f64::NAN,
            1 => bad[5].base_pose.translation.vector.y = f64::INFINITY,
            _ => {
                bad[5].base_pose.rotation = UnitQuaternion::new_unchecked(
                    nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0),
                )
            }
        }
        assert_eq!(
            calibrate(&bad, &nominal, &jig, &options),
            Err(CalibrationError::NonFiniteSample { index: 5 })
        );
    }
    let mut nan_jig = jig;
    nan_jig.translation.vector.x = f64::NAN;
    assert_eq!(
        calibrate(&samples, &nominal, &nan_jig, &options),
        Err(CalibrationError::NonFiniteJig)
    );
    // One pose repeated: nothing but the reading there is determined.
    let same = vec![samples[0]; 20];
    assert!(matches!(
        calibrate(&same, &nominal, &jig, &options),
        Err(CalibrationError::Singular { string: 0, .. })
    ));
    // Translations only: the anchor and the base point of a string cannot be told apart.
    let shifted: Vec<_> = (0..20)
        .map(|i| {
            let f = f64::from(i);
            let rel = unit.truth.nominal_pose()
                * Isometry3::translation(
                    8.0 * (0.7 * f).sin(),
                    8.0 * (1.3 * f).sin(),
                    8.0 * (1.9 * f).cos(),
                );
            let base = unit.jig * rel.inverse();
            CalibrationSample::new(base, unit.raw(&base, &mut rng, 0.0))
        })
        .collect();
    match calibrate(&shifted, &nominal, &jig, &options) {
        Err(CalibrationError::Singular {
            reciprocal_condition,
            ..
        }) => assert!(reciprocal_condition < 1e-12),
        other => panic!("{other:?}"),
    }
    let bases: Vec<_> = shifted.iter().map(|s| s.base_pose).collect();
    assert!(observability(&bases, &nominal, &jig, &options) < 1e-12);
    // Options.
    let bad = [
        (
            CalibrationOptions {
                max_iterations: 0,
                ..options
            },
            "max_iterations",
        ),
        (
            CalibrationOptions {
                max_iterations: MAX_CALIBRATION_ITERATIONS + 1,
                ..options
            },
            "max_iterations",
        ),
        (
            CalibrationOptions {
                cost_tolerance: f64::NAN,
                ..options
            },
            "cost_tolerance",
        ),
        (
            CalibrationOptions {
                step_tolerance: -1.0,
                ..options
            },
            "step_tolerance",
        ),
        (
            CalibrationOptions {
                initial_damping: 0.0,
                ..options
            },
            "initial_damping",
        ),
        (
            CalibrationOptions {
                point_half_width_mm: -1.0,
                ..options
            },
            "point_half_width_mm",
        ),
        (
            CalibrationOptions {
                offset_half_width_mm: f64::INFINITY,
                ..options
            },
            "offset_half_width_mm",
        ),
        (
            CalibrationOptions {
                gain_half_width: 1.0,
                ..options
            },
            "gain_half_width",
        ),
        (
            CalibrationOptions {
                quadratic_half_width_per_mm: f64::NAN,
                ..options
            },
            "quadratic_half_width_per_mm",
        ),
        (
            CalibrationOptions {
                min_reciprocal_condition: 1.0,
                ..options
            },
            "min_reciprocal_condition",
        ),
    ];
    for (o, field) in bad {
        let e = Err(CalibrationError::InvalidOptions { field });
        assert_eq!(o.validate(), e);
        assert_eq!(calibrate(&samples, &nominal, &jig, &o).map(|_| ()), e);
        assert_eq!(observability(&bases, &nominal, &jig, &o), 0.0);
    }
    // Selection.
    let many = vec![bases[0]; MAX_CANDIDATES + 1];
    let mut out = [0usize; 4];
    assert_eq!(
        select_poses(&many, &nominal, &jig, &options, &mut out),
        Err(CalibrationError::TooManyCandidates {
            candidates: MAX_CANDIDATES as u32 + 1,
            limit: MAX_CANDIDATES as u32
        })
    );
    let mut with_nan = bases.clone();
    with_nan[3].translation.vector.z = f64::NAN;
    assert_eq!(
        select_poses(&with_nan, &nominal, &jig, &options, &mut out),
        Err(CalibrationError::NonFiniteSample { index: 3 })
    );
    let mut wide = vec![0usize; 30];
    assert_eq!(
        select_poses(&bases, &nominal, &jig, &options, &mut wide),
        Ok(20)
    );
    assert_eq!(
        select_poses(&bases, &nominal, &jig, &options, &mut []),
        Ok(0)
    );
    let e = CalibrationError::Singular {
        string: 2,
        reciprocal_condition: 0.0,
    };
    assert!(format!("{e}").contains("s3"));
}

#[test]
fn correct_inverts_the_reading_model() {
    let unit = make_unit(7, true);
    let (mut cal, _) = calibrate_unit(&unit, &unit.jig_guess, 30, 0.0, 5);
    cal.quadratic_per_mm = [2e-4, -2e-4, 1e-3, -1e-3, 0.0, 5e-5];
    for d in [35.0, 48.0, 55.0, 62.0, 74.0] {
        let lengths = [d; 6];
        let back = cal.correct(&cal.reading(&lengths)).unwrap();
        for (x, y) in back.iter().zip(&lengths) {
            assert!((x - y).abs() < 1e-9, "{x} {y}");
        }
    }
    assert_eq!(
        cal.correct(&[50.0, 50.0, f64::INFINITY, 50.0, 50.0, 50.0]),
        Err(CalibrationError::NonFiniteReading { string: 2 })
    );
    // c < 0: the reading has a maximum (at e = −g/2c ≈ 500 mm for string 3); beyond it, refused.
    let too_long = [50.0, 50.0, 50.0, 1e4, 50.0, 50.0];
    assert!(matches!(
        cal.correct(&too_long),
        Err(CalibrationError::NotInvertible { string: 3, .. })
    ));
    // c > 0: readings below the minimum (the parabola's vertex) cannot be inverted.
    assert!(matches!(
        cal.correct(&[50.0, 50.0, -1e4, 50.0, 50.0, 50.0]),
        Err(CalibrationError::NotInvertible { string: 2, .. })
    ));
    // Linear strings: a reading that maps to a non-positive length.
    assert!(matches!(
        cal.correct(&[50.0, 50.0, 50.0, 50.0, -5.0, 50.0]),
        Err(CalibrationError::NotInvertible { string: 4, .. })
    ));
}

#[test]
fn f32_build_runs() {
    let nominal = Geometry::<f32>::posterior();
    let unit = make_unit(8, false);
    // Near the robot's origin so that f32 keeps µm resolution.
    let jig = Isometry3::<f32>::from_parts(
        Translation3::new(20.0, -10.0, 5.0),
        UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2),
    );
    let to32 = |v: &Vector3<f64>| v.map(|x| x as f32);
    let truth = Geometry::new(
        unit.truth.anchors().map(|a| to32(&a)),
        unit.truth.bases().map(|b| to32(&b)),
    )
    .unwrap();
    let mut rng = Rng(8);
    let samples: Vec<_> = unit
        .poses(&mut rng, 60)
        .iter()
        .map(|(rel, _)| {
            let rel: Isometry3<f32> = nalgebra::convert(*rel);
            let raw = truth.string_lengths(&rel);
            let raw =
                core::array::from_fn(|i| unit.offset[i] as f32 + unit.gain[i] as f32 * raw[i]);
            CalibrationSample::new(jig * rel.inverse(), raw)
        })
        .collect();
    let cal = calibrate(&samples, &nominal, &jig, &CalibrationOptions::default()).unwrap();
    let mut worst = 0.0f32;
    for (b, t) in cal.geometry.bases().iter().zip(truth.bases()) {
        worst = worst.max(b.metric_distance(t));
    }
    eprintln!(
        "f32: residual {} mm, bases within {worst} mm, iterations {:?}",
        cal.residual_mm, cal.iterations
    );
    assert!(cal.residual_mm < 2e-3, "{}", cal.residual_mm);
    assert!(worst < 0.2, "{worst}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(6))]
    /// Random units (points ±0.3 mm, offsets ±0.2 mm, gains 1 ± 0.003, 3.3 µm noise): the
    /// calibrated tracker stays within 0.05 mm.
    #[test]
    fn random_units_are_recovered(seed in 100u64..10_000) {
        let unit = make_unit(seed, false);
        let (cal, _) = calibrate_unit(&unit, &unit.jig_guess, 48, SIGMA_MM, seed);
        let (across, _, _, gain, _) = recovery(&unit, &cal);
        proptest::prop_assert!(cal.converged);
        proptest::prop_assert!(across < 0.03, "across {}", across);
        proptest::prop_assert!(gain < 1e-3, "gain {}", gain);
        let mut rng = Rng(seed + 1);
        let tests = unit.poses(&mut rng, 30);
        let (mean, _, _) = tracker_error(
            &unit, &cal.geometry, &cal.jig, &|raw| cal.correct(raw).unwrap(), &tests, &mut rng, SIGMA_MM);
        proptest::prop_assert!(mean <= 0.05, "tracker {}", mean);
    }
}

#[test]
fn unmodelled_error_shows_in_the_residual() {
    let mut unit = make_unit(11, false);
    unit.ripple_mm = 0.005;
    let (cal, _) = calibrate_unit(&unit, &unit.jig_guess, 64, SIGMA_MM, 11);
    let mut rng = Rng(12);
    let tests = unit.poses(&mut rng, 60);
    let (mean, _, _) = tracker_error(
        &unit,
        &cal.geometry,
        &cal.jig,
        &|raw| cal.correct(raw).unwrap(),
        &tests,
        &mut rng,
        SIGMA_MM,
    );
    eprintln!(
        "5 µm ripple: residual {:.4} mm, strings {:?}, tracker mean {mean:.4} mm",
        cal.residual_mm, cal.string_rms_mm
    );
    // RMS of noise and ripple: √(3.3² + 5²/2) ≈ 4.9 µm.
    assert!(cal.residual_mm > 1.3 * SIGMA_MM, "{}", cal.residual_mm);
    assert!(mean <= 0.05, "{mean}");
}

#[test]
fn bounds_and_iteration_cap_are_respected() {
    let mut unit = make_unit(12, false);
    unit.gain[1] = 1.08; // outside the default ±0.05 box
    let mut rng = Rng(13);
    let poses = unit.poses(&mut rng, 40);
    let samples = unit.samples(&poses, &mut rng, 0.0);
    let nominal = Geometry::posterior();
    let options = CalibrationOptions::default();
    let cal = calibrate(&samples, &nominal, &unit.jig_guess, &options).unwrap();
    assert!((cal.gain[1] - 1.05).abs() < 1e-12, "{}", cal.gain[1]);
    assert!(cal.string_rms_mm[1] > 1e-3 && cal.string_rms_mm[0] < 1e-9);
    for (i, g) in cal.gain.iter().enumerate() {
        assert!((g - 1.0).abs() <= 0.05 + 1e-12, "{i} {g}");
    }
    let capped = CalibrationOptions {
        max_iterations: 1,
        ..options
    };
    let one = calibrate(&samples, &nominal, &unit.jig_guess, &capped).unwrap();
    assert_eq!(one.iterations, [1; 6]);
    assert!(!one.converged);
    assert!(one.residual_mm > cal.residual_mm);
    // Points fixed at the drawing (zero half-width): only offsets and gains move.
    let fixed = CalibrationOptions {
        point_half_width_mm: 0.0,
        ..options
    };
    let f = calibrate(&samples[..2], &nominal, &unit.jig_guess, &fixed).unwrap();
    assert_eq!(f.geometry.bases(), nominal.bases());
}

#[test]
fn a_rough_jig_drawing_still_converges() {
    let unit = make_unit(13, false);
    // 2 mm and 2° off: the start is far outside the linear regime, still inside the box.
    let rough = unit.jig
        * Isometry3::from_parts(
            Translation3::new(1.2, -1.0, 1.2),
            UnitQuaternion::from_euler_angles(0.02, -0.02, 0.02),
        );
    let (cal, _) = calibrate_unit(&unit, &rough, 48, SIGMA_MM, 14);
    let (across, _, _, _, _) = recovery(&unit, &cal);
    assert!(cal.converged);
    assert!(across < 0.02, "{across}");
    assert!(cal.residual_mm < 1.2 * SIGMA_MM);
}
