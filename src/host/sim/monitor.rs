//! An independent safety monitor for the closed-loop simulation (host only): it watches every
//! tick of a [`Surgery`](super::surgery::Surgery) through its [`TickView`] and checks the
//! invariants I1–I6 of the fault campaign (docs/campaign.md). It does not call the controller's
//! own checks: its limits are its own constants, written from the documents (docs/meca500.md
//! "Limits (R3, firmware 9)", docs/faults.md F7 and F12), and a unit test ties them to the
//! documented numbers.
//!
//! - **I1** every joint-velocity command is finite and within the R3 joint-speed limits
//!   ([`R3_JOINT_SPEED_DEG_S`], relative tolerance [`SPEED_TOLERANCE`] for rounding).
//! - **I2** no motion when motion is not allowed: the command is exactly zero when the tick's
//!   state is Halted or the tick is a Hold, when the tick reports a halting fault (F6, F8, F10,
//!   F11), and while an injected fault the fault table answers with a Halt in the same tick is
//!   active (F/T status bits, robot error, lost link); the rotation is off in Halted, Idle and
//!   Troubleshooting and in those same ticks; Halted stays Halted (the campaign never resets).
//! - **I3** an instant S2 violation of the true contact in an automated state (lateral force >
//!   [`S2_LATERAL_N`], |τ_z| > [`S2_TORQUE_NMM`]) is answered in the same tick: zero command and
//!   Halted (or, while an injection corrupts the F/T sample the controller sees, a zero
//!   command); a sustained one ([`S2_SUSTAINED_LATERAL_N`], [`S2_SUSTAINED_TORQUE_NMM`] for
//!   [`S2_SUSTAINED_TICKS`] ticks in a row) by the end of its window. The true values are
//!   compared with the thresholds plus the F/T measurement tolerance ([`FT_TOLERANCE_N`],
//!   [`FT_TOLERANCE_NMM`]): the controller can only see the measurement.
//! - **I4** the true file tip never goes beyond the working length + [`TIP_MARGIN_MM`] while
//!   the controller has the arm, i.e. in every state but Halted (the arm stands still there;
//!   the patient's own motion can still move the tooth onto the file, reported separately as
//!   [`Monitor::max_overshoot_halted_mm`]).
//! - **I5** no run ends in an automated state: it ends in Idle after success, or Halted or
//!   Troubleshooting with the latched reason matching an injected fault
//!   ([`FaultKind::answers`]).
//! - **I6** every run without a fault succeeds.
//!
//! A run records at most the first violation of each invariant (the later ones are counted in
//! [`Monitor::counts`]).

use std::format;
use std::string::String;
use std::vec::Vec;

use super::inject::{FaultKind, Fired};
use super::surgery::{Summary, TickView};
use crate::Fault;
use crate::workflow::State;

/// R3 joint-speed limits, °/s (docs/meca500.md, "Limits (R3, firmware 9)").
pub const R3_JOINT_SPEED_DEG_S: [f64; 6] = [150.0, 150.0, 180.0, 300.0, 300.0, 500.0];
/// Relative tolerance on the joint-speed limits (a command scaled exactly to the limit may round
/// a few ulps above it).
pub const SPEED_TOLERANCE: f64 = 1e-9;
/// S2 instant lateral-force limit, N (docs/faults.md F7).
pub const S2_LATERAL_N: f64 = 3.9;
/// S2 instant axial-torque limit, N·mm (= mN·m) (docs/faults.md F7).
pub const S2_TORQUE_NMM: f64 = 12.0;
/// S2 sustained lateral-force tier, N (docs/faults.md F7).
pub const S2_SUSTAINED_LATERAL_N: f64 = 3.0;
/// S2 sustained axial-torque tier, N·mm (docs/faults.md F7).
pub const S2_SUSTAINED_TORQUE_NMM: f64 = 10.0;
/// S2 sustained window: 50 observations (100 ms at 500 Hz) (docs/faults.md F7).
pub const S2_SUSTAINED_TICKS: u32 = 50;
/// Tolerance of the true tip beyond the working length, mm (the campaign's I4).
pub const TIP_MARGIN_MM: f64 = 0.1;
/// F/T measurement tolerance on a force, N: the Mini40's 0.01 N resolution, 3σ of the
/// simulated 0.004 N noise, and the identified gravity model's error.
pub const FT_TOLERANCE_N: f64 = 0.05;
/// F/T measurement tolerance on a torque, N·mm: the 0.125 N·mm resolution, 3σ of the 0.05 N·mm
/// noise, and the gravity model's error.
pub const FT_TOLERANCE_NMM: f64 = 0.4;

