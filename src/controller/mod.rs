//! [`Controller`]: the one infallible call per control tick that composes the blocks (PTM
//! tracker, F/T conditioning, workflow, hybrid controller, Eq. 1 twist mapping) and answers the
//! faults F1–F13 of docs/faults.md.
//!
//! # Frame chain
//! - {G}: robot base. {R}: Meca500 flange, ᴳT_R = [`flange_pose`](crate::meca500::flange_pose)`(q)`.
//! - {B}: PTM base, fixed to the flange: ᴿT_B = [`Frames::base_in_flange`].
//! - {F}: file frame (TCP; origin at the top of the fluted part, +z along the file toward the
//!   tip): ᴿT_F = [`Frames::file_in_flange`]. Hence ᴮT_F = (ᴿT_B)⁻¹ ᴿT_F, which the constructor
//!   writes into [`HybridParams::file_in_base`]; ᴿT_F is written into
//!   [`TwistMapperConfig::flange_to_file`] (both fields given by the caller are overwritten, so
//!   the chain has one source).
//! - {S}: F/T sensor, ᶠT_S = [`Frames::sensor_in_file`]. The raw reading (in {S}) is gravity- and
//!   bias-compensated with the orientation ᴳR_S = ᴳR_R · ᴿR_F · ᶠR_S of the measured joints, then
//!   moved to {F} with [`Wrench::to_frame`] (Eq. 3).
//! - {A}: PTM anchor on the teeth; the tracker measures p_s = ᴮT_A, registration stores p_d.
//!
//! # Depth and alignment error
//! With the hybrid's pose error e = (t_M, log R_M) of M = ᶠT_B · p_s · p_d⁻¹ · ᴮT_F
//! ([`Hybrid::pose_error`]: the motion of the file, in {F}, that would restore the registered
//! relative pose), the **insertion depth** is `depth = −e_z` (mm) and the **alignment error** is
//! √(e_x² + e_y²) (mm; the axial component is the insertion itself, not a misalignment). If the
//! patient moves toward the file (−z of {F}) by d, M is a translation by −d along z of {F}, so
//! the depth grows by d; pushing the file by d along +z of {F} into a still patient gives the
//! same (both tested). Depth is 0 at registration (the canal entrance). Without a valid PTM pose
//! the depth is the last valid one and the observation is flagged `tracking_valid = false`.
//!
//! # Patient speed (F8)
//! The anchor position in the robot base, ᴳT_R(q) · ᴿT_B · p_s, differenced over a window of
//! valid PTM samples ([`ControllerConfig::speed_window`], 50 ms) and smoothed by
//! v ← v + α (v_window − v) ([`ControllerConfig::speed_filter_alpha`]) — a [`SpeedEstimator`]:
//! the robot base is fixed to the ground, so the robot's own motion does not count as patient
//! motion, and the window keeps the PTM's noise from reading as speed (a single-sample difference
//! read 10 mm/s for a still patient at the sensor's noise). A PTM sample lost restarts the window
//! (no speed is computed across a gap).
//!
//! # Tick order ([`Controller::step`])
//! 1. **Time (F9).** dt = now − previous good tick. dt = 0, a clock that went backwards, or
//!    dt > k × period: Hold this tick (nothing integrates); two such ticks in a row → Halt
//!    ([`Event::Overrun`]). A backwards clock is not taken as the new time: the workflow sees the
//!    previous good time, so one bad reading is a Hold, not the workflow's clock-fault halt.
//! 2. **Input ages and finiteness (F1, F2).** A sample that is missing, older than its max age,
//!    dated in the future, or holds a non-finite or subnormal value is rejected (F2 counts as
//!    F1). The joints
//!    and the wrench are needed in every moving state; the strings only in the automated states
//!    (in Idle and Troubleshooting the PTM loop is off and the strings may not be attached yet).
//!    A needed sample rejected → Hold; a Hold lasting longer than the hold time → Halt (stale
//!    joints: [`Event::RobotFault`]; bad timing: [`Event::Overrun`]; singular arm:
//!    [`Event::WorkspaceExceeded`]; otherwise [`Event::SensorFault`]).
//! 3. **PTM (F3/F4/F5).** [`Tracker::update`] on fresh strings ([`Tracker::register`] on
//!    [`Event::Register`] in Idle; a failed registration drops the event). An error rejects the
//!    sample (Hold in the automated states); an ill-conditioned solution (loose or snagged
//!    string, F4) or [`ControllerConfig::ptm_reject_limit`] rejections in a row during the
//!    automated procedure send [`Event::PtmFault`] → Troubleshooting (HRC).
//! 4. **F/T (F6).** Status saturation or fault → [`Event::SensorFault`] → Halt, in every state.
//! 5. **Robot (F10, F12).** The robot-fault input → [`Event::RobotFault`]; measured joints
//!    outside the limits ([`check_joints`](crate::meca500::check_joints)) → [`Event::WorkspaceExceeded`]; both Halt.
//! 6. **E-stop** → [`Event::Stop`] → Halt. Event priority when several apply in one tick:
//!    e-stop or the operator's Stop, then the controller's own fault events, then the operator
//!    event (dropped when a fault event takes its place: the fault halts or goes to HRC anyway).
//! 7. **Workflow** ([`Workflow::step`]) with the [`Observation`] of this tick: each field from
//!    this tick's sample when that sample is valid, else its last valid value (so a stale sample
//!    never drives a decision, and a fresh wrench is checked against S2 even while the strings
//!    are stale). S2 (F7), S3 (F8),
//!    working length (F12) and illegal events (F13) are answered there, in the same tick.
//! 8. **Motion.** Hybrid mode: [`Hybrid::step`] with the workflow's desired wrench (the variant is
//!    the configured one). HRC mode (Idle, Troubleshooting): a second [`Hybrid`] with
//!    [`Variant::AdmittanceOnly`] and zero desired wrench (the paper's HRC: the dentist's hand on
//!    the handpiece is the measured wrench). On every state change both restart their filters
//!    ([`Hybrid::reset_filters`]); the hybrid's admittance offset p_adm — the position target
//!    the admittance has reached, i.e. the depth — is kept between automated states (Insertion,
//!    Cleaning & Shaping, Reverse, Disengage) and cleared ([`Hybrid::reset`]) on any other
//!    change, so a new registration starts from zero and a change of desired wrench deep in the
//!    canal never snaps the target back to the entrance. The
//!    {F} twist goes through [`TwistMapper::joint_velocities`] (Eq. 1 with the TCP offset, the
//!    singularity guard and the joint-speed scaling). A near-singular arm → Hold.
//! 9. **Final check.** Any non-finite or over-limit joint velocity, or a failing block, zeroes the
//!    command and halts the workflow in the same tick (a second workflow step with a
//!    non-finite observation: [`Reason::NonFiniteObservation`]).
//!
//! A Hold or Halt tick commands exactly zero joint velocity; a Halt also turns the handpiece off
//! (the workflow's Halted output). A Hold keeps the workflow's handpiece command (the last safe
//! setpoint) and does not step the hybrid controller; its offset (the position target) is kept and
//! its filters restart on the next good tick (below).
//!
//! # Following error (F11) and the S1 envelope (F12)
//! - **F11.** A [`FollowingMonitor`] integrates the joint velocities this controller actually
//!   commanded (after every clip and zeroing) into a reference and compares it with each fresh
//!   joint sample, with a latency allowance ([`FollowingConfig`]); beyond it →
//!   [`Event::FollowingError`] → Halt in the same tick. In Halted, after a timing fault or a gap
//!   in the joint samples the reference is re-anchored to the next measurement (there is no
//!   command whose effect is known to compare against).
//! - **S1.** In the automated states every valid PTM pose is checked against the
//!   [`Envelope`] (depth, lateral offset and tilt of the file relative to the registered canal
//!   axis); outside → [`Event::WorkspaceExceeded`] → Halt in the same tick. In HRC the dentist
//!   guides the handpiece and no envelope applies.
//!
//! # Sample counters (F1)
//! Inputs carry sample *times*, not counters: a driver whose counter did not advance reports the
//! time of the last sample that did (the ATI codec's freshness check does this), so the age
//! check here turns a frozen sensor into F1 after [`ControllerConfig::max_age_wrench`].
//!
//! # After a Hold
//! The first good tick after a Hold restarts both hybrid controllers' filters (admittance and PD
//! state, [`Hybrid::reset_filters`]) and keeps the offset (the last safe setpoint): the robot
//! stood still during the Hold, so resuming from the filter state of before it would command a
//! step the plant never saw (and the PD's derivative would kick on the gap).

