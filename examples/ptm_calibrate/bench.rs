//! The bench calibration of one simulated PTM unit and its Table III test before and after
//! (shared by `examples/ptm_calibrate/main.rs` and `tests/ptm_calibrate.rs`).
//!
//! Random streams of the seed: 0 draws the unit (`Noise::new(seed)`), 1 the candidate poses, 2
//! the jig drawing's error, 3 the calibration readings, 4 and 5 the bench test's readings
//! before and after.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing, dead_code)]

use std::cell::Cell;
use std::error::Error;

use endoctl::host::rng::Noise;
use endoctl::host::sim::ptm_accuracy::{
    AccuracyReport, TrajectoryConfig, accuracy, bench_trajectory,
};
use endoctl::host::sim::ptm_unit::{PtmUnit, PtmUnitErrors};
use endoctl::host::sim::sensors::PtmSensorConfig;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use endoctl::ptm::calibration::{
    Calibration, CalibrationDate, CalibrationOptions, CalibrationSample, MAX_CANDIDATES,
    UnitCalibration, calibrate, observability, select_poses,
};
use endoctl::ptm::{Geometry, STRINGS};

/// Poses used by default: the module docs recommend 48–64 greedily chosen poses.
pub const DEFAULT_POSES: usize = 64;
/// Candidate poses the greedy selection chooses from (at most `MAX_CANDIDATES`).
pub const CANDIDATES: usize = 1000;
/// The candidates: within ± this of the nominal pose along each axis of {B}, mm ...
pub const CANDIDATE_MM: f64 = 15.0;
/// ... and ± this about each axis (Euler angles), degrees ...
pub const CANDIDATE_DEG: f64 = 10.0;
/// ... with every nominal string within ± this of its nominal length (the bench trajectory's
/// limit, 1 mm inside the ±19 mm stroke), mm.
pub const CANDIDATE_STROKE_MM: f64 = 18.0;
/// The jig's drawing is off the true jig by this translation (random direction), mm ...
pub const JIG_ERROR_MM: f64 = 0.5;
/// ... and this rotation (random axis), degrees.
pub const JIG_ERROR_DEG: f64 = 0.3;
/// Half-width of the box of the identified quadratic term, 1/mm (5 σ of the plant's bow).
pub const QUADRATIC_HALF_WIDTH_PER_MM: f64 = 2e-3;

/// One run's settings.
#[derive(Clone, Copy, Debug)]
pub struct Run {
    /// The seed of every random stream.
    pub seed: u64,
    /// The unit's serial number.
    pub serial: u32,
    /// Poses chosen for the calibration.
    pub poses: usize,
    /// The calibration's date.
    pub date: CalibrationDate,
    /// The bench test's trajectory (before and after).
    pub trajectory: TrajectoryConfig,
}

/// What a run measured.
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    /// The identification.
    pub calibration: Calibration<f64>,
    /// What the controller keeps.
    pub unit: UnitCalibration<f64>,
    /// The criterion (`observability`) of the chosen poses.
    pub observability: f64,
    /// The bench test with the nominal geometry and raw readings.
    pub before: AccuracyReport,
    /// The bench test with the calibrated geometry and corrected readings.
    pub after: AccuracyReport,
    /// Readings of the `after` test the reading model could not invert (given to the tracker as
    /// NaN lengths, so refused and counted in `after.refused` too).
    pub not_invertible: usize,
}

impl Outcome {
    /// before / after, combined mm.
    pub fn improvement(&self) -> f64 {
        self.before.figures.combined_mm / self.after.figures.combined_mm
    }
}

/// The options of the identification: the defaults with the quadratic term identified.
pub fn options() -> CalibrationOptions<f64> {
    let mut o = CalibrationOptions::default();
    o.quadratic_half_width_per_mm = QUADRATIC_HALF_WIDTH_PER_MM;
    o
}

