//! Counts → SI for the ATI sensors: unit codes of the calibration objects (0x2040 on the EtherCAT
//! F/T, 0x2021 on the Axia) and counts per force / torque.
//!
//! F = counts / CPF in the reported force unit, T = counts / CPT in the reported torque unit; the
//! result is converted to N and N·m ([`AtiScaling::to_si`]).

use core::fmt;

use crate::num::Real;
use crate::num::lit;

/// A force unit of the calibration object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ForceUnit {
    /// Pound-force, 4.448 221 615 260 5 N.
    PoundForce,
    /// Newton.
    Newton,
    /// Kilopound-force, 4 448.221 615 260 5 N.
    KiloPoundForce,
    /// Kilonewton, 1000 N.
    KiloNewton,
    /// Kilogram-force, 9.806 65 N.
    KilogramForce,
}

/// A torque unit of the calibration object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TorqueUnit {
    /// Pound-force inch, 0.112 984 829 027 616 7 N·m.
    PoundForceInch,
    /// Pound-force foot, 1.355 817 948 331 400 4 N·m.
    PoundForceFoot,
    /// Newton metre.
    NewtonMetre,
    /// Newton millimetre, 0.001 N·m.
    NewtonMillimetre,
    /// Kilogram-force centimetre, 0.098 066 5 N·m.
    KilogramForceCentimetre,
    /// Kilonewton metre, 1000 N·m.
    KiloNewtonMetre,
}

/// Which calibration object (and so which unit-code numbering) the sensor has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CalibrationLayout {
    /// EtherCAT F/T (e.g. Mini40 behind the ATI EtherCAT box): object 0x2040, unit codes from 1
    /// (force 1 lbf, 2 N, 3 klbf, 4 kN, 5 kgf; torque 1 lbf·in, 2 lbf·ft, 3 N·m, 4 N·mm, 5 kgf·cm,
    /// 6 kN·m).
    Ati2040,
    /// Axia80-EC: object 0x2021, the same units numbered from 0 (N = 1, N·m = 2).
    Axia2021,
}

impl CalibrationLayout {
    /// The CoE index of the calibration object.
    pub const fn index(self) -> u16 {
        match self {
            Self::Ati2040 => 0x2040,
            Self::Axia2021 => 0x2021,
        }
    }

    /// Sub-index of the force unit code (u8).
    pub const fn force_unit_sub(self) -> u8 {
        match self {
            Self::Ati2040 => 0x29,
            Self::Axia2021 => 0x2f,
        }
    }

    /// Sub-index of the torque unit code (u8).
    pub const fn torque_unit_sub(self) -> u8 {
        match self {
            Self::Ati2040 => 0x2a,
            Self::Axia2021 => 0x30,
        }
    }

    /// Sub-index of the first of six max-counts entries (Fx … Tz).
    pub const fn max_counts_sub(self) -> u8 {
        match self {
            Self::Ati2040 => 0x2b,
            Self::Axia2021 => 0x31,
        }
    }

    /// Sub-index of counts per force (i32).
    pub const fn counts_per_force_sub(self) -> u8 {
        match self {
            Self::Ati2040 => 0x31,
            Self::Axia2021 => 0x37,
        }
    }

    /// Sub-index of counts per torque (i32).
    pub const fn counts_per_torque_sub(self) -> u8 {
        match self {
            Self::Ati2040 => 0x32,
            Self::Axia2021 => 0x38,
        }
    }

    const fn first_code(self) -> u8 {
        match self {
            Self::Ati2040 => 1,
            Self::Axia2021 => 0,
        }
    }

    /// The force unit of a code in this layout.
    ///
    /// ```
    /// use endoctl::ft::{CalibrationLayout, ForceUnit};
    /// assert_eq!(CalibrationLayout::Ati2040.force_unit(2), Ok(ForceUnit::Newton));
    /// assert_eq!(CalibrationLayout::Axia2021.force_unit(1), Ok(ForceUnit::Newton));
    /// assert!(CalibrationLayout::Ati2040.force_unit(0).is_err());
    /// ```
    pub const fn force_unit(self, code: u8) -> Result<ForceUnit, ScalingError> {
        let unknown = Err(ScalingError::UnknownForceUnit { layout: self, code });
        let Some(k) = code.checked_sub(self.first_code()) else {
            return unknown;
        };
        match k {
            0 => Ok(ForceUnit::PoundForce),
            1 => Ok(ForceUnit::Newton),
            2 => Ok(ForceUnit::KiloPoundForce),
            3 => Ok(ForceUnit::KiloNewton),
            4 => Ok(ForceUnit::KilogramForce),
            _ => unknown,
        }
    }