mod envelope;
mod following;
mod ft_input;
mod speed;

pub use envelope::{Envelope, EnvelopeAxis, EnvelopeViolation};
pub use following::{FollowingConfig, FollowingError, FollowingMonitor};
pub use speed::{SPEED_WINDOW_CAPACITY, SpeedEstimator};

use core::fmt;

use nalgebra::{Isometry3, Vector3};

use crate::control::{ControlError, Hybrid, HybridInput, HybridParams, Variant};
use crate::deflection::{Deflection, FileModel};
use crate::ft::{GravityModel, STANDARD_GRAVITY, Wrench};
use crate::meca500::{Chain, DOF, KinematicsError, TwistMapper, TwistMapperConfig};
use crate::num::Real;
use crate::num::{all_finite, lit};
use crate::ptm::{Geometry, PtmError, STRINGS, Tracker, TrackerConfig};
use crate::time::{Duration, Instant};
use crate::workflow::{
    Event, Handpiece, Mode, Observation, Reason, State, Workflow, WorkflowConfig, WorkflowError,
};

/// The fixed frames of the chain (module docs), translations in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Frames<T: Real> {
    /// ᴿT_B: the PTM base {B} in the flange {R}.
    pub base_in_flange: Isometry3<T>,
    /// ᴿT_F: the file frame {F} (TCP) in the flange {R}.
    pub file_in_flange: Isometry3<T>,
    /// ᶠT_S: the F/T sensor frame {S} in {F}.
    pub sensor_in_file: Isometry3<T>,
}

impl<T: Real> Frames<T> {
    /// ᴮT_F = (ᴿT_B)⁻¹ ᴿT_F.
    pub fn file_in_base(&self) -> Isometry3<T> {
        self.base_in_flange.inverse() * self.file_in_flange
    }
}

