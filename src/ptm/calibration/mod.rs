//! PTM calibration: identifies a built unit's geometry and its potentiometers' reading model from
//! robot poses (no_std, no allocation, bounded work).
//!
//! # The bench procedure and the model
//! The bite block is clamped in a jig, so the anchor points are fixed in the robot's base frame.
//! The robot moves the PTM base {B} through N poses ᴿT_B(k) (flange pose from the encoders × the
//! CAD flange→{B} transform, treated as exact, mm) and the six strings are read at each pose.
//! The reading of string i at pose k is modelled as
//!
//! raw_ik = o_i + g_i d_ik + c_i (d_ik − m_i)²,  d_ik = ‖p_i − ᴿT_B(k) b_i‖,
//!
//! with p_i the anchor point in the robot frame (mm), b_i the base point in {B} (mm), o_i an
//! offset (mm), g_i a gain (≈ 1; also absorbs the elastic stretch of the string under its spring
//! tension), c_i an optional quadratic nonlinearity (1/mm) and m_i the string's nominal length at
//! the nominal pose ([`Geometry::nominal_pose`] of the nominal geometry; a constant, not
//! identified). [`Calibration::correct`] inverts this model: it turns raw readings into the
//! geometric lengths d the [`Tracker`](super::Tracker) needs.
//!
//! # Algorithm (bounded work, no allocation)
//! The strings decouple: string i's readings depend only on its own unknowns
//! (p_i, b_i, o_i, g_i[, c_i]): 8 unknowns, or 9 with the quadratic term. [`calibrate`] therefore
//! runs six independent bounded Levenberg–Marquardt fits on 9 × 9 normal equations, with the same
//! iteration as [`deflection::fit`](crate::deflection::fit) (one copy, the crate-private
//! `linalg::bounded_lm`): per iteration one pass over the samples
//! accumulates JᵀJ and Jᵀr; the Jacobi-scaled, Marquardt-damped system is solved by Cholesky;
//! the step is projected onto the box; a step that does not lower the residual is retried with
//! μ × 10 (at most [`MAX_DAMPING_TRIES`] times). Parameters at a bound whose gradient points out of
//! the box are held for that iteration (active set); a zero half-width fixes a parameter (the
//! quadratic term by default). The work is at most 6 × `max_iterations` ×
//! ([`MAX_DAMPING_TRIES`] + 1) + 12 passes over the samples, each O(1) per sample.
//!
//! The start is the nominal geometry placed by the jig's drawing (`jig_guess`): p_i =
//! `jig_guess` · a_i, b_i nominal, o = 0, g = 1, c = 0, and the box is that start ± the half-widths
//! of [`CalibrationOptions`]. Internally the offset coordinate is the reading's bias at the
//! reference length, β_i = o_i + (g_i − 1) m_i (the reading at d = m_i minus m_i): the columns
//! of 1 and d (≈ 50 mm ± 15 mm) are nearly parallel, those of 1 and d − m are not, which keeps the
//! normal equations well scaled (in `f32` too). The offset box applies to β; the reported o_i is
//! β_i − (g_i − 1) m_i, so |o_i| ≤ offset half-width + gain half-width × m_i.
//!
//! A string whose column-scaled JᵀJ at the start has a reciprocal condition number below
//! [`CalibrationOptions::min_reciprocal_condition`] is refused as [`CalibrationError::Singular`]
//! (all poses alike, translations only, ...).
//!
//! # The gauge
//! The measurements see only p_i (robot frame) and b_i ({B}, the CAD frame through which the
//! encoders place {B}, so the bases stay in {B}). The anchor frame {A} is a choice: [`calibrate`]
//! defines it by the jig pose ᴿT_A that best maps the nominal anchors onto the identified p_i
//! (Kabsch: a 3 × 3 SVD, nalgebra's, which builds without std), and reports a_i = (ᴿT_A)⁻¹ p_i.
//! Any other choice X (a_i' = X a_i) would give ᴮT_A' = ᴮT_A X⁻¹ and ᴿT_A' = ᴿT_A X⁻¹, so the
//! PTM's estimate of the base pose ᴿT_B = ᴿT_A (ᴮT_A)⁻¹ and everything measured through it is
//! invariant to the gauge; this one keeps the calibrated {A} as close as possible (least squares)
//! to the drawing's, so a registration ({A}→{P}) made against the drawing stays meaningful, and it
//! does not depend on `jig_guess` (only the start does).
//!
//! # Observability and how many poses
//! [`observability`] reports the worst, over strings, reciprocal condition number of the
//! column-scaled JᵀJ for a set of poses; [`select_poses`] picks poses greedily from candidates by
//! D-optimality. The weakest direction is moving an anchor along its string while the offset
//! compensates: it is seen only through the change of the string's direction, i.e. to second order
//! in the angular spread of the poses, which is why the poses must use the whole stroke and tilt.
//! Measured on a synthetic unit (test `poses_needed`: points off the drawing by up to 0.3 mm per
//! coordinate, offsets ±0.2 mm, gains 1 ± 0.003, 3.3 µm pot noise; poses greedily chosen from 400
//! candidates within ±15 mm / ±10° of the nominal pose inside the ±19 mm stroke; largest errors
//! over the strings; "tracker" is the mean 3-D error of the tooth located in {B} over 100 fresh
//! poses with noise-free readings, i.e. the calibration's own contribution):
//!
//! | N (greedy) | criterion | points across string | along string | offsets | tracker |
//! |-----------:|----------:|---------------------:|-------------:|--------:|--------:|
//! |  8 | 4.8e-6 | 0.024 mm | 0.146 mm | 0.085 mm | 0.011 mm |
//! | 12 | 2.9e-5 | 0.019 mm | 0.111 mm | 0.080 mm | 0.012 mm |
//! | 16 | 4.2e-5 | 0.020 mm | 0.050 mm | 0.043 mm | 0.009 mm |
//! | 24 | 5.1e-5 | 0.019 mm | 0.047 mm | 0.026 mm | 0.007 mm |
//! | 32 | 5.2e-5 | 0.011 mm | 0.064 mm | 0.044 mm | 0.004 mm |
//! | 48 | 5.4e-5 | 0.010 mm | 0.026 mm | 0.018 mm | 0.003 mm |
//! | 64 | 5.2e-5 | 0.006 mm | 0.044 mm | 0.021 mm | 0.005 mm |
//! | 128 | 4.1e-5 | 0.005 mm | 0.019 mm | 0.013 mm | 0.002 mm |
//!
//! The same N drawn at random from the candidates: criterion 7.8e-9 / 3.1e-6 / 2.4e-5 and
//! tracker 0.24 / 0.022 / 0.006 mm at N = 8 / 16 / 64. 8 poses (9 with the quadratic term) are the
//! algebraic minimum; the criterion saturates near 5e-5 from about 24 greedy poses (it is a
//! ratio: past that point λ_max grows with λ_min), after which the errors fall like 1/√N.
//! With noisy readings the tracker error is about 0.016 mm whatever N ≥ 16: that is the noise
//! floor (the true geometry gives the same), not the calibration. **Use 48–64 greedily chosen
//! poses** (the tests use 64); the along-string coordinate of each point stays the least certain
//! (0.02–0.07 mm at 64 poses), but it is exactly the combination the tracker is least sensitive to.
//!
//! # Not modelled
//! Errors of the encoders and of the CAD flange→{B} transform (ᴿT_B is taken as exact; such
//! errors are absorbed partly into b_i), string sag, the exit point moving with the string's
//! direction (pulley or eyelet radius), hysteresis, temperature, and nonlinearity beyond the
//! quadratic term. They show in [`Calibration::string_rms_mm`] above the noise level.

