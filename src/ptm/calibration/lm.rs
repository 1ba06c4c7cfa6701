//! One string's identification: the reading model, its Jacobian and the bounded
//! Levenberg–Marquardt on the 9 × 9 normal equations (the module docs give the algorithm).

use nalgebra::{Isometry3, SMatrix, SVector, SymmetricEigen, Vector3};

use super::{CalibrationError, CalibrationOptions, CalibrationSample};
use crate::linalg::damping::{MIN_DAMPING, project, raise};
use crate::num::Real;
use crate::num::{lit, to_f32};

/// Unknowns of one string: p (3, mm, robot frame), b (3, mm, {B}), β (mm), g, c (1/mm).
pub(super) const PARAMS: usize = 9;
/// Index of the quadratic coefficient c in the parameter vector.
pub(super) const QUAD: usize = 8;

pub(super) type Vec9<T> = SVector<T, PARAMS>;
pub(super) type Mat9<T> = SMatrix<T, PARAMS, PARAMS>;

/// Largest number of damping increases (μ × 10) tried in one iteration.
pub const MAX_DAMPING_TRIES: u32 = 32;
/// Bound of the symmetric eigenvalue iteration (9 × 9: converges in a few dozen sweeps).
const EIGEN_ITERATIONS: usize = 200;

/// The parameters as an array (nalgebra stores a column vector as one column).
#[inline]
fn parts<T: Real>(x: &Vec9<T>) -> [T; PARAMS] {
    let [col] = x.data.0;
    col
}

/// The prediction of the reading and its gradient with respect to the parameters, for a string
/// with reference length `reference` at the base pose `pose`; `None` when the string length is
/// zero or non-finite.
///
/// Model: raw = m + β + g (d − m) + c (d − m)², d = ‖p − pose · b‖.
pub(super) fn predict<T: Real>(
    x: &Vec9<T>,
    pose: &Isometry3<T>,
    reference: T,
) -> Option<(T, Vec9<T>)> {
    let [px, py, pz, bx, by, bz, beta, g, c] = parts(x);
    let b = Vector3::new(bx, by, bz);
    let v = Vector3::new(px, py, pz) - pose.transform_point(&b.into()).coords;
    let d = v.norm();
    if !(d > T::zero() && d.is_finite()) {
        return None;
    }
    let u = v / d;
    let e = d - reference;
    let slope = g + (c + c) * e;
    let du = u * slope;
    let db = -(pose.rotation.inverse_transform_vector(&u) * slope);
    let row = Vec9::from([du.x, du.y, du.z, db.x, db.y, db.z, T::one(), e, e * e]);
    let value = reference + beta + g * e + c * e * e;
    value.is_finite().then_some((value, row))
}

/// The measured reading of `string` in a sample (validated finite by the caller).
#[inline]
fn reading<T: Real>(s: &CalibrationSample<T>, string: usize) -> T {
    s.lengths_mm.get(string).copied().unwrap_or_else(T::zero)
}

/// The (pose, reading of `string`) pairs of the samples.
fn pairs<T: Real>(
    samples: &[CalibrationSample<T>],
    string: usize,
) -> impl Iterator<Item = (&Isometry3<T>, T)> {
    samples
        .iter()
        .map(move |s| (&s.base_pose, reading(s, string)))
}

/// Σ r² over the samples, mm² (`None` when a prediction leaves the model's domain).
pub(super) fn rss<T: Real>(
    samples: &[CalibrationSample<T>],
    string: usize,
    x: &Vec9<T>,
    reference: T,
) -> Option<T> {
    let mut sum = T::zero();
    for s in samples {
        let (value, _) = predict(x, &s.base_pose, reference)?;
        let r = reading(s, string) - value;
        sum += r * r;
    }
    sum.is_finite().then_some(sum)
}

/// JᵀJ and Jᵀr at `x` over (base pose, raw reading) pairs (r = raw − model: the Gauss–Newton
/// step solves JᵀJ Δ = Jᵀr). Observability passes zero readings: only JᵀJ is used then.
pub(super) fn normal_equations<'a, T: Real>(
    poses: impl Iterator<Item = (&'a Isometry3<T>, T)>,
    x: &Vec9<T>,
    reference: T,
) -> Option<(Mat9<T>, Vec9<T>)> {
    let mut a = Mat9::zeros();
    let mut g = Vec9::zeros();
    for (pose, raw) in poses {
        let (value, row) = predict(x, pose, reference)?;
        a += row * row.transpose();
        g += row * (raw - value);
    }
    Some((a, g))
}

