//! Property tests of the PTM forward kinematics: IK → FK round trips over the workspace, for both
//! scalars, from cold starts up to 20 mm away.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use common::*;
use endoctl::Real;
use endoctl::nalgebra::{Isometry3, Translation3, Vector3};
use endoctl::ptm::{Geometry, Tracker, TrackerConfig};
use proptest::prelude::*;

/// Solves `truth`'s lengths (computed in f64, then rounded to `T` like a measurement) with a
/// tracker cold-started at `guess`; returns translation (mm) and rotation (deg) errors.
fn round_trip<T: Real>(
    g64: &Geometry<f64>,
    truth: &Isometry3<f64>,
    guess: &Isometry3<f64>,
) -> Result<(f64, f64), TestCaseError> {
    let g = Geometry::<T>::new(
        g64.anchors().map(|a| a.cast()),
        g64.bases().map(|b| b.cast()),
    )
    .map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let lengths = g64.string_lengths(truth).map(lit::<T>);
    let mut tracker = Tracker::new(g, TrackerConfig::default(), cast_pose::<T>(guess)).unwrap();
    let est = tracker
        .update(&lengths)
        .map_err(|e| TestCaseError::fail(format!("{e} (truth {truth:?}, guess {guess:?})")))?;
    prop_assert!(est.residual <= TrackerConfig::<T>::default().tolerance);
    Ok(pose_error(&est.pose, truth))
}

prop_compose! {
    /// A pose within ±20 mm and ±10° of the nominal pose, inside the strings' ±19 mm stroke, and
    /// a cold-start guess up to 20 mm away with the nominal orientation.
    fn workspace_case()(
        t in prop::array::uniform3(-20.0f64..20.0),
        rpy in prop::array::uniform3(-10.0f64..10.0),
        dir in prop::array::uniform3(-1.0f64..1.0),
        dist in 0.0f64..20.0,
    ) -> (Isometry3<f64>, Isometry3<f64>) {
        let g = Geometry::<f64>::posterior();
        let truth = around_nominal(&g, t, rpy);
        let d = Vector3::from(dir);
        let d = if d.norm() > 1e-6 { d.normalize() * dist } else { Vector3::zeros() };
        let guess = Isometry3::from_parts(
            Translation3::from(truth.translation.vector + d),
            g.nominal_pose().rotation,
        );
        (truth, guess)
    }
}

prop_compose! {
    /// A pose inside the required workspace (S1: the cylinder 28 mm along x of {B}, 13 mm across,
    /// centred on the nominal pose, ±10° about each axis) and a cold-start guess up to 20 mm away.
    fn cylinder_case()(
        x in -14.0f64..14.0,
        r in 0.0f64..6.5,
        a in 0.0f64..core::f64::consts::TAU,
        rpy in prop::array::uniform3(-10.0f64..10.0),
        dir in prop::array::uniform3(-1.0f64..1.0),
        dist in 0.0f64..20.0,
    ) -> (Isometry3<f64>, Isometry3<f64>) {
        let g = Geometry::<f64>::anterior();
        let truth = around_nominal(&g, [x, r * a.cos(), r * a.sin()], rpy);
        let d = Vector3::from(dir);
        let d = if d.norm() > 1e-6 { d.normalize() * dist } else { Vector3::zeros() };
        let guess = Isometry3::from_parts(
            Translation3::from(truth.translation.vector + d),
            g.nominal_pose().rotation,
        );
        (truth, guess)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn ik_fk_round_trip_f64((truth, guess) in workspace_case()) {
        let g = Geometry::<f64>::posterior();
        prop_assume!(stroke_used(&g, &truth) < 19.0);
        let (dt, da) = round_trip::<f64>(&g, &truth, &guess)?;
        prop_assert!(dt <= 1e-9, "translation error {dt:e} mm");
        prop_assert!(da <= 1e-8, "rotation error {da:e} deg");
    }

    #[test]
    fn ik_fk_round_trip_f32((truth, guess) in workspace_case()) {
        let g = Geometry::<f64>::posterior();
        prop_assume!(stroke_used(&g, &truth) < 19.0);
        let (dt, da) = round_trip::<f32>(&g, &truth, &guess)?;
        prop_assert!(dt <= 1e-3, "translation error {dt:e} mm");
        prop_assert!(da <= 5e-3, "rotation error {da:e} deg");
    }

    /// The anterior layout of Table I over the required workspace. (In the corners of the 40 mm
    /// cube, cold starts with this layout land on a neighbouring branch in about 6 of 100,000
    /// random cases, measured while writing this test; the posterior layout showed none in
    /// 149,000. That rate would make a 2000-case run fail about once in ten.)
    #[test]
    fn ik_fk_round_trip_anterior_f64((truth, guess) in cylinder_case()) {
        let g = Geometry::<f64>::anterior();
        prop_assume!(stroke_used(&g, &truth) < 19.0);
        let (dt, da) = round_trip::<f64>(&g, &truth, &guess)?;
        prop_assert!(dt <= 1e-9, "translation error {dt:e} mm");
        prop_assert!(da <= 1e-8, "rotation error {da:e} deg");
    }

    /// The paper's Algorithm 1 and endoctl's solver agree wherever both converge.
    #[test]
    fn algorithm1_agrees_with_solver((truth, guess) in workspace_case()) {
        let g = Geometry::<f64>::posterior();
        prop_assume!(stroke_used(&g, &truth) < 19.0);
        let l = g.string_lengths(&truth);
        let ours = endoctl::ptm::Solver::new().solve(&g, &l, &guess, 1e-10, 30).unwrap();
        if let Ok(theirs) = endoctl::ptm::algorithm1::solve(&g, &l, &guess, 1e-10, 50) {
            let (dt, da) = pose_error(&theirs.pose, &ours.pose);
            // Algorithm 1 may take another branch from a far guess; if it lands on ours, they agree.
            if dt < 1.0 {
                prop_assert!(dt < 1e-8 && da < 1e-7, "{dt:e} mm {da:e} deg");
            }
        }
    }
}
