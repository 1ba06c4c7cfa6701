//! Fault-injection, scenario and property tests of `endoctl::Controller` (docs/faults.md F1–F14).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::control::Variant;
use endoctl::ft::Wrench;
use endoctl::meca500::JOINT_SPEED_LIMITS_RAD_S;
use endoctl::nalgebra::Vector3;
use endoctl::workflow::{EVENTS, Event, Reason, State};
use endoctl::{Fault, Inputs, Instant};
use proptest::prelude::*;

mod common;
use common::rig::*;

#[test]
fn happy_path_register_start_insert_reach_cleaning_shaping() {
    let mut r = Rig::new(20.0);
    let k = r.drive_to_cleaning();
    assert!(k > 150, "insertion ended too early at tick {k}");
    // Cleaning & Shaping rotates forward; with the push below the desired 0.4 N the admittance
    // advances the file: a bounded (checked in every step), finite, non-zero motion.
    r.force.z = -0.3;
    let mut moved = false;
    for _ in 0..100 {
        let t = r.step();
        assert_eq!(t.state, State::CleaningShaping);
        assert!(t.handpiece.enabled);
        assert!(t.faults.is_empty(), "{:?}", t.faults);
        moved |= !zero(&t);
    }
    assert!(moved);
}

#[test]
fn insertion_moves_the_robot() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step();
    assert_eq!(t.state, State::Insertion);
    assert!(
        !zero(&t),
        "the tests below assert zero against a moving baseline"
    );
    assert!(!t.handpiece.enabled);
    assert!((t.telemetry.force_setpoint.force.z + 0.4).abs() < 1e-12);
}

// F1
#[test]
fn f1_one_stale_string_sample_holds_then_halts_beyond_hold_time() {
    let mut r = Rig::new(20.0);
    r.start();
    let stale = |i: &mut Inputs<f64>, now: Instant| {
        i.strings.as_mut().unwrap().at = Instant::from_micros(now.as_micros() - 3_000);
    };
    let t = r.step_with(stale);
    assert!(zero(&t) && t.telemetry.hold);
    assert_eq!(t.state, State::Insertion);
    assert!(t.faults.contains(Fault::F1));
    // Fresh again: moves again.
    let t = r.step();
    assert!(!zero(&t) && !t.telemetry.hold);
    // Stale for longer than 20 ms: Halt at the 12th stale tick (22 ms after the first > 20 ms).
    for k in 0..12 {
        let t = r.step_with(stale);
        assert!(zero(&t));
        if k < 11 {
            assert_eq!(t.state, State::Insertion, "tick {k}");
        } else {
            assert_eq!(t.state, State::Halted);
            assert!(!t.handpiece.enabled);
        }
    }
}

// F1
#[test]
fn f1_missing_or_stale_wrench_holds_then_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step_with(|i, _| i.wrench = None);
    assert!(zero(&t) && t.faults.contains(Fault::F1));
    assert_eq!(t.state, State::Insertion);
    let mut last = t;
    for _ in 0..11 {
        last = r.step_with(|i, now| {
            i.wrench.as_mut().unwrap().at = Instant::from_micros(now.as_micros() - 2_001);
        });
        assert!(zero(&last));
    }
    assert_eq!(last.state, State::Halted);
}

// F1
#[test]
fn f1_stale_joints_hold_then_halt_also_in_idle() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step_with(|i, now| {
        i.joints.as_mut().unwrap().at = Instant::from_micros(now.as_micros() - 5_000);
    });
    assert!(zero(&t) && t.faults.contains(Fault::F1));
    assert_eq!(t.state, State::Insertion);
    // No joints at all from the start, in Idle: Hold, then Halt.
    let mut r = Rig::new(20.0);
    let mut states = Vec::new();
    for _ in 0..12 {
        let t = r.step_with(|i, _| i.joints = None);
        assert!(zero(&t));
        states.push(t.state);
    }
    assert_eq!(states[0], State::Idle);
    assert_eq!(*states.last().unwrap(), State::Halted);
}

