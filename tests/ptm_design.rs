//! The PTM design tools on small inputs with known answers: a symmetric layout whose condition
//! number and string distances follow by hand, a candidate violating each validity rule, the
//! exactness of the pruned search against the unpruned evaluation, Monte Carlo with zero error,
//! workspace limits, interference, and seeded determinism across thread counts.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::host::ptm_design::evaluate::{
    condition_number_1, condition_number_2_svd, segment_distance_mm, to_rows,
};
use endoctl::host::ptm_design::*;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, kinematics};

const R: f64 = 19.0;
const L: f64 = 50.0;

/// Strings along ±x, ±y, ±z of {B} at identity, anchors at distance r on the three axes:
/// s1 a = (0, r, 0) u = x̂, s2 a = (0, −r, 0) u = x̂, s3 a = (0, 0, r) u = ŷ, s4 a = (0, 0, −r)
/// u = ŷ, s5 a = (r, 0, 0) u = ẑ, s6 a = (−r, 0, 0) u = ẑ. Row i of J is (u_i, a_i × u_i), and
/// with the lever L = r each pair of rows is (e_k ± e_m)-shaped: J_s = √2 × an orthogonal matrix,
/// so cond₂ = 1, ‖J_s‖₁ = 2, ‖J_s⁻¹‖₁ = 1 and cond₁ = 2.
fn symmetric() -> Geometry<f64> {
    let anchors = [
        Vector3::new(0.0, R, 0.0),
        Vector3::new(0.0, -R, 0.0),
        Vector3::new(0.0, 0.0, R),
        Vector3::new(0.0, 0.0, -R),
        Vector3::new(R, 0.0, 0.0),
        Vector3::new(-R, 0.0, 0.0),
    ];
    let dirs = [
        Vector3::x(),
        Vector3::x(),
        Vector3::y(),
        Vector3::y(),
        Vector3::z(),
        Vector3::z(),
    ];
    let mut bases = anchors;
    for (b, u) in bases.iter_mut().zip(&dirs) {
        *b -= u * L;
    }
    Geometry::new(anchors, bases).unwrap()
}

/// A prism along x, edges at circumradius 5 about the x axis from x = −40 to −25: h2 sits at
/// (x, 5, 0), 14 mm from s1 (the line y = 19, z = 0, x ∈ [−50, 0]). (Up to x = −10 it would be
/// pierced by s6, which runs along z at x = −19: see the next test.)
fn slim_handpiece() -> Handpiece {
    Handpiece::new(
        Vector3::new(-40.0, 0.0, 0.0),
        Vector3::new(-25.0, 0.0, 0.0),
        5.0,
        0.0,
    )
}

#[test]
fn symmetric_layout_has_hand_computed_condition_and_distances() {
    let g = symmetric();
    assert!((g.lever() - R).abs() < 1e-12);
    let id = Isometry3::identity();
    let m = DesignModel::new(&g, &slim_handpiece(), &id).unwrap();
    let e1 = m.evaluate_pose(&id, ConditionMeasure::OneNorm);
    let e2 = m.evaluate_pose(&id, ConditionMeasure::TwoNormSvd);
    assert!((e1.condition - 2.0).abs() < 1e-12, "{}", e1.condition);
    assert!((e2.condition - 1.0).abs() < 1e-12, "{}", e2.condition);
    assert!(e1.lengths_mm.iter().all(|l| (l - L).abs() < 1e-12));
    assert_eq!(e1.max_displacement_mm, 0.0);
    // s1 ∥ s2 at 2r; s1–s3: closest at the anchors (0, r, 0)–(0, 0, r), r√2; s2–s3: r.
    let d = &e1.pair_distances_mm;
    assert_eq!(PAIRS[0], Pair::Strings(0, 1));
    assert!((d[0] - 2.0 * R).abs() < 1e-12, "{}", d[0]);
    assert!((d[1] - R * 2f64.sqrt()).abs() < 1e-12, "{}", d[1]);
    assert!((d[2] - R).abs() < 1e-12, "{}", d[2]);
    // s1–h2 (index 6 + 3·0 + 1).
    assert_eq!(PAIRS[7], Pair::Edge { string: 0, edge: 1 });
    assert!((d[7] - 14.0).abs() < 1e-12, "{}", d[7]);
    assert!(!e1.penetrates);
    let mut long = slim_handpiece();
    long.axis_end_mm.x = -10.0;
    let m = DesignModel::new(&g, &long, &id).unwrap();
    assert!(m.evaluate_pose(&id, ConditionMeasure::OneNorm).penetrates);
}

