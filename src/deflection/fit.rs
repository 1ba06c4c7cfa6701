//! Identification of a file's (λ, φ, l_vta) from measured deflections by bounded
//! Levenberg–Marquardt.
//!
//! Each [`DeflectionSample`] is one lateral load: a force `force_n` applied to the file at
//! `l_unin_mm` from the fluted root and the deflection `deflection_mm` it produced, along the same
//! axis and with the same sign convention as [`FileModel::deflection`]. The residual of a sample is
//! r = δ − F (λ + φ l³/(l_vta − l)), and [`fit`] minimizes Σ r² over the box given by
//! [`FitBounds`]; l_ata and the activation threshold are taken from the starting model.
//!
//! # Algorithm (bounded work, no allocation)
//!
//! Each iteration makes one pass over the samples to accumulate the 3×3 normal equations JᵀJ and
//! Jᵀr, then solves the Marquardt-damped system (JᵀJ + μ diag(JᵀJ)) Δ = Jᵀr (in the Jacobi-scaled
//! form, by Cholesky), projects p + Δ onto the box and evaluates the new residual (one more pass).
//! A step that does not lower the residual is retried with μ × 10, at most [`MAX_DAMPING_TRIES`]
//! times; an accepted step divides μ by 10. Bounds are enforced by projection, with an active set:
//! a parameter at a bound whose gradient points out of the box is held for that iteration, so the
//! others still take a full Gauss–Newton step. A parameter with equal lower and upper bounds is
//! fixed. The work is therefore at most `max_iterations × (MAX_DAMPING_TRIES + 1) + 2` passes over
//! the slice.
//!
//! The run has converged when an accepted step lowered the residual by less than
//! `cost_tolerance` (relative), or moved every parameter by less than `step_tolerance` times
//! (|p| + bound width), or when no free parameter can move (every gradient points out of the box),
//! or when even the most damped step cannot lower the residual (a minimum to working precision).
//! Reaching `max_iterations` first is reported as `converged: false`, with the best point found.
//!
//! The iteration itself is the crate's one bounded Levenberg–Marquardt (crate-private
//! `linalg::bounded_lm`), which the PTM calibration
//! ([`ptm::calibration`](crate::ptm::calibration)) runs on its 9 unknowns; this module owns the
//! model (residual, normal equations), the checks and the report.

use core::convert::Infallible;

use nalgebra::{Matrix3, Vector3};

use super::{DeflectionError, FileModel, compliance_raw};
use crate::linalg::bounded_lm::{Outcome, Settings, check_iteration, default_tolerances, minimize};
use crate::linalg::damping::project;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// Largest number of damping increases (μ × 10) tried in one iteration before the run stops as
/// unable to lower the residual.
pub const MAX_DAMPING_TRIES: u32 = 32;

/// Upper limit of [`FitOptions::max_iterations`] (F14). The fit is not part of the tick, but its
/// work must stay bounded wherever it runs: at most 1,000 × ([`MAX_DAMPING_TRIES`] + 1) + 2 =
/// 33,002 passes over the samples, 10 times the default cap (100).
pub const MAX_FIT_ITERATIONS: u32 = 1_000;

/// One identification measurement: a lateral force at a known uninserted length and the
/// deflection it caused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DeflectionSample<T: Real> {
    /// Where the force acts: distance from the fluted root along +z of {F}, mm, in [0, l_ata].
    pub l_unin_mm: T,
    /// Lateral force applied to the file along one lateral axis of {F}, N (signed).
    pub force_n: T,
    /// Deflection measured along the same axis, mm; positive in the direction of a positive
    /// force (the file bends the way it is pushed).
    pub deflection_mm: T,
}

impl<T: Real> DeflectionSample<T> {
    /// A sample from its uninserted length (mm), force (N) and deflection (mm).
    ///
    /// ```
    /// use endoctl::deflection::DeflectionSample;
    /// // Table IV, canal A: 1 N at 13 mm from the fluted root bent the S1 file by 2.03 mm.
    /// let s = DeflectionSample::new(13.0, 1.0, 2.03);
    /// assert_eq!(s.deflection_mm, 2.03);
    /// ```
    pub fn new(l_unin_mm: T, force_n: T, deflection_mm: T) -> Self {
        Self {
            l_unin_mm,
            force_n,
            deflection_mm,
        }
    }
}

