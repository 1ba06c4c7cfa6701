//! [`RawStation`] → [`StationConfig`]: each table's values checked where they are read (the key
//! named in the error), unit conversions (ms, µs, s → the library's durations; degrees →
//! radians; roll-pitch-yaw → quaternions), absent keys left at the library's defaults, then the
//! library's own validation of every block and, last, [`Controller::new`] on the result.

use std::time::Duration as StdDuration;

use endoctl::control::Variant;
use endoctl::deflection::FileModel;
use endoctl::ft::{AtiOutputs, AtiScaling, BiasSequencer, ForceUnit, GravityModel, TorqueUnit};
use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPotError};
use endoctl::host::drivers::ethercat::EthercatConfig;
use endoctl::host::drivers::meca500::{DriverConfig, MAX_TICK_BUDGET};
use endoctl::host::sim::canal::PROTAPER;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, MAX_ITERATIONS_LIMIT, TrackerConfig};
use endoctl::{Controller, ControllerConfig, Duration, Frames};

use super::error::{ConfigError, Problem};
use super::file::{
    Arr, RawController, RawFrames, RawFt, RawFtDevice, RawPose, RawPtm, RawRobot, RawStation,
    RawStationParams, RawWorkflow,
};
use super::library;
use super::station::{
    BoardDevice, FtDevice, RobotDevice, StationConfig, StationFile, StationParams,
};
use super::validate::At;

/// Default `[station] telemetry_capacity`, ticks: 8 s at 500 Hz.
pub const DEFAULT_TELEMETRY_CAPACITY: usize = 4096;
/// Default Net F/T `read_timeout_us`: half the 2 ms period.
pub const DEFAULT_NETFT_READ_TIMEOUT_US: u64 = 1_000;

const US: f64 = 1.0;
const MS: f64 = 1_000.0;
const S: f64 = 1_000_000.0;

/// Builds and validates the station.
pub(crate) fn build(raw: RawStation) -> Result<StationConfig, ConfigError> {
    let station = station(&raw.station)?;
    let period_us = station.period.as_micros();
    let geometry = geometry(&raw.ptm)?;
    let frames = frames(&raw.frames)?;
    let gravity = gravity(&raw.ft)?;
    let wf = At("workflow");
    let working_length_mm = wf.positive("working_length_mm", raw.workflow.working_length_mm)?;
    let mut c = ControllerConfig::new(working_length_mm, frames, geometry, gravity);
    c.period = station.period;
    c.hybrid.tick_hz = u32::try_from(1_000_000 / period_us).unwrap_or(u32::MAX);
    tracker(&raw.ptm, &mut c.tracker)?;
    ft_limits(&raw.ft, &mut c)?;
    controller(&raw.controller, &mut c)?;
    workflow(&raw.workflow, &mut c)?;
    check_blocks(&c)?;
    Controller::new(c).map_err(library::controller)?;
    Ok(StationConfig {
        strings: strings(&raw.ptm)?,
        files: files(&raw.workflow)?,
        robot: robot(&raw.devices.robot, period_us)?,
        ft: ft_device(&raw.devices.ft, period_us)?,
        board: BoardDevice {
            addr: At("devices.board").addr("addr", &raw.devices.board.addr)?,
        },
        station,
        controller: c,
    })
}

fn station(raw: &RawStationParams) -> Result<StationParams, ConfigError> {
    let at = At("station");
    if raw.name.trim().is_empty() {
        return Err(at.err(
            "name",
            Problem::Choice {
                expected: "a non-empty name",
            },
        ));
    }
    let period_us = match (raw.period_us, raw.period_ms) {
        (Some(_), Some(_)) => {
            return Err(at.err(
                "period_ms",
                Problem::Choice {
                    expected: "either period_us or period_ms, not both",
                },
            ));
        }
        (Some(us), None) => at.micros("period_us", us, US)?,
        (None, Some(ms)) => at.micros("period_ms", ms, MS)?,
        (None, None) => endoctl::preset::config::<f64>().period.as_micros(),
    };
    let key = if raw.period_ms.is_some() {
        "period_ms"
    } else {
        "period_us"
    };
    if !1_000_000u64.is_multiple_of(period_us) {
        return Err(at.err(
            key,
            Problem::Rate {
                got: period_us as f64,
                rule: "the period in us must divide one second (2000 us = 500 Hz)",
            },
        ));
    }
    let capacity = match raw.telemetry_capacity {
        Some(n) => at.count("telemetry_capacity", n, 1, 1 << 24)? as usize,
        None => DEFAULT_TELEMETRY_CAPACITY,
    };
    Ok(StationParams {
        name: raw.name.clone(),
        period: Duration::from_micros(period_us),
        realtime: raw.realtime.unwrap_or(false),
        telemetry_capacity: capacity,
    })
}

