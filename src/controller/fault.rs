//! The tick's faults: [`Fault`] (F1–F14 of docs/faults.md; F14, a bad configuration, is refused
//! at construction as a [`ConfigError`](super::ConfigError) and is reported by the ticks of a
//! controller that is not initialised; F15 is proven at build time), the set [`Faults`] a
//! [`Tick`](super::Tick) carries, and the one table from each block's error or the workflow's
//! latched [`Reason`] to its fault. It uses the vocabulary of the blocks below (ptm, workflow)
//! and owns no state.

use core::fmt;

use crate::ptm::PtmError;
use crate::workflow::Reason;

/// A fault of docs/faults.md detected in a tick. Each variant has a descriptive name and its id
/// of the fault table as an associated constant ([`Fault::F1`] … [`Fault::F14`]); the `u8`
/// representation is the id. Exhaustive on purpose: a new fault forces every `match` to handle
/// it.
///
/// ```
/// use endoctl::Fault;
/// assert_eq!(Fault::F7, Fault::ExcessiveLoad);
/// assert_eq!(Fault::ExcessiveLoad.id(), 7);
/// assert_eq!(Fault::F7.to_string(), "F7 excessive force or torque on the file");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Fault {
    /// F1: stale or missing sensor data (strings, F/T, joints).
    StaleInput = 1,
    /// F2: a non-finite or subnormal input, or a non-finite value inside the tick.
    NonFinite,
    /// F3: a string length outside the sensor range or the ±19 mm stroke, or changing at an
    /// implausible rate.
    StringRange,
    /// F4: a loose or snagged string (ill-conditioned solution or a pose jump).
    StringLooseOrSnagged,
    /// F5: the PTM forward kinematics did not converge.
    NoConvergence,
    /// F6: the F/T sensor is saturated, reports a fault or reads an implausible value.
    SensorFault,
    /// F7: excessive force or torque on the file (S2).
    ExcessiveLoad,
    /// F8: the patient moves too fast or the tracking error is too large (S3).
    PatientMotion,
    /// F9: a timing overrun or a bad clock.
    Timing,
    /// F10: the robot link is lost or the robot is in error.
    RobotLink,
    /// F11: the robot does not follow its commands.
    FollowingError,
    /// F12: working length or workspace exceeded, a joint limit, or the arm near a singularity.
    Workspace,
    /// F13: an illegal workflow event.
    IllegalEvent,
    /// F14: no valid configuration: the controller is not initialised
    /// ([`Controller::uninit`](super::Controller::uninit), or its last `init` was refused).
    NotConfigured,
}

/// Every fault, in id order.
pub const FAULTS: [Fault; 14] = [
    Fault::StaleInput,
    Fault::NonFinite,
    Fault::StringRange,
    Fault::StringLooseOrSnagged,
    Fault::NoConvergence,
    Fault::SensorFault,
    Fault::ExcessiveLoad,
    Fault::PatientMotion,
    Fault::Timing,
    Fault::RobotLink,
    Fault::FollowingError,
    Fault::Workspace,
    Fault::IllegalEvent,
    Fault::NotConfigured,
];

impl Fault {
    /// F1: [`Fault::StaleInput`].
    pub const F1: Self = Self::StaleInput;
    /// F2: [`Fault::NonFinite`].
    pub const F2: Self = Self::NonFinite;
    /// F3: [`Fault::StringRange`].
    pub const F3: Self = Self::StringRange;
    /// F4: [`Fault::StringLooseOrSnagged`].
    pub const F4: Self = Self::StringLooseOrSnagged;
    /// F5: [`Fault::NoConvergence`].
    pub const F5: Self = Self::NoConvergence;
    /// F6: [`Fault::SensorFault`].
    pub const F6: Self = Self::SensorFault;
    /// F7: [`Fault::ExcessiveLoad`].
    pub const F7: Self = Self::ExcessiveLoad;
    /// F8: [`Fault::PatientMotion`].
    pub const F8: Self = Self::PatientMotion;
    /// F9: [`Fault::Timing`].
    pub const F9: Self = Self::Timing;
    /// F10: [`Fault::RobotLink`].
    pub const F10: Self = Self::RobotLink;
    /// F11: [`Fault::FollowingError`].
    pub const F11: Self = Self::FollowingError;
    /// F12: [`Fault::Workspace`].
    pub const F12: Self = Self::Workspace;
    /// F13: [`Fault::IllegalEvent`].
    pub const F13: Self = Self::IllegalEvent;
    /// F14: [`Fault::NotConfigured`].
    pub const F14: Self = Self::NotConfigured;

    /// The id in the fault table (1 for F1, …).
    pub const fn id(self) -> u8 {
        self as u8
    }

