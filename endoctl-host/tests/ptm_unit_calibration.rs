//! The mounted PTM unit's calibration in a station: `[ptm] unit_serial` and `unit_calibration`
//! (a calibration file, read relative to the station file) give the controller the unit's
//! geometry and reading model; a calibration made for another unit, a missing serial or a
//! missing or broken file is refused naming the key; a recording carries the file and replay
//! rebuilds the same controller from it.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::path::PathBuf;

use endoctl::host::ptm_calibration_file::to_toml;
use endoctl::host::record::{RecordConfig, RecordWriter, TickRecord, read};
use endoctl::nalgebra::Vector3;
use endoctl::ptm::Geometry;
use endoctl::ptm::calibration::{CalibrationDate, ReadingModel, UnitCalibration};
use endoctl::{Controller, Inputs, Instant, Sample};
use endoctl_host::config::{StationConfig, TWIN_TOML};

fn calibration(serial: u32) -> UnitCalibration<f64> {
    let nominal = Geometry::<f64>::posterior();
    let mut anchors = *nominal.anchors();
    anchors[1] += Vector3::new(0.1, -0.2, 0.15);
    let mut bases = *nominal.bases();
    bases[4] += Vector3::new(-0.25, 0.1, 0.2);
    let mut reading = ReadingModel::identity();
    reading.offset_mm = [0.05, -0.03, 0.02, 0.0, 0.04, -0.01];
    reading.gain = [1.001, 0.999, 1.0, 1.0005, 0.9995, 1.0];
    reading.reference_mm = nominal.string_lengths(&nominal.nominal_pose());
    UnitCalibration {
        serial,
        date: CalibrationDate::new(2026, 12, 18).unwrap(),
        geometry: Geometry::new(anchors, bases).unwrap(),
        reading,
        residual_mm: 0.0034,
        poses: 64,
    }
}

/// A folder with `station.toml` (the twin's, naming the unit `serial` and `file`) and the
/// calibration of unit `made_for` as `cal/ptm.toml`.
fn station(name: &str, serial: Option<u32>, file: &str, made_for: u32) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("endoctl-unit-{name}-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("cal")).unwrap();
    std::fs::write(dir.join("cal/ptm.toml"), to_toml(&calibration(made_for))).unwrap();
    let mut keys = String::new();
    if let Some(s) = serial {
        keys.push_str(&format!("unit_serial = {s}\n"));
    }
    keys.push_str(&format!("unit_calibration = \"{file}\"\n"));
    let text = TWIN_TOML.replacen("[ptm]\n", &format!("[ptm]\n{keys}"), 1);
    assert_ne!(text, TWIN_TOML);
    std::fs::write(dir.join("station.toml"), text).unwrap();
    dir.join("station.toml")
}

#[test]
fn the_units_calibration_file_gives_the_controller_its_geometry_and_reading_model() {
    let path = station("ok", Some(1042), "cal/ptm.toml", 1042);
    let s = StationConfig::load(&path).unwrap();
    let cal = calibration(1042);
    assert_eq!(s.controller.ptm_unit_serial, Some(1042));
    assert_eq!(s.controller.ptm_calibration, Some(cal));
    assert_eq!(s.controller.geometry, cal.geometry);
    let kept = s.ptm_unit_calibration.as_ref().unwrap();
    assert_eq!(kept.path, "cal/ptm.toml");
    assert_eq!(kept.text, to_toml(&cal));
    assert!(Controller::new(s.controller).is_ok());
    // Without a calibration nothing changes.
    let twin = StationConfig::twin().unwrap();
    assert_eq!(
        (
            twin.controller.ptm_unit_serial,
            twin.controller.ptm_calibration
        ),
        (None, None)
    );
    assert!(twin.ptm_unit_calibration.is_none());
}

#[test]
fn f14_a_calibration_for_another_unit_or_without_a_serial_is_refused_with_the_key() {
    let e = StationConfig::load(station("other", Some(1043), "cal/ptm.toml", 1042)).unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with("[ptm] unit_calibration: cal/ptm.toml:"),
        "{text}"
    );
    assert!(
        text.contains("for unit 1042, the mounted unit is 1043"),
        "{text}"
    );
    let e = StationConfig::load(station("noserial", None, "cal/ptm.toml", 1042)).unwrap_err();
    assert!(e.to_string().starts_with("[ptm] unit_serial:"), "{e}");
    let e = StationConfig::load(station("missing", Some(1042), "cal/none.toml", 1042)).unwrap_err();
    assert!(e.to_string().contains("none.toml"), "{e}");
    // A broken file: its own error, behind the key.
    let path = station("broken", Some(1042), "cal/ptm.toml", 1042);
    let cal = path.parent().unwrap().join("cal/ptm.toml");
    let broken = std::fs::read_to_string(&cal)
        .unwrap()
        .replacen("gain = [", "gain = [0.0, ", 1);
    std::fs::write(&cal, broken).unwrap();
    let e = StationConfig::load(&path).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("[ptm] unit_calibration: cal/ptm.toml: "),
        "{e}"
    );
}

#[test]
fn a_recording_carries_the_calibration_file_and_replays_from_it() {
    let path = station("record", Some(1042), "cal/ptm.toml", 1042);
    let s = StationConfig::load(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let kept = s.ptm_unit_calibration.clone().unwrap();
    let file = path.with_file_name("run.mcap");
    let config = RecordConfig::new("station-toml", &text).with_file(&kept.path, &kept.text);
    let mut w = RecordWriter::create(&file, &config).unwrap();
    let mut c = Controller::new(s.controller).unwrap();
    let g = s.controller.geometry;
    for k in 1..=50_u64 {
        let at = Instant::from_micros(2_000 * k);
        let lengths = g.string_lengths(
            &(g.nominal_pose()
                * endoctl::nalgebra::Isometry3::translation(0.01 * k as f64, 0.0, 0.0)),
        );
        let inputs = Inputs {
            strings: Some(Sample {
                value: s
                    .controller
                    .ptm_calibration
                    .unwrap()
                    .reading
                    .reading(&lengths),
                at,
            }),
            wrench: None,
            joints: None,
            robot_fault: false,
            event: None,
            estop: false,
        };
        let out = c.step(at, &inputs);
        w.write(&TickRecord::new(at.as_micros(), 0, inputs, out), 0)
            .unwrap();
    }
    w.finish(0).unwrap();
    let rec = read(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(rec.config.file("cal/ptm.toml"), Some(kept.text.as_str()));
    let r = endoctl_host::replay::replay(&rec).unwrap();
    assert!(r.identical && r.ticks == 50, "{r:?}");
    // Without the file the station cannot be rebuilt; with another unit's it differs.
    let mut other = rec.clone();
    other.config.files.clear();
    assert!(endoctl_host::replay::replay(&other).is_err());
    let mut changed = rec.clone();
    let mut cal = calibration(1042);
    cal.reading.offset_mm[0] += 0.5;
    changed.config.files[0].1 = to_toml(&cal);
    let r = endoctl_host::replay::replay(&changed).unwrap();
    assert!(!r.identical, "{r:?}");
}
