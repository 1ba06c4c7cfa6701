//! The controller with a PTM unit's calibration (F14 and the reading model in the tick): a
//! calibration made for another unit is refused; with the right one, raw readings go through
//! the unit's reading model before the tracker, so a unit read through its model tracks the
//! same pose as an exact unit; a reading the model cannot invert is a PTM refusal, not a NaN.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use endoctl::nalgebra::Isometry3;
use endoctl::ptm::Geometry;
use endoctl::ptm::calibration::{CalibrationDate, ReadingModel, UnitCalibration};
use endoctl::workflow::Event;
use endoctl::{ConfigError, Controller, ControllerConfig, Fault, Faults, Inputs, Instant, Sample};

fn calibration(serial: u32) -> UnitCalibration<f64> {
    let g = Geometry::<f64>::posterior();
    let mut reading = ReadingModel::identity();
    reading.offset_mm = [0.4, -0.3, 0.2, 0.1, -0.2, 0.35];
    reading.gain = [1.002, 0.998, 1.001, 0.9995, 1.0015, 1.0];
    reading.quadratic_per_mm = [2e-4, -1e-4, 0.0, 3e-4, 0.0, -2e-4];
    reading.reference_mm = g.string_lengths(&g.nominal_pose());
    UnitCalibration {
        serial,
        date: CalibrationDate::new(2026, 12, 18).unwrap(),
        geometry: g,
        reading,
        residual_mm: 0.003,
        poses: 48,
    }
}

#[test]
fn f14_a_calibration_made_for_another_unit_is_refused() {
    let mut c: ControllerConfig<f64> = endoctl::preset::config();
    c.ptm_calibration = Some(calibration(1042));
    c.ptm_unit_serial = Some(1043);
    assert_eq!(
        Controller::new(c).err(),
        Some(ConfigError::PtmCalibrationUnit {
            unit: Some(1043),
            calibration: 1042
        })
    );
    c.ptm_unit_serial = None;
    let e = Controller::new(c).err().unwrap();
    assert_eq!(
        e,
        ConfigError::PtmCalibrationUnit {
            unit: None,
            calibration: 1042
        }
    );
    assert!(e.to_string().contains("not stated"), "{e}");
    // The right unit, but a geometry that is not the calibration's.
    c.ptm_unit_serial = Some(1042);
    c.geometry = Geometry::anterior();
    assert_eq!(
        Controller::new(c).err(),
        Some(ConfigError::Invalid { field: "geometry" })
    );
    // A reading model with a zero gain.
    let mut bad = calibration(1042);
    bad.reading.gain[3] = 0.0;
    let mut c: ControllerConfig<f64> = endoctl::preset::config();
    assert!(c.with_ptm_calibration(1042, bad).is_ok());
    assert_eq!(
        Controller::new(c).err(),
        Some(ConfigError::Invalid {
            field: "ptm_calibration"
        })
    );
}

/// Idle ticks with only the strings (the PTM is tracked in Idle); returns the last tick's
/// tracked pose and faults.
fn track(c: ControllerConfig<f64>, readings: &[[f64; 6]]) -> (Option<Isometry3<f64>>, Vec<Faults>) {
    let mut ctl = Controller::new(c).unwrap();
    let mut pose = None;
    let mut faults = Vec::new();
    for (k, r) in readings.iter().enumerate() {
        let at = Instant::from_micros(2_000 * (k as u64 + 1));
        let inputs = Inputs {
            strings: Some(Sample { value: *r, at }),
            wrench: None,
            joints: None,
            robot_fault: false,
            event: (k == 0).then_some(Event::PtmConnected),
            estop: false,
        };
        let t = ctl.step(at, &inputs);
        pose = t.telemetry.pose;
        faults.push(t.faults);
    }
    (pose, faults)
}

#[test]
fn raw_readings_go_through_the_units_reading_model_before_the_tracker() {
    let cal = calibration(1042);
    let g = cal.geometry;
    let poses: Vec<Isometry3<f64>> = (0..20)
        .map(|k| {
            let s = f64::from(k) * 0.05;
            g.nominal_pose() * Isometry3::translation(s, -0.5 * s, 0.3 * s)
        })
        .collect();
    let exact: Vec<[f64; 6]> = poses.iter().map(|p| g.string_lengths(p)).collect();
    let raw: Vec<[f64; 6]> = exact.iter().map(|l| cal.reading.reading(l)).collect();
    let plain: ControllerConfig<f64> = endoctl::preset::config();
    let mut calibrated = plain;
    calibrated.with_ptm_calibration(1042, cal).unwrap();
    let (p_exact, _) = track(plain, &exact);
    let (p_cal, _) = track(calibrated, &raw);
    let (p_raw, _) = track(plain, &raw);
    let (a, b, c) = (p_exact.unwrap(), p_cal.unwrap(), p_raw.unwrap());
    let d = |x: &Isometry3<f64>, y: &Isometry3<f64>| {
        (x.translation.vector - y.translation.vector).norm()
    };
    assert!(d(&a, &b) < 1e-6, "calibrated: {} mm off", d(&a, &b));
    assert!(
        d(&a, &c) > 0.1,
        "raw without the model: only {} mm off",
        d(&a, &c)
    );
}

#[test]
fn f2_f3_a_reading_the_model_cannot_invert_is_a_ptm_refusal() {
    let cal = calibration(1042);
    let g = cal.geometry;
    let good = cal.reading.reading(&g.string_lengths(&g.nominal_pose()));
    let mut nan = good;
    nan[2] = f64::NAN;
    let mut negative = good;
    negative[5] = -400.0;
    let mut c: ControllerConfig<f64> = endoctl::preset::config();
    c.with_ptm_calibration(1042, cal).unwrap();
    let (_, faults) = track(c, &[good, nan, negative]);
    assert!(!faults[0].contains(Fault::F2), "{faults:?}");
    assert!(faults[1].contains(Fault::F2), "{faults:?}");
    assert!(faults[2].contains(Fault::F3), "{faults:?}");
}
