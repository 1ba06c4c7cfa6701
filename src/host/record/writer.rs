//! [`RecordWriter`]: the MCAP file of a run, written synchronously (the [`Recorder`](super::Recorder)
//! runs it on its own thread for the station; the in-process simulation calls it directly).
//!
//! The file: the four channels of [`CHANNELS`], message encoding `json`; one metadata record
//! [`CONFIG_METADATA`] with `format` (how to read `config`), `config` (the text that rebuilds
//! the controller), `config_sha256` (hex SHA-256 of that text) and
//! `endoctl_version`; the same text as an attachment; and, at the end, a metadata record
//! `endoctl.run` with the tick count and the records dropped. Uncompressed and unchunked: the
//! writer's cost stays predictable, the file opens anywhere, and a write error (a full disk)
//! leaves the mcap writer in a state it can be dropped from (a failed chunk does not).

use std::format;
use std::prelude::rust_2024::*;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use serde_json::json;
use sha2::{Digest, Sha256};

use super::schema::{CHANNELS, CONFIG_METADATA};
use super::tick::{TickRecord, event_name};

/// `format` of a station TOML file (endoctl-host's station file).
pub const FORMAT_STATION_TOML: &str = "station-toml";

/// What rebuilds the run's controller.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordConfig {
    /// How `text` is to be read, e.g. [`FORMAT_STATION_TOML`].
    pub format: String,
    /// The configuration text.
    pub text: String,
    /// Files the configuration names, as (the name it gives them, their text): e.g. the PTM
    /// unit's calibration file of a station file. Each is an attachment of that name, with its
    /// SHA-256 in the `endoctl.config` metadata under `file:NAME`.
    pub files: Vec<(String, String)>,
}

impl RecordConfig {
    /// A configuration text and its format.
    ///
    /// ```
    /// let c = endoctl::host::record::RecordConfig::new("station-toml", "[station]\n");
    /// assert_eq!(c.sha256_hex().len(), 64);
    /// ```
    pub fn new(format: &str, text: &str) -> Self {
        Self {
            format: format.into(),
            text: text.into(),
            files: Vec::new(),
        }
    }

    /// With a file the configuration names (`name` as the configuration writes it).
    ///
    /// ```
    /// let c = endoctl::host::record::RecordConfig::new("station-toml", "[ptm]\n")
    ///     .with_file("ptm-1042.toml", "[unit]\n");
    /// assert_eq!(c.file("ptm-1042.toml"), Some("[unit]\n"));
    /// ```
    pub fn with_file(mut self, name: &str, text: &str) -> Self {
        self.files.push((name.into(), text.into()));
        self
    }

    /// The text of the named file, if the configuration carries it.
    pub fn file(&self, name: &str) -> Option<&str> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.as_str())
    }

    /// The SHA-256 of the text, lower-case hex.
    pub fn sha256_hex(&self) -> String {
        sha256_hex(&self.text)
    }
}

/// The SHA-256 of `text`, lower-case hex.
pub(crate) fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Why a recording could not be written or read. Small and `Copy`: the OS's error kind, the
/// CRCs that disagreed, the metadata key or the message and field that was wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordError {
    /// The operating system refused a file operation (create, write, flush, read).
    Io {
        /// The OS error's kind.
        kind: std::io::ErrorKind,
    },
    /// A CRC of the MCAP file disagrees with its data.
    Crc {
        /// The CRC stored in the file.
        saved: u32,
        /// The CRC computed from the data.
        calculated: u32,
    },
    /// The MCAP structure is malformed or truncated (magic, footer, index, a record's length).
    Malformed,
    /// The file has no summary section: the recording was not finished (the recorder was
    /// killed before [`RecordWriter::finish`]).
    Unfinished,
    /// The `endoctl.config` metadata is missing, or lacks `key`.
    Metadata {
        /// The missing key (`"endoctl.config"` when the whole record is missing).
        key: &'static str,
    },
    /// The recorded configuration's SHA-256 is not the one stored beside it.
    ConfigHash,
    /// A message is not the JSON it should be.
    Json {
        /// The message's MCAP sequence number.
        sequence: u32,
        /// serde_json's line of the error, 1-based.
        line: usize,
        /// serde_json's column, 1-based.
        column: usize,
    },
    /// A `/tick` message lacks a field or has it malformed.
    Tick {
        /// The message's MCAP sequence number.
        sequence: u32,
        /// The field's path, e.g. `inputs.wrench.raw.force_n`.
        field: &'static str,
    },
    /// The recorder thread could not be started.
    Thread {
        /// The OS error's kind.
        kind: std::io::ErrorKind,
    },
    /// The recorder thread panicked (a bug): what it wrote is not known.
    RecorderPanicked,
    /// A record queue of no slots was asked for.
    Capacity {
        /// The capacity asked for.
        requested: usize,
    },
}