#[test]
fn lu_condition_equals_the_kinematics_module_and_brackets_svd() {
    let g = Geometry::<f64>::posterior();
    let set = PoseSet::new(PoseSetSpec::s1(3.0, 5.0), Placement::table_i()).unwrap();
    let model =
        DesignModel::new(&g, &Handpiece::table_i_default(), &set.registered_pose()).unwrap();
    for t in 0..set.tilts().len() {
        for p in (0..set.positions().len()).step_by(11) {
            let pose = set.pose(t, p).unwrap();
            let j = kinematics::jacobian(&g, &pose);
            let reference = kinematics::condition_number_1(&g, &j, &j.try_inverse().unwrap());
            let fast = model
                .evaluate_pose(&pose, ConditionMeasure::OneNorm)
                .condition;
            assert!(
                (fast - reference).abs() <= 1e-9 * reference,
                "{fast} vs {reference}"
            );
            let two = kinematics::condition_number(&g, &j);
            assert!(fast >= two / 6.0 - 1e-9 && fast <= 6.0 * two + 1e-9);
            let svd = model
                .evaluate_pose(&pose, ConditionMeasure::TwoNormSvd)
                .condition;
            assert!((svd - two).abs() <= 1e-9 * two);
        }
    }
}

#[test]
fn lu_condition_of_known_matrices() {
    // Diagonal: cond₁ = max/min.
    let mut a = [[0.0; 6]; 6];
    for (i, row) in a.iter_mut().enumerate() {
        row[i] = [3.0, -1.0, 0.5, 2.0, 4.0, 1.0][i];
    }
    assert!((condition_number_1(&a) - 8.0).abs() < 1e-12);
    // A row permutation needs pivoting and does not change the 1-norm condition.
    a.swap(0, 5);
    a.swap(1, 3);
    assert!((condition_number_1(&a) - 8.0).abs() < 1e-12);
    // Singular and non-finite matrices are infinitely ill-conditioned.
    let mut s = a;
    s[2] = s[4];
    assert_eq!(condition_number_1(&s), f64::INFINITY);
    let mut n = a;
    n[0][0] = f64::NAN;
    assert!(!(condition_number_1(&n) <= 1e300));
    assert_eq!(condition_number_2_svd(&[[0.0; 6]; 6]), f64::INFINITY);
    // Against nalgebra's inverse on a dense matrix.
    let m = endoctl::nalgebra::Matrix6::<f64>::from_fn(|i, j| {
        ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 9.0 } else { 0.0 }
    });
    let inv = m.try_inverse().unwrap();
    let norm1 = |m: &endoctl::nalgebra::Matrix6<f64>| {
        m.column_iter()
            .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let want = norm1(&m) * norm1(&inv);
    let got = condition_number_1(&to_rows(&m));
    assert!((got - want).abs() < 1e-10 * want, "{got} vs {want}");
}