mod error;
mod gauge;
mod lm;
mod observability;
mod reading;
#[cfg(test)]
mod tests;
mod unit;

use nalgebra::{Isometry3, Vector3};

pub use error::CalibrationError;
pub use lm::MAX_DAMPING_TRIES;
pub use observability::{MAX_CANDIDATES, observability, select_poses};
pub use reading::ReadingModel;
pub use unit::{CalibrationDate, UnitCalibration};

use lm::{PARAMS, QUAD, Vec9};

use super::{Geometry, STRINGS};
use crate::linalg::bounded_lm::{check_iteration, default_tolerances};
use crate::num::Real;
use crate::num::lit;

/// Upper limit of [`CalibrationOptions::max_iterations`] (F14): at most 6 × 1,000 ×
/// ([`MAX_DAMPING_TRIES`] + 1) + 12 passes over the samples, 10 times the default cap.
pub const MAX_CALIBRATION_ITERATIONS: u32 = 1_000;

/// One bench measurement: the PTM base's pose from the encoders and the six raw readings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CalibrationSample<T: Real> {
    /// ᴿT_B: the PTM base {B} expressed in the robot's base frame (a point p_B of {B} is at
    /// `base_pose * p_B` in the robot frame), translation mm. Treated as exact.
    pub base_pose: Isometry3<T>,
    /// The raw readings of strings s1..s6, mm (what the acquisition board reports, before
    /// [`Calibration::correct`]); longer = string pulled out.
    pub lengths_mm: [T; STRINGS],
}

