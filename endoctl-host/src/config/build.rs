//! [`RawStation`] → [`StationConfig`]: each table's values checked where they are read (the key
//! named in the error), unit conversions (ms, µs, s → the library's durations; degrees →
//! radians; roll-pitch-yaw → quaternions), absent keys left at the library's defaults, then the
//! library's own validation of every block and, last, [`Controller::new`] on the result. The
//! files of the procedure and the devices are built in `files.rs` and `devices.rs`.

use endoctl::control::Variant;
use endoctl::controller::SPEED_WINDOW_CAPACITY;
use endoctl::deflection::{FileModel, FileSequence};
use endoctl::ft::GravityModel;
use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPotError};
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, MAX_ITERATIONS_LIMIT, TrackerConfig};
use endoctl::{Controller, ControllerConfig, Duration, Frames};

use super::error::{ConfigError, Problem};
use super::file::{
    Arr, RawController, RawFrames, RawFt, RawPose, RawPtm, RawStation, RawStationParams,
    RawWorkflow,
};
use super::station::{CalibrationText, StationConfig, StationParams};
use super::validate::{At, MS, S, US};
use super::{devices, files, library};

/// Default `[station] telemetry_capacity`, ticks: 8 s at 500 Hz.
pub const DEFAULT_TELEMETRY_CAPACITY: usize = 4096;

/// Builds and validates the station.
/// Reads a file the station file names (by the path written there): its text, or the error.
pub(crate) type Resolve<'a> = &'a dyn Fn(&str) -> Result<String, ConfigError>;

