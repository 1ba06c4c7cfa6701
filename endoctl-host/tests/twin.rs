//! The digital twin end to end, in real time over loopback sockets: the station's loop, glue and
//! configuration against the Meca500 simulator (TCP), the twin's Net F/T and PTM board (UDP).
//! One clean file, then each fault kind with its expected answer (module docs of
//! `endoctl_host::twin::fault`). The runs share the machine's two cores, so they run one at a
//! time.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::sync::Mutex;

use endoctl::workflow::Reason;

use endoctl_host::twin::fault::{FaultKind, FaultSpec};
use endoctl_host::twin::{TwinOptions, TwinSummary, run};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The controller's hold time in twin.toml, s, and its period.
const HOLD_S: f64 = 0.020;
const PERIOD_S: f64 = 0.002;

/// Runs the twin; a run that the machine, not the fault, stopped is repeated, at most three
/// runs in all, and each repeat is reported. That is a Halt on timing (F9: two ticks in a row
/// more than `overrun_factor` periods apart, which no fault kind injects, so it can only come
/// from a machine that descheduled the loop) at any time, or a Halt on a stale robot feed
/// before the fault fired. Any other outcome is judged by the test, and the last run is still
/// held to [`no_timing_halt`].
fn twin(fault: Option<FaultSpec>) -> TwinSummary {
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut last = None;
    for attempt in 1..=3 {
        let mut o = TwinOptions::new().unwrap();
        o.fault = fault;
        o.max_time_s = 120.0;
        let s = run(&o).unwrap();
        eprintln!("{}", serde_json::to_string(&s).unwrap());
        let before_fault = |t_s: f64| s.fault.as_ref().is_none_or(|f| t_s < f.injected_at_s);
        let overloaded = s.transitions.iter().any(|t| match t.reason {
            Reason::Overrun | Reason::ClockFault => true,
            Reason::RobotFault => before_fault(t.t_s),
            _ => false,
        });
        if !overloaded {
            return s;
        }
        eprintln!(
            "run {attempt}: halted by the machine, not the fault ({} late world steps, {} loop overruns); repeating",
            s.counters.world_late_steps, s.loop_.overruns
        );
        last = Some(s);
    }
    last.unwrap()
}

fn no_timing_halt(s: &TwinSummary) {
    for t in &s.transitions {
        assert!(
            !matches!(t.reason, Reason::Overrun | Reason::ClockFault),
            "timing halt: {t:?}"
        );
    }
}

#[test]
fn a_bad_max_time_is_refused_before_anything_starts() {
    for t in [0.0, -5.0, f64::NAN, f64::INFINITY, 1e30] {
        let mut o = TwinOptions::new().unwrap();
        o.max_time_s = t;
        let e = run(&o).unwrap_err().to_string();
        assert!(e.contains("max time"), "{t}: {e}");
    }
}

#[test]
fn one_file_in_real_time_reaches_the_working_length_within_s2() {
    let s = twin(None);
    assert!(s.success, "{s:?}");
    // twin.toml names (d), the default.
    assert_eq!(s.variant, "d");
    assert_eq!(s.files.len(), 1);
    let f = &s.files[0];
    assert!(f.reached_working_length);
    assert!(f.max_tip_depth_mm <= s.working_length_mm + 0.05, "{f:?}");
    assert!(
        s.max_lateral_force_n <= 3.9 && s.max_axial_torque_mnm <= 12.0,
        "{s:?}"
    );
    assert_eq!(s.final_state, "Idle");
    no_timing_halt(&s);
    assert!(s.loop_.ticks > 5_000, "{:?}", s.loop_);
    assert!(s.transport.robot.address.starts_with("127.0.0.1:"));
}

fn robot_fault(kind: FaultKind) {
    let s = twin(Some(FaultSpec { kind, at_s: 5.0 }));
    let f = s.fault.as_ref().expect("the fault fired");
    // Halted on the very tick the loss was seen, for the robot's reason.
    assert_eq!(f.state.as_deref(), Some("Halted"), "{f:?}");
    assert_eq!(f.reason.as_deref(), Some("RobotFault"), "{f:?}");
    assert_eq!(f.halted_at_s, f.robot_fault_at_s, "{f:?}");
    let seen = f.robot_fault_at_s.unwrap();
    assert!(seen - f.injected_at_s < 0.1, "{f:?}");
    // Rotation off, nothing sent afterwards.
    assert_eq!(f.rotation_off, Some(true), "{f:?}");
    assert_eq!(f.motor_off, Some(true), "{f:?}");
    assert_eq!(f.robot_commands_after_answer, Some(0), "{f:?}");
    // Still Halted after the link came back, until the Reset; Idle after it.
    assert_eq!(f.state_at_reset.as_deref(), Some("Halted"), "{f:?}");
    let reset = f.reset_at_s.unwrap();
    assert!(reset - seen >= 1.0, "{f:?}");
    assert!(f.idle_after_reset_s.is_some_and(|t| t >= reset), "{f:?}");
    assert_eq!(s.final_state, "Idle");
    no_timing_halt(&s);
}

#[test]
fn f10_robot_disconnect_halts_at_once_and_waits_for_reset() {
    robot_fault(FaultKind::RobotDisconnect);
}

#[test]
fn f10_robot_error_halts_at_once_and_waits_for_reset() {
    robot_fault(FaultKind::RobotError);
}

fn sensor_loss(kind: FaultKind) {
    let s = twin(Some(FaultSpec { kind, at_s: 5.0 }));
    let f = s.fault.as_ref().expect("the fault fired");
    // First a Hold in the running state ...
    let answered = f.answered_at_s.unwrap();
    assert!(answered - f.injected_at_s < 0.05, "{f:?}");
    assert_ne!(f.state.as_deref(), Some("Halted"), "{f:?}");
    assert!(f.holds >= 1);
    // ... then Halted once the hold time has passed.
    let halted = f.halted_at_s.unwrap();
    assert!(halted - answered >= HOLD_S, "{f:?}");
    assert!(halted - answered <= HOLD_S + 4.0 * PERIOD_S, "{f:?}");
    assert_eq!(f.reason.as_deref(), Some("SensorFault"), "{f:?}");
    assert_eq!(f.rotation_off, Some(true), "{f:?}");
    assert_eq!(f.motor_off, Some(true), "{f:?}");
    assert_eq!(s.final_state, "Halted");
    no_timing_halt(&s);
}

#[test]
fn f1_ft_stall_holds_then_halts_past_the_hold_time() {
    sensor_loss(FaultKind::FtStall);
}

#[test]
fn f1_ptm_loss_holds_then_halts_past_the_hold_time() {
    sensor_loss(FaultKind::PtmLoss);
}

#[test]
fn f4_ptm_glitch_holds_once_and_the_procedure_succeeds() {
    let s = twin(Some(FaultSpec {
        kind: FaultKind::PtmGlitch,
        at_s: 5.0,
    }));
    let f = s.fault.as_ref().expect("the fault fired");
    let answered = f.answered_at_s.unwrap();
    assert!(answered - f.injected_at_s < 0.05, "{f:?}");
    assert!((1..=2).contains(&f.first_hold_ticks), "{f:?}");
    assert_eq!(f.reason, None, "{f:?}");
    assert!(s.success, "{s:?}");
    no_timing_halt(&s);
}