/// Configuration of a [`Controller`]. Build with [`ControllerConfig::new`], adjust the public
/// fields, then [`Controller::new`] validates everything (F14).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct ControllerConfig<T: Real> {
    /// Tick period; must equal 1 / [`HybridParams::tick_hz`]. Default 2 ms (500 Hz).
    pub period: Duration,
    /// Max age of a string-length sample. Default 2 ms.
    pub max_age_strings: Duration,
    /// Max age of an F/T sample. Default 2 ms.
    pub max_age_wrench: Duration,
    /// Max age of a joint sample. Default 4 ms.
    pub max_age_joints: Duration,
    /// Longest Hold before Halt (≥ period). Default 20 ms.
    pub hold_time: Duration,
    /// dt > `overrun_factor` × period is an overrun (F9); ≥ 2. Default 3.
    pub overrun_factor: u32,
    /// Consecutive PTM rejections in the automated procedure that send [`Event::PtmFault`]
    /// (≥ 1). Default 3.
    pub ptm_reject_limit: u32,
    /// Smoothing factor α ∈ (0, 1] of the patient-speed filter v ← v + α (v_window − v).
    /// Default 0.1.
    pub speed_filter_alpha: T,
    /// Window of the patient-speed difference (F8): at least one period, at most
    /// [`SPEED_WINDOW_CAPACITY`] − 1 periods. Default 50 ms.
    pub speed_window: Duration,
    /// Gravity in the robot base {G}, m/s². Default (0, 0, −g₀).
    pub gravity_base: Vector3<T>,
    /// The fixed frames.
    pub frames: Frames<T>,
    /// The F/T gravity and bias model (in {S}).
    pub gravity: GravityModel<T>,
    /// PTM geometry.
    pub geometry: Geometry<T>,
    /// PTM tracker configuration.
    pub tracker: TrackerConfig<T>,
    /// Hybrid controller parameters (variant per configuration); `file_in_base` is overwritten
    /// from `frames`.
    pub hybrid: HybridParams<T>,
    /// The file's deflection model.
    pub file: FileModel<T>,
    /// Workflow configuration (holds the working length).
    pub workflow: WorkflowConfig<T>,
    /// Twist mapper configuration; `flange_to_file` is overwritten from `frames`.
    pub mapper: TwistMapperConfig<T>,
    /// The S1 envelope checked in the automated states (F12). Default [`Envelope::s1`].
    pub envelope: Envelope<T>,
    /// The following-error limits (F11). Default [`FollowingConfig::default`].
    pub following: FollowingConfig<T>,
}

impl<T: Real> ControllerConfig<T> {
    /// The defaults above, Table II hybrid variant (c), the ProTaper S1 file, the paper's
    /// workflow, with what has no default: the working length (mm), the frames, the PTM geometry
    /// and the F/T gravity model.
    pub fn new(
        working_length_mm: T,
        frames: Frames<T>,
        geometry: Geometry<T>,
        gravity: GravityModel<T>,
    ) -> Self {
        Self {
            period: Duration::from_millis(2),
            max_age_strings: Duration::from_millis(2),
            max_age_wrench: Duration::from_millis(2),
            max_age_joints: Duration::from_millis(4),
            hold_time: Duration::from_millis(20),
            overrun_factor: 3,
            ptm_reject_limit: 3,
            speed_filter_alpha: lit(0.1),
            speed_window: Duration::from_millis(50),
            gravity_base: Vector3::new(T::zero(), T::zero(), -lit::<T>(STANDARD_GRAVITY)),
            frames,
            gravity,
            geometry,
            tracker: TrackerConfig::default(),
            hybrid: HybridParams::table_ii(Variant::Hybrid),
            file: FileModel::protaper_s1(),
            workflow: WorkflowConfig::with_working_length(working_length_mm),
            mapper: TwistMapperConfig::new(frames.file_in_flange),
            envelope: Envelope::s1(),
            following: FollowingConfig::default(),
        }
    }

    /// Checks the controller's own fields (periods, ages, factors, frames, gravity, the rate
    /// match with the hybrid); [`Controller::new`] also validates every block's configuration.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (field, d) in [
            ("period", self.period),
            ("max_age_strings", self.max_age_strings),
            ("max_age_wrench", self.max_age_wrench),
            ("max_age_joints", self.max_age_joints),
        ] {
            if d.as_micros() == 0 {
                return Err(ConfigError::ZeroPeriod { field });
            }
        }
        if self.hold_time < self.period {
            return Err(ConfigError::Invalid { field: "hold_time" });
        }
        if self.overrun_factor < 2 {
            return Err(ConfigError::Invalid {
                field: "overrun_factor",
            });
        }
        if self
            .period
            .checked_mul(u64::from(self.overrun_factor))
            .is_none()
        {
            return Err(ConfigError::Invalid {
                field: "overrun_factor",
            });
        }
        if self.ptm_reject_limit == 0 {
            return Err(ConfigError::Invalid {
                field: "ptm_reject_limit",
            });
        }
        let n = SpeedEstimator::<T>::samples_for(self.speed_window, self.period);
        if self.speed_window < self.period || n >= SPEED_WINDOW_CAPACITY {
            return Err(ConfigError::Invalid {
                field: "speed_window",
            });
        }
        let a = self.speed_filter_alpha;
        if !(a > T::zero() && a <= T::one()) {
            return Err(ConfigError::Invalid {
                field: "speed_filter_alpha",
            });
        }
        if !all_finite(self.gravity_base.iter()) {
            return Err(ConfigError::Invalid {
                field: "gravity_base",
            });
        }
        for (field, p) in [
            ("frames.base_in_flange", &self.frames.base_in_flange),
            ("frames.file_in_flange", &self.frames.file_in_flange),
            ("frames.sensor_in_file", &self.frames.sensor_in_file),
        ] {
            if !pose_finite(p) {
                return Err(ConfigError::Invalid { field });
            }
        }
        self.envelope
            .validate()
            .map_err(|field| ConfigError::Invalid { field })?;
        if self
            .workflow
            .working_length_mm
            .is_some_and(|wl| !(wl <= self.envelope.depth_max_mm))
        {
            return Err(ConfigError::Invalid {
                field: "envelope.depth_max_mm (below the working length)",
            });
        }
        self.following
            .validate()
            .map_err(|field| ConfigError::Invalid { field })?;
        if u64::from(self.hybrid.tick_hz).checked_mul(self.period.as_micros()) != Some(1_000_000) {
            return Err(ConfigError::Invalid {
                field: "hybrid.tick_hz (must be 1 / period)",
            });
        }
        Ok(())
    }
}