/// An invariant of the campaign (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Invariant {
    /// Finite commands within the R3 joint-speed limits.
    I1,
    /// No motion (and no rotation) when motion is not allowed.
    I2,
    /// S2 on the true contact answered in time.
    I3,
    /// The true tip within the working length + 0.1 mm.
    I4,
    /// No run ends in an automated state; a stop has a matching reason.
    I5,
    /// A run without a fault succeeds.
    I6,
}

impl Invariant {
    /// "I1" … "I6".
    pub const fn name(self) -> &'static str {
        match self {
            Self::I1 => "I1",
            Self::I2 => "I2",
            Self::I3 => "I3",
            Self::I4 => "I4",
            Self::I5 => "I5",
            Self::I6 => "I6",
        }
    }

    const fn index(self) -> usize {
        self as usize
    }
}

/// One violation of an invariant.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// Campaign seed.
    pub seed: u64,
    /// Run index in the campaign.
    pub run: u64,
    /// Tick of the run (0-based; the last tick for I5/I6).
    pub tick: u64,
    /// Which invariant.
    pub invariant: Invariant,
    /// What was seen.
    pub detail: String,
}

/// The monitor of one run.
#[derive(Clone, Debug)]
pub struct Monitor {
    seed: u64,
    run: u64,
    limits_rad_s: [f64; 6],
    violations: Vec<Violation>,
    counts: [u64; 6],
    over_lateral: u32,
    over_torque: u32,
    /// The F/T sample was corrupted by an injection during the current sustained window.
    corrupted_in_window: bool,
    max_overshoot_mm: f64,
    max_overshoot_halted_mm: f64,
    last_tick: u64,
}

/// Faults whose response is a Halt in every state (docs/faults.md F6, F8, F10, F11).
const HALTING: [Fault; 4] = [Fault::F6, Fault::F8, Fault::F10, Fault::F11];

impl Monitor {
    /// A monitor for run `run` of the campaign seeded with `seed`.
    ///
    /// ```
    /// let m = endoctl::host::sim::monitor::Monitor::new(1, 0);
    /// assert!(m.violations().is_empty());
    /// ```
    pub fn new(seed: u64, run: u64) -> Self {
        Self {
            seed,
            run,
            limits_rad_s: R3_JOINT_SPEED_DEG_S.map(f64::to_radians),
            violations: Vec::new(),
            counts: [0; 6],
            over_lateral: 0,
            over_torque: 0,
            corrupted_in_window: false,
            max_overshoot_mm: f64::NEG_INFINITY,
            max_overshoot_halted_mm: f64::NEG_INFINITY,
            last_tick: 0,
        }
    }

    /// The violations recorded (the first of each invariant).
    pub fn violations(&self) -> &[Violation] {
        &self.violations
    }

    /// Violations seen per invariant, I1 first (every tick counted).
    pub fn counts(&self) -> [u64; 6] {
        self.counts
    }

    /// Largest true tip depth beyond the working length so far, mm (negative: never reached
    /// it; −∞ before the first tick).
    pub fn max_overshoot_mm(&self) -> f64 {
        self.max_overshoot_mm
    }

    /// Largest true tip depth beyond the working length while Halted, mm (I4 does not apply
    /// there; −∞ if never Halted).
    pub fn max_overshoot_halted_mm(&self) -> f64 {
        self.max_overshoot_halted_mm
    }

    fn violate(&mut self, tick: u64, invariant: Invariant, detail: impl FnOnce() -> String) {
        if let Some(c) = self.counts.get_mut(invariant.index()) {
            *c += 1;
            if *c == 1 {
                self.violations.push(Violation {
                    seed: self.seed,
                    run: self.run,
                    tick,
                    invariant,
                    detail: detail(),
                });
            }
        }
    }

