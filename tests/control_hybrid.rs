//! The hybrid controller of Fig. 10: frame chain and signs with known small motions, the
//! multi-rate schedule, the three variants, the S2 limit report and bad input (F2, F7, F14).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::control::{ControlError, Hybrid, HybridConfig, HybridInput, Variant};
use endoctl::deflection::FileModel;
use endoctl::ft::Wrench;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

/// A file frame tilted and offset in {B}, as a real handpiece would be.
fn tilted_params(variant: Variant) -> HybridConfig<f64> {
    let mut p = HybridConfig::table_ii(variant);
    p.file_in_base = Isometry3::from_parts(
        Translation3::new(-35.0, 2.0, 18.0),
        UnitQuaternion::from_euler_angles(0.1, -1.2, 0.3),
    );
    p
}

fn p_d() -> Isometry3<f64> {
    Isometry3::translation(-10.0, 0.0, 0.0)
}

fn run(
    h: &mut Hybrid<f64>,
    p_s: &Isometry3<f64>,
    w: &Wrench<f64>,
    d: &Wrench<f64>,
) -> Result<endoctl::control::HybridOutput<f64>, ControlError> {
    let file = FileModel::protaper_s1();
    let reg = p_d();
    h.step(&HybridInput {
        pose: Some(p_s),
        registered: Some(&reg),
        wrench: w,
        desired: d,
        file: &file,
        feedforward: None,
    })
}

#[test]
fn patient_translation_maps_into_the_file_frame() {
    let h = Hybrid::new(tilted_params(Variant::Hybrid)).unwrap();
    let d = Vector3::new(0.3, -0.2, 0.5); // the patient moves by d in {B}
    let p_s = Isometry3::from_parts(
        Translation3::from(p_d().translation.vector + d),
        p_d().rotation,
    );
    let e = h.pose_error(&p_s, &p_d());
    let expected = h.params().file_in_base.rotation.inverse() * d;
    assert!((e.fixed_rows::<3>(0) - expected).norm() < 1e-12, "{e:?}");
    assert!(e.fixed_rows::<3>(3).norm() < 1e-12);
}

#[test]
fn patient_rotation_maps_into_the_file_frame() {
    let h = Hybrid::new(tilted_params(Variant::Hybrid)).unwrap();
    let w = Vector3::new(0.01, -0.02, 0.005); // rad, applied on the left in {B}
    let p_s = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_scaled_axis(w),
    ) * p_d();
    let e = h.pose_error(&p_s, &p_d());
    let expected = h.params().file_in_base.rotation.inverse() * w;
    assert!((e.fixed_rows::<3>(3) - expected).norm() < 1e-12, "{e:?}");
}

proptest! {
    /// Moving the file by the error motion restores the registered relative pose exactly.
    #[test]
    fn moving_by_the_error_restores_registration(
        t in prop::array::uniform3(-2.0f64..2.0),
        w in prop::array::uniform3(-0.05f64..0.05),
    ) {
        let h = Hybrid::new(tilted_params(Variant::Hybrid)).unwrap();
        let motion = Isometry3::from_parts(Translation3::from(Vector3::from(t)), UnitQuaternion::from_scaled_axis(Vector3::from(w)));
        let p_s = motion * p_d();
        let e = h.pose_error(&p_s, &p_d());
        let m = Isometry3::from_parts(
            Translation3::new(e[0], e[1], e[2]),
            UnitQuaternion::from_scaled_axis(Vector3::new(e[3], e[4], e[5])),
        );
        // F ← F·M while {A} stays: ᴮT_A' = ᴮT_F · M⁻¹ · ᶠT_B · p_s.
        let b_f = h.params().file_in_base;
        let restored = b_f * m.inverse() * b_f.inverse() * p_s;
        let err = (restored.translation.vector - p_d().translation.vector).norm()
            + restored.rotation.angle_to(&p_d().rotation);
        prop_assert!(err < 1e-9, "{err}");
    }
}

