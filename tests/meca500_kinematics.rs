//! Meca500 kinematics against the recorded robot readings of `docs/meca500.md`, the Jacobian against
//! finite differences of the forward kinematics, Mecademic Euler round trips, and the Eq. 1 twist
//! mapping (round trip, first-order motion of the file frame, speed scaling, singularity guard,
//! fault inputs), for both scalars.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use common::lit;
use endoctl::Real;
use endoctl::meca500::{
    JOINT_LIMITS_DEG, JOINT_LIMITS_RAD, KinematicsError, TwistMapper, TwistMapperConfig,
    check_joints, euler_xyz_deg_from_rotation, flange_pose, jacobian, mecademic_from_pose,
    rotation_from_euler_xyz_deg, singularity_measure,
};
use endoctl::nalgebra::{
    Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6,
};
use proptest::prelude::*;

fn f<T: Real>(x: T) -> f64 {
    x.to_subset().unwrap()
}

/// Rotation angle between two rotation matrices, rad, from ‖Ra − Rb‖_F = 2√2 sin(θ/2) (accurate
/// for small angles in f32, unlike acos of the trace).
fn rot_err<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>) -> f64 {
    let d = f((a - b).norm());
    2.0 * (d / 8f64.sqrt()).min(1.0).asin()
}

fn wrap_deg(x: f64) -> f64 {
    let y = (x + 180.0).rem_euclid(360.0) - 180.0;
    if y == -180.0 { 180.0 } else { y }
}

fn deg_to_rad<T: Real>(q_deg: &[f64; 6]) -> [T; 6] {
    q_deg.map(|x| lit(x.to_radians()))
}

// ---------------------------------------------------------------------------------------------
// Recorded joint → pose pairs (docs/meca500.md) and the zero pose.

/// (joints deg, position mm, Mecademic Euler deg).
const REFERENCE: [([f64; 6], [f64; 3], [f64; 3]); 4] = [
    ([0.0; 6], [190.0, 0.0, 308.0], [0.0, 90.0, 0.0]),
    (
        [10.0, 0.0, 15.0, 0.0, -20.0, -50.0],
        [192.51, 33.945, 281.748],
        [-63.26, 78.831, 13.697],
    ),
    (
        [15.0, 16.0, -14.0, 7.0, 37.0, 50.0],
        [204.293, 60.055, 254.821],
        [-156.474, 47.040, -151.773],
    ),
    (
        [52.0, -13.0, -35.0, -38.0, 76.0, 91.0],
        [77.768, 31.618, 357.916],
        [-147.977, 66.959, -149.095],
    ),
];

/// Largest position error (mm), Euler-angle error (deg) and rotation error (deg) over the pairs.
fn reference_errors<T: Real>() -> (f64, f64, f64) {
    let (mut ep, mut ee, mut er) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (q, p, e) in REFERENCE {
        let pose = flange_pose(&deg_to_rad::<T>(&q));
        let (xyz, euler) = mecademic_from_pose(&pose);
        for (a, b) in xyz.iter().zip(p) {
            ep = ep.max((f(*a) - b).abs());
        }
        for (a, b) in euler.iter().zip(e) {
            ee = ee.max(wrap_deg(f(*a) - b).abs());
        }
        let r_ref = rotation_from_euler_xyz_deg(&e.map(lit::<T>));
        let r = pose.rotation.to_rotation_matrix();
        er = er.max(rot_err(r.matrix(), r_ref.matrix()).to_degrees());
    }
    println!("max errors: position {ep:.2e} mm, Euler {ee:.2e} deg, rotation {er:.2e} deg");
    (ep, ee, er)
}

#[test]
fn reference_pairs_f64() {
    let (ep, ee, er) = reference_errors::<f64>();
    assert!(
        ep < 0.01 && ee < 0.01 && er < 0.01,
        "{ep} mm, {ee} deg, {er} deg"
    );
}

#[test]
fn reference_pairs_f32() {
    // f32: the same 0.01 mm / 0.01° budget holds (the readings are rounded to 1e-3; f32 adds
    // ~1e-4 mm and ~1e-3° at most, the latter at the zero pose's β = 90°).
    let (ep, ee, er) = reference_errors::<f32>();
    assert!(
        ep < 0.01 && ee < 0.01 && er < 0.01,
        "{ep} mm, {ee} deg, {er} deg"
    );
}