fn points(
    at: At<'_>,
    name: &str,
    rows: &Arr<Arr<f64, 3>, 6>,
) -> Result<[Vector3<f64>; 6], ConfigError> {
    for (i, row) in rows.0.iter().enumerate() {
        at.finite_array(&format!("{name}[{i}]"), row.0)?;
    }
    Ok(rows.0.map(|r| Vector3::from(r.0)))
}

fn geometry(raw: &RawPtm) -> Result<Geometry<f64>, ConfigError> {
    let at = At("ptm");
    match (&raw.preset, &raw.anchors, &raw.bases) {
        (Some(preset), None, None) => match preset.as_str() {
            "posterior" => Ok(Geometry::posterior()),
            "anterior" => Ok(Geometry::anterior()),
            other => Err(at.err(
                "preset",
                Problem::UnknownName {
                    got: other.to_owned(),
                    known: "posterior, anterior".into(),
                },
            )),
        },
        (Some(_), _, _) => Err(at.err(
            "preset",
            Problem::Choice {
                expected: "either preset or anchors and bases, not both",
            },
        )),
        (None, Some(anchors), Some(bases)) => {
            Geometry::new(points(at, "anchors", anchors)?, points(at, "bases", bases)?)
                .map_err(library::ptm)
        }
        (None, None, _) => Err(at.err(
            "anchors",
            Problem::Choice {
                expected: "preset = \"posterior\" or six anchors and six bases",
            },
        )),
        (None, Some(_), None) => Err(at.err(
            "bases",
            Problem::Choice {
                expected: "six bases with the anchors",
            },
        )),
    }
}

fn tracker(raw: &RawPtm, t: &mut TrackerConfig<f64>) -> Result<(), ConfigError> {
    let ptm = At("ptm");
    if let Some(v) = raw.half_stroke_mm {
        t.half_stroke_mm = ptm.positive("half_stroke_mm", v)?;
    }
    if let Some(Arr([lo, hi])) = raw.sensor_range_mm {
        let lo = ptm.positive("sensor_range_mm[0]", lo)?;
        let hi = ptm.finite("sensor_range_mm[1]", hi)?;
        if !(hi > lo) {
            return Err(ptm.err(
                "sensor_range_mm[1]",
                Problem::NotAbove {
                    got: hi,
                    other: "sensor_range_mm[0]",
                    limit: lo,
                },
            ));
        }
        t.sensor_range_mm = Some((lo, hi));
    }
    let at = At("ptm.tracker");
    let r = &raw.tracker;
    if let Some(v) = r.tolerance_mm {
        t.tolerance = at.positive("tolerance_mm", v)?;
    }
    if let Some(n) = r.max_iterations {
        t.max_iterations =
            at.count("max_iterations", n, 1, i64::from(MAX_ITERATIONS_LIMIT))? as u32;
    }
    if let Some(v) = r.max_condition {
        t.max_condition = at.in_range("max_condition", v, 1.0, f64::MAX)?;
    }
    if let Some(v) = r.max_jump_mm {
        t.max_jump_mm = at.positive("max_jump_mm", v)?;
    }
    if let Some(v) = r.max_jump_deg {
        t.max_jump_deg = at.positive("max_jump_deg", v)?;
    }
    if let Some(v) = r.max_string_rate_mm_s {
        t.max_string_rate_mm_s = at.positive("max_string_rate_mm_s", v)?;
    }
    if let Some(p) = r.predict {
        t.predict = p;
    }
    t.validate().map_err(library::ptm)
}