#[test]
fn hybrid_follows_the_patient_with_the_pd_gain() {
    let mut h = Hybrid::new(tilted_params(Variant::Hybrid)).unwrap();
    let d = Vector3::new(0.1, 0.0, 0.0);
    let p_s = Isometry3::from_parts(
        Translation3::from(p_d().translation.vector + d),
        p_d().rotation,
    );
    let zero = Wrench::zero();
    let out = run(&mut h, &p_s, &zero, &zero).unwrap();
    let e = h.pose_error(&p_s, &p_d());
    // First tick: no derivative, no offset: ṗ_cmd = k_p e on the translational axes.
    assert!((out.command.fixed_rows::<3>(0) - e.fixed_rows::<3>(0) * 5.0).norm() < 1e-12);
}

#[test]
fn force_loop_runs_every_fifth_tick_and_is_held_between() {
    let mut h = Hybrid::new(HybridConfig::table_ii(Variant::AdmittanceOnly)).unwrap();
    let file = FileModel::protaper_s1();
    let mut ran = Vec::new();
    let mut held = Vec::new();
    for k in 0..15 {
        // A lateral push that changes every tick: only force-loop ticks may see it.
        let w = Wrench::new(
            Vector3::new(-0.1 - 0.01 * k as f64, 0.0, 0.0),
            Vector3::zeros(),
        );
        let out = h
            .step(&HybridInput {
                pose: None,
                registered: None,
                wrench: &w,
                desired: &Wrench::zero(),
                file: &file,
                feedforward: None,
            })
            .unwrap();
        ran.push(out.force_loop_ran);
        held.push(out.command[0]);
    }
    assert_eq!(ran.iter().filter(|r| **r).count(), 3);
    assert!(ran[0] && ran[5] && ran[10]);
    for k in 1..5 {
        assert_eq!(held[k], held[0], "held between force-loop ticks");
    }
    assert_ne!(held[5], held[4]);
}

#[test]
fn variants_differ_exactly_by_the_compensator_and_the_pd() {
    // A lateral contact at the canal entrance 10 mm down the file: the wall pushes toward −x.
    let l = 10.0;
    let f = Vector3::new(-0.5, 0.2, 0.0);
    let w = Wrench::new(f, Vector3::new(0.0, 0.0, l).cross(&f));
    let zero = Wrench::zero();
    let file = FileModel::protaper_s1();
    let out = |v| {
        let mut h = Hybrid::new(HybridConfig::table_ii(v)).unwrap();
        let reg = p_d();
        h.step(&HybridInput {
            pose: Some(&reg),
            registered: Some(&reg),
            wrench: &w,
            desired: &zero,
            file: &file,
            feedforward: None,
        })
        .unwrap()
    };
    let (a, b, c) = (
        out(Variant::AdmittanceOnly),
        out(Variant::AdmittanceCompensator),
        out(Variant::Hybrid),
    );
    assert!(a.deflection.is_none());
    let d = b.deflection.unwrap();
    assert!((d.l_unin_mm - l).abs() < 1e-9);
    // (b) − (a) is exactly k_f δ on x and y.
    assert!((b.command[0] - a.command[0] - 2.0 * d.delta_mm.x).abs() < 1e-12);
    assert!((b.command[1] - a.command[1] - 2.0 * d.delta_mm.y).abs() < 1e-12);
    // Signs: the wall pushes the file toward −x, the file yields toward −x and the compensator
    // moves the same way.
    assert!(a.command[0] < 0.0 && d.delta_mm.x < 0.0);
    // (c) at the registered pose: the PD acts on p_adm = ṗ_adm · dt after one tick.
    let expected = b.admittance_velocity * (1.0 / 500.0) * 5.0;
    assert!((c.command.fixed_rows::<3>(0) - expected.fixed_rows::<3>(0)).norm() < 1e-12);
    assert_eq!(a.pose_error, Vector6::zeros());
}

#[test]
fn insertion_force_sign_moves_the_file_into_the_canal() {
    // Desired push 0.4 N into the canal (f_z = −0.4 on the file), nothing measured yet: +z.
    let mut h = Hybrid::new(HybridConfig::table_ii(Variant::AdmittanceOnly)).unwrap();
    let file = FileModel::protaper_s1();
    let desired = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    let out = h
        .step(&HybridInput {
            pose: None,
            registered: None,
            wrench: &Wrench::zero(),
            desired: &desired,
            file: &file,
            feedforward: None,
        })
        .unwrap();
    assert!(out.command[2] > 0.0, "{:?}", out.command);
}