#[test]
fn reference_pairs_fail_on_a_wrong_table() {
    // The test above can fail: a 1° error on J2 moves the first pair's flange by ~3 mm.
    let mut q = REFERENCE[1].0;
    q[1] += 1.0;
    let (xyz, _) = mecademic_from_pose(&flange_pose(&deg_to_rad::<f64>(&q)));
    let p = REFERENCE[1].1;
    assert!((xyz[0] - p[0]).abs() + (xyz[2] - p[2]).abs() > 1.0);
}

// ---------------------------------------------------------------------------------------------
// Jacobian vs central differences of flange_pose.

fn joints_in_limits() -> impl Strategy<Value = [f64; 6]> {
    let j = |i: usize| {
        let [lo, hi] = JOINT_LIMITS_RAD[i];
        lo.max(-std::f64::consts::PI)..hi.min(std::f64::consts::PI)
    };
    (j(0), j(1), j(2), j(3), j(4), j(5)).prop_map(|(a, b, c, d, e, g)| [a, b, c, d, e, g])
}

/// Max column error of the analytic Jacobian vs central differences with step `h` (rad):
/// (linear rows, mm/rad; angular rows, rad/rad).
fn jacobian_fd_error<T: Real>(q64: &[f64; 6], h: f64) -> (f64, f64) {
    let q: [T; 6] = q64.map(lit);
    let j = jacobian(&q);
    let (mut el, mut ea) = (0.0_f64, 0.0_f64);
    for i in 0..6 {
        let mut qp = q;
        let mut qm = q;
        qp[i] += lit(h);
        qm[i] -= lit(h);
        let (pp, pm) = (flange_pose(&qp), flange_pose(&qm));
        let dp = (pp.translation.vector - pm.translation.vector) / lit::<T>(2.0 * h);
        // R(q + h e_i) R(q − h e_i)ᵀ ≈ exp([ω 2h]×): ω from the skew part (sin θ ≈ θ).
        let dr = (pp.rotation * pm.rotation.inverse()).to_rotation_matrix();
        let m = dr.matrix();
        let w = Vector3::new(m.m32 - m.m23, m.m13 - m.m31, m.m21 - m.m12) / lit::<T>(4.0 * h);
        for r in 0..3 {
            el = el.max((f(dp[r]) - f(j[(r, i)])).abs());
            ea = ea.max((f(w[r]) - f(j[(r + 3, i)])).abs());
        }
    }
    (el, ea)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn jacobian_matches_finite_differences_f64(q in joints_in_limits()) {
        let (el, ea) = jacobian_fd_error::<f64>(&q, 1e-5);
        prop_assert!(el < 1e-5, "linear {el} mm/rad");
        prop_assert!(ea < 1e-8, "angular {ea}");
    }

    #[test]
    fn jacobian_matches_finite_differences_f32(q in joints_in_limits()) {
        // f32: h = 5 mrad; truncation ~h²/6 · 300 mm ≈ 1e-3, rounding ~3e-5 mm / 1e-2 ≈ 3e-3.
        let (el, ea) = jacobian_fd_error::<f32>(&q, 5e-3);
        prop_assert!(el < 3e-2, "linear {el} mm/rad");
        prop_assert!(ea < 2e-4, "angular {ea}");
    }
}

#[test]
fn jacobian_fd_check_can_fail() {
    // A Jacobian with one column swapped is far off the finite differences.
    let q = [0.2, 0.3, -0.5, 0.4, 0.9, -0.3];
    let mut j = jacobian(&q);
    j.swap_columns(1, 2);
    let h = 1e-5;
    let mut qp = q;
    let mut qm = q;
    qp[1] += h;
    qm[1] -= h;
    let dp =
        (flange_pose(&qp).translation.vector - flange_pose(&qm).translation.vector) / (2.0 * h);
    assert!((dp - j.fixed_view::<3, 1>(0, 1)).norm() > 1.0);
}

// ---------------------------------------------------------------------------------------------
// Euler angles.

