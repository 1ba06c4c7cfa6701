//! File flexibility, layer 2: the NiTi file as a tapered cantilever beam (docs/system.md §5). This
//! module owns the file model ([`FileModel`]: the uninserted length estimated from the wrench,
//! Eq. 15, and the lateral deflection, Eq. 25), its identification from measured deflections
//! ([`fit`], bounded Levenberg–Marquardt with fixed-size normal equations) and the ProTaper S1
//! preset. It uses layer 1 (`num`), nalgebra and the [`Wrench`] type of `ft`.
//!
//! # Frame, lengths and signs
//!
//! Everything is in the file frame {F}: origin at the top (root) of the fluted part, +z along the
//! file toward the tip. Lengths `l` are measured from that root along +z, mm. The fluted part is
//! `l_ata` long (15 mm for ProTaper) and is approximated by a cone whose virtual apex lies at
//! `l_vta > l_ata` (Eq. 12): d(l) = d_max (l_vta − l)/l_vta.
//!
//! When the file is stuck in the canal, the canal entrance touches it at `l_unin` (the uninserted
//! length) and applies a lateral force f = (f_x, f_y) *to the file* (the sign of
//! [`Wrench`]). A force at (0, 0, l) gives the torque τ = (0, 0, l) × f = (−l f_y, l f_x, 0) about
//! the origin of {F}, hence Eq. 15: l_unin = |τ_lat| / |f_lat|. An axial component f_z acts on the
//! axis and adds no lateral torque.
//!
//! The compliance at the contact is k_defl(l) = λ + φ l³/(l_vta − l), mm/N (Eq. 25), and the
//! deflection per lateral axis is δ_x = f_x k_defl(l_unin), δ_y = f_y k_defl(l_unin), mm.
//! **δ has the sign of the force acting on the file**: the file bends the way it is pushed. The
//! flexibility compensator (docs/system.md §6, Eq. 24) moves the robot by +k_f δ, i.e. with the push,
//! which straightens the file over the canal entrance.
//!
//! ```
//! use endoctl::deflection::FileModel;
//! use endoctl::ft::Wrench;
//! use endoctl::nalgebra::Vector3;
//!
//! let s1 = FileModel::<f64>::protaper_s1();
//! // The canal entrance pushes the file with 0.5 N along +x, 12 mm below the fluted root.
//! let f = Vector3::new(0.5, 0.0, -0.2);
//! let w = Wrench::new(f, Vector3::new(0.0, 0.0, 12.0).cross(&f));
//! let d = s1.estimate(&w).unwrap();
//! assert!((d.l_unin_mm - 12.0).abs() < 1e-12);
//! assert!(d.delta_mm.x > 0.0 && d.delta_mm.y == 0.0); // bends the way it is pushed
//! ```
//!
//! # The ProTaper S1 preset: what comes from data, what is assumed
//!
//! The paper identifies λ, φ, l_vta per file from deflections under a 1 N lateral load at
//! l_unin = 0..14 mm but prints no numbers; we do not have those measurements. The only S1 data
//! are the 16 ground-truth deflections of Table IV (l_unin = 10..13 mm, 0.3..1.0 N).
//!
//! - `l_ata` = 15 mm: ProTaper's fluted length, given by the paper (docs/system.md §5, Table IV).
//! - threshold 0.03 N: the paper's activation threshold of Eq. 15.
//! - φ and l_vta: **fitted** by [`fit`] (bounded Levenberg–Marquardt, least squares) to the
//!   Table IV ground-truth column, with λ held at the chosen value.
//! - λ = 0: **a choice**, not a measurement. Table IV samples only l_unin = 10..13 mm, where the
//!   λ term is small against φ l³/(l_vta − l), and a change of λ is absorbed by φ and l_vta.
//!   Fitting with λ held at 0, 0.05, 0.10, 0.15 mm/N gives residual sums of squares 0.05712,
//!   0.05788, 0.05885, 0.06010 mm² and largest errors 0.1465, 0.1470, 0.1475, 0.1480 mm
//!   (λ = 0.5 mm/N: 0.0833 mm², 0.1514 mm): the data barely prefer any value in 0..0.15 mm/N.
//!   With λ free in [0, 0.15] mm/N the bounded fit goes to the bound λ = 0, so λ = 0 is the
//!   least-squares answer of the data we have. It also keeps the paper's Fig. 11 claim that,
//!   without the compensator (k_f = 0.02), deep insertion is fast and oscillating: the
//!   misalignment dynamics m_a δ̈ + (b_a + m_a k_f) δ̇ + (k_f b_a + k_a/k_defl) δ = 0 with m_a 0.4,
//!   b_a 40, k_a 0.8 are underdamped only for k_defl below about 8·10⁻⁴ mm/N. With λ = 0 the
//!   deepest Fig. 11 insertion (14 mm, l_unin = 1 mm, k_defl = 6.7·10⁻⁴ mm/N) is; with any
//!   λ ≥ 8·10⁻⁴ mm/N no depth is. The price: k_defl(0) = 0, so code that divides by the
//!   compliance (Eq. 29) must guard l_unin = 0. A physical file has some shank and chuck
//!   compliance; identify λ from a load at small l_unin when such data exist.
//!
//! The preset's residual on Table IV is [`PROTAPER_S1_TABLE_IV_RSS_MM2`] (16 rows, mm²), its
//! largest error [`PROTAPER_S1_TABLE_IV_MAX_ERROR_MM`] (canal A, 0.3 N); the paper's own
//! estimates (its "est" column, from its own identification) differ from the ground truth by up to
//! 0.12 mm on the same rows. The model is linear in the force, while Table IV's deflection per
//! newton grows with the force at l_unin = 13 mm (1.43 mm/N at 0.3 N, 2.03 mm/N at 1 N); no
//! choice of parameters removes that part of the residual.