impl<T: Real> CalibrationSample<T> {
    /// A sample from the base pose (robot frame, mm) and the six raw readings (mm).
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::calibration::CalibrationSample;
    /// let s = CalibrationSample::new(Isometry3::translation(300.0, 0.0, 200.0), [50.0f64; 6]);
    /// assert_eq!(s.lengths_mm[3], 50.0);
    /// ```
    pub fn new(base_pose: Isometry3<T>, lengths_mm: [T; STRINGS]) -> Self {
        Self {
            base_pose,
            lengths_mm,
        }
    }
}

/// Settings of [`calibrate`]. Build with [`CalibrationOptions::default`] and adjust fields; checked
/// by [`CalibrationOptions::validate`] (and again by every function taking them).
///
/// ```
/// use endoctl::ptm::calibration::CalibrationOptions;
/// let mut o = CalibrationOptions::<f64>::default();
/// o.quadratic_half_width_per_mm = 1e-3; // identify c_i within ±0.001 /mm
/// assert!(o.validate().is_ok());
/// o.gain_half_width = 1.5;
/// assert!(o.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct CalibrationOptions<T: Real> {
    /// Iteration cap of each string's fit; at least 1, at most [`MAX_CALIBRATION_ITERATIONS`].
    /// Default 100.
    pub max_iterations: u32,
    /// Stop when an accepted step lowers a string's residual sum of squares by less than this
    /// fraction. Default 1e-14 (`f64`), 1e-6 (`f32`).
    pub cost_tolerance: T,
    /// Stop when an accepted step moves every parameter by less than this fraction of
    /// (|x| + box width). Default 1e-12 (`f64`), 1e-6 (`f32`).
    pub step_tolerance: T,
    /// Initial Marquardt damping μ (relative to diag(JᵀJ)); > 0. Default 1e-3.
    pub initial_damping: T,
    /// Half-width of the box around the start of every anchor and base coordinate, mm; ≥ 0
    /// (0 fixes the points at the drawing's). Default 3 mm.
    pub point_half_width_mm: T,
    /// Half-width of the box of each string's offset, mm, applied to the bias at the reference
    /// length β_i = o_i + (g_i − 1) m_i (module docs); ≥ 0. Default 5 mm.
    pub offset_half_width_mm: T,
    /// Half-width of the box of each gain around 1 (dimensionless); in [0, 1). Default 0.05.
    pub gain_half_width: T,
    /// Half-width of the box of each quadratic coefficient around 0, 1/mm; ≥ 0. 0 (the default)
    /// does not identify it (c = 0, 8 unknowns per string).
    pub quadratic_half_width_per_mm: T,
    /// Smallest accepted reciprocal condition number of a string's column-scaled JᵀJ at the start
    /// (below: [`CalibrationError::Singular`]); in [0, 1). Default 1e-12 (`f64`), 1e-6 (`f32`).
    pub min_reciprocal_condition: T,
}

impl<T: Real> Default for CalibrationOptions<T> {
    fn default() -> Self {
        let wide = T::default_epsilon() < lit(1e-10);
        let (cost_tolerance, step_tolerance) = default_tolerances();
        Self {
            max_iterations: 100,
            cost_tolerance,
            step_tolerance,
            initial_damping: lit(1e-3),
            point_half_width_mm: lit(3.0),
            offset_half_width_mm: lit(5.0),
            gain_half_width: lit(0.05),
            quadratic_half_width_per_mm: T::zero(),
            min_reciprocal_condition: lit(if wide { 1e-12 } else { 1e-6 }),
        }
    }
}

