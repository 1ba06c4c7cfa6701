//! The board's end of the host link without I/O (docs/io-board.md, "The board's duties"): takes
//! the host's command datagrams (format, CRC, an advancing sequence), runs the motor watchdog in
//! control periods, keeps the last command, and numbers the samples it takes, setting the
//! watchdog and emergency-stop bits from its own state. The firmware moves the bytes (a UART
//! with [`FrameDecoder`](super::FrameDecoder) / [`encode_frame`](super::encode_frame), or UDP)
//! and drives the motor with what [`BoardEnd::end_period`] returns; the host's end is
//! `endoctl_host::board::BoardLink`.
//!
//! One control period on the board, in this order:
//! 1. every command datagram received since the last period → [`BoardEnd::on_command`];
//! 2. [`BoardEnd::end_period`] with the e-stop input → the command the motor executes now
//!    (motor off before the first command, after [`WATCHDOG_PERIODS`](super::WATCHDOG_PERIODS)
//!    periods without one, and while the e-stop is pressed);
//! 3. [`BoardEnd::sample`] with the string lengths → the sample to send (none before the host's
//!    first command: the host initiates).
//!
//! ```
//! use endoctl::board::{BoardCommand, BoardEnd, BoardStatus};
//! let mut board = BoardEnd::new();
//! let on = BoardCommand { rpm: 150, enabled: true, ..BoardCommand::off(1) };
//! board.on_command(&on.encode())?;
//! assert_eq!(board.end_period(false), on);
//! let s = board.sample(2_000, &[100.0f32; 6], BoardStatus::OK);
//! assert_eq!(s.map(|s| (s.sequence, s.lengths_nm[0])), Some((0, 100_000_000)));
//! # Ok::<(), endoctl::board::CommandRefused>(())
//! ```

use core::fmt;

use super::command::BoardCommand;
use super::error::BoardError;
use super::sample::BoardSample;
use super::status::BoardStatus;
use super::watchdog::CommandWatchdog;
use crate::ft::SampleSequence;
use crate::hal::StringPotError;
use crate::num::Real;

/// Why a command datagram was not taken (it does not feed the watchdog).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CommandRefused {
    /// It does not decode (length, magic, version, CRC or a field).
    Invalid(BoardError),
    /// Its sequence did not advance (a duplicate or a replay, F1).
    Stale {
        /// The sequence it carried.
        sequence: u32,
    },
}

impl fmt::Display for CommandRefused {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid(e) => write!(f, "host command refused: {e}"),
            Self::Stale { sequence } => {
                write!(
                    f,
                    "host command refused: sequence {sequence} did not advance"
                )
            }
        }
    }
}

impl core::error::Error for CommandRefused {}

/// The board end's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoardEndStats {
    /// Commands taken (decoded, sequence advanced).
    pub commands: u32,
    /// Command datagrams whose CRC did not match.
    pub crc_errors: u32,
    /// Command datagrams refused for their length, magic, version or a field.
    pub format_errors: u32,
    /// Valid commands whose sequence did not advance.
    pub stale_commands: u32,
    /// Frames dropped by the framing (counted by the firmware through
    /// [`BoardEnd::frame_dropped`]).
    pub frame_errors: u32,
    /// Periods at whose end the watchdog was tripped.
    pub watchdog_periods: u32,
    /// Samples taken (sent or not).
    pub samples: u32,
}

/// The board's end of the link (module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct BoardEnd {
    commands: SampleSequence,
    last: Option<BoardCommand>,
    watchdog: CommandWatchdog,
    estop: bool,
    next_sample: u32,
    stats: BoardEndStats,
}

impl BoardEnd {
    /// A board that has had no command: the motor off, no sample sent.
    ///
    /// ```
    /// let mut board = endoctl::board::BoardEnd::new();
    /// assert!(!board.end_period(false).enabled);
    /// ```
    pub const fn new() -> Self {
        Self {
            commands: SampleSequence::new(),
            last: None,
            watchdog: CommandWatchdog::new(),
            estop: false,
            next_sample: 0,
            stats: BoardEndStats {
                commands: 0,
                crc_errors: 0,
                format_errors: 0,
                stale_commands: 0,
                frame_errors: 0,
                watchdog_periods: 0,
                samples: 0,
            },
        }
    }