// F1
#[test]
fn f1_sample_from_the_future_is_rejected() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step_with(|i, now| {
        i.joints.as_mut().unwrap().at = Instant::from_micros(now.as_micros() + 1);
    });
    assert!(zero(&t) && t.faults.contains(Fault::F1));
}

// F2 (docs/faults.md F2–F5): one bad sample holds with F2; repeated, a bad string (NaN or
// subnormal: the PTM cannot give a pose) goes to HRC after `ptm_reject_limit` (3) rejections,
// while a bad wrench or joint sample (no admittance or no kinematics: HRC impossible) halts once
// the Hold has lasted longer than the 20 ms hold time (the 12th bad tick).
#[test]
fn f2_nan_in_each_input_never_reaches_a_command() {
    type Inject = fn(&mut Inputs<f64>);
    let cases: [(&str, Inject, State, Reason, usize); 5] = [
        (
            "strings",
            |i| i.strings.as_mut().unwrap().value[2] = f64::NAN,
            State::Troubleshooting,
            Reason::PtmFault,
            2,
        ),
        (
            "force",
            |i| i.wrench.as_mut().unwrap().raw.force.x = f64::NAN,
            State::Halted,
            Reason::SensorFault,
            11,
        ),
        (
            "torque",
            |i| i.wrench.as_mut().unwrap().raw.torque.z = f64::INFINITY,
            State::Halted,
            Reason::SensorFault,
            11,
        ),
        (
            "joints",
            |i| i.joints.as_mut().unwrap().value[4] = f64::NAN,
            State::Halted,
            Reason::RobotFault,
            11,
        ),
        (
            "subnormal string",
            |i| i.strings.as_mut().unwrap().value[0] = f64::MIN_POSITIVE / 2.0,
            State::Troubleshooting,
            Reason::PtmFault,
            2,
        ),
    ];
    for (name, inject, end, reason, at) in cases {
        let mut r = Rig::new(20.0);
        r.start();
        // Repeated: never a non-finite command; the Hold until the answer, then the answer.
        let mut answered = None;
        for k in 0..13 {
            let t = r.step_with(|i, _| inject(i));
            assert!(zero(&t), "{name}");
            if k == 0 {
                assert_eq!(
                    t.state,
                    State::Insertion,
                    "{name}: one bad sample is a Hold"
                );
                // F2
                assert!(
                    t.faults.contains(Fault::F2) && t.telemetry.hold,
                    "{name}: {t:?}"
                );
                assert!(!t.faults.contains(Fault::F3), "{name}: {t:?}");
            }
            if t.state != State::Insertion && answered.is_none() {
                answered = Some((k, t.state));
                assert!(!t.handpiece.enabled, "{name}");
            }
        }
        assert_eq!(answered, Some((at, end)), "{name}");
        assert_eq!(
            r.c.workflow().audit().last().unwrap().reason,
            reason,
            "{name}"
        );
        assert_eq!(r.c.state(), end, "{name}");
    }
}

// F3
#[test]
fn f3_string_beyond_the_stroke_is_rejected_then_hrc() {
    let mut r = Rig::new(20.0);
    r.start();
    let over = |i: &mut Inputs<f64>, _: Instant| i.strings.as_mut().unwrap().value[1] += 19.5;
    let t = r.step_with(over);
    assert!(zero(&t) && t.faults.contains(Fault::F3));
    assert_eq!(t.state, State::Insertion);
    r.step_with(over);
    let t = r.step_with(over);
    assert_eq!(t.state, State::Troubleshooting);
    assert!(!t.handpiece.enabled);
}

// F6
#[test]
fn f6_saturation_halts_and_stops_rotation() {
    let mut r = Rig::new(20.0);
    r.drive_to_cleaning();
    assert!(r.step().handpiece.enabled);
    let t = r.step_with(|i, _| i.wrench.as_mut().unwrap().saturated = true);
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled && t.faults.contains(Fault::F6));
    let mut r = Rig::new(20.0);
    r.drive_to_cleaning();
    let t = r.step_with(|i, _| i.wrench.as_mut().unwrap().fault = true);
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled);
}

