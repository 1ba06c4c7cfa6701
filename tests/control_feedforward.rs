//! Variant (d), the patient-velocity feed-forward (docs/feedforward.md): the estimator recovers a
//! constant patient twist, stays bounded and finite, refuses non-finite input, and the hybrid
//! controller's (c) is unchanged by a feed-forward while (d) adds it (F2, F14).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::Instant;
use endoctl::control::{
    ControlError, FeedForward, FeedForwardConfig, Hybrid, HybridConfig, HybridInput, Variant,
};
use endoctl::deflection::FileModel;
use endoctl::ft::Wrench;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

fn at(k: u64) -> Instant {
    Instant::from_micros(2_000 * k)
}

/// The anchor after `s` seconds of the screw motion (v mm/s, ω rad/s) from `a0`.
fn screw(a0: &Isometry3<f64>, v: &Vector3<f64>, w: &Vector3<f64>, s: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(a0.translation.vector + v * s),
        UnitQuaternion::from_scaled_axis(w * s) * a0.rotation,
    )
}

proptest! {
    /// A constant patient twist, any file pose: after the window and the filter have settled the
    /// feed-forward is the velocity of the patient point at the file origin and the patient's
    /// angular velocity, both in {F}.
    #[test]
    fn a_constant_patient_twist_is_recovered(
        vx in -2.0f64..2.0, vy in -2.0f64..2.0, vz in -2.0f64..2.0,
        wx in -0.02f64..0.02, wy in -0.02f64..0.02, wz in -0.02f64..0.02,
        fx in -0.5f64..0.5, fy in -0.5f64..0.5, fz in -0.5f64..0.5,
    ) {
        let mut ff = FeedForward::new(&FeedForwardConfig::<f64>::default(), 500.0).unwrap();
        let (v, w) = (Vector3::new(vx, vy, vz), Vector3::new(wx, wy, wz));
        let a0 = Isometry3::translation(250.0, 10.0, 150.0);
        let file = Isometry3::from_parts(
            Translation3::new(230.0, 15.0, 170.0),
            UnitQuaternion::from_euler_angles(fx, fy, fz),
        );
        let mut out = Vector6::zeros();
        for k in 0..600u64 {
            out = ff.step(at(k), Some(&screw(&a0, &v, &w, 0.002 * k as f64)), &file).unwrap();
        }
        let now = screw(&a0, &v, &w, 0.002 * 599.0);
        let lever = file.translation.vector - now.translation.vector;
        let want_v = file.rotation.inverse() * (v + w.cross(&lever));
        let want_w = file.rotation.inverse() * w;
        for i in 0..3 {
            prop_assert!((out[i] - want_v[i]).abs() < 1e-4, "v[{}] {} vs {}", i, out[i], want_v[i]);
            prop_assert!((out[i + 3] - want_w[i]).abs() < 1e-7, "w[{}]", i);
        }
    }

    /// Whatever finite anchor poses come in (jumps included), the output is finite and within
    /// the limits on every axis.
    #[test]
    fn the_output_is_finite_and_bounded(
        xs in prop::collection::vec(-1.0e4f64..1.0e4, 40),
        angle in -3.0f64..3.0,
    ) {
        let p = FeedForwardConfig::<f64>::default();
        let mut ff = FeedForward::new(&p, 500.0).unwrap();
        let file = Isometry3::identity();
        for (k, x) in xs.iter().enumerate() {
            let anchor = Isometry3::from_parts(
                Translation3::new(*x, -x, 0.5 * x),
                UnitQuaternion::from_euler_angles(angle * k as f64, 0.0, -angle),
            );
            let out = ff.step(at(k as u64), Some(&anchor), &file).unwrap();
            for (i, (o, l)) in out.iter().zip(p.limit).enumerate() {
                prop_assert!(o.is_finite() && o.abs() <= l, "axis {}: {}", i, o);
            }
        }
    }

    /// (d)'s command, whatever finite pose error, wrench (up to the sensor's full scale) and
    /// feed-forward come in, tick after tick: finite and within the PD's limits on every axis
    /// (F2), with the admittance share g anywhere in its range.
    #[test]
    fn d_command_is_finite_and_within_the_pd_limits(
        ex in -5.0f64..5.0, ey in -5.0f64..5.0, ez in -5.0f64..5.0,
        fx in -20.0f64..20.0, fy in -20.0f64..20.0, fz in -60.0f64..60.0,
        tz in -100.0f64..100.0,
        ffs in prop::collection::vec(-20.0f64..20.0, 6),
        g in 0.0f64..=1.0,
    ) {
        let (p_d, file) = (Isometry3::translation(-10.0, 0.0, 0.0), FileModel::protaper_s1());
        let p_s = Isometry3::translation(-10.0 + ex, ey, ez);
        let w = Wrench::new(Vector3::new(fx, fy, fz), Vector3::new(0.0, 0.0, tz));
        let push = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::zeros());
        let ff = Vector6::from_column_slice(&ffs);
        let mut p = HybridConfig::<f64>::table_ii(Variant::FeedForward);
        p.feedforward.admittance_feedforward = [g; 6];
        let lim = p.pd.limit;
        let mut d = Hybrid::new(p).unwrap();
        for k in 0..30 {
            let f = if k % 3 == 0 { None } else { Some(&ff) };
            let o = d.step(&HybridInput { pose: Some(&p_s), registered: Some(&p_d), wrench: &w, desired: &push, file: &file, feedforward: f }).unwrap();
            for (i, (c, l)) in o.command.iter().zip(lim).enumerate() {
                prop_assert!(c.is_finite() && c.abs() <= l, "tick {} axis {}: {}", k, i, c);
            }
        }
    }

    /// (c) ignores a feed-forward: its output is bit for bit the same with or without one.
    #[test]
    fn c_is_unchanged_by_a_feedforward(
        ex in -1.0f64..1.0, ey in -1.0f64..1.0,
        f0 in -3.0f64..3.0, f1 in -3.0f64..3.0, f5 in -0.05f64..0.05,
        fx in -0.5f64..0.5,
    ) {
        let (p_d, file) = (Isometry3::translation(-10.0, 0.0, 0.0), FileModel::protaper_s1());
        let p_s = Isometry3::translation(-10.0 + ex, ey, 0.0);
        let w = Wrench::new(Vector3::new(fx, 0.0, -0.1), Vector3::zeros());
        let push = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::zeros());
        let ff = Vector6::new(f0, f1, 0.0, 0.0, 0.0, f5);
        let mut with = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
        let mut without = with;
        for _ in 0..12 {
            let a = with.step(&HybridInput { pose: Some(&p_s), registered: Some(&p_d), wrench: &w, desired: &push, file: &file, feedforward: Some(&ff) }).unwrap();
            let b = without.step(&HybridInput { pose: Some(&p_s), registered: Some(&p_d), wrench: &w, desired: &push, file: &file, feedforward: None }).unwrap();
            prop_assert_eq!(a, b);
        }
    }
}

