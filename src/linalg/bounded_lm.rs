//! The bounded Levenberg–Marquardt iteration the crate's fits share (the deflection fit's
//! 3 unknowns, each PTM string's 9): one copy of the active set, the Jacobi-scaled damped
//! Cholesky step, the projection and the acceptance rule, generic over the number of unknowns
//! `D`, so that the fits cannot drift apart in them. The caller owns its model: it passes the
//! normal equations and the cost as closures, checks its own inputs and identifiability, and
//! keeps its own options and errors (the public contracts of `deflection::fit` and
//! `ptm::calibration::calibrate` are theirs).
//!
//! Each iteration: the caller's normal equations JᵀJ and Jᵀr at x (r = data − model); a parameter
//! is held when it is fixed, or at a bound with its descent direction (+Jᵀr) leaving the box, or
//! when its diagonal is not positive; the free block is scaled to unit diagonal (held rows and
//! columns become identity with a zero right-hand side) and (S JᵀJ S + μ I) S⁻¹Δ = S Jᵀr is
//! solved by Cholesky; x + Δ is projected onto the box. A step that is not finite, or whose cost
//! is not finite or not lower, is retried with μ × 10 (at most `max_damping_tries` times, and not
//! beyond the cap of [`damping`](super::damping)); an accepted step divides μ by 10 (down to its
//! floor). Converged: an accepted step lowered the cost by less than `cost_tolerance` × cost or
//! moved every parameter by less than `step_tolerance` × (|x| + bound width); or no parameter is
//! free; or not even the most damped step lowers the cost; or the cost is zero. Reaching
//! `max_iterations` first is `converged: false`, with the best point. The work is at most
//! `max_iterations` × (`max_damping_tries` + 1) cost evaluations and `max_iterations` normal
//! equations, with no allocation.
//!
//! Written by hand: the `levenberg-marquardt` crate (a port of MINPACK's lmder) has no box
//! constraints, and the fits need bounds with an active set, a fixed cap on the work and
//! fixed-size, allocation-free, panic-free steps.

use nalgebra::{SMatrix, SVector};

use super::damping::{MIN_DAMPING, project, raise};
use crate::num::{Real, lit};

/// The fits' default stopping tolerances (cost, step) for `T`: (1e-14, 1e-12) where `T` has
/// f64's precision, (1e-6, 1e-6) otherwise.
pub(crate) fn default_tolerances<T: Real>() -> (T, T) {
    if T::default_epsilon() < lit(1e-10) {
        (lit(1e-14), lit(1e-12))
    } else {
        (lit(1e-6), lit(1e-6))
    }
}

/// Checks the iteration settings every fit's options carry: `max_iterations` in 1 ..= `cap`,
/// both tolerances finite and ≥ 0, the initial damping finite, > 0 and below the damping cap.
/// `Err` names the first bad field (the fit wraps it in its own error).
pub(crate) fn check_iteration<T: Real>(
    max_iterations: u32,
    cap: u32,
    cost_tolerance: T,
    step_tolerance: T,
    initial_damping: T,
) -> Result<(), &'static str> {
    let non_negative = |x: T| x.is_finite() && x >= T::zero();
    if max_iterations == 0 || max_iterations > cap {
        return Err("max_iterations");
    }
    if !non_negative(cost_tolerance) {
        return Err("cost_tolerance");
    }
    if !non_negative(step_tolerance) {
        return Err("step_tolerance");
    }
    if !(initial_damping.is_finite()
        && initial_damping > T::zero()
        && initial_damping < lit(super::damping::MAX_DAMPING))
    {
        return Err("initial_damping");
    }
    Ok(())
}

