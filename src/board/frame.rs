//! The board's datagrams over a byte stream (a UART): COBS framing with a zero delimiter.
//!
//! On UDP one datagram is one message; a UART carries bytes, so each datagram is sent as one
//! **frame**: its bytes COBS-encoded (Consistent Overhead Byte Stuffing: no zero byte left, one
//! byte of overhead for up to 254 bytes) followed by one `0x00`. A receiver that starts in the
//! middle of a frame, or loses bytes, is back in step at the next zero. The datagram inside keeps
//! its own length, magic, version and CRC checks ([`BoardSample::decode`](super::BoardSample),
//! [`BoardCommand::decode`](super::BoardCommand)), so the framing only has to find the
//! boundaries; a frame whose COBS structure is broken is a typed [`FrameError`] and is dropped
//! whole.
//!
//! Why COBS rather than SLIP: the overhead is fixed (1 byte for a 48-byte sample, 50 bytes with
//! the delimiter, against up to 98 for SLIP's escapes), so the worst-case time on the wire is
//! known: at 921,600 baud (8N1, 92,160 bytes/s) a sample frame takes 0.54 ms of the 2 ms period.
//! Why not all written here: the byte stuffing itself is the `corncobs` crate's (no_std, no
//! allocation, no `unsafe`, fuzzed; [`corncobs::encode_buf`], [`corncobs::decode_in_place`]), and
//! the buffer sizes come from its [`corncobs::max_encoded_len`]. What is ours is the frame
//! assembly over a UART byte stream: bytes gathered up to the delimiter in a fixed buffer, a frame
//! too long or empty refused, and the resynchronisation at the next zero. Both ends (the firmware
//! and the host's tests) use this one, with no indexing or panic path (F15).
//!
//! ```
//! use endoctl::board::{BoardCommand, FrameDecoder, MAX_FRAME_LEN, encode_frame};
//! let bytes = BoardCommand::off(7).encode();
//! let mut frame = [0u8; MAX_FRAME_LEN];
//! let n = encode_frame(&bytes, &mut frame)?;
//! let mut rx = FrameDecoder::new();
//! let mut got = None;
//! for &b in frame.get(..n).unwrap_or(&[]) {
//!     if let Some(datagram) = rx.push(b) {
//!         got = Some(BoardCommand::decode(datagram?));
//!     }
//! }
//! assert_eq!(got, Some(Ok(BoardCommand::off(7))));
//! # Ok::<(), endoctl::board::FrameError>(())
//! ```

use core::fmt;

use super::sample::SAMPLE_LEN;

/// The longest datagram a frame carries, bytes (a sample).
pub const MAX_DATAGRAM_LEN: usize = SAMPLE_LEN;
/// The longest frame on the wire, bytes: the longest datagram, its COBS overhead byte and the
/// delimiter (`corncobs::max_encoded_len` of [`MAX_DATAGRAM_LEN`]).
pub const MAX_FRAME_LEN: usize = corncobs::max_encoded_len(MAX_DATAGRAM_LEN);
/// The byte that ends every frame.
pub const FRAME_DELIMITER: u8 = corncobs::ZERO;

// Every datagram is shorter than 254 bytes: one overhead byte, whatever its zeros (the figures
// of the module docs and docs/io-board.md).
const _: () = assert!(MAX_FRAME_LEN == MAX_DATAGRAM_LEN + 2);
const _: () = assert!(FRAME_DELIMITER == 0);

/// The most encoded bytes a frame holds before its delimiter.
const MAX_ENCODED_LEN: usize = MAX_FRAME_LEN - 1;

