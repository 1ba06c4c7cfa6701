//! The ATI EtherCAT F/T process images: the 32-byte input image (sensor → host) and the 8-byte
//! output image (host → sensor), both little-endian as EtherCAT sends them.
//!
//! | input bytes | object | meaning |
//! |---|---|---|
//! | 0..24 | 0x6000:01..06 | Fx, Fy, Fz, Tx, Ty, Tz in counts (i32) |
//! | 24..28 | 0x6010:00 | status code (u32, see [`AtiStatus`]) |
//! | 28..32 | 0x6020:00 | sample counter (u32, +1 per new sample, wraps) |
//!
//! | output bytes | object | meaning |
//! |---|---|---|
//! | 0..4 | 0x7010:01 | Control 1: bit 0 bias, bits 8–11 calibration select |
//! | 4..8 | 0x7010:02 | Control 2 (always 0) |

use core::fmt;

use super::ati_status::AtiStatus;

/// Length of the input image (TxPDO 0x1A00), bytes.
pub const INPUT_LEN: usize = 32;
/// Length of the output image (RxPDO 0x1601), bytes.
pub const OUTPUT_LEN: usize = 8;
/// Control 1 bit 0: bias (tare) the sensor while set.
pub const CONTROL1_BIAS: u32 = 1;
/// Control 1 bits 8–11: calibration select (shift).
pub const CONTROL1_CALIBRATION_SHIFT: u32 = 8;
/// The largest calibration index (bits 8–11).
pub const MAX_CALIBRATION: u8 = 15;

/// A process image or record of the wrong length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PdoError {
    /// The buffer is not the image's length.
    Length {
        /// Bytes the image has.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// A calibration index above [`MAX_CALIBRATION`].
    Calibration {
        /// The requested index.
        index: u8,
    },
}

impl fmt::Display for PdoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Length { expected, got } => {
                write!(f, "ATI process image: expected {expected} bytes, got {got}")
            }
            Self::Calibration { index } => write!(
                f,
                "ATI calibration select {index} out of range (0..={MAX_CALIBRATION})"
            ),
        }
    }
}

impl core::error::Error for PdoError {}

/// The decoded input image: raw counts, status and sample counter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AtiInputs {
    /// Fx, Fy, Fz, Tx, Ty, Tz in sensor counts, in the sensor's own frame and sign convention
    /// (scale with [`AtiScaling`](super::AtiScaling)).
    pub counts: [i32; 6],
    /// The status word (0x6010).
    pub status: AtiStatus,
    /// The sample counter (0x6020): +1 per new sample, wraps at 2³².
    pub sample_counter: u32,
}

fn le_u32(bytes: &[u8]) -> u32 {
    let mut word = [0u8; 4];
    for (dst, src) in word.iter_mut().zip(bytes) {
        *dst = *src;
    }
    u32::from_le_bytes(word)
}

impl AtiInputs {
    /// Decodes the 32-byte input image; any other length is an error.
    ///
    /// ```
    /// use endoctl::ft::AtiInputs;
    /// let mut image = [0u8; 32];
    /// image[8..12].copy_from_slice(&(-2_000_000i32).to_le_bytes()); // Fz
    /// image[28..32].copy_from_slice(&7u32.to_le_bytes());
    /// let inputs = AtiInputs::decode(&image)?;
    /// assert_eq!((inputs.counts[2], inputs.sample_counter), (-2_000_000, 7));
    /// # Ok::<(), endoctl::ft::PdoError>(())
    /// ```
    pub fn decode(image: &[u8]) -> Result<Self, PdoError> {
        if image.len() != INPUT_LEN {
            return Err(PdoError::Length {
                expected: INPUT_LEN,
                got: image.len(),
            });
        }
        let mut words = [0u32; 8];
        for (word, chunk) in words.iter_mut().zip(image.chunks_exact(4)) {
            *word = le_u32(chunk);
        }
        let [fx, fy, fz, tx, ty, tz, status, sample_counter] = words;
        Ok(Self {
            counts: [fx, fy, fz, tx, ty, tz].map(|w| w as i32),
            status: AtiStatus::from_raw(status),
            sample_counter,
        })
    }

    /// The inverse of [`AtiInputs::decode`] (what the sensor sends; used by tests and fakes).
    ///
    /// ```
    /// use endoctl::ft::{AtiInputs, AtiStatus};
    /// let inputs = AtiInputs { counts: [1, -2, 3, -4, 5, -6], status: AtiStatus::from_raw(0), sample_counter: 9 };
    /// assert_eq!(AtiInputs::decode(&inputs.encode()), Ok(inputs));
    /// ```
    pub fn encode(&self) -> [u8; INPUT_LEN] {
        let mut image = [0u8; INPUT_LEN];
        let words = [
            self.counts[0] as u32,
            self.counts[1] as u32,
            self.counts[2] as u32,
            self.counts[3] as u32,
            self.counts[4] as u32,
            self.counts[5] as u32,
            self.status.raw(),
            self.sample_counter,
        ];
        for (chunk, word) in image.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&word.to_le_bytes());
        }
        image
    }
}