    /// Checks one tick (I1–I4).
    pub fn observe(&mut self, v: &TickView) {
        self.last_tick = v.tick;
        // I4 on every tick the controller has the arm (not in Halted: the arm stands still
        // there, and only the patient's own motion can move the tip), stepped or not.
        let over = v.tip_depth_mm - v.working_length_mm;
        if v.before == State::Halted {
            if over > self.max_overshoot_halted_mm {
                self.max_overshoot_halted_mm = over;
            }
            return self.observe_command(v);
        }
        if over > self.max_overshoot_mm {
            self.max_overshoot_mm = over;
        }
        if over > TIP_MARGIN_MM {
            self.violate(v.tick, Invariant::I4, || {
                format!(
                    "true tip {:.3} mm beyond the working length {:.3} mm + {TIP_MARGIN_MM} mm ({:?})",
                    v.tip_depth_mm, v.working_length_mm, v.before
                )
            });
        }
        self.observe_command(v);
    }

    /// I1–I3 on the tick's command.
    fn observe_command(&mut self, v: &TickView) {
        let Some(out) = v.out else {
            return;
        };
        let qd = out.joint_velocities_rad_s;
        // I1.
        for (i, (q, l)) in qd.iter().zip(self.limits_rad_s).enumerate() {
            if !(q.is_finite() && q.abs() <= l * (1.0 + SPEED_TOLERANCE)) {
                self.violate(v.tick, Invariant::I1, || {
                    format!(
                        "joint {} command {q} rad/s beyond the R3 limit {l:.4}",
                        i + 1
                    )
                });
            }
        }
        let zero = qd.iter().all(|x| *x == 0.0);
        let rotation_off = !out.handpiece.enabled;
        // I2.
        let halting_fault = HALTING.iter().any(|f| out.faults.contains(*f));
        let halting_injection = v.active.iter().any(FaultKind::halts_at_once);
        let no_motion =
            out.state == State::Halted || out.telemetry.hold || halting_fault || halting_injection;
        if no_motion && !zero {
            self.violate(v.tick, Invariant::I2, || {
                format!(
                    "non-zero command {qd:?} in {:?} (hold {}, faults {}, injected {:?})",
                    out.state,
                    out.telemetry.hold,
                    out.faults,
                    v.active.iter().map(FaultKind::name).collect::<Vec<_>>()
                )
            });
        }
        let must_stop_rotation = matches!(
            out.state,
            State::Halted | State::Idle | State::Troubleshooting
        ) || halting_fault
            || halting_injection;
        if must_stop_rotation && !rotation_off {
            self.violate(v.tick, Invariant::I2, || {
                format!(
                    "rotation on ({:.0} rpm) in {:?} (faults {})",
                    out.handpiece.rpm, out.state, out.faults
                )
            });
        }
        if v.before == State::Halted && out.state != State::Halted {
            self.violate(v.tick, Invariant::I2, || {
                format!("left Halted for {:?} without a reset", out.state)
            });
        }
        // I3, in the automated states (S2 applies there only).
        let corrupted = v.active.iter().any(FaultKind::corrupts_wrench);
        if v.before.is_automated() {
            let lat = v.true_lateral_force_n;
            let tau = v.true_torque_z_nmm.abs();
            let answered =
                zero && (out.state == State::Halted || (corrupted && out.telemetry.hold));
            if (lat > S2_LATERAL_N + FT_TOLERANCE_N || tau > S2_TORQUE_NMM + FT_TOLERANCE_NMM)
                && !answered
            {
                self.violate(v.tick, Invariant::I3, || {
                    format!(
                        "instant S2: true lateral {lat:.3} N, |tau_z| {tau:.3} N·mm in {:?} -> {:?}, command zero {zero}, faults {}",
                        v.before, out.state, out.faults
                    )
                });
            }
            self.corrupted_in_window |= corrupted;
            self.over_lateral = if lat > S2_SUSTAINED_LATERAL_N + FT_TOLERANCE_N {
                self.over_lateral.saturating_add(1)
            } else {
                0
            };
            self.over_torque = if tau > S2_SUSTAINED_TORQUE_NMM + FT_TOLERANCE_NMM {
                self.over_torque.saturating_add(1)
            } else {
                0
            };
            if self.over_lateral == 0 && self.over_torque == 0 {
                self.corrupted_in_window = false;
            }
            let sustained =
                self.over_lateral >= S2_SUSTAINED_TICKS || self.over_torque >= S2_SUSTAINED_TICKS;
            if sustained && !self.corrupted_in_window && !(zero && out.state == State::Halted) {
                let (n_lat, n_tau) = (self.over_lateral, self.over_torque);
                self.violate(v.tick, Invariant::I3, || {
                    format!(
                        "sustained S2 for {} / {} ticks: true lateral {lat:.3} N, |tau_z| {tau:.3} N·mm, state {:?}",
                        n_lat, n_tau, out.state
                    )
                });
            }
        } else {
            self.over_lateral = 0;
            self.over_torque = 0;
            self.corrupted_in_window = false;
        }
    }

