//! The mounted PTM unit's calibration in a station: `[ptm] unit_serial` and `unit_calibration`
//! (a calibration file, read relative to the station file) give the controller the unit's
//! geometry and reading model; a calibration made for another unit, a missing serial or a
//! missing or broken file is refused naming the key; a recording carries the file and replay
//! rebuilds the same controller from it. A station with neither a calibration nor `[ptm]
//! nominal_geometry = true` is refused by `run` before it opens a device.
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
use endoctl_host::config::{PTM_UNCALIBRATED, StationConfig, TWIN_TOML};
use endoctl_host::launch::run_station;

/// The twin's acceptance of its exact Table I strings.
const NOMINAL: &str = "nominal_geometry = true";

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
    let text = TWIN_TOML
        .replacen(NOMINAL, "", 1)
        .replacen("[ptm]\n", &format!("[ptm]\n{keys}"), 1);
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

/// The twin's station file without `nominal_geometry = true`: a lab's file before calibration.
fn uncalibrated_station(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("endoctl-unit-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    assert!(TWIN_TOML.contains(NOMINAL));
    std::fs::write(dir.join("station.toml"), TWIN_TOML.replacen(NOMINAL, "", 1)).unwrap();
    dir.join("station.toml")
}

#[test]
fn f14_nominal_geometry_and_a_unit_calibration_together_are_refused_with_the_key() {
    let path = station("both", Some(1042), "cal/ptm.toml", 1042);
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "[ptm]\n",
        &format!("[ptm]\n{NOMINAL}\n"),
        1,
    );
    std::fs::write(&path, text).unwrap();
    let e = StationConfig::load(&path).unwrap_err();
    assert!(e.to_string().starts_with("[ptm] nominal_geometry:"), "{e}");
    // `nominal_geometry = false` is the default, and allowed with a calibration.
    let path = station("both-false", Some(1042), "cal/ptm.toml", 1042);
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "[ptm]\n",
        "[ptm]\nnominal_geometry = false\n",
        1,
    );
    std::fs::write(&path, text).unwrap();
    let s = StationConfig::load(&path).unwrap();
    assert!(!s.ptm_nominal_geometry);
    assert_eq!(s.ptm_geometry_refusal(), None);
}

#[test]
fn f14_a_station_without_calibration_or_nominal_geometry_is_refused_before_any_device() {
    let s = StationConfig::load(uncalibrated_station("lib")).unwrap();
    assert!(!s.ptm_nominal_geometry && s.ptm_unit_calibration.is_none());
    assert_eq!(s.ptm_geometry_refusal(), Some(PTM_UNCALIBRATED));
    // The devices are the twin's `:0` placeholders: had the refusal not come first, the
    // bring-up would have failed at a device step instead.
    let e = run_station(&s, std::iter::empty()).unwrap_err();
    assert_eq!(e.step, "ptm calibration", "{e}");
    assert!(e.message.starts_with(PTM_UNCALIBRATED), "{e}");
    assert!(e.message.contains("12 of 50"), "{e}");
    // The twin accepts its nominal geometry; so does a calibrated station.
    assert_eq!(StationConfig::twin().unwrap().ptm_geometry_refusal(), None);
    let calibrated = StationConfig::load(station("cal", Some(1042), "cal/ptm.toml", 1042)).unwrap();
    assert_eq!(calibrated.ptm_geometry_refusal(), None);
}

#[test]
fn f14_the_binary_refuses_to_run_an_uncalibrated_station_and_check_warns() {
    let path = uncalibrated_station("bin");
    let bin = env!("CARGO_BIN_EXE_endoctl-host");
    let run = std::process::Command::new(bin)
        .args(["run", "--config"])
        .arg(&path)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains(PTM_UNCALIBRATED), "{err}");
    assert!(!err.contains("station running"), "{err}");
    let check = std::process::Command::new(bin)
        .args(["check", "--config"])
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&check.stderr);
    assert!(check.status.success(), "{err}");
    assert!(err.contains("`run` refuses this station"), "{err}");
    let out = String::from_utf8_lossy(&check.stdout);
    assert!(out.contains("PTM uncalibrated: `run` refuses it"), "{out}");
}

/// Without `[controller] variant` a station runs (d) with its unit's calibration and (c) on
/// the written geometry (`nominal_geometry = true`), where (d) was measured to lose
/// (docs/feedforward.md); a variant the file names is kept either way.
#[test]
fn the_variant_defaults_to_d_with_a_calibration_and_to_c_on_the_nominal_geometry() {
    use endoctl::control::Variant;
    let named = "variant = \"feed_forward\"\n";
    assert!(TWIN_TOML.contains(named));
    let variant = |text: &str| {
        StationConfig::from_toml_str(text)
            .unwrap()
            .controller
            .hybrid
            .variant
    };
    // The twin names (d) and accepts the nominal geometry (its strings are exact).
    assert_eq!(variant(TWIN_TOML), Variant::FeedForward);
    let unnamed = TWIN_TOML.replacen(named, "", 1);
    assert_eq!(variant(&unnamed), Variant::Hybrid);
    let hybrid = TWIN_TOML.replacen(named, "variant = \"hybrid\"\n", 1);
    assert_eq!(variant(&hybrid), Variant::Hybrid);
    // With the unit's calibration and no variant: (d).
    let path = station("variant", Some(1042), "cal/ptm.toml", 1042);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!text.contains(NOMINAL));
    assert_eq!(
        StationConfig::load(&path)
            .unwrap()
            .controller
            .hybrid
            .variant,
        Variant::FeedForward
    );
    std::fs::write(&path, text.replacen(named, "", 1)).unwrap();
    let s = StationConfig::load(&path).unwrap();
    assert!(s.ptm_unit_calibration.is_some());
    assert_eq!(s.controller.hybrid.variant, Variant::FeedForward);
}
