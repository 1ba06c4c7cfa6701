//! Controller-level fault tests added with F4, F5, F7 (sustained tier), F11 and the S1
//! envelope (F12), and a fault injected in every workflow state.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;
use common::rig::*;

use endoctl::control::Variant;
use endoctl::workflow::{Event, Reason, STATES, State};
use endoctl::{Controller, Fault, Instant, Tick};

fn last_reason(r: &Rig) -> Reason {
    r.c.workflow().audit().last().unwrap().reason
}

/// A rig in `state`, reached through legal transitions with the closed-loop robot.
fn rig_in(state: State) -> Rig {
    let mut r = Rig::new(20.0);
    match state {
        State::Idle => {
            r.step();
        }
        State::Insertion => r.start(),
        State::CleaningShaping => {
            r.drive_to_cleaning();
        }
        State::Reverse => {
            r.drive_to_cleaning();
            r.torque_z = -9.0; // forward drilling torque beyond the 8 N·mm threshold
            assert_eq!(r.step().state, State::Reverse);
            r.torque_z = 0.0;
        }
        State::Disengage => {
            r.drive_to_cleaning();
            assert_eq!(r.event(Event::FlushRequest).state, State::Disengage);
        }
        State::Troubleshooting => {
            r.start();
            assert_eq!(r.event(Event::PtmFault).state, State::Troubleshooting);
        }
        State::Halted => {
            r.start();
            assert_eq!(r.event(Event::Stop).state, State::Halted);
        }
    }
    assert_eq!(r.c.state(), state);
    r
}

fn halted_same_tick(t: &Tick<f64>) {
    assert_eq!(t.state, State::Halted, "{t:?}");
    assert!(zero(t) && !t.handpiece.enabled, "{t:?}");
}

// F6, F10, F11, E-stop, F9, F2, F1: each fault injected in every state; the command of that
// same tick and the state are asserted.
#[test]
fn a_fault_in_every_state() {
    type Inject = fn(&mut Rig) -> Tick<f64>;
    let halting: [(&str, Fault, Inject); 4] = [
        ("F6 saturation", Fault::F6, |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().saturated = true)
        }),
        ("F10 robot fault", Fault::F10, |r| {
            r.step_with(|i, _| i.robot_fault = true)
        }),
        ("F11 joint bumped by 1°", Fault::F11, |r| {
            r.q[0] += 1.0f64.to_radians();
            r.step()
        }),
        ("F6 sensor fault", Fault::F6, |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().fault = true)
        }),
    ];
    for state in STATES {
        for (name, fault, inject) in halting {
            let mut r = rig_in(state);
            let t = inject(&mut r);
            halted_same_tick(&t);
            if state != State::Halted {
                assert!(t.faults.contains(fault), "{state:?} {name}: {t:?}");
            }
        }
        // E-stop.
        let mut r = rig_in(state);
        halted_same_tick(&r.step_with(|i, _| i.estop = true));
        // One-tick faults hold: zero command, state kept (F2 NaN joint, F1 stale wrench, F9 a
        // clock that does not advance).
        for (name, f, inject) in [
            (
                "F2",
                Fault::F2,
                (|r: &mut Rig| r.step_with(|i, _| i.joints.as_mut().unwrap().value[1] = f64::NAN))
                    as Inject,
            ),
            ("F1", Fault::F1, |r| r.step_with(|i, _| i.wrench = None)),
            ("F9", Fault::F9, |r| {
                let now = r.now();
                let i = r.inputs();
                r.c.step(now, &i)
            }),
        ] {
            let mut r = rig_in(state);
            let t = inject(&mut r);
            assert!(zero(&t), "{state:?} {name}: {t:?}");
            assert!(t.faults.contains(f), "{state:?} {name}: {t:?}");
            assert_eq!(t.state, state, "{state:?} {name}");
            if state != State::Halted {
                assert!(t.telemetry.hold, "{state:?} {name}");
            }
        }
    }
}

