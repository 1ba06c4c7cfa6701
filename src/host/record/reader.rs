//! Reading a recording back: its configuration metadata and its `/tick` messages, in order.

use std::prelude::rust_2024::*;

use mcap::MessageStream;
use serde_json::Value;

use super::tick::key;

use super::schema::{CONFIG_METADATA, TICK_TOPIC};
use super::tick::inputs_from_json;
use super::writer::{RecordConfig, RecordError, sha256_hex};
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
    let summary = mcap::Summary::read(bytes)?.ok_or(RecordError::Unfinished)?;
    let mut found = None;
    for index in &summary.metadata_indexes {
        if index.name == CONFIG_METADATA {
            found = Some(mcap::read::metadata(bytes, index)?.metadata);
        }
    }
    let meta = found.ok_or(RecordError::Metadata {
        key: CONFIG_METADATA,
    })?;
    let get = |key: &'static str| meta.get(key).cloned().ok_or(RecordError::Metadata { key });
    let mut config = RecordConfig::new(&get("format")?, &get("config")?);
    let config_sha256 = get("config_sha256")?;
    if config.sha256_hex() != config_sha256 {
        return Err(RecordError::ConfigHash);
    }
    // The files the configuration names: the attachments listed as `file:NAME`, each checked
    // against its hash.
    for index in &summary.attachment_indexes {
        let Some(hash) = meta.get(&std::format!("file:{}", index.name)) else {
            continue;
        };
        let a = mcap::read::attachment(bytes, index)?;
        let text = core::str::from_utf8(&a.data).map_err(|_| RecordError::ConfigHash)?;
        if sha256_hex(text) != *hash {
            return Err(RecordError::ConfigHash);
        }
        config.files.push((index.name.clone(), text.to_owned()));
    }
    if meta.keys().filter(|k| k.starts_with("file:")).count() != config.files.len() {
        return Err(RecordError::Metadata {
            key: "file: (an attachment listed is missing)",
        });
    }
    let mut ticks = Vec::new();
    for m in MessageStream::new(bytes)? {
        let m = m?;
        if m.channel.topic != TICK_TOPIC {
            continue;
        }
        let sequence = m.sequence;
        let field = |field: &'static str| RecordError::Tick { sequence, field };
        let v: Value =
            serde_json::from_slice(&m.data).map_err(|e| RecordError::json(sequence, &e))?;
        let inputs = inputs_from_json(key(&v, "inputs")).map_err(|e| field(e.field))?;
        ticks.push(RecordedTick {
            t_us: key(&v, "t_us").as_u64().ok_or(field("t_us"))?,
            lateness_us: key(&v, "lateness_us").as_u64().unwrap_or(0),
            inputs,
            tick: v.get("tick").cloned().ok_or(field("tick"))?,
        });
    }
    Ok(Recording {
        version: get("endoctl_version")?,
        config,
        config_sha256,
        ticks,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use std::collections::BTreeMap;
    use std::io::Cursor;

    use super::*;
    use crate::host::record::tick::{NO_INPUTS, inputs_json};

    /// An MCAP file written with the `mcap` crate directly: the config metadata (`sha` as its
    /// hash, `None` = the right one) and one `/tick` message per `ticks` entry.
    fn file(sha: Option<&str>, ticks: &[Value]) -> Vec<u8> {
        let config = RecordConfig::new("station-toml", "a = 1\n");
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(Cursor::new(Vec::new()))
            .unwrap();
        let schema = w.add_schema("tick", "jsonschema", b"{}").unwrap();
        let channel = w
            .add_channel(schema, TICK_TOPIC, "json", &BTreeMap::new())
            .unwrap();
        let mut meta = BTreeMap::new();
        meta.insert("format".into(), config.format.clone());
        meta.insert("config".into(), config.text.clone());
        let hash = sha.map_or_else(|| config.sha256_hex(), str::to_owned);
        meta.insert("config_sha256".into(), hash);
        meta.insert("endoctl_version".into(), "0.0.0".into());
        w.write_metadata(&mcap::records::Metadata {
            name: CONFIG_METADATA.into(),
            metadata: meta,
        })
        .unwrap();
        for (i, t) in ticks.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 10 + i as u32,
                log_time: 0,
                publish_time: 0,
            };
            w.write_to_known_channel(&header, &serde_json::to_vec(t).unwrap())
                .unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    fn good_tick() -> Value {
        serde_json::json!({"t_us": 2_000, "lateness_us": 3, "inputs": inputs_json(&NO_INPUTS), "tick": {}})
    }

    #[test]
    fn a_well_formed_file_reads_back() {
        let r = read(&file(None, &[good_tick(), good_tick()])).unwrap();
        assert_eq!(
            (r.ticks.len(), r.ticks[1].t_us, r.version.as_str()),
            (2, 2_000, "0.0.0")
        );
    }

    #[test]
    fn a_truncated_file_is_malformed_not_a_panic() {
        let bytes = file(None, &[good_tick()]);
        for cut in [0, 8, bytes.len() / 2, bytes.len() - 1] {
            let e = read(&bytes[..cut]).unwrap_err();
            assert!(
                matches!(e, RecordError::Malformed | RecordError::Unfinished),
                "{cut}: {e}"
            );
        }
    }

    #[test]
    fn a_config_that_does_not_match_its_hash_is_refused() {
        assert_eq!(
            read(&file(Some("00"), &[])).unwrap_err(),
            RecordError::ConfigHash
        );
    }

    #[test]
    fn a_bad_tick_message_names_its_sequence_and_field() {
        let mut no_time = good_tick();
        no_time.as_object_mut().unwrap().remove("t_us");
        let e = read(&file(None, &[good_tick(), no_time])).unwrap_err();
        assert_eq!(
            e,
            RecordError::Tick {
                sequence: 11,
                field: "t_us"
            }
        );
        let mut bad_inputs = good_tick();
        bad_inputs["inputs"]["robot_fault"] = Value::from("yes");
        let e = read(&file(None, &[bad_inputs])).unwrap_err();
        assert!(
            matches!(e, RecordError::Tick { sequence: 10, field } if field.contains("robot_fault")),
            "{e}"
        );
        assert!(e.to_string().contains("message 10"), "{e}");
    }
}