#[test]
fn segment_distances_by_hand() {
    let v = Vector3::new;
    let d = |p1: Vector3<f64>, q1: Vector3<f64>, p2: Vector3<f64>, q2: Vector3<f64>| {
        segment_distance_mm(&p1, &q1, &p2, &q2)
    };
    // Skew, closest points interior: unit-distance crossing.
    assert!((d(v(-1., 0., 0.), v(1., 0., 0.), v(0., -1., 1.), v(0., 1., 1.)) - 1.0).abs() < 1e-12);
    // Parallel, overlapping.
    assert!((d(v(0., 0., 0.), v(4., 0., 0.), v(1., 3., 0.), v(9., 3., 0.)) - 3.0).abs() < 1e-12);
    // Parallel, disjoint along the line: endpoint to endpoint (3, 4, 0) → 5.
    assert!((d(v(0., 0., 0.), v(1., 0., 0.), v(4., 4., 0.), v(9., 4., 0.)) - 5.0).abs() < 1e-12);
    // Closest point at an end of one segment, interior of the other.
    assert!(
        (d(v(0., 0., 0.), v(0., 0., 1.), v(-1., 2., 3.), v(1., 2., 3.)) - 8f64.sqrt()).abs()
            < 1e-12
    );
    // Intersecting.
    assert!(d(v(-1., 0., 0.), v(1., 0., 0.), v(0., -1., 0.), v(0., 1., 0.)).abs() < 1e-12);
    // Degenerate: a point and a segment.
    assert!((d(v(0., 2., 0.), v(0., 2., 0.), v(-1., 0., 0.), v(1., 0., 0.)) - 2.0).abs() < 1e-12);
}

fn small_set() -> PoseSet {
    PoseSet::new(PoseSetSpec::s1(3.0, 5.0), Placement::table_i()).unwrap()
}

#[test]
fn each_validity_rule_rejects_a_candidate() {
    let poses = small_set();
    let ok = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::TableI);
    let cfg = SearchConfig::default();
    assert!(
        evaluate_candidate(&ok, &poses, &cfg)
            .unwrap()
            .loss()
            .is_some()
    );

    let rule = |r: CandidateResult| match r.outcome {
        CandidateOutcome::Invalid { rule, .. } => Some(rule),
        CandidateOutcome::Valid { .. } => None,
    };
    // Geometry: θ₁ = θ₂ makes two anchors coincide.
    let twin = Candidate::new(19.0, [1.2, 1.2, 2.6], CosineSign::TableI);
    assert_eq!(
        rule(evaluate_candidate(&twin, &poses, &cfg).unwrap()),
        Some(Rule::Geometry)
    );
    // Stroke: a cylinder 60 mm deep moves the anchor ±30 mm from its registered pose.
    let mut deep = PoseSetSpec::s1(6.0, 10.0);
    deep.depth_max_mm = 60.0;
    let deep = PoseSet::new(deep, Placement::table_i()).unwrap();
    let r = evaluate_candidate(&ok, &deep, &cfg).unwrap();
    assert_eq!(rule(r), Some(Rule::Stroke));
    if let CandidateOutcome::Invalid { value, .. } = r.outcome {
        assert!(value > 19.0);
    }
    // Collision: a handpiece of 30 mm circumradius sits across the strings.
    let mut fat = cfg;
    fat.handpiece = Handpiece::new(
        Vector3::new(10.0, 0.0, 0.0),
        Vector3::new(40.0, 0.0, 0.0),
        30.0,
        0.0,
    );
    assert_eq!(
        rule(evaluate_candidate(&ok, &poses, &fat).unwrap()),
        Some(Rule::Collision)
    );
    // Collision by contact distance alone: strings as 1 mm-thick cords against a prism that the
    // lines clear by less than that.
    let mut close = cfg;
    close.handpiece.circumradius_mm = 10.0;
    let clearance = match evaluate_candidate(&ok, &poses, &close).unwrap().outcome {
        CandidateOutcome::Valid { .. } => {
            let set = small_set();
            let g = Geometry::new(ok.anchors, cfg.bases).unwrap();
            let m = DesignModel::new(&g, &close.handpiece, &set.registered_pose()).unwrap();
            let mut min = f64::INFINITY;
            for t in 0..set.tilts().len() {
                for p in 0..set.positions().len() {
                    let e = m.evaluate_pose(&set.pose(t, p).unwrap(), ConditionMeasure::OneNorm);
                    min = min.min(
                        e.pair_distances_mm[6..]
                            .iter()
                            .copied()
                            .fold(f64::INFINITY, f64::min),
                    );
                }
            }
            min
        }
        CandidateOutcome::Invalid { .. } => panic!("the default handpiece should be clear"),
    };
    close.limits.contact_mm = clearance + 0.01;
    assert_eq!(
        rule(evaluate_candidate(&ok, &poses, &close).unwrap()),
        Some(Rule::Collision)
    );
    close.limits.contact_mm = clearance - 0.01;
    assert_eq!(rule(evaluate_candidate(&ok, &poses, &close).unwrap()), None);
    // Condition: all six anchors bunched near the bottom of the circle are nearly unobservable
    // in rotation.
    let bunched = Candidate::new(19.0, [0.20, 0.26, 0.32], CosineSign::TableI);
    let r = evaluate_candidate(&bunched, &poses, &cfg).unwrap();
    assert_eq!(rule(r), Some(Rule::Condition), "{r:?}");
    // And the limit itself: the good layout fails a limit below its own condition numbers.
    let mut strict = cfg;
    strict.limits.condition_max = 5.0;
    assert_eq!(
        rule(evaluate_candidate(&ok, &poses, &strict).unwrap()),
        Some(Rule::Condition)
    );
}

