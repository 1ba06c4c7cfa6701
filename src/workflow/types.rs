//! The workflow's vocabulary: states, events, reasons, per-tick observations and outputs.

use core::fmt;

use crate::ft::Wrench;
use crate::num::Real;
use crate::time::Instant;

/// A state of Fig. 12.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum State {
    /// HRC mode (admittance, zero desired wrench, rotation off): the dentist drags the handpiece
    /// to the canal entrance. The initial state.
    Idle,
    /// Hybrid control pushing the file into the canal (desired f_z = −insertion force), rotation
    /// off, until the push is reached or the previous depth is matched.
    Insertion,
    /// Hybrid control, forward rotation, stepped desired push.
    CleaningShaping,
    /// Hybrid control, zero desired wrench, reversed rotation for a fixed time.
    Reverse,
    /// Hybrid control, reversed rotation, withdrawal pull until the depth is back to zero.
    Disengage,
    /// HRC mode waiting for the dentist (excessive torque despite reversal, PTM trouble).
    Troubleshooting,
    /// Emergency halt: no motion, no rotation; absorbing until [`Event::Reset`], which goes to
    /// Idle and never restarts motion by itself.
    Halted,
}

/// All states, in declaration order (for tables and tests).
pub const STATES: [State; 7] = [
    State::Idle,
    State::Insertion,
    State::CleaningShaping,
    State::Reverse,
    State::Disengage,
    State::Troubleshooting,
    State::Halted,
];

impl State {
    /// The state's name as the paper's Fig. 12 writes it (also its [`Display`](fmt::Display)).
    ///
    /// ```
    /// use endoctl::State;
    /// assert_eq!(State::CleaningShaping.name(), "Cleaning & Shaping");
    /// assert_eq!(State::Halted.to_string(), "Halted");
    /// ```
    pub const fn name(self) -> &'static str {
        match self {
            Self::Idle => "Idle",
            Self::Insertion => "Insertion",
            Self::CleaningShaping => "Cleaning & Shaping",
            Self::Reverse => "Reverse",
            Self::Disengage => "Disengage",
            Self::Troubleshooting => "Troubleshooting",
            Self::Halted => "Halted",
        }
    }

    /// Whether the robot runs the automated (hybrid position/force) procedure in this state.
    pub const fn is_automated(self) -> bool {
        matches!(
            self,
            Self::Insertion | Self::CleaningShaping | Self::Reverse | Self::Disengage
        )
    }

    /// The control mode of this state.
    pub const fn mode(self) -> Mode {
        match self {
            Self::Idle | Self::Troubleshooting => Mode::Hrc,
            Self::Insertion | Self::CleaningShaping | Self::Reverse | Self::Disengage => {
                Mode::Hybrid
            }
            Self::Halted => Mode::Stopped,
        }
    }
}

/// How the controller must drive the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Mode {
    /// Human-robot collaboration: admittance with zero desired wrench, PTM loop and compensator
    /// off.
    Hrc,
    /// Hybrid position/force control (Fig. 10) with the output's desired wrench.
    Hybrid,
    /// Zero velocity, rotation off.
    Stopped,
}

/// An operator or system event, at most one per tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Event {
    /// The PTM strings are attached and delivering poses.
    PtmConnected,
    /// Register p_d, the relative pose at the canal entrance: on this event the
    /// [`Controller`](crate::Controller) registers the tracker with the tick's fresh strings
    /// (and drops the event if it cannot). Accepted in Idle with the PTM connected.
    Register,
    /// The dentist starts the automated procedure.
    Start,
    /// The dentist asks to withdraw the file for irrigation.
    FlushRequest,
    /// The operator stop: always Halt (see the [module docs](super)).
    Stop,
    /// The operator acknowledges a halt or a troubleshooting situation: → Idle.
    Reset,
    /// The dentist changed the file (in Idle). The PTM buckles were detached, so PTM connection
    /// and registration are cleared. With `resume`, the next Insertion also ends when the
    /// deepest depth reached so far is matched; without, that depth is forgotten.
    FileExchange {
        /// Resume at the previous maximum depth.
        resume: bool,
    },
    /// PTM fault: loose or snagged string (F4), string at its stroke limit (F3) → HRC
    /// (Troubleshooting).
    PtmFault,
    /// F/T saturation or sensor fault (F6) → Halt.
    SensorFault,
    /// Robot link lost or robot in error (F10) → Halt.
    RobotFault,
    /// Repeated timing overrun or bad clock (F9) → Halt.
    Overrun,
    /// The robot does not follow its command (F11) → Halt.
    FollowingError,
    /// Pose outside the S1 envelope or a joint limit (F12) → Halt.
    WorkspaceExceeded,
}

