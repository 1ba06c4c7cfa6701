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
        }
    }

    /// The SHA-256 of the text, lower-case hex.
    pub fn sha256_hex(&self) -> String {
        Sha256::digest(self.text.as_bytes())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

/// Why a recording failed.
#[derive(Debug)]
pub struct RecordError(pub String);

impl core::fmt::Display for RecordError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "recording: {}", self.0)
    }
}

impl std::error::Error for RecordError {}

fn err<E: core::fmt::Display>(e: E) -> RecordError {
    RecordError(e.to_string())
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
        let file = BufWriter::new(File::create(path).map_err(err)?);
        let mut mcap = mcap::WriteOptions::new()
            .compression(None)
            .use_chunks(false)
            .profile("")
            .library(concat!("endoctl ", env!("CARGO_PKG_VERSION")))
            .create(file)
            .map_err(err)?;
        let mut channels = [0_u16; 4];
        for (id, (topic, name, text)) in channels.iter_mut().zip(CHANNELS) {
            let schema = mcap
                .add_schema(name, "jsonschema", text.as_bytes())
                .map_err(err)?;
            *id = mcap
                .add_channel(schema, topic, "json", &BTreeMap::new())
                .map_err(err)?;
        }
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), config.format.clone());
        meta.insert("config".to_string(), config.text.clone());
        meta.insert("config_sha256".to_string(), config.sha256_hex());
        meta.insert(
            "endoctl_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        mcap.write_metadata(&Metadata {
            name: CONFIG_METADATA.into(),
            metadata: meta,
        })
        .map_err(err)?;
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
        .map_err(err)?;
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
        let data = serde_json::to_vec(message).map_err(err)?;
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
            .map_err(err)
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
            .map_err(err)?;
        self.mcap.finish().map_err(err)?;
        Ok(self.ticks)
    }
}