/// Box bounds `(low, high)` of the three parameters; `low == high` fixes a parameter.
///
/// Checked by [`FitBounds::new`] and again by [`fit`] (fields are public): finite, `low ≤ high`,
/// λ_low ≥ 0, φ_low > 0, and (in [`fit`]) l_vta_low > l_ata of the starting model.
///
/// ```
/// use endoctl::deflection::FitBounds;
/// let mut b = FitBounds::<f64>::protaper();
/// b.lambda_mm_per_n = (0.05, 0.05); // hold λ at 0.05 mm/N
/// assert!(FitBounds::new((0.2, 0.1), (1e-4, 1.0), (16.0, 100.0)).is_err()); // misordered
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct FitBounds<T: Real> {
    /// Bounds of λ, mm/N.
    pub lambda_mm_per_n: (T, T),
    /// Bounds of φ, 1/(N·mm).
    pub phi_per_n_mm: (T, T),
    /// Bounds of l_vta, mm.
    pub l_vta_mm: (T, T),
}

impl<T: Real> FitBounds<T> {
    /// Validated bounds for λ (mm/N), φ (1/(N·mm)) and l_vta (mm).
    ///
    /// ```
    /// use endoctl::deflection::FitBounds;
    /// let b = FitBounds::new((0.0, 0.2), (1e-4, 1.0), (15.5, 100.0)).unwrap();
    /// assert_eq!(b.l_vta_mm, (15.5, 100.0));
    /// ```
    pub fn new(
        lambda_mm_per_n: (T, T),
        phi_per_n_mm: (T, T),
        l_vta_mm: (T, T),
    ) -> Result<Self, DeflectionError> {
        let b = Self {
            lambda_mm_per_n,
            phi_per_n_mm,
            l_vta_mm,
        };
        b.check(T::zero())?;
        Ok(b)
    }

    /// The bounds used for the ProTaper preset: λ in [0, 0.15] mm/N (the range the spec names as
    /// indistinguishable on Table IV), φ in [1e-4, 1] 1/(N·mm), l_vta in [15.5, 200] mm (apex at
    /// least 0.5 mm past the 15 mm flutes).
    ///
    /// ```
    /// use endoctl::deflection::FitBounds;
    /// assert_eq!(FitBounds::<f32>::protaper().lambda_mm_per_n, (0.0, 0.15));
    /// ```
    pub fn protaper() -> Self {
        Self {
            lambda_mm_per_n: (T::zero(), lit(0.15)),
            phi_per_n_mm: (lit(1e-4), T::one()),
            l_vta_mm: (lit(15.5), lit(200.0)),
        }
    }

    /// Checks the bounds against a model with fluted length `l_ata_mm` (0 skips the l_vta–l_ata
    /// check).
    fn check(&self, l_ata_mm: T) -> Result<(), DeflectionError> {
        let one = |field, (lo, hi): (T, T), min_low: T, strict: bool| {
            let low_ok = if strict { lo > min_low } else { lo >= min_low };
            if lo.is_finite() && hi.is_finite() && lo <= hi && low_ok {
                Ok(())
            } else {
                Err(DeflectionError::InvalidBounds {
                    field,
                    low: to_f32(lo),
                    high: to_f32(hi),
                })
            }
        };
        one("lambda_mm_per_n", self.lambda_mm_per_n, T::zero(), false)?;
        one("phi_per_n_mm", self.phi_per_n_mm, T::zero(), true)?;
        one("l_vta_mm", self.l_vta_mm, l_ata_mm, true)
    }

    fn low(&self) -> Vector3<T> {
        Vector3::new(self.lambda_mm_per_n.0, self.phi_per_n_mm.0, self.l_vta_mm.0)
    }

    fn high(&self) -> Vector3<T> {
        Vector3::new(self.lambda_mm_per_n.1, self.phi_per_n_mm.1, self.l_vta_mm.1)
    }
}