    /// Takes one command datagram: decoded (every check of [`BoardCommand::decode`]), then its
    /// sequence must advance. A taken command becomes the last command and feeds the watchdog.
    pub fn on_command(&mut self, datagram: &[u8]) -> Result<BoardCommand, CommandRefused> {
        let command = match BoardCommand::decode(datagram) {
            Ok(c) => c,
            Err(e) => {
                let counter = if matches!(e, BoardError::Crc { .. }) {
                    &mut self.stats.crc_errors
                } else {
                    &mut self.stats.format_errors
                };
                *counter = counter.saturating_add(1);
                return Err(CommandRefused::Invalid(e));
            }
        };
        if self.commands.observe(command.sequence).is_err() {
            self.stats.stale_commands = self.stats.stale_commands.saturating_add(1);
            return Err(CommandRefused::Stale {
                sequence: command.sequence,
            });
        }
        self.stats.commands = self.stats.commands.saturating_add(1);
        self.last = Some(command);
        self.watchdog.feed();
        Ok(command)
    }

    /// Counts a frame the framing dropped (it carried no datagram).
    pub fn frame_dropped(&mut self) {
        self.stats.frame_errors = self.stats.frame_errors.saturating_add(1);
    }

    /// Ends one control period with the e-stop input (`true` = pressed) and returns the command
    /// the motor executes now: the last command, or [`BoardCommand::off`] before the first one,
    /// once the watchdog has tripped, and while the e-stop is pressed.
    pub fn end_period(&mut self, estop_pressed: bool) -> BoardCommand {
        self.estop = estop_pressed;
        if self.watchdog.end_period() {
            self.stats.watchdog_periods = self.stats.watchdog_periods.saturating_add(1);
        }
        self.motor()
    }

    /// The command the motor executes (as [`end_period`](Self::end_period) returned last).
    pub fn motor(&self) -> BoardCommand {
        match self.last {
            Some(c) if c.enabled && !self.estop && self.watchdog.allows_motor() => c,
            Some(c) => BoardCommand::off(c.sequence),
            None => BoardCommand::off(0),
        }
    }

    /// Takes the period's sample (numbered, then the number advances) from the string lengths
    /// (mm, s1 first) and the acquisition's status, adding the watchdog and e-stop bits. Lengths
    /// that cannot be encoded (not finite, negative) go out as zeros with the board-fault bit.
    /// `None` while no command has arrived (the host initiates; the sample is still counted).
    pub fn sample<T: Real>(
        &mut self,
        board_time_us: u64,
        lengths_mm: &[T; 6],
        status: BoardStatus,
    ) -> Option<BoardSample> {
        let sequence = self.next_sample;
        self.next_sample = self.next_sample.wrapping_add(1);
        self.stats.samples = self.stats.samples.saturating_add(1);
        let status = status
            .with_motor_watchdog(self.watchdog.tripped())
            .with_estop(self.estop);
        let sample = BoardSample::from_lengths_mm(sequence, board_time_us, lengths_mm, status)
            .unwrap_or(BoardSample {
                sequence,
                board_time_us,
                lengths_nm: [0; 6],
                status: status.with_board_fault(),
            });
        self.last.map(|_| sample)
    }

    /// Whether a host has commanded yet.
    pub fn commanded(&self) -> bool {
        self.last.is_some()
    }

    /// The last command taken, if any.
    pub fn last_command(&self) -> Option<BoardCommand> {
        self.last
    }

    /// The motor watchdog.
    pub fn watchdog(&self) -> CommandWatchdog {
        self.watchdog
    }

    /// The counters.
    pub fn stats(&self) -> BoardEndStats {
        self.stats
    }
}

/// The status bits a failed read of the string potentiometers sets in the sample (F2 at the
/// host: such a sample is counted and never reaches the tracker): a saturated channel is that
/// string's ADC fault, a length out of range that string's out-of-range bit, and a failed
/// transfer, frame or device state (F1 on the board) the board fault.
///
/// ```
/// use endoctl::board::read_fault_status;
/// use endoctl::hal::StringPotError;
/// let s = read_fault_status(&StringPotError::Saturated { channel: 2, code: 0x7F_FFFF });
/// assert!(s.adc_fault(2) && s.length_fault());
/// ```
pub fn read_fault_status(error: &StringPotError) -> BoardStatus {
    match error {
        // A channel number beyond the six strings cannot be one string's bit: the board fault.
        StringPotError::Saturated { channel, .. } if *channel < 6 => {
            BoardStatus::OK.with_adc_fault(*channel)
        }
        StringPotError::OutOfRange { channel, .. } if *channel < 6 => {
            BoardStatus::OK.with_out_of_range(*channel)
        }
        StringPotError::Saturated { .. }
        | StringPotError::OutOfRange { .. }
        | StringPotError::Spi(_)
        | StringPotError::Crc { .. }
        | StringPotError::NotReady { .. }
        | StringPotError::Status { .. }
        | StringPotError::Device { .. }
        | StringPotError::Config { .. } => BoardStatus::OK.with_board_fault(),
    }
}
