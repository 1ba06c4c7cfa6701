//! Recordings of a run in MCAP (`docs/recording.md`): every tick's inputs and outputs, the audit
//! log, the operator's commands and the loop's timing as JSON channels with JSON schemas, the
//! configuration that rebuilds the controller as metadata (with its SHA-256 and the crate
//! version), and the reading back that a bit-exact replay needs.
//!
//! - [`schema`]: the channels and their schemas;
//! - [`float`]: f64 ⇄ JSON without loss (NaN and ±∞ as strings);
//! - [`tick`]: [`TickRecord`], its JSON form, the inputs read back, the first difference;
//! - [`writer`]: [`RecordWriter`], the file, written synchronously;
//! - [`recorder`]: [`Recorder`], the writer on its own thread behind a bounded queue;
//! - [`reader`]: [`read`], a recording back in memory.

pub mod float;
pub mod reader;
pub mod recorder;
pub mod schema;
pub mod tick;
pub mod writer;

pub use reader::{RecordedTick, Recording, read};
pub use recorder::{RecordSource, Recorder, RecorderReport};
pub use tick::TickRecord;
pub use writer::{FORMAT_STATION_TOML, RecordConfig, RecordError, RecordWriter};