/// The box and the stopping rules of one run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings<T: Real, const D: usize> {
    /// Lower bounds.
    pub lo: SVector<T, D>,
    /// Upper bounds.
    pub hi: SVector<T, D>,
    /// Width of the box per parameter, used by the step rule (the caller's own, so that a box
    /// given as centre ± half-width keeps its exact 2 × half-width).
    pub width: SVector<T, D>,
    /// Parameters that never move.
    pub fixed: [bool; D],
    /// Iteration cap (normal equations formed at most this often).
    pub max_iterations: u32,
    /// Damping increases tried in one iteration before it is declared stuck.
    pub max_damping_tries: u32,
    /// Initial Marquardt damping μ (relative to the unit diagonal).
    pub initial_damping: T,
    /// Relative cost decrease below which an accepted step ends the run.
    pub cost_tolerance: T,
    /// Fraction of (|x| + bound width) below which every parameter's move ends the run.
    pub step_tolerance: T,
}

/// Where a run ended.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Outcome<T: Real, const D: usize> {
    /// The best point found (inside the box).
    pub x: SVector<T, D>,
    /// Its cost.
    pub cost: T,
    /// Iterations made (normal equations formed).
    pub iterations: u32,
    /// Whether a stopping rule other than the iteration cap ended the run.
    pub converged: bool,
}