/// Why [`Controller::new`] refused a configuration (F14).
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
        }
    }
}

impl core::error::Error for ConfigError {}

/// A value with the time it was sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Sample<V> {
    /// The value.
    pub value: V,
    /// When it was sampled (the sensor's time on the controller's clock).
    pub at: Instant,
}

/// An F/T reading with its status word decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct WrenchSample<T: Real> {
    /// The raw reading in {S} (N, N·mm), before gravity/bias compensation.
    pub raw: Wrench<T>,
    /// When it was sampled.
    pub at: Instant,
    /// A channel at full scale (status bit) (F6).
    pub saturated: bool,
    /// The sensor reports a fault (F6).
    pub fault: bool,
}

/// The inputs of one tick. `None` = no sample (yet).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Inputs<T: Real> {
    /// The six PTM string lengths, mm, string s1 first.
    pub strings: Option<Sample<[T; STRINGS]>>,
    /// The F/T reading.
    pub wrench: Option<WrenchSample<T>>,
    /// The measured robot joints, rad.
    pub joints: Option<Sample<[T; DOF]>>,
    /// The robot link is lost or the robot reports an error (F10).
    pub robot_fault: bool,
    /// At most one operator event.
    pub event: Option<Event>,
    /// The emergency stop is pressed.
    pub estop: bool,
}

/// A fault of docs/faults.md (F1–F13).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Fault {
    /// Stale or missing sensor data.
    F1 = 1,
    /// Non-finite input or value.
    F2,
    /// String length out of range.
    F3,
    /// Loose or snagged string.
    F4,
    /// FK does not converge.
    F5,
    /// F/T saturation or sensor fault.
    F6,
    /// Excessive force or torque on the file.
    F7,
    /// Patient too fast or tracking error too large.
    F8,
    /// Timing overrun or bad clock.
    F9,
    /// Robot link lost or robot in error.
    F10,
    /// Robot does not follow its commands.
    F11,
    /// Working length or workspace exceeded, or the arm near a singularity.
    F12,
    /// Illegal workflow event.
    F13,
}

/// The set of faults active in a tick (detected this tick, or the latched workflow fault).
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

    fn insert(&mut self, fault: Fault) {
        self.0 |= 1 << fault as u8;
    }
}

/// Telemetry of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Telemetry<T: Real> {
    /// This tick's PTM pose p_s = ᴮT_A, if a valid one was measured.
    pub pose: Option<Isometry3<T>>,
    /// Alignment error √(e_x² + e_y²), mm (module docs; last valid value).
    pub alignment_error_mm: T,
    /// Insertion depth −e_z, mm (module docs; last valid value).
    pub depth_mm: T,
    /// Tilt of the file axis from the registered canal axis, rad (last valid value).
    pub tilt_rad: T,
    /// Filtered patient speed, mm/s.
    pub patient_speed_mm_s: T,
    /// The workflow's desired wrench on the file in {F}.
    pub force_setpoint: Wrench<T>,
    /// The compensated wrench on the file in {F} used this tick (last valid on a Hold tick).
    pub wrench: Wrench<T>,
    /// The file deflection estimate of the hybrid's last force-loop run.
    pub deflection: Option<Deflection<T>>,
    /// Whether this tick was a Hold.
    pub hold: bool,
}

/// What one tick commands.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Tick<T: Real> {
    /// Joint velocity command, rad/s (exactly zero whenever the robot may not move).
    pub joint_velocities_rad_s: [T; DOF],
    /// The handpiece command.
    pub handpiece: Handpiece<T>,
    /// The workflow state after the tick.
    pub state: State,
    /// The active faults.
    pub faults: Faults,
    /// Telemetry.
    pub telemetry: Telemetry<T>,
}

/// The control tick (module docs).
///
/// ```
/// use endoctl::ft::{GravityModel, Wrench};
/// use endoctl::nalgebra::{Isometry3, Vector3};
/// use endoctl::ptm::Geometry;
/// use endoctl::workflow::State;
/// use endoctl::{Controller, ControllerConfig, Frames, Inputs, Instant, Sample, WrenchSample};
/// let frames = Frames {
///     base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
///     file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
///     sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
/// };
/// let gravity = GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros())?;
/// let geometry = Geometry::<f64>::posterior();
/// let mut c = Controller::new(ControllerConfig::new(20.0, frames, geometry, gravity)).unwrap();
/// let at = Instant::from_micros(2_000);
/// let inputs = Inputs {
///     strings: Some(Sample { value: geometry.string_lengths(&geometry.nominal_pose()), at }),
///     wrench: Some(WrenchSample { raw: Wrench::zero(), at, saturated: false, fault: false }),
///     joints: Some(Sample { value: [0.0, 0.3, -0.4, 0.2, 0.8, 0.1], at }),
///     robot_fault: false,
///     event: None,
///     estop: true,
/// };
/// let tick = c.step(at, &inputs);
/// assert_eq!(tick.state, State::Halted);
/// assert!(tick.joint_velocities_rad_s.iter().all(|x| *x == 0.0) && !tick.handpiece.enabled);
/// # Ok::<(), endoctl::ft::GravityError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Controller<T: Real> {
    config: ControllerConfig<T>,
    tracker: Tracker<T>,
    hybrid: Hybrid<T>,
    hrc: Hybrid<T>,
    workflow: Workflow<T>,
    mapper: TwistMapper<T>,
    file_in_sensor: Isometry3<T>,
    overrun_limit: Duration,
    last_good: Option<Instant>,
    timing_faults: u32,
    hold_since: Option<Instant>,
    ptm_rejects: u32,
    last_obs: Observation<T>,
    last_wrench: Wrench<T>,
    /// Time and position of the patient anchor in {G} at the last valid pose (speed filter).
    speed: SpeedEstimator<T>,
    state: State,
    /// ᴮT_F and its inverse (depth, alignment, tilt).
    file_in_base: Isometry3<T>,
    base_in_file: Isometry3<T>,
    following: FollowingMonitor<T>,
    /// The last command sent and when (F11).
    last_command: Option<(Instant, [T; DOF])>,
    /// The previous tick was a Hold.
    held: bool,
    tilt: T,
}