// F6: a finite but absurd F/T reading (10⁶ N, or 10⁷ N·mm) with a healthy status is a sensor
// fault in every state, Idle and Troubleshooting included: Halt with a zero command and the
// handpiece off in that same tick (`Reason::SensorFault`). A large but plausible reading (within
// the 240 N / 4000 N·mm bound) is no F6.
#[test]
fn f6_an_absurd_finite_wrench_halts_in_every_state() {
    type Inject = fn(&mut Rig) -> Tick<f64>;
    let absurd: [(&str, Inject); 4] = [
        ("+10⁶ N on x", |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.force.x = 1e6)
        }),
        ("−10⁶ N on z", |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.force.z = -1e6)
        }),
        ("10⁷ N·mm about y", |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.torque.y = 1e7)
        }),
        ("241 N on y", |r| {
            r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.force.y = 241.0)
        }),
    ];
    for state in STATES {
        for (name, inject) in absurd {
            let mut r = rig_in(state);
            let t = inject(&mut r);
            halted_same_tick(&t);
            // F6
            assert!(t.faults.contains(Fault::F6), "{state:?} {name}: {t:?}");
            if state != State::Halted {
                assert_eq!(last_reason(&r), Reason::SensorFault, "{state:?} {name}");
            }
            // Halted stays Halted with the reading gone.
            halted_same_tick(&r.step());
        }
    }
    // Within the bound: no F6 (in Idle the admittance follows it, at its speed limit).
    let mut r = rig_in(State::Idle);
    let t = r.step_with(|i, _| i.wrench.as_mut().unwrap().raw.force.y = 239.0);
    assert_eq!(t.state, State::Idle, "{t:?}");
    assert!(!t.faults.contains(Fault::F6), "{t:?}");
}

// F11: a robot that stops following during Insertion is halted, in the tick it is detected.
#[test]
fn f11_frozen_robot_halts() {
    let mut r = Rig::new(20.0);
    r.start();
    let mut tick = None;
    for k in 0..200 {
        let q = r.q;
        let t = r.step();
        r.q = q; // the robot ignores the command
        if t.state != State::Insertion {
            tick = Some((k, t));
            break;
        }
        assert!(!zero(&t), "Insertion commands motion");
    }
    let (k, t) = tick.expect("never detected");
    halted_same_tick(&t);
    assert!(t.faults.contains(Fault::F11));
    assert_eq!(last_reason(&r), Reason::FollowingError);
    // The admittance accelerates the file from rest toward about 16 mm/s; the 0.5° tolerance
    // plus the latency allowance is used up after 167 ticks (0.33 s) here.
    assert!((100..250).contains(&k), "detected at tick {k}");
}

// F11: a robot that follows with two ticks of latency never trips it.
#[test]
fn f11_latency_is_not_a_following_error() {
    let mut r = Rig::new(20.0);
    r.start();
    let mut pending = [[0.0; 6]; 2];
    for _ in 0..300 {
        let q = r.q;
        let t = r.step();
        r.q = q;
        // Apply the command of two ticks ago.
        for (qi, v) in r.q.iter_mut().zip(pending[0]) {
            *qi += v * TICK_US as f64 * 1e-6;
        }
        pending = [pending[1], t.joint_velocities_rad_s];
        assert!(!t.faults.contains(Fault::F11), "{t:?}");
        if t.state != State::Insertion {
            assert_eq!(t.state, State::CleaningShaping);
        }
    }
}

// F12 (S1): with the admittance-only variant the file does not follow the patient's rotation;
// a tilt beyond 10° halts in the tick it is measured.
#[test]
fn f12_tilt_outside_the_s1_envelope_halts() {
    let mut cfg = config(20.0);
    cfg.hybrid.variant = endoctl::control::Variant::AdmittanceOnly;
    let mut r = Rig::new(20.0);
    r.c = Controller::new(cfg).unwrap();
    r.start();
    let mut halted = None;
    for _ in 0..6_000 {
        // 2°/s: the anchor, about 48 mm from the {F} origin, moves at 1.7 mm/s (below S3).
        r.patient_rx += (2.0f64).to_radians() * 0.002;
        r.force.z = -0.39; // just below the insertion force: Insertion creeps (0.2 mm/s)
        let t = r.step();
        if t.state == State::Halted {
            halted = Some(t);
            break;
        }
        assert!(
            t.telemetry.tilt_rad <= 10.0f64.to_radians(),
            "{t:?} {:?}",
            r.c.workflow().audit().collect::<Vec<_>>()
        );
    }
    let t = halted.expect("never halted");
    halted_same_tick(&t);
    assert!(t.faults.contains(Fault::F12), "{t:?}");
    assert_eq!(last_reason(&r), Reason::WorkspaceExceeded);
    let tilt = t.telemetry.tilt_rad.to_degrees();
    assert!((10.0..10.1).contains(&tilt), "{tilt}");
}

// F7: the sustained tier through the controller, at N − 1 and N samples (Reverse, where the
// reversing torque is expected but not 10.5 N·mm for 100 ms).
#[test]
fn f7_sustained_torque_at_n_minus_1_and_n_samples() {
    let n = config(20.0).workflow.sustained_samples;
    for (extra, halts) in [(0, false), (1, true)] {
        let mut r = rig_in(State::Reverse);
        r.torque_z = 10.5;
        // The tick that entered Reverse saw −9 N·mm (below the tier): the count starts here.
        let mut last = None;
        for _ in 0..(n - 1 + extra) {
            last = Some(r.step());
        }
        let t = last.unwrap();
        if halts {
            halted_same_tick(&t);
            assert!(t.faults.contains(Fault::F7));
            assert_eq!(last_reason(&r), Reason::SustainedAxialTorque);
        } else {
            assert_eq!(t.state, State::Reverse, "{t:?}");
            assert!(t.handpiece.enabled);
        }
    }
}