fn input<'a>(
    p_s: &'a Isometry3<f64>,
    p_d: &'a Isometry3<f64>,
    w: &'a Wrench<f64>,
    file: &'a FileModel<f64>,
    ff: Option<&'a Vector6<f64>>,
) -> HybridInput<'a, f64> {
    HybridInput {
        pose: Some(p_s),
        registered: Some(p_d),
        wrench: w,
        desired: w,
        file,
        feedforward: ff,
    }
}

// (d) = (c) + the feed-forward within the PD's limits; without one (d) is (c) exactly.
#[test]
fn d_adds_the_feedforward_to_c() {
    let (p_d, file) = (
        Isometry3::translation(-10.0, 0.0, 0.0),
        FileModel::protaper_s1(),
    );
    let p_s = Isometry3::translation(-9.9, 0.05, 0.0);
    let w = Wrench::zero();
    let ff = Vector6::new(2.5, -1.0, 0.3, 0.01, -0.02, 0.005);
    let mut c = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    let mut d = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::FeedForward)).unwrap();
    let mut d_none = d;
    for _ in 0..20 {
        let oc = c.step(&input(&p_s, &p_d, &w, &file, None)).unwrap();
        let od = d.step(&input(&p_s, &p_d, &w, &file, Some(&ff))).unwrap();
        let on = d_none.step(&input(&p_s, &p_d, &w, &file, None)).unwrap();
        assert_eq!(oc, on);
        assert!((od.command - (oc.command + ff)).norm() < 1e-12, "{od:?}");
        assert_eq!(od.pose_error, oc.pose_error);
    }
    // The sum is bounded by the PD's limits (10 mm/s).
    let big = Vector6::new(50.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let od = d.step(&input(&p_s, &p_d, &w, &file, Some(&big))).unwrap();
    assert_eq!(od.command[0], 10.0);
}