mod error;
mod fit;
mod sequence;

pub use error::DeflectionError;
pub use fit::{
    DeflectionSample, FitBounds, FitOptions, FitReport, MAX_DAMPING_TRIES, MAX_FIT_ITERATIONS, fit,
    fit_with,
};
pub use sequence::{FileSequence, MAX_FILES};

use nalgebra::Vector2;

use crate::ft::Wrench;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// Default activation threshold of the uninserted-length estimate (Eq. 15), N: the estimate is
/// computed only when |f_x| or |f_y| exceeds it. The paper's value.
pub const DEFAULT_THRESHOLD_N: f64 = 0.03;

/// ProTaper's fluted (actual taper) length l_ata, mm. Given by the paper.
pub const PROTAPER_L_ATA_MM: f64 = 15.0;

/// ProTaper S1 λ, mm/N: chosen, not measured (module docs: Table IV does not determine it; 0 is
/// the bounded least-squares optimum and keeps Fig. 11's behaviour).
pub const PROTAPER_S1_LAMBDA_MM_PER_N: f64 = 0.0;

/// ProTaper S1 φ, 1/(N·mm): fitted to Table IV's ground truth with λ = [`PROTAPER_S1_LAMBDA_MM_PER_N`].
pub const PROTAPER_S1_PHI_PER_N_MM: f64 = 0.033_502_64;

/// ProTaper S1 l_vta, mm: fitted to Table IV's ground truth with λ = [`PROTAPER_S1_LAMBDA_MM_PER_N`].
pub const PROTAPER_S1_L_VTA_MM: f64 = 51.305_71;

/// Residual sum of squares of the preset on the 16 Table IV ground-truth rows, mm².
pub const PROTAPER_S1_TABLE_IV_RSS_MM2: f64 = 0.057_118_8;

/// Largest |model − ground truth| of the preset over the 16 Table IV rows, mm.
pub const PROTAPER_S1_TABLE_IV_MAX_ERROR_MM: f64 = 0.146_457;

