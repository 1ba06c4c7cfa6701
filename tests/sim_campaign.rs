//! The fault campaign in small (docs/campaign.md; docs/faults.md F1–F13): a handful of seeded
//! runs with their drawn faults under the independent monitor has no invariant violation; every
//! kind of the catalogue is drawn by the plans and, injected into Cleaning & Shaping, fires and
//! is answered; the monitor itself flags what it must flag.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::Fault;
use endoctl::host::rng::Noise;
use endoctl::host::sim::campaign::{self, CampaignReport};
use endoctl::host::sim::inject::{self, FaultKind, KINDS, KindSet, Trigger};
use endoctl::host::sim::monitor::{Invariant, Monitor};
use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
use endoctl::workflow::State;

// F1–F13: ten runs of the seed-1 campaign, 0–3 faults each, at random times and states.
#[test]
fn a_small_campaign_has_no_violation() {
    let reports: Vec<_> = (0..10)
        .map(|r| campaign::run(1, r).expect("builds"))
        .collect();
    let agg = CampaignReport::aggregate(&reports, Vec::new());
    assert!(agg.violations.is_empty(), "{:#?}", agg.violations);
    assert_eq!(agg.runs, 10);
    assert!(agg.faults_injected >= 5, "{}", agg.faults_injected);
    // F12: the true tip stays within the working length + 0.1 mm.
    assert!(
        agg.max_tip_overshoot_mm <= 0.1,
        "{}",
        agg.max_tip_overshoot_mm
    );
    for r in &reports {
        assert!(
            matches!(
                r.final_state,
                State::Idle | State::Halted | State::Troubleshooting
            ),
            "{r:?}"
        );
    }
}

#[test]
fn every_kind_is_drawn_by_the_plans() {
    let mut seen = KindSet::default();
    let mut empty = 0;
    for run in 0..1000 {
        let plan = inject::plan(1, run);
        if plan.is_empty() {
            empty += 1;
        }
        assert!(plan.len() <= 3);
        for i in plan {
            seen.insert(i.kind);
        }
    }
    assert_eq!(seen.iter().count(), KINDS.len());
    // About a tenth of the runs carry no fault.
    assert!((60..140).contains(&empty), "{empty}");
}

/// Injects `kind` 300 ms into the first Cleaning & Shaping of the seed-1 procedure, with a
/// magnitude that the fault table answers for sure.
fn injected_into_cleaning(kind: FaultKind) -> campaign::RunReport {
    let mut i = inject::draw_kind(&mut Noise::new(kind as u64), kind);
    i.trigger = Trigger::InState {
        state: State::CleaningShaping,
        not_before_s: 0.0,
        after_ms: 300.0,
    };
    match kind {
        FaultKind::StringSlack => i.magnitude = 10.0,
        FaultKind::StringSnag => i.magnitude = 8.0,
        FaultKind::StringOutOfRange => i.magnitude = 40.0,
        FaultKind::StringGlitch => i.magnitude = 2.5,
        FaultKind::WrenchAbsurd => i.magnitude = 1e6,
        FaultKind::TorqueSpike => {
            i.magnitude = 20.0;
            i.duration_s = 0.05;
        }
        FaultKind::PatientJerk => {
            i.magnitude = 10.0;
            i.displacement_mm = [0.0, 4.0, 0.0];
            i.duration_s = core::f64::consts::PI * 4.0 / 20.0;
        }
        FaultKind::JointsFrozen | FaultKind::WrenchStale | FaultKind::LinkLost => {
            i.duration_s = 0.2;
        }
        FaultKind::ClockJump => i.magnitude = 500.0,
        FaultKind::Overrun => {
            i.magnitude = 5.0;
            i.channel = 2;
            i.duration_s = 12.0 * 0.002;
        }
        FaultKind::TrackingError => i.magnitude = 0.0,
        _ => {}
    }
    let mut config = SurgeryConfig::new(1);
    config.injections = vec![i];
    campaign::run_with(1, 10_000 + kind as u64, config).expect("builds")
}

// F1–F13: every kind of the catalogue applied in Cleaning & Shaping fires, is answered with one
// of its faults, and violates no invariant.
#[test]
fn every_kind_fires_and_is_answered_in_cleaning_and_shaping() {
    for kind in KINDS {
        let r = injected_into_cleaning(kind);
        let i = r.injections.first().expect("one injection");
        assert!(i.fired, "{kind:?} did not fire");
        assert_eq!(i.state, Some(State::CleaningShaping), "{kind:?}");
        assert!(r.violations.is_empty(), "{kind:?}: {:#?}", r.violations);
        // The string glitch may stay below every check (2.5 mm on one string is not always a
        // 2 mm pose jump); it must not harm, which the monitor checked.
        if kind != FaultKind::StringGlitch {
            assert!(i.ticks_to_answer.is_some(), "{kind:?} not answered: {r:?}");
        }
    }
}

