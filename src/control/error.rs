//! The control blocks' error type.

use core::fmt;

/// Why a control block refused its parameters or an input.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is out of its domain (non-finite, negative, zero where it must be positive).
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The axis (0..=5: x, y, z, φ, ψ, θ), or 255 for a scalar parameter.
        axis: u8,
        /// The offending value (NaN if it was NaN).
        value: f32,
    },
    /// A rate is not usable: zero, non-finite, or not an integer multiple of another rate.
    InvalidRate {
        /// The parameter's name.
        name: &'static str,
        /// The rate, Hz.
        hz: f32,
    },
    /// An input this block needs was not given (e.g. no PTM pose for the hybrid variant): the
    /// block produced nothing and kept its state.
    MissingInput {
        /// Which input.
        input: &'static str,
    },
    /// An input of this tick is NaN or infinite: the block produced nothing and kept its state.
    NonFiniteInput {
        /// Which input.
        input: &'static str,
        /// Component index within it.
        index: u8,
    },
    /// The block's output before its clamp is NaN or infinite (finite inputs can still overflow,
    /// and 0 × ∞ is NaN): the output is refused, never clamped into ±limit (F2), and the block
    /// kept its state.
    NonFiniteOutput {
        /// Which block's output.
        output: &'static str,
        /// Component index within it (0..=5: x, y, z, φ, ψ, θ).
        index: u8,
    },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { name, axis, value } if *axis == 255 => {
                write!(f, "invalid parameter {name} = {value}")
            }
            Self::InvalidParameter { name, axis, value } => {
                write!(f, "invalid parameter {name}[{axis}] = {value}")
            }
            Self::InvalidRate { name, hz } => write!(f, "invalid rate {name} = {hz} Hz"),
            Self::MissingInput { input } => write!(f, "missing input {input}"),
            Self::NonFiniteInput { input, index } => {
                write!(f, "non-finite input {input}[{index}]")
            }
            Self::NonFiniteOutput { output, index } => {
                write!(f, "non-finite output {output}[{index}] refused")
            }
        }
    }
}

impl core::error::Error for ControlError {}

/// Checks that every component of a 6-vector input is finite.
pub(crate) fn check_finite<T: crate::num::Real>(
    v: &nalgebra::Vector6<T>,
    input: &'static str,
) -> Result<(), ControlError> {
    match crate::num::first_non_finite(v.as_slice()) {
        Some(index) => Err(ControlError::NonFiniteInput { input, index }),
        None => Ok(()),
    }
}

/// Clamps each component to ±limit, refusing a non-finite one
/// ([`ControlError::NonFiniteOutput`] naming `output`): with NaN, `max`/`min` would silently
/// return −limit, a full-limit command, and ±∞ would become ±limit (docs/faults.md F2).
#[inline]
pub(crate) fn clamp_finite<T: crate::num::Real>(
    v: &nalgebra::Vector6<T>,
    limit: &nalgebra::Vector6<T>,
    output: &'static str,
) -> Result<nalgebra::Vector6<T>, ControlError> {
    if let Some(index) = crate::num::first_non_finite(v.as_slice()) {
        return Err(ControlError::NonFiniteOutput { output, index });
    }
    // Comparisons, not `max`/`min` (libm's fmaxf/fminf calls on no_std): both operands are
    // finite here (a limit is validated positive and finite).
    Ok(v.zip_map(limit, |x, l| {
        let lo = if x > -l { x } else { -l };
        if lo < l { lo } else { l }
    }))
}

/// Checks one per-axis parameter array: every value finite and > 0 (or ≥ 0 with `allow_zero`).
pub(crate) fn check_axes<T: crate::num::Real>(
    name: &'static str,
    xs: &[T; 6],
    allow_zero: bool,
) -> Result<(), ControlError> {
    for (i, x) in xs.iter().enumerate() {
        if !(x.is_finite() && (*x > T::zero() || (allow_zero && *x == T::zero()))) {
            return Err(ControlError::InvalidParameter {
                name,
                axis: i as u8,
                value: crate::num::to_f32(*x),
            });
        }
    }
    Ok(())
}

/// Checks a sample rate (finite, > 0) and returns it.
pub(crate) fn check_rate<T: crate::num::Real>(
    name: &'static str,
    hz: T,
) -> Result<T, ControlError> {
    if hz.is_finite() && hz > T::zero() {
        Ok(hz)
    } else {
        Err(ControlError::InvalidRate {
            name,
            hz: crate::num::to_f32(hz),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    // F2: the clamp refuses NaN and ±∞ instead of returning a number; finite values are clamped.
    #[test]
    fn the_clamp_refuses_non_finite_values() {
        let limit = Vector6::repeat(10.0);
        for (bad, index) in [(f64::NAN, 0u8), (f64::INFINITY, 3), (f64::NEG_INFINITY, 5)] {
            let mut v = Vector6::<f64>::zeros();
            v[usize::from(index)] = bad;
            assert_eq!(
                clamp_finite(&v, &limit, "test"),
                Err(ControlError::NonFiniteOutput {
                    output: "test",
                    index
                })
            );
        }
        let v = Vector6::new(20.0, -20.0, 5.0, 0.0, -0.0, 10.0);
        assert_eq!(
            clamp_finite(&v, &limit, "test"),
            Ok(Vector6::new(10.0, -10.0, 5.0, 0.0, -0.0, 10.0))
        );
    }
}