/// Settings of [`fit_with`]. Build with [`FitOptions::default`] and adjust fields.
///
/// ```
/// use endoctl::deflection::FitOptions;
/// let mut o = FitOptions::<f64>::default();
/// o.max_iterations = 20;
/// assert_eq!(o.max_iterations, 20);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct FitOptions<T: Real> {
    /// Iteration cap (one Jacobian pass each); at least 1, at most [`MAX_FIT_ITERATIONS`] (F14).
    /// Default 100.
    pub max_iterations: u32,
    /// Stop when an accepted step lowers the residual sum of squares by less than this fraction.
    /// Default 1e-14 for `f64`, 1e-6 for `f32`.
    pub cost_tolerance: T,
    /// Stop when an accepted step moves every parameter by less than this fraction of
    /// (|p| + bound width). Default 1e-12 for `f64`, 1e-6 for `f32`.
    pub step_tolerance: T,
    /// Initial Marquardt damping μ (dimensionless, relative to diag(JᵀJ)); > 0. Default 1e-3.
    pub initial_damping: T,
}

impl<T: Real> Default for FitOptions<T> {
    fn default() -> Self {
        let (cost_tolerance, step_tolerance) = default_tolerances();
        Self {
            max_iterations: 100,
            cost_tolerance,
            step_tolerance,
            initial_damping: lit(1e-3),
        }
    }
}

impl<T: Real> FitOptions<T> {
    fn check(&self) -> Result<(), DeflectionError> {
        check_iteration(
            self.max_iterations,
            MAX_FIT_ITERATIONS,
            self.cost_tolerance,
            self.step_tolerance,
            self.initial_damping,
        )
        .map_err(|field| DeflectionError::InvalidOptions { field })
    }
}

/// The outcome of an identification run.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct FitReport<T: Real> {
    /// The identified model (l_ata and threshold from the starting model), inside the bounds.
    pub model: FileModel<T>,
    /// Residual sum of squares Σ (δ − model)² over the samples, mm².
    pub rss_mm2: T,
    /// Largest |δ − model| over the samples, mm.
    pub max_residual_mm: T,
    /// Iterations performed (Jacobian passes), ≤ `max_iterations`.
    pub iterations: u32,
    /// Whether a stopping criterion was met before the iteration cap (module docs).
    pub converged: bool,
}

/// Identifies (λ, φ, l_vta) from `samples` inside `bounds`, starting from `initial` (projected onto
/// the bounds), with [`FitOptions::default`]. See the module docs for the algorithm.
///
/// Refused: fewer samples than free parameters, a non-finite sample, a sample with l_unin outside
/// [0, l_ata], bounds that [`FitBounds::new`] would refuse or with l_vta_low ≤ l_ata, a free
/// parameter that no sample excites.
///
/// ```
/// use endoctl::deflection::{fit, DeflectionSample, FileModel, FitBounds};
/// let truth = FileModel::new(0.08, 0.02, 30.0, 15.0).unwrap();
/// let samples: Vec<_> = (0..15)
///     .map(|i| {
///         let l = f64::from(i);
///         DeflectionSample::new(l, 1.0, truth.compliance(l))
///     })
///     .collect();
/// let start = FileModel::new(0.01, 0.05, 60.0, 15.0).unwrap();
/// let report = fit(&samples, &FitBounds::protaper(), &start).unwrap();
/// assert!(report.converged && report.rss_mm2 < 1e-20);
/// assert!((report.model.l_vta_mm() - 30.0).abs() < 1e-6);
/// ```
pub fn fit<T: Real>(
    samples: &[DeflectionSample<T>],
    bounds: &FitBounds<T>,
    initial: &FileModel<T>,
) -> Result<FitReport<T>, DeflectionError> {
    fit_with(samples, bounds, initial, &FitOptions::default())
}

