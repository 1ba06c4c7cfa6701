//! The Patient Tracking Module (PTM), layer 2: six string potentiometers between the PTM base {B}
//! on the robot flange and a bite-block anchor {A} on the patient's teeth give the pose of {A} in
//! {B}. This module owns the PTM's geometry, its kinematics (lengths of a pose, Jacobian,
//! conditioning), the forward-kinematics solver and the per-tick tracker with its typed refusals
//! ([`PtmError`], faults F2–F5); it uses only layer 1 (`num`, `time`, `linalg`) and nalgebra, and knows
//! nothing of the controller, the robot or the workflow.
//!
//! - [`Geometry`]: the anchor and base points (Table I presets) and the string lengths of a pose
//!   (inverse kinematics, Eq. 5).
//! - [`kinematics`]: the analytic Jacobian of the lengths and its conditioning.
//! - [`Solver`]: Newton–Raphson forward kinematics on the rotation group.
//! - [`Tracker`]: the per-tick block: validation, warm start, fault detection (F2–F5).
//! - `design` (std only): anchor optimization, Monte Carlo error analysis, workspace and
//!   interference (the paper's §4 analyses).
//! - [`calibration`]: identification of a built unit's points and reading model from robot poses.
//! - [`algorithm1`]: the paper's Algorithm 1 as published (finite differences over Euler angles),
//!   kept as a baseline and cross-check.
//!
//! ```
//! use endoctl::nalgebra::{Isometry3, Vector3, UnitQuaternion};
//! use endoctl::ptm::{Geometry, Tracker, TrackerConfig};
//!
//! let g = Geometry::<f64>::posterior();
//! let mut tracker = Tracker::new(g, TrackerConfig::default(), Isometry3::identity()).unwrap();
//! tracker.register(&g.string_lengths(&Isometry3::identity())).unwrap();
//! let moved = Isometry3::from_parts(
//!     Vector3::new(0.02, -0.01, 0.015).into(),
//!     UnitQuaternion::from_euler_angles(0.001, 0.0, -0.002),
//! );
//! let est = tracker.update(&g.string_lengths(&moved)).unwrap();
//! assert!((est.pose.translation.vector - moved.translation.vector).norm() < 1e-9);
//! ```

pub mod algorithm1;
pub mod calibration;
mod error;
mod geometry;
pub mod kinematics;
mod solver;
mod tracker;

pub use error::{PointSet, PtmError};
pub use geometry::{Geometry, MIN_POINT_SEPARATION_MM, STRINGS};
pub use solver::{
    CONDITION_CHECK_SOLVES, CONTRACTION, DIVERGENCE_FACTOR, MAX_ITERATIONS_LIMIT, MAX_STEP_MM,
    MAX_STEP_RAD, REFRESH_STAGES, REUSE_RADIUS_MM, SQUARED_FORM_BELOW_MM, STALL_LIMIT, Solution,
    Solver,
};
pub use tracker::{Estimate, Tracker, TrackerConfig};