// F4: a snagged string (+4 mm on s2): the solution jumps, the sample is rejected (Hold) and
// after `ptm_reject_limit` rejections in a row the procedure goes to Troubleshooting (HRC).
#[test]
fn f4_snagged_string_holds_then_troubleshooting() {
    let mut r = rig_in(State::CleaningShaping);
    let limit = r.c.config().ptm_reject_limit;
    let snag = |i: &mut endoctl::Inputs<f64>| i.strings.as_mut().unwrap().value[1] += 4.0;
    for k in 1..limit {
        let t = r.step_with(|i, _| snag(i));
        assert!(
            zero(&t) && t.telemetry.hold && t.faults.contains(Fault::F4),
            "{t:?}"
        );
        assert_eq!(t.state, State::CleaningShaping, "tick {k}");
        assert!(t.telemetry.pose.is_none());
    }
    let t = r.step_with(|i, _| snag(i));
    assert_eq!(t.state, State::Troubleshooting, "{t:?}");
    assert!(!t.handpiece.enabled && t.faults.contains(Fault::F4));
    assert_eq!(last_reason(&r), Reason::PtmFault);
}

// F4: an ill-conditioned solution → Troubleshooting in that tick. The posterior layout's
// condition number is 29.9 at the registered pose and 30.9 with the anchor 3 mm closer along the
// file axis; with the limit set to 30.4, the approach (the robot's insertion plus the patient
// moving toward the file at 2 mm/s) crosses it.
#[test]
fn f4_ill_conditioned_pose_goes_to_troubleshooting() {
    let cond_at = |z: f64| {
        let mut probe = Rig::new(20.0);
        probe.patient_z = z;
        let mut t = endoctl::ptm::Tracker::new(
            endoctl::ptm::Geometry::posterior(),
            Default::default(),
            endoctl::ptm::Geometry::<f64>::posterior().nominal_pose(),
        )
        .unwrap();
        t.update(&probe.lengths()).unwrap().condition
    };
    let (c0, c3) = (cond_at(0.0), cond_at(-3.0));
    assert!(c3 > c0 + 0.5, "{c0} {c3}");
    let mut cfg = config(20.0);
    cfg.tracker.max_condition = 0.5 * (c0 + c3);
    let mut r = Rig::new(20.0);
    r.c = Controller::new(cfg).unwrap();
    r.start();
    let mut seen = None;
    for _ in 0..1_500 {
        r.patient_z -= 0.004;
        let t = r.step();
        if t.state != State::Insertion {
            seen = Some(t);
            break;
        }
    }
    let t = seen.expect("the condition never passed the limit");
    assert_eq!(t.state, State::Troubleshooting, "{t:?}");
    assert!(
        t.faults.contains(Fault::F4) && t.telemetry.pose.is_none(),
        "{t:?}"
    );
    assert!(!t.handpiece.enabled);
    assert_eq!(last_reason(&r), Reason::PtmFault);
    assert!(t.telemetry.depth_mm > 0.0 && t.telemetry.depth_mm < 3.0);
}

// F5 (docs/faults.md F5: a PTM rejection like F3, HRC and never F1's Halt): the iteration cap
// reached (one Newton step for a 1.5 mm move): the sample is rejected as F5 (Hold, zero command);
// on the 3rd rejection in a row (`ptm_reject_limit`) the procedure goes to Troubleshooting with
// `Reason::PtmFault` and the handpiece off, and it stays there well past the 20 ms hold time.
#[test]
fn f5_iteration_cap_holds_then_troubleshooting() {
    let mut cfg = config(20.0);
    cfg.tracker.max_iterations = 1;
    cfg.tracker.predict = false;
    let mut r = Rig::new(20.0);
    r.c = Controller::new(cfg).unwrap();
    r.start();
    r.patient_z -= 1.5;
    for k in 0..2 {
        let t = r.step();
        assert!(zero(&t) && t.telemetry.hold, "{k}: {t:?}");
        assert_eq!(
            t.faults.iter().collect::<Vec<_>>(),
            [Fault::F5],
            "{k}: {t:?}"
        );
        assert_eq!(t.state, State::Insertion);
    }
    let t = r.step();
    assert_eq!(t.state, State::Troubleshooting, "{t:?}");
    assert!(zero(&t) && !t.handpiece.enabled, "{t:?}");
    assert_eq!(last_reason(&r), Reason::PtmFault);
    // F5
    assert!(t.faults.contains(Fault::F5), "{t:?}");
    for _ in 0..20 {
        let t = r.step();
        assert_eq!(t.state, State::Troubleshooting, "{t:?}");
        assert!(!t.handpiece.enabled);
    }
}

