//! What a run did, as the station saw it (no plant truth): the state changes with their
//! reasons, one record per file, the holds.
//!
//! A file's record starts when the workflow leaves Idle for Insertion (the operator's Start)
//! and ends when it is back in Idle (withdrawn) or the run ends; Reverse episodes are the
//! entries into Reverse; the working length is reached when a transition gives
//! [`Reason::WorkingLength`]. The file's name is the station's file list at the index given by
//! the FileExchange commands seen so far.

use endoctl::workflow::{Reason, State};

use crate::operator::Command;
use crate::station::Status;

/// Hold episodes kept in [`RunSummary::hold_episodes`].
pub const MAX_HOLD_EPISODES: usize = 100;

/// One state change.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TransitionRecord {
    /// When, s on the station's clock.
    pub t_s: f64,
    /// From (Debug name).
    #[serde(serialize_with = "debug_str")]
    pub from: State,
    /// To.
    #[serde(serialize_with = "debug_str")]
    pub to: State,
    /// Why.
    #[serde(serialize_with = "debug_str")]
    pub reason: Reason,
}

fn debug_str<S: serde::Serializer, T: core::fmt::Debug>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{v:?}"))
}

/// One file.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FileRecord {
    /// The file's name from the station's file list (or `#i` beyond it).
    pub file: String,
    /// The workflow reached the working length with it.
    pub reached_working_length: bool,
    /// Reverse episodes.
    pub reverses: u32,
    /// From Start to the file back in Idle (or the end), s.
    pub duration_s: f64,
    /// Deepest insertion depth the controller measured (PTM), mm.
    pub max_depth_mm: f64,
    #[serde(skip)]
    started_s: f64,
    #[serde(skip)]
    open: bool,
}

/// The run so far.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// Statuses seen.
    pub statuses: u64,
    /// Ticks that were a Hold.
    pub holds: u64,
    /// The first [`MAX_HOLD_EPISODES`] runs of consecutive Hold ticks: (start, s; ticks).
    pub hold_episodes: Vec<(f64, u32)>,
    /// Every state change.
    pub transitions: Vec<TransitionRecord>,
    /// Every file started.
    pub files: Vec<FileRecord>,
    /// The last status.
    #[serde(skip)]
    pub last: Option<Status>,
    #[serde(skip)]
    names: Vec<String>,
    #[serde(skip)]
    exchanges: usize,
}

impl RunSummary {
    /// An empty summary for a station with these files.
    ///
    /// ```
    /// let s = endoctl_host::telemetry::RunSummary::new(vec!["S1".into()]);
    /// assert!(s.files.is_empty());
    /// ```
    pub fn new(file_names: Vec<String>) -> Self {
        Self {
            names: file_names,
            ..Self::default()
        }
    }

    /// A status time in seconds on the station's clock (its origin is the clock's, not the
    /// first status: the twin's world and fault times use the same origin).
    pub fn time_s(&self, t_us: u64) -> f64 {
        t_us as f64 * 1e-6
    }

    /// Takes one status.
    pub fn observe(&mut self, status: &Status) {
        let t_s = self.time_s(status.t_us);
        self.statuses += 1;
        let was_hold = self.last.is_some_and(|s| s.hold);
        if status.hold {
            self.holds += 1;
            if !was_hold {
                if self.hold_episodes.len() < MAX_HOLD_EPISODES {
                    self.hold_episodes.push((t_s, 1));
                }
            } else if let Some(e) = self.hold_episodes.last_mut() {
                e.1 = e.1.saturating_add(1);
            }
        }
        if let Some(Command::FileExchange { .. }) = status.command {
            self.exchanges += 1;
        }
        let before = self.last.map_or(State::Idle, |s| s.state);
        if let (Some(reason), true) = (status.reason, status.state != before) {
            self.transitions.push(TransitionRecord {
                t_s,
                from: before,
                to: status.state,
                reason,
            });
            if before == State::Idle && status.state == State::Insertion {
                let file = self
                    .names
                    .get(self.exchanges)
                    .cloned()
                    .unwrap_or_else(|| format!("#{}", self.exchanges));
                self.files.push(FileRecord {
                    file,
                    reached_working_length: false,
                    reverses: 0,
                    duration_s: 0.0,
                    max_depth_mm: 0.0,
                    started_s: t_s,
                    open: true,
                });
            }
            if let Some(f) = self.files.last_mut().filter(|f| f.open) {
                if status.state == State::Reverse {
                    f.reverses += 1;
                }
                if reason == Reason::WorkingLength {
                    f.reached_working_length = true;
                }
            }
        }
        if let Some(f) = self.files.last_mut().filter(|f| f.open) {
            f.duration_s = t_s - f.started_s;
            if status.state.is_automated() {
                f.max_depth_mm = f.max_depth_mm.max(status.depth_mm);
            }
            if status.state == State::Idle && before != State::Idle {
                f.open = false;
            }
        }
        self.last = Some(*status);
    }

    /// The workflow state of the last status (Idle before any).
    pub fn state(&self) -> State {
        self.last.map_or(State::Idle, |s| s.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::Faults;

    fn status(tick: u64, state: State, reason: Option<Reason>, command: Option<Command>) -> Status {
        Status {
            tick,
            t_us: 1_000_000 + tick * 2_000,
            lateness_us: 0,
            state,
            reason,
            faults: Faults::NONE,
            depth_mm: tick as f64 * 0.01,
            alignment_mm: 0.0,
            setpoint_z_n: 0.0,
            force_z_n: 0.0,
            lateral_force_n: 0.0,
            torque_z_nmm: 0.0,
            patient_speed_mm_s: 0.0,
            rpm: 0.0,
            hold: false,
            robot_fault: false,
            command,
            strokes_mm: [0.0; 6],
        }
    }

    #[test]
    fn a_file_from_start_to_idle_with_a_reverse_and_the_working_length() {
        let mut s = RunSummary::new(vec!["S1".into(), "S2".into()]);
        s.observe(&status(0, State::Idle, None, None));
        s.observe(&status(
            1,
            State::Insertion,
            Some(Reason::Start),
            Some(Command::Start),
        ));
        s.observe(&status(
            100,
            State::Reverse,
            Some(Reason::TorqueThreshold),
            None,
        ));
        s.observe(&status(
            150,
            State::CleaningShaping,
            Some(Reason::ReverseDone),
            None,
        ));
        s.observe(&status(
            500,
            State::Disengage,
            Some(Reason::WorkingLength),
            None,
        ));
        s.observe(&status(600, State::Idle, Some(Reason::Withdrawn), None));
        s.observe(&status(
            700,
            State::Idle,
            None,
            Some(Command::FileExchange { resume: true }),
        ));
        s.observe(&status(
            800,
            State::Insertion,
            Some(Reason::Start),
            Some(Command::Start),
        ));
        assert_eq!(s.files.len(), 2);
        let f = &s.files[0];
        assert_eq!(
            (f.file.as_str(), f.reached_working_length, f.reverses),
            ("S1", true, 1)
        );
        assert!(
            (f.duration_s - 599.0 * 0.002).abs() < 1e-9,
            "{}",
            f.duration_s
        );
        assert_eq!(s.files[1].file, "S2");
        assert_eq!(s.transitions.len(), 6);
        assert_eq!(s.transitions[0].t_s, 1.002);
    }
}