fn strings(raw: &RawPtm) -> Result<Option<StringPotConfig<f64>>, ConfigError> {
    let Some(cal) = &raw.calibration else {
        return Ok(None);
    };
    let at = At("ptm.calibration");
    let offsets = at.finite_array("offset_mm", cal.offset_mm.0)?;
    let gains = at.finite_array("mm_per_count", cal.mm_per_count.0)?;
    for (i, g) in gains.iter().enumerate() {
        if *g == 0.0 {
            return Err(at.err(format!("mm_per_count[{i}]"), Problem::Zero));
        }
    }
    let Some(Arr([lo, hi])) = raw.sensor_range_mm else {
        return Err(At("ptm").err(
            "sensor_range_mm",
            Problem::Choice {
                expected: "the sensor range [min, max] mm with a calibration",
            },
        ));
    };
    let calibration = core::array::from_fn(|i| ChannelCalibration {
        offset_mm: offsets.get(i).copied().unwrap_or(0.0),
        mm_per_count: gains.get(i).copied().unwrap_or(0.0),
    });
    let mut config = StringPotConfig::new(calibration, lo, hi);
    if let Some(us) = cal.latency_us {
        config.latency = Duration::from_micros(micros0(at, "latency_us", us, US)?);
    }
    config.validate().map_err(|e| match e {
        StringPotError::Config {
            field: "min_mm/max_mm",
        } => At("ptm").err("sensor_range_mm", Problem::Library(e.to_string())),
        other => at.err("", Problem::Library(other.to_string())),
    })?;
    Ok(Some(config))
}

/// A duration ≥ 0 (zero allowed), whole µs.
fn micros0(at: At<'_>, name: &str, v: f64, unit: f64) -> Result<u64, ConfigError> {
    if at.non_negative(name, v)? == 0.0 {
        Ok(0)
    } else {
        at.micros(name, v, unit)
    }
}

fn pose(table: &str, raw: &RawPose) -> Result<Isometry3<f64>, ConfigError> {
    let at = At(table);
    let [x, y, z] = at.finite_array("translation_mm", raw.translation_mm.0)?;
    let [r, p, yaw] = at.finite_array("rpy_deg", raw.rpy_deg.map_or([0.0; 3], |a| a.0))?;
    for (i, a) in [r, p, yaw].iter().enumerate() {
        at.in_range(&format!("rpy_deg[{i}]"), *a, -360.0, 360.0)?;
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r.to_radians(), p.to_radians(), yaw.to_radians()),
    ))
}

fn frames(raw: &RawFrames) -> Result<Frames<f64>, ConfigError> {
    Ok(Frames {
        base_in_flange: pose("frames.ptm_base", &raw.ptm_base)?,
        file_in_flange: pose("frames.tcp", &raw.tcp)?,
        sensor_in_file: pose("frames.sensor", &raw.sensor)?,
    })
}

fn gravity(raw: &RawFt) -> Result<GravityModel<f64>, ConfigError> {
    let at = At("ft.gravity");
    let g = &raw.gravity;
    let mass = at.non_negative("mass_kg", g.mass_kg)?;
    let v = |name, a| at.finite_array(name, a).map(Vector3::from);
    GravityModel::new(
        mass,
        v("com_mm", g.com_mm.0)?,
        v("force_bias_n", g.force_bias_n.0)?,
        v("torque_bias_nmm", g.torque_bias_nmm.0)?,
    )
    .map_err(library::gravity)
}

fn ft_limits(raw: &RawFt, c: &mut ControllerConfig<f64>) -> Result<(), ConfigError> {
    let at = At("ft");
    if let Some(v) = raw.max_plausible_force_n {
        c.max_plausible_force_n = at.positive("max_plausible_force_n", v)?;
    }
    if let Some(v) = raw.max_plausible_torque_nmm {
        c.max_plausible_torque_nmm = at.positive("max_plausible_torque_nmm", v)?;
    }
    if let Some(Arr(g)) = raw.gravity_base_m_s2 {
        c.gravity_base = Vector3::from(at.finite_array("gravity_base_m_s2", g)?);
    }
    Ok(())
}

fn positive6(at: At<'_>, name: &str, v: [f64; 6]) -> Result<[f64; 6], ConfigError> {
    for (i, x) in v.iter().enumerate() {
        at.positive(&format!("{name}[{i}]"), *x)?;
    }
    Ok(v)
}

fn non_negative<const N: usize>(
    at: At<'_>,
    name: &str,
    v: [f64; N],
) -> Result<[f64; N], ConfigError> {
    for (i, x) in v.iter().enumerate() {
        at.non_negative(&format!("{name}[{i}]"), *x)?;
    }
    Ok(v)
}

fn duration(
    at: At<'_>,
    name: &str,
    v: Option<f64>,
    unit: f64,
    d: &mut Duration,
) -> Result<(), ConfigError> {
    if let Some(v) = v {
        *d = Duration::from_micros(at.micros(name, v, unit)?);
    }
    Ok(())
}

