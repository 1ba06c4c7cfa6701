//! [`ReadingModel`]: the potentiometers' reading model of a calibrated unit, raw = o + g d +
//! c (d − m)², and its closed-form inverse, the geometric lengths the tracker needs.

use super::{CalibrationError, STRINGS};
use crate::num::Real;
use crate::num::{lit, to_f32};
use crate::ptm::PtmError;

/// Why a reading could not be inverted: the string, and the raw reading (mm).
enum Refusal {
    NonFinite(u8),
    NotInvertible(u8, f32),
}

/// The reading model of the six potentiometers (module docs of
/// [`calibration`](super)): per string an offset, a gain, a quadratic coefficient and its
/// reference length. [`ReadingModel::identity`] reads the geometric length itself.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReadingModel<T: Real> {
    /// Offsets o_i, mm: the reading at zero geometric length if the model held there.
    pub offset_mm: [T; STRINGS],
    /// Gains g_i (dimensionless, ≈ 1, > 0): reading mm per geometric mm.
    pub gain: [T; STRINGS],
    /// Quadratic coefficients c_i, 1/mm (0: linear); a positive c_i reads long on both sides
    /// of m_i.
    pub quadratic_per_mm: [T; STRINGS],
    /// Reference lengths m_i of the quadratic term, mm.
    pub reference_mm: [T; STRINGS],
}

impl<T: Real> ReadingModel<T> {
    /// o = 0, g = 1, c = 0: the reading is the geometric length.
    ///
    /// ```
    /// use endoctl::ptm::calibration::ReadingModel;
    /// let m = ReadingModel::<f64>::identity();
    /// assert_eq!(m.correct(&[50.0; 6]).unwrap(), [50.0; 6]);
    /// ```
    pub fn identity() -> Self {
        Self {
            offset_mm: [T::zero(); STRINGS],
            gain: [T::one(); STRINGS],
            quadratic_per_mm: [T::zero(); STRINGS],
            reference_mm: [T::zero(); STRINGS],
        }
    }