    /// The torque unit of a code in this layout.
    ///
    /// ```
    /// use endoctl::ft::{CalibrationLayout, TorqueUnit};
    /// assert_eq!(CalibrationLayout::Ati2040.torque_unit(3), Ok(TorqueUnit::NewtonMetre));
    /// assert_eq!(CalibrationLayout::Axia2021.torque_unit(2), Ok(TorqueUnit::NewtonMetre));
    /// assert!(CalibrationLayout::Axia2021.torque_unit(6).is_err());
    /// ```
    pub const fn torque_unit(self, code: u8) -> Result<TorqueUnit, ScalingError> {
        let unknown = Err(ScalingError::UnknownTorqueUnit { layout: self, code });
        let Some(k) = code.checked_sub(self.first_code()) else {
            return unknown;
        };
        match k {
            0 => Ok(TorqueUnit::PoundForceInch),
            1 => Ok(TorqueUnit::PoundForceFoot),
            2 => Ok(TorqueUnit::NewtonMetre),
            3 => Ok(TorqueUnit::NewtonMillimetre),
            4 => Ok(TorqueUnit::KilogramForceCentimetre),
            5 => Ok(TorqueUnit::KiloNewtonMetre),
            _ => unknown,
        }
    }
}

impl ForceUnit {
    /// Newtons per unit.
    pub const fn newtons(self) -> f64 {
        match self {
            Self::PoundForce => 4.448_221_615_260_5,
            Self::Newton => 1.0,
            Self::KiloPoundForce => 4_448.221_615_260_5,
            Self::KiloNewton => 1_000.0,
            Self::KilogramForce => 9.806_65,
        }
    }
}

impl TorqueUnit {
    /// Newton metres per unit.
    pub const fn newton_metres(self) -> f64 {
        match self {
            Self::PoundForceInch => 0.112_984_829_027_616_7,
            Self::PoundForceFoot => 1.355_817_948_331_400_4,
            Self::NewtonMetre => 1.0,
            Self::NewtonMillimetre => 0.001,
            Self::KilogramForceCentimetre => 0.098_066_5,
            Self::KiloNewtonMetre => 1_000.0,
        }
    }
}

/// Calibration values that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ScalingError {
    /// A force unit code not defined for the layout.
    UnknownForceUnit {
        /// The layout the code was read from.
        layout: CalibrationLayout,
        /// The code.
        code: u8,
    },
    /// A torque unit code not defined for the layout.
    UnknownTorqueUnit {
        /// The layout the code was read from.
        layout: CalibrationLayout,
        /// The code.
        code: u8,
    },
    /// Counts per force must be positive.
    CountsPerForce {
        /// The value read.
        value: i32,
    },
    /// Counts per torque must be positive.
    CountsPerTorque {
        /// The value read.
        value: i32,
    },
}

impl fmt::Display for ScalingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownForceUnit { layout, code } => write!(
                f,
                "unknown force unit code {code} in object {:#06x}",
                layout.index()
            ),
            Self::UnknownTorqueUnit { layout, code } => write!(
                f,
                "unknown torque unit code {code} in object {:#06x}",
                layout.index()
            ),
            Self::CountsPerForce { value } => {
                write!(f, "counts per force must be positive, got {value}")
            }
            Self::CountsPerTorque { value } => {
                write!(f, "counts per torque must be positive, got {value}")
            }
        }
    }
}

impl core::error::Error for ScalingError {}

/// Counts → N and N·m, built from the sensor's calibration values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AtiScaling<T: Real> {
    /// CPF and CPT as scalars, > 0.
    cpf: T,
    cpt: T,
    /// N per force unit, N·m per torque unit.
    force_si: T,
    torque_si: T,
    counts_per_force: i32,
    counts_per_torque: i32,
    force_unit: ForceUnit,
    torque_unit: TorqueUnit,
}

impl<T: Real> AtiScaling<T> {
    /// A scaling from counts per force (CPF, counts per force unit) and counts per torque (CPT,
    /// counts per torque unit), both > 0.
    ///
    /// ```
    /// use endoctl::ft::{AtiScaling, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let (f, t) = s.to_si(&[2_500_000, 0, -500_000, 0, 0, 1_000]);
    /// assert_eq!((f[0], f[2], t[2]), (2.5, -0.5, 0.001));
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn new(
        counts_per_force: i32,
        counts_per_torque: i32,
        force_unit: ForceUnit,
        torque_unit: TorqueUnit,
    ) -> Result<Self, ScalingError> {
        if counts_per_force <= 0 {
            return Err(ScalingError::CountsPerForce {
                value: counts_per_force,
            });
        }
        if counts_per_torque <= 0 {
            return Err(ScalingError::CountsPerTorque {
                value: counts_per_torque,
            });
        }
        Ok(Self {
            cpf: lit::<T>(f64::from(counts_per_force)),
            cpt: lit::<T>(f64::from(counts_per_torque)),
            force_si: lit::<T>(force_unit.newtons()),
            torque_si: lit::<T>(torque_unit.newton_metres()),
            counts_per_force,
            counts_per_torque,
            force_unit,
            torque_unit,
        })
    }

