//! The page's view of the run: the latest status and the audit log, filled by the feed thread
//! from the hub's bounded queue and read by the HTTP server.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use endoctl::workflow::State;

use crate::station::Status;

/// Audit lines kept (the oldest go first beyond this).
pub const AUDIT_CAPACITY: usize = 10_000;

/// One line of the audit log: a state change or an operator command.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AuditLine {
    /// When, on the controller's clock, s.
    pub t_s: f64,
    /// What happened.
    pub text: String,
}

#[derive(Debug, Default)]
struct Inner {
    latest: Option<Status>,
    state: Option<State>,
    audit: VecDeque<AuditLine>,
    dropped_audit: usize,
    ended: bool,
}

/// The latest status and the audit log, shared between the feed and the server.
#[derive(Clone, Debug, Default)]
pub struct Live {
    inner: Arc<Mutex<Inner>>,
}

impl Live {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        match self.inner.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        }
    }

    /// Takes one status: it becomes the latest, its state change and command go to the log.
    ///
    /// ```
    /// # use endoctl_host::{monitor::Live, station::Status, operator::Command};
    /// # use endoctl::workflow::{Reason, State};
    /// # let idle = Status { tick: 0, t_us: 0, lateness_us: 0, state: State::Idle, reason: None,
    /// #     faults: endoctl::Faults::NONE, depth_mm: 0.0, alignment_mm: 0.0, setpoint_z_n: 0.0,
    /// #     force_z_n: 0.0, lateral_force_n: 0.0, torque_z_nmm: 0.0, patient_speed_mm_s: 0.0,
    /// #     rpm: 0.0, hold: false, robot_fault: false, command: None, strokes_mm: [0.0; 6] };
    /// let live = Live::default();
    /// live.observe(&idle);
    /// live.observe(&Status { tick: 1, t_us: 2_000, state: State::Halted,
    ///     reason: Some(Reason::OperatorStop), command: Some(Command::Stop), ..idle });
    /// let (lines, next) = live.audit_since(0);
    /// assert_eq!(next, 2);
    /// assert!(lines[0].text.contains("stop") && lines[1].text.contains("Idle → Halted"));
    /// assert_eq!(live.latest().map(|s| s.state), Some(State::Halted));
    /// ```
    pub fn observe(&self, status: &Status) {
        let mut g = self.lock();
        let t_s = status.t_us as f64 * 1e-6;
        if let Some(c) = status.command {
            push(&mut g, t_s, format!("operator: {c}"));
        }
        if let Some(before) = g.state
            && before != status.state
        {
            let text = match status.reason {
                Some(r) => format!("{before:?} → {:?}: {r}", status.state),
                None => format!("{before:?} → {:?}", status.state),
            };
            push(&mut g, t_s, text);
        }
        g.state = Some(status.state);
        g.latest = Some(*status);
    }

    /// The latest status, if any came.
    pub fn latest(&self) -> Option<Status> {
        self.lock().latest
    }

    /// The audit lines from the `from`-th on (counting every line ever logged), and the count
    /// of lines logged so far.
    pub fn audit_since(&self, from: usize) -> (Vec<AuditLine>, usize) {
        let g = self.lock();
        let total = g.dropped_audit + g.audit.len();
        let skip = from.saturating_sub(g.dropped_audit);
        (g.audit.iter().skip(skip).cloned().collect(), total)
    }

    /// The station has gone: no status will come.
    pub fn end(&self) {
        self.lock().ended = true;
    }

    /// Whether [`Self::end`] was called.
    pub fn ended(&self) -> bool {
        self.lock().ended
    }
}

fn push(g: &mut Inner, t_s: f64, text: String) {
    if g.audit.len() >= AUDIT_CAPACITY {
        g.audit.pop_front();
        g.dropped_audit += 1;
    }
    g.audit.push_back(AuditLine { t_s, text });
}