impl<T: Real> CalibrationOptions<T> {
    /// Checks every field's domain (see the fields); the error names the first bad field.
    ///
    /// ```
    /// use endoctl::ptm::calibration::{CalibrationError, CalibrationOptions};
    /// let mut o = CalibrationOptions::<f32>::default();
    /// assert_eq!(o.validate(), Ok(()));
    /// o.max_iterations = 0;
    /// assert_eq!(o.validate(), Err(CalibrationError::InvalidOptions { field: "max_iterations" }));
    /// ```
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let bad = |field| Err(CalibrationError::InvalidOptions { field });
        let non_negative = |x: T| x.is_finite() && x >= T::zero();
        check_iteration(
            self.max_iterations,
            MAX_CALIBRATION_ITERATIONS,
            self.cost_tolerance,
            self.step_tolerance,
            self.initial_damping,
        )
        .or_else(bad)?;
        if !non_negative(self.point_half_width_mm) {
            return bad("point_half_width_mm");
        }
        if !non_negative(self.offset_half_width_mm) {
            return bad("offset_half_width_mm");
        }
        if !(non_negative(self.gain_half_width) && self.gain_half_width < T::one()) {
            return bad("gain_half_width");
        }
        if !non_negative(self.quadratic_half_width_per_mm) {
            return bad("quadratic_half_width_per_mm");
        }
        if !(non_negative(self.min_reciprocal_condition)
            && self.min_reciprocal_condition < T::one())
        {
            return bad("min_reciprocal_condition");
        }
        Ok(())
    }

    /// The box half-widths in parameter order (p, b, β, g, c).
    fn half_widths(&self) -> Vec9<T> {
        let p = self.point_half_width_mm;
        Vec9::from([
            p,
            p,
            p,
            p,
            p,
            p,
            self.offset_half_width_mm,
            self.gain_half_width,
            self.quadratic_half_width_per_mm,
        ])
    }
}

/// The identified unit. Apply [`Calibration::correct`] to the raw readings and track with
/// [`Calibration::geometry`](Calibration#structfield.geometry).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct Calibration<T: Real> {
    /// The calibrated geometry: anchors a_i in the calibrated {A} (module docs: the gauge), bases
    /// b_i in {B}, mm.
    pub geometry: Geometry<T>,
    /// Offsets o_i, mm: the reading at zero geometric length if the model held there.
    pub offset_mm: [T; STRINGS],
    /// Gains g_i (dimensionless, ≈ 1): reading mm per geometric mm.
    pub gain: [T; STRINGS],
    /// Quadratic coefficients c_i, 1/mm (0 when not identified); a positive c_i reads long on both
    /// sides of m_i.
    pub quadratic_per_mm: [T; STRINGS],
    /// The reference lengths m_i of the quadratic term, mm: the nominal geometry's string lengths
    /// at its nominal pose (constants, not identified).
    pub reference_mm: [T; STRINGS],
    /// ᴿT_A: the calibrated anchor frame {A} in the robot frame during the calibration (the jig),
    /// translation mm. The anchor points in the robot frame are `jig * a_i`.
    pub jig: Isometry3<T>,
    /// RMS reading residual of each string over the samples, mm.
    pub string_rms_mm: [T; STRINGS],
    /// RMS reading residual over all strings and samples, mm (≈ the potentiometers' noise when
    /// the model fits).
    pub residual_mm: T,
    /// Levenberg–Marquardt iterations of each string's fit.
    pub iterations: [u32; STRINGS],
    /// Whether every string's fit met a stopping criterion before the iteration cap.
    pub converged: bool,
}

impl<T: Real> Calibration<T> {
    /// The potentiometers' reading model alone (o, g, c, m), what a controller keeps beside the
    /// geometry ([`UnitCalibration`]).
    pub fn reading_model(&self) -> ReadingModel<T> {
        ReadingModel {
            offset_mm: self.offset_mm,
            gain: self.gain,
            quadratic_per_mm: self.quadratic_per_mm,
            reference_mm: self.reference_mm,
        }
    }

