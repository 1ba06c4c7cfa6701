//! The twin's physical world on its own thread, stepped in real time every
//! [`WORLD_STEP_US`]: the plant of the closed-loop simulation (patient, canal, PTM strings, F/T
//! sensor, handpiece motor; `endoctl::host::sim::plant`) with the arm's joints read from the
//! Meca500 protocol simulator, the strings sent as board datagrams, the wrench as Net F/T
//! records, the motor driven by the board's commands, and the scripted dentist
//! (`endoctl::host::sim::dentist`) watching the station's status and pressing its buttons
//! through the same command channel as the terminal. It also fires the `--fault` and keeps the
//! truth the station cannot see (true tip depth, true contact forces).
//!
//! One step: read the arm's joints → the truth at now → the dentist's hand → the sensors'
//! readings → publish them (Net F/T record, board sample) → take the board's commands → the
//! motor and the canal advance by the real elapsed time → the statuses that arrived → the
//! dentist's button.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant as StdInstant};

use endoctl::board::BoardStatus;
use endoctl::host::meca500_sim::{Injection, SimHandle};
use endoctl::host::rng::Noise;
use endoctl::host::sim::dentist::{Dentist, DentistConfig};
use endoctl::host::sim::plant::Plant;
use endoctl::workflow::{Direction, Event, State};

use super::answer::FaultAnswer;
use super::board_server::BoardServer;
use super::fault::{FaultKind, FaultSpec};
use super::netft_server::NetFtServer;
use crate::operator::{Command, CommandSender};
use crate::station::Status;

/// The world's step, µs (1 kHz: twice the control rate, so that every control tick finds a
/// string sample and an F/T record newer than the last one).
pub const WORLD_STEP_US: u64 = 1_000;

/// The S2 limits of a success (docs/system.md): lateral force, N, and axial torque, N·mm.
pub const S2_LATERAL_N: f64 = 3.9;
/// See [`S2_LATERAL_N`].
pub const S2_TORQUE_NMM: f64 = 12.0;

/// The string-s1 offset of the `ptm-glitch` fault, mm.
pub const GLITCH_MM: f64 = 1.5;

/// How long the `ptm-glitch` lasts, µs: one control period, so that the station, which takes
/// the newest of the board's 1 kHz samples each 2 ms tick, sees one glitched sample (or two on
/// consecutive ticks when its tick falls between the two), never none.
pub const GLITCH_US: u64 = 2_000;

/// What the world saw, for the summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldReport {
    /// Deepest true tip depth per file index, mm.
    pub max_tip_depth_mm: Vec<f64>,
    /// Largest true lateral force during the automated states, N.
    pub max_lateral_force_n: f64,
    /// Largest true |τ_z| during the automated states, N·mm.
    pub max_axial_torque_nmm: f64,
    /// When the fault fired, s since the world started.
    pub fault_fired_s: Option<f64>,
    /// The robot's velocity commands received by the simulator when the fault was answered
    /// (the first Halted status after it) and at the end of the run.
    pub robot_commands_at_answer: Option<u64>,
    /// See [`robot_commands_at_answer`](Self::robot_commands_at_answer).
    pub robot_commands_before_reset: Option<u64>,
    /// The station's answer to the fault, from its statuses.
    pub answer: Option<FaultAnswer>,
    /// The board's motor was off on every step from the answer's Halted until the Reset.
    pub motor_off_after_halt: Option<bool>,
    /// World steps run.
    pub steps: u64,
    /// Steps that started more than one step late.
    pub late_steps: u64,
    /// Wall time, s.
    pub wall_s: f64,
    /// The dentist finished the script.
    pub script_done: bool,
}

/// Everything the world thread owns.
pub struct World {
    /// The plant.
    pub plant: Plant,
    /// Its noise.
    pub noise: Noise,
    /// The dentist.
    pub dentist: Dentist,
    /// The Meca500 simulator.
    pub robot: Arc<SimHandle>,
    /// The board.
    pub board: BoardServer,
    /// The Net F/T.
    pub netft: NetFtServer,
    /// The station's command channel (`None` until the station is up: handed over through
    /// the `commands` receiver of [`World::run`]).
    pub commands: Option<CommandSender>,
    /// The station's statuses (a hub subscription).
    pub statuses: Receiver<Status>,
    /// The fault to inject.
    pub fault: Option<FaultSpec>,
    /// The run ends at this time, s, whatever the script.
    pub max_time_s: f64,
    /// The common origin of the world's and the station's clocks.
    pub epoch: StdInstant,
}