/// The output image: Control 1 (bias bit, calibration select) and Control 2 (always 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AtiOutputs {
    bias: bool,
    calibration: u8,
}

impl AtiOutputs {
    /// Outputs selecting calibration `calibration` (0–15), bias bit clear.
    ///
    /// ```
    /// use endoctl::ft::AtiOutputs;
    /// let out = AtiOutputs::new(1)?.with_bias(true);
    /// assert_eq!(out.encode(), [0x01, 0x01, 0, 0, 0, 0, 0, 0]);
    /// assert!(AtiOutputs::new(16).is_err());
    /// # Ok::<(), endoctl::ft::PdoError>(())
    /// ```
    pub const fn new(calibration: u8) -> Result<Self, PdoError> {
        if calibration > MAX_CALIBRATION {
            return Err(PdoError::Calibration { index: calibration });
        }
        Ok(Self {
            bias: false,
            calibration,
        })
    }

    /// The same outputs with the bias bit set or cleared.
    pub const fn with_bias(self, bias: bool) -> Self {
        Self { bias, ..self }
    }

    /// Whether the bias bit is set.
    pub const fn bias(&self) -> bool {
        self.bias
    }

    /// The calibration index (0–15).
    pub const fn calibration(&self) -> u8 {
        self.calibration
    }

    /// Control 1 as a word.
    pub const fn control1(&self) -> u32 {
        (self.bias as u32) | ((self.calibration as u32) << CONTROL1_CALIBRATION_SHIFT)
    }

    /// The 8-byte output image (Control 1, then Control 2 = 0, little-endian).
    pub fn encode(&self) -> [u8; OUTPUT_LEN] {
        let mut image = [0u8; OUTPUT_LEN];
        for (dst, src) in image.iter_mut().zip(self.control1().to_le_bytes()) {
            *dst = src;
        }
        image
    }

    /// Decodes an output image (what the sensor sees; used by fakes and tests). Control 1 bits
    /// other than bias and calibration select, and Control 2, are ignored.
    ///
    /// ```
    /// use endoctl::ft::AtiOutputs;
    /// let out = AtiOutputs::decode(&[0x01, 0x03, 0, 0, 0, 0, 0, 0])?;
    /// assert!(out.bias() && out.calibration() == 3);
    /// # Ok::<(), endoctl::ft::PdoError>(())
    /// ```
    pub fn decode(image: &[u8]) -> Result<Self, PdoError> {
        if image.len() != OUTPUT_LEN {
            return Err(PdoError::Length {
                expected: OUTPUT_LEN,
                got: image.len(),
            });
        }
        let control1 = le_u32(image.get(0..4).unwrap_or(&[]));
        Ok(Self {
            bias: control1 & CONTROL1_BIAS != 0,
            calibration: ((control1 >> CONTROL1_CALIBRATION_SHIFT) & 0x0f) as u8,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_little_endian_words() {
        let mut image = [0u8; INPUT_LEN];
        image[0..4].copy_from_slice(&[0x01, 0x02, 0x03, 0x04]);
        image[20..24].copy_from_slice(&(-1i32).to_le_bytes());
        image[24..28].copy_from_slice(&0x8000_0001u32.to_le_bytes());
        image[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        let inputs = AtiInputs::decode(&image).unwrap();
        assert_eq!(inputs.counts[0], 0x0403_0201);
        assert_eq!(inputs.counts[5], -1);
        assert!(inputs.status.fault());
        assert_eq!(inputs.sample_counter, u32::MAX);
        assert_eq!(inputs.encode(), image);
    }

    #[test]
    fn wrong_lengths_are_refused() {
        assert_eq!(
            AtiInputs::decode(&[0; 31]),
            Err(PdoError::Length {
                expected: 32,
                got: 31
            })
        );
        assert!(AtiInputs::decode(&[0; 33]).is_err());
        assert!(AtiOutputs::decode(&[0; 7]).is_err());
    }

    #[test]
    fn control_word_bits() {
        let out = AtiOutputs::new(15).unwrap();
        assert_eq!(out.control1(), 0x0f00);
        assert_eq!(out.with_bias(true).control1(), 0x0f01);
        assert_eq!(out.encode()[4..], [0, 0, 0, 0]);
        assert_eq!(
            AtiOutputs::new(16),
            Err(PdoError::Calibration { index: 16 })
        );
    }
}
