//! The library's own configuration errors → the key of the station file they concern. The
//! build checks every single value itself first; what reaches these functions is mostly a rule
//! between values (hold time ≥ period, sustained tier < instant limit, depth_max ≥ working
//! length), which the library owns and which is reported at the key that must change.

use endoctl::ConfigError as LibError;
use endoctl::control::ControlError;
use endoctl::deflection::DeflectionError;
use endoctl::ft::GravityError;
use endoctl::meca500::KinematicsError;
use endoctl::ptm::{MIN_POINT_SEPARATION_MM, PointSet, PtmError};
use endoctl::workflow::WorkflowError;

use super::error::{ConfigError, Problem};

fn lib(table: &str, name: &str, message: impl ToString) -> ConfigError {
    ConfigError::invalid(table, name, Problem::Library(message.to_string()))
}

fn set_name(set: PointSet) -> &'static str {
    match set {
        PointSet::Anchors => "anchors",
        PointSet::Bases => "bases",
    }
}

/// A refused PTM geometry or tracker configuration.
pub(crate) fn ptm(e: PtmError) -> ConfigError {
    match e {
        PtmError::NonFiniteGeometry { set, index } => ConfigError::invalid(
            "ptm",
            format!("{}[{index}]", set_name(set)),
            Problem::NotFinite { got: f64::NAN },
        ),
        PtmError::CoincidentPoints {
            set,
            first,
            second,
            distance_mm,
        } => ConfigError::invalid(
            "ptm",
            format!("{}[{second}]", set_name(set)),
            Problem::Coincident {
                point: match set {
                    PointSet::Anchors => "anchor",
                    PointSet::Bases => "base",
                },
                other: first,
                distance_mm: f64::from(distance_mm),
                min_mm: MIN_POINT_SEPARATION_MM,
            },
        ),
        PtmError::Collinear { set, spread_mm } => ConfigError::invalid(
            "ptm",
            set_name(set),
            Problem::Collinear {
                spread_mm: f64::from(spread_mm),
                min_mm: MIN_POINT_SEPARATION_MM,
            },
        ),
        PtmError::InvalidConfig { field } => match field {
            "half_stroke_mm" | "sensor_range_mm" => lib("ptm", field, e),
            "tolerance" => lib("ptm.tracker", "tolerance_mm", e),
            _ => lib("ptm.tracker", field, e),
        },
        other => lib("ptm", "", other),
    }
}

/// A refused gravity model.
pub(crate) fn gravity(e: GravityError) -> ConfigError {
    match e {
        GravityError::NonFinite { quantity } => lib("ft.gravity", quantity, e),
        GravityError::NegativeMass { .. } => lib("ft.gravity", "mass_kg", e),
        other => lib("ft.gravity", "", other),
    }
}

/// A refused file model.
pub(crate) fn file_model(e: DeflectionError) -> ConfigError {
    match e {
        DeflectionError::InvalidModel { field, .. } => lib("controller.file_model", field, e),
        other => lib("controller.file_model", "", other),
    }
}

/// A refused admittance (`table` = `controller.admittance`), PD (`controller.pd`) or hybrid
/// configuration.
pub(crate) fn control(table: &str, e: ControlError) -> ConfigError {
    let indexed = |name: &str, axis: u8| {
        if axis == 255 {
            name.to_owned()
        } else {
            format!("{name}[{axis}]")
        }
    };
    match e {
        ControlError::InvalidParameter { name, axis, .. } => {
            let (table, name) = match (table, name) {
                ("controller.admittance", "m") => (table, "m_a"),
                ("controller.admittance", "b") => (table, "b_a"),
                ("controller.admittance", "k") => (table, "k_a"),
                (_, "k_f") => ("controller.compensator", "k_f"),
                (_, "max_offset") => ("controller.admittance", "max_offset"),
                (_, "lateral_force_limit_n" | "axial_torque_limit_nmm") => ("workflow", name),
                (_, "file_in_base") => ("frames.ptm_base", "translation_mm"),
                _ => (table, name),
            };
            lib(table, &indexed(name, axis), e)
        }
        ControlError::InvalidRate {
            name: "tick_hz", ..
        } => lib("station", "period_us", e),
        ControlError::InvalidRate { .. } => lib("controller", "force_loop_hz", e),
        other => lib(table, "", other),
    }
}

/// A refused workflow configuration.
pub(crate) fn workflow(e: WorkflowError) -> ConfigError {
    let field = match e {
        WorkflowError::InvalidParameter { field, .. }
        | WorkflowError::ZeroPeriod { field }
        | WorkflowError::NotOrdered { field, .. }
        | WorkflowError::ZeroCount { field } => field,
        WorkflowError::MissingWorkingLength => "working_length_mm",
        _ => "",
    };
    let name = match (field, e) {
        ("force_step_period" | "reverse_duration" | "reverse_clear_time", _) => {
            format!("{field}_s")
        }
        ("cleaning_force_steps_n", WorkflowError::NotOrdered { index, .. }) => {
            format!("{field}[{index}]")
        }
        _ => field.to_owned(),
    };
    lib("workflow", &name, e)
}