/// The tapered-beam flexibility model of one file (module docs), with the activation threshold of
/// its uninserted-length estimate.
///
/// Built once from validated parameters; every method is O(1), cannot fail and does not allocate.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FileModel<T: Real> {
    lambda: T,
    phi: T,
    l_vta: T,
    l_ata: T,
    threshold: T,
}

/// One deflection estimate (Eqs. 15 and 25).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Deflection<T: Real> {
    /// Uninserted length: distance from the root of the fluted part to the contact with the canal
    /// entrance, along +z of {F}, mm, in [0, l_ata].
    pub l_unin_mm: T,
    /// Lateral deflection (δ_x, δ_y) in {F}, mm. Same sign as the lateral force the canal applies
    /// to the file: the file bends the way it is pushed; the compensator moves the robot by
    /// +k_f δ.
    pub delta_mm: Vector2<T>,
}

impl<T: Real> FileModel<T> {
    /// Validates and builds a model: λ (mm/N), φ (1/(N·mm)), l_vta and l_ata (mm), with the
    /// default threshold [`DEFAULT_THRESHOLD_N`].
    ///
    /// Refused ([`DeflectionError::InvalidModel`]): a non-finite value, λ < 0, φ ≤ 0, l_ata ≤ 0,
    /// l_vta ≤ l_ata.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let m = FileModel::new(0.05, 0.02, 35.0, 15.0).unwrap();
    /// assert_eq!(m.compliance(0.0), 0.05);
    /// assert!(FileModel::new(0.05, 0.02, 14.0, 15.0).is_err()); // apex inside the flutes
    /// ```
    pub fn new(
        lambda_mm_per_n: T,
        phi_per_n_mm: T,
        l_vta_mm: T,
        l_ata_mm: T,
    ) -> Result<Self, DeflectionError> {
        let bad = |field, value: T| {
            Err(DeflectionError::InvalidModel {
                field,
                value: to_f32(value),
            })
        };
        // `!(x >= 0)` also refuses NaN (docs/faults.md F2).
        if !(lambda_mm_per_n.is_finite() && lambda_mm_per_n >= T::zero()) {
            return bad("lambda_mm_per_n", lambda_mm_per_n);
        }
        if !(phi_per_n_mm.is_finite() && phi_per_n_mm > T::zero()) {
            return bad("phi_per_n_mm", phi_per_n_mm);
        }
        if !(l_ata_mm.is_finite() && l_ata_mm > T::zero()) {
            return bad("l_ata_mm", l_ata_mm);
        }
        if !(l_vta_mm.is_finite() && l_vta_mm > l_ata_mm) {
            return bad("l_vta_mm", l_vta_mm);
        }
        Ok(Self {
            lambda: lambda_mm_per_n,
            phi: phi_per_n_mm,
            l_vta: l_vta_mm,
            l_ata: l_ata_mm,
            threshold: lit(DEFAULT_THRESHOLD_N),
        })
    }

    /// The same model with another activation threshold of the uninserted-length estimate, N
    /// (finite, ≥ 0). The estimate is active when |f_x| or |f_y| is strictly above it.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let m = FileModel::<f32>::protaper_s1().with_threshold(0.05).unwrap();
    /// assert_eq!(m.threshold_n(), 0.05);
    /// assert!(FileModel::<f32>::protaper_s1().with_threshold(-1.0).is_err());
    /// ```
    pub fn with_threshold(self, threshold_n: T) -> Result<Self, DeflectionError> {
        if !(threshold_n.is_finite() && threshold_n >= T::zero()) {
            return Err(DeflectionError::InvalidModel {
                field: "threshold_n",
                value: to_f32(threshold_n),
            });
        }
        Ok(Self {
            threshold: threshold_n,
            ..self
        })
    }