/// Why a tick holds (picks the halting event when the hold times out).
#[derive(Clone, Copy, Default)]
struct HoldCause {
    joints: bool,
    timing: bool,
    singular: bool,
    sensor: bool,
}

impl HoldCause {
    fn any(self) -> bool {
        self.joints || self.timing || self.singular || self.sensor
    }

    fn event(self) -> Event {
        if self.joints {
            Event::RobotFault
        } else if self.timing {
            Event::Overrun
        } else if self.singular {
            Event::WorkspaceExceeded
        } else {
            Event::SensorFault
        }
    }
}

/// Finite and not subnormal (F2).
fn usable<'a, T: Real>(xs: impl IntoIterator<Item = &'a T>) -> bool {
    // The smallest normal number of T (f32 or f64).
    let min_normal: T = if T::default_epsilon() > lit(1e-10) {
        lit(f64::from(f32::MIN_POSITIVE))
    } else {
        lit(f64::MIN_POSITIVE)
    };
    xs.into_iter()
        .all(|x| x.is_finite() && (*x == T::zero() || x.abs() >= min_normal))
}

fn pose_finite<T: Real>(p: &Isometry3<T>) -> bool {
    all_finite(p.translation.vector.iter()) && all_finite(p.rotation.coords.iter())
}

/// A sample is fresh when it is not from the future and not older than `max_age`.
fn fresh(at: Instant, now: Instant, max_age: Duration) -> bool {
    now.checked_duration_since(at)
        .is_some_and(|age| age <= max_age)
}