    /// A scaling from the raw values of a calibration object: unit codes (numbered as `layout`
    /// numbers them) and CPF, CPT.
    ///
    /// ```
    /// use endoctl::ft::{AtiScaling, CalibrationLayout, ForceUnit};
    /// let s = AtiScaling::<f32>::from_codes(CalibrationLayout::Axia2021, 1, 2, 1_000_000, 1_000_000)?;
    /// assert_eq!(s.force_unit(), ForceUnit::Newton);
    /// assert!(AtiScaling::<f32>::from_codes(CalibrationLayout::Ati2040, 9, 3, 1, 1).is_err());
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn from_codes(
        layout: CalibrationLayout,
        force_code: u8,
        torque_code: u8,
        counts_per_force: i32,
        counts_per_torque: i32,
    ) -> Result<Self, ScalingError> {
        Self::new(
            counts_per_force,
            counts_per_torque,
            layout.force_unit(force_code)?,
            layout.torque_unit(torque_code)?,
        )
    }

    /// Counts → (force in N, torque in N·m), each in the sensor's frame and sign convention:
    /// (counts / CPF) × N per unit, (counts / CPT) × N·m per unit (dividing first keeps
    /// 1,000,000-count units exact to the last bit where the decimal value allows).
    ///
    /// Never NaN, infinite or subnormal (F2), in f32 too: |counts| ≤ 2³¹, CPF and CPT ≥ 1 and
    /// the largest unit (4 448.2 N, 1000 N·m) bound every result by 9.6·10¹², and the smallest
    /// non-zero one is at least 0.001 / 2³¹ ≈ 4.7·10⁻¹³.
    pub fn to_si(&self, counts: &[i32; 6]) -> ([T; 3], [T; 3]) {
        let [fx, fy, fz, tx, ty, tz] = counts.map(|c| lit::<T>(f64::from(c)));
        let f = |c: T| c / self.cpf * self.force_si;
        let t = |c: T| c / self.cpt * self.torque_si;
        ([f(fx), f(fy), f(fz)], [t(tx), t(ty), t(tz)])
    }

    /// Counts per force unit, as read.
    pub fn counts_per_force(&self) -> i32 {
        self.counts_per_force
    }

    /// Counts per torque unit, as read.
    pub fn counts_per_torque(&self) -> i32 {
        self.counts_per_torque
    }

    /// The reported force unit.
    pub fn force_unit(&self) -> ForceUnit {
        self.force_unit
    }

    /// The reported torque unit.
    pub fn torque_unit(&self) -> TorqueUnit {
        self.torque_unit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_offset_by_one() {
        for code in 0..=255u8 {
            let a = CalibrationLayout::Ati2040.force_unit(code);
            let b = CalibrationLayout::Axia2021.force_unit(code.wrapping_sub(1));
            if code == 0 {
                assert!(a.is_err());
            } else {
                assert_eq!(a.ok(), b.ok(), "force code {code}");
            }
            let a = CalibrationLayout::Ati2040.torque_unit(code);
            let b = CalibrationLayout::Axia2021.torque_unit(code.wrapping_sub(1));
            if code != 0 {
                assert_eq!(a.ok(), b.ok(), "torque code {code}");
            }
        }
        assert_eq!(
            CalibrationLayout::Ati2040.torque_unit(7),
            Err(ScalingError::UnknownTorqueUnit {
                layout: CalibrationLayout::Ati2040,
                code: 7
            })
        );
        assert!(CalibrationLayout::Axia2021.force_unit(5).is_err());
    }

    #[test]
    fn units_to_si() {
        let s = AtiScaling::<f64>::new(
            1_000,
            2_000,
            ForceUnit::PoundForce,
            TorqueUnit::NewtonMillimetre,
        )
        .unwrap();
        let (f, t) = s.to_si(&[1_000, 0, 0, 2_000, 0, 0]);
        assert!((f[0] - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((t[0] - 0.001).abs() < 1e-15);
        let s = AtiScaling::<f32>::new(
            1,
            1,
            ForceUnit::KilogramForce,
            TorqueUnit::KilogramForceCentimetre,
        )
        .unwrap();
        let (f, t) = s.to_si(&[1, 0, 0, 0, 0, 10]);
        assert!((f[0] - 9.806_65).abs() < 1e-5);
        assert!((t[2] - 0.980_665).abs() < 1e-5);
    }

    #[test]
    fn non_positive_counts_refused() {
        let n = ForceUnit::Newton;
        let nm = TorqueUnit::NewtonMetre;
        assert_eq!(
            AtiScaling::<f64>::new(0, 1, n, nm),
            Err(ScalingError::CountsPerForce { value: 0 })
        );
        assert_eq!(
            AtiScaling::<f64>::new(1, -5, n, nm),
            Err(ScalingError::CountsPerTorque { value: -5 })
        );
    }

    #[test]
    fn extreme_counts_stay_finite() {
        let s =
            AtiScaling::<f32>::new(1, 1, ForceUnit::KiloPoundForce, TorqueUnit::KiloNewtonMetre)
                .unwrap();
        let (f, t) = s.to_si(&[i32::MIN, i32::MAX, 0, i32::MIN, 0, 0]);
        assert!(f.iter().chain(t.iter()).all(|x| x.is_finite()));
    }
}
