//! Monte Carlo analysis of the pose error caused by string-length errors (Fig. 6; std only).
//!
//! Each draw adds an independent error, uniform in [`error_min_mm`, `error_max_mm`), to each of
//! the six true string lengths of the true pose, starts the Newton solver ([`Solver`]) from a
//! guess `guess_distance_mm` away from the true position in a random direction (same orientation),
//! and records the error of the solution. Errors are reported at two points, because the paper does not say where it measured
//! its position error:
//! - the origin of {A} (the PTM's pose output): ‖t̂ − t‖;
//! - the file tip as the tracker sees it relative to the tooth: ‖T̂⁻¹ p_tip − T⁻¹ p_tip‖ with
//!   p_tip fixed in {B} ([`Placement::tip_in_base_mm`](super::Placement::tip_in_base_mm)).
//!
//! The orientation error is the angle of R̂ Rᵀ. Draws are binned by their largest string error.
//! Each draw has its own random stream seeded by (seed, draw index), so results do not depend
//! on the number of threads.
//!
//! [`error_min_mm`]: MonteCarloSpec::error_min_mm
//! [`error_max_mm`]: MonteCarloSpec::error_max_mm
//! [`Solver`]: crate::ptm::Solver

use std::vec::Vec;

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rayon::prelude::*;

use super::{DesignError, non_negative, positive};
use crate::host::rng::Noise;
use crate::ptm::{Geometry, STRINGS, Solver};

/// Monte Carlo parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct MonteCarloSpec {
    /// Number of draws. Paper: 50,000.
    pub draws: usize,
    /// Smallest string error, mm. Paper: 0.
    pub error_min_mm: f64,
    /// Largest string error, mm (> min, or = min for a fixed error). Paper: 0.4.
    pub error_max_mm: f64,
    /// Give each error a random sign (errors then uniform in ±[min, max)); the largest string
    /// error is the largest magnitude. Paper: false (errors in [0, 0.4) mm as stated).
    pub random_sign: bool,
    /// Distance of the initial guess from the true position, mm. Paper: 20.
    pub guess_distance_mm: f64,
    /// The true pose ᴮT_A.
    pub truth: Isometry3<f64>,
    /// The file tip, mm in {B}.
    pub tip_in_base_mm: Vector3<f64>,
    /// Newton tolerance on the length residual, mm. Paper: 1e-10.
    pub tolerance_mm: f64,
    /// Newton iteration cap.
    pub max_iterations: u32,
    /// Width of the bins of the largest string error, mm.
    pub bin_mm: f64,
    /// Seed of the random streams.
    pub seed: u64,
    /// Worker threads (0: rayon's default).
    pub threads: usize,
}

impl MonteCarloSpec {
    /// The paper's analysis at `truth` with the tip at `tip_in_base_mm`: 50,000 draws, errors
    /// uniform in [0, 0.4) mm, guess 20 mm away, tolerance 1e-10 mm, bins of 0.02 mm.
    ///
    /// ```
    /// use endoctl::host::ptm_design::{MonteCarloSpec, Placement};
    /// let p = Placement::table_i();
    /// let s = MonteCarloSpec::paper(p.anchor_pose(&[0.0, 0.0, 14.0].into(), 0.0, 0.0), p.tip_in_base_mm());
    /// assert_eq!(s.draws, 50_000);
    /// ```
    pub fn paper(truth: Isometry3<f64>, tip_in_base_mm: Vector3<f64>) -> Self {
        Self {
            draws: 50_000,
            error_min_mm: 0.0,
            error_max_mm: 0.4,
            random_sign: false,
            guess_distance_mm: 20.0,
            truth,
            tip_in_base_mm,
            tolerance_mm: 1e-10,
            max_iterations: 100,
            bin_mm: 0.02,
            seed: 1,
            threads: 0,
        }
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), DesignError> {
        non_negative(self.error_min_mm, "MonteCarloSpec::error_min_mm")?;
        if !(self.error_max_mm.is_finite() && self.error_max_mm >= self.error_min_mm) {
            return Err(DesignError::InvalidParameter {
                field: "MonteCarloSpec::error_max_mm",
            });
        }
        non_negative(self.guess_distance_mm, "MonteCarloSpec::guess_distance_mm")?;
        positive(self.tolerance_mm, "MonteCarloSpec::tolerance_mm")?;
        positive(self.bin_mm, "MonteCarloSpec::bin_mm")?;
        if self.max_iterations == 0 {
            return Err(DesignError::InvalidParameter {
                field: "MonteCarloSpec::max_iterations",
            });
        }
        Ok(())
    }
}

