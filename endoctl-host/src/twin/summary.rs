//! The twin's end-of-run summary (`endoctl-host twin --json` prints it as one object).

use serde::Serialize;

use super::answer::FaultAnswer;
use crate::board::BoardStats;
use crate::ft::FtStats;
use crate::robot::RobotStats;
use crate::runtime::LatenessReport;
use crate::station::StationStats;
use crate::telemetry::TransitionRecord;

/// One file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinFile {
    /// Name.
    pub file: String,
    /// The workflow reached the working length with it.
    pub reached_working_length: bool,
    /// Reverse episodes.
    pub reverses: u32,
    /// From Start to the file back in Idle (or the end), s.
    pub duration_s: f64,
    /// Deepest true tip depth (the plant's truth), mm.
    pub max_tip_depth_mm: f64,
    /// Deepest depth the controller measured (PTM), mm.
    pub max_depth_measured_mm: f64,
}

/// The injected fault and the station's answer (module docs of [`answer`](super::answer)).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinFault {
    /// The kind (`robot-disconnect`, …).
    pub kind: String,
    /// When it was injected, s since the loop started.
    pub injected_at_s: f64,
    /// The first Hold or entry into Halted/Troubleshooting after it, s.
    pub answered_at_s: Option<f64>,
    /// The workflow state of that answer.
    pub state: Option<String>,
    /// The reason of the first entry into Halted or Troubleshooting after the fault.
    pub reason: Option<String>,
    /// When the station entered Halted or Troubleshooting, s.
    pub halted_at_s: Option<f64>,
    /// The station's robot link saw the fault (F10), s.
    pub robot_fault_at_s: Option<f64>,
    /// Hold ticks after the fault.
    pub holds: u64,
    /// Runs of consecutive Hold ticks after the fault.
    pub hold_episodes: u32,
    /// Ticks of the first of them.
    pub first_hold_ticks: u32,
    /// The station commanded the handpiece off on every tick from the halt to the Reset (or
    /// the end).
    pub rotation_off: Option<bool>,
    /// The board's motor was off on every world step from the halt to the Reset (or the end).
    pub motor_off: Option<bool>,
    /// Velocity commands the robot received between the answer and the Reset (robot faults):
    /// 0 means nothing was sent after the loss.
    pub robot_commands_after_answer: Option<u64>,
    /// The state on the screen when the twin sent Reset, after the link came back (robot
    /// faults).
    pub state_at_reset: Option<String>,
    /// When the Reset was sent, s.
    pub reset_at_s: Option<f64>,
    /// The first Idle after the Reset, s.
    pub idle_after_reset_s: Option<f64>,
}

impl TwinFault {
    /// From the answer and the world's robot command counts.
    pub fn new(
        a: &FaultAnswer,
        commands: (Option<u64>, Option<u64>),
        motor_off: Option<bool>,
    ) -> Self {
        let name = |s: Option<endoctl::workflow::State>| s.map(|s| format!("{s:?}"));
        Self {
            kind: a.spec.kind.name().to_string(),
            injected_at_s: a.injected_at_s,
            answered_at_s: a.answered_at_s,
            state: name(a.state),
            reason: a.reason.map(|r| format!("{r:?}")),
            halted_at_s: a.halted_at_s,
            robot_fault_at_s: a.robot_fault_at_s,
            holds: a.holds,
            hold_episodes: a.hold_episodes,
            first_hold_ticks: a.first_hold_ticks,
            rotation_off: a.rotation_off,
            motor_off,
            robot_commands_after_answer: match commands {
                (Some(at), Some(before)) => Some(before.saturating_sub(at)),
                _ => None,
            },
            state_at_reset: name(a.state_at_reset),
            reset_at_s: a.reset_sent_at_s,
            idle_after_reset_s: a.idle_after_reset_s,
        }
    }
}

/// The control loop's timing.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinLoop {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that started past the next deadline.
    pub overruns: u64,
    /// Deadlines left without a tick.
    pub missed: u64,
    /// Median lateness, µs.
    pub lateness_p50_us: u64,
    /// 99th percentile, µs.
    pub lateness_p99_us: u64,
    /// Largest, µs.
    pub lateness_max_us: u64,
    /// Real-time scheduling and memory locking, as granted or refused.
    pub realtime: String,
}

impl TwinLoop {
    /// From the loop's report.
    pub fn new(r: &LatenessReport, realtime: String) -> Self {
        Self {
            ticks: r.ticks,
            overruns: r.overruns,
            missed: r.missed,
            lateness_p50_us: r.p50_us,
            lateness_p99_us: r.p99_us,
            lateness_max_us: r.max_us,
            realtime,
        }
    }
}

/// One link.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinLink {
    /// The device's address.
    pub address: String,
    /// The protocol.
    pub protocol: &'static str,
}

/// The three links.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinTransport {
    /// The Meca500 simulator.
    pub robot: TwinLink,
    /// The Net F/T simulator.
    pub ft: TwinLink,
    /// The PTM acquisition board simulator.
    pub board: TwinLink,
}

/// The devices' counters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TwinCounters {
    /// The station's tick.
    pub station: StationStats,
    /// The robot link.
    pub robot: RobotStats,
    /// The F/T source.
    pub ft: FtStats,
    /// The board link.
    pub board: BoardStats,
    /// Statuses the hub's subscribers lost.
    pub statuses_lost: u64,
    /// World steps.
    pub world_steps: u64,
    /// World steps that started more than a step late.
    pub world_late_steps: u64,
}

/// The summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwinSummary {
    /// Every file reached the working length, the run ended in Idle with no halt or
    /// troubleshooting, the true contact stayed within S2 (3.9 N, 12 mN·m), and the script
    /// finished.
    pub success: bool,
    /// Seed of the plant.
    pub seed: u64,
    /// The controller variant that ran: `"c"` (the paper's hybrid) or `"d"` (the default,
    /// docs/feedforward.md); `"a"`, `"b"` if the station file names them.
    pub variant: String,
    /// Per file started.
    pub files: Vec<TwinFile>,
    /// The working length, mm.
    pub working_length_mm: f64,
    /// The final workflow state.
    pub final_state: String,
    /// The injected fault, or null.
    pub fault: Option<TwinFault>,
    /// Timing of the control loop.
    #[serde(rename = "loop")]
    pub loop_: TwinLoop,
    /// The links.
    pub transport: TwinTransport,
    /// Largest true lateral force in the automated states, N.
    pub max_lateral_force_n: f64,
    /// Largest true |τ_z| in the automated states, mN·m.
    pub max_axial_torque_mnm: f64,
    /// Hold ticks.
    pub holds: u64,
    /// The first runs of consecutive Hold ticks: [start, s; ticks].
    pub hold_episodes: Vec<(f64, u32)>,
    /// Every state change.
    pub transitions: Vec<TransitionRecord>,
    /// Counters.
    pub counters: TwinCounters,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// The recording (`--record`): ticks written, records dropped, bytes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<endoctl::host::record::RecorderReport>,
}
