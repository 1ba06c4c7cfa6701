//! Every `PtmError` variant triggered through the public API, with the fault ids of
//! `docs/faults.md` (F2–F5). After each refused sample the tracker must keep its last good pose and
//! recover on the next good one.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use common::*;
use endoctl::nalgebra::{Isometry3, Vector3};
use endoctl::ptm::{Geometry, PointSet, PtmError, Solver, Tracker, TrackerConfig};

fn registered_tracker() -> (Geometry<f64>, Tracker<f64>, [f64; 6]) {
    let g = Geometry::<f64>::posterior();
    let mut t = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    // Rounded to 1/1024 mm so that l0 ± 19 mm is exact in binary floating point.
    let l0 = g
        .string_lengths(&g.nominal_pose())
        .map(|l| (l * 1024.0).round() / 1024.0);
    t.register(&l0).unwrap();
    (g, t, l0)
}

/// The tracker still holds `pose` and accepts a good sample near it.
fn assert_recovers(g: &Geometry<f64>, t: &mut Tracker<f64>, pose: &Isometry3<f64>) {
    assert_eq!(
        t.last().map(|e| e.pose),
        Some(*pose),
        "last good pose was lost"
    );
    let near = around_nominal(g, [0.01, -0.02, 0.01], [0.01, 0.0, -0.01]);
    let est = t
        .update(&g.string_lengths(&near))
        .expect("recovery on the next good sample");
    assert!(pose_error(&est.pose, &near).0 < 1e-9);
}

#[test]
fn f2_non_finite_and_subnormal_lengths_are_refused() {
    // F2
    let (g, mut t, l0) = registered_tracker();
    let good = t.last().unwrap().pose;
    for bad in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE / 4.0,
    ] {
        for s in 0..6 {
            let mut l = l0;
            l[s] = bad;
            assert_eq!(
                t.update(&l),
                Err(PtmError::NonFiniteLength { string: s as u8 }),
                "{bad}"
            );
        }
    }
    assert_recovers(&g, &mut t, &good);
}

#[test]
fn f3_lengths_outside_the_sensor_range_are_refused() {
    // F3
    let g = Geometry::<f64>::posterior();
    let mut cfg = TrackerConfig::default();
    cfg.sensor_range_mm = Some((30.0, 68.0));
    let mut t = Tracker::new(g, cfg, g.nominal_pose()).unwrap();
    let l0 = g.string_lengths(&g.nominal_pose());
    let good = t.update(&l0).unwrap().pose;
    let mut l = l0;
    l[4] = 68.5;
    assert!(matches!(
        t.update(&l),
        Err(PtmError::OutOfSensorRange { string: 4, .. })
    ));
    l[4] = 29.0;
    assert!(matches!(
        t.update(&l),
        Err(PtmError::OutOfSensorRange { string: 4, .. })
    ));
    // Without a configured range, a non-positive length is still refused.
    let mut t2 = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    let mut l = l0;
    l[0] = -1.0;
    assert!(matches!(
        t2.update(&l),
        Err(PtmError::OutOfSensorRange { string: 0, .. })
    ));
    l[0] = 0.0;
    assert!(matches!(
        t2.update(&l),
        Err(PtmError::OutOfSensorRange { string: 0, .. })
    ));
    assert_recovers(&g, &mut t, &good);
}

#[test]
fn f3_each_string_at_each_stroke_end_is_refused() {
    // F3
    let (g, mut t, l0) = registered_tracker();
    let good = t.last().unwrap().pose;
    for s in 0..6 {
        for sign in [1.0, -1.0] {
            let mut l = l0;
            l[s] += sign * 19.0;
            match t.update(&l) {
                Err(PtmError::StrokeExceeded {
                    string,
                    deviation_mm,
                    limit_mm,
                }) => {
                    assert_eq!(usize::from(string), s);
                    assert_eq!(deviation_mm, (sign * 19.0) as f32);
                    assert_eq!(limit_mm, 19.0);
                }
                other => panic!("string {s} at {sign}×19 mm: {other:?}"),
            }
            l[s] = l0[s] + sign * 25.0;
            assert!(matches!(t.update(&l), Err(PtmError::StrokeExceeded { .. })));
        }
    }
    // Just inside the stroke the sample passes the stroke check (it then fails the jump check:
    // one string alone cannot move 18.9 mm).
    let mut l = l0;
    l[2] += 18.9;
    assert!(!matches!(
        t.update(&l),
        Err(PtmError::StrokeExceeded { .. })
    ));
    assert_recovers(&g, &mut t, &good);
}

