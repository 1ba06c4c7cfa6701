//! The bench calibration of one built PTM unit (std only), the procedure of
//! `docs/ptm-calibration.md`: the bite block fixed in a jig, the robot carrying the PTM base to
//! greedily chosen poses ([`select_poses`]), the unit's raw readings there, and the bounded
//! Levenberg–Marquardt identification ([`calibrate`]) from the jig's drawing. Shared by the
//! `ptm_calibrate` example and the Table V experiment's calibrated PTM
//! ([`alignment`](super::alignment)).
//!
//! Random streams of `seed` ([`Noise::stream`]): 1 the candidate poses, 2 the jig drawing's
//! error, 3 the calibration readings (stream 0, `Noise::new(seed)`, is left to whoever draws
//! the unit).

use std::vec::Vec;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::ptm_unit::PtmUnit;
use super::sensors::PtmSensorConfig;
use crate::host::rng::Noise;
use crate::ptm::Geometry;
use crate::ptm::calibration::{
    Calibration, CalibrationDate, CalibrationError, CalibrationOptions, CalibrationSample,
    MAX_CANDIDATES, UnitCalibration, calibrate, observability, select_poses,
};

/// Poses used by default: the calibration's docs recommend 48–64 greedily chosen poses.
pub const DEFAULT_POSES: usize = 64;
/// Candidate poses the greedy selection chooses from (at most [`MAX_CANDIDATES`]).
pub const CANDIDATES: usize = 1000;
/// The candidates: within ± this of the nominal pose along each axis of {B}, mm ...
pub const CANDIDATE_MM: f64 = 15.0;
/// ... and ± this about each axis (Euler angles), degrees ...
pub const CANDIDATE_DEG: f64 = 10.0;
/// ... with every nominal string within ± this of its nominal length (the bench trajectory's
/// limit, 1 mm inside the ±19 mm stroke), mm.
pub const CANDIDATE_STROKE_MM: f64 = 18.0;
/// The jig's drawing is off the true jig by this translation (random direction), mm ...
pub const JIG_ERROR_MM: f64 = 0.5;
/// ... and this rotation (random axis), degrees.
pub const JIG_ERROR_DEG: f64 = 0.3;
/// Half-width of the box of the identified quadratic term, 1/mm (5 σ of the plant's bow).
pub const QUADRATIC_HALF_WIDTH_PER_MM: f64 = 2e-3;

/// The options of the identification: the defaults with the quadratic term identified.
///
/// ```
/// let o = endoctl::host::sim::ptm_bench::options();
/// assert_eq!(o.quadratic_half_width_per_mm, 2e-3);
/// ```
pub fn options() -> CalibrationOptions<f64> {
    CalibrationOptions {
        quadratic_half_width_per_mm: QUADRATIC_HALF_WIDTH_PER_MM,
        ..CalibrationOptions::default()
    }
}

/// `count` candidate anchor poses ᴮT_A about the nominal pose (see the constants).
pub fn candidates(nominal: &Geometry<f64>, count: usize, noise: &mut Noise) -> Vec<Isometry3<f64>> {
    let start = nominal.nominal_pose();
    let l0 = nominal.string_lengths(&start);
    let r = CANDIDATE_DEG.to_radians();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let t = Translation3::new(
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
            noise.uniform(-CANDIDATE_MM, CANDIDATE_MM),
        );
        let q = UnitQuaternion::from_euler_angles(
            noise.uniform(-r, r),
            noise.uniform(-r, r),
            noise.uniform(-r, r),
        );
        let rel = start * Isometry3::from_parts(t, q);
        let l = nominal.string_lengths(&rel);
        if l.iter()
            .zip(&l0)
            .all(|(a, b)| (a - b).abs() <= CANDIDATE_STROKE_MM)
        {
            out.push(rel);
        }
    }
    out
}

/// Which geometry and reading model the tracker uses: the Table V experiment's
/// ([`alignment`](super::alignment)) and the procedure's
/// ([`SurgeryConfig::ptm_choice`](super::surgery::SurgeryConfig::ptm_choice)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PtmChoice {
    /// Table I's geometry, the raw readings taken as lengths (the paper's PTM).
    #[default]
    Nominal,
    /// The unit's bench calibration ([`calibrate_unit`]): its geometry and its reading model.
    Calibrated,
}

impl PtmChoice {
    /// `"nominal"` or `"calibrated"` (the `ptm` key of the examples' rows).
    ///
    /// ```
    /// use endoctl::host::sim::ptm_bench::PtmChoice;
    /// assert_eq!(PtmChoice::Calibrated.label(), "calibrated");
    /// assert_eq!(PtmChoice::default(), PtmChoice::Nominal);
    /// ```
    pub fn label(self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::Calibrated => "calibrated",
        }
    }
}

/// The day the simulated bench calibrations are dated (any valid date: nothing checks it).
pub const CALIBRATION_DATE: Option<CalibrationDate> = CalibrationDate::new(2026, 12, 18);

