//! What one tick takes and gives: the timestamped samples and operator input of [`Inputs`], and
//! the command, state, faults and telemetry of [`Tick`]. Plain data, no logic; it uses the
//! vocabulary of the blocks below (ft, ptm, meca500, deflection, workflow) and the controller's
//! [`Faults`].
//!
//! Time: every sample carries `at`, the instant it was sampled, on the same clock as the `now`
//! passed to [`Controller::step`](super::Controller::step) (docs/frames-and-units.md). A sample
//! is used when `now − at` is within its configured max age and `at` is not after `now`.

use nalgebra::Isometry3;

use super::fault::Faults;
use crate::deflection::Deflection;
use crate::ft::Wrench;
use crate::meca500::DOF;
use crate::num::Real;
use crate::ptm::STRINGS;
use crate::time::Instant;
use crate::workflow::{Event, Handpiece, State};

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
