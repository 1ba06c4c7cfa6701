//! The telemetry hub thread (module docs of [`telemetry`](super)).

use std::sync::mpsc::{SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::Duration;

use super::summary::RunSummary;
use crate::runtime::queue::Receiver;
use crate::station::Status;

/// How often the hub looks at the queue: the queue is wait-free, so the hub polls it.
pub const POLL_EVERY: Duration = Duration::from_millis(2);

/// The hub thread; [`Hub::join`] returns the run's summary once the station has gone (its
/// status queue closed).
#[derive(Debug)]
pub struct Hub {
    thread: JoinHandle<(RunSummary, u64)>,
}

impl Hub {
    /// Starts the hub on the station's status queue. Each subscriber gets every status through
    /// its own bounded queue; a subscriber that does not keep up loses statuses (counted), it
    /// never slows the hub down.
    ///
    /// ```
    /// use endoctl_host::telemetry::{Hub, RunSummary};
    /// let (tx, rx) = endoctl_host::runtime::queue::bounded(16).unwrap();
    /// let hub = Hub::start(rx, RunSummary::new(vec![]), vec![])?;
    /// drop(tx); // the station stopped
    /// let (summary, dropped) = hub.join();
    /// assert_eq!((summary.statuses, dropped), (0, 0));
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn start(
        mut statuses: Receiver<Status>,
        mut summary: RunSummary,
        subscribers: Vec<SyncSender<Status>>,
    ) -> std::io::Result<Self> {
        let thread = std::thread::Builder::new()
            .name("telemetry-hub".into())
            .spawn(move || {
                let mut dropped = 0u64;
                loop {
                    let mut handle = |status: Status| {
                        if let (Some(reason), Some(before)) = (status.reason, summary.last)
                            && before.state != status.state
                        {
                            tracing::info!(
                                t_s = summary.time_s(status.t_us),
                                from = ?before.state,
                                to = ?status.state,
                                %reason,
                                "state"
                            );
                        }
                        summary.observe(&status);
                        for s in &subscribers {
                            if let Err(TrySendError::Full(_)) = s.try_send(status) {
                                dropped += 1;
                            }
                        }
                    };
                    let n = statuses.drain(&mut handle);
                    // The station has gone and everything it queued is read.
                    if n == 0 && statuses.is_abandoned() && statuses.is_empty() {
                        return (summary, dropped);
                    }
                    if n == 0 {
                        std::thread::sleep(POLL_EVERY);
                    }
                }
            })?;
        Ok(Self { thread })
    }

    /// Waits for the station to go and returns the summary and the statuses subscribers lost.
    pub fn join(self) -> (RunSummary, u64) {
        self.thread
            .join()
            .unwrap_or_else(|_| (RunSummary::default(), 0))
    }
}