#[test]
fn f4_ill_conditioned_jacobian_is_refused() {
    // F4: a limit below the workspace's conditioning, and a geometry whose strings are parallel
    // (singular Jacobian: the loose-string picture taken to its end).
    let g = Geometry::<f64>::posterior();
    let mut cfg = TrackerConfig::default();
    cfg.max_condition = 5.0;
    let mut t = Tracker::new(g, cfg, g.nominal_pose()).unwrap();
    let l0 = g.string_lengths(&g.nominal_pose());
    match t.update(&l0) {
        Err(PtmError::IllConditioned { condition, limit }) => {
            assert!(condition > 5.0 && condition < 100.0, "{condition}");
            assert_eq!(limit, 5.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(t.last().is_none(), "no pose from an ill-conditioned solve");

    let anchors = *g.anchors();
    let bases = anchors.map(|a| a + Vector3::new(40.0, 0.0, 0.0));
    let parallel = Geometry::new(anchors, bases).unwrap();
    let mut t = Tracker::new(parallel, TrackerConfig::default(), Isometry3::identity()).unwrap();
    let l = parallel.string_lengths(&Isometry3::identity());
    assert!(matches!(t.update(&l), Err(PtmError::IllConditioned { .. })));
}

#[test]
fn f4_a_jump_is_refused_and_the_last_pose_kept() {
    // F4: a snagged string (one length jumps by 3 mm) and a whole-pose jump of 3 mm.
    let (g, mut t, l0) = registered_tracker();
    let good = t.last().unwrap().pose;
    let mut l = l0;
    l[1] += 3.0;
    match t.update(&l) {
        Err(PtmError::Jump { translation_mm, .. }) => assert!(translation_mm > 2.0),
        other => panic!("{other:?}"),
    }
    let far = around_nominal(&g, [3.0, 0.0, 0.0], [0.0; 3]);
    assert!(matches!(
        t.update(&g.string_lengths(&far)),
        Err(PtmError::Jump { .. })
    ));
    let tilted = around_nominal(&g, [0.0; 3], [0.0, 3.0, 0.0]);
    match t.update(&g.string_lengths(&tilted)) {
        Err(PtmError::Jump { rotation_deg, .. }) => assert!((rotation_deg - 3.0).abs() < 1e-3),
        other => panic!("{other:?}"),
    }
    assert_recovers(&g, &mut t, &good);
    // `reseed` is the application's way to accept the new pose after all.
    t.reseed(far);
    let est = t.update(&g.string_lengths(&far)).unwrap();
    assert!(pose_error(&est.pose, &far).0 < 1e-9);
}

#[test]
fn f4_all_strings_equal_never_yields_a_pose_from_a_tracked_state() {
    // F4: all six strings reading the same length (a common wiring or sensor failure).
    let (g, mut t, l0) = registered_tracker();
    let good = t.last().unwrap().pose;
    for len in [45.0, 50.0, 55.0, 60.0] {
        let r = t.update(&[len; 6]);
        assert!(r.is_err(), "equal strings {len} mm gave {r:?}");
    }
    let _ = l0;
    assert_recovers(&g, &mut t, &good);
}

#[test]
fn f5_iteration_cap_reports_not_converged() {
    // F5
    let g = Geometry::<f64>::posterior();
    let mut cfg = TrackerConfig::default();
    cfg.max_iterations = 1;
    let mut t = Tracker::new(g, cfg, g.nominal_pose()).unwrap();
    let far = around_nominal(&g, [12.0, -5.0, 4.0], [5.0, -5.0, 0.0]);
    match t.update(&g.string_lengths(&far)) {
        Err(PtmError::NotConverged {
            iterations,
            residual_mm,
        }) => {
            assert_eq!(iterations, 1);
            assert!(residual_mm > 1e-6);
        }
        other => panic!("{other:?}"),
    }
    assert!(t.last().is_none());
}

#[test]
fn f5_inconsistent_lengths_report_divergence() {
    // F5: lengths no pose can produce (anchor span 36 mm, base span 90 mm, strings 1 mm).
    let g = Geometry::<f64>::posterior();
    let mut t = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    // Newton stalls (the residual stops decreasing for STALL_LIMIT full steps): divergence.
    let r = t.update(&[1.0; 6]);
    assert!(matches!(r, Err(PtmError::Diverged { .. })), "{r:?}");
    assert!(t.last().is_none());
    // A non-finite guess (only reachable through the solver directly) is divergence at once.
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    let l0 = g.string_lengths(&g.nominal_pose());
    let r = Solver::new().solve(&g, &l0, &nan, 1e-10, 30);
    assert!(
        matches!(
            r,
            Err(PtmError::Diverged { iteration: 0, .. }) | Err(PtmError::IllConditioned { .. })
        ),
        "{r:?}"
    );
}

#[test]
fn f5_unreachable_lengths_never_yield_a_pose() {
    // F5: two strings a kilometre long, four 1 mm long.
    let g = Geometry::<f64>::posterior();
    let mut t = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    let r = t.update(&[1.0e6, 1.0, 1.0, 1.0e6, 1.0, 1.0]);
    assert!(
        matches!(
            r,
            Err(PtmError::Diverged { .. } | PtmError::NotConverged { .. })
        ),
        "{r:?}"
    );
}

#[test]
fn f14_invalid_configuration_is_refused_field_by_field() {
    // F14 (configuration) as it applies to the tracker.
    let g = Geometry::<f64>::posterior();
    let base = TrackerConfig::<f64>::default();
    type Breaker = fn(&mut TrackerConfig<f64>);
    let cases: [(&str, Breaker); 10] = [
        ("tolerance", |c| c.tolerance = 0.0),
        ("tolerance", |c| c.tolerance = f64::NAN),
        ("max_iterations", |c| c.max_iterations = 0),
        ("max_condition", |c| c.max_condition = 0.5),
        ("half_stroke_mm", |c| c.half_stroke_mm = -19.0),
        ("sensor_range_mm", |c| {
            c.sensor_range_mm = Some((60.0, 30.0))
        }),
        ("sensor_range_mm", |c| c.sensor_range_mm = Some((0.0, 30.0))),
        ("sensor_range_mm", |c| {
            c.sensor_range_mm = Some((10.0, f64::INFINITY))
        }),
        ("max_jump_mm", |c| c.max_jump_mm = f64::INFINITY),
        ("max_jump_deg", |c| c.max_jump_deg = 0.0),
    ];
    for (field, break_it) in cases {
        let mut c = base;
        break_it(&mut c);
        let expected = Err(PtmError::InvalidConfig { field });
        assert_eq!(c.validate(), expected.map(|_: ()| ()));
        // The constructor refuses it, naming the field: no tracker, so no pose, exists.
        assert_eq!(
            Tracker::new(g, c, g.nominal_pose()).err(),
            Some(PtmError::InvalidConfig { field })
        );
    }
    let nan_guess = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(
        Tracker::new(g, base, nan_guess).err(),
        Some(PtmError::InvalidConfig { field: "initial" })
    );
}

#[test]
fn geometry_errors_through_the_public_api() {
    let g = Geometry::<f32>::posterior();
    let mut a = *g.anchors();
    a[0].x = f32::NAN;
    assert_eq!(
        Geometry::new(a, *g.bases()),
        Err(PtmError::NonFiniteGeometry {
            set: PointSet::Anchors,
            index: 0
        })
    );
    let mut b = *g.bases();
    b[2] = b[5];
    assert!(matches!(
        Geometry::new(*g.anchors(), b),
        Err(PtmError::CoincidentPoints {
            set: PointSet::Bases,
            first: 2,
            second: 5,
            ..
        })
    ));
    let line = core::array::from_fn(|i| Vector3::new(i as f32, 2.0 * i as f32, 0.0));
    assert!(matches!(
        Geometry::new(line, *g.bases()),
        Err(PtmError::Collinear { .. })
    ));
}

#[test]
fn errors_display_their_numbers() {
    let e = PtmError::StrokeExceeded {
        string: 2,
        deviation_mm: -19.5,
        limit_mm: 19.0,
    };
    assert_eq!(
        e.to_string(),
        "string s3 moved -19.5 mm from its registered length (limit ±19 mm)"
    );
    let e = PtmError::Jump {
        translation_mm: 3.0,
        rotation_deg: 0.5,
    };
    assert!(e.to_string().contains("3 mm"));
}

#[test]
fn registration_after_repositioning_is_not_a_jump() {
    // A new registration (after a file exchange the robot is repositioned) may be far from the
    // last estimate; it becomes the new stroke reference.
    let (g, mut t, _) = registered_tracker();
    let moved = around_nominal(&g, [6.0, -3.0, 2.0], [4.0, -3.0, 0.0]);
    let l = g.string_lengths(&moved);
    assert!(matches!(t.update(&l), Err(PtmError::Jump { .. })));
    let est = t.register(&l).unwrap();
    assert!(pose_error(&est.pose, &moved).0 < 1e-9);
    assert_eq!(t.registered_lengths(), Some(&l));
    assert_eq!(t.registered_pose(), Some(&est.pose));
    // Strokes are now measured from the new reference.
    let mut far = l;
    far[0] += 19.5;
    assert!(matches!(
        t.update(&far),
        Err(PtmError::StrokeExceeded { string: 0, .. })
    ));
}

// F3: a string changing faster than `max_string_rate_mm_s` (250 mm/s) between two timed samples
// is refused as an implausible rate of change, with the string, its rate and the limit; the
// tracker keeps its last good pose and accepts the next good sample. A change within the limit,
// or the same change over a longer interval, is accepted; a change in no time is an infinite
// rate; `update` without a time has no rate check.
#[test]
fn f3_implausible_rate_of_change() {
    use endoctl::Instant;
    let at = |ms: u64| Instant::from_micros(1_000 * ms);
    let g = Geometry::<f64>::posterior();
    let mut t = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    let l0 = g.string_lengths(&g.nominal_pose());
    t.register_at(&l0, at(0)).unwrap();
    let good = t.update_at(&l0, at(2)).unwrap().pose;
    // 0.8 mm in 2 ms on s3: 400 mm/s, within the 2 mm / 2° jump limit.
    let mut glitch = l0;
    glitch[2] += 0.8;
    // F3
    match t.update_at(&glitch, at(4)) {
        Err(PtmError::ImplausibleRate {
            string: 2,
            rate_mm_s,
            limit_mm_s,
        }) => {
            assert!((rate_mm_s - 400.0).abs() < 0.01, "{rate_mm_s}");
            assert_eq!(limit_mm_s, 250.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(t.last().map(|e| e.pose), Some(good));
    assert_eq!(
        endoctl::Fault::of_ptm(&PtmError::ImplausibleRate {
            string: 2,
            rate_mm_s: 400.0,
            limit_mm_s: 250.0
        }),
        endoctl::Fault::F3
    );
    // The next good sample, compared with the last accepted one (4 ms earlier), is accepted.
    assert!(t.update_at(&l0, at(6)).is_ok());
    // 0.4 mm in 2 ms (200 mm/s) is plausible; 0.4 mm back, too.
    let mut slow = l0;
    slow[2] += 0.4;
    assert!(t.update_at(&slow, at(8)).is_ok());
    assert!(t.update_at(&l0, at(10)).is_ok());
    // The 0.8 mm over 10 ms (80 mm/s) is plausible.
    assert!(t.update_at(&glitch, at(20)).is_ok());
    // A change with the same sample time: infinite rate (F3).
    assert!(matches!(
        t.update_at(&l0, at(20)),
        Err(PtmError::ImplausibleRate { string: 2, rate_mm_s, .. }) if rate_mm_s == f32::INFINITY
    ));
    // The same sample again at the same time is no change at all.
    assert!(t.update_at(&glitch, at(20)).is_ok());
    // Without a time there is no rate check, and no reference for the next timed sample.
    assert!(t.update(&l0).is_ok());
    assert!(t.update_at(&glitch, at(22)).is_ok());
    // F14: the limit is validated.
    let mut c = TrackerConfig::<f64>::default();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        c.max_string_rate_mm_s = bad;
        assert_eq!(
            c.validate(),
            Err(PtmError::InvalidConfig {
                field: "max_string_rate_mm_s"
            })
        );
    }
}