fn euler_round_trip<T: Real>(
    e: [f64; 3],
    tol_rot_deg: f64,
    tol_angle_deg: f64,
) -> Result<(), TestCaseError> {
    let r = rotation_from_euler_xyz_deg(&e.map(lit::<T>));
    let out = euler_xyz_deg_from_rotation(&r);
    let back = rotation_from_euler_xyz_deg(&out);
    let err = rot_err(r.matrix(), back.matrix()).to_degrees();
    prop_assert!(err < tol_rot_deg, "{e:?} → {out:?}: {err} deg");
    let o = out.map(f);
    prop_assert!(o[1].abs() <= 90.0 && o[0].abs() <= 180.0 && o[2].abs() <= 180.0);
    if e[1].abs() < 89.0 {
        for k in 0..3 {
            prop_assert!(wrap_deg(o[k] - e[k]).abs() < tol_angle_deg, "{e:?} → {o:?}");
        }
    }
    Ok(())
}

fn gimbal_exact<T: Real>(a: f64, b: f64, g: f64, tol_deg: f64) -> Result<(), TestCaseError> {
    let r = rotation_from_euler_xyz_deg(&[a, b, g].map(lit::<T>));
    let o = euler_xyz_deg_from_rotation(&r).map(f);
    prop_assert_eq!(o[0], 0.0);
    prop_assert!((o[1] - b).abs() < tol_deg);
    let carried = if b > 0.0 { g + a } else { g - a };
    prop_assert!(
        wrap_deg(o[2] - carried).abs() < tol_deg,
        "{:?} vs {}",
        o,
        carried
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn euler_round_trip_f64(a in -180.0..180.0, b in -90.0..=90.0, g in -180.0..180.0) {
        euler_round_trip::<f64>([a, b, g], 1e-9, 1e-9)?;
    }

    #[test]
    fn euler_round_trip_f32(a in -180.0..180.0, b in -90.0..=90.0, g in -180.0..180.0) {
        euler_round_trip::<f32>([a, b, g], 0.05, 2e-3)?;
    }

    #[test]
    fn euler_near_gimbal_f64(a in -180.0..180.0, d in -12.0_f64..-1.0, s in prop::bool::ANY, g in -180.0..180.0) {
        // β within 10^d degrees of ±90°: on both sides of the switch to the α = 0 branch.
        let b = if s { 90.0 - 10f64.powf(d) } else { -90.0 + 10f64.powf(d) };
        // The α = 0 branch rebuilds the rotation within 2 cos β < 2√ε rad (3.0e-8 rad, 1.7e-6°).
        euler_round_trip::<f64>([a, b, g], 2e-6, 1.0)?;
    }

    #[test]
    fn euler_near_gimbal_f32(a in -180.0..180.0, d in -6.0_f64..-1.0, s in prop::bool::ANY, g in -180.0..180.0) {
        let b = if s { 90.0 - 10f64.powf(d) } else { -90.0 + 10f64.powf(d) };
        euler_round_trip::<f32>([a, b, g], 0.05, 1.0)?;
    }

    #[test]
    fn euler_gimbal_exact_f64(a in -180.0..180.0, s in prop::bool::ANY, g in -180.0..180.0) {
        gimbal_exact::<f64>(a, if s { 90.0 } else { -90.0 }, g, 1e-9)?;
    }

    #[test]
    fn euler_gimbal_exact_f32(a in -180.0..180.0, s in prop::bool::ANY, g in -180.0..180.0) {
        gimbal_exact::<f32>(a, if s { 90.0 } else { -90.0 }, g, 2e-3)?;
    }

    #[test]
    fn rotation_to_euler_and_back(ax in -1.0..1.0, ay in -1.0..1.0, az in -1.0..1.0, angle in -3.1..3.1) {
        let axis = Vector3::new(ax, ay, az);
        prop_assume!(axis.norm() > 1e-3);
        let r = Rotation3::from_scaled_axis(axis.normalize() * angle);
        let back = rotation_from_euler_xyz_deg(&euler_xyz_deg_from_rotation(&r));
        prop_assert!(rot_err(r.matrix(), back.matrix()) < 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Eq. 1: twist of {F} → joint velocities.

/// A TCP calibration of the size of the endodontic handpiece: the file origin ~80 mm from the
/// flange, tilted.
fn tcp<T: Real>() -> Isometry3<T> {
    Isometry3::from_parts(
        Translation3::new(lit(8.0), lit(-15.0), lit(78.0)),
        UnitQuaternion::from_euler_angles(lit(0.4), lit(-0.3), lit(1.2)),
    )
}

fn twist() -> impl Strategy<Value = [f64; 6]> {
    (
        prop::array::uniform3(-10.0..10.0_f64),
        prop::array::uniform3(-0.3..0.3_f64),
    )
        .prop_map(|(v, w)| [v[0], v[1], v[2], w[0], w[1], w[2]])
}

/// Checks, at `q`, that J q̇ = ξ and that moving the joints by ±q̇ dt moves the {F} origin by
/// ≈ ±v dt and turns {F} by ≈ ±ω dt, both in {F} axes (central difference: error O(dt³)).
/// dt is chosen so that the fastest joint moves by `joint_step` rad.
fn eq1_checks<T: Real>(
    q64: &[f64; 6],
    tw64: &[f64; 6],
    tol: f64,
    joint_step: f64,
    tol_motion: f64,
) -> Result<(), TestCaseError> {
    let m = TwistMapper::new(&TwistMapperConfig::new(tcp::<T>())).unwrap();
    let q: [T; 6] = q64.map(lit);
    let tw = Vector6::from(tw64.map(lit::<T>));
    let out = match m.joint_velocities(&q, &tw) {
        Ok(o) => o,
        Err(KinematicsError::NearSingular { .. }) => return Ok(()),
        Err(e) => return Err(TestCaseError::fail(format!("{e}"))),
    };
    let qd = Vector6::from(out.qd_rad_s);
    let s = out.scale;
    // Round trip on the flange twist (scaled by the reported factor).
    let xi = m.flange_twist(&q, &tw).unwrap() * s;
    let back = jacobian(&q) * qd;
    let e = f((back - xi).norm()) / f(xi.norm()).max(1e-9);
    prop_assert!(e < tol, "J q̇ vs ξ: relative {e}");
    // First-order motion of the file frame.
    let qd_max = qd.iter().fold(0.0_f64, |a, x| a.max(f(*x).abs()));
    let dt = joint_step / qd_max.max(1e-9);
    let step = |sign: f64| -> Isometry3<T> {
        let mut qq = q;
        for (x, d) in qq.iter_mut().zip(qd.iter()) {
            *x += *d * lit::<T>(sign * dt);
        }
        flange_pose(&qq) * tcp::<T>()
    };
    let file = flange_pose(&q) * tcp::<T>();
    let (fp, fm) = (step(1.0), step(-1.0));
    let dp = file.rotation.inverse() * (fp.translation.vector - fm.translation.vector)
        / lit::<T>(2.0 * dt);
    let dr = (file.rotation.inverse() * fp.rotation * (fm.rotation.inverse() * file.rotation))
        .to_rotation_matrix();
    let mm = dr.matrix();
    let w = Vector3::new(mm.m32 - mm.m23, mm.m13 - mm.m31, mm.m21 - mm.m12) / lit::<T>(4.0 * dt);
    let v_expect = tw.fixed_rows::<3>(0) * s;
    let w_expect = tw.fixed_rows::<3>(3) * s;
    // Relative to the whole twist on the 100 mm length scale: a pure rotation has v = 0, and the
    // central difference's O(dt²) translation error must be measured against L·|ω|, not 0.
    const L: f64 = 100.0;
    let (vn, wn) = (f(v_expect.norm()), f(w_expect.norm()));
    let ev = f((dp - v_expect).norm()) / vn.max(L * wn).max(1e-3);
    let ew = f((w - w_expect).norm()) / wn.max(vn / L).max(1e-5);
    prop_assert!(
        ev < tol_motion,
        "file origin velocity: relative {ev} (dt {dt})"
    );
    prop_assert!(
        ew < tol_motion,
        "file rotation rate: relative {ew} (dt {dt})"
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn eq1_round_trip_and_motion_f64(q in joints_in_limits(), tw in twist()) {
        eq1_checks::<f64>(&q, &tw, 1e-8, 1e-4, 1e-6)?;
    }

    #[test]
    fn eq1_round_trip_and_motion_f32(q in joints_in_limits(), tw in twist()) {
        eq1_checks::<f32>(&q, &tw, 2e-3, 1e-2, 1e-2)?;
    }

    #[test]
    fn speed_scaling_preserves_direction(q in joints_in_limits(), tw in twist(), gain in 1.0..1000.0_f64, frac in 0.05..=1.0_f64) {
        let mut c = TwistMapperConfig::new(tcp::<f64>());
        c.speed_fraction = frac;
        let m = TwistMapper::new(&c).unwrap();
        let tw = Vector6::from(tw);
        let Ok(slow) = m.joint_velocities(&q, &(tw * 1e-6)) else { return Ok(()) };
        prop_assert_eq!(slow.scale, 1.0);
        let fast = m.joint_velocities(&q, &(tw * gain)).unwrap();
        let lim = m.speed_limits_rad_s();
        let a = Vector6::from(slow.qd_rad_s);
        let b = Vector6::from(fast.qd_rad_s);
        prop_assert!(fast.scale > 0.0 && fast.scale <= 1.0);
        for i in 0..6 {
            prop_assert!(b[i].abs() <= lim[i], "joint {i}: {} > {}", b[i], lim[i]);
        }
        // Same direction: cosine 1, and the unscaled/scaled ratio is the reported factor.
        let cos = a.dot(&b) / (a.norm() * b.norm());
        prop_assert!((cos - 1.0).abs() < 1e-12, "cos {cos}");
        let expect = a * (1e6 * gain * fast.scale);
        prop_assert!((b - expect).norm() <= 1e-9 * expect.norm());
        if let Some(k) = fast.limiting_joint {
            prop_assert!(fast.scale < 1.0);
            prop_assert!((b[k as usize].abs() / lim[k as usize] - 1.0).abs() < 1e-12);
        } else {
            prop_assert_eq!(fast.scale, 1.0);
        }
    }

    #[test]
    fn non_finite_inputs_refused(q in joints_in_limits(), tw in twist(), i in 0usize..6, which in 0usize..3, in_q in prop::bool::ANY) {
        // F2
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][which];
        let m = TwistMapper::new(&TwistMapperConfig::new(tcp::<f64>())).unwrap();
        let (mut q, mut tw) = (q, Vector6::from(tw));
        if in_q { q[i] = bad } else { tw[i] = bad }
        let expect = KinematicsError::NonFiniteInput { input: if in_q { "q" } else { "twist" }, index: i as u8 };
        prop_assert_eq!(m.joint_velocities(&q, &tw), Err(expect));
        // The same in f32.
        let m32 = TwistMapper::new(&TwistMapperConfig::new(tcp::<f32>())).unwrap();
        let r = m32.joint_velocities(&q.map(|x| x as f32), &tw.map(|x| x as f32));
        prop_assert_eq!(r, Err(expect));
        if in_q {
            prop_assert_eq!(check_joints(&q), Err(expect));
        }
    }

    #[test]
    fn joint_limits_checked(q in joints_in_limits(), i in 0usize..6, over in 1e-6..1.0_f64, above in prop::bool::ANY) {
        // F12
        prop_assert!(check_joints(&q).is_ok());
        let mut q = q;
        let [lo, hi] = JOINT_LIMITS_RAD[i];
        q[i] = if above { hi + over } else { lo - over };
        match check_joints(&q) {
            Err(KinematicsError::JointLimit { joint, min_deg, max_deg, .. }) => {
                prop_assert_eq!(joint as usize, i);
                prop_assert_eq!([f64::from(min_deg), f64::from(max_deg)], JOINT_LIMITS_DEG[i]);
            }
            other => prop_assert!(false, "{other:?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Singularity guard.

fn measure(q_deg: &[f64; 6]) -> f64 {
    singularity_measure(&deg_to_rad::<f64>(q_deg), 100.0)
}

/// Bisection on the sign of det J over joint `joint` in [lo, hi] degrees.
fn det_root(mut q: [f64; 6], joint: usize, mut lo: f64, mut hi: f64) -> [f64; 6] {
    let det = |q: &[f64; 6]| jacobian(&deg_to_rad::<f64>(q)).determinant();
    q[joint] = lo;
    let sign_lo = det(&q).signum();
    q[joint] = hi;
    assert_ne!(sign_lo, det(&q).signum(), "no sign change in the bracket");
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        q[joint] = mid;
        if det(&q).signum() == sign_lo {
            lo = mid
        } else {
            hi = mid
        }
    }
    q[joint] = 0.5 * (lo + hi);
    q
}

/// At `q_sing` (deg) the mapper refuses; `away` degrees further on joint `joint`, it maps.
fn guard_both_sides<T: Real>(q_sing: &[f64; 6], joint: usize, away: f64) {
    let m = TwistMapper::new(&TwistMapperConfig::new(tcp::<T>())).unwrap();
    let tw = Vector6::new(1.0, -0.5, 2.0, 0.0, 0.05, 0.0).map(lit::<T>);
    match m.joint_velocities(&deg_to_rad::<T>(q_sing), &tw) {
        Err(KinematicsError::NearSingular {
            singularity,
            threshold,
        }) => {
            assert!(
                singularity < threshold && threshold == 0.02,
                "{singularity}"
            );
        }
        other => panic!("at the singularity {q_sing:?}: {other:?}"),
    }
    for sign in [-1.0, 1.0] {
        let mut q = *q_sing;
        q[joint] += sign * away;
        let out = m.joint_velocities(&deg_to_rad::<T>(&q), &tw).unwrap();
        assert!(out.singularity >= lit(0.02));
        assert!(out.qd_rad_s.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn wrist_singularity_q5_zero() {
    let q = [10.0, 20.0, -30.0, 15.0, 0.0, 0.0];
    assert!(measure(&q) < 1e-12);
    // 1° away is still inside the guard (measure ≈ 0.010), 10° away is well clear (≈ 0.097).
    let mut q1 = q;
    q1[4] = 1.0;
    assert!(measure(&q1) < 0.02);
    guard_both_sides::<f64>(&q, 4, 10.0);
    guard_both_sides::<f32>(&q, 4, 10.0);
    guard_both_sides::<f64>(&q1, 4, 10.0);
}

#[test]
fn elbow_singularity_arm_stretched() {
    // det J changes sign where the forearm (38 mm, 120 mm) lines up with the upper arm.
    let q = det_root([0.0, 20.0, -90.0, 15.0, 40.0, 0.0], 2, -80.0, -65.0);
    let stretched = -(120.0_f64.atan2(38.0)).to_degrees();
    assert!(
        (q[2] - stretched).abs() < 1e-6,
        "q3 = {} vs {stretched}",
        q[2]
    );
    assert!(measure(&q) < 1e-9);
    guard_both_sides::<f64>(&q, 2, 10.0);
    guard_both_sides::<f32>(&q, 2, 10.0);
}

#[test]
fn shoulder_singularity_wrist_centre_on_j1_axis() {
    let q = det_root([0.0, 20.0, -100.0, 15.0, 40.0, 0.0], 1, 10.0, 15.0);
    // The wrist centre (70 mm behind the flange along its z) is on the J1 (base z) axis.
    let pose = flange_pose(&deg_to_rad::<f64>(&q));
    let wc = pose.translation.vector - pose.rotation * Vector3::new(0.0, 0.0, 70.0);
    assert!(wc.xy().norm() < 1e-6, "wrist centre {wc:?}");
    assert!(measure(&q) < 1e-9);
    guard_both_sides::<f64>(&q, 1, 10.0);
    guard_both_sides::<f32>(&q, 1, 10.0);
}

#[test]
fn guard_threshold_is_configurable() {
    let q = deg_to_rad::<f64>(&[10.0, 20.0, -30.0, 15.0, 4.0, 0.0]); // measure ≈ 0.040
    let tw = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut c = TwistMapperConfig::new(tcp::<f64>());
    assert!(
        TwistMapper::new(&c)
            .unwrap()
            .joint_velocities(&q, &tw)
            .is_ok()
    );
    c.min_singularity = 0.05;
    assert!(matches!(
        TwistMapper::new(&c).unwrap().joint_velocities(&q, &tw),
        Err(KinematicsError::NearSingular { .. })
    ));
}

#[test]
fn paper_eq1_without_offset_term_is_wrong_for_a_tcp_offset() {
    // Rotating the file about its own origin: the paper's blockdiag(R, R) form would send the
    // flange twist (R v, R ω) = (0, R ω), which swings the file origin at |ω| · |d| mm/s.
    let m = TwistMapper::new(&TwistMapperConfig::new(tcp::<f64>())).unwrap();
    let q = deg_to_rad::<f64>(&[10.0, 20.0, -30.0, 15.0, 40.0, 0.0]);
    let tw = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.2, 0.0);
    let xi = m.flange_twist(&q, &tw).unwrap();
    let d = tcp::<f64>().translation.vector.norm();
    // Our flange velocity is that swing (so the file origin stays put): ≈ 0.2 rad/s × |d|
    // projected perpendicular to ω.
    let v = xi.fixed_rows::<3>(0).norm();
    assert!(v > 0.1 * d && v <= 0.2 * d + 1e-9, "{v}");
}