// F7
#[test]
fn f7_lateral_force_over_limit_halts_same_tick() {
    let mut r = Rig::new(20.0);
    r.start();
    r.force.x = 3.95;
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled && t.faults.contains(Fault::F7));
}

// F7
#[test]
fn f7_axial_torque_over_limit_halts_same_tick() {
    let mut r = Rig::new(20.0);
    r.drive_to_cleaning();
    r.torque_z = 12.5;
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled && t.faults.contains(Fault::F7));
}

// F8
#[test]
fn f8_fast_patient_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    let mut halted = false;
    for _ in 0..50 {
        r.patient_z -= 0.02; // 10 mm/s
        let t = r.step();
        if t.state == State::Halted {
            assert!(zero(&t) && t.faults.contains(Fault::F8));
            halted = true;
            break;
        }
    }
    assert!(halted);
}

/// The strings of the rig's patient displaced by `dz` mm along z of {F} for one sample only.
fn glitched_lengths(r: &mut Rig, dz: f64) -> [f64; 6] {
    r.patient_z += dz;
    let l = r.lengths();
    r.patient_z -= dz;
    l
}

// F3, F4, F8 (docs/faults.md F8: a one-sample glitch is F3/F4, not patient motion): one PTM
// sample whose pose is off by 1.25–1.9 mm (within the 2 mm jump limit) is refused as an
// implausible rate of change (F3): that tick holds (zero command), there is no F8, and the
// procedure goes on in Insertion without a PatientSpeed halt. One string alone off by 0.8 mm is
// F3 too; off by 1.5 mm its solution moves more than the jump limit, so it is F4 (the jump check
// comes first), with the same response.
#[test]
fn f3_one_sample_ptm_glitch_holds_and_is_not_patient_speed() {
    type Glitch = fn(&mut Rig) -> [f64; 6];
    let glitches: [(&str, Glitch, Fault); 5] = [
        ("pose 1.25 mm", |r| glitched_lengths(r, 1.25), Fault::F3),
        ("pose 1.5 mm", |r| glitched_lengths(r, -1.5), Fault::F3),
        ("pose 1.9 mm", |r| glitched_lengths(r, 1.9), Fault::F3),
        (
            "string s3 0.8 mm",
            |r| {
                let mut l = r.lengths();
                l[2] += 0.8;
                l
            },
            Fault::F3,
        ),
        (
            "string s3 1.5 mm",
            |r| {
                let mut l = r.lengths();
                l[2] += 1.5;
                l
            },
            Fault::F4,
        ),
    ];
    for (name, glitch, fault) in glitches {
        let mut r = Rig::new(20.0);
        r.start();
        for _ in 0..50 {
            assert!(r.step().faults.is_empty());
        }
        let l = glitch(&mut r);
        let t = r.step_with(|i, _| i.strings.as_mut().unwrap().value = l);
        // F3 or F4 as listed: exactly that one fault.
        assert_eq!(t.state, State::Insertion, "{name}: {t:?}");
        assert!(zero(&t) && t.telemetry.hold, "{name}: {t:?}");
        assert_eq!(
            t.faults.iter().collect::<Vec<_>>(),
            [fault],
            "{name}: {t:?}"
        );
        // F8
        assert!(!t.faults.contains(Fault::F8), "{name}: {t:?}");
        // The procedure continues: motion on the next tick, no fault and no halt afterwards.
        for k in 0..300 {
            let t = r.step();
            assert_eq!(t.state, State::Insertion, "{name} +{k}: {t:?}");
            assert!(t.faults.is_empty(), "{name} +{k}: {t:?}");
            assert!(t.telemetry.patient_speed_mm_s < 1.0, "{name} +{k}: {t:?}");
            if k == 0 {
                assert!(!zero(&t), "{name}: motion resumes");
            }
        }
    }
}

