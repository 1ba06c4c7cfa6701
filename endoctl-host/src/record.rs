//! `--record FILE.mcap`: the station's recording (`docs/recording.md`). The control thread pushes
//! each tick's [`TickRecord`] into a wait-free bounded queue ([`crate::runtime::queue`]); the
//! library's [`Recorder`] drains it on its own thread and writes the MCAP file. The file's
//! configuration metadata is the station file's TOML text (format `station-toml`), which is what
//! [`crate::replay`] rebuilds the controller from.

use std::path::PathBuf;
use std::time::Duration;

use endoctl::host::record::{
    FORMAT_STATION_TOML, RecordConfig, RecordError, RecordSource, Recorder, TickRecord,
};

use crate::runtime::queue::{Receiver, Sender, bounded};

/// Ticks the record queue holds: 8 s at 500 Hz, so that a disk that stalls for seconds loses
/// nothing.
pub const RECORD_QUEUE_TICKS: usize = 4_096;

/// How often the recorder drains the queue.
pub const RECORD_POLL: Duration = Duration::from_millis(10);

/// Where to record and the station file's text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordTo {
    /// The MCAP file to write.
    pub path: PathBuf,
    /// The station file's TOML text (stored as the recording's configuration).
    pub station_toml: String,
    /// The files the station file names, as (path as written there, text): stored beside it,
    /// so that replay rebuilds the same controller ([`RecordTo::with_files_of`]).
    pub files: Vec<(String, String)>,
}

impl RecordTo {
    /// Record to `path` with the station file `station_toml`.
    ///
    /// ```
    /// let r = endoctl_host::record::RecordTo::new("run.mcap", endoctl_host::config::TWIN_TOML);
    /// assert!(r.station_toml.contains("[station]"));
    /// ```
    pub fn new(path: impl Into<PathBuf>, station_toml: &str) -> Self {
        Self {
            path: path.into(),
            station_toml: station_toml.into(),
            files: Vec::new(),
        }
    }

    /// With the files `station` was built from besides its text (the PTM unit's calibration
    /// file of `[ptm] unit_calibration`).
    ///
    /// ```
    /// use endoctl_host::config::{StationConfig, TWIN_TOML};
    /// let r = endoctl_host::record::RecordTo::new("run.mcap", TWIN_TOML)
    ///     .with_files_of(&StationConfig::twin()?);
    /// assert!(r.files.is_empty()); // the twin's station names no calibration file
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn with_files_of(mut self, station: &crate::config::StationConfig) -> Self {
        if let Some(c) = &station.ptm_unit_calibration {
            self.files.push((c.path.clone(), c.text.clone()));
        }
        self
    }

    /// Creates the file, starts the recorder and returns the control thread's end of its queue.
    pub fn start(&self) -> Result<(Sender<TickRecord>, Recorder), RecordError> {
        self.start_with_capacity(RECORD_QUEUE_TICKS)
    }

    /// [`start`](Self::start) with a queue of `capacity` ticks (≥ 1).
    pub fn start_with_capacity(
        &self,
        capacity: usize,
    ) -> Result<(Sender<TickRecord>, Recorder), RecordError> {
        let (tx, rx) = bounded(capacity).map_err(|_| RecordError::Capacity {
            requested: capacity,
        })?;
        let mut config = RecordConfig::new(FORMAT_STATION_TOML, &self.station_toml);
        config.files.clone_from(&self.files);
        let recorder = Recorder::start(&self.path, &config, Queue(rx), RECORD_POLL)?;
        Ok((tx, recorder))
    }
}

/// The recorder's end of the queue.
#[derive(Debug)]
pub struct Queue(pub Receiver<TickRecord>);

impl RecordSource for Queue {
    fn drain_into(&mut self, each: &mut dyn FnMut(TickRecord)) -> usize {
        self.0.drain(each)
    }

    fn dropped(&self) -> u64 {
        self.0.dropped()
    }

    fn is_closed(&self) -> bool {
        self.0.is_abandoned()
    }
}
