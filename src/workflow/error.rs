//! The workflow's error type: why a [`WorkflowConfig`](super::WorkflowConfig) was refused (F14).

use core::fmt;

/// Why a workflow configuration was refused. A workflow with a bad configuration is never built,
/// so it can never leave Idle (docs/faults.md F14). Numbers are `f32` diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum WorkflowError {
    /// A value is non-finite, zero or negative where it must be finite and positive.
    InvalidParameter {
        /// The field name of [`WorkflowConfig`](super::WorkflowConfig).
        field: &'static str,
        /// The offending value (NaN if it was NaN).
        value: f32,
    },
    /// A period (a [`Duration`](crate::time::Duration)) is zero.
    ZeroPeriod {
        /// The field name.
        field: &'static str,
    },
    /// Two values that must be ordered are not (e.g. a force step lower than the previous one,
    /// or the reverse torque threshold not below the S2 instant torque limit).
    NotOrdered {
        /// The field name of the value that breaks the order.
        field: &'static str,
        /// Index within an array field, 0 for a scalar field.
        index: u8,
        /// The offending value.
        value: f32,
    },
    /// No working length was given (it comes from the pre-operative CBCT and has no default).
    MissingWorkingLength,
    /// A count is zero where at least one is needed.
    ZeroCount {
        /// The field name.
        field: &'static str,
    },
}

impl fmt::Display for WorkflowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { field, value } => {
                write!(f, "invalid workflow parameter {field} = {value}")
            }
            Self::ZeroPeriod { field } => write!(f, "workflow period {field} is zero"),
            Self::NotOrdered {
                field,
                index,
                value,
            } => write!(
                f,
                "workflow parameter {field}[{index}] = {value} is out of order"
            ),
            Self::MissingWorkingLength => write!(f, "no working length configured"),
            Self::ZeroCount { field } => write!(f, "workflow count {field} is zero"),
        }
    }
}

impl core::error::Error for WorkflowError {}