// (d) adds the share g of the admittance target's velocity to its command (default g = 1 on z,
// the insertion push, 0 elsewhere), so the file moves with the target instead of lagging it
// through the PD; with g = 0 (d)'s z command is (c)'s. F14: g outside [0, 1] is refused.
#[test]
fn d_moves_with_the_admittance_target_along_z() {
    let (p_d, file) = (
        Isometry3::translation(-10.0, 0.0, 0.0),
        FileModel::protaper_s1(),
    );
    // The push along z is 0.05 N short; nothing else acts.
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.15), Vector3::zeros());
    let desired = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::zeros());
    let config = HybridConfig::<f64>::table_ii(Variant::FeedForward);
    assert_eq!(
        config.feedforward.admittance_feedforward,
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    );
    let mut off = config;
    off.feedforward.admittance_feedforward = [0.0; 6];
    let mut c = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    let mut d = Hybrid::new(config).unwrap();
    let mut d_off = Hybrid::new(off).unwrap();
    let mut moved = 0;
    for _ in 0..50 {
        let mut i = input(&p_d, &p_d, &w, &file, None);
        i.desired = &desired;
        let oc = c.step(&i).unwrap();
        let od = d.step(&i).unwrap();
        let o0 = d_off.step(&i).unwrap();
        let v = od.admittance_velocity[2];
        assert!(v > 0.0, "the shortfall drives the target in: {v}");
        assert!(
            (od.command[2] - (oc.command[2] + v)).abs() < 1e-9,
            "{od:?} vs {oc:?}"
        );
        assert_eq!(o0.command[2], oc.command[2]);
        for k in [0, 1, 3, 4, 5] {
            assert_eq!(od.command[k], oc.command[k], "axis {k}");
        }
        if od.command[2] > oc.command[2] {
            moved += 1;
        }
    }
    assert_eq!(moved, 50);
    // Where the offset's bound holds the target, the target does not move and (d) adds
    // nothing: (d)'s z command is (c)'s once both offsets sit on a 0.01 mm bound.
    let mut bounded_c = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    bounded_c.max_offset[2] = 0.01;
    let mut bounded_d = HybridConfig::<f64>::table_ii(Variant::FeedForward);
    bounded_d.max_offset[2] = 0.01;
    let (mut c, mut d) = (
        Hybrid::new(bounded_c).unwrap(),
        Hybrid::new(bounded_d).unwrap(),
    );
    let (mut oc, mut od) = (None, None);
    for _ in 0..100 {
        let mut i = input(&p_d, &p_d, &w, &file, None);
        i.desired = &desired;
        oc = Some(c.step(&i).unwrap());
        od = Some(d.step(&i).unwrap());
    }
    let (oc, od) = (oc.unwrap(), od.unwrap());
    assert_eq!(od.offset[2], 0.01);
    assert!(od.admittance_velocity[2] > 0.0);
    assert_eq!(od.command[2], oc.command[2]);
    for bad in [1.5, -0.1, f64::NAN] {
        let mut p = HybridConfig::<f64>::table_ii(Variant::FeedForward);
        p.feedforward.admittance_feedforward[2] = bad;
        assert!(matches!(
            Hybrid::new(p),
            Err(ControlError::InvalidParameter {
                name: "feedforward.admittance_feedforward",
                axis: 2,
                ..
            })
        ));
    }
}