/// [`fit`] with explicit [`FitOptions`].
///
/// ```
/// use endoctl::deflection::{fit_with, DeflectionSample, FileModel, FitBounds, FitOptions};
/// let samples = [(13.0, 1.0, 2.03), (12.0, 1.0, 1.45), (11.0, 1.0, 1.14), (10.0, 1.0, 0.81)]
///     .map(|(l, f, d)| DeflectionSample::new(l, f, d));
/// let mut options = FitOptions::default();
/// options.max_iterations = 1;
/// let r = fit_with(&samples, &FitBounds::protaper(), &FileModel::protaper_s1(), &options).unwrap();
/// assert_eq!(r.iterations, 1);
/// ```
pub fn fit_with<T: Real>(
    samples: &[DeflectionSample<T>],
    bounds: &FitBounds<T>,
    initial: &FileModel<T>,
    options: &FitOptions<T>,
) -> Result<FitReport<T>, DeflectionError> {
    options.check()?;
    let l_ata = initial.l_ata_mm();
    bounds.check(l_ata)?;
    let lo = bounds.low();
    let hi = bounds.high();
    let fixed = lo.zip_map(&hi, |a, b| if a == b { T::one() } else { T::zero() });
    let free_count = fixed.iter().filter(|f| **f == T::zero()).count();
    let needed = u32::try_from(free_count.max(1)).unwrap_or(u32::MAX);
    let count = u32::try_from(samples.len()).unwrap_or(u32::MAX);
    if count < needed {
        return Err(DeflectionError::TooFewSamples {
            samples: count,
            needed,
        });
    }
    for (i, s) in samples.iter().enumerate() {
        let index = u32::try_from(i).unwrap_or(u32::MAX);
        if !(s.l_unin_mm.is_finite() && s.force_n.is_finite() && s.deflection_mm.is_finite()) {
            return Err(DeflectionError::NonFiniteSample { index });
        }
        if !(s.l_unin_mm >= T::zero() && s.l_unin_mm <= l_ata) {
            return Err(DeflectionError::SampleOutOfRange {
                index,
                l_unin_mm: to_f32(s.l_unin_mm),
                l_ata_mm: to_f32(l_ata),
            });
        }
    }

    let start = Vector3::new(
        initial.lambda_mm_per_n(),
        initial.phi_per_n_mm(),
        initial.l_vta_mm(),
    );
    let p = project(start, &lo, &hi);
    let cost = rss(samples, &p);
    if !cost.is_finite() {
        return Err(DeflectionError::NonFiniteResidual);
    }
    // A free parameter whose Jacobian column vanishes is not determined by the samples. Whether a
    // column vanishes does not depend on p (φ > 0 and l_vta > l inside the box).
    let (a0, _) = normal_equations(samples, &p);
    let names = ["lambda_mm_per_n", "phi_per_n_mm", "l_vta_mm"];
    for ((d, f), field) in a0.diagonal().iter().zip(fixed.iter()).zip(names) {
        if *f == T::zero() && !(*d > T::zero()) {
            return Err(DeflectionError::Unidentifiable { field });
        }
    }

    let settings = Settings {
        lo,
        hi,
        width: hi - lo,
        fixed: [0, 1, 2].map(|i| fixed.get(i).is_some_and(|f| *f != T::zero())),
        max_iterations: options.max_iterations,
        max_damping_tries: MAX_DAMPING_TRIES,
        initial_damping: options.initial_damping,
        cost_tolerance: options.cost_tolerance,
        step_tolerance: options.step_tolerance,
    };
    let Ok(Outcome {
        x: p,
        cost,
        iterations,
        converged,
    }) = minimize(
        &settings,
        p,
        cost,
        |x| Ok::<_, Infallible>(normal_equations(samples, x)),
        |x| Some(rss(samples, x)),
    );

    let model = FileModel::new(p.x, p.y, p.z, l_ata)?.with_threshold(initial.threshold_n())?;
    let max_residual_mm = samples
        .iter()
        .map(|s| residual(s, &p).abs())
        .fold(T::zero(), |m, r| if r > m { r } else { m });
    Ok(FitReport {
        model,
        rss_mm2: cost,
        max_residual_mm,
        iterations,
        converged,
    })
}

/// δ − F k_defl(l) at parameters p = (λ, φ, l_vta).
fn residual<T: Real>(s: &DeflectionSample<T>, p: &Vector3<T>) -> T {
    s.deflection_mm - s.force_n * compliance_raw(p.x, p.y, p.z, s.l_unin_mm)
}

/// Σ r², mm².
fn rss<T: Real>(samples: &[DeflectionSample<T>], p: &Vector3<T>) -> T {
    samples.iter().fold(T::zero(), |acc, s| {
        let r = residual(s, p);
        acc + r * r
    })
}