    /// The reading model: the raw readings (mm) the unit gives for geometric lengths `lengths`
    /// (mm), raw_i = o_i + g_i d_i + c_i (d_i − m_i)². The inverse of [`Calibration::correct`];
    /// [`ReadingModel::reading`].
    pub fn reading(&self, lengths: &[T; STRINGS]) -> [T; STRINGS] {
        self.reading_model().reading(lengths)
    }

    /// The geometric lengths d_i (mm) of raw readings (mm): [`ReadingModel::correct`] of
    /// [`Calibration::reading_model`].
    ///
    /// ```
    /// # use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion};
    /// # use endoctl::ptm::Geometry;
    /// # use endoctl::ptm::calibration::{calibrate, CalibrationOptions, CalibrationSample};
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
    /// let raw = [55.0; 6];
    /// let d = cal.correct(&raw).unwrap();
    /// assert!((d[0] - (55.0 - 0.1) / 1.002).abs() < 1e-6);
    /// assert!(cal.correct(&[f64::NAN; 6]).is_err());
    /// ```
    pub fn correct(&self, raw: &[T; STRINGS]) -> Result<[T; STRINGS], CalibrationError> {
        self.reading_model().correct(raw)
    }
}

/// What the fits start from: validated options, the start of each string, the reference lengths.
struct Setup<T: Real> {
    start: [Vec9<T>; STRINGS],
    reference: [T; STRINGS],
    half: Vec9<T>,
    held: [bool; PARAMS],
    /// Free parameters per string.
    free: usize,
}

impl<T: Real> Setup<T> {
    fn new(
        nominal: &Geometry<T>,
        jig_guess: &Isometry3<T>,
        options: &CalibrationOptions<T>,
    ) -> Result<Self, CalibrationError> {
        options.validate()?;
        if !finite_pose(jig_guess) {
            return Err(CalibrationError::NonFiniteJig);
        }
        let reference = nominal.string_lengths(&nominal.nominal_pose());
        let mut start = [Vec9::zeros(); STRINGS];
        for ((x, a), b) in start.iter_mut().zip(nominal.anchors()).zip(nominal.bases()) {
            let p = jig_guess.transform_point(&(*a).into());
            *x = Vec9::from([p.x, p.y, p.z, b.x, b.y, b.z, T::zero(), T::one(), T::zero()]);
        }
        let half = options.half_widths();
        let held = half.data.0[0].map(|h| h == T::zero());
        let free = held.iter().filter(|h| !**h).count();
        Ok(Self {
            start,
            reference,
            half,
            held,
            free,
        })
    }
}

/// Whether a pose's translation and quaternion are finite.
fn finite_pose<T: Real>(pose: &Isometry3<T>) -> bool {
    crate::num::all_finite(pose.translation.vector.iter())
        && crate::num::all_finite(pose.rotation.coords.iter())
}