#[test]
fn drilling_torque_never_steers_the_robot() {
    let mut h = Hybrid::new(HybridConfig::table_ii(Variant::AdmittanceOnly)).unwrap();
    let file = FileModel::protaper_s1();
    let w = Wrench::new(Vector3::zeros(), Vector3::new(0.0, 0.0, -8.0));
    for _ in 0..50 {
        let out = h
            .step(&HybridInput {
                pose: None,
                registered: None,
                wrench: &w,
                desired: &Wrench::zero(),
                file: &file,
                feedforward: None,
            })
            .unwrap();
        assert_eq!(out.command[5], 0.0);
    }
}

#[test]
fn f7_s2_limits_are_reported() {
    // F7: the report; the workflow acts on it.
    let h = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    let ok = h.check_limits(&Wrench::new(
        Vector3::new(3.0, 2.4, 0.0),
        Vector3::new(0.0, 0.0, 11.9),
    ));
    assert!(!ok.violated(), "{ok:?}");
    let lat = h.check_limits(&Wrench::new(Vector3::new(3.0, 2.6, 0.0), Vector3::zeros()));
    assert!(lat.lateral_exceeded && !lat.torque_exceeded);
    let tq = h.check_limits(&Wrench::new(
        Vector3::zeros(),
        Vector3::new(0.0, 0.0, -12.5),
    ));
    assert!(tq.torque_exceeded && tq.violated());
}

#[test]
fn f2_non_finite_input_gives_no_command_and_keeps_state() {
    // F2
    let zero = Wrench::zero();
    let w = Wrench::new(Vector3::new(-0.3, 0.1, -0.2), Vector3::new(-0.5, -1.0, 1.0));
    let p_s = Isometry3::translation(-9.8, 0.1, 0.0);
    let mut clean = Hybrid::new(tilted_params(Variant::Hybrid)).unwrap();
    let mut faulty = clean;
    let mut bad_w = w;
    bad_w.force.y = f64::NAN;
    let bad_pose = Isometry3::translation(f64::INFINITY, 0.0, 0.0);
    for k in 0..12 {
        let a = run(&mut clean, &p_s, &w, &zero).unwrap();
        if k % 3 == 1 {
            assert!(matches!(
                run(&mut faulty, &p_s, &bad_w, &zero),
                Err(ControlError::NonFiniteInput {
                    input: "wrench",
                    index: 1
                })
            ));
            assert!(run(&mut faulty, &bad_pose, &w, &zero).is_err());
            let mut bad_d = zero;
            bad_d.torque.z = f64::NAN;
            assert!(run(&mut faulty, &p_s, &w, &bad_d).is_err());
        }
        let b = run(&mut faulty, &p_s, &w, &zero).unwrap();
        assert_eq!(a, b, "refused ticks must not change the state");
    }
    // The hybrid variant without a pose refuses too.
    let file = FileModel::protaper_s1();
    let r = clean.step(&HybridInput {
        pose: None,
        registered: None,
        wrench: &w,
        desired: &zero,
        file: &file,
        feedforward: None,
    });
    assert_eq!(r, Err(ControlError::MissingInput { input: "pose" }));
}

#[test]
fn f14_invalid_parameters_are_refused() {
    // F14
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.force_hz = 0;
    assert!(Hybrid::new(p).is_err());
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.force_hz = 1000;
    assert!(Hybrid::new(p).is_err());
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.k_f[1] = f64::NAN;
    assert!(matches!(
        Hybrid::new(p),
        Err(ControlError::InvalidParameter {
            name: "k_f",
            axis: 1,
            ..
        })
    ));
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.max_offset[2] = 0.0;
    assert!(Hybrid::new(p).is_err());
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.file_in_base = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(Hybrid::new(p).is_err());
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.lateral_force_limit_n = -3.9;
    assert!(Hybrid::new(p).is_err());
}

#[test]
fn offset_is_bounded() {
    let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
    p.max_offset = [0.5; 6];
    let mut h = Hybrid::new(p).unwrap();
    let push = Wrench::new(Vector3::new(-2.0, 0.0, 0.0), Vector3::zeros());
    for _ in 0..2000 {
        let out = run(&mut h, &p_d(), &push, &Wrench::zero()).unwrap();
        assert!(out.offset[0] >= -0.5 && out.offset[0] <= 0.5);
    }
}