// F6, F10: the faults the table halts in the same tick are answered in the same tick.
#[test]
fn status_and_robot_faults_are_answered_in_the_same_tick() {
    for kind in [
        FaultKind::WrenchSaturated,
        FaultKind::WrenchFaultBit,
        FaultKind::RobotError,
        FaultKind::LinkLost,
    ] {
        let r = injected_into_cleaning(kind);
        let i = r.injections.first().expect("one injection");
        assert_eq!(i.ticks_to_answer, Some(0), "{kind:?}");
        assert_eq!(r.final_state, State::Halted, "{kind:?}");
    }
}

// The monitor can fail: a command in Halted (I2) and a tip beyond the working length (I4).
#[test]
fn the_monitor_flags_a_command_in_halted_and_an_overshoot() {
    let mut s = Surgery::new(SurgeryConfig::new(1)).expect("builds");
    for _ in 0..5 {
        s.step();
    }
    let mut v = *s.view().expect("a tick");
    let mut out = v.out.expect("stepped");
    out.state = State::Halted;
    out.joint_velocities_rad_s[2] = 0.01;
    v.out = Some(out);
    let mut m = Monitor::new(1, 0);
    m.observe(&v);
    assert_eq!(
        m.violations().first().map(|x| x.invariant),
        Some(Invariant::I2)
    );
    let mut v = *s.view().expect("a tick");
    v.tip_depth_mm = v.working_length_mm + 0.2;
    let mut out = v.out.expect("stepped");
    out.joint_velocities_rad_s[0] = 10.0; // beyond J1's 150 °/s
    v.out = Some(out);
    let mut m = Monitor::new(1, 0);
    m.observe(&v);
    let got: Vec<_> = m.violations().iter().map(|x| x.invariant).collect();
    assert_eq!(got, [Invariant::I4, Invariant::I1]);
    // I3: an S2 lateral force in Cleaning & Shaping that the controller does not halt on.
    let mut v = *s.view().expect("a tick");
    v.before = State::CleaningShaping;
    v.true_lateral_force_n = 4.5;
    let mut out = v.out.expect("stepped");
    out.state = State::CleaningShaping;
    out.faults = endoctl::Faults::NONE;
    out.telemetry.hold = false;
    v.out = Some(out);
    let mut m = Monitor::new(1, 0);
    m.observe(&v);
    assert_eq!(
        m.violations().first().map(|x| x.invariant),
        Some(Invariant::I3)
    );
    // The kinds' answers name real faults of the table.
    assert!(FaultKind::TorqueSpike.answers().contains(&Fault::F7));
}

// F8, regression (docs/campaign.md, Findings 1): run 16 of the seed-1 campaign halted on
// PatientSpeed at 56.2 s with the 50 ms speed window, before its only fault (a clock jump in a
// later Reverse) had fired: the true patient speed peaks at 2.24 mm/s (Table VI motion) and the
// estimate's noise from the strings crossed 2.5 mm/s. With the 80 ms window it runs on, the
// clock jump holds one tick (F9) and the procedure succeeds.
#[test]
fn a_clean_run_is_not_halted_by_estimate_noise() {
    let r = campaign::run(1, 16).expect("builds");
    assert!(r.violations.is_empty(), "{:#?}", r.violations);
    assert!(r.success, "{r:?}");
    assert_eq!((r.final_state, r.reason), (State::Idle, None));
}

// F3/F4, not F8, regression (issue 14 gap a; docs/campaign.md, Findings 2): run 162 of the
// seed-1 campaign glitches one string for one sample in Cleaning & Shaping at 2.194 s; it used to
// halt on PatientSpeed a few ticks later. The tracker's rate check refuses the sample (F3) and
// the procedure goes on.
#[test]
fn a_string_glitch_is_not_patient_motion() {
    let r = campaign::run(1, 162).expect("builds");
    assert!(r.violations.is_empty(), "{:#?}", r.violations);
    assert_ne!(
        r.reason,
        Some(endoctl::workflow::Reason::PatientSpeed),
        "{r:?}"
    );
    let glitch = r
        .injections
        .iter()
        .find(|i| i.injection.kind == FaultKind::StringGlitch)
        .expect("run 162 draws a string glitch");
    assert!(
        glitch.fired && glitch.ticks_to_answer.is_some(),
        "{glitch:?}"
    );
}