    /// The ProTaper S1 preset: λ = [`PROTAPER_S1_LAMBDA_MM_PER_N`],
    /// φ = [`PROTAPER_S1_PHI_PER_N_MM`], l_vta = [`PROTAPER_S1_L_VTA_MM`],
    /// l_ata = [`PROTAPER_L_ATA_MM`], threshold [`DEFAULT_THRESHOLD_N`]. See the module docs for
    /// which numbers come from Table IV and which are choices.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let s1 = FileModel::<f64>::protaper_s1();
    /// assert_eq!(s1.l_ata_mm(), 15.0);
    /// // Table IV, canal A: l_unin = 13 mm, 1 N → 2.03 mm measured.
    /// assert!((s1.compliance(13.0) - 2.03).abs() < 0.15);
    /// ```
    pub fn protaper_s1() -> Self {
        // The constants satisfy `new`'s checks (tested); built directly so the preset is infallible.
        Self {
            lambda: lit(PROTAPER_S1_LAMBDA_MM_PER_N),
            phi: lit(PROTAPER_S1_PHI_PER_N_MM),
            l_vta: lit(PROTAPER_S1_L_VTA_MM),
            l_ata: lit(PROTAPER_L_ATA_MM),
            threshold: lit(DEFAULT_THRESHOLD_N),
        }
    }

    /// The same file shape with its compliance multiplied by `compliance_ratio` at every length:
    /// λ and φ scaled, l_vta, l_ata and the threshold kept. For another file of a sequence built
    /// from this one, `compliance_ratio` = (D_this / D_other)⁴ (the bending stiffness E·π D⁴/64
    /// grows with the fourth power of the diameter; the simulator's
    /// `host::sim::canal::FileSpec::stiffness_ratio` takes both diameters at mid-length of the
    /// flutes). An assumption, not a measurement: the paper identifies each file from its own
    /// deflections but prints no numbers (module docs), so the other ProTaper files are the S1
    /// fit scaled by their diameter.
    ///
    /// Refused ([`DeflectionError::InvalidModel`], field `"compliance_ratio"`): a ratio that is
    /// not finite and positive, or one that takes φ out of the finite range.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let s1 = FileModel::<f64>::protaper_s1();
    /// let stiffer = s1.scaled(0.25).unwrap();
    /// assert!((stiffer.compliance(12.0) - 0.25 * s1.compliance(12.0)).abs() < 1e-12);
    /// assert_eq!(s1.scaled(1.0).unwrap(), s1);
    /// assert!(s1.scaled(0.0).is_err() && s1.scaled(f64::NAN).is_err());
    /// ```
    pub fn scaled(self, compliance_ratio: T) -> Result<Self, DeflectionError> {
        let phi = self.phi * compliance_ratio;
        let lambda = self.lambda * compliance_ratio;
        if !(compliance_ratio.is_finite()
            && compliance_ratio > T::zero()
            && phi.is_finite()
            && phi > T::zero()
            && lambda.is_finite())
        {
            return Err(DeflectionError::InvalidModel {
                field: "compliance_ratio",
                value: to_f32(compliance_ratio),
            });
        }
        Ok(Self {
            lambda,
            phi,
            ..self
        })
    }

    /// λ, mm/N: the compliance at l = 0 (shank, chuck and handpiece).
    pub fn lambda_mm_per_n(&self) -> T {
        self.lambda
    }

    /// φ, 1/(N·mm): the scale of the fluted part's bending compliance.
    pub fn phi_per_n_mm(&self) -> T {
        self.phi
    }

    /// l_vta, mm: distance from the fluted root to the cone's virtual apex.
    pub fn l_vta_mm(&self) -> T {
        self.l_vta
    }

    /// l_ata, mm: the actual fluted length; the model is valid for 0 ≤ l ≤ l_ata.
    pub fn l_ata_mm(&self) -> T {
        self.l_ata
    }