/// All events (with `FileExchange` both ways), for tables and tests.
pub const EVENTS: [Event; 14] = [
    Event::PtmConnected,
    Event::Register,
    Event::Start,
    Event::FlushRequest,
    Event::Stop,
    Event::Reset,
    Event::FileExchange { resume: true },
    Event::FileExchange { resume: false },
    Event::PtmFault,
    Event::SensorFault,
    Event::RobotFault,
    Event::Overrun,
    Event::FollowingError,
    Event::WorkspaceExceeded,
];

impl Event {
    /// The halt reason of a fault event that always halts (F13), or `None`.
    pub const fn halt_reason(self) -> Option<Reason> {
        match self {
            Self::SensorFault => Some(Reason::SensorFault),
            Self::RobotFault => Some(Reason::RobotFault),
            Self::Overrun => Some(Reason::Overrun),
            Self::FollowingError => Some(Reason::FollowingError),
            Self::WorkspaceExceeded => Some(Reason::WorkspaceExceeded),
            Self::PtmConnected
            | Self::Register
            | Self::Start
            | Self::FlushRequest
            | Self::Stop
            | Self::Reset
            | Self::FileExchange { .. }
            | Self::PtmFault => None,
        }
    }
}

/// Why a state changed (recorded in the audit ring).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Reason {
    /// Idle → Insertion on [`Event::Start`].
    Start,
    /// Insertion → Cleaning & Shaping: the measured push reached the insertion force.
    InsertionForceReached,
    /// Insertion → Cleaning & Shaping: the previous treatment's depth was matched.
    PreviousDepthMatched,
    /// Cleaning & Shaping → Reverse: |τ_z| beyond the reverse threshold (F7).
    TorqueThreshold,
    /// Reverse → Cleaning & Shaping after the reverse time.
    ReverseDone,
    /// → Troubleshooting: torque beyond the threshold again after reversing (F7).
    TorqueDespiteReverse,
    /// → Disengage: depth reached the working length (F12).
    WorkingLength,
    /// → Disengage on [`Event::FlushRequest`].
    Flush,
    /// Disengage → Idle: the file is out (depth ≤ 0).
    Withdrawn,
    /// → Halted on [`Event::Stop`].
    OperatorStop,
    /// → Idle on [`Event::Reset`].
    OperatorReset,
    /// → Halted: lateral force beyond the S2 instant limit (F7).
    LateralForceLimit,
    /// → Halted: |τ_z| beyond the S2 instant limit (F7).
    AxialTorqueLimit,
    /// → Halted: lateral force above the S2 sustained tier for the configured number of
    /// observations in a row (F7).
    SustainedLateralForce,
    /// → Halted: |τ_z| above the S2 sustained tier for the configured number of observations in
    /// a row (F7).
    SustainedAxialTorque,
    /// → Halted: patient speed beyond the S3 limit (F8).
    PatientSpeed,
    /// → Halted: tracking error beyond the S3 limit (F8).
    TrackingError,
    /// → Halted: a non-finite observation (F2).
    NonFiniteObservation,
    /// → Halted: a control block failed, or its command was non-finite or beyond the joint-speed
    /// limits (F2), reported through [`Workflow::fault`](super::Workflow::fault).
    InvalidCommand,
    /// → Halted: the observation's wrench is flagged invalid (F6).
    InvalidWrench,
    /// → Troubleshooting: no valid PTM pose during the automated procedure (F4).
    TrackingLost,
    /// → Halted: the clock went backwards (F9).
    ClockFault,
    /// → Troubleshooting on [`Event::PtmFault`] (F3/F4).
    PtmFault,
    /// → Halted on [`Event::SensorFault`] (F6).
    SensorFault,
    /// → Halted on [`Event::RobotFault`] (F10).
    RobotFault,
    /// → Halted on [`Event::Overrun`] (F9).
    Overrun,
    /// → Halted on [`Event::FollowingError`] (F11).
    FollowingError,
    /// → Halted on [`Event::WorkspaceExceeded`] (F12).
    WorkspaceExceeded,
}

