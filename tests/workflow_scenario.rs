//! A scripted treatment through the public API: register, start, insert, clean with two torque
//! spikes that reverse the file, force steps every 15 s, working length, disengage back to Idle;
//! the state sequence and its timings (µs) are asserted exactly.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::time::Instant;
use endoctl::workflow::{
    Direction, Event, Observation, Reason, State, Transition, Workflow, WorkflowConfig,
};

const TICK: u64 = 10_000; // 100 Hz
const WL: f64 = 12.0;

#[test]
fn full_treatment() {
    let mut wf = Workflow::<f64>::new(WorkflowConfig::with_working_length(WL)).unwrap();
    let mut disengage_at: Option<u64> = None;
    let mut fz_at = std::collections::BTreeMap::new();
    let mut now = 0;
    while now <= 70_000_000 {
        let event = match now {
            0 => Some(Event::PtmConnected),
            10_000 => Some(Event::Register),
            20_000 => Some(Event::Start),
            _ => None,
        };
        // The "patient": depth along the file axis, mm.
        let depth = match (wf.state(), disengage_at) {
            (_, Some(t0)) => (12.0 - (now - t0) as f64 / 1e6).max(-0.5),
            _ if now < 1_000_000 => 0.5,
            _ => 0.5 + (now - 1_000_000) as f64 / 4e6, // 0.25 mm/s
        };
        // Contact push reached at 1 s; drilling torque 3 N·mm, two spikes to 9 N·mm.
        let fz = if now >= 1_000_000 { -0.4 } else { -0.1 };
        let tz = if now == 6_000_000 || now == 30_000_000 {
            -9.0
        } else {
            -3.0
        };
        let out = wf.step(
            Instant::from_micros(now),
            &Observation::new(depth, fz, tz),
            event,
        );
        assert!(
            out.ignored.is_none() && out.fault.is_none(),
            "at {now}: {out:?}"
        );
        if out.state == State::Disengage && disengage_at.is_none() {
            disengage_at = Some(now);
        }
        fz_at.insert(now, (out.state, out.desired_wrench.force.z, out.handpiece));
        now += TICK;
    }
    assert_eq!(wf.state(), State::Idle);

    let t = |us| Instant::from_micros(us);
    let tr = |at, from, to, reason| Transition {
        at: t(at),
        from,
        to,
        reason,
    };
    use State::*;
    let expected = [
        tr(20_000, Idle, Insertion, Reason::Start),
        tr(
            1_000_000,
            Insertion,
            CleaningShaping,
            Reason::InsertionForceReached,
        ),
        tr(6_000_000, CleaningShaping, Reverse, Reason::TorqueThreshold),
        tr(7_000_000, Reverse, CleaningShaping, Reason::ReverseDone),
        tr(
            30_000_000,
            CleaningShaping,
            Reverse,
            Reason::TorqueThreshold,
        ),
        tr(31_000_000, Reverse, CleaningShaping, Reason::ReverseDone),
        tr(
            47_000_000,
            CleaningShaping,
            Disengage,
            Reason::WorkingLength,
        ),
        tr(59_000_000, Disengage, Idle, Reason::Withdrawn),
    ];
    let got: Vec<Transition> = wf.audit().copied().collect();
    assert_eq!(got, expected);

    // Desired push (on the file, {F}: negative into the canal) and the handpiece.
    let at = |us: u64| fz_at[&us];
    assert_eq!(at(500_000).1, -0.4); // insertion
    assert!(!at(500_000).2.enabled);
    assert_eq!(at(5_990_000).1, -0.4);
    assert_eq!(at(5_990_000).2.rpm, 150.0);
    assert_eq!(at(6_500_000).1, 0.0); // reverse
    assert_eq!(at(6_500_000).2.direction, Direction::Reverse);
    assert_eq!(at(6_500_000).2.rpm, 250.0);
    // 15 s within the threshold after the first reverse (7 s) → 0.6 N at 22 s.
    assert_eq!(at(21_990_000).1, -0.4);
    assert_eq!(at(22_000_000).1, -0.6);
    // The second reverse (30–31 s) restarts the 15 s: 0.8 N at 46 s, kept through the reverse.
    assert_eq!(at(31_000_000).1, -0.6);
    assert_eq!(at(45_990_000).1, -0.6);
    assert_eq!(at(46_000_000).1, -0.8);
    // Disengage pulls out with +0.8 N and reversed rotation.
    assert_eq!(at(50_000_000).0, Disengage);
    assert_eq!(at(50_000_000).1, 0.8);
    assert_eq!(at(50_000_000).2.direction, Direction::Reverse);
    // Idle: HRC, rotation off.
    assert_eq!(at(60_000_000).1, 0.0);
    assert!(!at(60_000_000).2.enabled);
}