#[test]
fn pruned_search_equals_unpruned_evaluation() {
    let poses = small_set();
    let cfg = SearchConfig::default();
    for theta in [[1.15, 1.23, 2.67], [0.6, 1.4, 2.2], [1.0, 2.0, 2.9]] {
        let c = Candidate::new(19.0, theta, CosineSign::TableI);
        let r = evaluate_candidate(&c, &poses, &cfg).unwrap();
        let g = Geometry::new(c.anchors, cfg.bases).unwrap();
        let m = DesignModel::new(&g, &cfg.handpiece, &poses.registered_pose()).unwrap();
        let (mut sum, mut dmin, mut disp, mut cmax) = (0.0, f64::INFINITY, 0.0f64, 0.0f64);
        let mut pair = Pair::Strings(0, 0);
        for t in 0..poses.tilts().len() {
            for p in 0..poses.positions().len() {
                let e = m.evaluate_pose(&poses.pose(t, p).unwrap(), ConditionMeasure::OneNorm);
                sum += e.condition;
                cmax = cmax.max(e.condition);
                disp = disp.max(e.max_displacement_mm);
                let (d, pr) = e.min_distance();
                if d < dmin {
                    dmin = d;
                    pair = pr;
                }
            }
        }
        let mean = sum / poses.len() as f64;
        match r.outcome {
            CandidateOutcome::Valid {
                loss,
                mean_condition,
                max_condition,
                min_distance_mm,
                min_pair,
                max_displacement_mm,
            } => {
                assert!((mean_condition - mean).abs() < 1e-9 * mean);
                assert!((max_condition - cmax).abs() < 1e-9 * cmax);
                assert!(
                    (min_distance_mm - dmin).abs() < 1e-9,
                    "{min_distance_mm} vs {dmin}"
                );
                assert_eq!(min_pair, pair);
                assert!((max_displacement_mm - disp).abs() < 1e-9);
                assert!((loss - (0.4 * mean - dmin + disp)).abs() < 1e-9);
            }
            CandidateOutcome::Invalid { .. } => panic!("{theta:?}: {r:?}"),
        }
        // Screening plus the full pass: at least every pose once.
        assert!(r.evaluations >= poses.len() as u64);
    }
}

#[test]
fn search_is_deterministic_across_thread_counts_and_picks_the_minimum() {
    let poses = PoseSet::new(PoseSetSpec::s1(4.0, 10.0), Placement::table_i()).unwrap();
    let cands = CandidateSpec::spread(19.0, 0.3, 2.9, 7)
        .unwrap()
        .generate()
        .unwrap();
    let mut cfg = SearchConfig::default();
    cfg.threads = 1;
    let a = search(&cands, &poses, &cfg).unwrap();
    cfg.threads = 2;
    let b = search(&cands, &poses, &cfg).unwrap();
    assert_eq!(a.results, b.results);
    assert_eq!(a.best, b.best);
    let best = a.best_result().unwrap().loss().unwrap();
    assert!(a.results.iter().filter_map(|r| r.loss()).all(|l| l >= best));
    assert!(a.valid_count() > 0 && a.valid_count() < cands.len());
    assert!(a.evals_per_s_per_core() > 0.0);
}