    /// Every coefficient finite, every gain positive; else the field (F14).
    ///
    /// ```
    /// use endoctl::ptm::calibration::ReadingModel;
    /// let mut m = ReadingModel::<f64>::identity();
    /// assert!(m.validate().is_ok());
    /// m.gain[2] = 0.0;
    /// assert!(m.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let finite = |xs: &[T; STRINGS]| xs.iter().all(|x| x.is_finite());
        if !finite(&self.offset_mm) {
            return Err(CalibrationError::InvalidOptions { field: "offset_mm" });
        }
        if !finite(&self.gain) || !self.gain.iter().all(|g| *g > T::zero()) {
            return Err(CalibrationError::InvalidOptions { field: "gain" });
        }
        if !finite(&self.quadratic_per_mm) {
            return Err(CalibrationError::InvalidOptions {
                field: "quadratic_per_mm",
            });
        }
        if !finite(&self.reference_mm) {
            return Err(CalibrationError::InvalidOptions {
                field: "reference_mm",
            });
        }
        Ok(())
    }

    /// The raw readings (mm) for geometric lengths `lengths` (mm): raw_i = o_i + g_i d_i +
    /// c_i (d_i − m_i)². The inverse of [`ReadingModel::correct`].
    ///
    /// ```
    /// use endoctl::ptm::calibration::ReadingModel;
    /// let mut m = ReadingModel::<f64>::identity();
    /// m.offset_mm = [0.5; 6];
    /// assert_eq!(m.reading(&[50.0; 6]), [50.5; 6]);
    /// ```
    pub fn reading(&self, lengths: &[T; STRINGS]) -> [T; STRINGS] {
        let mut out = [T::zero(); STRINGS];
        for (i, (r, d)) in out.iter_mut().zip(lengths).enumerate() {
            let (o, g, c, m) = self.string(i);
            let e = *d - m;
            *r = o + g * *d + c * e * e;
        }
        out
    }

    /// The geometric lengths d_i (mm) of raw readings (mm): the reading model solved for d on its
    /// increasing branch (closed form; for c ≠ 0 the numerically stable root
    /// e = 2r / (g + √(g² + 4cr)) with r = raw − o − g m and d = m + e).
    ///
    /// Refused: a non-finite reading ([`CalibrationError::NonFiniteReading`]), or a reading no
    /// positive length on the increasing branch gives (negative discriminant, d ≤ 0):
    /// [`CalibrationError::NotInvertible`]. Never a NaN.
    ///
    /// ```
    /// use endoctl::ptm::calibration::ReadingModel;
    /// let mut m = ReadingModel::<f64>::identity();
    /// m.offset_mm = [0.1; 6];
    /// m.gain = [1.002; 6];
    /// let d = m.correct(&[55.0; 6]).unwrap();
    /// assert!((d[0] - (55.0 - 0.1) / 1.002).abs() < 1e-12);
    /// assert!(m.correct(&[f64::NAN; 6]).is_err());
    /// assert!(m.correct(&[-1.0; 6]).is_err());
    /// ```
    pub fn correct(&self, raw: &[T; STRINGS]) -> Result<[T; STRINGS], CalibrationError> {
        self.invert(raw).map_err(|e| match e {
            Refusal::NonFinite(string) => CalibrationError::NonFiniteReading { string },
            Refusal::NotInvertible(string, raw_mm) => {
                CalibrationError::NotInvertible { string, raw_mm }
            }
        })
    }

    /// [`ReadingModel::correct`] as the tracker refuses lengths: a non-finite reading is
    /// [`PtmError::NonFiniteLength`] (F2), one the model cannot invert
    /// [`PtmError::OutOfSensorRange`] (F3) with the raw reading. What the controller's tick
    /// calls before the tracker.
    ///
    /// ```
    /// use endoctl::ptm::{PtmError, calibration::ReadingModel};
    /// let m = ReadingModel::<f64>::identity();
    /// assert_eq!(m.lengths(&[50.0; 6]), Ok([50.0; 6]));
    /// let mut bad = [50.0; 6];
    /// bad[4] = f64::NAN;
    /// assert_eq!(m.lengths(&bad), Err(PtmError::NonFiniteLength { string: 4 }));
    /// ```
    pub fn lengths(&self, raw: &[T; STRINGS]) -> Result<[T; STRINGS], PtmError> {
        self.invert(raw).map_err(|e| match e {
            Refusal::NonFinite(string) => PtmError::NonFiniteLength { string },
            Refusal::NotInvertible(string, length_mm) => {
                PtmError::OutOfSensorRange { string, length_mm }
            }
        })
    }

    fn invert(&self, raw: &[T; STRINGS]) -> Result<[T; STRINGS], Refusal> {
        let mut out = [T::zero(); STRINGS];
        for (i, (d, r)) in out.iter_mut().zip(raw).enumerate() {
            let string = i as u8;
            if !r.is_finite() {
                return Err(Refusal::NonFinite(string));
            }
            let refuse = Refusal::NotInvertible(string, to_f32(*r));
            let (o, g, c, m) = self.string(i);
            // c e² + g e − rhs = 0 with e = d − m.
            let rhs = *r - o - g * m;
            let e = if c == T::zero() {
                rhs / g
            } else {
                let disc = g * g + lit::<T>(4.0) * c * rhs;
                if !(disc >= T::zero()) {
                    return Err(refuse);
                }
                let den = g + disc.sqrt();
                if !(den > T::zero()) {
                    return Err(refuse);
                }
                (rhs + rhs) / den
            };
            let length = m + e;
            if !(length > T::zero() && length.is_finite() && g + (c + c) * e > T::zero()) {
                return Err(refuse);
            }
            *d = length;
        }
        Ok(out)
    }

    fn string(&self, i: usize) -> (T, T, T, T) {
        let get = |a: &[T; STRINGS], default: T| a.get(i).copied().unwrap_or(default);
        (
            get(&self.offset_mm, T::zero()),
            get(&self.gain, T::one()),
            get(&self.quadratic_per_mm, T::zero()),
            get(&self.reference_mm, T::zero()),
        )
    }
}
