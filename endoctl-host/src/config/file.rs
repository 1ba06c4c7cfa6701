//! The station file as written: serde structs mirroring the TOML one table to one struct, every
//! table `deny_unknown_fields` (a typo is an error naming the key). Nothing here is checked
//! beyond its TOML type; [`build`](super::build) turns these into the library's configurations.
//!
//! Numbers are read as `f64` (an integer in the file is accepted too) or `i64` and range-checked
//! later, so that `hold_time_ms = -5` is refused with the key and the number rather than as a
//! type mismatch. A key that is absent (`None`) takes the library's default.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// A TOML array of exactly `N` elements. (serde's own `[T; N]` takes the first `N` elements and,
/// through the TOML deserializer, ignores any further ones: `k_f = [2.0, 2.0, 0.0]` would be
/// read as `[2.0, 2.0]`.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Arr<T, const N: usize>(pub [T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Arr<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<T>::deserialize(d)?;
        let len = v.len();
        v.try_into()
            .map(Arr)
            .map_err(|_| D::Error::invalid_length(len, &format!("an array of length {N}").as_str()))
    }
}

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStation {
    pub station: RawStationParams,
    pub ptm: RawPtm,
    pub frames: RawFrames,
    pub ft: RawFt,
    #[serde(default)]
    pub controller: RawController,
    pub workflow: RawWorkflow,
    pub devices: RawDevices,
}

/// `[station]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStationParams {
    pub name: String,
    pub period_us: Option<f64>,
    pub period_ms: Option<f64>,
    pub realtime: Option<bool>,
    pub telemetry_capacity: Option<i64>,
}

/// `[ptm]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPtm {
    pub preset: Option<String>,
    pub anchors: Option<Arr<Arr<f64, 3>, 6>>,
    pub bases: Option<Arr<Arr<f64, 3>, 6>>,
    pub half_stroke_mm: Option<f64>,
    pub sensor_range_mm: Option<Arr<f64, 2>>,
    #[serde(default)]
    pub tracker: RawTracker,
    pub calibration: Option<RawStringCalibration>,
    pub unit_serial: Option<i64>,
    pub unit_calibration: Option<String>,
    pub nominal_geometry: Option<bool>,
}

/// `[ptm.tracker]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTracker {
    pub tolerance_mm: Option<f64>,
    pub max_iterations: Option<i64>,
    pub max_condition: Option<f64>,
    pub max_jump_mm: Option<f64>,
    pub max_jump_deg: Option<f64>,
    pub max_string_rate_mm_s: Option<f64>,
    pub predict: Option<bool>,
}

/// `[ptm.calibration]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStringCalibration {
    pub offset_mm: Arr<f64, 6>,
    pub mm_per_count: Arr<f64, 6>,
    pub latency_us: Option<f64>,
}

/// `[frames]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFrames {
    pub tcp: RawPose,
    pub sensor: RawPose,
    pub ptm_base: RawPose,
}

/// `[frames.tcp]`, `[frames.sensor]`, `[frames.ptm_base]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPose {
    pub translation_mm: Arr<f64, 3>,
    pub rpy_deg: Option<Arr<f64, 3>>,
}

/// `[ft]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFt {
    pub gravity: RawGravity,
    pub max_plausible_force_n: Option<f64>,
    pub max_plausible_torque_nmm: Option<f64>,
    pub gravity_base_m_s2: Option<Arr<f64, 3>>,
}

/// `[ft.gravity]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGravity {
    pub mass_kg: f64,
    pub com_mm: Arr<f64, 3>,
    pub force_bias_n: Arr<f64, 3>,
    pub torque_bias_nmm: Arr<f64, 3>,
}

/// `[controller]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawController {
    pub variant: Option<String>,
    pub force_loop_hz: Option<i64>,
    pub max_age_strings_ms: Option<f64>,
    pub max_age_wrench_ms: Option<f64>,
    pub max_age_joints_ms: Option<f64>,
    pub hold_time_ms: Option<f64>,
    pub overrun_factor: Option<i64>,
    pub ptm_reject_limit: Option<i64>,
    pub speed_filter_alpha: Option<f64>,
    pub speed_window_ms: Option<f64>,
    #[serde(default)]
    pub pd: RawPd,
    #[serde(default)]
    pub admittance: RawAdmittance,
    #[serde(default)]
    pub compensator: RawCompensator,
    pub file_model: Option<RawFileModel>,
    #[serde(default)]
    pub envelope: RawEnvelope,
    #[serde(default)]
    pub following: RawFollowing,
    #[serde(default)]
    pub approach: RawApproach,
    #[serde(default)]
    pub mapper: RawMapper,
}