#[test]
fn monte_carlo_with_zero_error_recovers_the_pose() {
    let g = Geometry::<f64>::posterior();
    let p = Placement::table_i();
    let mut spec = MonteCarloSpec::paper(g.nominal_pose(), p.tip_in_base_mm());
    spec.draws = 300;
    spec.error_max_mm = 0.0;
    let r = monte_carlo(&g, &spec).unwrap();
    assert_eq!(r.failures, 0);
    for d in &r.draws {
        assert!(
            d.origin_error_mm < 1e-9 && d.tip_error_mm < 1e-9 && d.orientation_error_deg < 1e-8,
            "{d:?}"
        );
        assert_eq!(d.max_string_error_mm, 0.0);
    }
    assert_eq!(r.bins[0].count, 300);
}

#[test]
fn monte_carlo_is_seeded_and_thread_independent() {
    let g = Geometry::<f64>::posterior();
    let p = Placement::table_i();
    let mut spec = MonteCarloSpec::paper(g.nominal_pose(), p.tip_in_base_mm());
    spec.draws = 400;
    spec.threads = 1;
    let a = monte_carlo(&g, &spec).unwrap();
    spec.threads = 2;
    let b = monte_carlo(&g, &spec).unwrap();
    assert_eq!(a, b);
    spec.seed = 2;
    let c = monte_carlo(&g, &spec).unwrap();
    assert_ne!(a.draws[0].string_errors_mm, c.draws[0].string_errors_mm);
    // Errors are inside [0, 0.4), binned by their maximum; a uniform error gives about 1/64 of
    // the draws below 0.2 mm.
    assert!(
        a.draws
            .iter()
            .all(|d| d.string_errors_mm.iter().all(|e| (0.0..0.4).contains(e)))
    );
    assert_eq!(
        a.bins.iter().map(|b| b.count).sum::<usize>(),
        400 - a.failures
    );
    let s = a.subset(0.2, 1.0);
    assert!(s.count < 30, "{}", s.count);
    // A common-mode error (all six strings 0.1 mm longer) moves the pose: the solver finds the
    // pose of the lengths, not the truth.
    spec.error_min_mm = 0.1;
    spec.error_max_mm = 0.1;
    let d = monte_carlo(&g, &spec).unwrap();
    assert!(
        d.draws
            .iter()
            .all(|x| x.origin_error_mm > 0.05 && x.origin_error_mm < 1.0)
    );
}

#[test]
fn workspace_follows_the_stroke_limit() {
    let g = Geometry::<f64>::posterior();
    let p = Placement::table_i();
    let mut spec = WorkspaceSpec::paper();
    spec.step_mm = 2.0;
    spec.dexterity_steps = 3;
    spec.half_stroke_mm = 1000.0;
    let all = workspace(&g, &p, &spec).unwrap();
    assert_eq!(all.n, 21);
    assert_eq!(all.fraction, 1.0);
    assert!(all.contains_cylinder());
    spec.half_stroke_mm = 2.0;
    let tight = workspace(&g, &p, &spec).unwrap();
    assert!(!tight.contains_cylinder());
    assert!(
        tight.fraction > 0.0 && tight.fraction < 0.1,
        "{}",
        tight.fraction
    );
    // The centre point (tilts ±5° about the tip) moves the strings by less than 2 mm.
    assert!(tight.is_inside(10, 10, 10));
    // A point's verdict is the direct computation: corner (0, 0, 0).
    spec.half_stroke_mm = 19.0;
    let w = workspace(&g, &p, &spec).unwrap();
    let x = w.point(0, 0, 0);
    let l0 = g.string_lengths(&p.anchor_pose(&spec.cylinder.centre(), 0.0, 0.0));
    let mut ok = true;
    for a in [-5f64, 0.0, 5.0] {
        for b in [-5f64, 0.0, 5.0] {
            let l = g.string_lengths(&p.anchor_pose(&x, a.to_radians(), b.to_radians()));
            ok &= l.iter().zip(&l0).all(|(l, l0)| (l - l0).abs() <= 19.0);
        }
    }
    assert_eq!(w.is_inside(0, 0, 0), ok);
}

