//! PTM design tools (host only): anchor optimization (Eqs. 7–11), Monte Carlo error analysis
//! (Fig. 6), workspace and dexterity (Fig. 7a) and string interference (Fig. 7b), for a lab that
//! builds its own PTM for another tooth or another handpiece. It owns the design model, the
//! candidate and pose sets and the reports; it uses the core's `ptm` kinematics, std, rayon,
//! indicatif and the seeded streams of [`Noise`](crate::host::rng::Noise).
//!
//! Everything here is `f64`, host-only and parallel across cores (rayon); long runs can draw a
//! progress bar on stderr (indicatif). The core kinematics ([`Geometry`](crate::ptm::Geometry),
//! [`Solver`](crate::ptm::Solver)) are reused; the search has its own fast per-pose kernel
//! ([`evaluate`]).
//!
//! # Frames and placement
//! Poses are generated where the requirement is stated: the file tip relative to the canal.
//! - {T}: the tool-tip frame, fixed in {B}: origin at the file tip, +z along the file toward the
//!   tip, [`Placement::tip_in_base`] = ᴮT_T. (The controller's {F} sits at the top of the fluted
//!   part with the same axes, so ᴮT_T = ᴮT_F · Trans(0, 0, fluted length).)
//! - {P}: the canal frame, fixed in {A}: origin at the canal entrance, +z into the canal,
//!   [`Placement::canal_in_anchor`] = ᴬT_P.
//!
//! A sample of the required workspace is a tip pose in the canal, ᴾT_T = Trans(x, y, z) ·
//! R(roll, pitch) with R = R_y(pitch) R_x(roll) (nalgebra's `from_euler_angles(roll, pitch, 0)`),
//! and the PTM then sees ᴮT_A = ᴮT_T · (ᴾT_T)⁻¹ · (ᴬT_P)⁻¹. The default placement
//! ([`Placement::table_i`]) puts the tip at (−10, 0, 0) mm in {B} with the file along −x of {B},
//! and the canal entrance 14 mm in front of the anchor plane (x = +14 mm in {A}) with the canal
//! along −x of {A}: with the tip at the middle of the 28 mm cylinder and no tilt, ᴮT_A is exactly
//! [`Geometry::nominal_pose`](crate::ptm::Geometry::nominal_pose), so the design tools sample the same
//! workspace that the tracker's tests use (the cylinder along x of {B}, centred on the nominal
//! pose), now with roll and pitch about the file tip. The registered string lengths l₀ (stroke
//! reference) are those of that middle pose.
//!
//! # Condition number and its mm/rad scaling
//! cond(J_l) is the 1-norm condition number ‖J_s‖₁‖J_s⁻¹‖₁ of the Jacobian with its rotation
//! columns divided by the lever L = 19 mm (the anchor radius r of Eq. 4, which is the RMS anchor
//! radius of every candidate): exactly the quantity the tracker's F4 test uses
//! ([`kinematics::condition_number_1`](crate::ptm::kinematics::condition_number_1)), so "cond > 1000"
//! means the same in design and in operation. The 2-norm value by SVD is available as a slower
//! alternative ([`ConditionMeasure::TwoNormSvd`]); for a 6 × 6 matrix the two lie within a factor
//! of 6 of each other.

pub mod candidates;
pub mod evaluate;
pub mod interference;
pub mod monte_carlo;
pub mod poses;
mod progress;
pub mod search;
pub mod workspace;

use core::fmt;

use crate::ptm::PtmError;

pub use candidates::{Candidate, CandidateSpec, CosineSign};
pub use evaluate::{ConditionMeasure, DesignModel, Handpiece, PAIRS, Pair, PoseEval};
pub use interference::{InterferenceReport, TrajectorySpec, interference};
pub use monte_carlo::{MonteCarloReport, MonteCarloSpec, monte_carlo};
pub use poses::{Placement, PoseSet, PoseSetSpec};
pub use search::{
    CandidateOutcome, CandidateResult, Limits, LossWeights, Rule, SearchConfig, SearchReport,
    evaluate_candidate, search,
};
pub use workspace::{WorkspaceReport, WorkspaceSpec, workspace};

/// Why a design-tool input was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum DesignError {
    /// A parameter is non-finite or out of its domain; `field` names it.
    InvalidParameter {
        /// The offending field, e.g. `"PoseSetSpec::position_step_mm"`.
        field: &'static str,
    },
    /// A candidate's anchors (or the base points) do not form a valid [`Geometry`](crate::ptm::Geometry).
    Geometry(PtmError),
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { field } => write!(f, "invalid design parameter {field}"),
            Self::Geometry(e) => write!(f, "invalid PTM geometry: {e}"),
        }
    }
}

impl core::error::Error for DesignError {}

impl From<PtmError> for DesignError {
    fn from(e: PtmError) -> Self {
        Self::Geometry(e)
    }
}

/// Refuses a non-finite or non-positive value.
pub(crate) fn positive(x: f64, field: &'static str) -> Result<(), DesignError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(DesignError::InvalidParameter { field })
    }
}

/// Refuses a non-finite or negative value.
pub(crate) fn non_negative(x: f64, field: &'static str) -> Result<(), DesignError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(DesignError::InvalidParameter { field })
    }
}