// F2: a non-finite feed-forward is refused with a typed error, never a NaN command, and the
// controller's state is kept (the next good tick gives what it would have given).
#[test]
fn f2_a_non_finite_feedforward_is_refused() {
    let (p_d, file) = (
        Isometry3::translation(-10.0, 0.0, 0.0),
        FileModel::protaper_s1(),
    );
    let p_s = Isometry3::translation(-9.9, 0.0, 0.0);
    let w = Wrench::zero();
    let mut d = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::FeedForward)).unwrap();
    let twin = d;
    let bad = Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0);
    assert_eq!(
        d.step(&input(&p_s, &p_d, &w, &file, Some(&bad))),
        Err(ControlError::NonFiniteInput {
            input: "feedforward",
            index: 1
        })
    );
    let mut twin = twin;
    let good = Vector6::repeat(0.1);
    assert_eq!(
        d.step(&input(&p_s, &p_d, &w, &file, Some(&good))).unwrap(),
        twin.step(&input(&p_s, &p_d, &w, &file, Some(&good)))
            .unwrap()
    );
    // (d) needs the PTM pose as (c) does.
    let mut i = input(&p_s, &p_d, &w, &file, Some(&good));
    i.pose = None;
    assert_eq!(
        d.step(&i),
        Err(ControlError::MissingInput { input: "pose" })
    );
}

// (d)'s leak on the admittance offset: a steady lateral force moves (c)'s offset without bound
// (to the clamp) and (d)'s to (k_a/b_a) f / λ; the z offset (the insertion push) has no leak.
#[test]
fn d_leaks_the_lateral_offset_and_keeps_the_axial_one() {
    let (p_d, file) = (
        Isometry3::translation(-10.0, 0.0, 0.0),
        FileModel::protaper_s1(),
    );
    // The wall pushes the file toward −x with 0.1 N and the push along z is 0.05 N short.
    let w = Wrench::new(Vector3::new(-0.1, 0.0, -0.15), Vector3::zeros());
    let desired = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::zeros());
    let mut c = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    let mut d = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::FeedForward)).unwrap();
    for _ in 0..2500 {
        let mut i = input(&p_d, &p_d, &w, &file, None);
        i.desired = &desired;
        c.step(&i).unwrap();
        d.step(&i).unwrap();
    }
    // 5 s at −2 mm/s: (c) is on its 5 mm clamp, (d) at −20 mm/s per N × 0.1 N / λ (−0.2 mm at
    // the default λ = 10 /s).
    let leak = HybridConfig::<f64>::table_ii(Variant::FeedForward)
        .feedforward
        .offset_leak_per_s[0];
    assert_eq!(leak, 10.0);
    assert!((c.offset()[0] + 5.0).abs() < 1e-9, "{:?}", c.offset());
    assert!(
        (d.offset()[0] + 2.0 / leak).abs() < 1e-6,
        "{:?}",
        d.offset()
    );
    // z: both integrate the 0.05 N shortfall alike.
    assert!((c.offset()[2] - d.offset()[2]).abs() < 1e-9);
    assert!(d.offset()[2] > 1.0, "{:?}", d.offset());
    // F14: a leak beyond the tick rate is refused.
    let mut p = HybridConfig::<f64>::table_ii(Variant::FeedForward);
    p.feedforward.offset_leak_per_s[1] = 600.0;
    assert!(matches!(
        Hybrid::new(p),
        Err(ControlError::InvalidParameter {
            name: "feedforward.offset_leak_per_s",
            axis: 1,
            ..
        })
    ));
    p.feedforward.offset_leak_per_s[1] = -1.0;
    assert!(Hybrid::new(p).is_err());
}