    /// Activation threshold of the uninserted-length estimate, N.
    pub fn threshold_n(&self) -> T {
        self.threshold
    }

    /// Eq. 12: the file's diameter at `l_mm` relative to its diameter at the fluted root,
    /// d(l)/d_max = (l_vta − l)/l_vta (dimensionless; `l_mm` clamped to [0, l_ata]; NaN in, NaN
    /// out).
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let m = FileModel::new(0.0, 0.02, 30.0, 15.0).unwrap();
    /// assert_eq!(m.relative_diameter(15.0), 0.5);
    /// ```
    pub fn relative_diameter(&self, l_mm: T) -> T {
        let l = self.clamp_length(l_mm);
        (self.l_vta - l) / self.l_vta
    }

    /// Compliance at the contact, k_defl(l) = λ + φ l³/(l_vta − l), mm/N (Eq. 25).
    ///
    /// `l_unin_mm` is clamped to [0, l_ata], where the model is defined, so a finite input gives a
    /// finite, non-negative result at most k_defl(l_ata). A NaN input gives NaN: use
    /// [`FileModel::estimate`] on sensor data, which never returns a non-finite value.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let m = FileModel::<f64>::new(0.1, 0.02, 35.0, 15.0).unwrap();
    /// assert!((m.compliance(10.0) - (0.1 + 0.02 * 1000.0 / 25.0)).abs() < 1e-12);
    /// assert_eq!(m.compliance(20.0), m.compliance(15.0)); // clamped at l_ata
    /// ```
    pub fn compliance(&self, l_unin_mm: T) -> T {
        let l = self.clamp_length(l_unin_mm);
        compliance_raw(self.lambda, self.phi, self.l_vta, l)
    }

    /// Eq. 15: the uninserted length l_unin = |τ_lat| / |f_lat| from a wrench in {F} (the wrench
    /// the canal applies to the file, torque about the fluted root), mm, capped at l_ata.
    ///
    /// `None` (estimator inactive) when neither |f_x| nor |f_y| exceeds the threshold, or when a
    /// component of the wrench is not finite (F2).
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::Vector3;
    /// let s1 = FileModel::<f64>::protaper_s1();
    /// let f = Vector3::new(0.0, -0.4, 0.0);
    /// let at = |l: f64| Wrench::new(f, Vector3::new(0.0, 0.0, l).cross(&f));
    /// assert!((s1.uninserted_length(&at(11.0)).unwrap() - 11.0).abs() < 1e-12);
    /// assert_eq!(s1.uninserted_length(&at(40.0)), Some(15.0)); // capped at l_ata
    /// assert_eq!(s1.uninserted_length(&Wrench::zero()), None); // below the threshold
    /// ```
    pub fn uninserted_length(&self, wrench: &Wrench<T>) -> Option<T> {
        if !wrench.is_finite() {
            return None;
        }
        let f = Vector2::new(wrench.force.x, wrench.force.y);
        if !(f.x.abs() > self.threshold || f.y.abs() > self.threshold) {
            return None;
        }
        let tau = Vector2::new(wrench.torque.x, wrench.torque.y);
        let l = tau.norm() / f.norm();
        // Finite inputs above the threshold give a finite ratio unless the norms overflow; inf/inf
        // is NaN, which must not leave this function (a ratio of norms is otherwise ≥ 0).
        if !(l >= T::zero()) {
            return None;
        }
        Some(if l > self.l_ata { self.l_ata } else { l })
    }

