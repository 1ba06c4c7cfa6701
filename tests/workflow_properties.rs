//! Properties of the workflow over random event and observation sequences (NaN, ±inf, huge
//! values included): Halted is absorbing except for Reset, no rotation in Halted, Troubleshooting
//! or Idle, finite and bounded outputs, never Insertion/Cleaning past the working length, and
//! every state change in the audit ring (checked against a shadow log).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::time::Instant;
use endoctl::workflow::{
    EVENTS, Event, Mode, Observation, State, Transition, Workflow, WorkflowConfig,
};
use proptest::prelude::*;

const WL: f64 = 15.0;
const RING: usize = 64;

/// Mostly in `lo..hi` (no fault), sometimes in `hi..over` (a limit crossed), rarely non-finite
/// or huge.
fn value(lo: f64, hi: f64, over: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        400 => lo..hi,
        8 => hi..over,
        4 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-1e300),
    ]
}

fn observation() -> impl Strategy<Value = Observation<f64>> {
    (
        value(-1.0, 14.0, 18.0),
        value(-1.0, 0.5, 1.0),
        value(-9.0, 9.0, 14.0),
        value(0.0, 3.8, 4.5),
        value(0.0, 1.4, 1.8),
        value(0.0, 2.4, 3.0),
        prop::bool::weighted(0.995),
        prop::bool::weighted(0.99),
    )
        .prop_map(|(d, fz, tz, lat, err, v, wv, tv)| {
            let mut o = Observation::new(d, fz, tz);
            o.lateral_force_n = lat;
            o.tracking_error_mm = err;
            o.patient_speed_mm_s = v;
            o.wrench_valid = wv;
            o.tracking_valid = tv;
            o
        })
}

fn event() -> impl Strategy<Value = Event> {
    // The procedure's own events more often than faults, so that sequences get going again
    // after a halt.
    let common = [
        Event::PtmConnected,
        Event::Register,
        Event::Start,
        Event::Reset,
        Event::FlushRequest,
    ];
    prop_oneof![
        6 => prop::sample::select(common.to_vec()),
        1 => prop::sample::select(EVENTS.to_vec()),
    ]
}

fn tick() -> impl Strategy<Value = (u64, bool, Option<Event>, Observation<f64>)> {
    (
        prop_oneof![20 => 0u64..1_200_000, 1 => Just(16_000_000u64)],
        prop::bool::weighted(0.005),
        prop::option::weighted(0.2, event()),
        observation(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn workflow_invariants(random in prop::collection::vec(tick(), 1..300)) {
        // Start the procedure first so that the random part explores the automated states.
        let calm = Observation::new(0.5, -0.1, 1.0);
        let mut ticks = vec![
            (0, false, Some(Event::PtmConnected), calm),
            (10_000, false, Some(Event::Register), calm),
            (10_000, false, Some(Event::Start), calm),
        ];
        ticks.extend(random);
        let config = WorkflowConfig::with_working_length(WL);
        let max_force = config.max_desired_force_n();
        let mut wf = Workflow::<f64, RING>::new(config).unwrap();
        let mut now: u64 = 1_000_000_000;
        let mut state = State::Idle;
        let mut shadow: Vec<Transition> = Vec::new();
        let mut count = 0u32;
        for (dt, backwards, event, obs) in ticks {
            now = if backwards { now - dt.min(1_000) } else { now + dt };
            let out = wf.step(Instant::from_micros(now), &obs, event);

            // Halted is absorbing except for Reset.
            if state == State::Halted && event != Some(Event::Reset) {
                prop_assert_eq!(out.state, State::Halted);
            }
            // No rotation in Halted, Troubleshooting or Idle.
            if matches!(out.state, State::Halted | State::Troubleshooting | State::Idle) {
                prop_assert!(!out.handpiece.enabled);
                prop_assert_eq!(out.handpiece.rpm, 0.0);
            }
            prop_assert_eq!(out.allow_motion, out.state != State::Halted);
            prop_assert_eq!(out.mode == Mode::Hybrid, out.state.is_automated());
            // Finite and bounded.
            prop_assert!(out.desired_wrench.is_finite() && out.handpiece.rpm.is_finite());
            prop_assert!(out.desired_wrench.force.z.abs() <= max_force);
            prop_assert_eq!(out.desired_wrench.force.x, 0.0);
            prop_assert_eq!(out.desired_wrench.force.y, 0.0);
            prop_assert_eq!(out.desired_wrench.torque.norm(), 0.0);
            prop_assert!(out.handpiece.rpm >= 0.0 && out.handpiece.rpm <= 250.0);
            // Never Insertion or Cleaning at or past the working length.
            if matches!(out.state, State::Insertion | State::CleaningShaping) {
                prop_assert!(obs.depth_mm < WL, "{:?} at depth {}", out.state, obs.depth_mm);
                prop_assert!(obs.is_finite() && obs.wrench_valid && obs.tracking_valid);
            }
            // Every state change is audited: the new entries chain from the previous state to
            // the new one at this tick's time.
            let new = (wf.transition_count() - count) as usize;
            count = wf.transition_count();
            prop_assert!(new <= 3);
            let ring: Vec<Transition> = wf.audit().copied().collect();
            let fresh = &ring[ring.len() - new..];
            let mut from = state;
            for tr in fresh {
                prop_assert_eq!(tr.from, from);
                prop_assert_ne!(tr.from, tr.to);
                prop_assert_eq!(tr.at, Instant::from_micros(now));
                from = tr.to;
            }
            prop_assert_eq!(from, out.state);
            shadow.extend_from_slice(fresh);
            let keep = shadow.len().min(RING);
            prop_assert_eq!(&ring[..], &shadow[shadow.len() - keep..]);
            if out.ignored.is_some() {
                prop_assert_eq!(out.ignored.map(|(s, _)| s), Some(state));
                prop_assert_eq!(out.ignored.map(|(_, e)| e), event);
            }
            state = out.state;
        }
    }
}