/// λ_min / λ_max of the free block of `a` scaled to unit diagonal (held parameters excluded);
/// 0 when a free parameter has a zero diagonal or the eigenvalue iteration fails.
pub(super) fn scaled_rcond<T: Real>(a: &Mat9<T>, held: &[bool; PARAMS]) -> T {
    let mut scale = Vec9::zeros();
    for ((s, h), d) in scale.iter_mut().zip(held).zip(a.diagonal().iter()) {
        if *h {
            continue;
        }
        if !(*d > T::zero() && d.is_finite()) {
            return T::zero();
        }
        *s = T::one() / d.sqrt();
    }
    // Held rows and columns become an identity block: a unit-diagonal PSD matrix has
    // λ_min ≤ 1 ≤ λ_max (its mean eigenvalue is 1), so the block changes neither extreme.
    let s = Mat9::from_diagonal(&scale);
    let keep = Mat9::from_diagonal(&Vec9::from(
        held.map(|h| if h { T::one() } else { T::zero() }),
    ));
    let m = s * a * s + keep;
    let Some(eig) = SymmetricEigen::try_new(m, T::default_epsilon(), EIGEN_ITERATIONS) else {
        return T::zero();
    };
    let (mut lo, mut hi) = (T::max_value().unwrap_or_else(T::one), T::zero());
    for l in eig.eigenvalues.iter() {
        lo = lo.min(*l);
        hi = hi.max(*l);
    }
    if hi > T::zero() && lo > T::zero() {
        lo / hi
    } else {
        T::zero()
    }
}

/// The outcome of one string's fit.
#[derive(Clone, Copy, Debug)]
pub(super) struct StringFit<T: Real> {
    pub x: Vec9<T>,
    pub rss: T,
    pub iterations: u32,
    pub converged: bool,
}

/// Bounded Levenberg–Marquardt for one string from `start` inside `start ± half` (a zero
/// half-width fixes the parameter). Samples are validated by the caller.
pub(super) fn fit_string<T: Real>(
    samples: &[CalibrationSample<T>],
    string: usize,
    reference: T,
    start: &Vec9<T>,
    half: &Vec9<T>,
    options: &CalibrationOptions<T>,
) -> Result<StringFit<T>, CalibrationError> {
    let index = u8::try_from(string).unwrap_or(u8::MAX);
    let lo = start - half;
    let hi = start + half;
    let width = half + half;
    let fixed: [bool; PARAMS] = parts(half).map(|h| h == T::zero());
    let non_finite = CalibrationError::NonFiniteResidual { string: index };

    let mut x = *start;
    let mut cost = rss(samples, string, &x, reference).ok_or(non_finite)?;
    let (a0, _) = normal_equations(pairs(samples, string), &x, reference).ok_or(non_finite)?;
    let rcond = scaled_rcond(&a0, &fixed);
    if !(rcond >= options.min_reciprocal_condition) || rcond == T::zero() {
        return Err(CalibrationError::Singular {
            string: index,
            reciprocal_condition: to_f32(rcond),
        });
    }

    let mut mu = options.initial_damping;
    let mut iterations = 0;
    let mut converged = cost == T::zero();
    while !converged && iterations < options.max_iterations {
        iterations += 1;
        let (a, g) = normal_equations(pairs(samples, string), &x, reference).ok_or(non_finite)?;
        // Active set: fixed parameters, and parameters at a bound whose descent direction (+g)
        // leaves the box, are held this iteration.
        let mut scale = Vec9::zeros();
        for (i, s) in scale.iter_mut().enumerate() {
            let (Some(&xi), Some(&gi), Some(&li), Some(&hi_i), Some(&fi), Some(&aii)) = (
                x.get(i),
                g.get(i),
                lo.get(i),
                hi.get(i),
                fixed.get(i),
                a.get((i, i)),
            ) else {
                continue;
            };
            let held = fi
                || (xi <= li && gi < T::zero())
                || (xi >= hi_i && gi > T::zero())
                || !(aii > T::zero());
            *s = if held {
                T::zero()
            } else {
                T::one() / aii.sqrt()
            };
        }
        if scale.iter().all(|s| *s == T::zero()) {
            converged = true;
            break;
        }
        let s = Mat9::from_diagonal(&scale);
        let held =
            Mat9::from_diagonal(&scale.map(|v| if v == T::zero() { T::one() } else { T::zero() }));
        let a_s = s * a * s + held;
        let b_s = s * g;
        let mut accepted = false;
        for _ in 0..MAX_DAMPING_TRIES {
            let step = (a_s + Mat9::identity() * mu)
                .cholesky()
                .map(|c| s * c.solve(&b_s))
                .filter(|d| crate::num::all_finite(d.iter()));
            let Some(step) = step else {
                if !raise(&mut mu) {
                    break;
                }
                continue;
            };
            let candidate = project(x + step, &lo, &hi);
            match rss(samples, string, &candidate, reference) {
                Some(c_cost) if c_cost <= cost => {
                    let moved = candidate - x;
                    let small_step = moved
                        .iter()
                        .zip(x.iter().zip(width.iter()))
                        .all(|(d, (v, w))| d.abs() <= options.step_tolerance * (v.abs() + *w));
                    let small_cost = cost - c_cost <= options.cost_tolerance * cost;
                    x = candidate;
                    cost = c_cost;
                    mu *= lit(0.1);
                    if mu < lit(MIN_DAMPING) {
                        mu = lit(MIN_DAMPING);
                    }
                    accepted = true;
                    converged = small_step || small_cost;
                    break;
                }
                _ => {
                    if !raise(&mut mu) {
                        break;
                    }
                }
            }
        }
        if !accepted {
            // Even the most damped step cannot lower the residual: a minimum to working precision.
            converged = true;
        }
    }
    Ok(StringFit {
        x,
        rss: cost,
        iterations,
        converged,
    })
}
