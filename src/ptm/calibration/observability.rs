//! Observability of a set of calibration poses and greedy D-optimal pose selection.

use nalgebra::Isometry3;

use super::lm::{Mat9, Vec9, normal_equations, predict, scaled_rcond};
use super::{CalibrationError, CalibrationOptions, Setup};
use crate::num::Real;
use crate::num::lit;
use crate::ptm::{Geometry, STRINGS};

/// Largest number of candidate poses [`select_poses`] accepts: it bounds the selection's work
/// (at most `out.len()` × `MAX_CANDIDATES` × 6 rank-one evaluations of a 9 × 9 system) and the
/// size of its stack bookkeeping (one flag per candidate).
pub const MAX_CANDIDATES: usize = 1024;

/// Ridge added to every (column-scaled) information matrix during the selection so that the
/// first poses, which cannot yet determine all unknowns, still have a finite log det.
const RIDGE: f64 = 1e-6;

/// The observability of the unknowns from a set of base poses (robot frame, mm): the worst, over
/// the six strings, reciprocal condition number λ_min/λ_max of the column-scaled normal matrix
/// JᵀJ of the string's identification Jacobian (J's rows: one pose; columns: the free
/// parameters of [`CalibrationOptions`]), evaluated at the nominal geometry placed by
/// `jig_guess` with o = 0, g = 1, c = 0. Readings are not needed: the Jacobian depends only on
/// the poses and the starting point.
///
/// In [0, 1]: 1 is ideal (orthogonal, equally excited parameters), 0 means some combination of
/// parameters is not determined (fewer poses than unknowns, no rotation, invalid options or a
/// non-finite pose). Since it is λ_min/λ_max of JᵀJ it is 1/cond(J)² of the scaled Jacobian; the
/// standard error of the worst-determined combination grows like σ/√(λ_min).
///
/// ```
/// use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion};
/// use endoctl::ptm::Geometry;
/// use endoctl::ptm::calibration::{observability, CalibrationOptions};
/// let g = Geometry::<f64>::posterior();
/// let jig = Isometry3::identity();
/// let base = |x: f64, r: f64| {
///     jig * (g.nominal_pose() * Isometry3::from_parts(
///         Translation3::new(x, 0.5 * r, -x),
///         UnitQuaternion::from_euler_angles(0.1 * r, -0.1 * x, 0.05 * r * x),
///     )).inverse()
/// };
/// let few: Vec<_> = (0..4).map(|i| base(f64::from(i), 0.0)).collect();
/// let many: Vec<_> = (0..40).map(|i| base(f64::from(i % 7) - 3.0, f64::from(i % 5) - 2.0)).collect();
/// let o = CalibrationOptions::default();
/// assert_eq!(observability(&few, &g, &jig, &o), 0.0);
/// assert!(observability(&many, &g, &jig, &o) > 0.0);
/// ```
pub fn observability<T: Real>(
    poses: &[Isometry3<T>],
    nominal: &Geometry<T>,
    jig_guess: &Isometry3<T>,
    options: &CalibrationOptions<T>,
) -> T {
    let Ok(setup) = Setup::new(nominal, jig_guess, options) else {
        return T::zero();
    };
    if poses.len() < setup.free || !poses.iter().all(super::finite_pose) {
        return T::zero();
    }
    let mut worst = T::one();
    for string in 0..STRINGS {
        let (Some(x), Some(&m)) = (setup.start.get(string), setup.reference.get(string)) else {
            return T::zero();
        };
        let Some((a, _)) = normal_equations(poses.iter().map(|p| (p, T::zero())), x, m) else {
            return T::zero();
        };
        worst = worst.min(scaled_rcond(&a, &setup.held));
    }
    worst
}

