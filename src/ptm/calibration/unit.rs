//! [`UnitCalibration`]: a calibration as a controller keeps it — the unit it was made for (its
//! serial number), when, the calibrated geometry and the reading model. A controller refuses a
//! calibration made for another unit ([`ConfigError::PtmCalibrationUnit`](crate::ConfigError)).

use super::{Calibration, CalibrationError, ReadingModel};
use crate::num::Real;
use crate::ptm::Geometry;

/// A calendar date (UTC), the day a calibration was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CalibrationDate {
    year: u16,
    month: u8,
    day: u8,
}

impl CalibrationDate {
    /// The date `year`-`month`-`day`; `None` unless it is a real day of the Gregorian calendar
    /// from 2000 to 9999.
    ///
    /// ```
    /// use endoctl::ptm::calibration::CalibrationDate;
    /// let d = CalibrationDate::new(2026, 12, 18).unwrap();
    /// assert_eq!((d.year(), d.month(), d.day()), (2026, 12, 18));
    /// assert!(CalibrationDate::new(2026, 2, 29).is_none());
    /// assert!(CalibrationDate::new(2028, 2, 29).is_some());
    /// ```
    pub const fn new(year: u16, month: u8, day: u8) -> Option<Self> {
        if year < 2000 || year > 9999 || month < 1 || month > 12 || day < 1 {
            return None;
        }
        let leap =
            (year.is_multiple_of(4) && !year.is_multiple_of(100)) || year.is_multiple_of(400);
        let days = match month {
            2 if leap => 29,
            2 => 28,
            4 | 6 | 9 | 11 => 30,
            _ => 31,
        };
        if day > days {
            return None;
        }
        Some(Self { year, month, day })
    }

    /// The year.
    pub const fn year(&self) -> u16 {
        self.year
    }

    /// The month, 1–12.
    pub const fn month(&self) -> u8 {
        self.month
    }

    /// The day of the month, 1–31.
    pub const fn day(&self) -> u8 {
        self.day
    }
}

impl core::fmt::Display for CalibrationDate {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:04}-{:02}-{:02}", self.year, self.month, self.day)
    }
}

/// One PTM unit's calibration: what [`ControllerConfig::with_ptm_calibration`](crate::ControllerConfig::with_ptm_calibration)
/// takes. Made from a [`Calibration`] with [`UnitCalibration::new`], or read from a calibration
/// file (`host::ptm_calibration_file`, std).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct UnitCalibration<T: Real> {
    /// The serial number of the PTM unit the calibration was made for (the unit's label).
    pub serial: u32,
    /// The day it was made.
    pub date: CalibrationDate,
    /// The calibrated geometry: anchors in the calibrated {A}, bases in {B}, mm.
    pub geometry: Geometry<T>,
    /// The potentiometers' reading model: the raw readings become geometric lengths through
    /// [`ReadingModel::correct`] before the tracker sees them.
    pub reading: ReadingModel<T>,
    /// RMS reading residual of the identification, mm (a record of its quality).
    pub residual_mm: T,
    /// Poses the identification used.
    pub poses: u32,
}

impl<T: Real> UnitCalibration<T> {
    /// `calibration` as made for unit `serial` on `date` from `poses` poses.
    ///
    /// ```
    /// # use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion};
    /// # use endoctl::ptm::Geometry;
    /// # use endoctl::ptm::calibration::{calibrate, CalibrationOptions, CalibrationSample};
    /// use endoctl::ptm::calibration::{CalibrationDate, UnitCalibration};
    /// # let g = Geometry::<f64>::posterior();
    /// # let jig = Isometry3::translation(250.0, 20.0, 150.0);
    /// # let samples: Vec<_> = (0..60).map(|i| {
    /// #     let f = f64::from(i);
    /// #     let rel = g.nominal_pose() * Isometry3::from_parts(
    /// #         Translation3::new(8.0 * (0.7 * f).sin(), 8.0 * (1.3 * f).sin(), 8.0 * (1.9 * f).cos()),
    /// #         UnitQuaternion::from_euler_angles(0.15 * (0.5 * f).sin(), 0.15 * (1.1 * f).cos(), 0.15 * (2.3 * f).sin()));
    /// #     CalibrationSample::new(jig * rel.inverse(), g.string_lengths(&rel).map(|l| 0.1 + 1.002 * l))
    /// # }).collect();
    /// let cal = calibrate(&samples, &g, &jig, &CalibrationOptions::default()).unwrap();
    /// let date = CalibrationDate::new(2026, 12, 18).unwrap();
    /// let unit = UnitCalibration::new(1042, date, &cal, samples.len() as u32).unwrap();
    /// assert_eq!(unit.serial, 1042);
    /// assert!((unit.reading.gain[0] - 1.002).abs() < 1e-6);
    /// ```
    pub fn new(
        serial: u32,
        date: CalibrationDate,
        calibration: &Calibration<T>,
        poses: u32,
    ) -> Result<Self, CalibrationError> {
        let unit = Self {
            serial,
            date,
            geometry: calibration.geometry,
            reading: calibration.reading_model(),
            residual_mm: calibration.residual_mm,
            poses,
        };
        unit.validate()?;
        Ok(unit)
    }

    /// The reading model valid ([`ReadingModel::validate`]) and the residual finite and ≥ 0.
    ///
    /// ```
    /// # use endoctl::ptm::{Geometry, calibration::{CalibrationDate, ReadingModel, UnitCalibration}};
    /// let mut u = UnitCalibration { serial: 7, date: CalibrationDate::new(2026, 1, 2).unwrap(),
    ///     geometry: Geometry::<f64>::posterior(), reading: ReadingModel::identity(),
    ///     residual_mm: 0.003, poses: 48 };
    /// assert!(u.validate().is_ok());
    /// u.residual_mm = f64::NAN;
    /// assert!(u.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CalibrationError> {
        self.reading.validate()?;
        if !(self.residual_mm >= T::zero() && self.residual_mm.is_finite()) {
            return Err(CalibrationError::InvalidOptions {
                field: "residual_mm",
            });
        }
        Ok(())
    }
}