impl core::fmt::Display for RecordError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Io { kind } => write!(f, "recording: file: {kind}"),
            Self::Crc { saved, calculated } => write!(
                f,
                "recording: CRC mismatch (stored {saved:08X}, computed {calculated:08X})"
            ),
            Self::Malformed => write!(f, "recording: not a well-formed MCAP file"),
            Self::Unfinished => write!(
                f,
                "recording: no summary section (the recording was not finished)"
            ),
            Self::Metadata { key } => write!(f, "recording: endoctl.config has no {key}"),
            Self::ConfigHash => write!(f, "recording: the config does not match its SHA-256"),
            Self::Json {
                sequence,
                line,
                column,
            } => write!(
                f,
                "recording: message {sequence}: not JSON (line {line}, column {column})"
            ),
            Self::Tick { sequence, field } => write!(
                f,
                "recording: /tick message {sequence}: field {field} missing or malformed"
            ),
            Self::Thread { kind } => write!(f, "recording: recorder thread: {kind}"),
            Self::RecorderPanicked => write!(f, "recording: the recorder thread panicked"),
            Self::Capacity { requested } => {
                write!(f, "recording: a queue of {requested} slots (at least 1)")
            }
        }
    }
}

impl std::error::Error for RecordError {}

/// As its message (in the JSON reports).
impl serde::Serialize for RecordError {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl From<std::io::Error> for RecordError {
    fn from(e: std::io::Error) -> Self {
        Self::Io { kind: e.kind() }
    }
}

impl From<mcap::McapError> for RecordError {
    fn from(e: mcap::McapError) -> Self {
        use mcap::McapError as M;
        match e {
            M::Io(e) => Self::Io { kind: e.kind() },
            M::BadAttachmentCrc { saved, calculated }
            | M::BadChunkCrc { saved, calculated }
            | M::BadDataCrc { saved, calculated }
            | M::BadSummaryCrc { saved, calculated } => Self::Crc { saved, calculated },
            _ => Self::Malformed,
        }
    }
}

impl RecordError {
    /// A serde_json error on message `sequence`.
    pub(crate) fn json(sequence: u32, e: &serde_json::Error) -> Self {
        Self::Json {
            sequence,
            line: e.line(),
            column: e.column(),
        }
    }
}

/// The MCAP file being written.
pub struct RecordWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    channels: [u16; 4],
    sequence: u32,
    last_state: Option<crate::State>,
    ticks: u64,
}

impl core::fmt::Debug for RecordWriter {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RecordWriter")
            .field("ticks", &self.ticks)
            .finish_non_exhaustive()
    }
}