fn controller(raw: &RawController, c: &mut ControllerConfig<f64>) -> Result<(), ConfigError> {
    let at = At("controller");
    if let Some(v) = &raw.variant {
        c.hybrid.variant = match v.as_str() {
            "hybrid" => Variant::Hybrid,
            "admittance_compensator" => Variant::AdmittanceCompensator,
            "admittance_only" => Variant::AdmittanceOnly,
            other => {
                return Err(at.err(
                    "variant",
                    Problem::UnknownName {
                        got: other.to_owned(),
                        known: "hybrid, admittance_compensator, admittance_only".into(),
                    },
                ));
            }
        };
    }
    if let Some(hz) = raw.force_loop_hz {
        let hz = at.count("force_loop_hz", hz, 1, i64::from(c.hybrid.tick_hz))? as u32;
        if !c.hybrid.tick_hz.is_multiple_of(hz) {
            return Err(at.err(
                "force_loop_hz",
                Problem::Rate {
                    got: f64::from(hz),
                    rule: "must divide the tick rate 1 / period",
                },
            ));
        }
        c.hybrid.force_hz = hz;
    }
    duration(
        at,
        "max_age_strings_ms",
        raw.max_age_strings_ms,
        MS,
        &mut c.max_age_strings,
    )?;
    duration(
        at,
        "max_age_wrench_ms",
        raw.max_age_wrench_ms,
        MS,
        &mut c.max_age_wrench,
    )?;
    duration(
        at,
        "max_age_joints_ms",
        raw.max_age_joints_ms,
        MS,
        &mut c.max_age_joints,
    )?;
    duration(at, "hold_time_ms", raw.hold_time_ms, MS, &mut c.hold_time)?;
    duration(
        at,
        "speed_window_ms",
        raw.speed_window_ms,
        MS,
        &mut c.speed_window,
    )?;
    if let Some(n) = raw.overrun_factor {
        c.overrun_factor = at.count("overrun_factor", n, 2, 1000)? as u32;
    }
    if let Some(n) = raw.ptm_reject_limit {
        c.ptm_reject_limit = at.count("ptm_reject_limit", n, 1, 1000)? as u32;
    }
    if let Some(a) = raw.speed_filter_alpha {
        let a = at.finite("speed_filter_alpha", a)?;
        if !(a > 0.0 && a <= 1.0) {
            return Err(at.err(
                "speed_filter_alpha",
                Problem::OutOfRange {
                    got: a,
                    min: f64::MIN_POSITIVE,
                    max: 1.0,
                },
            ));
        }
        c.speed_filter_alpha = a;
    }
    let pd = At("controller.pd");
    let p = &mut c.hybrid.pd;
    if let Some(Arr(v)) = raw.pd.k_p {
        p.k_p = non_negative(pd, "k_p", v)?;
    }
    if let Some(Arr(v)) = raw.pd.k_d {
        p.k_d = non_negative(pd, "k_d", v)?;
    }
    if let Some(v) = raw.pd.derivative_cutoff_hz {
        p.derivative_cutoff_hz = pd.positive("derivative_cutoff_hz", v)?;
    }
    if let Some(Arr(v)) = raw.pd.limit {
        p.limit = positive6(pd, "limit", v)?;
    }
    let ad = At("controller.admittance");
    let a = &mut c.hybrid.admittance;
    if let Some(Arr(v)) = raw.admittance.m_a {
        a.m = positive6(ad, "m_a", v)?;
    }
    if let Some(Arr(v)) = raw.admittance.b_a {
        a.b = positive6(ad, "b_a", v)?;
    }
    if let Some(Arr(v)) = raw.admittance.k_a {
        a.k = non_negative(ad, "k_a", v)?;
    }
    if let Some(Arr(v)) = raw.admittance.limit {
        a.limit = positive6(ad, "limit", v)?;
    }
    if let Some(Arr(v)) = raw.admittance.max_offset {
        c.hybrid.max_offset = positive6(ad, "max_offset", v)?;
    }
    if let Some(Arr(v)) = raw.compensator.k_f {
        c.hybrid.k_f = non_negative(At("controller.compensator"), "k_f", v)?;
    }
    if let Some(m) = &raw.file_model {
        let fm = At("controller.file_model");
        let model = FileModel::new(
            fm.finite("lambda_mm_per_n", m.lambda_mm_per_n)?,
            fm.finite("phi_per_n_mm", m.phi_per_n_mm)?,
            fm.finite("l_vta_mm", m.l_vta_mm)?,
            fm.finite("l_ata_mm", m.l_ata_mm)?,
        )
        .map_err(library::file_model)?;
        c.file = match m.threshold_n {
            Some(t) => model
                .with_threshold(fm.non_negative("threshold_n", t)?)
                .map_err(library::file_model)?,
            None => model,
        };
    }
    let en = At("controller.envelope");
    let e = &mut c.envelope;
    if let Some(v) = raw.envelope.radius_mm {
        e.radius_mm = en.positive("radius_mm", v)?;
    }
    if let Some(v) = raw.envelope.depth_min_mm {
        e.depth_min_mm = en.finite("depth_min_mm", v)?;
    }
    if let Some(v) = raw.envelope.depth_max_mm {
        e.depth_max_mm = en.positive("depth_max_mm", v)?;
    }
    if let Some(v) = raw.envelope.tilt_max_deg {
        e.tilt_max_rad = en
            .in_range("tilt_max_deg", v, f64::MIN_POSITIVE, 179.0)?
            .to_radians();
    }
    let fo = At("controller.following");
    if let Some(v) = raw.following.tolerance_deg {
        c.following.tolerance_rad = fo.positive("tolerance_deg", v)?.to_radians();
    }
    if let Some(v) = raw.following.latency_ms {
        c.following.latency = Duration::from_micros(micros0(fo, "latency_ms", v, MS)?);
    }
    duration(
        fo,
        "time_constant_ms",
        raw.following.time_constant_ms,
        MS,
        &mut c.following.time_constant,
    )?;
    let ap = At("controller.approach");
    let r = &raw.approach;
    if let Some(v) = r.gain_per_s {
        c.approach.gain_per_s = ap.positive("gain_per_s", v)?;
    }
    if let Some(v) = r.min_speed_mm_s {
        c.approach.min_speed_mm_s = ap.positive("min_speed_mm_s", v)?;
    }
    if let Some(v) = r.free_speed_mm_s {
        c.approach.free_speed_mm_s = ap.positive("free_speed_mm_s", v)?;
    }
    if let Some(v) = r.margin_mm {
        c.approach.margin_mm = ap.non_negative("margin_mm", v)?;
    }
    let mp = At("controller.mapper");
    if let Some(v) = raw.mapper.length_scale_mm {
        c.mapper.length_scale_mm = mp.positive("length_scale_mm", v)?;
    }
    if let Some(v) = raw.mapper.min_singularity {
        c.mapper.min_singularity = mp.positive("min_singularity", v)?;
    }
    if let Some(v) = raw.mapper.speed_fraction {
        c.mapper.speed_fraction = mp.in_range("speed_fraction", v, f64::MIN_POSITIVE, 1.0)?;
    }
    Ok(())
}