    /// Eq. 25 per lateral axis: δ = f_lat · k_defl(l_unin), mm, with `force_lat_n` = (f_x, f_y),
    /// N, the lateral force the canal applies to the file. δ has the force's sign. `l_unin_mm` is
    /// clamped as in [`FileModel::compliance`].
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// use endoctl::nalgebra::Vector2;
    /// let m = FileModel::<f64>::new(0.1, 0.02, 35.0, 15.0).unwrap();
    /// let d = m.deflection(10.0, Vector2::new(0.5, -1.0));
    /// assert!((d.x - 0.5 * m.compliance(10.0)).abs() < 1e-12);
    /// assert!((d.y + m.compliance(10.0)).abs() < 1e-12);
    /// ```
    pub fn deflection(&self, l_unin_mm: T, force_lat_n: Vector2<T>) -> Vector2<T> {
        force_lat_n * self.compliance(l_unin_mm)
    }

    /// Eqs. 15 and 25 together: the uninserted length from the wrench, then the deflection from the
    /// wrench's lateral force at that length. `None` when the estimator is inactive (lateral force
    /// at or below the threshold) or the wrench is not finite; a returned value is always finite.
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::Vector3;
    /// let s1 = FileModel::<f32>::protaper_s1();
    /// let f = Vector3::new(0.3, 0.0, 0.0);
    /// let d = s1.estimate(&Wrench::new(f, Vector3::new(0.0, 0.0, 13.0).cross(&f))).unwrap();
    /// assert!((d.delta_mm.x - 0.43).abs() < 0.15); // Table IV, canal A, 0.3 N
    /// assert_eq!(s1.estimate(&Wrench::new(Vector3::new(f32::NAN, 0.0, 0.0), f)), None);
    /// ```
    pub fn estimate(&self, wrench: &Wrench<T>) -> Option<Deflection<T>> {
        let l_unin_mm = self.uninserted_length(wrench)?;
        let delta_mm = self.deflection(l_unin_mm, Vector2::new(wrench.force.x, wrench.force.y));
        if !crate::num::all_finite(delta_mm.iter()) {
            return None;
        }
        Some(Deflection {
            l_unin_mm,
            delta_mm,
        })
    }

    /// `l` clamped to [0, l_ata]; NaN stays NaN (both comparisons are false).
    fn clamp_length(&self, l: T) -> T {
        if l < T::zero() {
            T::zero()
        } else if l > self.l_ata {
            self.l_ata
        } else {
            l
        }
    }
}

/// k_defl(l) = λ + φ l³/(l_vta − l) without any check (callers guarantee l < l_vta).
#[inline]
pub(crate) fn compliance_raw<T: Real>(lambda: T, phi: T, l_vta: T, l: T) -> T {
    lambda + phi * l * l * l / (l_vta - l)
}

