//! Seeded, short runs of the whole procedure (`endoctl::host::sim::surgery`): the real controller
//! against the simulated arm, patient, sensors and canal.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::host::sim::canal::PROTAPER;
use endoctl::host::sim::patient::Jerk;
use endoctl::host::sim::sensors::Slack;
use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
use endoctl::nalgebra::Vector3;
use endoctl::workflow::{Reason, State};

/// One S1 file to a 9 mm working length (about 19 simulated seconds).
fn short(seed: u64) -> SurgeryConfig {
    let mut c = SurgeryConfig::new(seed);
    c.files = vec![PROTAPER[0]];
    c.working_length_mm = 9.0;
    c.max_time_s = 40.0;
    c
}

#[test]
fn the_procedure_reaches_working_length_without_an_s2_violation() {
    let mut sim = Surgery::new(short(3)).unwrap();
    let s = sim.run(1e9, |_| {});
    assert!(s.success, "{s:#?}");
    assert_eq!(s.final_state, State::Idle);
    let f = &s.files[0];
    assert!(f.reached_working_length && f.file == "S1");
    // The true tip went within half a millimetre of the working length, not through the apex.
    assert!(
        f.max_tip_depth_mm > 8.5 && f.max_tip_depth_mm < 9.5,
        "{}",
        f.max_tip_depth_mm
    );
    assert!(
        s.max_lateral_force_n < 3.9 && s.max_axial_torque_mnm < 12.0,
        "{s:#?}"
    );
    assert!(s.max_alignment_error_mm < 1.5);
    // The canal was shaped: more volume, same length.
    assert!(s.volume_after_mm3 > s.volume_before_mm3 * 1.01, "{s:#?}");
    assert_eq!(s.length_after_mm, s.length_before_mm);
    // Idle → Insertion → Cleaning & Shaping → … → Disengage (working length) → Idle (withdrawn).
    let reasons: Vec<Reason> = sim.audit().iter().map(|a| a.reason).collect();
    assert_eq!(reasons.first(), Some(&Reason::Start));
    assert!(reasons.contains(&Reason::InsertionForceReached));
    assert!(reasons.contains(&Reason::WorkingLength));
    assert_eq!(reasons.last(), Some(&Reason::Withdrawn));
    assert!(!sim.audit().iter().any(|a| a.to == State::Halted));
}

#[test]
fn a_jerk_faster_than_2_5_mm_s_halts_with_the_file_stopped() {
    let mut c = short(4);
    c.working_length_mm = 9.5;
    // 3 s in (the file is in the canal), 4 mm sideways at 10.5 mm/s peak.
    let jerk = Jerk {
        at_s: 3.0,
        duration_s: 0.6,
        displacement_mm: Vector3::new(0.0, 4.0, 0.0),
    };
    assert!(jerk.peak_speed_mm_s() > 2.5);
    c.jerks.push(jerk);
    let mut sim = Surgery::new(c).unwrap();
    let s = sim.run(1e9, |_| {});
    assert_eq!(s.final_state, State::Halted, "{:?}", sim.audit());
    assert!(!s.success);
    let halt = sim.audit().iter().find(|a| a.to == State::Halted).unwrap();
    assert!(halt.t_s >= 3.0 && halt.t_s < 3.6, "{halt:?}");
    // F8: the jerk is seen as patient speed (the median of the 80 ms window speeds above
    // 2.5 mm/s) before the sideways motion loads the file beyond S2 or the alignment error
    // reaches 1.5 mm: PatientSpeed, not LateralForceLimit or TrackingError.
    assert_eq!(halt.reason, Reason::PatientSpeed, "{halt:?}");
    // One second later: the arm stands still and the file does not rotate.
    assert!(sim.arm().velocities().iter().all(|v| *v == 0.0));
    assert_eq!(sim.rpm(), 0.0);
    let last = sim.records().last().unwrap();
    assert_eq!(last.state, State::Halted);
}

#[test]
fn a_slack_string_ends_in_troubleshooting() {
    let mut c = short(5);
    c.working_length_mm = 9.5;
    c.slack = Some(Slack {
        string: 2,
        at_s: 3.0,
    });
    let mut sim = Surgery::new(c).unwrap();
    let s = sim.run(1e9, |_| {});
    assert_eq!(s.final_state, State::Troubleshooting, "{:?}", sim.audit());
    let t = sim
        .audit()
        .iter()
        .find(|a| a.to == State::Troubleshooting)
        .unwrap();
    assert!(t.t_s >= 3.0 && t.t_s < 3.1, "{t:?}");
    // F4: the slack string's samples are refused (ill-conditioned or jumping) and
    // `ptm_reject_limit` refusals in a row raise PtmFault before the workflow could see a
    // tracking loss.
    assert_eq!(t.reason, Reason::PtmFault, "{t:?}");
    // HRC: the handpiece is off.
    assert_eq!(sim.rpm(), 0.0);
}

#[test]
fn the_same_seed_gives_identical_telemetry() {
    let mut c = short(9);
    c.max_time_s = 2.0;
    let run = |c: &SurgeryConfig| {
        let mut sim = Surgery::new(c.clone()).unwrap();
        let s = sim.run(1e9, |_| {});
        (s, sim.records().to_vec(), sim.audit().to_vec())
    };
    let (a, b) = (run(&c), run(&c));
    assert_eq!(a, b);
    c.seed = 10;
    assert_ne!(a.1, run(&c).1);
}

// F11 against the simulated arm: a joint that seizes during Cleaning & Shaping.
#[test]
fn a_seized_joint_is_a_following_error_and_halts() {
    let mut c = short(6);
    c.working_length_mm = 9.5;
    c.arm.stall = Some((0, 1500)); // J1 seizes 3 s in
    let mut sim = Surgery::new(c).unwrap();
    let s = sim.run(1e9, |_| {});
    assert_eq!(s.final_state, State::Halted, "{:?}", sim.audit());
    let halt = sim.audit().iter().find(|a| a.to == State::Halted).unwrap();
    assert_eq!(halt.reason, Reason::FollowingError, "{halt:?}");
    assert!(halt.t_s > 3.0 && halt.t_s < 8.0, "{halt:?}");
    assert_eq!(sim.rpm(), 0.0);
}
