//! The station file end to end: the shipped files parse and validate, the twin's file is the
//! simulation's controller configuration, absent keys take the library's defaults, and every
//! broken input is refused with its key.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::host::drivers::meca500::DriverConfig;
use endoctl::host::sim::canal::{CanalSpec, PROTAPER};
use endoctl::host::sim::surgery::SurgeryConfig;
use endoctl::host::sim::{frames, handpiece_load};
use endoctl::nalgebra::Vector3;
use endoctl::ptm::Geometry;
use endoctl::{Controller, ControllerConfig, Duration};
use endoctl_host::config::{ConfigError, FtDevice, Problem, StationConfig};

const TWIN: &str = include_str!("../twin.toml");
const EXAMPLE: &str = include_str!("../station.example.toml");

fn twin() -> StationConfig {
    StationConfig::from_toml_str(TWIN).unwrap_or_else(|e| panic!("twin.toml: {e}"))
}

/// `text` with `from` replaced by `to`, which must occur exactly once.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once");
    text.replacen(from, to, 1)
}

/// `text` with the commented lines from the one starting with `first` up to the next line that
/// is not a comment uncommented (the leading `# ` removed).
fn uncomment(text: &str, first: &str) -> String {
    let mut out = Vec::new();
    let mut inside = false;
    let mut found = false;
    for line in text.lines() {
        if line.starts_with(first) {
            inside = true;
            found = true;
        } else if inside && !line.starts_with('#') {
            inside = false;
        }
        if inside {
            out.push(line.strip_prefix("# ").unwrap_or(line).to_owned());
        } else {
            out.push(line.to_owned());
        }
    }
    assert!(found, "{first:?} not found");
    out.join("\n")
}

#[test]
fn the_twin_is_the_simulations_controller_configuration() {
    let twin = twin();
    // What src/host/sim/surgery.rs builds, with the handpiece's true load.
    let surgery = SurgeryConfig::new(0);
    assert_eq!(
        surgery.working_length_mm,
        CanalSpec::training().length_mm - 0.5
    );
    let mut expected = ControllerConfig::new(
        surgery.working_length_mm,
        frames(),
        Geometry::posterior(),
        handpiece_load().unwrap(),
    );
    // One deflection model per file, each the file's own, as the simulation configures them.
    let models: Vec<_> = surgery
        .files
        .iter()
        .map(|f| f.deflection_model().unwrap())
        .collect();
    expected.with_files(&models).unwrap();
    assert_eq!(twin.files.len(), surgery.files.len());
    // Field by field first, so that a difference names its field.
    let c = &twin.controller;
    assert_eq!(c.frames, expected.frames);
    assert_eq!(c.geometry, expected.geometry);
    assert_eq!(c.gravity, expected.gravity);
    assert_eq!(c.tracker, expected.tracker);
    assert_eq!(c.hybrid, expected.hybrid);
    assert_eq!(c.files, expected.files);
    assert_eq!(c.workflow, expected.workflow);
    assert_eq!(c.mapper, expected.mapper);
    assert_eq!(c.envelope, expected.envelope);
    assert_eq!(c.following, expected.following);
    assert_eq!(c.approach, expected.approach);
    assert_eq!(
        (
            c.period,
            c.max_age_strings,
            c.max_age_wrench,
            c.max_age_joints
        ),
        (
            expected.period,
            expected.max_age_strings,
            expected.max_age_wrench,
            expected.max_age_joints
        )
    );
    assert_eq!(c.hold_time, expected.hold_time);
    assert_eq!(
        (c.overrun_factor, c.ptm_reject_limit),
        (expected.overrun_factor, expected.ptm_reject_limit)
    );
    assert_eq!(c.speed_filter_alpha, expected.speed_filter_alpha);
    assert_eq!(c.speed_window, expected.speed_window);
    assert_eq!(c.max_plausible_force_n, expected.max_plausible_force_n);
    assert_eq!(
        c.max_plausible_torque_nmm,
        expected.max_plausible_torque_nmm
    );
    assert_eq!(c.gravity_base, expected.gravity_base);
    assert_eq!(*c, expected);
    assert!(Controller::new(twin.controller).is_ok());

    // The procedure's files are the simulation's.
    let files: Vec<_> = twin.files.iter().map(|f| f.protaper().unwrap()).collect();
    assert_eq!(files, surgery.files);
    assert_eq!(files, PROTAPER[..3].to_vec());

    // Loopback devices, ports assigned by the twin; Net F/T.
    assert!(twin.robot.addr.ip().is_loopback() && twin.robot.addr.port() == 0);
    assert!(twin.board.addr().unwrap().ip().is_loopback());
    // The driver's defaults, but the feed every 1 ms (max_age_joints is 4 ms).
    assert_eq!(
        twin.robot.driver,
        DriverConfig::default().with_monitoring_interval_s(0.001)
    );
    match &twin.ft {
        FtDevice::NetFt {
            addr,
            scaling,
            max_counts,
            read_timeout,
        } => {
            assert!(addr.ip().is_loopback());
            assert_eq!(scaling.counts_per_force(), 1_000_000);
            assert_eq!(*max_counts, None);
            assert!(*read_timeout < std::time::Duration::from_millis(2));
        }
        FtDevice::Ethercat { .. } => panic!("the twin's F/T is a Net F/T"),
    }
    assert_eq!(twin.station.period, Duration::from_millis(2));
    assert!(!twin.station.realtime);
    assert_eq!(twin.strings, None);
}