/// Why a frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// More bytes arrived before a delimiter than the longest frame holds (noise, a lost
    /// delimiter): everything up to the next delimiter is dropped.
    TooLong {
        /// The most encoded bytes a frame may hold before its delimiter.
        max: usize,
    },
    /// A delimiter right after another (or at the start): no datagram.
    Empty,
    /// The COBS structure is broken: a code byte points past the end of the frame.
    Cobs,
    /// [`encode_frame`]: the datagram is longer than [`MAX_DATAGRAM_LEN`] or the output buffer
    /// is shorter than the frame.
    Buffer {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooLong { max } => write!(f, "board frame: no delimiter within {max} bytes"),
            Self::Empty => write!(f, "board frame: empty"),
            Self::Cobs => write!(f, "board frame: a COBS code runs past the end"),
            Self::Buffer { needed, available } => write!(
                f,
                "board frame: {needed} bytes needed, {available} available"
            ),
        }
    }
}

impl core::error::Error for FrameError {}

impl From<corncobs::CobsError> for FrameError {
    /// Either of corncobs' errors (`Truncated`, `Corrupt`) is a broken frame.
    fn from(_: corncobs::CobsError) -> Self {
        Self::Cobs
    }
}

/// Writes `datagram` as one frame into `out` (COBS, then the delimiter) and returns the frame's
/// length (the datagram's plus 2). Refused when the datagram is longer than
/// [`MAX_DATAGRAM_LEN`] or `out` is too short.
///
/// ```
/// use endoctl::board::encode_frame;
/// let mut out = [0xAA; 8];
/// assert_eq!(encode_frame(&[0x11, 0x00, 0x22], &mut out), Ok(5));
/// assert_eq!(out[..5], [0x02, 0x11, 0x02, 0x22, 0x00]);
/// ```
pub fn encode_frame(datagram: &[u8], out: &mut [u8]) -> Result<usize, FrameError> {
    let needed = corncobs::max_encoded_len(datagram.len());
    if datagram.len() > MAX_DATAGRAM_LEN {
        return Err(FrameError::Buffer {
            needed,
            available: MAX_FRAME_LEN,
        });
    }
    let available = out.len();
    let Some(frame) = out.get_mut(..needed) else {
        return Err(FrameError::Buffer { needed, available });
    };
    // `encode_buf` panics only when its output is shorter than the encoded form, which is at
    // most `max_encoded_len` of the input: `frame` is exactly that long, so it cannot panic. It
    // writes the delimiter (corncobs' terminator, zero) itself.
    Ok(corncobs::encode_buf(datagram, frame))
}

/// Reassembles frames from a byte stream, one byte at a time (from a UART's receive interrupt);
/// no allocation, `MAX_FRAME_LEN - 1` bytes of buffer (a frame before its delimiter).
#[derive(Clone, Debug)]
pub struct FrameDecoder {
    // The frame's bytes before its delimiter; decoded in place at the delimiter.
    encoded: [u8; MAX_ENCODED_LEN],
    len: usize,
    overflow: bool,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// A decoder waiting for the first byte of a frame.
    ///
    /// ```
    /// let rx = endoctl::board::FrameDecoder::new();
    /// assert_eq!(rx.pending(), 0);
    /// ```
    pub const fn new() -> Self {
        Self {
            encoded: [0; MAX_ENCODED_LEN],
            len: 0,
            overflow: false,
        }
    }

    /// Bytes of the current frame received so far.
    pub const fn pending(&self) -> usize {
        self.len
    }