impl core::fmt::Debug for World {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("World")
            .field("fault", &self.fault)
            .finish_non_exhaustive()
    }
}

/// The script a robot fault adds after the answer: wait for the link, check the state is still
/// Halted, then Reset.
#[derive(Clone, Copy, Debug, PartialEq)]
enum AfterFault {
    None,
    /// Halted at `since_s`; waiting for the robot link to come back.
    WaitLink {
        since_s: f64,
    },
    /// Reset sent at `sent_s`; waiting for Idle.
    WaitIdle {
        sent_s: f64,
    },
    Over,
}

fn command_of(event: Event) -> Option<Command> {
    Some(match event {
        Event::PtmConnected => Command::PtmConnected,
        Event::Register => Command::Register,
        Event::Start => Command::Start,
        Event::FileExchange { resume } => Command::FileExchange { resume },
        Event::Stop => Command::Stop,
        Event::Reset => Command::Reset,
        Event::FlushRequest => Command::Flush,
        _ => return None,
    })
}

impl World {
    /// A dentist for the twin: asynchronous (its Start is answered through the status a few
    /// ticks later; taken as refused after 0.5 s without an automated state).
    pub fn dentist(files: usize, exchange_s: f64) -> Dentist {
        let mut c = DentistConfig::new(files, exchange_s);
        c.answer_timeout_s = Some(0.5);
        Dentist::new(c)
    }