impl RecordWriter {
    /// Creates `path` and writes the channels and the configuration.
    ///
    /// ```
    /// use endoctl::host::record::{RecordConfig, RecordWriter};
    /// let path = std::env::temp_dir().join(format!("endoctl-doc-{}.mcap", std::process::id()));
    /// let w = RecordWriter::create(&path, &RecordConfig::new("station-toml", "x = 1\n"))?;
    /// assert_eq!(w.finish(0)?, 0);
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn create(path: &Path, config: &RecordConfig) -> Result<Self, RecordError> {
        let file = BufWriter::new(File::create(path).map_err(RecordError::from)?);
        let mut mcap = mcap::WriteOptions::new()
            .compression(None)
            .use_chunks(false)
            .profile("")
            .library(concat!("endoctl ", env!("CARGO_PKG_VERSION")))
            .create(file)
            .map_err(RecordError::from)?;
        let mut channels = [0_u16; 4];
        for (id, (topic, name, text)) in channels.iter_mut().zip(CHANNELS) {
            let schema = mcap
                .add_schema(name, "jsonschema", text.as_bytes())
                .map_err(RecordError::from)?;
            *id = mcap
                .add_channel(schema, topic, "json", &BTreeMap::new())
                .map_err(RecordError::from)?;
        }
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), config.format.clone());
        meta.insert("config".to_string(), config.text.clone());
        meta.insert("config_sha256".to_string(), config.sha256_hex());
        meta.insert(
            "endoctl_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        for (name, text) in &config.files {
            meta.insert(format!("file:{name}"), sha256_hex(text));
        }
        mcap.write_metadata(&Metadata {
            name: CONFIG_METADATA.into(),
            metadata: meta,
        })
        .map_err(RecordError::from)?;
        mcap.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "config".into(),
            media_type: if config.format == FORMAT_STATION_TOML {
                "application/toml".into()
            } else {
                "text/plain".into()
            },
            data: std::borrow::Cow::Borrowed(config.text.as_bytes()),
        })
        .map_err(RecordError::from)?;
        for (name, text) in &config.files {
            mcap.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.clone(),
                media_type: "application/toml".into(),
                data: std::borrow::Cow::Borrowed(text.as_bytes()),
            })
            .map_err(RecordError::from)?;
        }
        Ok(Self {
            mcap,
            channels,
            sequence: 0,
            last_state: None,
            ticks: 0,
        })
    }

    fn put(
        &mut self,
        channel: u16,
        t_us: u64,
        message: &serde_json::Value,
    ) -> Result<(), RecordError> {
        // A `Value` always serialises (its keys are strings); the error is kept all the same.
        let data = serde_json::to_vec(message)
            .map_err(|e| RecordError::json(self.sequence.wrapping_add(1), &e))?;
        let ns = t_us.saturating_mul(1_000);
        self.sequence = self.sequence.wrapping_add(1);
        self.mcap
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence,
                    log_time: ns,
                    publish_time: ns,
                },
                &data,
            )
            .map_err(RecordError::from)
    }

    /// Writes one tick: its `/tick` and `/loop` messages, a `/commands` message if it carried an
    /// operator event, an `/audit` message if the state changed. `dropped` is the count of
    /// records lost so far (for `/loop`).
    pub fn write(&mut self, r: &TickRecord, dropped: u64) -> Result<(), RecordError> {
        let [tick, audit, commands, timing] = self.channels;
        self.put(tick, r.t_us, &r.to_json())?;
        if let Some(e) = r.inputs.event {
            self.put(
                commands,
                r.t_us,
                &json!({"t_us": r.t_us, "event": event_name(e)}),
            )?;
        }
        let from = self.last_state.replace(r.tick.state);
        if from != Some(r.tick.state) || r.transition.is_some() {
            let reason = r
                .transition
                .map_or_else(|| "recording start".to_string(), |x| format!("{x:?}"));
            let from = from.map_or_else(|| "-".to_string(), |s| format!("{s:?}"));
            self.put(
                audit,
                r.t_us,
                &json!({"t_us": r.t_us, "from": from, "to": format!("{:?}", r.tick.state), "reason": reason}),
            )?;
        }
        self.put(
            timing,
            r.t_us,
            &json!({"t_us": r.t_us, "lateness_us": r.lateness_us, "dropped": dropped}),
        )?;
        self.ticks += 1;
        Ok(())
    }

    /// Ticks written so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Writes the run's summary metadata (`ticks`, `dropped`) and the MCAP index; returns the
    /// ticks written.
    pub fn finish(mut self, dropped: u64) -> Result<u64, RecordError> {
        let mut meta = BTreeMap::new();
        meta.insert("ticks".to_string(), self.ticks.to_string());
        meta.insert("dropped".to_string(), dropped.to_string());
        self.mcap
            .write_metadata(&Metadata {
                name: "endoctl.run".into(),
                metadata: meta,
            })
            .map_err(RecordError::from)?;
        self.mcap.finish().map_err(RecordError::from)?;
        Ok(self.ticks)
    }
}