fn workflow(raw: &RawWorkflow, c: &mut ControllerConfig<f64>) -> Result<(), ConfigError> {
    let at = At("workflow");
    let w = &mut c.workflow;
    let scalars: [(&str, Option<f64>, &mut f64); 11] = [
        (
            "insertion_force_n",
            raw.insertion_force_n,
            &mut w.insertion_force_n,
        ),
        (
            "reverse_torque_threshold_nmm",
            raw.reverse_torque_threshold_nmm,
            &mut w.reverse_torque_threshold_nmm,
        ),
        ("cleaning_rpm", raw.cleaning_rpm, &mut w.cleaning_rpm),
        ("reverse_rpm", raw.reverse_rpm, &mut w.reverse_rpm),
        (
            "disengage_force_n",
            raw.disengage_force_n,
            &mut w.disengage_force_n,
        ),
        (
            "lateral_force_limit_n",
            raw.lateral_force_limit_n,
            &mut w.lateral_force_limit_n,
        ),
        (
            "axial_torque_limit_nmm",
            raw.axial_torque_limit_nmm,
            &mut w.axial_torque_limit_nmm,
        ),
        (
            "sustained_lateral_force_n",
            raw.sustained_lateral_force_n,
            &mut w.sustained_lateral_force_n,
        ),
        (
            "sustained_axial_torque_nmm",
            raw.sustained_axial_torque_nmm,
            &mut w.sustained_axial_torque_nmm,
        ),
        (
            "tracking_error_limit_mm",
            raw.tracking_error_limit_mm,
            &mut w.tracking_error_limit_mm,
        ),
        (
            "patient_speed_limit_mm_s",
            raw.patient_speed_limit_mm_s,
            &mut w.patient_speed_limit_mm_s,
        ),
    ];
    for (name, value, field) in scalars {
        if let Some(v) = value {
            *field = at.positive(name, v)?;
        }
    }
    if let Some(Arr(steps)) = raw.cleaning_force_steps_n {
        positive6_n(at, "cleaning_force_steps_n", &steps)?;
        w.cleaning_force_steps_n = steps;
    }
    duration(
        at,
        "force_step_period_s",
        raw.force_step_period_s,
        S,
        &mut w.force_step_period,
    )?;
    duration(
        at,
        "reverse_duration_s",
        raw.reverse_duration_s,
        S,
        &mut w.reverse_duration,
    )?;
    duration(
        at,
        "reverse_clear_time_s",
        raw.reverse_clear_time_s,
        S,
        &mut w.reverse_clear_time,
    )?;
    if let Some(n) = raw.max_consecutive_reverses {
        w.max_consecutive_reverses = at.count("max_consecutive_reverses", n, 1, 255)? as u8;
    }
    if let Some(n) = raw.sustained_samples {
        w.sustained_samples = at.count("sustained_samples", n, 1, 1_000_000)? as u32;
    }
    // One source for the S2 limits: the hybrid reports against the workflow's.
    c.hybrid.lateral_force_limit_n = c.workflow.lateral_force_limit_n;
    c.hybrid.axial_torque_limit_nmm = c.workflow.axial_torque_limit_nmm;
    Ok(())
}

