//! The calibration's error type: one `Copy` variant per way options, samples or a reading can be
//! refused.

use core::fmt;

use crate::ptm::PtmError;

/// Why [`calibrate`](super::calibrate), [`select_poses`](super::select_poses),
/// [`CalibrationOptions::validate`](super::CalibrationOptions::validate) or
/// [`Calibration::correct`](super::Calibration::correct) refused.
///
/// String indices are 0-based (`string: 0` is the paper's s1); sample indices are positions in the
/// slice given. Numbers are carried as `f32` whatever the scalar: they are diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum CalibrationError {
    /// A field of [`CalibrationOptions`](super::CalibrationOptions) is out of its domain.
    InvalidOptions {
        /// The field name.
        field: &'static str,
    },
    /// Fewer samples (or poses) than unknowns per string.
    TooFewSamples {
        /// Samples given.
        samples: u32,
        /// Samples needed: the free parameters of one string (8, or 9 with the quadratic term).
        needed: u32,
    },
    /// More candidate poses than [`MAX_CANDIDATES`](super::MAX_CANDIDATES).
    TooManyCandidates {
        /// Candidates given.
        candidates: u32,
        /// The limit.
        limit: u32,
    },
    /// A sample's pose or a length is NaN or infinite (F2).
    NonFiniteSample {
        /// Index of the sample.
        index: u32,
    },
    /// The jig guess holds a NaN or an infinity.
    NonFiniteJig,
    /// The samples do not determine one string's parameters: the column-scaled normal matrix of
    /// its identification Jacobian is (numerically) singular, e.g. all poses alike or no rotation.
    Singular {
        /// String index (0..=5).
        string: u8,
        /// The reciprocal condition number λ_min/λ_max of the column-scaled JᵀJ (0: a parameter
        /// no sample excites).
        reciprocal_condition: f32,
    },
    /// A residual or a predicted length became non-finite or a string length zero (samples so
    /// extreme that the model leaves its domain).
    NonFiniteResidual {
        /// String index (0..=5).
        string: u8,
    },
    /// The anchor-frame fit (Kabsch) did not produce a rotation (its SVD did not converge).
    Gauge,
    /// The calibrated points failed [`Geometry::new`](crate::ptm::Geometry::new).
    Geometry(PtmError),
    /// A raw reading given to [`Calibration::correct`](super::Calibration::correct) is not finite.
    NonFiniteReading {
        /// String index (0..=5).
        string: u8,
    },
    /// A raw reading lies outside the range of the reading model (no positive geometric length
    /// on its increasing branch gives it).
    NotInvertible {
        /// String index (0..=5).
        string: u8,
        /// The raw reading, mm.
        raw_mm: f32,
    },
}

impl From<PtmError> for CalibrationError {
    fn from(e: PtmError) -> Self {
        Self::Geometry(e)
    }
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = |i: &u8| u16::from(*i) + 1;
        match self {
            Self::InvalidOptions { field } => write!(f, "invalid calibration option {field}"),
            Self::TooFewSamples { samples, needed } => write!(
                f,
                "{samples} calibration samples for {needed} unknowns per string"
            ),
            Self::TooManyCandidates { candidates, limit } => {
                write!(f, "{candidates} candidate poses (limit {limit})")
            }
            Self::NonFiniteSample { index } => {
                write!(f, "calibration sample {index} is not finite")
            }
            Self::NonFiniteJig => write!(f, "the jig guess is not finite"),
            Self::Singular {
                string,
                reciprocal_condition,
            } => write!(
                f,
                "the samples do not determine string s{} (reciprocal condition {reciprocal_condition})",
                s(string)
            ),
            Self::NonFiniteResidual { string } => {
                write!(f, "string s{} residual is not finite", s(string))
            }
            Self::Gauge => write!(f, "the anchor-frame fit did not converge"),
            Self::Geometry(e) => write!(f, "calibrated geometry refused: {e}"),
            Self::NonFiniteReading { string } => {
                write!(f, "string s{} reading is not finite", s(string))
            }
            Self::NotInvertible { string, raw_mm } => write!(
                f,
                "string s{} reading {raw_mm} mm is outside the reading model's range",
                s(string)
            ),
        }
    }
}

impl core::error::Error for CalibrationError {}