pub(crate) fn build(raw: RawStation, resolve: Resolve<'_>) -> Result<StationConfig, ConfigError> {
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
    let ptm_unit_calibration = ptm_unit(&raw.ptm, &mut c, resolve)?;
    let ptm_nominal_geometry = raw.ptm.nominal_geometry.unwrap_or(false);
    if ptm_nominal_geometry && ptm_unit_calibration.is_some() {
        return Err(At("ptm").err(
            "nominal_geometry",
            Problem::Choice {
                expected: "nominal_geometry or a unit_calibration, not both (the calibration \
                           replaces the written geometry)",
            },
        ));
    }
    ft_limits(&raw.ft, &mut c)?;
    // Without `variant`, (d) runs where it was measured to win: with the unit's calibration.
    // On the written geometry of a built unit (d) passes the pose-dependent PTM error on to the
    // robot and (c) did better (1,000-run campaign: 185 violations against 126; docs/feedforward.md),
    // so such a station runs (c) unless its file names a variant.
    if ptm_nominal_geometry {
        c.hybrid.variant = Variant::Hybrid;
    }
    controller(&raw.controller, &mut c)?;
    let procedure_files = files::files(&raw.workflow)?;
    if raw.controller.file_model.is_none() {
        c.files = files::models(&procedure_files)?;
    }
    workflow(&raw.workflow, &mut c)?;
    check_relations(&c)?;
    check_blocks(&c)?;
    Controller::new(c).map_err(library::controller)?;
    let robot = devices::robot(&raw.devices.robot, period_us)?;
    // The joints are stamped when they arrive: a feed slower than half their max age leaves
    // ticks with a sample too old to use (the twin held on 40 % of its ticks with a 10 ms feed
    // and the 4 ms default max age).
    let half_age_s = c.max_age_joints.as_micros() as f64 * 1e-6 / 2.0;
    if !(robot.driver.monitoring_interval_s <= half_age_s) {
        return Err(At("devices.robot").err(
            "monitoring_interval_s",
            Problem::Compare {
                got: robot.driver.monitoring_interval_s,
                relation: "<=",
                other: "[controller] max_age_joints_ms / 2 (in s)",
                limit: half_age_s,
            },
        ));
    }
    Ok(StationConfig {
        ptm_unit_calibration,
        ptm_nominal_geometry,
        strings: strings(&raw.ptm)?,
        files: procedure_files,
        robot,
        ft: devices::ft(&raw.devices.ft, period_us)?,
        board: devices::board(&raw.devices.board)?,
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
                Problem::Compare {
                    relation: ">",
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

/// `[ptm] unit_serial` and `unit_calibration`: the mounted unit and its calibration file, whose
/// geometry replaces the preset's and whose reading model the controller applies; a
/// calibration made for another unit is refused (the controller's F14 check).
fn ptm_unit(
    raw: &RawPtm,
    c: &mut ControllerConfig<f64>,
    resolve: Resolve<'_>,
) -> Result<Option<CalibrationText>, ConfigError> {
    let at = At("ptm");
    let serial = match raw.unit_serial {
        None => None,
        Some(s) => Some(at.count("unit_serial", s, 0, i64::from(u32::MAX))? as u32),
    };
    c.ptm_unit_serial = serial;
    let Some(path) = &raw.unit_calibration else {
        return Ok(None);
    };
    let Some(serial) = serial else {
        return Err(at.err(
            "unit_serial",
            Problem::Choice {
                expected: "the mounted unit's serial number with a unit_calibration",
            },
        ));
    };
    let text = resolve(path)?;
    let cal = endoctl::host::ptm_calibration_file::from_toml(&text)
        .map_err(|e| at.err("unit_calibration", Problem::Library(format!("{path}: {e}"))))?;
    c.with_ptm_calibration(serial, cal)
        .map_err(|e| at.err("unit_calibration", Problem::Library(format!("{path}: {e}"))))?;
    Ok(Some(CalibrationText {
        path: path.clone(),
        text,
    }))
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
            "feed_forward" => Variant::FeedForward,
            "admittance_compensator" => Variant::AdmittanceCompensator,
            "admittance_only" => Variant::AdmittanceOnly,
            other => {
                return Err(at.err(
                    "variant",
                    Problem::UnknownName {
                        got: other.to_owned(),
                        known: "hybrid, feed_forward, admittance_compensator, admittance_only"
                            .into(),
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
        c.files = FileSequence::single(match m.threshold_n {
            Some(t) => model
                .with_threshold(fm.non_negative("threshold_n", t)?)
                .map_err(library::file_model)?,
            None => model,
        });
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
    if let Some(v) = r.target_beyond_mm {
        c.approach.target_beyond_mm = ap.non_negative("target_beyond_mm", v)?;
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

fn compare(
    table: &str,
    name: impl Into<String>,
    got: f64,
    relation: &'static str,
    other: &'static str,
    limit: f64,
) -> ConfigError {
    ConfigError::invalid(
        table,
        name,
        Problem::Compare {
            got,
            relation,
            other,
            limit,
        },
    )
}

/// The rules between values, checked here with their numbers (the library checks them too,
/// naming only its field).
fn check_relations(c: &ControllerConfig<f64>) -> Result<(), ConfigError> {
    let period_us = c.period.as_micros();
    let ms = |d: Duration| d.as_micros() as f64 / MS;
    if c.hold_time < c.period {
        return Err(compare(
            "controller",
            "hold_time_ms",
            ms(c.hold_time),
            ">=",
            "the control period (ms)",
            ms(c.period),
        ));
    }
    let most_rejects = c.hold_time.as_micros() / period_us.max(1);
    if u64::from(c.ptm_reject_limit) > most_rejects {
        return Err(ConfigError::invalid(
            "controller",
            "ptm_reject_limit",
            Problem::OutOfRange {
                got: f64::from(c.ptm_reject_limit),
                min: 1.0,
                max: most_rejects as f64,
            },
        ));
    }
    // The speed ring holds SPEED_WINDOW_CAPACITY samples: the window spans fewer periods.
    let longest_window_us = period_us
        .saturating_mul(SPEED_WINDOW_CAPACITY as u64)
        .saturating_sub(1);
    let window_us = c.speed_window.as_micros();
    if window_us < period_us || window_us > longest_window_us {
        return Err(ConfigError::invalid(
            "controller",
            "speed_window_ms",
            Problem::OutOfRange {
                got: ms(c.speed_window),
                min: ms(c.period),
                max: longest_window_us as f64 / MS,
            },
        ));
    }
    if let Some(wl) = c.workflow.working_length_mm
        && !(c.envelope.depth_max_mm >= wl)
    {
        return Err(compare(
            "controller.envelope",
            "depth_max_mm",
            c.envelope.depth_max_mm,
            ">=",
            "[workflow] working_length_mm",
            wl,
        ));
    }
    let a = &c.approach;
    if !(a.min_speed_mm_s <= a.free_speed_mm_s) {
        return Err(compare(
            "controller.approach",
            "min_speed_mm_s",
            a.min_speed_mm_s,
            "<=",
            "free_speed_mm_s",
            a.free_speed_mm_s,
        ));
    }
    let w = &c.workflow;
    for (i, pair) in w.cleaning_force_steps_n.windows(2).enumerate() {
        if let [before, after] = pair
            && !(after >= before)
        {
            return Err(compare(
                "workflow",
                format!("cleaning_force_steps_n[{}]", i + 1),
                *after,
                ">=",
                "the step before",
                *before,
            ));
        }
    }
    for (name, got, other, limit) in [
        (
            "reverse_torque_threshold_nmm",
            w.reverse_torque_threshold_nmm,
            "axial_torque_limit_nmm",
            w.axial_torque_limit_nmm,
        ),
        (
            "sustained_axial_torque_nmm",
            w.sustained_axial_torque_nmm,
            "axial_torque_limit_nmm",
            w.axial_torque_limit_nmm,
        ),
        (
            "sustained_lateral_force_n",
            w.sustained_lateral_force_n,
            "lateral_force_limit_n",
            w.lateral_force_limit_n,
        ),
    ] {
        if !(got < limit) {
            return Err(compare("workflow", name, got, "<", other, limit));
        }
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