impl<T: Real> FileModel<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            lambda: T::ZERO,
            phi: T::ZERO,
            l_vta: T::ZERO,
            l_ata: T::ZERO,
            threshold: T::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn at<T: Real>(l: T, f: Vector3<T>) -> Wrench<T> {
        Wrench::new(f, Vector3::new(T::zero(), T::zero(), l).cross(&f))
    }

    fn validation<T: Real>() {
        let l = lit::<T>;
        assert!(FileModel::new(l(0.0), l(0.02), l(30.0), l(15.0)).is_ok());
        let cases = [
            (l(-0.01), l(0.02), l(30.0), l(15.0), "lambda_mm_per_n"),
            (
                lit::<T>(f64::NAN),
                l(0.02),
                l(30.0),
                l(15.0),
                "lambda_mm_per_n",
            ),
            (l(0.1), l(0.0), l(30.0), l(15.0), "phi_per_n_mm"),
            (
                l(0.1),
                T::max_value().unwrap() * l(2.0),
                l(30.0),
                l(15.0),
                "phi_per_n_mm",
            ),
            (l(0.1), l(0.02), l(30.0), l(0.0), "l_ata_mm"),
            (l(0.1), l(0.02), l(30.0), lit::<T>(f64::NAN), "l_ata_mm"),
            (l(0.1), l(0.02), l(15.0), l(15.0), "l_vta_mm"),
            (l(0.1), l(0.02), lit::<T>(f64::NAN), l(15.0), "l_vta_mm"),
        ];
        for (a, b, c, d, field) in cases {
            match FileModel::new(a, b, c, d) {
                Err(DeflectionError::InvalidModel { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        let m = FileModel::<T>::protaper_s1();
        assert!(m.with_threshold(lit::<T>(f64::NAN)).is_err());
        assert!(m.with_threshold(l(-0.001)).is_err());
        assert_eq!(m.with_threshold(l(0.0)).unwrap().threshold_n(), l(0.0));
        let e = m.with_threshold(l(-1.0)).unwrap_err();
        assert!(format!("{e}").contains("threshold_n"));
    }

    #[test]
    fn validation_f64() {
        validation::<f64>();
    }

    #[test]
    fn validation_f32() {
        validation::<f32>();
    }

    #[test]
    fn preset_constants_pass_validation() {
        let m = FileModel::new(
            PROTAPER_S1_LAMBDA_MM_PER_N,
            PROTAPER_S1_PHI_PER_N_MM,
            PROTAPER_S1_L_VTA_MM,
            PROTAPER_L_ATA_MM,
        )
        .unwrap();
        assert_eq!(m, FileModel::protaper_s1());
        let m32 = FileModel::<f32>::protaper_s1();
        assert_eq!(m32.l_ata_mm(), 15.0);
        assert_eq!(m32.threshold_n(), 0.03);
        assert_eq!(m32.lambda_mm_per_n(), PROTAPER_S1_LAMBDA_MM_PER_N as f32);
        assert_eq!(m32.phi_per_n_mm(), PROTAPER_S1_PHI_PER_N_MM as f32);
        assert_eq!(m32.l_vta_mm(), PROTAPER_S1_L_VTA_MM as f32);
    }

    fn compliance<T: Real>(tol: f64) {
        let l = lit::<T>;
        let m = FileModel::new(l(0.1), l(0.02), l(30.0), l(15.0)).unwrap();
        let close = |a: T, b: f64| (a - l(b)).abs() <= l(tol * b.abs().max(1.0));
        assert!(close(m.compliance(l(0.0)), 0.1));
        // 0.1 + 0.02 · 10³ / (30 − 10) and 0.1 + 0.02 · 15³ / (30 − 15).
        assert!(close(m.compliance(l(10.0)), 1.1));
        assert!(close(m.compliance(l(15.0)), 4.6));
        // Clamped outside [0, l_ata]; NaN propagates from the raw function.
        assert_eq!(m.compliance(l(-3.0)), m.compliance(l(0.0)));
        assert_eq!(m.compliance(l(1e30)), m.compliance(l(15.0)));
        assert!(!m.compliance(lit::<T>(f64::NAN)).is_finite());
        // Monotone: a longer free length is more compliant.
        let mut prev = m.compliance(l(0.0));
        for i in 1..=150 {
            let k = m.compliance(l(f64::from(i) * 0.1));
            assert!(k > prev);
            prev = k;
        }
        // Eq. 12.
        assert!(close(m.relative_diameter(l(0.0)), 1.0));
        assert!(close(m.relative_diameter(l(15.0)), 0.5));
        assert!(close(m.relative_diameter(l(99.0)), 0.5));
    }

    #[test]
    fn compliance_f64() {
        compliance::<f64>(1e-14);
    }

    #[test]
    fn compliance_f32() {
        compliance::<f32>(1e-6);
    }

    fn uninserted_length<T: Real>(tol: f64) {
        let l = lit::<T>;
        let m = FileModel::<T>::protaper_s1();
        // A force at a known l on either axis, with an axial component that must not matter.
        for (fx, fy, fz) in [(0.5, 0.0, 0.0), (0.0, -0.7, 0.3), (0.2, 0.9, -1.5)] {
            let f = Vector3::new(l(fx), l(fy), l(fz));
            for li in [0.0, 0.5, 7.0, 14.9, 15.0] {
                let got = m.uninserted_length(&at(l(li), f)).unwrap();
                assert!((got - l(li)).abs() <= l(tol * 15.0), "{li}: {got:?}");
            }
            // Beyond the flutes: capped at l_ata.
            assert_eq!(m.uninserted_length(&at(l(15.5), f)), Some(l(15.0)));
            assert_eq!(m.uninserted_length(&at(l(300.0), f)), Some(l(15.0)));
        }
        // Inactive at or below the threshold on both axes, active above it on one.
        let small = Vector3::new(l(0.029), l(-0.03), l(2.0));
        assert_eq!(m.uninserted_length(&at(l(5.0), small)), None);
        assert_eq!(m.estimate(&at(l(5.0), small)), None);
        let one = Vector3::new(l(0.0), l(-0.031), l(0.0));
        let got = m.uninserted_length(&at(l(5.0), one)).unwrap();
        assert!((got - l(5.0)).abs() <= l(tol * 15.0));
        // A configured threshold.
        let m2 = m.with_threshold(l(0.1)).unwrap();
        assert_eq!(m2.uninserted_length(&at(l(5.0), one)), None);
        // Non-finite input in any of the six components: inactive, never NaN.
        let good = at(l(5.0), Vector3::new(l(0.4), l(0.1), l(0.0)));
        for i in 0..6 {
            for bad in [
                lit::<T>(f64::NAN),
                T::one() / T::zero(),
                -T::one() / T::zero(),
            ] {
                let mut v = good.to_vector();
                v[i] = bad;
                let w = Wrench::from_vector(&v);
                assert_eq!(m.uninserted_length(&w), None, "component {i}");
                assert_eq!(m.estimate(&w), None, "component {i}");
            }
        }
        // Overflowing norms (inf/inf) do not leak a NaN.
        let huge = T::max_value().unwrap();
        let w = Wrench::new(
            Vector3::new(huge, huge, l(0.0)),
            Vector3::new(huge, huge, l(0.0)),
        );
        if let Some(x) = m.uninserted_length(&w) {
            assert!(x.is_finite() && x >= l(0.0) && x <= l(15.0));
        }
        if let Some(d) = m.estimate(&w) {
            assert!(d.delta_mm.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn uninserted_length_f64() {
        uninserted_length::<f64>(1e-14);
    }

    #[test]
    fn uninserted_length_f32() {
        uninserted_length::<f32>(1e-6);
    }

    fn deflection<T: Real>(tol: f64) {
        let l = lit::<T>;
        let m = FileModel::new(l(0.05), l(0.03), l(40.0), l(15.0)).unwrap();
        let k = m.compliance(l(12.0));
        let d = m.deflection(l(12.0), Vector2::new(l(0.6), l(-0.2)));
        assert!((d.x - l(0.6) * k).abs() <= l(tol));
        assert!((d.y + l(0.2) * k).abs() <= l(tol));
        // The sign follows the force on the file.
        assert!(d.x > l(0.0) && d.y < l(0.0));
        // estimate = deflection at the estimated length.
        let f = Vector3::new(l(-0.6), l(0.2), l(-0.5));
        let e = m.estimate(&at(l(12.0), f)).unwrap();
        assert!((e.l_unin_mm - l(12.0)).abs() <= l(tol * 15.0));
        assert!((e.delta_mm - Vector2::new(-d.x, -d.y)).norm() <= l(tol * 10.0));
        // Beyond the flutes the compliance is that of l_ata.
        let far = m.estimate(&at(l(40.0), f)).unwrap();
        assert_eq!(far.l_unin_mm, l(15.0));
        assert!((far.delta_mm.x - f.x * m.compliance(l(15.0))).abs() <= l(tol * 10.0));
    }

    #[test]
    fn deflection_f64() {
        deflection::<f64>(1e-13);
    }

    #[test]
    fn deflection_f32() {
        deflection::<f32>(1e-5);
    }
}