// F14: the estimator's parameters are validated with the hybrid's.
#[test]
fn f14_bad_feedforward_parameters_are_refused() {
    let mut p = HybridConfig::<f64>::table_ii(Variant::FeedForward);
    p.feedforward.limit[2] = -1.0;
    assert!(matches!(
        Hybrid::new(p),
        Err(ControlError::InvalidParameter {
            name: "feedforward.limit",
            axis: 2,
            ..
        })
    ));
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.feedforward.window_samples = 0;
    assert!(p.validate().is_err());
}

#[test]
fn the_label_d_is_the_feedforward() {
    assert_eq!(Variant::FeedForward.label(), 'd');
    assert_eq!(Variant::from_label('d'), Some(Variant::FeedForward));
    assert!(Variant::FeedForward.uses_ptm() && Variant::Hybrid.uses_ptm());
    assert!(!Variant::AdmittanceCompensator.uses_ptm());
}

/// The controller with `variant` while the patient moves at 1 mm/s along y of {G}, the robot
/// executing the commands exactly (the README's quick start): the alignment error after 0.7 s
/// of Insertion.
fn controller_alignment_after_motion(variant: Variant) -> f64 {
    use endoctl::meca500::flange_pose;
    use endoctl::prelude::*;
    use endoctl::preset;
    let mut config = preset::config::<f64>();
    config.hybrid.variant = variant;
    let mut controller = Controller::<f64>::new(config).unwrap();
    let frames = preset::frames::<f64>();
    let geometry = Geometry::<f64>::posterior();
    let mut q = preset::q0::<f64>();
    let anchor0 = flange_pose(&q) * frames.base_in_flange * geometry.nominal_pose();
    let mut now = Instant::ZERO;
    let mut alignment = f64::NAN;
    for k in 0..400u32 {
        now = now.saturating_add(Duration::from_millis(2));
        let moving = f64::from(k.saturating_sub(50)) * 0.002;
        let anchor = Isometry3::translation(0.0, moving, 0.0) * anchor0;
        let pose = (flange_pose(&q) * frames.base_in_flange).inverse() * anchor;
        let event = match k {
            1 => Some(Event::PtmConnected),
            2 => Some(Event::Register),
            3 => Some(Event::Start),
            _ => None,
        };
        let inputs = Inputs {
            strings: Some(Sample {
                value: geometry.string_lengths(&pose),
                at: now,
            }),
            wrench: Some(WrenchSample {
                raw: Wrench::zero(),
                at: now,
                saturated: false,
                fault: false,
            }),
            joints: Some(Sample { value: q, at: now }),
            robot_fault: false,
            event,
            estop: false,
        };
        let tick = controller.step(now, &inputs);
        assert!(tick.faults.is_empty(), "{k}: {}", tick.faults);
        assert_eq!(
            tick.state,
            if k < 3 { State::Idle } else { State::Insertion }
        );
        for (qi, v) in q.iter_mut().zip(tick.joint_velocities_rad_s) {
            *qi += v * 0.002;
        }
        alignment = tick.telemetry.alignment_error_mm;
    }
    alignment
}

// The controller forms the feed-forward from the anchor in {G} when the variant is (d): a
// patient moving at 1 mm/s is followed with a fraction of (c)'s lag (v / k_p = 0.2 mm).
#[test]
fn the_controller_feeds_the_patient_velocity_forward_in_d() {
    let c = controller_alignment_after_motion(Variant::Hybrid);
    let d = controller_alignment_after_motion(Variant::FeedForward);
    assert!(c > 0.15 && c < 0.25, "(c) {c}");
    assert!(d < 0.2 * c, "(d) {d} vs (c) {c}");
}
