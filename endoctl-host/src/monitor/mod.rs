//! The live monitor page (`--monitor ADDR`, `docs/monitor.md`): one page served over HTTP on
//! its own threads, updated by server-sent events at 20 Hz, with the operator's controls.
//!
//! - [`Monitor::start`] binds the address (loopback unless [`MonitorOptions::allow_remote`]),
//!   draws a random [`Token`], and starts two threads: the feed, which reads the hub's bounded
//!   queue into the latest status and the audit log, and the HTTP server (a tokio runtime of
//!   its own). The control thread never meets either: the hub drops what the feed does not
//!   take, and a client that stops reading only stalls its own connection.
//! - Commands (`POST /command/NAME`) need the token; without it the page is read-only (403).
//! - The page, its style and its script are the project's own files, embedded in the binary
//!   (no CDN, works offline); the charts are drawn on canvas by the page's own code.

mod error;
mod feed;
mod frame;
mod geometry;
mod options;
mod server;
mod start;
mod token;

pub use error::MonitorError;
pub use feed::{AuditLine, Live};
pub use frame::Frame;
pub use geometry::{CanalGeometry, CanalSample};
pub use options::MonitorOptions;
pub use start::{Monitor, SUBSCRIBER_CAPACITY};
pub use token::Token;

/// Frames per second sent to each page (the latest status, decimated).
pub const FRAME_RATE_HZ: u32 = 20;