/// Greedy D-optimal selection of calibration poses: fills `out` with distinct indices into
/// `candidates` (base poses, robot frame, mm), each the candidate that most increases
/// Σ_strings log det(JᵀJ + εI) of the column-scaled information matrices at the nominal start
/// (as in [`observability`]); returns how many were written (`min(out.len(), candidates.len())`).
///
/// Why D-optimality (log det) rather than the smallest eigenvalue: log det is invariant to the
/// units of the parameters (a column scaling adds a constant), the gain of adding one pose has
/// the closed form log(1 + jᵀM⁻¹j) per string (matrix determinant lemma: one Cholesky per
/// string per step, one triangular solve per candidate), and log det is monotone submodular, so
/// the greedy choice is within (1 − 1/e) of the best set of its size. The smallest eigenvalue
/// gives no signal while fewer poses than unknowns are chosen (it is zero for every candidate)
/// and is not submodular. The ridge ε = 10⁻⁶ (relative to columns scaled to unit RMS over the
/// candidates) only matters for the first poses. [`observability`] then reports the resulting
/// set's worst-case conditioning.
///
/// Refused: invalid options, a non-finite jig guess or candidate, more than
/// [`MAX_CANDIDATES`] candidates, a candidate where the nominal model has a zero-length string.
///
/// ```
/// use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion};
/// use endoctl::ptm::Geometry;
/// use endoctl::ptm::calibration::{select_poses, CalibrationOptions};
/// let g = Geometry::<f64>::posterior();
/// let jig = Isometry3::identity();
/// let candidates: Vec<_> = (0..50)
///     .map(|i| {
///         let (a, b) = (f64::from(i % 5) - 2.0, f64::from(i / 5) - 4.5);
///         jig * (g.nominal_pose() * Isometry3::from_parts(
///             Translation3::new(2.0 * a, 2.0 * b, a * b),
///             UnitQuaternion::from_euler_angles(0.05 * b, 0.05 * a, 0.02 * a * b),
///         )).inverse()
///     })
///     .collect();
/// let mut chosen = [0usize; 20];
/// let n = select_poses(&candidates, &g, &jig, &CalibrationOptions::default(), &mut chosen).unwrap();
/// assert_eq!(n, 20);
/// let mut sorted = chosen;
/// sorted.sort();
/// assert!(sorted.windows(2).all(|w| w[0] < w[1])); // distinct
/// ```
pub fn select_poses<T: Real>(
    candidates: &[Isometry3<T>],
    nominal: &Geometry<T>,
    jig_guess: &Isometry3<T>,
    options: &CalibrationOptions<T>,
    out: &mut [usize],
) -> Result<usize, CalibrationError> {
    let setup = Setup::new(nominal, jig_guess, options)?;
    if candidates.len() > MAX_CANDIDATES {
        return Err(CalibrationError::TooManyCandidates {
            candidates: u32::try_from(candidates.len()).unwrap_or(u32::MAX),
            limit: MAX_CANDIDATES as u32,
        });
    }
    for (i, c) in candidates.iter().enumerate() {
        if !super::finite_pose(c) {
            return Err(CalibrationError::NonFiniteSample {
                index: u32::try_from(i).unwrap_or(u32::MAX),
            });
        }
    }
    // Column scales: the RMS of each Jacobian column over all candidates (held columns: 0).
    let mut scales = [Vec9::<T>::zeros(); STRINGS];
    for (string, scale) in scales.iter_mut().enumerate() {
        let (Some(x), Some(&m)) = (setup.start.get(string), setup.reference.get(string)) else {
            continue;
        };
        let (a, _) = normal_equations(candidates.iter().map(|p| (p, T::zero())), x, m).ok_or(
            CalibrationError::NonFiniteResidual {
                string: string as u8,
            },
        )?;
        for ((s, d), h) in scale.iter_mut().zip(a.diagonal().iter()).zip(&setup.held) {
            *s = if *h || !(*d > T::zero()) {
                T::zero()
            } else {
                T::one() / d.sqrt()
            };
        }
    }
    let ridge: T = lit(RIDGE);
    let mut info = [Mat9::<T>::identity() * ridge; STRINGS];
    let mut used = [false; MAX_CANDIDATES];
    let mut written = 0usize;
    for slot in out.iter_mut() {
        let mut chol = [None; STRINGS];
        for (c, m) in chol.iter_mut().zip(&info) {
            *c = m.cholesky();
        }
        let mut best: Option<(usize, T)> = None;
        for (k, pose) in candidates.iter().enumerate() {
            if used.get(k).copied().unwrap_or(true) {
                continue;
            }
            let mut gain = T::zero();
            for string in 0..STRINGS {
                let (Some(x), Some(&m), Some(s), Some(Some(c))) = (
                    setup.start.get(string),
                    setup.reference.get(string),
                    scales.get(string),
                    chol.get(string),
                ) else {
                    continue;
                };
                let Some((_, row)) = predict(x, pose, m) else {
                    continue;
                };
                let j = row.component_mul(s);
                let q = j.dot(&c.solve(&j));
                if q > T::zero() {
                    gain += (T::one() + q).ln();
                }
            }
            if best.is_none_or(|(_, g)| gain > g) {
                best = Some((k, gain));
            }
        }
        let Some((k, _)) = best else {
            break;
        };
        if let (Some(u), Some(pose)) = (used.get_mut(k), candidates.get(k)) {
            *u = true;
            for string in 0..STRINGS {
                let (Some(x), Some(&m), Some(s), Some(mat)) = (
                    setup.start.get(string),
                    setup.reference.get(string),
                    scales.get(string),
                    info.get_mut(string),
                ) else {
                    continue;
                };
                if let Some((_, row)) = predict(x, pose, m) {
                    let j = row.component_mul(s);
                    *mat += j * j.transpose();
                }
            }
        }
        *slot = k;
        written += 1;
    }
    Ok(written)
}
