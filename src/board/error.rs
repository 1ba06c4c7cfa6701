//! Why a board datagram (or a value to put in one) was refused.

use core::fmt;

/// A board datagram that could not be decoded, or a value that cannot be encoded. Every variant
/// carries the numbers found.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BoardError {
    /// The datagram is not the expected length.
    Length {
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// The first two bytes are not this datagram's magic (another datagram, or stray traffic).
    Magic {
        /// The magic expected (little-endian u16 of bytes 0–1).
        expected: u16,
        /// The magic found.
        got: u16,
    },
    /// A protocol version this codec does not speak.
    Version {
        /// The version found (byte 2).
        got: u8,
    },
    /// The CRC carried in the datagram does not match the one computed over its bytes.
    Crc {
        /// The CRC the datagram carries (its last 4 bytes).
        expected: u32,
        /// The CRC computed over the bytes before it.
        computed: u32,
    },
    /// A reserved byte or reserved bits are not zero.
    Reserved {
        /// Offset of the field, bytes.
        offset: u8,
        /// The field's value (the bits that should be zero, with the defined ones).
        got: u32,
    },
    /// A string length below zero on the wire.
    NegativeLength {
        /// The string, 0 = s1 … 5 = s6.
        string: u8,
        /// The length found, nm.
        nm: i32,
    },
    /// A string length to encode that is not finite or outside 0 …
    /// [`i32::MAX`] nm (0 … 2147.48 mm).
    LengthRange {
        /// The string, 0 = s1 … 5 = s6.
        string: u8,
        /// The length given, mm.
        mm: f32,
    },
    /// A handpiece speed above [`MAX_RPM`](super::MAX_RPM).
    Rpm {
        /// The speed found, rpm.
        got: u32,
        /// The largest speed allowed, rpm.
        max: u32,
    },
}

impl fmt::Display for BoardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Length { expected, got } => {
                write!(f, "board datagram: expected {expected} bytes, got {got}")
            }
            Self::Magic { expected, got } => {
                write!(f, "board datagram: magic {got:#06x}, not {expected:#06x}")
            }
            Self::Version { got } => write!(f, "board datagram: unknown version {got}"),
            Self::Crc { expected, computed } => write!(
                f,
                "board datagram: CRC {expected:#010x} carried, {computed:#010x} computed"
            ),
            Self::Reserved { offset, got } => write!(
                f,
                "board datagram: reserved bits set in the field at byte {offset} ({got:#x})"
            ),
            Self::NegativeLength { string, nm } => {
                write!(
                    f,
                    "board datagram: string s{} length {nm} nm < 0",
                    u16::from(*string) + 1
                )
            }
            Self::LengthRange { string, mm } => write!(
                f,
                "string s{} length {mm} mm is not in 0 … 2147.48 mm",
                u16::from(*string) + 1
            ),
            Self::Rpm { got, max } => {
                write!(f, "board datagram: handpiece speed {got} rpm > {max} rpm")
            }
        }
    }
}

impl core::error::Error for BoardError {}