// F8: the speed trigger itself is robust to a single glitch. With a tracker that accepts the
// glitch (rate check effectively off), the glitched pose enters the speed window, but the median
// of three window speeds keeps it from reading as patient speed: no F8, no PatientSpeed.
#[test]
fn f8_a_glitch_the_tracker_accepts_does_not_fire_the_speed_trigger() {
    let mut r = Rig::new(20.0);
    let mut config = common::rig::config(20.0);
    config.tracker.max_string_rate_mm_s = 1e9;
    r.c = endoctl::Controller::new(config).unwrap();
    r.start();
    for _ in 0..50 {
        r.step();
    }
    let l = glitched_lengths(&mut r, -1.5);
    let t = r.step_with(|i, _| i.strings.as_mut().unwrap().value = l);
    assert!(t.faults.is_empty(), "the glitch is accepted here: {t:?}");
    for k in 0..100 {
        let t = r.step();
        assert_eq!(t.state, State::Insertion, "+{k}: {t:?}");
        // F8
        assert!(!t.faults.contains(Fault::F8), "+{k}: {t:?}");
        assert!(t.telemetry.patient_speed_mm_s < 1.0, "+{k}: {t:?}");
    }
}

// F8: a real 3 mm/s patient motion still halts as PatientSpeed within 100 ms (50 ticks) of the
// speed exceeding 2.5 mm/s (here from the first tick of the motion), with the rate check and
// the median in place.
#[test]
fn f8_real_3_mm_s_motion_halts_within_100_ms() {
    let mut r = Rig::new(20.0);
    r.start();
    for _ in 0..50 {
        r.step();
    }
    let mut halted = None;
    for k in 0..50 {
        r.patient_z -= 0.006; // 3 mm/s at 500 Hz
        let t = r.step();
        if t.state != State::Insertion {
            halted = Some((k, t));
            break;
        }
        assert!(!t.faults.contains(Fault::F3), "{k}: {t:?}");
    }
    let (k, t) = halted.expect("no halt within 100 ms");
    assert_eq!(t.state, State::Halted, "{t:?}");
    assert!(zero(&t) && !t.handpiece.enabled);
    // F8
    assert!(t.faults.contains(Fault::F8), "{t:?}");
    assert_eq!(
        r.c.workflow().audit().last().unwrap().reason,
        Reason::PatientSpeed
    );
    assert!(k < 50, "{k}");
}

// F9
#[test]
fn f9_clock_backwards_once_holds_twice_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    r.t -= 3 * TICK_US; // the next tick is 1 ms before the previous one
    let t = r.step();
    assert!(zero(&t) && t.faults.contains(Fault::F9));
    assert_eq!(t.state, State::Insertion);
    r.t += 2 * TICK_US; // back on the clock
    let t = r.step();
    assert!(!zero(&t));
    // Same time twice, then backwards: two bad ticks in a row.
    r.t -= TICK_US;
    let t = r.step();
    assert!(zero(&t) && t.state == State::Insertion);
    r.t -= 2 * TICK_US;
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled);
}

// F9
#[test]
fn f9_overrun_once_holds_twice_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    r.t += 5 * TICK_US; // dt = 12 ms > 3 × 2 ms
    let t = r.step();
    assert!(zero(&t) && t.faults.contains(Fault::F9));
    assert_eq!(t.state, State::Insertion);
    let t = r.step();
    assert!(!zero(&t));
    r.t += 5 * TICK_US;
    r.step();
    r.t += 5 * TICK_US;
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t));
    // dt exactly k × period is allowed.
    let mut r = Rig::new(20.0);
    r.start();
    r.t += 2 * TICK_US;
    let t = r.step();
    assert!(!zero(&t) && !t.faults.contains(Fault::F9));
}

// F10
#[test]
fn f10_robot_fault_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step_with(|i, _| i.robot_fault = true);
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && t.faults.contains(Fault::F10));
    // Never auto-resume: the fault clearing does not move the robot.
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t));
}

// F12
#[test]
fn f12_joint_limit_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    r.q[1] = 1.7; // J2 beyond 90°
    let t = r.step();
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && t.faults.contains(Fault::F12));
}