/// `[controller.pd]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPd {
    pub k_p: Option<Arr<f64, 6>>,
    pub k_d: Option<Arr<f64, 6>>,
    pub derivative_cutoff_hz: Option<f64>,
    pub limit: Option<Arr<f64, 6>>,
}

/// `[controller.admittance]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAdmittance {
    pub m_a: Option<Arr<f64, 6>>,
    pub b_a: Option<Arr<f64, 6>>,
    pub k_a: Option<Arr<f64, 6>>,
    pub limit: Option<Arr<f64, 6>>,
    pub max_offset: Option<Arr<f64, 6>>,
}

/// `[controller.compensator]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCompensator {
    pub k_f: Option<Arr<f64, 2>>,
}

/// `[controller.file_model]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFileModel {
    pub lambda_mm_per_n: f64,
    pub phi_per_n_mm: f64,
    pub l_vta_mm: f64,
    pub l_ata_mm: f64,
    pub threshold_n: Option<f64>,
}

/// `[controller.envelope]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEnvelope {
    pub radius_mm: Option<f64>,
    pub depth_min_mm: Option<f64>,
    pub depth_max_mm: Option<f64>,
    pub tilt_max_deg: Option<f64>,
}

/// `[controller.following]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFollowing {
    pub tolerance_deg: Option<f64>,
    pub latency_ms: Option<f64>,
    pub time_constant_ms: Option<f64>,
}

/// `[controller.approach]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawApproach {
    pub gain_per_s: Option<f64>,
    pub min_speed_mm_s: Option<f64>,
    pub free_speed_mm_s: Option<f64>,
    pub margin_mm: Option<f64>,
    pub target_beyond_mm: Option<f64>,
}

/// `[controller.mapper]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMapper {
    pub length_scale_mm: Option<f64>,
    pub min_singularity: Option<f64>,
    pub speed_fraction: Option<f64>,
}

/// `[workflow]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWorkflow {
    pub working_length_mm: f64,
    pub files: Vec<String>,
    #[serde(default)]
    pub file_spec: Vec<RawFileSpec>,
    pub insertion_force_n: Option<f64>,
    pub cleaning_force_steps_n: Option<Arr<f64, 4>>,
    pub force_step_period_s: Option<f64>,
    pub reverse_torque_threshold_nmm: Option<f64>,
    pub cleaning_rpm: Option<f64>,
    pub reverse_rpm: Option<f64>,
    pub reverse_duration_s: Option<f64>,
    pub max_consecutive_reverses: Option<i64>,
    pub reverse_clear_time_s: Option<f64>,
    pub disengage_force_n: Option<f64>,
    pub lateral_force_limit_n: Option<f64>,
    pub axial_torque_limit_nmm: Option<f64>,
    pub sustained_lateral_force_n: Option<f64>,
    pub sustained_axial_torque_nmm: Option<f64>,
    pub sustained_samples: Option<i64>,
    pub tracking_error_limit_mm: Option<f64>,
    pub patient_speed_limit_mm_s: Option<f64>,
}

/// `[[workflow.file_spec]]`: a file that is not one of the ProTaper presets.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFileSpec {
    pub name: String,
    pub tip_diameter_mm: f64,
    pub taper: f64,
    pub taper_change: f64,
    pub max_diameter_mm: f64,
}

/// `[devices]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawDevices {
    pub robot: RawRobot,
    pub ft: RawFtDevice,
    pub board: RawBoard,
}

/// `[devices.robot]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub addr: String,
    pub connect_timeout_ms: Option<f64>,
    pub reply_timeout_ms: Option<f64>,
    pub feed_timeout_ms: Option<f64>,
    pub vel_timeout_s: Option<f64>,
    pub monitoring_interval_s: Option<f64>,
    pub tick_budget_us: Option<f64>,
}

/// `[devices.ft]`: `kind` selects the variant.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub(crate) enum RawFtDevice {
    /// `kind = "netft"`.
    Netft {
        addr: String,
        counts_per_force: Option<i64>,
        counts_per_torque: Option<i64>,
        force_unit: Option<String>,
        torque_unit: Option<String>,
        max_counts: Option<Arr<i64, 6>>,
        read_timeout_us: Option<f64>,
    },
    /// `kind = "ethercat"`.
    Ethercat {
        interface: String,
        calibration: Option<i64>,
        bias_cycles: Option<i64>,
        pdu_timeout_us: Option<f64>,
        state_timeout_ms: Option<f64>,
        sdo_timeout_ms: Option<f64>,
        eeprom_timeout_ms: Option<f64>,
        check_full_scale: Option<bool>,
    },
}

/// `[devices.board]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBoard {
    pub addr: Option<String>,
    pub serial: Option<String>,
    pub baud: Option<u32>,
}