#[test]
fn interference_reports_minima_and_tracks_without_failure() {
    let g = Geometry::<f64>::posterior();
    let p = Placement::table_i();
    let mut spec = TrajectorySpec::paper();
    spec.duration_s = 60.0;
    let h = Handpiece::table_i_default();
    let r = interference(&g, &p, &h, &spec).unwrap();
    assert_eq!(r.samples, 6001);
    assert_eq!(r.fk_failures, 0);
    assert!(r.fk_max_error_mm < 1e-8, "{}", r.fk_max_error_mm);
    assert!(r.max_speed_mm_s <= 2.5 + 1e-9, "{}", r.max_speed_mm_s);
    assert_eq!(r.penetrations, 0);
    let min_sh = r.pair_min_mm[6..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert_eq!(r.min_string_handpiece.0, min_sh);
    assert!(matches!(r.min_string_handpiece.1, Pair::Edge { .. }));
    assert!(matches!(r.min_string_string.1, Pair::Strings(..)));
    // Each sampled distance is at least the pair's reported minimum (the series agrees).
    assert!(
        r.series
            .iter()
            .all(|(_, sh, ss)| *sh >= min_sh && *ss >= r.min_string_string.0)
    );
    // A handpiece across the strings is pierced.
    let fat = Handpiece::new(
        Vector3::new(10.0, 0.0, 0.0),
        Vector3::new(40.0, 0.0, 0.0),
        30.0,
        0.0,
    );
    assert!(interference(&g, &p, &fat, &spec).unwrap().penetrations > 0);
    // Same seed, same run.
    assert_eq!(interference(&g, &p, &h, &spec).unwrap(), r);
}

#[test]
fn table_i_anchor_is_valid_and_its_registered_pose_is_nominal() {
    let poses = small_set();
    let g = Geometry::<f64>::posterior();
    let reg = poses.registered_pose();
    assert!((reg.translation.vector - g.nominal_pose().translation.vector).norm() < 1e-12);
    let c = Candidate::from_anchors(*g.anchors());
    let r = evaluate_candidate(&c, &poses, &SearchConfig::default()).unwrap();
    assert!(r.loss().is_some(), "{r:?}");
    // Moving the pose by a pure translation changes no distance between two strings' bases.
    let m = DesignModel::new(&g, &Handpiece::table_i_default(), &reg).unwrap();
    let moved = Isometry3::from_parts(
        Translation3::new(-9.0, 0.0, 0.0),
        UnitQuaternion::identity(),
    );
    let e = m.evaluate_pose(&moved, ConditionMeasure::OneNorm);
    assert!(
        (e.max_displacement_mm
            - (e.lengths_mm
                .iter()
                .zip(m.registered_lengths())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)))
        .abs()
            < 1e-12
    );
}

#[test]
fn monte_carlo_random_signs_bin_by_magnitude() {
    let g = Geometry::<f64>::posterior();
    let p = Placement::table_i();
    let mut spec = MonteCarloSpec::paper(g.nominal_pose(), p.tip_in_base_mm());
    spec.draws = 300;
    spec.random_sign = true;
    let r = monte_carlo(&g, &spec).unwrap();
    assert!(
        r.draws
            .iter()
            .any(|d| d.string_errors_mm.iter().any(|e| *e < 0.0))
    );
    for d in &r.draws {
        let m = d
            .string_errors_mm
            .iter()
            .fold(0.0f64, |a, e| a.max(e.abs()));
        assert_eq!(d.max_string_error_mm, m);
    }
}