/// Minimizes from `x` (inside the box, with cost `cost`), `normal_equations(x)` giving (JᵀJ, Jᵀr)
/// and `cost_at(x)` the cost (`None` outside the model's domain). An error of
/// `normal_equations` ends the run with that error.
pub(crate) fn minimize<T: Real, const D: usize, E>(
    settings: &Settings<T, D>,
    mut x: SVector<T, D>,
    mut cost: T,
    mut normal_equations: impl FnMut(&SVector<T, D>) -> Result<(SMatrix<T, D, D>, SVector<T, D>), E>,
    mut cost_at: impl FnMut(&SVector<T, D>) -> Option<T>,
) -> Result<Outcome<T, D>, E> {
    let (lo, hi) = (&settings.lo, &settings.hi);
    let width = &settings.width;
    let mut mu = settings.initial_damping;
    let mut iterations = 0;
    let mut converged = cost == T::zero();
    while !converged && iterations < settings.max_iterations {
        iterations += 1;
        let (a, g) = normal_equations(&x)?;
        let mut scale = SVector::<T, D>::zeros();
        for (i, s) in scale.iter_mut().enumerate() {
            let (Some(&xi), Some(&gi), Some(&li), Some(&hi_i), Some(&fi), Some(&aii)) = (
                x.get(i),
                g.get(i),
                lo.get(i),
                hi.get(i),
                settings.fixed.get(i),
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
            // Stationary on the box: every free direction points outward.
            converged = true;
            break;
        }
        let s = SMatrix::<T, D, D>::from_diagonal(&scale);
        let held = SMatrix::<T, D, D>::from_diagonal(
            &scale.map(|v| if v == T::zero() { T::one() } else { T::zero() }),
        );
        let a_s = s * a * s + held;
        let b_s = s * g;
        let mut accepted = false;
        for _ in 0..settings.max_damping_tries {
            let step = (a_s + SMatrix::<T, D, D>::identity() * mu)
                .cholesky()
                .map(|c| s * c.solve(&b_s))
                .filter(|d| crate::num::all_finite(d.iter()));
            let Some(step) = step else {
                if !raise(&mut mu) {
                    break;
                }
                continue;
            };
            let candidate = project(x + step, lo, hi);
            match cost_at(&candidate) {
                Some(c_cost) if c_cost.is_finite() && c_cost <= cost => {
                    let moved = candidate - x;
                    let small_step = moved
                        .iter()
                        .zip(x.iter().zip(width.iter()))
                        .all(|(d, (v, w))| d.abs() <= settings.step_tolerance * (v.abs() + *w));
                    let small_cost = cost - c_cost <= settings.cost_tolerance * cost;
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
            // Even the most damped (gradient-like) step cannot lower the cost: a minimum to
            // working precision.
            converged = true;
        }
    }
    Ok(Outcome {
        x,
        cost,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use core::convert::Infallible;

    use nalgebra::{Matrix2, Vector2};

    use super::*;

    /// Cost ½‖x − c‖² with c outside the box [0, 1]²: the minimum is the projection of c.
    fn quadratic(c: Vector2<f64>, fixed: [bool; 2], max_iterations: u32) -> Outcome<f64, 2> {
        let settings = Settings {
            lo: Vector2::new(0.0, 0.0),
            hi: Vector2::new(1.0, 1.0),
            width: Vector2::new(1.0, 1.0),
            fixed,
            max_iterations,
            max_damping_tries: 32,
            initial_damping: 1e-3,
            cost_tolerance: 1e-14,
            step_tolerance: 1e-12,
        };
        let x0 = Vector2::new(0.5, 0.5);
        let cost = |x: &Vector2<f64>| Some((x - c).norm_squared());
        let ne = |x: &Vector2<f64>| Ok::<_, Infallible>((Matrix2::identity(), c - x));
        let Ok(out) = minimize(&settings, x0, (x0 - c).norm_squared(), ne, cost);
        out
    }

    #[test]
    fn a_point_outside_the_box_is_found_on_its_face_and_a_fixed_parameter_stays() {
        let out = quadratic(Vector2::new(0.3, 2.0), [false, false], 50);
        assert!(out.converged);
        assert!(
            (out.x - Vector2::new(0.3, 1.0)).amax() < 1e-9,
            "{:?}",
            out.x
        );
        let out = quadratic(Vector2::new(0.3, 2.0), [true, false], 50);
        assert_eq!(out.x.x, 0.5);
        assert!((out.x.y - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_iteration_cap_is_reported_as_not_converged() {
        let out = quadratic(Vector2::new(0.3, 0.7), [false, false], 1);
        assert_eq!(out.iterations, 1);
        assert!(!out.converged);
    }

    #[test]
    fn an_error_of_the_normal_equations_ends_the_run_with_it() {
        let settings = Settings {
            lo: Vector2::new(0.0, 0.0),
            hi: Vector2::new(1.0, 1.0),
            width: Vector2::new(1.0, 1.0),
            fixed: [false; 2],
            max_iterations: 10,
            max_damping_tries: 32,
            initial_damping: 1e-3,
            cost_tolerance: 0.0,
            step_tolerance: 0.0,
        };
        let r = minimize(
            &settings,
            Vector2::new(0.5, 0.5),
            1.0,
            |_| Err::<(Matrix2<f64>, Vector2<f64>), _>(7_u8),
            |_| Some(0.0),
        );
        assert_eq!(r.err(), Some(7));
    }

    #[test]
    fn a_cost_that_leaves_its_domain_is_never_accepted() {
        let settings = Settings {
            lo: Vector2::new(-10.0, -10.0),
            hi: Vector2::new(10.0, 10.0),
            width: Vector2::new(20.0, 20.0),
            fixed: [false; 2],
            max_iterations: 20,
            max_damping_tries: 32,
            initial_damping: 1e-3,
            cost_tolerance: 0.0,
            step_tolerance: 0.0,
        };
        let c = Vector2::new(3.0, 3.0);
        // The model is defined only for x ≤ 1 on both axes: the run ends at or below it.
        let cost = |x: &Vector2<f64>| (x.amax() <= 1.0).then(|| (x - c).norm_squared());
        let ne = |x: &Vector2<f64>| Ok::<_, Infallible>((Matrix2::identity(), c - x));
        let x0 = Vector2::new(0.0, 0.0);
        let Ok(out) = minimize(&settings, x0, c.norm_squared(), ne, cost);
        // Progress towards c, every accepted point inside the domain.
        assert!(out.x.amax() <= 1.0 && out.x.amin() > 0.5, "{out:?}");
        assert!(
            out.cost.is_finite() && out.cost < 0.5 * c.norm_squared(),
            "{out:?}"
        );
    }
}