/// JᵀJ and Jᵀr, with J the Jacobian of the model F k_defl(l) with respect to (λ, φ, l_vta) and
/// r = δ − model: the Gauss–Newton step Δ solves JᵀJ Δ = Jᵀr.
fn normal_equations<T: Real>(
    samples: &[DeflectionSample<T>],
    p: &Vector3<T>,
) -> (Matrix3<T>, Vector3<T>) {
    let mut a = Matrix3::zeros();
    let mut g = Vector3::zeros();
    for s in samples {
        let l = s.l_unin_mm;
        let f = s.force_n;
        let gap = p.z - l;
        let c = l * l * l / gap;
        let j = Vector3::new(f, f * c, -f * p.y * c / gap);
        let r = s.deflection_mm - f * (p.x + p.y * c);
        a += j * j.transpose();
        g += j * r;
    }
    (a, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    // F14: the fit's loop bound: the limit + 1 refused, the limit accepted.
    #[test]
    fn max_iterations_has_an_upper_limit() {
        let mut o = FitOptions::<f64>::default();
        assert!(o.max_iterations <= MAX_FIT_ITERATIONS);
        o.max_iterations = MAX_FIT_ITERATIONS;
        assert_eq!(o.check(), Ok(()));
        o.max_iterations = MAX_FIT_ITERATIONS + 1;
        assert_eq!(
            o.check(),
            Err(DeflectionError::InvalidOptions {
                field: "max_iterations"
            })
        );
        let o = FitOptions::<f32> {
            max_iterations: MAX_FIT_ITERATIONS + 1,
            ..Default::default()
        };
        assert!(o.check().is_err());
    }

    /// Samples of `truth` at l = 0..14 mm and two force levels, with an optional deterministic
    /// perturbation of amplitude `noise` mm.
    fn synthetic<T: Real>(truth: &FileModel<T>, noise: f64) -> [DeflectionSample<T>; 30] {
        let mut out = [DeflectionSample::new(T::zero(), T::zero(), T::zero()); 30];
        for (i, s) in out.iter_mut().enumerate() {
            let l = lit::<T>((i % 15) as f64);
            let f = lit::<T>(if i < 15 { 1.0 } else { -0.6 });
            // A fixed pseudo-random sequence in [−1, 1].
            let e = ((i as f64 * 12.9898).sin() * 43758.5453).rem_euclid(1.0) * 2.0 - 1.0;
            *s = DeflectionSample::new(l, f, f * truth.compliance(l) + lit(noise * e));
        }
        out
    }

    fn model<T: Real>(lambda: f64, phi: f64, l_vta: f64) -> FileModel<T> {
        FileModel::new(lit(lambda), lit(phi), lit(l_vta), lit(15.0)).unwrap()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-12)
    }

    fn as_f64<T: Real>(m: &FileModel<T>) -> (f64, f64, f64) {
        let c = |x: T| -> f64 { x.to_subset_unchecked() };
        (c(m.lambda_mm_per_n()), c(m.phi_per_n_mm()), c(m.l_vta_mm()))
    }

    fn recovers_noiseless<T: Real>(tol: f64) {
        let truth = model::<T>(0.08, 0.02, 30.0);
        let samples = synthetic(&truth, 0.0);
        for start in [
            model(0.0, 0.1, 100.0),
            model(0.15, 0.001, 16.0),
            FileModel::protaper_s1(),
        ] {
            let r = fit(&samples, &FitBounds::protaper(), &start).unwrap();
            assert!(r.converged, "{r:?}");
            let (l, p, v) = as_f64(&r.model);
            assert!((l - 0.08).abs() < tol, "lambda {l}");
            assert!(rel(p, 0.02) < tol, "phi {p}");
            assert!(rel(v, 30.0) < tol, "l_vta {v}");
            assert!(r.iterations <= FitOptions::<T>::default().max_iterations);
            assert_eq!(r.model.l_ata_mm(), lit(15.0));
        }
    }

    #[test]
    fn recovers_noiseless_f64() {
        recovers_noiseless::<f64>(1e-8);
    }

    #[test]
    fn recovers_noiseless_f32() {
        recovers_noiseless::<f32>(1e-4);
    }

    fn recovers_with_noise<T: Real>() {
        // ±0.01 mm on deflections of 0.1–4 mm.
        let truth = model::<T>(0.08, 0.02, 30.0);
        let samples = synthetic(&truth, 0.01);
        let r = fit(&samples, &FitBounds::protaper(), &model(0.0, 0.1, 100.0)).unwrap();
        assert!(r.converged);
        let (l, p, v) = as_f64(&r.model);
        assert!((l - 0.08).abs() < 0.02, "lambda {l}");
        assert!(rel(p, 0.02) < 0.1, "phi {p}");
        assert!(rel(v, 30.0) < 0.1, "l_vta {v}");
        // The residual is at the noise level: 30 samples of at most 0.01 mm.
        let rss: f64 = r.rss_mm2.to_subset_unchecked();
        assert!(rss < 30.0 * 1e-4, "rss {rss}");
        let max: f64 = r.max_residual_mm.to_subset_unchecked();
        assert!(max < 0.02, "max {max}");
        // No worse than the truth itself (it is a least-squares optimum).
        let at_truth: f64 = rss_of(&samples, &truth).to_subset_unchecked();
        assert!(rss <= at_truth * (1.0 + 1e-4));
    }

    fn rss_of<T: Real>(samples: &[DeflectionSample<T>], m: &FileModel<T>) -> T {
        rss(
            samples,
            &Vector3::new(m.lambda_mm_per_n(), m.phi_per_n_mm(), m.l_vta_mm()),
        )
    }

    #[test]
    fn recovers_with_noise_f64() {
        recovers_with_noise::<f64>();
    }

    #[test]
    fn recovers_with_noise_f32() {
        recovers_with_noise::<f32>();
    }

    fn respects_bounds<T: Real>() {
        let l = lit::<T>;
        let truth = model::<T>(0.08, 0.02, 30.0);
        let samples = synthetic(&truth, 0.0);
        // The truth lies outside: λ above, l_vta below the box.
        let bounds =
            FitBounds::new((l(0.1), l(0.3)), (l(1e-4), l(1.0)), (l(35.0), l(80.0))).unwrap();
        let r = fit(&samples, &bounds, &model(0.0, 0.5, 200.0)).unwrap();
        let m = r.model;
        assert_eq!(m.lambda_mm_per_n(), l(0.1));
        assert_eq!(m.l_vta_mm(), l(35.0));
        assert!(m.phi_per_n_mm() >= l(1e-4) && m.phi_per_n_mm() <= l(1.0));
        assert!(r.converged);
        // φ is the best φ for the pinned λ and l_vta: nudging it either way costs residual.
        for k in [0.999, 1.001] {
            let nudged = FileModel::new(l(0.1), m.phi_per_n_mm() * l(k), l(35.0), l(15.0)).unwrap();
            assert!(rss_of(&samples, &nudged) >= r.rss_mm2);
        }
        // Fixed parameters stay exactly where they are fixed.
        let fixed =
            FitBounds::new((l(0.05), l(0.05)), (l(1e-4), l(1.0)), (l(15.5), l(200.0))).unwrap();
        let r = fit(&samples, &fixed, &model(0.0, 0.1, 100.0)).unwrap();
        assert_eq!(r.model.lambda_mm_per_n(), l(0.05));
        assert!(r.converged);
        // All fixed: one sample is enough and the report is the model's residual.
        let all =
            FitBounds::new((l(0.08), l(0.08)), (l(0.02), l(0.02)), (l(30.0), l(30.0))).unwrap();
        let r = fit(&samples[..1], &all, &FileModel::protaper_s1()).unwrap();
        assert_eq!(r.model, truth);
        assert!(r.converged);
    }

    #[test]
    fn respects_bounds_f64() {
        respects_bounds::<f64>();
    }

    #[test]
    fn respects_bounds_f32() {
        respects_bounds::<f32>();
    }

    fn rejects<T: Real>() {
        let l = lit::<T>;
        let start = FileModel::<T>::protaper_s1();
        let b = FitBounds::<T>::protaper();
        let good = synthetic(&model::<T>(0.08, 0.02, 30.0), 0.0);
        assert_eq!(
            fit(&good[..2], &b, &start),
            Err(DeflectionError::TooFewSamples {
                samples: 2,
                needed: 3
            })
        );
        assert_eq!(
            fit(&[], &b, &start),
            Err(DeflectionError::TooFewSamples {
                samples: 0,
                needed: 3
            })
        );
        let mut two_free = b;
        two_free.lambda_mm_per_n = (l(0.0), l(0.0));
        assert!(fit(&good[..2], &two_free, &start).is_ok());
        for field in 0..3 {
            let mut bad = good;
            let s = &mut bad[7];
            match field {
                0 => s.l_unin_mm = lit::<T>(f64::NAN),
                1 => s.force_n = T::one() / T::zero(),
                _ => s.deflection_mm = -T::one() / T::zero(),
            }
            assert_eq!(
                fit(&bad, &b, &start),
                Err(DeflectionError::NonFiniteSample { index: 7 })
            );
        }
        for out in [-0.001, 15.001] {
            let mut bad = good;
            bad[3].l_unin_mm = l(out);
            match fit(&bad, &b, &start) {
                Err(DeflectionError::SampleOutOfRange {
                    index: 3, l_ata_mm, ..
                }) => assert_eq!(l_ata_mm, 15.0),
                other => panic!("{other:?}"),
            }
        }
        // Bad bounds: misordered, non-finite, outside the model's domain.
        let bad_bounds = [
            ((0.2, 0.1), (1e-4, 1.0), (16.0, 100.0), "lambda_mm_per_n"),
            ((-0.1, 0.1), (1e-4, 1.0), (16.0, 100.0), "lambda_mm_per_n"),
            (
                (0.0, f64::NAN),
                (1e-4, 1.0),
                (16.0, 100.0),
                "lambda_mm_per_n",
            ),
            ((0.0, 0.1), (0.0, 1.0), (16.0, 100.0), "phi_per_n_mm"),
            (
                (0.0, 0.1),
                (1e-4, f64::INFINITY),
                (16.0, 100.0),
                "phi_per_n_mm",
            ),
            ((0.0, 0.1), (1e-4, 1.0), (0.0, 100.0), "l_vta_mm"),
        ];
        for (a, p, v, field) in bad_bounds {
            let pair = |(x, y): (f64, f64)| (l(x), l(y));
            match FitBounds::new(pair(a), pair(p), pair(v)) {
                Err(DeflectionError::InvalidBounds { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        // l_vta_low must lie beyond the starting model's flutes; public fields are re-checked.
        let mut inside = b;
        inside.l_vta_mm = (l(15.0), l(100.0));
        assert!(matches!(
            fit(&good, &inside, &start),
            Err(DeflectionError::InvalidBounds {
                field: "l_vta_mm",
                ..
            })
        ));
        let mut nan = b;
        nan.phi_per_n_mm.1 = lit::<T>(f64::NAN);
        assert!(fit(&good, &nan, &start).is_err());
        // Bad options.
        let o = FitOptions::<T> {
            max_iterations: 0,
            ..Default::default()
        };
        assert_eq!(
            fit_with(&good, &b, &start, &o),
            Err(DeflectionError::InvalidOptions {
                field: "max_iterations"
            })
        );
        let o = FitOptions::<T> {
            initial_damping: l(0.0),
            ..Default::default()
        };
        assert!(fit_with(&good, &b, &start, &o).is_err());
        let o = FitOptions::<T> {
            cost_tolerance: lit::<T>(f64::NAN),
            ..Default::default()
        };
        assert!(fit_with(&good, &b, &start, &o).is_err());
        // No excitation: zero forces determine nothing; l = 0 only determines λ.
        let zero = [DeflectionSample::new(l(5.0), l(0.0), l(0.1)); 4];
        assert_eq!(
            fit(&zero, &b, &start),
            Err(DeflectionError::Unidentifiable {
                field: "lambda_mm_per_n"
            })
        );
        let root = [DeflectionSample::new(l(0.0), l(1.0), l(0.1)); 4];
        assert_eq!(
            fit(&root, &b, &start),
            Err(DeflectionError::Unidentifiable {
                field: "phi_per_n_mm"
            })
        );
        let e = fit(&root, &b, &start).unwrap_err();
        assert!(format!("{e}").contains("phi_per_n_mm"));
    }

    #[test]
    fn rejects_f64() {
        rejects::<f64>();
    }

    #[test]
    fn rejects_f32() {
        rejects::<f32>();
    }

    fn iteration_cap<T: Real>() {
        let samples = synthetic(&model::<T>(0.08, 0.02, 30.0), 0.0);
        let start = model::<T>(0.0, 0.5, 200.0);
        let o = FitOptions::<T> {
            max_iterations: 2,
            ..Default::default()
        };
        let r = fit_with(&samples, &FitBounds::protaper(), &start, &o).unwrap();
        assert!(r.iterations <= 2);
        assert!(!r.converged);
        // The best point so far is returned, and it is better than the start.
        assert!(r.rss_mm2 < rss_of(&samples, &start));
    }

    #[test]
    fn iteration_cap_f64() {
        iteration_cap::<f64>();
    }

    #[test]
    fn iteration_cap_f32() {
        iteration_cap::<f32>();
    }
}
