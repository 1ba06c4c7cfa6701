//! The whole procedure through `Controller::step` in closed loop with a small canal plant:
//! register, insert, clean with torque spikes that cause Reverse, a force step, the working
//! length, disengage back to Idle. Asserts the state sequence, the reasons and the timings.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;
use common::rig::*;

use endoctl::workflow::{Direction, Reason, State};

const WL: f64 = 6.0;
const DT: f64 = TICK_US as f64 * 1e-6;

/// A canal along the file axis: dentin ahead of the file at depth `front`, a linear contact
/// stiffness, removal proportional to the push while the file cuts (forward rotation), and two
/// depths where the file binds until it has been reversed for 0.3 s.
struct Canal {
    front_mm: f64,
    stiffness_n_mm: f64,
    removal_mm_s_n: f64,
    bind_at_mm: [f64; 2],
    binds: usize,
    binding: bool,
    reversed_s: f64,
}

impl Canal {
    fn new() -> Self {
        Self {
            front_mm: 0.5,
            stiffness_n_mm: 1.0,
            removal_mm_s_n: 0.4,
            bind_at_mm: [1.0, 1.8],
            binds: 0,
            binding: false,
            reversed_s: 0.0,
        }
    }

    /// Axial force on the file (N, f_z < 0 = the canal pushes back) and torque (N·mm) at true
    /// depth `d`, then advances the plant by one tick with the handpiece command.
    fn step(&mut self, d: f64, rotating: Option<Direction>) -> (f64, f64) {
        let push = (self.stiffness_n_mm * (d - self.front_mm)).max(0.0);
        let fz = -push;
        let tz = match rotating {
            Some(Direction::Forward) if self.binding => -9.0,
            Some(Direction::Forward) => -2.0 * push,
            Some(Direction::Reverse) => 1.0,
            None => 0.0,
        };
        match rotating {
            Some(Direction::Forward) => {
                self.front_mm += self.removal_mm_s_n * push * DT;
                if let Some(b) = self.bind_at_mm.get(self.binds)
                    && d >= *b
                {
                    self.binding = true;
                    self.binds += 1;
                }
            }
            Some(Direction::Reverse) => {
                self.reversed_s += DT;
                if self.reversed_s >= 0.3 {
                    self.binding = false;
                }
            }
            None => {}
        }
        if !matches!(rotating, Some(Direction::Reverse)) {
            self.reversed_s = 0.0;
        }
        (fz, tz)
    }
}

