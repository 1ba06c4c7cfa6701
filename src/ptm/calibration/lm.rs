//! One string's identification: the reading model, its Jacobian, the conditioning check and the
//! run of the crate's bounded Levenberg–Marquardt (`linalg::bounded_lm`) on the 9 × 9 normal
//! equations (the module docs give the algorithm).

use nalgebra::{Isometry3, SMatrix, SVector, SymmetricEigen, Vector3};

use super::{CalibrationError, CalibrationOptions, CalibrationSample};
use crate::linalg::bounded_lm::{Outcome, Settings, minimize};
use crate::num::Real;
use crate::num::to_f32;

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
    let fixed: [bool; PARAMS] = parts(half).map(|h| h == T::zero());
    let non_finite = CalibrationError::NonFiniteResidual { string: index };

    let x = *start;
    let cost = rss(samples, string, &x, reference).ok_or(non_finite)?;
    let (a0, _) = normal_equations(pairs(samples, string), &x, reference).ok_or(non_finite)?;
    let rcond = scaled_rcond(&a0, &fixed);
    if !(rcond >= options.min_reciprocal_condition) || rcond == T::zero() {
        return Err(CalibrationError::Singular {
            string: index,
            reciprocal_condition: to_f32(rcond),
        });
    }

    let settings = Settings {
        lo,
        hi,
        width: half + half,
        fixed,
        max_iterations: options.max_iterations,
        max_damping_tries: MAX_DAMPING_TRIES,
        initial_damping: options.initial_damping,
        cost_tolerance: options.cost_tolerance,
        step_tolerance: options.step_tolerance,
    };
    let Outcome {
        x,
        cost,
        iterations,
        converged,
    } = minimize(
        &settings,
        x,
        cost,
        |x| normal_equations(pairs(samples, string), x, reference).ok_or(non_finite),
        |x| rss(samples, string, x, reference),
    )?;
    Ok(StringFit {
        x,
        rss: cost,
        iterations,
        converged,
    })
}
