//! The PTM's error type: one `Copy` variant per way a geometry or a sample can be refused.

use core::fmt;

/// Which point set of a [`Geometry`](super::Geometry) a geometry error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PointSet {
    /// The anchor points a_i in the anchor frame {A}.
    Anchors,
    /// The base points b_i in the base frame {B}.
    Bases,
}

/// Why the PTM refused a geometry, a configuration or a sample.
///
/// String indices are 0-based (`string: 0` is the paper's s1). Numbers are carried as `f32`
/// whatever the tracker's scalar: they are diagnostics, never control values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum PtmError {
    /// A geometry coordinate is NaN or infinite.
    NonFiniteGeometry {
        /// The point set holding the value.
        set: PointSet,
        /// Index of the point (0..=5).
        index: u8,
    },
    /// Two points of one set are closer than [`MIN_POINT_SEPARATION_MM`](super::MIN_POINT_SEPARATION_MM).
    CoincidentPoints {
        /// The point set.
        set: PointSet,
        /// First point index.
        first: u8,
        /// Second point index.
        second: u8,
        /// Their distance, mm.
        distance_mm: f32,
    },
    /// All points of a set lie on one line (within
    /// [`MIN_POINT_SEPARATION_MM`](super::MIN_POINT_SEPARATION_MM)): the pose is not observable.
    Collinear {
        /// The point set.
        set: PointSet,
        /// Largest distance of a point from the line through the two farthest points, mm.
        spread_mm: f32,
    },
    /// A configuration value is out of its domain (non-finite, non-positive, misordered).
    InvalidConfig {
        /// The field name of [`TrackerConfig`](super::TrackerConfig).
        field: &'static str,
    },
    /// A measured string length is NaN, infinite or subnormal (F2).
    NonFiniteLength {
        /// String index (0..=5).
        string: u8,
    },
    /// A string length lies outside the sensor's absolute range (F3).
    OutOfSensorRange {
        /// String index (0..=5).
        string: u8,
        /// The measured length, mm.
        length_mm: f32,
    },
    /// A string moved to or beyond its stroke end relative to the registered length (F3).
    StrokeExceeded {
        /// String index (0..=5).
        string: u8,
        /// Measured minus registered length, mm (positive: the string is pulled out).
        deviation_mm: f32,
        /// The allowed magnitude, mm.
        limit_mm: f32,
    },
    /// A string length changed faster than any plausible patient and robot motion since the
    /// last accepted sample ([`TrackerConfig::max_string_rate_mm_s`](super::TrackerConfig::max_string_rate_mm_s)):
    /// an implausible rate of change, e.g. a one-sample glitch too small for the jump check (F3).
    ImplausibleRate {
        /// String index (0..=5).
        string: u8,
        /// The string's rate of change, mm/s (infinite for a change in no time).
        rate_mm_s: f32,
        /// The configured limit, mm/s.
        limit_mm_s: f32,
    },
    /// cond(J_l) at the solution exceeds the limit: a loose string or a near-singular
    /// configuration (F4). `condition` is infinite for a singular Jacobian.
    IllConditioned {
        /// The estimated 1-norm condition number (mm/rad scaling in [`kinematics`](super::kinematics)).
        condition: f32,
        /// The configured limit.
        limit: f32,
    },
    /// Newton–Raphson used all its iterations without reaching the tolerance (F5).
    NotConverged {
        /// Iterations performed.
        iterations: u32,
        /// Euclidean norm of the length residual at the last iterate, mm.
        residual_mm: f32,
    },
    /// The iteration produced a non-finite iterate or a residual growing without bound (F5).
    Diverged {
        /// Iteration at which divergence was detected.
        iteration: u32,
        /// Residual norm at that iteration, mm (may be infinite).
        residual_mm: f32,
    },
    /// The solution lies farther from the previous estimate than the configured jump limit: a
    /// string that snapped to its end stop or snagged (F4).
    Jump {
        /// Distance between the origins of {A}, mm.
        translation_mm: f32,
        /// Rotation angle between the two orientations, degrees.
        rotation_deg: f32,
    },
}

impl fmt::Display for PtmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = |i: &u8| u16::from(*i) + 1;
        match self {
            Self::NonFiniteGeometry { set, index } => {
                write!(f, "non-finite coordinate in {set:?} point {index}")
            }
            Self::CoincidentPoints {
                set,
                first,
                second,
                distance_mm,
            } => write!(
                f,
                "{set:?} points {first} and {second} are {distance_mm} mm apart (coincident)"
            ),
            Self::Collinear { set, spread_mm } => {
                write!(f, "{set:?} points are collinear (spread {spread_mm} mm)")
            }
            Self::InvalidConfig { field } => write!(f, "invalid tracker configuration: {field}"),
            Self::NonFiniteLength { string } => {
                write!(f, "string s{} length is not finite", s(string))
            }
            Self::OutOfSensorRange { string, length_mm } => write!(
                f,
                "string s{} length {length_mm} mm outside the sensor range",
                s(string)
            ),
            Self::StrokeExceeded {
                string,
                deviation_mm,
                limit_mm,
            } => write!(
                f,
                "string s{} moved {deviation_mm} mm from its registered length (limit ±{limit_mm} mm)",
                s(string)
            ),
            Self::ImplausibleRate {
                string,
                rate_mm_s,
                limit_mm_s,
            } => write!(
                f,
                "string s{} changed at {rate_mm_s} mm/s (implausible, limit {limit_mm_s} mm/s)",
                s(string)
            ),
            Self::IllConditioned { condition, limit } => {
                write!(f, "PTM Jacobian condition number {condition} above {limit}")
            }
            Self::NotConverged {
                iterations,
                residual_mm,
            } => write!(
                f,
                "forward kinematics did not converge in {iterations} iterations (residual {residual_mm} mm)"
            ),
            Self::Diverged {
                iteration,
                residual_mm,
            } => write!(
                f,
                "forward kinematics diverged at iteration {iteration} (residual {residual_mm} mm)"
            ),
            Self::Jump {
                translation_mm,
                rotation_deg,
            } => write!(
                f,
                "pose jumped {translation_mm} mm / {rotation_deg} deg from the previous estimate"
            ),
        }
    }
}

impl core::error::Error for PtmError {}