/// One draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Draw {
    /// The six string errors (added to the true lengths), mm.
    pub string_errors_mm: [f64; STRINGS],
    /// The largest of them, mm.
    pub max_string_error_mm: f64,
    /// Position error of the origin of {A}, mm (NaN if the solver failed).
    pub origin_error_mm: f64,
    /// Position error of the file tip relative to {A}, mm (NaN if the solver failed).
    pub tip_error_mm: f64,
    /// Orientation error, deg (NaN if the solver failed).
    pub orientation_error_deg: f64,
    /// Newton iterations (0 if the solver failed).
    pub iterations: u32,
}

/// Statistics of the draws whose largest string error lies in [lo, hi).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bin {
    /// Lower edge, mm.
    pub lo_mm: f64,
    /// Upper edge, mm.
    pub hi_mm: f64,
    /// Converged draws in the bin.
    pub count: usize,
    /// Mean origin error, mm.
    pub origin_mean_mm: f64,
    /// Largest origin error, mm.
    pub origin_max_mm: f64,
    /// Mean tip error, mm.
    pub tip_mean_mm: f64,
    /// Largest tip error, mm.
    pub tip_max_mm: f64,
    /// Mean orientation error, deg.
    pub orientation_mean_deg: f64,
    /// Largest orientation error, deg.
    pub orientation_max_deg: f64,
}

/// Figures for the draws whose largest string error is below a threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Subset {
    /// Converged draws in the subset.
    pub count: usize,
    /// Of those, origin errors above the given level.
    pub origin_above: usize,
    /// Largest origin error, mm.
    pub origin_max_mm: f64,
    /// Of those, tip errors above the given level.
    pub tip_above: usize,
    /// Largest tip error, mm.
    pub tip_max_mm: f64,
    /// Largest orientation error, deg.
    pub orientation_max_deg: f64,
}

/// A finished Monte Carlo run.
#[derive(Clone, Debug, PartialEq)]
pub struct MonteCarloReport {
    /// Every draw, in order.
    pub draws: Vec<Draw>,
    /// Bins of the largest string error.
    pub bins: Vec<Bin>,
    /// Draws where the solver did not converge.
    pub failures: usize,
}

impl MonteCarloReport {
    /// Figures for the draws with largest string error < `below_mm`, counting errors above
    /// `above_mm`.
    pub fn subset(&self, below_mm: f64, above_mm: f64) -> Subset {
        let mut s = Subset {
            count: 0,
            origin_above: 0,
            origin_max_mm: 0.0,
            tip_above: 0,
            tip_max_mm: 0.0,
            orientation_max_deg: 0.0,
        };
        for d in self
            .draws
            .iter()
            .filter(|d| d.max_string_error_mm < below_mm && d.iterations > 0)
        {
            s.count += 1;
            s.origin_above += usize::from(d.origin_error_mm > above_mm);
            s.tip_above += usize::from(d.tip_error_mm > above_mm);
            s.origin_max_mm = s.origin_max_mm.max(d.origin_error_mm);
            s.tip_max_mm = s.tip_max_mm.max(d.tip_error_mm);
            s.orientation_max_deg = s.orientation_max_deg.max(d.orientation_error_deg);
        }
        s
    }
}

