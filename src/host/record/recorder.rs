//! [`Recorder`]: a [`RecordWriter`] on its own thread, fed by a bounded queue that the control
//! thread pushes into without waiting. The queue itself is the caller's (endoctl-host's
//! wait-free ring, or anything else): the recorder only needs a [`RecordSource`] to drain.
//!
//! A slow disk fills the queue and the control thread's pushes are dropped and counted (by the
//! queue); a failing disk (full, removed) stops the writing, and the recorder keeps draining so
//! that every later record is counted as lost instead of piling up. Either way the loop runs on.

use std::prelude::rust_2024::*;

use std::path::Path;
use std::thread::JoinHandle;
use std::time::Duration;

use super::tick::TickRecord;
use super::writer::{RecordConfig, RecordError, RecordWriter};

/// The consuming end of the queue the control thread pushes [`TickRecord`]s into.
pub trait RecordSource: Send + 'static {
    /// Hands every record queued now to `each`, oldest first; returns how many.
    fn drain_into(&mut self, each: &mut dyn FnMut(TickRecord)) -> usize;
    /// Records the producer dropped so far (queue full).
    fn dropped(&self) -> u64;
    /// The producer is gone: once drained, nothing more comes.
    fn is_closed(&self) -> bool;
}

/// What the recorder did.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RecorderReport {
    /// Ticks written to the file.
    pub ticks: u64,
    /// Records the control thread dropped because the queue was full.
    pub dropped: u64,
    /// Records drained after a write error and not written.
    pub lost_after_error: u64,
    /// The first write error, if any (serialised as its message).
    pub error: Option<RecordError>,
    /// The file's size, bytes.
    pub bytes: u64,
}

/// The recorder thread.
#[derive(Debug)]
pub struct Recorder {
    thread: JoinHandle<RecorderReport>,
}

impl Recorder {
    /// Creates the file (errors here are returned at once) and starts the thread, which drains
    /// `source` every `poll` until it is closed, then finishes the file.
    ///
    /// ```
    /// use endoctl::host::record::{RecordConfig, Recorder, RecordSource, TickRecord};
    /// struct Empty;
    /// impl RecordSource for Empty {
    ///     fn drain_into(&mut self, _: &mut dyn FnMut(TickRecord)) -> usize { 0 }
    ///     fn dropped(&self) -> u64 { 0 }
    ///     fn is_closed(&self) -> bool { true }
    /// }
    /// let path = std::env::temp_dir().join(format!("endoctl-rec-doc-{}.mcap", std::process::id()));
    /// let r = Recorder::start(&path, &RecordConfig::new("station-toml", ""), Empty, std::time::Duration::from_millis(5))?;
    /// assert_eq!(r.join().ticks, 0);
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn start<S: RecordSource>(
        path: &Path,
        config: &RecordConfig,
        mut source: S,
        poll: Duration,
    ) -> Result<Self, RecordError> {
        let writer = RecordWriter::create(path, config)?;
        let path = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let mut writer = Some(writer);
                let mut report = RecorderReport::default();
                loop {
                    let closed = source.is_closed();
                    let dropped = source.dropped();
                    source.drain_into(&mut |r| match writer.as_mut() {
                        Some(w) => {
                            if let Err(e) = w.write(&r, dropped) {
                                report.error = Some(e);
                                report.lost_after_error += 1;
                                writer = None;
                            }
                        }
                        None => report.lost_after_error += 1,
                    });
                    if closed {
                        break;
                    }
                    std::thread::sleep(poll);
                }
                report.dropped = source.dropped();
                if let Some(w) = writer {
                    match w.finish(report.dropped) {
                        Ok(n) => report.ticks = n,
                        Err(e) => report.error = Some(e),
                    }
                }
                report.bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
                report
            })
            .map_err(|e| RecordError::Thread { kind: e.kind() })?;
        Ok(Self { thread })
    }

    /// Waits for the thread (it ends once the source is closed and drained).
    pub fn join(self) -> RecorderReport {
        self.thread.join().unwrap_or_else(|_| RecorderReport {
            error: Some(RecordError::RecorderPanicked),
            ..RecorderReport::default()
        })
    }
}