/// A refused twist mapper configuration.
pub(crate) fn kinematics(e: KinematicsError) -> ConfigError {
    match e {
        KinematicsError::InvalidConfig {
            field: "flange_to_file",
            ..
        } => lib("frames.tcp", "translation_mm", e),
        KinematicsError::InvalidConfig { field, .. } => lib("controller.mapper", field, e),
        other => lib("controller.mapper", "", other),
    }
}

/// The key of a field named by [`ControllerConfig::validate`](endoctl::ControllerConfig::validate)
/// or by the blocks it checks.
fn controller_key(field: &str) -> (&'static str, String) {
    let ms = |name: &str| ("controller", format!("{name}_ms"));
    match field {
        "period" => ("station", "period_us".into()),
        "max_age_strings" | "max_age_wrench" | "max_age_joints" | "hold_time" | "speed_window" => {
            ms(field)
        }
        "max_plausible_force_n" | "max_plausible_torque_nmm" => ("ft", field.into()),
        "gravity_base" => ("ft", "gravity_base_m_s2".into()),
        "frames.base_in_flange" => ("frames.ptm_base", "translation_mm".into()),
        "frames.file_in_flange" => ("frames.tcp", "translation_mm".into()),
        "frames.sensor_in_file" => ("frames.sensor", "translation_mm".into()),
        "envelope.tilt_max_rad" => ("controller.envelope", "tilt_max_deg".into()),
        "envelope.depth_max_mm (below the working length)" => {
            ("controller.envelope", "depth_max_mm".into())
        }
        "following.tolerance_rad" => ("controller.following", "tolerance_deg".into()),
        "following.time_constant" => ("controller.following", "time_constant_ms".into()),
        "hybrid.tick_hz (must be 1 / period)" => ("station", "period_us".into()),
        _ => match field.split_once('.') {
            Some(("envelope", name)) => ("controller.envelope", name.into()),
            Some(("approach", name)) => ("controller.approach", name.into()),
            _ => ("controller", field.into()),
        },
    }
}

/// A configuration refused by [`ControllerConfig::validate`](endoctl::ControllerConfig::validate)
/// or [`Controller::new`](endoctl::Controller::new).
pub(crate) fn controller(e: LibError) -> ConfigError {
    match e {
        LibError::ZeroPeriod { field } | LibError::Invalid { field } => {
            let (table, name) = controller_key(field);
            lib(table, &name, e)
        }
        LibError::Ptm(p) => ptm(p),
        LibError::Control(c) => control("controller", c),
        LibError::Workflow(w) => workflow(w),
        LibError::Kinematics(k) => kinematics(k),
        LibError::PtmCalibrationUnit { .. } => lib("ptm", "unit_calibration", e),
        // Not a configuration's fault (a controller used before `init`): no station key.
        LibError::NotInitialized => lib("controller", "", e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn library_fields_map_to_station_keys() {
        let key = |e: ConfigError| e.key().map(ToString::to_string).unwrap_or_default();
        assert_eq!(
            key(controller(LibError::Invalid { field: "hold_time" })),
            "[controller] hold_time_ms"
        );
        assert_eq!(
            key(controller(LibError::Invalid {
                field: "envelope.depth_max_mm (below the working length)"
            })),
            "[controller.envelope] depth_max_mm"
        );
        assert_eq!(
            key(controller(LibError::Invalid {
                field: "approach.min_speed_mm_s"
            })),
            "[controller.approach] min_speed_mm_s"
        );
        assert_eq!(
            key(controller(LibError::ZeroPeriod { field: "period" })),
            "[station] period_us"
        );
        assert_eq!(
            key(workflow(WorkflowError::ZeroPeriod {
                field: "reverse_duration"
            })),
            "[workflow] reverse_duration_s"
        );
        assert_eq!(
            key(ptm(PtmError::InvalidConfig { field: "tolerance" })),
            "[ptm.tracker] tolerance_mm"
        );
        assert_eq!(
            key(control(
                "controller.admittance",
                ControlError::InvalidParameter {
                    name: "k",
                    axis: 2,
                    value: -1.0
                }
            )),
            "[controller.admittance] k_a[2]"
        );
        let e = ptm(PtmError::CoincidentPoints {
            set: PointSet::Anchors,
            first: 1,
            second: 2,
            distance_mm: 0.0,
        });
        assert_eq!(
            e.to_string(),
            "[ptm] anchors[2]: the anchor is 0 mm from anchor 1 (at least 0.1 mm apart)"
        );
    }
}