/// The calibration `choice` asks for: `None` for [`PtmChoice::Nominal`]; for
/// [`PtmChoice::Calibrated`], `unit` calibrated on the bench ([`calibrate_unit`] with
/// [`DEFAULT_POSES`], the bench trajectory's jig, streams 1–3 of `seed`, dated
/// [`CALIBRATION_DATE`]). A calibration needs a built unit: `unit` `None` with
/// [`PtmChoice::Calibrated`] is [`CalibrationError::InvalidOptions`].
///
/// ```
/// use endoctl::host::sim::ptm_bench::{PtmChoice, calibration_for};
/// let g = endoctl::ptm::Geometry::<f64>::posterior();
/// assert_eq!(calibration_for(PtmChoice::Nominal, None, &g, 1), Ok(None));
/// assert!(calibration_for(PtmChoice::Calibrated, None, &g, 1).is_err());
/// ```
pub fn calibration_for(
    choice: PtmChoice,
    unit: Option<&PtmUnit>,
    nominal: &Geometry<f64>,
    seed: u64,
) -> Result<Option<UnitCalibration<f64>>, CalibrationError> {
    match (choice, unit) {
        (PtmChoice::Nominal, _) => Ok(None),
        (PtmChoice::Calibrated, Some(unit)) => {
            let date =
                CALIBRATION_DATE.ok_or(CalibrationError::InvalidOptions { field: "date" })?;
            let jig = super::ptm_accuracy::TrajectoryConfig::default().jig;
            calibrate_unit(unit, nominal, &jig, seed, DEFAULT_POSES, date).map(|b| Some(b.unit))
        }
        (PtmChoice::Calibrated, None) => Err(CalibrationError::InvalidOptions {
            field: "ptm.unit (no built unit to calibrate)",
        }),
    }
}

/// What [`calibrate_unit`] produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchCalibration {
    /// The identification.
    pub calibration: Calibration<f64>,
    /// What the controller keeps (serial, date, geometry, reading model).
    pub unit: UnitCalibration<f64>,
    /// The criterion ([`observability`]) of the chosen poses.
    pub observability: f64,
}

/// Calibrates `unit` on the bench (module docs): `poses` poses chosen from [`CANDIDATES`]
/// candidates about the `nominal` design, the readings quantised to the 20-bit step of
/// [`PtmSensorConfig`], the jig `jig` (ᴿT_A, mm) known from its drawing only within
/// [`JIG_ERROR_MM`] / [`JIG_ERROR_DEG`]. The calibration is recorded for the unit's serial on
/// `date`.
///
/// ```no_run
/// use endoctl::host::{rng::Noise, sim::{ptm_bench, ptm_unit::{PtmUnit, PtmUnitErrors}}};
/// use endoctl::nalgebra::Isometry3;
/// use endoctl::ptm::{Geometry, calibration::CalibrationDate};
/// let g = Geometry::<f64>::posterior();
/// let unit = PtmUnit::draw(&g, &PtmUnitErrors::default(), 1042, &mut Noise::new(1));
/// let jig = Isometry3::translation(250.0, 0.0, 200.0);
/// let date = CalibrationDate::new(2026, 12, 18).unwrap();
/// let b = ptm_bench::calibrate_unit(&unit, &g, &jig, 1, 64, date).unwrap();
/// assert_eq!(b.unit.serial, 1042);
/// assert!(b.calibration.residual_mm < 0.01);
/// ```
pub fn calibrate_unit(
    unit: &PtmUnit,
    nominal: &Geometry<f64>,
    jig: &Isometry3<f64>,
    seed: u64,
    poses: usize,
    date: CalibrationDate,
) -> Result<BenchCalibration, CalibrationError> {
    let mut jig_noise = Noise::stream(seed, 2);
    let jig_error = Isometry3::from_parts(
        Translation3::from(JIG_ERROR_MM * jig_noise.direction()),
        UnitQuaternion::from_scaled_axis(JIG_ERROR_DEG.to_radians() * jig_noise.direction()),
    );
    let jig_guess = jig * jig_error;
    let options = options();
    let rel = candidates(
        nominal,
        CANDIDATES.min(MAX_CANDIDATES),
        &mut Noise::stream(seed, 1),
    );
    // ᴿT_B = ᴿT_A · ᴮT_A⁻¹: where the robot puts the base (exact: the encoders).
    let bases: Vec<_> = rel.iter().map(|p| jig * p.inverse()).collect();
    let mut chosen = std::vec![0usize; poses];
    let n = select_poses(&bases, nominal, &jig_guess, &options, &mut chosen)?;
    chosen.truncate(n);
    let picked: Vec<_> = chosen
        .iter()
        .filter_map(|&i| bases.get(i).copied())
        .collect();
    let criterion = observability(&picked, nominal, &jig_guess, &options);
    let quantum = PtmSensorConfig::default().quantum_mm;
    let mut read = Noise::stream(seed, 3);
    let samples: Vec<_> = chosen
        .iter()
        .filter_map(|&i| Some((rel.get(i)?, bases.get(i)?)))
        .map(|(rel, base)| {
            let raw = unit
                .read(rel, &mut read)
                .map(|x| (x / quantum).round() * quantum);
            CalibrationSample::new(*base, raw)
        })
        .collect();
    let calibration = calibrate(&samples, nominal, &jig_guess, &options)?;
    let unit_cal = UnitCalibration::new(
        unit.serial(),
        date,
        &calibration,
        u32::try_from(n).unwrap_or(u32::MAX),
    )?;
    Ok(BenchCalibration {
        calibration,
        unit: unit_cal,
        observability: criterion,
    })
}