/// Runs the Monte Carlo analysis for `geometry`.
///
/// ```
/// use endoctl::ptm::Geometry;
/// use endoctl::host::ptm_design::{monte_carlo, MonteCarloSpec, Placement};
/// let g = Geometry::<f64>::posterior();
/// let p = Placement::table_i();
/// let mut spec = MonteCarloSpec::paper(g.nominal_pose(), p.tip_in_base_mm());
/// spec.draws = 200;
/// let r = monte_carlo(&g, &spec).unwrap();
/// assert_eq!(r.draws.len(), 200);
/// assert_eq!(r.failures, 0);
/// ```
pub fn monte_carlo(
    geometry: &Geometry<f64>,
    spec: &MonteCarloSpec,
) -> Result<MonteCarloReport, DesignError> {
    spec.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(spec.threads)
        .build()
        .map_err(|_| DesignError::InvalidParameter {
            field: "MonteCarloSpec::threads",
        })?;
    let truth = spec.truth;
    let true_lengths = geometry.string_lengths(&truth);
    let tip = Point3::from(spec.tip_in_base_mm);
    let tip_true = truth.inverse() * tip;
    let draws: Vec<Draw> = pool.install(|| {
        (0..spec.draws)
            .into_par_iter()
            .with_min_len(64)
            .map(|k| {
                let mut rng = Noise::stream(spec.seed, k as u64);
                let mut e = [0.0; STRINGS];
                let mut l = true_lengths;
                let mut max_e: f64 = 0.0;
                for (ei, li) in e.iter_mut().zip(l.iter_mut()) {
                    *ei = rng.uniform(spec.error_min_mm, spec.error_max_mm);
                    if spec.random_sign && rng.unit() < 0.5 {
                        *ei = -*ei;
                    }
                    *li += *ei;
                    max_e = max_e.max(ei.abs());
                }
                let guess = Isometry3::from_parts(
                    Translation3::from(
                        truth.translation.vector + rng.direction() * spec.guess_distance_mm,
                    ),
                    truth.rotation,
                );
                let mut solver = Solver::new();
                match solver.solve(geometry, &l, &guess, spec.tolerance_mm, spec.max_iterations) {
                    Ok(s) => Draw {
                        string_errors_mm: e,
                        max_string_error_mm: max_e,
                        origin_error_mm: (s.pose.translation.vector - truth.translation.vector)
                            .norm(),
                        tip_error_mm: (s.pose.inverse() * tip - tip_true).norm(),
                        orientation_error_deg: (s.pose.rotation * truth.rotation.inverse())
                            .angle()
                            .to_degrees(),
                        iterations: s.iterations.max(1),
                    },
                    Err(_) => Draw {
                        string_errors_mm: e,
                        max_string_error_mm: max_e,
                        origin_error_mm: f64::NAN,
                        tip_error_mm: f64::NAN,
                        orientation_error_deg: f64::NAN,
                        iterations: 0,
                    },
                }
            })
            .collect()
    });
    let failures = draws.iter().filter(|d| d.iterations == 0).count();
    let top = spec.error_max_mm.max(spec.bin_mm);
    let nbins = ((top / spec.bin_mm) - 1e-9).ceil().max(1.0) as usize;
    let mut bins: Vec<Bin> = (0..nbins)
        .map(|i| Bin {
            lo_mm: i as f64 * spec.bin_mm,
            hi_mm: (i + 1) as f64 * spec.bin_mm,
            count: 0,
            origin_mean_mm: 0.0,
            origin_max_mm: 0.0,
            tip_mean_mm: 0.0,
            tip_max_mm: 0.0,
            orientation_mean_deg: 0.0,
            orientation_max_deg: 0.0,
        })
        .collect();
    for d in draws.iter().filter(|d| d.iterations > 0) {
        let i = ((d.max_string_error_mm / spec.bin_mm).floor() as usize).min(nbins - 1);
        if let Some(b) = bins.get_mut(i) {
            b.count += 1;
            b.origin_mean_mm += d.origin_error_mm;
            b.tip_mean_mm += d.tip_error_mm;
            b.orientation_mean_deg += d.orientation_error_deg;
            b.origin_max_mm = b.origin_max_mm.max(d.origin_error_mm);
            b.tip_max_mm = b.tip_max_mm.max(d.tip_error_mm);
            b.orientation_max_deg = b.orientation_max_deg.max(d.orientation_error_deg);
        }
    }
    for b in &mut bins {
        if b.count > 0 {
            let n = b.count as f64;
            b.origin_mean_mm /= n;
            b.tip_mean_mm /= n;
            b.orientation_mean_deg /= n;
        }
    }
    Ok(MonteCarloReport {
        draws,
        bins,
        failures,
    })
}