    /// A short description.
    pub const fn description(self) -> &'static str {
        match self {
            Self::StaleInput => "stale or missing sensor data",
            Self::NonFinite => "non-finite input or value",
            Self::StringRange => "string length out of range or implausible rate of change",
            Self::StringLooseOrSnagged => "loose or snagged string",
            Self::NoConvergence => "PTM forward kinematics did not converge",
            Self::SensorFault => "F/T sensor saturated, in fault or implausible",
            Self::ExcessiveLoad => "excessive force or torque on the file",
            Self::PatientMotion => "patient too fast or tracking error too large",
            Self::Timing => "timing overrun or bad clock",
            Self::RobotLink => "robot link lost or robot in error",
            Self::FollowingError => "robot does not follow its commands",
            Self::Workspace => "working length, workspace or joint limit exceeded",
            Self::IllegalEvent => "illegal workflow event",
            Self::NotConfigured => "controller not configured",
        }
    }

    /// The fault of a PTM tracker refusal: non-finite lengths are F2, lengths out of range, at
    /// the stroke or changing at an implausible rate F3, an ill-conditioned solution or a pose jump F4, everything else (no
    /// convergence, divergence) F5.
    pub const fn of_ptm(e: &PtmError) -> Self {
        match e {
            PtmError::NonFiniteLength { .. } => Self::NonFinite,
            PtmError::OutOfSensorRange { .. }
            | PtmError::StrokeExceeded { .. }
            | PtmError::ImplausibleRate { .. } => Self::StringRange,
            PtmError::IllConditioned { .. } | PtmError::Jump { .. } => Self::StringLooseOrSnagged,
            _ => Self::NoConvergence,
        }
    }

    /// The fault behind a workflow reason for Halted or Troubleshooting (the workflow's latched
    /// fault), or `None` for a reason that is not a fault (an operator's stop, the procedure's
    /// own progress).
    ///
    /// ```
    /// use endoctl::Fault;
    /// use endoctl::workflow::Reason;
    /// assert_eq!(Fault::of_reason(Reason::LateralForceLimit), Some(Fault::F7));
    /// assert_eq!(Fault::of_reason(Reason::OperatorStop), None);
    /// ```
    pub const fn of_reason(reason: Reason) -> Option<Self> {
        use Reason as R;
        match reason {
            R::LateralForceLimit
            | R::AxialTorqueLimit
            | R::SustainedLateralForce
            | R::SustainedAxialTorque
            | R::TorqueDespiteReverse => Some(Self::ExcessiveLoad),
            R::PatientSpeed | R::TrackingError => Some(Self::PatientMotion),
            R::NonFiniteObservation | R::InvalidCommand => Some(Self::NonFinite),
            R::InvalidWrench | R::SensorFault => Some(Self::SensorFault),
            R::TrackingLost | R::PtmFault => Some(Self::StringLooseOrSnagged),
            R::ClockFault | R::Overrun => Some(Self::Timing),
            R::RobotFault => Some(Self::RobotLink),
            R::FollowingError => Some(Self::FollowingError),
            R::WorkspaceExceeded => Some(Self::Workspace),
            R::Start
            | R::InsertionForceReached
            | R::PreviousDepthMatched
            | R::TorqueThreshold
            | R::ReverseDone
            | R::WorkingLength
            | R::Flush
            | R::Withdrawn
            | R::OperatorStop
            | R::OperatorReset => None,
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "F{} {}", self.id(), self.description())
    }
}

/// The set of faults active in a tick: detected this tick, plus the workflow's latched fault
/// while it is Halted or in Troubleshooting ([`Fault::of_reason`]).
///
/// ```
/// use endoctl::{Fault, Faults};
/// let mut set = Faults::NONE;
/// set.insert(Fault::F9);
/// set.insert(Fault::F1);
/// assert_eq!(set.iter().collect::<Vec<_>>(), [Fault::F1, Fault::F9]);
/// assert_eq!(set.to_string(), "F1, F9");
/// assert_eq!(Faults::NONE.to_string(), "none");
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Faults(u16);

impl Faults {
    /// No fault.
    pub const NONE: Self = Self(0);

    /// Whether `fault` is in the set.
    pub const fn contains(self, fault: Fault) -> bool {
        self.0 & (1 << fault as u8) != 0
    }

    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The raw bits (bit i = Fi).
    pub const fn bits(self) -> u16 {
        self.0
    }

    /// The number of faults in the set.
    pub const fn len(self) -> u32 {
        self.0.count_ones()
    }

    /// Adds `fault`.
    pub fn insert(&mut self, fault: Fault) {
        self.0 |= 1 << fault as u8;
    }

    /// The faults in id order.
    pub fn iter(self) -> impl Iterator<Item = Fault> {
        FAULTS.into_iter().filter(move |f| self.contains(*f))
    }
}

impl FromIterator<Fault> for Faults {
    fn from_iter<I: IntoIterator<Item = Fault>>(iter: I) -> Self {
        let mut set = Self::NONE;
        for f in iter {
            set.insert(f);
        }
        set
    }
}

impl fmt::Display for Faults {
    /// The ids, comma-separated (`F1, F9`), or `none`; `{:#}` adds the descriptions.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        for (i, fault) in self.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            if f.alternate() {
                write!(f, "{fault}")?;
            } else {
                write!(f, "F{}", fault.id())?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_and_bits_match_the_fault_table() {
        for (i, f) in FAULTS.iter().enumerate() {
            assert_eq!(usize::from(f.id()), i + 1);
            let set: Faults = [*f].into_iter().collect();
            assert_eq!(set.bits(), 1 << (i + 1));
            assert_eq!(set.len(), 1);
        }
        let all: Faults = FAULTS.into_iter().collect();
        assert_eq!(all.iter().count(), 14);
        assert_eq!(
            format!("{:#}", Faults::from_iter([Fault::F2])),
            "F2 non-finite input or value"
        );
    }

    #[test]
    fn every_reason_but_progress_and_the_operator_has_a_fault() {
        use crate::workflow::REASONS;
        let not_faults = [
            Reason::Start,
            Reason::InsertionForceReached,
            Reason::PreviousDepthMatched,
            Reason::TorqueThreshold,
            Reason::ReverseDone,
            Reason::WorkingLength,
            Reason::Flush,
            Reason::Withdrawn,
            Reason::OperatorStop,
            Reason::OperatorReset,
        ];
        for r in REASONS {
            assert_eq!(
                Fault::of_reason(r).is_none(),
                not_faults.contains(&r),
                "{r:?}"
            );
        }
    }
}