    /// Runs until the script is over (plus the robot-fault epilogue), `max_time_s`, or `stop`.
    /// The station's command sender arrives on `commands` once it is up (the world must run
    /// before, so that the sensors deliver while the station primes).
    pub fn run(
        &mut self,
        stop: &AtomicBool,
        commands: &std::sync::mpsc::Receiver<CommandSender>,
    ) -> WorldReport {
        let mut report = WorldReport::default();
        let start = self.epoch;
        let mut last_t = 0.0;
        let mut state = State::Idle;
        let mut robot_link_up = true;
        let mut glitch_from: Option<u64> = None;
        let mut fired = false;
        let mut answered = false;
        let mut reset_sent = false;
        let mut after = AfterFault::None;
        let mut k: u64 = 0;
        loop {
            // Absolute deadlines: step k starts at k × WORLD_STEP_US.
            let deadline = start + Duration::from_micros(k * WORLD_STEP_US);
            let now = StdInstant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            } else if now - deadline > Duration::from_micros(WORLD_STEP_US) {
                report.late_steps += 1;
            }
            k += 1;
            let now_us = start.elapsed().as_micros() as u64;
            let t = now_us as f64 * 1e-6;
            if stop.load(Ordering::Acquire) || t >= self.max_time_s {
                break;
            }
            if self.commands.is_none() {
                self.commands = commands.try_recv().ok();
            }
            // The fault (only once the station runs).
            if let Some(f) = self.fault
                && self.commands.is_some()
                && !fired
                && t >= f.at_s
            {
                fired = true;
                report.fault_fired_s = Some(t);
                report.answer = Some(FaultAnswer::new(f, t));
                tracing::warn!(kind = %f.kind, t_s = t, "twin: injecting");
                match f.kind {
                    FaultKind::RobotDisconnect => self.robot.inject(Injection::DropConnection),
                    FaultKind::RobotError => self.robot.inject(Injection::MotionError),
                    FaultKind::FtStall => self.netft.set_silent(true),
                    FaultKind::PtmLoss => self.board.set_silent(true),
                    FaultKind::PtmGlitch => glitch_from = Some(now_us),
                }
            }
            // The arm, the truth, the hand, the sensors.
            let (q_deg, robot_commands) = self.robot.joints_deg();
            let q = q_deg.map(f64::to_radians);
            let truth = self.plant.truth(t, &q);
            let hand = self.dentist.hand(&truth.file_in_canal);
            let readings = self.plant.sense(truth, hand, &mut self.noise);
            self.netft.poll();
            self.netft.publish(&readings.raw, readings.saturated);
            let mut strings = readings.strings;
            if let Some(from) = glitch_from
                && now_us < from + GLITCH_US
            {
                strings[0] += GLITCH_MM;
            }
            if let Err(e) = self.board.send_sample(now_us, &strings, BoardStatus::OK) {
                tracing::warn!(%e, "twin board: sample not sent");
            }
            // The motor.
            self.board.recv_commands(now_us);
            let motor = self.board.motor(now_us);
            let target = match (motor.enabled, motor.direction) {
                (false, _) => 0.0,
                (true, Direction::Forward) => f64::from(motor.rpm),
                (true, Direction::Reverse) => -f64::from(motor.rpm),
            };
            self.plant.advance(t - last_t, target);
            last_t = t;
            // Truth bookkeeping.
            let file = self.dentist.file();
            if report.max_tip_depth_mm.len() <= file {
                report.max_tip_depth_mm.resize(file + 1, 0.0);
            }
            if let Some(d) = report.max_tip_depth_mm.get_mut(file) {
                *d = d.max(truth.contact.tip_depth_mm);
            }
            if state.is_automated() {
                report.max_lateral_force_n = report
                    .max_lateral_force_n
                    .max(truth.contact.lateral_force_n);
                report.max_axial_torque_nmm = report
                    .max_axial_torque_nmm
                    .max(truth.contact.wrench.torque.z.abs());
            }
            // What the screen shows.
            for s in self.statuses.try_iter().take(64) {
                state = s.state;
                robot_link_up = !s.robot_fault;
                if let Some(a) = report.answer.as_mut() {
                    a.observe(&s, s.t_us as f64 * 1e-6);
                }
                if fired && !answered && s.state == State::Halted {
                    answered = true;
                    report.robot_commands_at_answer = Some(robot_commands);
                }
            }
            if answered && !reset_sent {
                let off = !motor.enabled && motor.rpm == 0;
                report.motor_off_after_halt =
                    Some(report.motor_off_after_halt.unwrap_or(true) && off);
            }
            let outcome = self.dentist.observe(t, state);
            if let Some(i) = outcome.next_file {
                self.plant.set_file(i);
            }
            if let Some(sender) = &self.commands
                && let Some(e) = self.dentist.event(t, &truth.contact, &truth.file_in_canal)
                && let Some(c) = command_of(e)
                && let Err(err) = sender.send(c)
            {
                tracing::warn!(%err, "twin dentist: command not sent");
                self.dentist.resend(e);
            }
            // The robot-fault epilogue: the link comes back, the state stays Halted, Reset.
            let robot_fault = self.fault.is_some_and(|f| f.kind.is_robot());
            after = match after {
                AfterFault::None if robot_fault && answered => AfterFault::WaitLink { since_s: t },
                AfterFault::WaitLink { since_s } => {
                    // `robot_fault` in the status clears only after the Reset; the link's
                    // return is seen by the simulator's sessions. Give it at least 1 s.
                    if t - since_s >= 1.0 && self.robot.control_connected() {
                        report.robot_commands_before_reset = Some(robot_commands);
                        if let Some(a) = report.answer.as_mut() {
                            a.reset_sent(t, state);
                        }
                        reset_sent = true;
                        if let Some(sender) = &self.commands {
                            let _ = sender.send(Command::Reset);
                        }
                        AfterFault::WaitIdle { sent_s: t }
                    } else if t - since_s >= 10.0 {
                        AfterFault::Over
                    } else {
                        AfterFault::WaitLink { since_s }
                    }
                }
                AfterFault::WaitIdle { sent_s } => {
                    if (state == State::Idle && robot_link_up) || t - sent_s >= 10.0 {
                        AfterFault::Over
                    } else {
                        AfterFault::WaitIdle { sent_s }
                    }
                }
                other => other,
            };
            let epilogue_done = !robot_fault || !answered || after == AfterFault::Over;
            if self.dentist.done() && epilogue_done {
                report.script_done = true;
                break;
            }
        }
        report.steps = k;
        report.wall_s = start.elapsed().as_secs_f64();
        report
    }
}
