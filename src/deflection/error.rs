//! The deflection module's error type: one `Copy` variant per way a model, a set of bounds or a set
//! of identification samples can be refused.

use core::fmt;

/// Why a [`FileModel`](super::FileModel), [`FitBounds`](super::FitBounds),
/// [`FitOptions`](super::FitOptions) or an identification run was refused.
///
/// Sample indices are 0-based positions in the slice given to [`fit`](super::fit). Numbers are
/// carried as `f32` whatever the model's scalar: they are diagnostics, never control values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum DeflectionError {
    /// A model parameter is non-finite or outside its domain (λ ≥ 0, φ > 0, l_ata > 0,
    /// l_vta > l_ata, threshold ≥ 0) (F2, F14).
    InvalidModel {
        /// The parameter's name as in [`FileModel::new`](super::FileModel::new).
        field: &'static str,
        /// The refused value, in the parameter's unit.
        value: f32,
    },
    /// A parameter's bounds are non-finite, misordered or outside the model's domain (λ_lo ≥ 0,
    /// φ_lo > 0, l_vta_lo > l_ata).
    InvalidBounds {
        /// The field name of [`FitBounds`](super::FitBounds).
        field: &'static str,
        /// Lower bound, in the parameter's unit.
        low: f32,
        /// Upper bound, in the parameter's unit.
        high: f32,
    },
    /// A field of [`FitOptions`](super::FitOptions) is out of its domain.
    InvalidOptions {
        /// The field name.
        field: &'static str,
    },
    /// Fewer samples than free parameters (parameters whose bounds are not a single point).
    TooFewSamples {
        /// Samples given.
        samples: u32,
        /// Samples needed (the number of free parameters, at least 1).
        needed: u32,
    },
    /// A sample holds a NaN or an infinity (F2).
    NonFiniteSample {
        /// Index of the sample.
        index: u32,
    },
    /// A sample's uninserted length lies outside [0, l_ata], where the model is not defined.
    SampleOutOfRange {
        /// Index of the sample.
        index: u32,
        /// The sample's uninserted length, mm.
        l_unin_mm: f32,
        /// The model's fluted length l_ata, mm.
        l_ata_mm: f32,
    },
    /// The samples do not excite a free parameter at all (its Jacobian column is zero: every
    /// sample has zero force, or every sample sits at l_unin = 0 for φ and l_vta).
    Unidentifiable {
        /// The field name of [`FitBounds`](super::FitBounds) of that parameter.
        field: &'static str,
    },
    /// The residual sum of squares overflowed at the starting point (samples or bounds so extreme
    /// that the model leaves the floating-point range).
    NonFiniteResidual,
}

impl fmt::Display for DeflectionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidModel { field, value } => {
                write!(f, "invalid file model parameter {field} = {value}")
            }
            Self::InvalidBounds { field, low, high } => {
                write!(f, "invalid fit bounds {field} = [{low}, {high}]")
            }
            Self::InvalidOptions { field } => write!(f, "invalid fit option {field}"),
            Self::TooFewSamples { samples, needed } => write!(
                f,
                "{samples} deflection samples for {needed} free parameters"
            ),
            Self::NonFiniteSample { index } => {
                write!(f, "deflection sample {index} is not finite")
            }
            Self::SampleOutOfRange {
                index,
                l_unin_mm,
                l_ata_mm,
            } => write!(
                f,
                "deflection sample {index}: l_unin = {l_unin_mm} mm outside [0, {l_ata_mm}] mm"
            ),
            Self::Unidentifiable { field } => {
                write!(f, "the samples do not determine {field}")
            }
            Self::NonFiniteResidual => write!(f, "fit residual is not finite at the start"),
        }
    }
}

impl core::error::Error for DeflectionError {}