#[test]
fn the_example_parses_and_validates_with_each_of_its_alternatives() {
    let example = StationConfig::from_toml_str(EXAMPLE).unwrap_or_else(|e| panic!("{e}"));
    assert!(example.station.realtime);
    assert_eq!(
        example.controller.tracker.sensor_range_mm,
        Some((30.0, 80.0))
    );
    assert_eq!(example.controller.workflow.working_length_mm, Some(20.5));
    assert!(matches!(example.ft, FtDevice::NetFt { .. }));
    assert!(Controller::new(example.controller).is_ok());

    // The EtherCAT F/T instead of the Net F/T.
    let start = EXAMPLE.find("[devices.ft]").unwrap();
    let end = EXAMPLE.find("# ... or an ATI EtherCAT").unwrap();
    let mut text = EXAMPLE.to_owned();
    text.replace_range(start..end, "");
    let text = uncomment(&text, "# [devices.ft]");
    match StationConfig::from_toml_str(&text)
        .unwrap_or_else(|e| panic!("{e}"))
        .ft
    {
        FtDevice::Ethercat { interface, config } => {
            assert_eq!(interface, "eth1");
            assert_eq!(config.bias_cycles, 10);
            assert_eq!(config.pdu_timeout, std::time::Duration::from_micros(1500));
            assert_eq!(config.eeprom_timeout, std::time::Duration::from_millis(100));
        }
        other => panic!("{other:?}"),
    }

    // The commented tables: a string calibration, a file model, a custom file, own geometry.
    let text = uncomment(EXAMPLE, "# [ptm.calibration]");
    let text = uncomment(&text, "# [controller.file_model]");
    let text = uncomment(&text, "# [[workflow.file_spec]]");
    let text = edit(
        &text,
        "files = [\"S1\", \"S2\", \"F1\"]",
        "files = [\"S1\", \"X1\"]",
    );
    let text = uncomment(&text, "# anchors = [");
    let text = edit(&text, "preset = \"posterior\"", "");
    let c = StationConfig::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let strings = c.strings.unwrap();
    assert_eq!(strings.calibration[0].offset_mm, 100.0);
    assert_eq!((strings.min_mm, strings.max_mm), (30.0, 80.0));
    assert_eq!(c.controller.files.get(0).l_ata_mm(), 15.0);
    assert_eq!(c.files[1].name, "X1");
    assert_eq!(c.files[1].protaper(), None);
    assert_eq!(c.controller.geometry, Geometry::posterior());
}