fn positive6_n(at: At<'_>, name: &str, v: &[f64]) -> Result<(), ConfigError> {
    for (i, x) in v.iter().enumerate() {
        at.positive(&format!("{name}[{i}]"), *x)?;
    }
    Ok(())
}

/// Every block's own validation, each mapped to its table, before the controller's.
fn check_blocks(c: &ControllerConfig<f64>) -> Result<(), ConfigError> {
    c.tracker.validate().map_err(library::ptm)?;
    c.hybrid
        .admittance
        .validate()
        .map_err(|e| library::control("controller.admittance", e))?;
    c.hybrid
        .pd
        .validate()
        .map_err(|e| library::control("controller.pd", e))?;
    c.hybrid
        .validate()
        .map_err(|e| library::control("controller", e))?;
    c.workflow.validate().map_err(library::workflow)?;
    c.mapper.validate().map_err(library::kinematics)?;
    c.validate().map_err(library::controller)
}

fn files(raw: &RawWorkflow) -> Result<Vec<StationFile>, ConfigError> {
    let at = At("workflow");
    let mut known: Vec<StationFile> = PROTAPER
        .iter()
        .map(|f| StationFile {
            name: f.name.to_owned(),
            tip_diameter_mm: f.tip_diameter_mm,
            taper: f.taper,
            taper_change: f.taper_change,
            max_diameter_mm: f.max_diameter_mm,
        })
        .collect();
    for (i, s) in raw.file_spec.iter().enumerate() {
        let table = format!("workflow.file_spec[{i}]");
        let sp = At(&table);
        if s.name.trim().is_empty() {
            return Err(sp.err(
                "name",
                Problem::Choice {
                    expected: "a non-empty name",
                },
            ));
        }
        if known.iter().any(|k| k.name == s.name) {
            return Err(sp.err(
                "name",
                Problem::Duplicate {
                    name: s.name.clone(),
                },
            ));
        }
        let file = StationFile {
            name: s.name.clone(),
            tip_diameter_mm: sp.positive("tip_diameter_mm", s.tip_diameter_mm)?,
            taper: sp.non_negative("taper", s.taper)?,
            taper_change: sp.finite("taper_change", s.taper_change)?,
            max_diameter_mm: sp.positive("max_diameter_mm", s.max_diameter_mm)?,
        };
        if !(file.max_diameter_mm >= file.tip_diameter_mm) {
            return Err(sp.err(
                "max_diameter_mm",
                Problem::NotAbove {
                    got: file.max_diameter_mm,
                    other: "tip_diameter_mm",
                    limit: file.tip_diameter_mm,
                },
            ));
        }
        known.push(file);
    }
    if raw.files.is_empty() {
        return Err(at.err(
            "files",
            Problem::Choice {
                expected: "at least one file, e.g. [\"S1\", \"S2\", \"F1\"]",
            },
        ));
    }
    raw.files
        .iter()
        .enumerate()
        .map(|(i, name)| {
            known
                .iter()
                .find(|k| &k.name == name)
                .cloned()
                .ok_or_else(|| {
                    at.err(
                        format!("files[{i}]"),
                        Problem::UnknownName {
                            got: name.clone(),
                            known: known
                                .iter()
                                .map(|k| k.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", "),
                        },
                    )
                })
        })
        .collect()
}

