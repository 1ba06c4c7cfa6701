//! The bench calibration of one simulated PTM unit and its Table III test before and after
//! (shared by `examples/ptm_calibrate/main.rs` and `tests/ptm_calibrate.rs`); the calibration
//! itself is the library's `endoctl::host::sim::ptm_bench::calibrate_unit`.
//!
//! Random streams of the seed: 0 draws the unit (`Noise::new(seed)`), 1 the candidate poses, 2
//! the jig drawing's error, 3 the calibration readings, 4 and 5 the bench test's readings
//! before and after, 6 and 7 the held test's (`Run::held`) before and after.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing, dead_code)]

use std::cell::Cell;
use std::error::Error;

use endoctl::host::rng::Noise;
use endoctl::host::sim::ptm_accuracy::{
    AccuracyReport, TestProtocol, TrajectoryConfig, accuracy, accuracy_with, bench_trajectory,
};
use endoctl::host::sim::ptm_bench::calibrate_unit;
use endoctl::host::sim::ptm_unit::{PtmUnit, PtmUnitErrors};
use endoctl::ptm::calibration::{Calibration, CalibrationDate, UnitCalibration};
use endoctl::ptm::{Geometry, STRINGS};

pub use endoctl::host::sim::ptm_bench::DEFAULT_POSES;

/// The held test beside the Table III one: every 100th pose of the trajectory (300 of the
/// default 30 000), 100 readings averaged at each (the same number of readings as the
/// continuous test).
pub const HELD: TestProtocol = TestProtocol::held(100, 100);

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
    /// The held test's protocol on the same trajectory ([`HELD`] by default).
    pub held: TestProtocol,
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
    /// The held test (`Run::held`) before.
    pub before_held: AccuracyReport,
    /// The held test (`Run::held`) after.
    pub after_held: AccuracyReport,
    /// Readings of the `after` test the reading model could not invert (given to the tracker as
    /// NaN lengths, so refused and counted in `after.refused` too).
    pub not_invertible: usize,
}

impl Outcome {
    /// before / after, combined mm.
    pub fn improvement(&self) -> f64 {
        self.before.figures.combined_mm / self.after.figures.combined_mm
    }

    /// before / after of the held test, combined mm.
    pub fn held_improvement(&self) -> f64 {
        self.before_held.figures.combined_mm / self.after_held.figures.combined_mm
    }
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
    let bench = calibrate_unit(&unit, &nominal, &jig, r.seed, r.poses, r.date)?;
    let (calibration, unit_cal, criterion) = (bench.calibration, bench.unit, bench.observability);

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
    let before_held = accuracy_with(
        &unit,
        &nominal,
        |x| *x,
        &trajectory,
        &r.held,
        &mut Noise::stream(r.seed, 6),
    )?;
    let after_held = accuracy_with(
        &unit,
        &unit_cal.geometry,
        correct,
        &trajectory,
        &r.held,
        &mut Noise::stream(r.seed, 7),
    )?;
    Ok(Outcome {
        calibration,
        unit: unit_cal,
        observability: criterion,
        before,
        after,
        before_held,
        after_held,
        not_invertible: failed.get(),
    })
}