/// `count` candidate anchor poses ᴮT_A about the nominal pose (see the constants).
pub fn candidates(nominal: &Geometry<f64>, count: usize, noise: &mut Noise) -> Vec<Isometry3<f64>> {
    let start = nominal.nominal_pose();
    let l0 = nominal.string_lengths(&start);
    let r = CANDIDATE_DEG.to_radians();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let t = Translation3::new(
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
        );
        let q = UnitQuaternion::from_euler_angles(
            noise.uniform(-r, r),
            noise.uniform(-r, r),
            noise.uniform(-r, r),
        );
        let rel = start * Isometry3::from_parts(t, q);
        let l = nominal.string_lengths(&rel);
        if l.iter()
            .zip(&l0)
            .all(|(a, b)| (a - b).abs() <= CANDIDATE_STROKE_MM)
        {
            out.push(rel);
        }
    }
    out
}

/// Today's UTC date from the system clock.
pub fn today() -> Option<CalibrationDate> {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_secs();
    let (y, m, d) = civil_from_days(i64::try_from(secs / 86_400).ok()?);
    CalibrationDate::new(u16::try_from(y).ok()?, m, d)
}

/// The proleptic Gregorian date of `days` since 1970-01-01 (H. Hinnant's `civil_from_days`).
pub fn civil_from_days(days: i64) -> (i64, u8, u8) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Draws the unit, calibrates it on the bench and runs the Table III test before and after.
pub fn run(r: &Run) -> Result<Outcome, Box<dyn Error>> {
    let nominal = Geometry::<f64>::posterior();
    let unit = PtmUnit::draw(
        &nominal,
        &PtmUnitErrors::default(),
        r.serial,
        &mut Noise::new(r.seed),
    );
    let jig = r.trajectory.jig;
    let mut jig_noise = Noise::stream(r.seed, 2);
    let jig_error = Isometry3::from_parts(
        Translation3::from(JIG_ERROR_MM * jig_noise.direction()),
        UnitQuaternion::from_scaled_axis(JIG_ERROR_DEG.to_radians() * jig_noise.direction()),
    );
    let jig_guess = jig * jig_error;
    let options = options();

    let rel = candidates(
        &nominal,
        CANDIDATES.min(MAX_CANDIDATES),
        &mut Noise::stream(r.seed, 1),
    );
    // ᴿT_B = ᴿT_A · ᴮT_A⁻¹: where the robot puts the base (exact: the encoders).
    let bases: Vec<_> = rel.iter().map(|p| jig * p.inverse()).collect();
    let mut chosen = vec![0usize; r.poses];
    let n = select_poses(&bases, &nominal, &jig_guess, &options, &mut chosen)?;
    chosen.truncate(n);
    let picked: Vec<_> = chosen.iter().map(|&i| bases[i]).collect();
    let criterion = observability(&picked, &nominal, &jig_guess, &options);

    let quantum = PtmSensorConfig::default().quantum_mm;
    let mut read = Noise::stream(r.seed, 3);
    let samples: Vec<_> = chosen
        .iter()
        .map(|&i| {
            let raw = unit
                .read(&rel[i], &mut read)
                .map(|x| (x / quantum).round() * quantum);
            CalibrationSample::new(bases[i], raw)
        })
        .collect();
    let calibration = calibrate(&samples, &nominal, &jig_guess, &options)?;
    let unit_cal = UnitCalibration::new(r.serial, r.date, &calibration, u32::try_from(n)?)?;

    let trajectory = bench_trajectory(&r.trajectory, &nominal)
        .map_err(|e| format!("the bench trajectory leaves the stroke: {e:?}"))?;
    let before = accuracy(
        &unit,
        &nominal,
        |x| *x,
        &trajectory,
        &mut Noise::stream(r.seed, 4),
    )?;
    let failed = Cell::new(0usize);
    let correct = |raw: &[f64; STRINGS]| {
        unit_cal.reading.correct(raw).unwrap_or_else(|_| {
            failed.set(failed.get() + 1);
            [f64::NAN; STRINGS]
        })
    };
    let after = accuracy(
        &unit,
        &unit_cal.geometry,
        correct,
        &trajectory,
        &mut Noise::stream(r.seed, 5),
    )?;
    Ok(Outcome {
        calibration,
        unit: unit_cal,
        observability: criterion,
        before,
        after,
        not_invertible: failed.get(),
    })
}
