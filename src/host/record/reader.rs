//! Reading a recording back: its configuration metadata and its `/tick` messages, in order.

use std::format;
use std::prelude::rust_2024::*;

use mcap::MessageStream;
use serde_json::Value;

use super::tick::key;

use super::schema::{CONFIG_METADATA, TICK_TOPIC};
use super::tick::inputs_from_json;
use super::writer::{RecordConfig, RecordError};
use crate::Inputs;

/// One `/tick` message read back: the inputs decoded, the outputs as written (compare them
/// with [`first_difference`](super::tick::first_difference)).
#[derive(Clone, Debug)]
pub struct RecordedTick {
    /// The tick's `now`, µs.
    pub t_us: u64,
    /// The tick's lateness, µs.
    pub lateness_us: u64,
    /// The inputs, exactly as the controller got them.
    pub inputs: Inputs<f64>,
    /// The `tick` object.
    pub tick: Value,
}

/// A recording in memory.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The configuration it was made with.
    pub config: RecordConfig,
    /// The crate version that wrote it.
    pub version: String,
    /// The config's SHA-256 as written (checked against the text on reading).
    pub config_sha256: String,
    /// Every tick, in order.
    pub ticks: Vec<RecordedTick>,
}

/// Reads the recording in `bytes` (a whole MCAP file).
///
/// ```
/// use endoctl::host::record::{RecordConfig, RecordWriter, read};
/// let path = std::env::temp_dir().join(format!("endoctl-read-doc-{}.mcap", std::process::id()));
/// RecordWriter::create(&path, &RecordConfig::new("station-toml", "a = 1\n"))?.finish(0)?;
/// let r = read(&std::fs::read(&path)?)?;
/// assert_eq!((r.config.text.as_str(), r.ticks.len()), ("a = 1\n", 0));
/// # std::fs::remove_file(&path)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read(bytes: &[u8]) -> Result<Recording, RecordError> {
    let e = |m: &str| RecordError(m.to_string());
    let summary = mcap::Summary::read(bytes)
        .map_err(|x| RecordError(x.to_string()))?
        .ok_or_else(|| e("no summary section (file not finished?)"))?;
    let mut found = None;
    for index in &summary.metadata_indexes {
        if index.name == CONFIG_METADATA {
            let m = mcap::read::metadata(bytes, index).map_err(|x| RecordError(x.to_string()))?;
            found = Some(m.metadata);
        }
    }
    let meta = found.ok_or_else(|| e("no endoctl.config metadata"))?;
    let get = |k: &str| {
        meta.get(k)
            .cloned()
            .ok_or_else(|| RecordError(format!("endoctl.config has no {k}")))
    };
    let config = RecordConfig {
        format: get("format")?,
        text: get("config")?,
    };
    let config_sha256 = get("config_sha256")?;
    if config.sha256_hex() != config_sha256 {
        return Err(e("the config does not match its SHA-256"));
    }
    let mut ticks = Vec::new();
    for m in MessageStream::new(bytes).map_err(|x| RecordError(x.to_string()))? {
        let m = m.map_err(|x| RecordError(x.to_string()))?;
        if m.channel.topic != TICK_TOPIC {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data).map_err(|x| RecordError(x.to_string()))?;
        let inputs = inputs_from_json(key(&v, "inputs")).map_err(|x| RecordError(x.to_string()))?;
        ticks.push(RecordedTick {
            t_us: key(&v, "t_us").as_u64().ok_or_else(|| e("t_us"))?,
            lateness_us: key(&v, "lateness_us").as_u64().unwrap_or(0),
            inputs,
            tick: v.get("tick").cloned().ok_or_else(|| e("tick"))?,
        });
    }
    Ok(Recording {
        version: get("endoctl_version")?,
        config,
        config_sha256,
        ticks,
    })
}
