//! [`Controller`]: the one infallible call per control tick that composes the blocks (PTM
//! tracker, F/T conditioning, workflow, hybrid controller, Eq. 1 twist mapping) and answers the
//! tick faults F1–F13 of docs/faults.md (F14, a bad configuration, is refused by
//! [`Controller::new`]; F15 is a build-time property). It owns the tick's order and the
//! mapping from every block's result to a [`Fault`]; it uses every core block below it (ptm, ft,
//! deflection, meca500, control, workflow) and nothing above (no I/O, no allocation).
//!
//! One idea per file: [`config`](ControllerConfig) (configuration and its validation),
//! inputs and outputs ([`Inputs`], [`Tick`]), [`Fault`]/[`Faults`] with the table from block
//! errors and workflow reasons to faults, the Hold timer, and the tick itself
//! ([`Controller::step`]: clock → sense → estimate → decide → act); the S1 [`Envelope`], the
//! F11 [`FollowingMonitor`] and the F8 [`SpeedEstimator`] are blocks of their own.
//!
//! # Frame chain
//! - {G}: robot base. {R}: Meca500 flange, ᴳT_R = [`flange_pose`](crate::meca500::flange_pose)`(q)`.
//! - {B}: PTM base, fixed to the flange: ᴿT_B = [`Frames::base_in_flange`].
//! - {F}: file frame (TCP; origin at the top of the fluted part, +z along the file toward the
//!   tip): ᴿT_F = [`Frames::file_in_flange`]. Hence ᴮT_F = (ᴿT_B)⁻¹ ᴿT_F, which the constructor
//!   writes into [`crate::control::HybridConfig::file_in_base`]; ᴿT_F is written into
//!   [`TwistMapperConfig::flange_to_file`](crate::meca500::TwistMapperConfig::flange_to_file) (both fields given by the caller are overwritten, so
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
//! valid PTM samples ([`ControllerConfig::speed_window`], 80 ms) and smoothed by
//! v ← v + α (m − v), m the median of the last three window speeds
//! ([`ControllerConfig::speed_filter_alpha`]) — a [`SpeedEstimator`]: the robot base is fixed to
//! the ground, so the robot's own motion does not count as patient motion, the window keeps the
//! PTM's noise from reading as speed (a single-sample difference read 10 mm/s for a still patient
//! at the sensor's noise), and the median keeps an isolated glitch from reading as speed. A PTM
//! sample refused or missing in the automated states never enters the window and leaves it as it
//! was (the next good sample is differenced over the true time span); outside them a lost sample
//! restarts the window.
//!
//! # Tick order ([`Controller::step`])
//! The phases: **clock** (item 1), **sense** (items 2–6: robot, F/T, PTM), **estimate** (the
//! observation of item 7), **decide** (the Hold timer, the event priority and the one
//! [`Workflow::step`] of the tick), **act** (items 8–9).
//!
//! 1. **Time (F9).** dt = now − previous good tick. dt = 0, a clock that went backwards, or
//!    dt > k × period: Hold this tick (nothing integrates); two such ticks in a row → Halt
//!    ([`Event::Overrun`]). A backwards clock is not taken as the new time: the workflow sees the
//!    previous good time, so one bad reading is a Hold, not the workflow's clock-fault halt.
//! 2. **Input ages and finiteness (F1, F2).** A sample that is missing, older than its max age,
//!    dated in the future, or holds a non-finite or subnormal value is rejected (F2 in the wrench
//!    or the joints counts as F1; in the strings it is a PTM rejection, item 3). The joints
//!    and the wrench are needed in every moving state; the strings only in the automated states
//!    (in Idle and Troubleshooting the PTM loop is off and the strings may not be attached yet).
//!    A needed sample rejected → Hold; a Hold lasting longer than the hold time → Halt (stale
//!    joints: [`Event::RobotFault`]; bad timing: [`Event::Overrun`]; singular arm:
//!    [`Event::WorkspaceExceeded`]; otherwise [`Event::SensorFault`]).
//! 3. **PTM (F2–F5).** [`Tracker::update_at`] on fresh strings with their sample time (the F3
//!    rate-of-change check; [`Tracker::register_at`] on [`Event::Register`] in Idle; a failed
//!    registration drops the event). An error rejects the sample (Hold in the automated states);
//!    an ill-conditioned solution (loose or snagged string, F4) or
//!    [`ControllerConfig::ptm_reject_limit`] rejections in a row during the automated procedure
//!    send [`Event::PtmFault`] → Troubleshooting (HRC), always within the hold time.
//! 4. **F/T (F6).** Status saturation or fault, or a finite raw component beyond
//!    [`ControllerConfig::max_plausible_force_n`] / [`ControllerConfig::max_plausible_torque_nmm`]
//!    → [`Event::SensorFault`] → Halt with a zero command, in every state.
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
//!    **approach limiter** (F12, [`ApproachLimiter`], [`ControllerConfig::approach`]) acts in
//!    Insertion and Cleaning & Shaping: it caps the rate at which the hybrid's position target
//!    advances into the canal, ṗ_adm,z, by the remaining distance to the working length and,
//!    after a Reverse until the file is back there, to the deepest depth reached before it
//!    ([`Hybrid::step_limited`]). It limits the target, not the PD's output, so that following
//!    the patient (the PD on the pose error) keeps its full speed: capping the whole command let
//!    the depth fall by 0.35 mm while the patient moved away at 2.2 mm/s. The file lags the
//!    target by v_cap / k_p, so it reaches the working length at the creep speed with a lead of
//!    about 0.1 mm and nothing wound up behind it. The
//!    {F} twist goes through [`TwistMapper::joint_velocities`](crate::meca500::TwistMapper::joint_velocities) (Eq. 1 with the TCP offset, the
//!    singularity guard and the joint-speed scaling). A near-singular arm → Hold.
//! 9. **Final check.** Any non-finite or over-limit joint velocity, or a failing block, zeroes the
//!    command and halts the workflow in the same tick through [`Workflow::fault`] with
//!    [`Reason::InvalidCommand`] (F2); a near-singular Hold that outlasts the hold time halts
//!    the same way with [`Reason::WorkspaceExceeded`]. The workflow is stepped once per tick.
//!
//! # Faults of a tick
//! [`Tick::faults`] holds what this tick detected, plus the workflow's latched fault while it is
//! Halted or in Troubleshooting (the reason's fault by [`Fault::of_reason`]: F7 for the S2
//! limits, F6 for a sensor fault, F10 for a robot fault, …; an operator's Stop is not a fault),
//! plus F12 while disengaging at or beyond the working length.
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

mod approach;
mod config;
mod envelope;
mod error;
mod fault;
mod following;
mod ft_input;
mod hold;
mod io;
mod speed;
mod tick;

pub use approach::{ApproachConfig, ApproachLimiter};
pub use config::{ControllerConfig, Frames};
pub use envelope::{Envelope, EnvelopeAxis, EnvelopeViolation};
pub use error::ConfigError;
pub use fault::{FAULTS, Fault, Faults};
pub use following::{FollowingConfig, FollowingError, FollowingMonitor};
pub use io::{Inputs, Sample, Telemetry, Tick, WrenchSample};
pub use speed::{SPEED_WINDOW_CAPACITY, SpeedEstimator};
pub use tick::Controller;

// Intra-doc links of the module docs.
#[cfg(doc)]
use crate::{
    control::{Hybrid, Variant},
    ft::Wrench,
    ptm::Tracker,
    workflow::{Event, Observation, Reason, Workflow},
};
