//! The paper's Algorithm 1, as published: Newton–Raphson over p = (x, y, z, roll, pitch, yaw) with a
//! forward finite-difference Jacobian and a fresh LU factorization every iteration.
//!
//! endoctl's [`Tracker`](super::Tracker) does not use this; it is kept as the baseline of the
//! `ptm` benchmark and as an independent cross-check of the [`Solver`](super::Solver) in tests.
//! Euler angles are nalgebra's roll–pitch–yaw (R = R_z(yaw) R_y(pitch) R_x(roll)), so it is
//! singular at pitch = ±90°, far outside the PTM's ±10° workspace.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector6};

use super::{Geometry, PtmError, STRINGS, Solution, kinematics};
use crate::num::Real;
use crate::num::{lit, to_f32};

fn pose_of<T: Real>(p: &Vector6<T>) -> Isometry3<T> {
    Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_euler_angles(p.w, p.a, p.b),
    )
}

fn residual<T: Real>(g: &Geometry<T>, p: &Vector6<T>, l: &[T; STRINGS]) -> Vector6<T> {
    let ik = g.string_lengths(&pose_of(p));
    Vector6::from_fn(|i, _| match (l.get(i), ik.get(i)) {
        (Some(a), Some(b)) => *a - *b,
        _ => T::zero(),
    })
}

/// Solves the forward kinematics with Algorithm 1 from `guess`, until ‖l − IK(p)‖₂ ≤ `tolerance`
/// (mm) or `max_iterations`. The returned `condition` is the 1-norm condition of the analytic
/// Jacobian at the solution, for comparison with the [`Solver`](super::Solver).
///
/// ```
/// use endoctl::nalgebra::Isometry3;
/// use endoctl::ptm::{Geometry, algorithm1};
/// let g = Geometry::<f64>::posterior();
/// let truth = Isometry3::translation(1.0, 2.0, -1.0);
/// let s = algorithm1::solve(&g, &g.string_lengths(&truth), &Isometry3::identity(), 1e-10, 50).unwrap();
/// assert!((s.pose.translation.vector - truth.translation.vector).norm() < 1e-8);
/// ```
pub fn solve<T: Real>(
    geometry: &Geometry<T>,
    lengths: &[T; STRINGS],
    guess: &Isometry3<T>,
    tolerance: T,
    max_iterations: u32,
) -> Result<Solution<T>, PtmError> {
    let (roll, pitch, yaw) = guess.rotation.euler_angles();
    let t = guess.translation.vector;
    let mut p = Vector6::new(t.x, t.y, t.z, roll, pitch, yaw);
    let h: T = T::default_epsilon().sqrt() * lit(10.0);
    let mut k = 0u32;
    loop {
        let r = residual(geometry, &p, lengths);
        let rn = r.norm();
        if !rn.is_finite() {
            return Err(PtmError::Diverged {
                iteration: k,
                residual_mm: to_f32(rn),
            });
        }
        if rn <= tolerance {
            let pose = pose_of(&p);
            let (_, j) = kinematics::lengths_and_jacobian(geometry, &pose);
            let condition = match j.try_inverse() {
                Some(inv) => kinematics::condition_number_1(geometry, &j, &inv),
                None => lit(f64::INFINITY),
            };
            return Ok(Solution {
                pose,
                iterations: k,
                residual: rn,
                condition,
            });
        }
        if k >= max_iterations {
            return Err(PtmError::NotConverged {
                iterations: k,
                residual_mm: to_f32(rn),
            });
        }
        // Forward differences of IK(p): J[:, c] = (IK(p + h e_c) − IK(p)) / h = (r(p) − r(p + h e_c)) / h.
        let mut j = nalgebra::Matrix6::<T>::zeros();
        for (c, mut col) in j.column_iter_mut().enumerate() {
            let mut q = p;
            if let Some(x) = q.get_mut(c) {
                *x += h;
            }
            col.copy_from(&((r - residual(geometry, &q, lengths)) / h));
        }
        let singular = PtmError::IllConditioned {
            condition: f32::INFINITY,
            limit: f32::INFINITY,
        };
        let dp = j.lu().solve(&r).ok_or(singular)?;
        p += dp;
        k += 1;
    }
}