/// Identifies the unit's anchor points, base points and reading model from bench samples, starting
/// from `nominal` placed by `jig_guess` (ᴿT_A of the jig's drawing, robot frame, mm). See the
/// module docs for the model, the algorithm and the gauge of the returned geometry.
///
/// Refused: invalid options, a non-finite jig guess or sample, fewer samples than unknowns per
/// string (8, or 9 with the quadratic term), a string the samples do not determine
/// ([`CalibrationError::Singular`]), calibrated points [`Geometry::new`] refuses.
///
/// ```
/// use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
/// use endoctl::ptm::Geometry;
/// use endoctl::ptm::calibration::{calibrate, CalibrationOptions, CalibrationSample};
/// let nominal = Geometry::<f64>::posterior();
/// // The built unit: base point 2 is 0.3 mm off the drawing, string 4 reads 0.2 mm long.
/// let mut bases = *nominal.bases();
/// bases[2] += Vector3::new(0.0, 0.3, 0.0);
/// let unit = Geometry::new(*nominal.anchors(), bases).unwrap();
/// let jig = Isometry3::translation(250.0, 20.0, 150.0);
/// let samples: Vec<_> = (0..60)
///     .map(|i| {
///         let f = f64::from(i);
///         let rel = nominal.nominal_pose() * Isometry3::from_parts(
///             Translation3::new(8.0 * (0.7 * f).sin(), 8.0 * (1.3 * f).sin(), 8.0 * (1.9 * f).cos()),
///             UnitQuaternion::from_euler_angles(
///                 0.15 * (0.5 * f).sin(), 0.15 * (1.1 * f).cos(), 0.15 * (2.3 * f).sin()),
///         );
///         let mut raw = unit.string_lengths(&rel);
///         raw[3] += 0.2;
///         CalibrationSample::new(jig * rel.inverse(), raw)
///     })
///     .collect();
/// let cal = calibrate(&samples, &nominal, &jig, &CalibrationOptions::default()).unwrap();
/// assert!(cal.converged && cal.residual_mm < 1e-9);
/// assert!((cal.geometry.bases()[2] - bases[2]).norm() < 1e-6);
/// assert!((cal.offset_mm[3] - 0.2).abs() < 1e-6);
/// ```
pub fn calibrate<T: Real>(
    samples: &[CalibrationSample<T>],
    nominal: &Geometry<T>,
    jig_guess: &Isometry3<T>,
    options: &CalibrationOptions<T>,
) -> Result<Calibration<T>, CalibrationError> {
    let setup = Setup::new(nominal, jig_guess, options)?;
    let count = u32::try_from(samples.len()).unwrap_or(u32::MAX);
    let needed = u32::try_from(setup.free.max(1)).unwrap_or(u32::MAX);
    if count < needed {
        return Err(CalibrationError::TooFewSamples {
            samples: count,
            needed,
        });
    }
    for (i, s) in samples.iter().enumerate() {
        if !(finite_pose(&s.base_pose) && crate::num::all_finite(s.lengths_mm.iter())) {
            return Err(CalibrationError::NonFiniteSample {
                index: u32::try_from(i).unwrap_or(u32::MAX),
            });
        }
    }

    let mut points = [Vector3::zeros(); STRINGS];
    let mut bases = [Vector3::zeros(); STRINGS];
    let mut offset_mm = [T::zero(); STRINGS];
    let mut gain = [T::one(); STRINGS];
    let mut quadratic_per_mm = [T::zero(); STRINGS];
    let mut string_rms_mm = [T::zero(); STRINGS];
    let mut iterations = [0u32; STRINGS];
    let mut converged = true;
    let mut total = T::zero();
    let n: T = lit(samples.len() as f64);
    for (string, (x0, &m)) in setup.start.iter().zip(&setup.reference).enumerate() {
        let fit = lm::fit_string(samples, string, m, x0, &setup.half, options)?;
        let [px, py, pz, bx, by, bz, beta, g, c] = fit.x.data.0[0];
        let slots = (
            points.get_mut(string),
            bases.get_mut(string),
            offset_mm.get_mut(string),
            gain.get_mut(string),
            quadratic_per_mm.get_mut(string),
            string_rms_mm.get_mut(string),
            iterations.get_mut(string),
        );
        if let (Some(p), Some(b), Some(o), Some(gi), Some(ci), Some(rms), Some(it)) = slots {
            *p = Vector3::new(px, py, pz);
            *b = Vector3::new(bx, by, bz);
            *o = beta - (g - T::one()) * m;
            *gi = g;
            *ci = if setup.held.get(QUAD).copied().unwrap_or(true) {
                T::zero()
            } else {
                c
            };
            *rms = (fit.rss / n).sqrt();
            *it = fit.iterations;
        }
        converged &= fit.converged;
        total += fit.rss;
    }
    let jig = gauge::fit_rigid(nominal.anchors(), &points)?;
    let anchors = points.map(|p| jig.inverse_transform_point(&p.into()).coords);
    let geometry = Geometry::new(anchors, bases)?;
    Ok(Calibration {
        geometry,
        offset_mm,
        gain,
        quadratic_per_mm,
        reference_mm: setup.reference,
        jig,
        string_rms_mm,
        residual_mm: (total / (n * lit(STRINGS as f64))).sqrt(),
        iterations,
        converged,
    })
}