#[test]
fn the_ethercat_eeprom_timeout_is_read_and_checked() {
    let start = EXAMPLE.find("[devices.ft]").unwrap();
    let end = EXAMPLE.find("# ... or an ATI EtherCAT").unwrap();
    let mut text = EXAMPLE.to_owned();
    text.replace_range(start..end, "");
    let text = uncomment(&text, "# [devices.ft]");
    let set = edit(&text, "eeprom_timeout_ms = 100", "eeprom_timeout_ms = 250");
    match StationConfig::from_toml_str(&set)
        .unwrap_or_else(|e| panic!("{e}"))
        .ft
    {
        FtDevice::Ethercat { config, .. } => {
            assert_eq!(config.eeprom_timeout, std::time::Duration::from_millis(250));
        }
        other => panic!("{other:?}"),
    }
    let zero = edit(&text, "eeprom_timeout_ms = 100", "eeprom_timeout_ms = 0");
    let message = StationConfig::from_toml_str(&zero).unwrap_err().to_string();
    assert!(
        message.starts_with("[devices.ft] eeprom_timeout_ms: must be > 0"),
        "{message}"
    );
}

#[test]
fn absent_keys_take_the_library_defaults() {
    let minimal = r#"
[station]
name = "minimal"
[ptm]
preset = "posterior"
[frames.tcp]
translation_mm = [0.0, 0.0, 110.0]
[frames.sensor]
translation_mm = [0.0, 0.0, -98.0]
[frames.ptm_base]
translation_mm = [0.0, 0.0, 110.0]
rpy_deg = [0.0, 90.0, 0.0]
[ft.gravity]
mass_kg = 0.22
com_mm = [8.0, 0.0, 45.0]
force_bias_n = [0.15, -0.08, 0.30]
torque_bias_nmm = [2.0, -1.5, 0.8]
[workflow]
working_length_mm = 9.8
files = ["S1", "S2", "F1"]
[devices.robot]
addr = "127.0.0.1:10000"
[devices.ft]
kind = "ethercat"
interface = "eth0"
[devices.board]
addr = "127.0.0.1:5000"
"#;
    let c = StationConfig::from_toml_str(minimal).unwrap_or_else(|e| panic!("{e}"));
    // The twin writes the defaults out; leaving them out changes nothing.
    assert_eq!(c.controller, twin().controller);
    // The driver's defaults with the station's 1 ms feed.
    assert_eq!(
        c.robot.driver,
        DriverConfig::default().with_monitoring_interval_s(0.001)
    );
    assert_eq!(
        c.station.telemetry_capacity,
        endoctl_host::config::DEFAULT_TELEMETRY_CAPACITY
    );
    match c.ft {
        FtDevice::Ethercat { config, .. } => {
            assert_eq!(
                config,
                endoctl::host::drivers::ethercat::EthercatConfig::new()
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_period_may_be_given_in_ms_and_rotations_follow_the_documented_convention() {
    let ms = edit(TWIN, "period_us = 2000", "period_ms = 2");
    assert_eq!(
        StationConfig::from_toml_str(&ms).unwrap().controller,
        twin().controller
    );
    // rpy_deg = [roll, pitch, yaw], R = Rz(yaw) Ry(pitch) Rx(roll): yaw 90° turns x into y,
    // and roll is applied first.
    let text = edit(
        TWIN,
        "translation_mm = [0.0, 0.0, -98.0]\nrpy_deg = [0.0, 0.0, 0.0]",
        "translation_mm = [0.0, 0.0, -98.0]\nrpy_deg = [90.0, 0.0, 90.0]",
    );
    let c = StationConfig::from_toml_str(&text).unwrap();
    let r = c.controller.frames.sensor_in_file.rotation;
    assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-12);
    // Roll 90° about x first takes y to z, then yaw about z leaves z.
    assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-12);
}

/// Each broken input: (text to replace in twin.toml, replacement, the key the error must
/// start with, a fragment of the message).
const BROKEN: &[(&str, &str, &str, &str)] = &[
    (
        "hold_time_ms = 20",
        "hold_tme_ms = 20",
        "[controller] hold_tme_ms (line",
        "unknown field",
    ),
    (
        "preset = \"posterior\"",
        "anchors = [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [0.0, 4.0, 1.0], [0.0, 5.0, 2.0]]\nbases = [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [0.0, 4.0, 1.0], [0.0, 5.0, 2.0], [1.0, 5.0, 2.0]]",
        "[ptm] anchors (line",
        "invalid length 5, expected an array of length 6",
    ),
    (
        "preset = \"posterior\"",
        "anchors = [[0.0, 17.37, -7.7], [0.0, 17.37, -7.7], [0.0, 8.62, 16.93], [0.0, -17.37, -7.7], [0.0, -17.9, -6.37], [0.0, -8.62, 16.93]]\nbases = [[29.73, 34.78, 12.41], [29.73, 44.78, 31.41], [29.73, 35.22, 45.59], [29.73, -35.22, 12.41], [29.73, -45.22, 31.41], [29.73, -34.78, 45.59]]",
        "[ptm] anchors[1]:",
        "the anchor is 0 mm from anchor 0",
    ),
    (
        "preset = \"posterior\"",
        "preset = \"lateral\"",
        "[ptm] preset:",
        "unknown name \"lateral\"",
    ),
    (
        "hold_time_ms = 20",
        "hold_time_ms = -5",
        "[controller] hold_time_ms:",
        "must be > 0 (got -5)",
    ),
    (
        "hold_time_ms = 20",
        "hold_time_ms = 1",
        "[controller] hold_time_ms:",
        "must be >= the control period (ms) = 2 (got 1)",
    ),
    (
        "ptm_reject_limit = 3",
        "ptm_reject_limit = 11",
        "[controller] ptm_reject_limit:",
        "must be in [1, 10] (got 11)",
    ),
    (
        "force_loop_hz = 100",
        "force_loop_hz = 300",
        "[controller] force_loop_hz:",
        "must divide",
    ),
    (
        "variant = \"feed_forward\"",
        "variant = \"c\"",
        "[controller] variant:",
        "unknown name \"c\"",
    ),
    (
        "tick_budget_us = 1000",
        "tick_budget_us = 2000",
        "[devices.robot] tick_budget_us:",
        "must be shorter than the control period (got 2000 us, period 2000 us)",
    ),
    (
        "monitoring_interval_s = 0.001 ",
        "monitoring_interval_s = 0.01 ",
        "[devices.robot] monitoring_interval_s:",
        "must be <= [controller] max_age_joints_ms / 2 (in s) = 0.002 (got 0.01)",
    ),
    (
        "vel_timeout_s = 0.05",
        "vel_timeout_s = 0.002",
        "[devices.robot] vel_timeout_s:",
        "must be longer than the control period",
    ),
    (
        "addr = \"127.0.0.1:0\"        # the twin's Meca500",
        "addr = \"meca500.local\" # the twin's Meca500",
        "[devices.robot] addr:",
        "must be ip:port",
    ),
    (
        "addr = \"127.0.0.1:0\"        # the twin's PTM",
        "addr = \"0.0.0.0:5000\" # the twin's PTM",
        "[devices.board] addr:",
        "one device",
    ),
    (
        "files = [\"S1\", \"S2\", \"F1\"]",
        "files = [\"S1\", \"S9\"]",
        "[workflow] files[1]:",
        "unknown name \"S9\" (known: S1, S2, F1, F2, F3)",
    ),
    (
        "files = [\"S1\", \"S2\", \"F1\"]",
        "files = []",
        "[workflow] files:",
        "at least one file",
    ),
    (
        "kind = \"netft\"\n",
        "",
        "[devices.ft] kind (line",
        "missing field `kind`",
    ),
    (
        "kind = \"netft\"",
        "kind = \"usb\"",
        "[devices.ft] kind (line",
        "unknown variant `usb`",
    ),
    (
        "read_timeout_us = 0 ",
        "read_timout_us = 0 ",
        "[devices.ft] read_timout_us (line",
        "unknown field",
    ),
    (
        "read_timeout_us = 0 ",
        "read_timeout_us = 5000 ",
        "[devices.ft] read_timeout_us:",
        "shorter than the control period",
    ),
    (
        "counts_per_force = 1000000",
        "counts_per_force = 0",
        "[devices.ft] counts_per_force:",
        "(got 0)",
    ),
    (
        "force_unit = \"N\"",
        "force_unit = \"dyn\"",
        "[devices.ft] force_unit:",
        "unknown name",
    ),
    (
        "working_length_mm = 9.8",
        "working_length_mm = -1.0",
        "[workflow] working_length_mm:",
        "must be > 0 (got -1)",
    ),
    (
        "working_length_mm = 9.8     # the training canal's 10.3 mm - 0.5 mm\n",
        "",
        "[workflow] working_length_mm (line",
        "missing field",
    ),
    (
        "depth_max_mm = 28.0",
        "depth_max_mm = 9.0",
        "[controller.envelope] depth_max_mm:",
        "must be >= [workflow] working_length_mm = 9.8 (got 9)",
    ),
    (
        "cleaning_force_steps_n = [0.4, 0.6, 0.8, 1.0]",
        "cleaning_force_steps_n = [0.4, 0.8, 0.6, 1.0]",
        "[workflow] cleaning_force_steps_n[2]:",
        "must be >= the step before = 0.8 (got 0.6)",
    ),
    (
        "sustained_lateral_force_n = 3.0",
        "sustained_lateral_force_n = 4.0",
        "[workflow] sustained_lateral_force_n:",
        "must be < lateral_force_limit_n = 3.9 (got 4)",
    ),
    (
        "k_a = [800.0, 800.0, 1600.0",
        "k_a = [800.0, 800.0, -1600.0",
        "[controller.admittance] k_a[2]:",
        "must be >= 0 (got -1600)",
    ),
    (
        "translation_mm = [0.0, 0.0, -98.0]",
        "translation_mm = [0.0, 0.0, -98.0, 1.0]",
        "[frames.sensor] translation_mm (line",
        "invalid length 4, expected an array of length 3",
    ),
    (
        "k_f = [2.0, 2.0]",
        "k_f = [2.0, 2.0, 0.0]",
        "[controller.compensator] k_f (line",
        "invalid length 3",
    ),
    (
        "speed_window_ms = 80",
        "speed_window_ms = 200",
        "[controller] speed_window_ms:",
        "must be in [2, 127.999] (got 200)",
    ),
    (
        "min_speed_mm_s = 0.5",
        "min_speed_mm_s = 20.0",
        "[controller.approach] min_speed_mm_s:",
        "must be <= free_speed_mm_s = 10 (got 20)",
    ),
    (
        "reverse_torque_threshold_nmm = 8.0",
        "reverse_torque_threshold_nmm = 12.0",
        "[workflow] reverse_torque_threshold_nmm:",
        "must be < axial_torque_limit_nmm = 12 (got 12)",
    ),
    (
        "period_us = 2000",
        "period_us = 3000",
        "[station] period_us:",
        "must divide one second",
    ),
    (
        "period_us = 2000",
        "period_us = 2000\nperiod_ms = 2",
        "[station] period_ms:",
        "not both",
    ),
    (
        "period_us = 2000",
        "period_us = 1.5",
        "[station] period_us:",
        "whole number of microseconds",
    ),
    (
        "telemetry_capacity = 4096",
        "telemetry_capacity = 0",
        "[station] telemetry_capacity:",
        "(got 0)",
    ),
    (
        "rpy_deg = [0.0, 90.0, 0.0]",
        "rpy_deg = [nan, 90.0, 0.0]",
        "[frames.ptm_base] rpy_deg[0]:",
        "must be finite",
    ),
    (
        "mass_kg = 0.22",
        "mass_kg = -0.22",
        "[ft.gravity] mass_kg:",
        "must be >= 0 (got -0.22)",
    ),
    (
        "mass_kg = 0.22",
        "mass_kg = \"heavy\"",
        "[ft.gravity] mass_kg (line",
        "invalid type",
    ),
    (
        "max_plausible_force_n = 240.0",
        "max_plausible_force_n = 0.0",
        "[ft] max_plausible_force_n:",
        "must be > 0 (got 0)",
    ),
    (
        "max_iterations = 30",
        "max_iterations = 0",
        "[ptm.tracker] max_iterations:",
        "(got 0)",
    ),
    (
        "half_stroke_mm = 19.0",
        "half_stroke_mm = 19.0\nsensor_range_mm = [80.0, 30.0]",
        "[ptm] sensor_range_mm[1]:",
        "must be > sensor_range_mm[0] = 80 (got 30)",
    ),
    (
        "tilt_max_deg = 10.0",
        "tilt_max_deg = 180.0",
        "[controller.envelope] tilt_max_deg:",
        "(got 180)",
    ),
    (
        "name = \"digital twin\"",
        "name = \"\"",
        "[station] name:",
        "non-empty",
    ),
    (
        "[devices.board]\naddr = \"127.0.0.1:0\"",
        "",
        "[devices] board (line",
        "missing field `board`",
    ),
    (
        "[devices.board]\naddr = \"127.0.0.1:0\"",
        "[devices.board]\naddr = \"127.0.0.1:0\"\nserial = \"/dev/ttyACM0\"",
        "[devices.board] addr:",
        "either addr (UDP) or serial",
    ),
    (
        "[devices.board]\naddr = \"127.0.0.1:0\"",
        "[devices.board]\naddr = \"127.0.0.1:0\"\nbaud = 115200",
        "[devices.board] baud:",
        "baud only with serial",
    ),
    (
        "[devices.board]\naddr = \"127.0.0.1:0\"",
        "[devices.board]\nserial = \"/dev/ttyACM0\"\nbaud = 0",
        "[devices.board] baud:",
        "",
    ),
    (
        "[station]",
        "[extra]\nx = 1\n\n[station]",
        "extra (line",
        "unknown field `extra`",
    ),
    (
        "# the twin's PTM acquisition board (port assigned by the twin)",
        "\n[[workflow.file_spec]]\nname = \"S2\"\ntip_diameter_mm = 0.2\ntaper = 0.04\ntaper_change = 0.0\nmax_diameter_mm = 1.2",
        "[workflow.file_spec[0]] name:",
        "\"S2\" is defined twice",
    ),
];

#[test]
fn broken_inputs_name_their_key() {
    for (from, to, key, fragment) in BROKEN {
        let text = edit(TWIN, from, to);
        let e = match StationConfig::from_toml_str(&text) {
            Ok(_) => panic!("accepted: {to:?}"),
            Err(e) => e,
        };
        let message = e.to_string();
        assert!(
            message.starts_with(key),
            "{to:?}: expected {key:?}, got {message:?}"
        );
        assert!(
            message.contains(fragment),
            "{to:?}: expected {fragment:?} in {message:?}"
        );
        assert!(e.key().is_some(), "{message}");
    }
}

#[test]
fn errors_carry_their_numbers() {
    let text = edit(TWIN, "tick_budget_us = 1000", "tick_budget_us = 2500");
    match StationConfig::from_toml_str(&text).unwrap_err() {
        ConfigError::Invalid { key, problem } => {
            assert_eq!(
                (key.table.as_str(), key.name.as_str()),
                ("devices.robot", "tick_budget_us")
            );
            assert_eq!(
                problem,
                Problem::NotShorterThanPeriod {
                    got_us: 2500,
                    period_us: 2000
                }
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn syntax_errors_name_the_line() {
    let text = edit(TWIN, "hold_time_ms = 20", "hold_time_ms = = 20");
    match StationConfig::from_toml_str(&text).unwrap_err() {
        ConfigError::Syntax { line, .. } => {
            let expected = TWIN
                .lines()
                .position(|l| l.starts_with("hold_time_ms"))
                .unwrap()
                + 1;
            assert_eq!(line, expected);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn load_reads_a_file_and_names_a_missing_one() {
    let dir = std::env::temp_dir().join(format!("endoctl-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("station.toml");
    std::fs::write(&path, TWIN).unwrap();
    assert_eq!(StationConfig::load(&path).unwrap(), twin());
    let missing = dir.join("absent.toml");
    let e = StationConfig::load(&missing).unwrap_err();
    match &e {
        ConfigError::Io { path, source } => {
            assert_eq!(path, &missing);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `[devices.board]` on a serial port: the path and the rate (default 921,600 baud, the
/// STM32F405 firmware's), shown by `check`'s Display.
#[test]
fn a_board_on_a_serial_port() {
    use endoctl_host::config::BoardDevice;
    let text = edit(
        TWIN,
        "[devices.board]\naddr = \"127.0.0.1:0\"",
        "[devices.board]\nserial = \"/dev/ttyACM0\"",
    );
    let c = StationConfig::from_toml_str(&text).unwrap();
    assert_eq!(
        c.board,
        BoardDevice::Serial {
            path: "/dev/ttyACM0".into(),
            baud: 921_600
        }
    );
    assert_eq!(c.board.to_string(), "/dev/ttyACM0 at 921600 baud");
    assert_eq!(c.board.addr(), None);
}

#[test]
fn each_file_gets_its_own_deflection_model_unless_one_is_given() {
    // The example's S1, S2, F1: each the S1 fit scaled by the file's own bending stiffness.
    let example = StationConfig::from_toml_str(EXAMPLE).unwrap_or_else(|e| panic!("{e}"));
    let files = &example.controller.files;
    assert_eq!(files.len(), 3);
    for (i, f) in PROTAPER.iter().take(3).enumerate() {
        assert_eq!(*files.get(i), f.deflection_model().unwrap(), "{}", f.name);
    }
    // S2 and F1 are thicker than S1 at mid-length: stiffer, so less compliant, at every length.
    for l in [2.0, 8.0, 14.0] {
        let s1 = files.get(0).compliance(l);
        assert!(files.get(1).compliance(l) < s1 && files.get(2).compliance(l) < s1);
    }
    // A custom file gets its model from its own shape.
    let text = uncomment(EXAMPLE, "# [[workflow.file_spec]]");
    let text = edit(
        &text,
        "files = [\"S1\", \"S2\", \"F1\"]",
        "files = [\"X1\", \"S1\"]",
    );
    let c = StationConfig::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let x1 = c.files[0].clone();
    let spec = endoctl::host::sim::canal::FileSpec {
        name: "X1",
        tip_diameter_mm: x1.tip_diameter_mm,
        taper: x1.taper,
        taper_change: x1.taper_change,
        max_diameter_mm: x1.max_diameter_mm,
    };
    assert_eq!(*c.controller.files.get(0), spec.deflection_model().unwrap());
    assert_eq!(
        *c.controller.files.get(1),
        PROTAPER[0].deflection_model().unwrap()
    );
    // `[controller.file_model]` is the one model of every file.
    let text = uncomment(EXAMPLE, "# [controller.file_model]");
    let c = StationConfig::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.controller.files.len(), 1);
    assert_eq!(c.controller.files.get(2), c.controller.files.get(0));
    assert_eq!(c.controller.files.get(0).l_ata_mm(), 15.0);
    // More files than the controller holds models for is refused at `workflow.files`.
    let many = format!("files = [{}]", ["\"S1\""; 9].join(", "));
    let text = edit(EXAMPLE, "files = [\"S1\", \"S2\", \"F1\"]", &many);
    match StationConfig::from_toml_str(&text).unwrap_err() {
        ConfigError::Invalid { key, problem } => {
            assert_eq!(
                (key.table.as_str(), key.name.as_str()),
                ("workflow", "files")
            );
            assert_eq!(
                problem,
                Problem::OutOfRange {
                    got: 9.0,
                    min: 1.0,
                    max: 8.0
                }
            );
        }
        other => panic!("{other:?}"),
    }
}