// F12, for (c) and the default (d).
#[test]
fn f12_working_length_disengages_with_depth_from_the_ptm() {
    // (c) yields a little near the working length (the robot at most 0.05 mm behind its start;
    // measured −0.02 mm) and reaches it after 0.51 s. (d) moves back with the approaching tooth
    // (its patient feed-forward), so the depth grows by the insertion alone: it reaches the
    // working length after 1.01 s, the robot 1.02 mm behind its start (measured).
    for (variant, robot_min) in [(Variant::Hybrid, Some(-0.05)), (Variant::FeedForward, None)] {
        working_length_disengages(variant, robot_min);
    }
}

fn working_length_disengages(variant: Variant, robot_min: Option<f64>) {
    let mut r = Rig::with_variant(1.0, variant);
    r.start();
    let mut disengaged = false;
    let mut depth = f64::NEG_INFINITY;
    for _ in 0..1000 {
        r.patient_z -= 0.004; // 2 mm/s toward the file: the depth grows
        let pose_before = r.true_pose();
        let t = r.step();
        if t.state == State::Disengage {
            // One tick past the working length at most (robot ≈ 16 mm/s + patient 2 mm/s).
            let d = t.telemetry.depth_mm;
            assert!((1.0..1.05).contains(&d), "{d}");
            assert!(t.faults.contains(Fault::F12));
            assert!((t.telemetry.force_setpoint.force.z - 0.8).abs() < 1e-12);
            disengaged = true;
            break;
        }
        assert_eq!(t.state, State::Insertion);
        // The PTM depth is the true one (measured before this tick's command moved the robot):
        // the patient's approach plus the robot's own insertion.
        let p_d = *r.c.tracker().registered_pose().unwrap();
        let (truth, _) = r.c.depth_and_alignment(&pose_before, &p_d);
        assert!((t.telemetry.depth_mm - truth).abs() < 1e-6);
        // The depth is the patient's approach plus the robot's own insertion. Near the working
        // length the position target stops `target_beyond_mm` (0.05 mm) past it (F12), so while
        // the tooth keeps coming the robot yields a little instead of pushing on (`robot_min`),
        // and the depth never passes the target's bound.
        let robot = t.telemetry.depth_mm + r.patient_z;
        if let Some(min) = robot_min {
            assert!(robot >= min, "{variant:?}: {robot}");
        }
        // The file never backs out of the canal while Insertion pushes on.
        assert!(t.telemetry.depth_mm >= depth - 1e-9, "{variant:?}");
        depth = t.telemetry.depth_mm;
        assert!(
            t.telemetry.depth_mm <= 1.05 + 1e-6,
            "{}",
            t.telemetry.depth_mm
        );
    }
    assert!(disengaged, "{variant:?}");
}

// F13
#[test]
fn f13_illegal_event_is_ignored() {
    let mut r = Rig::new(20.0);
    r.step();
    let t = r.event(Event::FlushRequest);
    assert_eq!(t.state, State::Idle);
    assert!(t.faults.contains(Fault::F13));
    // Start without registration is ignored as well.
    let t = r.event(Event::Start);
    assert_eq!(t.state, State::Idle);
    assert!(t.faults.contains(Fault::F13));
}

#[test]
fn estop_halts_same_tick_and_reset_never_restarts_motion() {
    let mut r = Rig::new(20.0);
    r.drive_to_cleaning();
    let t = r.step_with(|i, _| {
        i.estop = true;
        i.event = Some(Event::Start);
    });
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled);
    let t = r.step_with(|i, _| i.estop = true);
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled);
    // The dentist lets go of the handpiece: no force on the file.
    r.force = Vector3::zeros();
    r.torque_z = 0.0;
    let t = r.event(Event::Reset);
    assert_eq!(t.state, State::Idle);
    assert!(zero(&t) && !t.handpiece.enabled, "{t:?}");
    // Idle is HRC: without a hand on the handpiece nothing moves and the file does not turn; the
    // procedure is never restarted.
    for _ in 0..50 {
        let t = r.step();
        assert_eq!(t.state, State::Idle);
        assert!(zero(&t) && !t.handpiece.enabled, "{t:?}");
    }
    // With the dentist's push (0.5 N) the admittance yields (hand guiding), still in Idle with
    // the file off: a reset restarts neither the procedure nor the rotation.
    r.force.z = -0.5;
    let mut yielded = false;
    for _ in 0..10 {
        let t = r.step();
        assert_eq!(t.state, State::Idle);
        assert!(!t.handpiece.enabled);
        yielded |= !zero(&t);
    }
    assert!(yielded);
}

