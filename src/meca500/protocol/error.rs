//! The codec's error types: why a frame was refused ([`ParseError`]) and why a value could not be
//! written ([`EncodeError`]).

use core::fmt;

/// Why a frame (a command or a robot message) was refused.
///
/// Field and argument indices are 0-based and count comma-separated values from the start of the
/// payload (or argument list); byte indices count from the start of the frame. Every malformed
/// input maps to one of these: the codec never panics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ParseError {
    /// More than the buffer's capacity arrived before a terminator. `len` is the number of bytes
    /// of the frame seen when the overflow was detected (at least capacity + 1); the rest of the
    /// frame, up to the next terminator, is dropped.
    Oversized {
        /// Bytes of the frame received so far.
        len: usize,
    },
    /// The frame is empty or only whitespace (the framers skip these silently).
    Empty,
    /// A robot message does not have the `[code][payload]` shape.
    MissingBracket,
    /// The code of a robot message is not a decimal number in `0..=65535`.
    BadCode,
    /// A robot message has the wrong number of comma-separated fields for its code.
    FieldCount {
        /// The message code.
        code: u16,
        /// The number of fields this code requires.
        expected: u8,
        /// The number of fields found (saturating at 255).
        found: u8,
    },
    /// A known command has the wrong number of arguments.
    ArgCount {
        /// The number of arguments the command requires.
        expected: u8,
        /// The number of arguments found (saturating at 255).
        found: u8,
    },
    /// A list (monitoring codes) has more values than the codec can hold.
    TooManyValues {
        /// The capacity of the list.
        max: u8,
    },
    /// A field or argument is not a number of the required kind (integer or decimal).
    NotNumeric {
        /// Index of the field or argument.
        field: u8,
    },
    /// A decimal field or argument is NaN or infinite (docs/faults.md F2).
    NonFinite {
        /// Index of the field or argument.
        field: u8,
    },
    /// A number is outside its domain: a flag other than 0/1, an integer that overflows its type,
    /// or a decimal with magnitude above [`MAX_ABS`](super::MAX_ABS).
    OutOfRange {
        /// Index of the field or argument.
        field: u8,
    },
    /// A byte outside ASCII (≥ 0x80).
    NonAscii {
        /// Byte index in the frame.
        index: usize,
    },
    /// A command is not `Name` or `Name(args)`: bad name characters, unbalanced parenthesis,
    /// control characters, or a lone `-`.
    BadSyntax,
    /// A command name or argument list exceeds the capacity of [`Command::Other`](super::Command::Other).
    TooLong {
        /// Length of the offending part, bytes.
        len: usize,
    },
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Oversized { len } => {
                write!(f, "frame longer than the buffer ({len} bytes so far)")
            }
            Self::Empty => write!(f, "empty frame"),
            Self::MissingBracket => write!(f, "message is not [code][payload]"),
            Self::BadCode => write!(f, "message code is not a number in 0..=65535"),
            Self::FieldCount {
                code,
                expected,
                found,
            } => write!(f, "message [{code}] needs {expected} fields, found {found}"),
            Self::ArgCount { expected, found } => {
                write!(f, "command needs {expected} arguments, found {found}")
            }
            Self::TooManyValues { max } => write!(f, "more than {max} values in a list"),
            Self::NotNumeric { field } => write!(f, "field {field} is not a number"),
            Self::NonFinite { field } => write!(f, "field {field} is not finite"),
            Self::OutOfRange { field } => write!(f, "field {field} is out of range"),
            Self::NonAscii { index } => write!(f, "non-ASCII byte at index {index}"),
            Self::BadSyntax => write!(f, "command is not Name or Name(args)"),
            Self::TooLong { len } => write!(f, "command name or arguments too long ({len} bytes)"),
        }
    }
}

impl core::error::Error for ParseError {}

/// Why a command or a message could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is shorter than the encoding; `needed` bytes (terminator included)
    /// would fit it.
    BufferTooSmall {
        /// Bytes the complete encoding needs.
        needed: usize,
    },
    /// A decimal value is NaN or infinite (docs/faults.md F2: a non-finite value never reaches the
    /// robot).
    NonFinite {
        /// Index of the value among the encoded numbers.
        index: u8,
    },
    /// A decimal value has magnitude above [`MAX_ABS`](super::MAX_ABS).
    OutOfRange {
        /// Index of the value among the encoded numbers.
        index: u8,
    },
    /// A text does not fit its capacity.
    TooLong,
    /// A text holds a byte the frame cannot carry: NUL or non-ASCII in a message text,
    /// anything but printable ASCII in a command name or argument list (or a name that is not
    /// an identifier).
    InvalidChar {
        /// Byte index in the text.
        index: usize,
    },
    /// The payload kind does not match what the code requires (for example a text under code
    /// 2007): the peer would refuse the frame.
    PayloadMismatch {
        /// The message code.
        code: u16,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed } => {
                write!(f, "output buffer too small ({needed} bytes needed)")
            }
            Self::NonFinite { index } => write!(f, "value {index} is not finite"),
            Self::OutOfRange { index } => write!(f, "value {index} is out of range"),
            Self::TooLong => write!(f, "text too long"),
            Self::InvalidChar { index } => write!(f, "invalid character at index {index}"),
            Self::PayloadMismatch { code } => {
                write!(f, "payload kind does not match message code {code}")
            }
        }
    }
}

impl core::error::Error for EncodeError {}
