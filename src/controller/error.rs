//! [`ConfigError`]: why a controller configuration is refused (F14, docs/faults.md), naming the
//! field or carrying the block's own typed error. Used by the configuration and by the blocks of
//! the controller that validate their own settings.

use core::fmt;

use crate::control::ControlError;
use crate::meca500::KinematicsError;
use crate::ptm::PtmError;
use crate::workflow::WorkflowError;

/// Why [`Controller::new`](super::Controller::new) or [`Controller::init`](super::Controller::init)
/// refused a configuration (F14), or why [`Controller::try_step`](super::Controller::try_step)
/// did not run.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ConfigError {
    /// A period or max age is zero.
    ZeroPeriod {
        /// The field.
        field: &'static str,
    },
    /// A field is out of range, non-finite or inconsistent.
    Invalid {
        /// The field.
        field: &'static str,
    },
    /// The tracker configuration or the geometry.
    Ptm(PtmError),
    /// The hybrid parameters.
    Control(ControlError),
    /// The workflow configuration.
    Workflow(WorkflowError),
    /// The twist mapper configuration.
    Kinematics(KinematicsError),
    /// The PTM calibration was made for another unit than the one mounted (or the mounted
    /// unit's serial is not stated).
    PtmCalibrationUnit {
        /// The mounted unit's serial number (`ControllerConfig::ptm_unit_serial`).
        unit: Option<u32>,
        /// The serial number the calibration was made for.
        calibration: u32,
    },
    /// The controller was built with [`Controller::uninit`](super::Controller::uninit) and has
    /// not been initialised successfully since (or its last `init` failed): it commands nothing.
    NotInitialized,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroPeriod { field } => write!(f, "controller config: {field} is zero"),
            Self::Invalid { field } => write!(f, "controller config: invalid {field}"),
            Self::Ptm(e) => write!(f, "controller config: tracker: {e}"),
            Self::Control(e) => write!(f, "controller config: hybrid: {e}"),
            Self::Workflow(e) => write!(f, "controller config: workflow: {e}"),
            Self::Kinematics(e) => write!(f, "controller config: twist mapper: {e}"),
            Self::PtmCalibrationUnit {
                unit: Some(unit),
                calibration,
            } => write!(
                f,
                "controller config: the PTM calibration is for unit {calibration}, the mounted unit is {unit}"
            ),
            Self::PtmCalibrationUnit {
                unit: None,
                calibration,
            } => write!(
                f,
                "controller config: the PTM calibration is for unit {calibration}, and the mounted unit's serial is not stated"
            ),
            Self::NotInitialized => f.write_str("controller not initialised"),
        }
    }
}

impl core::error::Error for ConfigError {}
