//! Two rules of the crate's bounded Levenberg–Marquardt iteration (`bounded_lm`, shared by the
//! deflection fit and the PTM calibration): raising the Marquardt damping up to a cap, and
//! projecting a point onto its box. The fits also use them directly (the damping cap bounds
//! their options; the start is projected into the box).

use nalgebra::SVector;

use crate::num::{Real, lit};

/// Damping cap: large enough to make any step negligible, small enough for `f32`.
pub(crate) const MAX_DAMPING: f64 = 1e30;
/// Damping floor after repeated successes (keeps μ a positive regularizer).
pub(crate) const MIN_DAMPING: f64 = 1e-15;

/// μ × 10 up to [`MAX_DAMPING`]; `false` when already at the cap.
pub(crate) fn raise<T: Real>(mu: &mut T) -> bool {
    let cap = lit::<T>(MAX_DAMPING);
    if *mu >= cap {
        return false;
    }
    *mu *= lit(10.0);
    if *mu > cap {
        *mu = cap;
    }
    true
}

/// `x` clamped component-wise to [lo, hi].
pub(crate) fn project<T: Real, const D: usize>(
    x: SVector<T, D>,
    lo: &SVector<T, D>,
    hi: &SVector<T, D>,
) -> SVector<T, D> {
    x.zip_zip_map(lo, hi, |v, l, h| {
        if v < l {
            l
        } else if v > h {
            h
        } else {
            v
        }
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;

    #[test]
    fn damping_rises_tenfold_to_the_cap_and_a_point_is_held_in_its_box() {
        let mut mu = 1e-3_f64;
        assert!(raise(&mut mu));
        assert!((mu - 1e-2).abs() < 1e-18);
        let mut mu = 5e29_f64;
        assert!(raise(&mut mu));
        assert_eq!(mu, MAX_DAMPING);
        assert!(!raise(&mut mu));
        let lo = Vector3::new(0.0, 0.0, 0.0);
        let hi = Vector3::new(1.0, 1.0, 1.0);
        assert_eq!(
            project(Vector3::new(-1.0, 0.5, 2.0), &lo, &hi),
            Vector3::new(0.0, 0.5, 1.0)
        );
    }
}