#[test]
fn register_insert_clean_reverse_working_length_disengage_idle() {
    let mut r = Rig::new(WL);
    r.start();
    let p_d = *r.c.tracker().registered_pose().unwrap();
    let mut canal = Canal::new();
    let mut states = vec![(r.t, State::Insertion)];
    let mut setpoints = vec![];
    let mut max_lateral: f64 = 0.0;
    let mut max_torque: f64 = 0.0;
    let mut entry_depth = 0.0;
    for _ in 0..40_000 {
        let (depth, _) = r.c.depth_and_alignment(&r.true_pose(), &p_d);
        let hp = r.c.workflow().state();
        let rotating = match hp {
            State::CleaningShaping => Some(Direction::Forward),
            State::Reverse | State::Disengage => Some(Direction::Reverse),
            _ => None,
        };
        let (fz, tz) = canal.step(depth, rotating);
        r.force.z = fz;
        r.torque_z = tz;
        let t = r.step();
        max_lateral = max_lateral.max(t.telemetry.wrench.force.xy().norm());
        max_torque = max_torque.max(t.telemetry.wrench.torque.z.abs());
        // Only the working-length flag (F12 on the Disengage tick) may appear.
        let mut allowed = endoctl::Faults::NONE;
        if t.state == State::Disengage && t.telemetry.depth_mm >= WL {
            allowed = t.faults;
        }
        assert_eq!(t.faults, allowed, "{t:?}");
        // Insertion never continues at or past the working length.
        if matches!(t.state, State::Insertion | State::CleaningShaping) {
            assert!(t.telemetry.depth_mm < WL, "{t:?}");
        }
        // The handpiece per state.
        match t.state {
            State::Insertion | State::Idle => assert!(!t.handpiece.enabled),
            State::CleaningShaping => {
                assert!(t.handpiece.enabled && t.handpiece.direction == Direction::Forward);
                assert_eq!(t.handpiece.rpm, 150.0);
            }
            State::Reverse | State::Disengage => {
                assert!(t.handpiece.enabled && t.handpiece.direction == Direction::Reverse);
                assert_eq!(t.handpiece.rpm, 250.0);
            }
            s => panic!("unexpected {s:?}: {t:?}"),
        }
        if states.last().unwrap().1 != t.state {
            states.push((r.t, t.state));
            entry_depth = t.telemetry.depth_mm;
        }
        // A change of desired wrench never snaps the target back: in Cleaning & Shaping the
        // file does not back out from where it entered the state.
        if t.state == State::CleaningShaping {
            assert!(
                t.telemetry.depth_mm > entry_depth - 0.05,
                "{t:?} {entry_depth}"
            );
        }
        if t.state == State::CleaningShaping {
            let f = -t.telemetry.force_setpoint.force.z;
            if setpoints.last().is_none_or(|(_, last)| *last != f) {
                setpoints.push((r.t, f));
            }
        }
        if t.state == State::Idle {
            break;
        }
    }
    let seq: Vec<State> = states.iter().map(|s| s.1).collect();
    use State::*;
    assert_eq!(
        seq,
        [
            Insertion,
            CleaningShaping,
            Reverse,
            CleaningShaping,
            Reverse,
            CleaningShaping,
            Disengage,
            Idle
        ],
        "{states:?}"
    );
    let reasons: Vec<Reason> = r.c.workflow().audit().map(|t| t.reason).collect();
    assert_eq!(
        reasons,
        [
            Reason::Start,
            Reason::InsertionForceReached,
            Reason::TorqueThreshold,
            Reason::ReverseDone,
            Reason::TorqueThreshold,
            Reason::ReverseDone,
            Reason::WorkingLength,
            Reason::Withdrawn
        ]
    );
    // Every state change is in the audit ring, at the tick it happened.
    let audit: Vec<(u64, State)> =
        r.c.workflow()
            .audit()
            .map(|t| (t.at.as_micros(), t.to))
            .collect();
    assert_eq!(audit, states);
    // Each Reverse lasts the configured 1 s (to the tick).
    for k in [2, 4] {
        assert_eq!(states[k + 1].0 - states[k].0, 1_000_000, "{states:?}");
    }
    // The force steps 0.4 → 0.6 N 15 s after the last entry into Cleaning & Shaping (the
    // torque stayed within the threshold since); no earlier step (the reverses restart the
    // 15 s), and no 0.8 N step before the working length.
    assert_eq!(setpoints.len(), 2, "{setpoints:?}");
    assert!((setpoints[0].1 - 0.4).abs() < 1e-12 && (setpoints[1].1 - 0.6).abs() < 1e-12);
    assert_eq!(
        setpoints[1].0 - states[5].0,
        15_000_000,
        "{setpoints:?} {states:?}"
    );
    // The procedure reached the working length and came back out.
    let t_total = (states[7].0 - states[0].0) as f64 * 1e-6;
    assert!((20.0..60.0).contains(&t_total), "{t_total} s");
    assert!(r.c.workflow().max_depth_mm() >= WL);
    // The wrench stayed inside S2 and the canal was cut to the working length.
    assert!(
        max_lateral < 0.1 && max_torque < 12.0,
        "{max_lateral} {max_torque}"
    );
    assert!(canal.front_mm > WL - 1.0, "{}", canal.front_mm);
    // In Idle (HRC, no hand on the handpiece) the robot comes to rest.
    let mut last = r.step();
    for _ in 0..200 {
        last = r.step();
    }
    assert_eq!(last.state, State::Idle);
    assert!(
        last.joint_velocities_rad_s.iter().all(|v| v.abs() < 1e-6),
        "{last:?}"
    );
}