// F9: a huge dt after a stall is never integrated: the tick holds.
#[test]
fn f9_stall_is_not_integrated() {
    let mut r = rig_in(State::Insertion);
    r.t += 1_000_000; // one second late
    let now = r.now();
    let i = r.inputs();
    let t = r.c.step(now, &i);
    assert!(zero(&t) && t.faults.contains(Fault::F9) && t.telemetry.hold);
    let _ = Instant::ZERO;
}

// F1: a Hold keeps the last safe setpoint. The first good tick after it restarts the filters
// but keeps the admittance offset (the depth reached), so the command resumes where it was —
// no step, no derivative kick — and the file never backs out while Insertion pushes on.
// (Clearing the offset, as a full reset does, pulled the file back at k_p × depth: the first
// command after the Hold dropped to 58 % and the depth fell.) (d) adds the admittance's own
// velocity ṗ_adm on z, which restarts with the admittance filter: for one force-loop run (5
// ticks) its command is the PD's share alone (measured 0.0327 against 0.0607 rad/s before the
// Hold), never more than before, then within 10 % of it again.
#[test]
fn after_a_hold_the_command_resumes_without_backing_out() {
    let norm = |t: &Tick<f64>| {
        t.joint_velocities_rad_s
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
    };
    for variant in [Variant::Hybrid, Variant::FeedForward] {
        let mut r = Rig::with_variant(20.0, variant);
        r.start();
        let h = &r.c.config().hybrid;
        let divider = (h.tick_hz / h.force_hz) as usize;
        // Ticks after the Hold whose command may lack (d)'s ṗ_adm share.
        let restart = if variant == Variant::FeedForward {
            divider
        } else {
            0
        };
        let mut before = r.step();
        for _ in 0..100 {
            before = r.step();
        }
        assert_eq!(before.state, State::Insertion);
        let t = r.step_with(|i, _| i.wrench = None);
        assert!(zero(&t) && t.telemetry.hold);
        let b = norm(&before);
        assert!(b > 0.0);
        let mut depth = t.telemetry.depth_mm;
        for k in 0..100 {
            let later = r.step();
            assert!(!later.telemetry.hold && later.state == State::Insertion);
            let a = norm(&later);
            if k < restart {
                assert!(
                    a > 0.0 && a < 1.1 * b,
                    "{variant:?} tick {k}: before {b}, now {a}"
                );
            } else if k < restart + 10 {
                assert!(
                    (a - b).abs() < 0.1 * b,
                    "{variant:?} tick {k}: before {b}, now {a}"
                );
            }
            assert!(
                later.telemetry.depth_mm >= depth - 1e-9,
                "{variant:?} {later:?}"
            );
            depth = later.telemetry.depth_mm;
        }
    }
}

// F6, F7, F10, F12: after a halt, every following tick carries the latched workflow fault (the
// reason's fault) until the operator's Reset, even once the trigger is gone; an operator Stop
// is not a fault.
#[test]
fn the_latched_fault_is_carried_until_reset() {
    type Inject = fn(&mut Rig) -> Tick<f64>;
    let cases: [(Inject, Reason, Option<Fault>); 4] = [
        (
            |r| r.step_with(|i, _| i.wrench.as_mut().unwrap().saturated = true),
            Reason::SensorFault,
            Some(Fault::F6),
        ),
        (
            |r| r.step_with(|i, _| i.robot_fault = true),
            Reason::RobotFault,
            Some(Fault::F10),
        ),
        (
            |r| {
                r.force.x = 4.5; // lateral force beyond the 3.9 N S2 limit
                let t = r.step();
                r.force.x = 0.0;
                t
            },
            Reason::LateralForceLimit,
            Some(Fault::F7),
        ),
        (|r| r.event(Event::Stop), Reason::OperatorStop, None),
    ];
    for (inject, reason, fault) in cases {
        let mut r = rig_in(State::CleaningShaping);
        let t = inject(&mut r);
        halted_same_tick(&t);
        assert_eq!(last_reason(&r), reason);
        for _ in 0..20 {
            let t = r.step();
            assert_eq!(t.state, State::Halted);
            match fault {
                Some(f) => {
                    assert!(t.faults.contains(f), "{reason:?}: {}", t.faults);
                    assert_eq!(t.faults.len(), 1, "{reason:?}: {}", t.faults);
                }
                None => assert!(t.faults.is_empty(), "{reason:?}: {}", t.faults),
            }
        }
        let t = r.event(Event::Reset);
        assert_eq!(t.state, State::Idle);
        assert!(t.faults.is_empty(), "{reason:?} after Reset: {}", t.faults);
    }
}