    /// Takes one byte. At a delimiter it returns the frame: the datagram it carries (to give to
    /// `decode`), or why it was dropped; `None` within a frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<&[u8], FrameError>> {
        if byte != FRAME_DELIMITER {
            match self.encoded.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len += 1;
                }
                None => self.overflow = true,
            }
            return None;
        }
        let len = core::mem::take(&mut self.len);
        if core::mem::take(&mut self.overflow) {
            return Some(Err(FrameError::TooLong {
                max: MAX_ENCODED_LEN,
            }));
        }
        if len == 0 {
            return Some(Err(FrameError::Empty));
        }
        Some(self.decode(len))
    }

    fn decode(&mut self, len: usize) -> Result<&[u8], FrameError> {
        let encoded = self.encoded.get_mut(..len).unwrap_or(&mut []);
        // `decode_in_place` never panics (corncobs tests this; its writes stay behind its reads
        // within the slice, and a code that runs past the end is `Truncated`). The frame holds no
        // zero (the delimiter ended it), so it is all one COBS message, and its decoded form, at
        // most `MAX_ENCODED_LEN - 1` = `MAX_DATAGRAM_LEN` bytes, is at the start of `encoded`.
        let n = corncobs::decode_in_place(encoded)?;
        let decoded: &[u8] = encoded;
        Ok(decoded.get(..n).unwrap_or(&[]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(data: &[u8]) -> ([u8; MAX_FRAME_LEN], usize) {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = encode_frame(data, &mut out).unwrap();
        (out, n)
    }

    fn feed(rx: &mut FrameDecoder, bytes: &[u8]) -> Option<Result<Vec<u8>, FrameError>> {
        let mut last = None;
        for &b in bytes {
            if let Some(r) = rx.push(b) {
                last = Some(r.map(<[u8]>::to_vec));
            }
        }
        last
    }

    #[test]
    fn known_encodings() {
        let (f, n) = frame(&[0x00]);
        assert_eq!(f[..n], [0x01, 0x01, 0x00]);
        let (f, n) = frame(&[0x00, 0x00]);
        assert_eq!(f[..n], [0x01, 0x01, 0x01, 0x00]);
        let (f, n) = frame(&[0x11, 0x22, 0x00, 0x33]);
        assert_eq!(f[..n], [0x03, 0x11, 0x22, 0x02, 0x33, 0x00]);
        let (f, n) = frame(&[0x11, 0x00]);
        assert_eq!(f[..n], [0x02, 0x11, 0x01, 0x00]);
        let (f, n) = frame(&[]);
        assert_eq!(f[..n], [0x01, 0x00]);
    }

    #[test]
    fn round_trips_every_length_and_zero_pattern() {
        for len in 1..=MAX_DATAGRAM_LEN {
            for pattern in 0u8..4 {
                let data: Vec<u8> = (0..len)
                    .map(|i| match pattern {
                        0 => 0,
                        1 => (i % 251) as u8 + 1,
                        2 => (i % 3) as u8,
                        _ => (i * 37 % 256) as u8,
                    })
                    .collect();
                let (f, n) = frame(&data);
                assert_eq!(n, len + 2);
                assert!(!f[..n - 1].contains(&0), "len {len} pattern {pattern}");
                let mut rx = FrameDecoder::new();
                assert_eq!(feed(&mut rx, &f[..n]), Some(Ok(data)));
            }
        }
    }

    #[test]
    fn broken_codes_are_cobs_errors_and_the_next_frame_decodes() {
        let mut rx = FrameDecoder::new();
        // A code past the end, a 0xFF code (254 bytes said, 2 there), then a good frame.
        assert_eq!(
            feed(&mut rx, &[0x05, 0x01, 0x02, 0x00]),
            Some(Err(FrameError::Cobs))
        );
        assert_eq!(
            feed(&mut rx, &[0xFF, 0x01, 0x02, 0x00]),
            Some(Err(FrameError::Cobs))
        );
        assert_eq!(
            feed(&mut rx, &[0x02, 0x11, 0x01, 0x00]),
            Some(Ok(vec![0x11, 0x00]))
        );
        assert_eq!(
            FrameError::from(corncobs::CobsError::Corrupt),
            FrameError::Cobs
        );
        // One byte more than the longest frame before the delimiter.
        let mut long = vec![0x01; MAX_FRAME_LEN];
        long.push(0);
        assert_eq!(
            feed(&mut rx, &long),
            Some(Err(FrameError::TooLong {
                max: MAX_FRAME_LEN - 1
            }))
        );
        assert_eq!(rx.pending(), 0);
    }

    #[test]
    fn refuses_what_it_cannot_frame() {
        let mut out = [0u8; 4];
        assert_eq!(
            encode_frame(&[1, 2, 3], &mut out),
            Err(FrameError::Buffer {
                needed: 5,
                available: 4
            })
        );
        let mut big = [0u8; 128];
        assert!(encode_frame(&[1; MAX_DATAGRAM_LEN + 1], &mut big).is_err());
    }
}