#[derive(Clone, Debug)]
struct Step {
    dt_us: i64,
    strings: u8,
    wrench: u8,
    joints: u8,
    event: Option<usize>,
    estop: bool,
    robot_fault: bool,
    force: [f64; 3],
    torque_z: f64,
}

fn step_strategy() -> impl Strategy<Value = Step> {
    (
        prop_oneof![
            8 => Just(2_000i64),
            1 => Just(0i64),
            1 => Just(-1_000i64),
            1 => Just(9_000i64),
            1 => 1i64..5_000,
        ],
        0u8..8,
        0u8..8,
        0u8..8,
        prop::option::weighted(0.2, 0usize..EVENTS.len()),
        prop::bool::weighted(0.02),
        prop::bool::weighted(0.02),
        prop::array::uniform3(-5.0f64..5.0),
        -15.0f64..15.0,
    )
        .prop_map(
            |(dt_us, strings, wrench, joints, event, estop, robot_fault, force, torque_z)| Step {
                dt_us,
                strings,
                wrench,
                joints,
                event,
                estop,
                robot_fault,
                force,
                torque_z,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    // F2, F1, F9, F12, F13: random input sequences. Properties: commands finite and within the
    // configured joint-speed limits; Halted absorbing; the file never rotates in Halted,
    // Troubleshooting or Idle; insertion never continues at or past the working length; every
    // state change is in the audit ring.
    #[test]
    fn random_sequences_keep_commands_finite_bounded_and_halt_absorbing(
        start in any::<bool>(),
        approach in 0.0f64..0.01,
        steps in prop::collection::vec(step_strategy(), 1..120),
    ) {
        // A short working length that random motion can reach.
        const WL: f64 = 1.5;
        let mut r = Rig::new(WL);
        let fraction = r.c.config().mapper.speed_fraction;
        if start {
            r.start();
        }
        for s in steps {
            r.t = (r.t as i64 + s.dt_us).max(0) as u64;
            r.patient_z -= approach; // the patient drifts toward the file (depth grows)
            let before = r.c.state();
            let transitions = r.c.workflow().transition_count();
            let now = r.now();
            let mut i = r.inputs();
            i.wrench.as_mut().unwrap().raw =
                Wrench::new(Vector3::from(s.force), Vector3::new(0.0, 0.0, s.torque_z));
            match s.strings {
                0 => i.strings = None,
                1 => i.strings.as_mut().unwrap().value[3] = f64::NAN,
                2 => i.strings.as_mut().unwrap().at = Instant::ZERO,
                3 => i.strings.as_mut().unwrap().value[0] += 30.0,
                _ => {}
            }
            match s.wrench {
                0 => i.wrench = None,
                1 => i.wrench.as_mut().unwrap().raw.force.y = f64::NAN,
                2 => i.wrench.as_mut().unwrap().saturated = true,
                3 => i.wrench.as_mut().unwrap().raw.force.z = f64::INFINITY,
                _ => {}
            }
            match s.joints {
                0 => i.joints = None,
                1 => i.joints.as_mut().unwrap().value[0] = f64::NAN,
                2 => i.joints.as_mut().unwrap().value[2] = 3.0,
                _ => {}
            }
            i.event = s.event.map(|k| EVENTS[k]);
            i.estop = s.estop;
            i.robot_fault = s.robot_fault;
            let t = r.c.step(now, &i);
            r.apply(&t, s.dt_us.max(0) as u64);
            for (x, l) in t.joint_velocities_rad_s.iter().zip(JOINT_SPEED_LIMITS_RAD_S) {
                prop_assert!(x.is_finite() && x.abs() <= l * fraction * (1.0 + 1e-12));
            }
            if matches!(t.state, State::Halted | State::Troubleshooting | State::Idle) {
                prop_assert!(!t.handpiece.enabled && t.handpiece.rpm == 0.0);
            }
            if matches!(t.state, State::Insertion | State::CleaningShaping) {
                prop_assert!(t.telemetry.depth_mm < WL, "{:?}", t);
            }
            if t.state != before {
                prop_assert!(r.c.workflow().transition_count() > transitions);
                prop_assert_eq!(r.c.workflow().audit().last().unwrap().to, t.state);
            }
            prop_assert_eq!(t.state, r.c.state());
            prop_assert!(t.handpiece.rpm.is_finite());
            prop_assert!(t.telemetry.depth_mm.is_finite());
            if t.state == State::Halted {
                prop_assert!(t.joint_velocities_rad_s.iter().all(|x| *x == 0.0));
                prop_assert!(!t.handpiece.enabled);
            }
            if before == State::Halted && i.event != Some(Event::Reset) {
                prop_assert_eq!(t.state, State::Halted);
            }
            if t.telemetry.hold {
                prop_assert!(t.joint_velocities_rad_s.iter().all(|x| *x == 0.0));
            }
        }
    }
}

// F12
#[test]
fn f12_near_singular_arm_holds_then_halts() {
    let mut r = Rig::new(20.0);
    r.q[4] = 0.0; // q5 = 0: wrist singularity (Idle commands no motion: no hold there)
    r.start();
    let t = r.step();
    assert!(
        zero(&t) && t.telemetry.hold && t.faults.contains(Fault::F12),
        "{t:?}"
    );
    assert_eq!(t.state, State::Insertion);
    let mut last = t;
    for _ in 0..11 {
        last = r.step();
        assert!(zero(&last));
    }
    assert_eq!(last.state, State::Halted);
}

// F2
#[test]
fn f2_subnormal_wrench_or_joint_is_rejected() {
    let mut r = Rig::new(20.0);
    r.start();
    let t = r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.force.y = 1e-310);
    assert!(zero(&t) && t.faults.contains(Fault::F2));
    let t = r.step_with(|i, _| i.joints.as_mut().unwrap().value[5] = -1e-310);
    assert!(zero(&t) && t.faults.contains(Fault::F2));
    assert_eq!(t.state, State::Insertion);
}

#[test]
fn operator_stop_wins_over_a_ptm_fault_in_the_same_tick() {
    let mut r = Rig::new(20.0);
    r.start();
    let over = |i: &mut Inputs<f64>| i.strings.as_mut().unwrap().value[1] += 19.5;
    r.step_with(|i, _| over(i));
    r.step_with(|i, _| over(i));
    let t = r.step_with(|i, _| {
        over(i);
        i.event = Some(Event::Stop);
    });
    assert_eq!(t.state, State::Halted);
}

// F1
#[test]
fn register_without_fresh_strings_is_dropped() {
    let mut r = Rig::new(20.0);
    r.step();
    r.event(Event::PtmConnected);
    let t = r.step_with(|i, _| {
        i.strings = None;
        i.event = Some(Event::Register);
    });
    assert!(t.faults.contains(Fault::F1));
    assert!(r.c.tracker().registered_pose().is_none());
    assert_eq!(r.event(Event::Start).state, State::Idle);
}

// F7
#[test]
fn f7_fresh_lateral_force_halts_even_while_the_strings_are_stale() {
    let mut r = Rig::new(20.0);
    r.start();
    r.force.x = 4.0;
    let t = r.step_with(|i, _| i.strings = None);
    assert_eq!(t.state, State::Halted);
    assert!(zero(&t) && !t.handpiece.enabled && t.faults.contains(Fault::F7));
}