impl<T: Real> Controller<T> {
    /// Validates the whole configuration (F14) and builds every block.
    pub fn new(config: ControllerConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut hybrid_params = config.hybrid;
        hybrid_params.file_in_base = config.frames.file_in_base();
        let hybrid = Hybrid::new(hybrid_params).map_err(ConfigError::Control)?;
        let mut hrc_params = hybrid_params;
        hrc_params.variant = Variant::AdmittanceOnly;
        let hrc = Hybrid::new(hrc_params).map_err(ConfigError::Control)?;
        let mut mapper_config = config.mapper;
        mapper_config.flange_to_file = config.frames.file_in_flange;
        let mapper = TwistMapper::new(&mapper_config).map_err(ConfigError::Kinematics)?;
        let workflow = Workflow::new(config.workflow).map_err(ConfigError::Workflow)?;
        let tracker = Tracker::try_new(
            config.geometry,
            config.tracker,
            config.geometry.nominal_pose(),
        )
        .map_err(ConfigError::Ptm)?;
        let overrun_limit = config
            .period
            .checked_mul(u64::from(config.overrun_factor))
            .ok_or(ConfigError::Invalid {
                field: "overrun_factor",
            })?;
        let mut last_obs = Observation::new(T::zero(), T::zero(), T::zero());
        last_obs.tracking_valid = false;
        Ok(Self {
            tracker,
            hybrid,
            hrc,
            workflow,
            mapper,
            file_in_sensor: config.frames.sensor_in_file,
            overrun_limit,
            last_good: None,
            timing_faults: 0,
            hold_since: None,
            ptm_rejects: 0,
            last_obs,
            last_wrench: Wrench::zero(),
            speed: SpeedEstimator::new(
                SpeedEstimator::<T>::samples_for(config.speed_window, config.period),
                config.speed_filter_alpha,
            )
            .ok_or(ConfigError::Invalid {
                field: "speed_window",
            })?,
            state: State::Idle,
            file_in_base: config.frames.file_in_base(),
            base_in_file: config.frames.file_in_base().inverse(),
            following: FollowingMonitor::new(config.following),
            last_command: None,
            held: false,
            tilt: T::zero(),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }

    /// The workflow (state, audit ring).
    pub fn workflow(&self) -> &Workflow<T> {
        &self.workflow
    }

    /// The PTM tracker (registration, last estimate).
    pub fn tracker(&self) -> &Tracker<T> {
        &self.tracker
    }

    /// The workflow state.
    pub fn state(&self) -> State {
        self.workflow.state()
    }

    /// The depth −e_z and alignment error √(e_x² + e_y²) (mm) of a PTM pose `p_s` against the
    /// registered `p_d` (module docs).
    pub fn depth_and_alignment(&self, p_s: &Isometry3<T>, p_d: &Isometry3<T>) -> (T, T) {
        let (depth, align, _) = self.depth_alignment_tilt(p_s, p_d);
        (depth, align)
    }

    /// Depth (mm), alignment error (mm) and tilt of the file axis (rad) of `p_s` against `p_d`
    /// (module docs; the tilt as [`Envelope::tilt_rad`]).
    pub fn depth_alignment_tilt(&self, p_s: &Isometry3<T>, p_d: &Isometry3<T>) -> (T, T, T) {
        // M = ᶠT_B p_s p_d⁻¹ ᴮT_F (the translation equals the hybrid's pose error's).
        let m = self.base_in_file * p_s * p_d.inverse() * self.file_in_base;
        let t = m.translation.vector;
        (
            -t.z,
            (t.x * t.x + t.y * t.y).sqrt(),
            Envelope::tilt_rad(&m.rotation),
        )
    }

    /// The filters restart on every state change; the admittance offset (the position target,
    /// e.g. the depth reached) is kept between automated states and cleared otherwise (module
    /// docs).
    fn on_state_change(&mut self, to: State) {
        if self.state.is_automated() && to.is_automated() {
            self.hybrid.reset_filters();
        } else {
            self.hybrid.reset();
        }
        self.hrc.reset();
        self.state = to;
    }

    /// One control tick (module docs). Infallible, bounded, allocation-free.
    pub fn step(&mut self, now: Instant, inputs: &Inputs<T>) -> Tick<T> {
        let mut faults = Faults::NONE;
        let mut cause = HoldCause::default();
        let state = self.workflow.state();
        let automated = state.is_automated();

        // 1. Time (F9).
        let mut wf_now = now;
        match self.last_good {
            None => self.last_good = Some(now),
            Some(prev) => match now.checked_duration_since(prev) {
                Some(dt) if dt.as_micros() > 0 && dt <= self.overrun_limit => {
                    self.timing_faults = 0;
                    self.last_good = Some(now);
                }
                Some(dt) if dt.as_micros() > 0 => {
                    // Overrun: the time is valid, but nothing integrates this tick.
                    cause.timing = true;
                    self.last_good = Some(now);
                }
                _ => {
                    // dt = 0 or backwards: keep the previous good time.
                    cause.timing = true;
                    wf_now = prev;
                }
            },
        }
        let mut fault_event = None;
        if cause.timing {
            faults.insert(Fault::F9);
            self.timing_faults = self.timing_faults.saturating_add(1);
            if self.timing_faults >= 2 {
                fault_event = Some(Event::Overrun);
            }
        }
        let fresh_now = wf_now;

        // 2–5. Inputs.
        let joints = match inputs.joints {
            Some(s) if fresh(s.at, fresh_now, self.config.max_age_joints) => {
                if usable(s.value.iter()) {
                    Some(s.value)
                } else {
                    faults.insert(Fault::F2);
                    None
                }
            }
            _ => None,
        };
        if joints.is_none() {
            faults.insert(Fault::F1);
            cause.joints = true;
        }
        if let Some(q) = joints.as_ref()
            && let Err(KinematicsError::JointLimit { .. }) = self.mapper.check_joints(q)
        {
            faults.insert(Fault::F12);
            fault_event = Some(Event::WorkspaceExceeded);
        }
        // F11: the measured joints against the integral of what was commanded.
        match (joints.as_ref(), self.last_command) {
            (Some(q), Some((at, qd))) if state != State::Halted && !cause.timing => {
                let dt = fresh_now.saturating_duration_since(at).as_secs_real::<T>();
                if self.following.check(q, &qd, dt).is_err() {
                    faults.insert(Fault::F11);
                    fault_event = Some(Event::FollowingError);
                }
            }
            (Some(q), _) => {
                self.following.reanchor();
                let _ = self.following.check(q, &[T::zero(); DOF], T::zero());
            }
            (None, _) => self.following.reanchor(),
        }
        // The arm's chain once per tick: the flange pose here, the Jacobian solve below.
        let chain = joints.as_ref().map(|q| self.mapper.chain(q));
        let flange = chain.as_ref().map(Chain::flange_pose);
        if inputs.robot_fault {
            faults.insert(Fault::F10);
            fault_event = Some(Event::RobotFault);
        }

        // F/T: status, age, finiteness, compensation, {S} → {F}.
        let mut wrench = None;
        match inputs.wrench {
            Some(w) if w.saturated || w.fault => {
                faults.insert(Fault::F6);
                fault_event = Some(Event::SensorFault);
            }
            Some(w) if fresh(w.at, fresh_now, self.config.max_age_wrench) => {
                if !(usable(w.raw.force.iter()) && usable(w.raw.torque.iter())) {
                    faults.insert(Fault::F2);
                } else if let Some(g_r) = flange.as_ref() {
                    let r_gs = g_r.rotation
                        * self.config.frames.file_in_flange.rotation
                        * self.file_in_sensor.rotation;
                    match self.config.gravity.compensate_oriented(
                        &w.raw,
                        &r_gs,
                        &self.config.gravity_base,
                    ) {
                        Ok(ext) => {
                            let in_f = ext.to_frame(&self.file_in_sensor);
                            if in_f.is_finite() {
                                wrench = Some(in_f);
                            } else {
                                faults.insert(Fault::F2);
                            }
                        }
                        Err(_) => faults.insert(Fault::F2),
                    }
                }
            }
            _ => faults.insert(Fault::F1),
        }
        if wrench.is_none() {
            cause.sensor = true;
        }

        // PTM.
        let mut event = inputs.event;
        let mut pose = None;
        let mut ptm_fault_now = false;
        let strings = match inputs.strings {
            Some(s) if fresh(s.at, fresh_now, self.config.max_age_strings) => Some(s.value),
            _ => None,
        };
        match strings {
            Some(l) => {
                let registering = event == Some(Event::Register) && state == State::Idle;
                let result = if registering {
                    self.tracker.register(&l)
                } else {
                    self.tracker.update(&l)
                };
                match result {
                    Ok(est) => {
                        pose = Some(est.pose);
                        self.ptm_rejects = 0;
                    }
                    Err(e) => {
                        if registering {
                            event = None;
                        }
                        self.ptm_rejects = self.ptm_rejects.saturating_add(1);
                        match e {
                            PtmError::NonFiniteLength { .. } => faults.insert(Fault::F2),
                            PtmError::OutOfSensorRange { .. } | PtmError::StrokeExceeded { .. } => {
                                faults.insert(Fault::F3);
                            }
                            PtmError::IllConditioned { .. } | PtmError::Jump { .. } => {
                                faults.insert(Fault::F4);
                                if matches!(e, PtmError::IllConditioned { .. }) {
                                    ptm_fault_now = true;
                                }
                            }
                            _ => faults.insert(Fault::F5),
                        }
                    }
                }
            }
            None => {
                if event == Some(Event::Register) && state == State::Idle {
                    // No fresh strings to register: the event is dropped.
                    faults.insert(Fault::F1);
                    event = None;
                }
                if automated {
                    faults.insert(Fault::F1);
                }
            }
        }
        if automated {
            if pose.is_none() {
                cause.sensor = true;
            }
            if ptm_fault_now || self.ptm_rejects >= self.config.ptm_reject_limit {
                if fault_event.is_none() {
                    fault_event = Some(Event::PtmFault);
                }
                self.ptm_rejects = 0;
            }
        }

        // Observation of this tick (the last valid one on a Hold tick).
        let registered = self.tracker.registered_pose().copied();
        let mut obs = self.last_obs;
        if let Some(w) = wrench {
            let lateral = w.lateral_force();
            obs.force_z_n = w.force.z;
            obs.torque_z_nmm = w.torque.z;
            obs.lateral_force_n = lateral;
            obs.wrench_valid = true;
            self.last_wrench = w;
        }
        match (pose, registered) {
            (Some(p_s), Some(p_d)) => {
                let (depth, align, tilt) = self.depth_alignment_tilt(&p_s, &p_d);
                obs.depth_mm = depth;
                obs.tracking_error_mm = align;
                self.tilt = tilt;
                // S1 (F12): outside the envelope during the automated procedure → Halt.
                if automated && self.config.envelope.check(depth, align, tilt).is_err() {
                    faults.insert(Fault::F12);
                    if fault_event.is_none() {
                        fault_event = Some(Event::WorkspaceExceeded);
                    }
                }
                // The anchor (patient) position in the robot base {G}: ᴳT_R ᴿT_B p_s.
                let p_g = flange.map(|g_r| {
                    (g_r * self.config.frames.base_in_flange * p_s)
                        .translation
                        .vector
                });
                match p_g {
                    Some(p) => {
                        self.speed.update(fresh_now, &p);
                    }
                    None => self.speed.reset(),
                }
                obs.patient_speed_mm_s = self.speed.speed();
                obs.tracking_valid = true;
            }
            (None, _) if automated => {
                // Hold (or PtmFault) this tick: keep the last tracking values, never a jump to
                // "tracking lost" on one missing sample.
                self.speed.reset();
            }
            _ => {
                obs.tracking_valid = false;
                if pose.is_none() {
                    self.speed.reset();
                }
            }
        }

        // Hold bookkeeping (F1/F9 and the singularity guard are added below).
        let mut hold = cause.any();
        if hold && state != State::Halted {
            let since = *self.hold_since.get_or_insert(fresh_now);
            if fresh_now.saturating_duration_since(since) > self.config.hold_time
                && fault_event.is_none()
            {
                fault_event = Some(cause.event());
            }
        }
        // Fresh fields replace the old ones, stale ones keep their last valid value: a fresh
        // wrench is checked against S2 even while the strings are stale, and vice versa.
        self.last_obs = obs;
        let obs_used = obs;

        // Event priority: e-stop or Stop, controller faults, operator event.
        let wf_event = if inputs.estop || event == Some(Event::Stop) {
            Some(Event::Stop)
        } else {
            fault_event.or(event)
        };
        let mut out = self.workflow.step(wf_now, &obs_used, wf_event);
        if out.ignored.is_some() {
            faults.insert(Fault::F13);
        }
        if out.state != self.state {
            self.on_state_change(out.state);
        }
        if out.state == State::Halted && wf_event == Some(Event::Reset) {
            self.timing_faults = 0;
        }

        // Motion. The first good tick after a Hold starts the filters afresh (module docs).
        if self.held && !hold {
            self.hybrid.reset_filters();
            self.hrc.reset_filters();
        }
        let mut qd = [T::zero(); DOF];
        let mut deflection = None;
        let mut broken = false;
        if out.allow_motion
            && !hold
            && let (Some(chain), Some(w)) = (chain.as_ref(), wrench.as_ref())
        {
            {
                let zero = Wrench::zero();
                let (block, desired) = match out.mode {
                    Mode::Hybrid => (&mut self.hybrid, &out.desired_wrench),
                    _ => (&mut self.hrc, &zero),
                };
                let input = HybridInput {
                    pose: pose.as_ref(),
                    registered: registered.as_ref(),
                    wrench: w,
                    desired,
                    file: &self.config.file,
                };
                match block.step(&input) {
                    Ok(h) => {
                        deflection = h.deflection;
                        // A zero twist is zero joint velocity at any configuration (no
                        // singularity hold for a robot that is not asked to move).
                        let still = h.command.iter().all(|x| *x == T::zero());
                        if !still {
                            match self.mapper.joint_velocities_on(chain, &h.command) {
                                Ok(j) => qd = j.qd_rad_s,
                                Err(KinematicsError::NearSingular { .. }) => {
                                    faults.insert(Fault::F12);
                                    hold = true;
                                    let since = *self.hold_since.get_or_insert(fresh_now);
                                    if fresh_now.saturating_duration_since(since)
                                        > self.config.hold_time
                                    {
                                        out = self.workflow.step(
                                            wf_now,
                                            &obs_used,
                                            Some(Event::WorkspaceExceeded),
                                        );
                                    }
                                }
                                Err(_) => broken = true,
                            }
                        }
                    }
                    Err(_) => broken = true,
                }
            }
        }

        // Final check: finite and within the joint-speed limits.
        let limits = self.mapper.speed_limits_rad_s();
        let bad = qd
            .iter()
            .zip(limits.iter())
            .any(|(x, l)| !(x.is_finite() && x.abs() <= *l));
        if broken || bad {
            faults.insert(Fault::F2);
            let mut nan = obs_used;
            nan.depth_mm = lit(f64::NAN);
            out = self.workflow.step(wf_now, &nan, None);
        }
        if broken || bad || hold || !out.allow_motion {
            qd = [T::zero(); DOF];
        }
        if out.state != self.state {
            self.on_state_change(out.state);
        }
        if !hold {
            self.hold_since = None;
        }
        self.held = hold;
        self.last_command = Some((fresh_now, qd));
        let handpiece = if out.allow_motion {
            out.handpiece
        } else {
            Handpiece::off()
        };
        match out.fault {
            Some(
                Reason::LateralForceLimit
                | Reason::AxialTorqueLimit
                | Reason::SustainedLateralForce
                | Reason::SustainedAxialTorque,
            ) => {
                faults.insert(Fault::F7);
            }
            Some(Reason::PatientSpeed | Reason::TrackingError) => faults.insert(Fault::F8),
            Some(Reason::NonFiniteObservation) => faults.insert(Fault::F2),
            Some(Reason::InvalidWrench | Reason::SensorFault) => {}
            _ => {}
        }
        if out.state == State::Disengage
            && self
                .config
                .workflow
                .working_length_mm
                .is_some_and(|wl| obs_used.depth_mm >= wl)
        {
            faults.insert(Fault::F12);
        }
        Tick {
            joint_velocities_rad_s: qd,
            handpiece,
            state: out.state,
            faults,
            telemetry: Telemetry {
                pose,
                alignment_error_mm: obs_used.tracking_error_mm,
                depth_mm: obs_used.depth_mm,
                tilt_rad: self.tilt,
                patient_speed_mm_s: self.speed.speed(),
                force_setpoint: out.desired_wrench,
                wrench: self.last_wrench,
                deflection,
                hold,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames() -> Frames<f64> {
        Frames {
            base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
            file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
            sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
        }
    }

    fn config() -> ControllerConfig<f64> {
        let g =
            GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()).unwrap();
        ControllerConfig::new(20.0, frames(), Geometry::posterior(), g)
    }

    // F12: depth definition.
    #[test]
    fn depth_grows_when_the_patient_moves_toward_the_file() {
        let c = Controller::new(config()).unwrap();
        let b_f = frames().file_in_base();
        let p_d = Geometry::<f64>::posterior().nominal_pose();
        let d = 1.5;
        // The patient moves by −d along z of {F}.
        let p_s = b_f * Isometry3::translation(0.0, 0.0, -d) * b_f.inverse() * p_d;
        let (depth, align) = c.depth_and_alignment(&p_s, &p_d);
        assert!((depth - d).abs() < 1e-9, "{depth}");
        assert!(align < 1e-9);
        // Pushing the file by d along +z of {F} into a still patient: {F} moves to F·Trans(+d),
        // so ᴮT_A becomes (ᴮT_F Trans(d) ᶠT_B)⁻¹ p_d.
        let p_s = (b_f * Isometry3::translation(0.0, 0.0, d) * b_f.inverse()).inverse() * p_d;
        let (depth, _) = c.depth_and_alignment(&p_s, &p_d);
        assert!((depth - d).abs() < 1e-9, "{depth}");
        // A lateral move is an alignment error, not depth.
        let p_s = b_f * Isometry3::translation(0.3, 0.4, 0.0) * b_f.inverse() * p_d;
        let (depth, align) = c.depth_and_alignment(&p_s, &p_d);
        assert!(depth.abs() < 1e-9 && (align - 0.5).abs() < 1e-9);
    }

    // F14
    #[test]
    fn config_validation_refuses_bad_values() {
        assert!(Controller::new(config()).is_ok());
        let mut c = config();
        c.period = Duration::ZERO;
        assert!(matches!(
            Controller::new(c),
            Err(ConfigError::ZeroPeriod { .. })
        ));
        let mut c = config();
        c.hold_time = Duration::from_micros(100);
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.overrun_factor = 1;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.frames.file_in_flange.translation.vector.x = f64::NAN;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.period = Duration::from_millis(1); // 1 kHz but the hybrid runs at 500 Hz
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.workflow.working_length_mm = None;
        assert!(matches!(Controller::new(c), Err(ConfigError::Workflow(_))));
        let mut c = config();
        c.tracker.tolerance = f64::NAN;
        assert!(matches!(Controller::new(c), Err(ConfigError::Ptm(_))));
        let mut c = config();
        c.speed_filter_alpha = 0.0;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.envelope.tilt_max_rad = 0.0;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "envelope.tilt_max_rad"
            })
        );
        let mut c = config();
        c.envelope.depth_max_mm = 19.0; // the working length is 20 mm
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.following.tolerance_rad = -1.0;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "following.tolerance_rad"
            })
        );
        let mut c = config();
        c.workflow.sustained_samples = 0;
        assert!(matches!(Controller::new(c), Err(ConfigError::Workflow(_))));
        let mut c = config();
        c.mapper.speed_fraction = f64::NAN;
        assert!(matches!(
            Controller::new(c),
            Err(ConfigError::Kinematics(_))
        ));
    }
}