fn std_micros(us: u64) -> StdDuration {
    StdDuration::from_micros(us)
}

fn robot(raw: &RawRobot, period_us: u64) -> Result<RobotDevice, ConfigError> {
    let at = At("devices.robot");
    let addr = at.addr("addr", &raw.addr)?;
    let mut d = DriverConfig::default();
    if let Some(v) = raw.connect_timeout_ms {
        d.connect_timeout = std_micros(at.micros("connect_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.reply_timeout_ms {
        d.reply_timeout = std_micros(at.micros("reply_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.feed_timeout_ms {
        d.feed_timeout = std_micros(at.micros("feed_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.vel_timeout_s {
        d.vel_timeout_s = at.in_range("vel_timeout_s", v, 0.001, 1.0)?;
    }
    if let Some(v) = raw.monitoring_interval_s {
        d.monitoring_interval_s = at.in_range("monitoring_interval_s", v, 0.001, 1.0)?;
    }
    if let Some(v) = raw.tick_budget_us {
        d.tick_budget = std_micros(at.micros("tick_budget_us", v, US)?);
    }
    let budget_us = u64::try_from(d.tick_budget.as_micros()).unwrap_or(u64::MAX);
    if budget_us >= period_us {
        return Err(at.err(
            "tick_budget_us",
            Problem::NotShorterThanPeriod {
                got_us: budget_us,
                period_us,
            },
        ));
    }
    if d.tick_budget > MAX_TICK_BUDGET {
        return Err(at.err(
            "tick_budget_us",
            Problem::OutOfRange {
                got: budget_us as f64,
                min: 1.0,
                max: MAX_TICK_BUDGET.as_micros() as f64,
            },
        ));
    }
    // The robot stops by itself when no command came within its velocity timeout: it must
    // outlast one period, or the arm stops between two ticks.
    let vel_us = (d.vel_timeout_s * S).round() as u64;
    if vel_us <= period_us {
        return Err(at.err(
            "vel_timeout_s",
            Problem::NotLongerThanPeriod {
                got_us: vel_us,
                period_us,
            },
        ));
    }
    let feed_s = d.feed_timeout.as_secs_f64();
    if !(feed_s > d.monitoring_interval_s) {
        return Err(at.err(
            "feed_timeout_ms",
            Problem::NotAbove {
                got: feed_s * MS,
                other: "monitoring_interval_s (in ms)",
                limit: d.monitoring_interval_s * MS,
            },
        ));
    }
    d.validate()
        .map_err(|e| at.err("", Problem::Library(e.to_string())))?;
    Ok(RobotDevice { addr, driver: d })
}

fn force_unit(at: At<'_>, s: &str) -> Result<ForceUnit, ConfigError> {
    Ok(match s {
        "N" => ForceUnit::Newton,
        "lbf" => ForceUnit::PoundForce,
        "klbf" => ForceUnit::KiloPoundForce,
        "kN" => ForceUnit::KiloNewton,
        "kgf" => ForceUnit::KilogramForce,
        other => {
            return Err(at.err(
                "force_unit",
                Problem::UnknownName {
                    got: other.to_owned(),
                    known: "N, lbf, klbf, kN, kgf".into(),
                },
            ));
        }
    })
}

fn torque_unit(at: At<'_>, s: &str) -> Result<TorqueUnit, ConfigError> {
    Ok(match s {
        "N-m" => TorqueUnit::NewtonMetre,
        "N-mm" => TorqueUnit::NewtonMillimetre,
        "lbf-in" => TorqueUnit::PoundForceInch,
        "lbf-ft" => TorqueUnit::PoundForceFoot,
        "kgf-cm" => TorqueUnit::KilogramForceCentimetre,
        "kN-m" => TorqueUnit::KiloNewtonMetre,
        other => {
            return Err(at.err(
                "torque_unit",
                Problem::UnknownName {
                    got: other.to_owned(),
                    known: "N-m, N-mm, lbf-in, lbf-ft, kgf-cm, kN-m".into(),
                },
            ));
        }
    })
}

fn shorter_than_period(
    at: At<'_>,
    name: &str,
    us: u64,
    period_us: u64,
) -> Result<u64, ConfigError> {
    if us < period_us {
        Ok(us)
    } else {
        Err(at.err(
            name,
            Problem::NotShorterThanPeriod {
                got_us: us,
                period_us,
            },
        ))
    }
}

fn ft_device(raw: &RawFtDevice, period_us: u64) -> Result<FtDevice, ConfigError> {
    let at = At("devices.ft");
    let i32_max = i64::from(i32::MAX);
    match raw {
        RawFtDevice::Netft {
            addr,
            counts_per_force,
            counts_per_torque,
            force_unit: fu,
            torque_unit: tu,
            max_counts,
            read_timeout_us,
        } => {
            let addr = at.addr("addr", addr)?;
            let default = i64::from(endoctl::ft::NETFT_DEFAULT_COUNTS);
            let cpf = at.count(
                "counts_per_force",
                counts_per_force.unwrap_or(default),
                1,
                i32_max,
            )?;
            let cpt = at.count(
                "counts_per_torque",
                counts_per_torque.unwrap_or(default),
                1,
                i32_max,
            )?;
            let scaling = AtiScaling::new(
                cpf as i32,
                cpt as i32,
                force_unit(at, fu.as_deref().unwrap_or("N"))?,
                torque_unit(at, tu.as_deref().unwrap_or("N-m"))?,
            )
            .map_err(|e| at.err("counts_per_force", Problem::Library(e.to_string())))?;
            let max_counts = match max_counts {
                Some(m) => {
                    let mut out = [0i32; 6];
                    for (i, (o, v)) in out.iter_mut().zip(&m.0).enumerate() {
                        *o = at.count(&format!("max_counts[{i}]"), *v, 1, i32_max)? as i32;
                    }
                    Some(out)
                }
                None => None,
            };
            let timeout_us = match read_timeout_us {
                Some(v) => at.micros("read_timeout_us", *v, US)?,
                None => DEFAULT_NETFT_READ_TIMEOUT_US,
            };
            let timeout_us = shorter_than_period(at, "read_timeout_us", timeout_us, period_us)?;
            Ok(FtDevice::NetFt {
                addr,
                scaling,
                max_counts,
                read_timeout: std_micros(timeout_us),
            })
        }
        RawFtDevice::Ethercat {
            interface,
            calibration,
            bias_cycles,
            pdu_timeout_us,
            state_timeout_ms,
            sdo_timeout_ms,
            check_full_scale,
        } => {
            if interface.trim().is_empty() || interface.chars().any(char::is_whitespace) {
                return Err(at.err(
                    "interface",
                    Problem::Address {
                        got: interface.clone(),
                        reason: "must be a network interface name, e.g. eth0",
                    },
                ));
            }
            let mut c = EthercatConfig::new();
            if let Some(n) = calibration {
                c.calibration = at.count("calibration", *n, 0, 15)? as u8;
            }
            if let Some(n) = bias_cycles {
                c.bias_cycles = at.count("bias_cycles", *n, 1, i64::from(u16::MAX))? as u16;
            }
            if let Some(v) = pdu_timeout_us {
                c.pdu_timeout = std_micros(at.micros("pdu_timeout_us", *v, US)?);
            }
            let pdu_us = u64::try_from(c.pdu_timeout.as_micros()).unwrap_or(u64::MAX);
            shorter_than_period(at, "pdu_timeout_us", pdu_us, period_us)?;
            if let Some(v) = state_timeout_ms {
                c.state_timeout = std_micros(at.micros("state_timeout_ms", *v, MS)?);
            }
            if let Some(v) = sdo_timeout_ms {
                c.sdo_timeout = std_micros(at.micros("sdo_timeout_ms", *v, MS)?);
            }
            if let Some(b) = check_full_scale {
                c.check_full_scale = *b;
            }
            // The driver's own checks, so that opening it cannot refuse what was accepted here.
            AtiOutputs::new(c.calibration)
                .map_err(|e| at.err("calibration", Problem::Library(e.to_string())))?;
            BiasSequencer::new(c.bias_cycles)
                .map_err(|e| at.err("bias_cycles", Problem::Library(e.to_string())))?;
            Ok(FtDevice::Ethercat {
                interface: interface.clone(),
                config: c,
            })
        }
    }
}