/// All reasons, in declaration order (for tables and tests).
pub const REASONS: [Reason; 28] = [
    Reason::Start,
    Reason::InsertionForceReached,
    Reason::PreviousDepthMatched,
    Reason::TorqueThreshold,
    Reason::ReverseDone,
    Reason::TorqueDespiteReverse,
    Reason::WorkingLength,
    Reason::Flush,
    Reason::Withdrawn,
    Reason::OperatorStop,
    Reason::OperatorReset,
    Reason::LateralForceLimit,
    Reason::AxialTorqueLimit,
    Reason::SustainedLateralForce,
    Reason::SustainedAxialTorque,
    Reason::PatientSpeed,
    Reason::TrackingError,
    Reason::NonFiniteObservation,
    Reason::InvalidCommand,
    Reason::InvalidWrench,
    Reason::TrackingLost,
    Reason::ClockFault,
    Reason::PtmFault,
    Reason::SensorFault,
    Reason::RobotFault,
    Reason::Overrun,
    Reason::FollowingError,
    Reason::WorkspaceExceeded,
];

impl Reason {
    /// A short description (also the [`Display`](fmt::Display)).
    ///
    /// ```
    /// use endoctl::workflow::Reason;
    /// assert_eq!(Reason::LateralForceLimit.to_string(), "lateral force beyond the S2 limit");
    /// ```
    pub const fn description(self) -> &'static str {
        match self {
            Self::Start => "start",
            Self::InsertionForceReached => "insertion force reached",
            Self::PreviousDepthMatched => "previous depth matched",
            Self::TorqueThreshold => "torque beyond the reverse threshold",
            Self::ReverseDone => "reverse done",
            Self::TorqueDespiteReverse => "torque beyond the threshold despite reversing",
            Self::WorkingLength => "working length reached",
            Self::Flush => "flush requested",
            Self::Withdrawn => "file withdrawn",
            Self::OperatorStop => "operator stop",
            Self::OperatorReset => "operator reset",
            Self::LateralForceLimit => "lateral force beyond the S2 limit",
            Self::AxialTorqueLimit => "axial torque beyond the S2 limit",
            Self::SustainedLateralForce => "lateral force above the sustained S2 tier",
            Self::SustainedAxialTorque => "axial torque above the sustained S2 tier",
            Self::PatientSpeed => "patient speed beyond the S3 limit",
            Self::TrackingError => "tracking error beyond the S3 limit",
            Self::NonFiniteObservation => "non-finite observation",
            Self::InvalidCommand => "invalid command from a control block",
            Self::InvalidWrench => "invalid wrench",
            Self::TrackingLost => "tracking lost",
            Self::ClockFault => "clock went backwards",
            Self::PtmFault => "PTM fault",
            Self::SensorFault => "F/T sensor fault",
            Self::RobotFault => "robot fault",
            Self::Overrun => "timing overrun",
            Self::FollowingError => "robot does not follow",
            Self::WorkspaceExceeded => "workspace exceeded",
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.description())
    }
}

/// One audit-ring entry: a state change.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Transition {
    /// The tick's time.
    pub at: Instant,
    /// The state left.
    pub from: State,
    /// The state entered.
    pub to: State,
    /// Why.
    pub reason: Reason,
}

