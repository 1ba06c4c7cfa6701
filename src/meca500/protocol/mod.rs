//! The Meca500 text protocol, both directions, `no_std` and allocation-free (docs/meca500.md,
//! "Framing", "What mecademicpy's Connect() needs").
//!
//! - Client → robot: [`Command::encode`] writes `Name(a,b,...)\0`; the simulator side reads
//!   commands with [`CommandParser`] (NUL or `\n` terminated, case-insensitive names, one
//!   leading `-` stripped, blank frames skipped).
//! - Robot → client: [`Message::encode`] writes `[code][payload]\0`; the client reads messages
//!   with [`MessageParser`]. Payloads are decoded per code into [`Payload`] with exact field
//!   counts, so a malformed feed frame is a typed [`ParseError`], never a wrong joint vector.
//! - [`FrameBuffer`] does the framing for any chunking of a TCP stream and resynchronizes after
//!   an oversized frame at the next terminator.
//!
//! Decimals are written in fixed point with up to six decimals (trailing zeros trimmed:
//! `10`, `-20.5`, `0.000001`); NaN, ±inf and |x| > [`MAX_ABS`] are refused in both
//! directions (docs/faults.md F2). Codes, ids and timestamps are integers.
//!
//! ```
//! use endoctl::meca500::protocol::{Command, Message, MessageParser, Payload};
//! let mut buf = [0u8; 64];
//! let n = Command::SyncCmdQueue(7).encode(&mut buf)?;
//! assert_eq!(&buf[..n], b"SyncCmdQueue(7)\0");
//!
//! let mut parser: MessageParser = MessageParser::new();
//! let mut replies = Vec::new();
//! parser.push(b"[2097][7]\0[1005][The robot is not activated.]\0", |m| replies.push(m));
//! assert_eq!(replies[0], Ok(Message { code: 2097, payload: Payload::Id(7) }));
//! assert!(replies[1].as_ref().is_ok_and(Message::is_error));
//! # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
//! ```

mod command;
mod error;
mod frame;
mod message;
mod text;

/// The fixed-capacity containers of [`Command`] and [`Payload`], re-exported so that callers
/// build them with the same version.
pub use heapless;

pub use command::{Command, MAX_ARGS, MAX_CODES, MAX_NAME};
pub use error::{EncodeError, ParseError};
pub use frame::{CommandParser, FrameBuffer, MessageParser};
pub use message::{MAX_TEXT, Message, Payload, RobotStatus};

/// Longest accepted frame, bytes, terminator excluded. Every frame this codec encodes is
/// shorter.
pub const MAX_FRAME: usize = 512;

/// Largest magnitude of a decimal value accepted by the codec (both directions), in the value's
/// unit. Keeps the six-decimal fixed-point form exact in `f64`.
pub const MAX_ABS: f64 = 1e9;