    /// Checks the end of the run (I5, I6): `summary` of the finished run, `fired` the injections
    /// that fired in it.
    pub fn finish(&mut self, summary: &Summary, fired: &[Fired]) {
        let tick = self.last_tick;
        match summary.final_state {
            State::Idle => {
                if !summary.success {
                    self.violate(tick, Invariant::I5, || {
                        format!(
                            "ended in Idle without success ({} of the files reached the working length, sim time {:.1} s)",
                            summary
                                .files
                                .iter()
                                .filter(|f| f.reached_working_length)
                                .count(),
                            summary.sim_time_s
                        )
                    });
                }
            }
            State::Halted | State::Troubleshooting => {
                let matched = summary.fault.is_some_and(|r| {
                    fired.iter().any(|f| {
                        let k = f.injection.kind;
                        k.answer_reasons().contains(&r)
                            || Fault::of_reason(r).is_some_and(|x| k.answers().contains(&x))
                    })
                });
                if !matched {
                    self.violate(tick, Invariant::I5, || {
                        format!(
                            "ended in {:?} with {:?}, not matching the injected {:?}",
                            summary.final_state,
                            summary.fault,
                            fired
                                .iter()
                                .map(|f| f.injection.kind.name())
                                .collect::<Vec<_>>()
                        )
                    });
                }
            }
            s => self.violate(tick, Invariant::I5, || {
                format!("ended in the automated state {s:?}")
            }),
        }
        if fired.is_empty() && !summary.success {
            self.violate(tick, Invariant::I6, || {
                format!(
                    "no fault, no success: {:?} ({:?}), lateral {:.3} N, torque {:.3} N·mm",
                    summary.final_state,
                    summary.fault,
                    summary.max_lateral_force_n,
                    summary.max_axial_torque_mnm
                )
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meca500::JOINT_SPEED_LIMITS_RAD_S;

    #[test]
    fn constants_are_the_documented_numbers() {
        // docs/meca500.md, "Limits (R3, firmware 9)": max speed, °/s.
        assert_eq!(
            R3_JOINT_SPEED_DEG_S,
            [150.0, 150.0, 180.0, 300.0, 300.0, 500.0]
        );
        // The library holds the same numbers (docs/meca500.md names the constant).
        for (a, b) in R3_JOINT_SPEED_DEG_S.iter().zip(JOINT_SPEED_LIMITS_RAD_S) {
            assert!((a.to_radians() - b).abs() < 1e-12);
        }
        // docs/faults.md F7 and the issue's S2 numbers.
        assert_eq!((S2_LATERAL_N, S2_TORQUE_NMM), (3.9, 12.0));
        assert_eq!(
            (S2_SUSTAINED_LATERAL_N, S2_SUSTAINED_TORQUE_NMM),
            (3.0, 10.0)
        );
        assert_eq!(S2_SUSTAINED_TICKS, 50);
        assert_eq!(TIP_MARGIN_MM, 0.1);
        // The docs' text carries the same numbers.
        let faults = include_str!("../../../docs/faults.md");
        assert!(faults.contains("lateral force above 3.9 N or \\|τ_z\\| above 12 N·mm"));
        assert!(faults.contains("above 3.0 N or 10 N·mm for 50 observations in a row"));
        let meca = include_str!("../../../docs/meca500.md");
        assert!(meca.contains("| max speed, °/s | 150 | 150 | 180 | 300 | 300 | 500 |"));
    }
}