/// What the workflow needs to know each tick, computed by the caller.
///
/// Sign convention: `force_z_n` and `torque_z_nmm` are components of the wrench the environment
/// applies to the file in {F} ([`Wrench`]); pushing the file into the canal reads
/// `force_z_n < 0`. Every value must be finite (a non-finite value halts, F2); a quantity the
/// caller cannot measure this tick is flagged invalid and set to zero.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Observation<T: Real> {
    /// Insertion depth, mm along the file axis (+z of {F}) from the registered canal entrance;
    /// positive inside the canal. Part of the tracking data.
    pub depth_mm: T,
    /// Axial force f_z on the file, N (negative while pushing into the canal).
    pub force_z_n: T,
    /// Axial torque τ_z on the file, N·mm (= mN·m); its sign follows the rotation direction, the
    /// workflow compares |τ_z|.
    pub torque_z_nmm: T,
    /// Lateral force magnitude √(f_x² + f_y²) on the file, N (≥ 0).
    pub lateral_force_n: T,
    /// Alignment (tracking) error, mm (≥ 0).
    pub tracking_error_mm: T,
    /// Filtered patient speed from the PTM pose, mm/s (≥ 0). The filtering (a one-sample glitch
    /// is F3/F4, not patient motion) is the caller's.
    pub patient_speed_mm_s: T,
    /// The wrench fields are a valid, compensated F/T sample (false: F6 → Halt).
    pub wrench_valid: bool,
    /// The depth, tracking error and patient speed come from a valid PTM pose this tick
    /// (false during the automated procedure: F4 → Troubleshooting).
    pub tracking_valid: bool,
}

impl<T: Real> Observation<T> {
    /// A valid observation at `depth_mm` with the given axial force (N) and torque (N·mm), no
    /// lateral force, no tracking error and a still patient.
    ///
    /// ```
    /// use endoctl::workflow::Observation;
    /// let o = Observation::new(3.0, -0.2, 1.5);
    /// assert!(o.wrench_valid && o.tracking_valid);
    /// assert_eq!(o.lateral_force_n, 0.0);
    /// ```
    pub const fn new(depth_mm: T, force_z_n: T, torque_z_nmm: T) -> Self {
        Self {
            depth_mm,
            force_z_n,
            torque_z_nmm,
            lateral_force_n: T::ZERO,
            tracking_error_mm: T::ZERO,
            patient_speed_mm_s: T::ZERO,
            wrench_valid: true,
            tracking_valid: true,
        }
    }

    /// Whether every value is finite (F2).
    pub fn is_finite(&self) -> bool {
        crate::num::all_finite(&[
            self.depth_mm,
            self.force_z_n,
            self.torque_z_nmm,
            self.lateral_force_n,
            self.tracking_error_mm,
            self.patient_speed_mm_s,
        ])
    }
}

/// File rotation direction (forward cuts, reverse releases).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Direction {
    /// The file's cutting direction.
    Forward,
    /// Reversed.
    Reverse,
}

/// The handpiece command.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Handpiece<T: Real> {
    /// Speed, rpm (≥ 0; 0 when disabled).
    pub rpm: T,
    /// Direction (Forward when disabled).
    pub direction: Direction,
    /// Whether the motor runs.
    pub enabled: bool,
}

impl<T: Real> Handpiece<T> {
    /// Motor off (0 rpm, Forward, disabled).
    ///
    /// ```
    /// use endoctl::workflow::Handpiece;
    /// let h = Handpiece::<f32>::off();
    /// assert!(!h.enabled && h.rpm == 0.0);
    /// ```
    pub fn off() -> Self {
        Self {
            rpm: T::zero(),
            direction: Direction::Forward,
            enabled: false,
        }
    }
}

/// The workflow's command for this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Output<T: Real> {
    /// The state after this tick.
    pub state: State,
    /// The control mode of `state`.
    pub mode: Mode,
    /// Desired wrench ξ_d on the file in {F} (N, N·mm), same convention as the measured wrench:
    /// f_z < 0 pushes into the canal, f_z > 0 withdraws. Zero outside Hybrid mode.
    pub desired_wrench: Wrench<T>,
    /// The handpiece command.
    pub handpiece: Handpiece<T>,
    /// Whether the robot may move at all (false only when Halted).
    pub allow_motion: bool,
    /// An event this tick that is illegal in the state it arrived in and was ignored (F13).
    pub ignored: Option<(State, Event)>,
    /// The fault that put the workflow into Halted or Troubleshooting, latched while there.
    pub fault: Option<Reason>,
    /// Disengaging with this tick's depth at or beyond the working length: the F12 answer
    /// (docs/faults.md) is under way.
    pub at_working_length: bool,
}
