//! The PTM acquisition board's UDP protocol, a device codec like the Net F/T records in
//! [`ft`](crate::ft), in layer 3 beside the workflow because its command carries the workflow's
//! [`Handpiece`](crate::workflow::Handpiece) (no core module imports it). The board (an MCU
//! digitizing the six string potentiometers and driving the handpiece motor) streams one
//! [`BoardSample`] per control period, and the host answers with one [`BoardCommand`] per period.
//! This module owns the two fixed-size little-endian datagrams, their CRC, the status word and the
//! conversions to the library's units (string lengths in mm, the `Handpiece` command). It uses
//! layer 1 (`num`) and the workflow's `Handpiece` and `Direction` types; its codec does no I/O and
//! keeps no state: freshness of the sequence counter (F1) and the fault bits (F2) are judged by the
//! receiver (the station's `endoctl-host` crate), which also stamps each sample on the
//! controller's clock.
//!
//! The board's own end is here too, I/O-free and without control logic, for the firmware
//! (`examples/firmware-stm32f4`) and the host's tests alike: [`BoardEnd`] (commands taken with
//! an advancing sequence, the motor watchdog [`CommandWatchdog`] counted in control periods, the
//! sample numbering and its watchdog / e-stop bits) and the datagrams' framing on a byte stream
//! (a UART): [`encode_frame`] and [`FrameDecoder`] (COBS with a zero delimiter).
//!
//! Both datagrams are fixed-size arrays so that an MCU can build them on the stack without
//! allocation; `decode` checks, in order: length, magic, version, CRC, then every field (reserved
//! bits zero, lengths ≥ 0, speed ≤ [`MAX_RPM`]), so every datagram that decodes re-encodes to the
//! same bytes. The table of fields, the CRC parameters and the board's duties (motor watchdog,
//! streaming to the commanding address) are in `docs/io-board.md`.
//!
//! ```
//! use endoctl::board::{BoardCommand, BoardSample, BoardStatus};
//! use endoctl::workflow::{Direction, Handpiece};
//! let sample = BoardSample::from_lengths_mm(7, 14_000, &[100.0f64; 6], BoardStatus::OK)?;
//! assert_eq!(BoardSample::decode(&sample.encode())?.lengths_mm::<f64>(), [100.0; 6]);
//! let hp = Handpiece { rpm: 150.0f64, direction: Direction::Forward, enabled: true };
//! let cmd = BoardCommand::from_handpiece(1, &hp);
//! assert_eq!(BoardCommand::decode(&cmd.encode())?.rpm, 150);
//! # Ok::<(), endoctl::board::BoardError>(())
//! ```

mod command;
mod crc;
mod error;
mod frame;
mod link;
mod sample;
mod status;
mod watchdog;
mod wire;

pub use command::{
    BoardCommand, COMMAND_FLAG_ENABLE, COMMAND_FLAG_REVERSE, COMMAND_LEN, COMMAND_MAGIC, MAX_RPM,
};
pub use crc::{BOARD_CRC, board_crc};
pub use error::BoardError;
pub use frame::{
    FRAME_DELIMITER, FrameDecoder, FrameError, MAX_DATAGRAM_LEN, MAX_FRAME_LEN, encode_frame,
};
pub use link::{BoardEnd, BoardEndStats, CommandRefused, read_fault_status};
pub use sample::{BoardSample, NM_PER_MM, SAMPLE_LEN, SAMPLE_MAGIC};
pub use status::{
    BoardStatus, STATUS_ADC_FAULT_SHIFT, STATUS_BOARD_FAULT, STATUS_DEFINED, STATUS_ESTOP,
    STATUS_LENGTH_FAULTS, STATUS_MOTOR_WATCHDOG, STATUS_OUT_OF_RANGE_SHIFT,
};
pub use watchdog::CommandWatchdog;

/// The protocol version both datagrams carry (byte 2).
pub const BOARD_VERSION: u8 = 1;

/// The board turns the motor off when no valid command has arrived for this many control periods
/// (6 ms at 500 Hz): two lost commands in a row are ridden through, the third is not.
pub const WATCHDOG_PERIODS: u64 = 3;

/// The board's default UDP port (both directions; the host may use any local port).
pub const BOARD_PORT: u16 = 49153;
