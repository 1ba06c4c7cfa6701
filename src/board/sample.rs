//! The board → host datagram: one reading of the six string potentiometers (48 bytes,
//! little-endian).
//!
//! | offset | size | type | field |
//! |---|---|---|---|
//! | 0 | 2 | u16 | magic [`SAMPLE_MAGIC`] (bytes `'P' 'S'`) |
//! | 2 | 1 | u8 | version [`BOARD_VERSION`] |
//! | 3 | 1 | u8 | reserved, 0 |
//! | 4 | 4 | u32 | sequence, +1 per sample, wraps |
//! | 8 | 8 | u64 | board time of the sample, µs |
//! | 16 | 24 | 6 × i32 | string lengths s1 … s6, nm |
//! | 40 | 4 | u32 | status ([`BoardStatus`]) |
//! | 44 | 4 | u32 | CRC-32/ISO-HDLC of bytes 0–43 |

use super::BOARD_VERSION;
use super::crc::board_crc;
use super::error::BoardError;
use super::status::BoardStatus;
use super::wire::{le_u32, le_words};
use crate::num::{Real, lit};

/// Length of a sample datagram, bytes.
pub const SAMPLE_LEN: usize = 48;
/// The sample's magic: bytes `'P' 'S'` read as a little-endian u16.
pub const SAMPLE_MAGIC: u16 = u16::from_le_bytes(*b"PS");
/// Nanometres per millimetre: the wire unit of a string length.
pub const NM_PER_MM: f64 = 1e6;

/// One reading of the board: the six string lengths with their status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoardSample {
    /// Sample counter: +1 per sample the board takes (whether or not it reached the host), wraps
    /// at 2³².
    pub sequence: u32,
    /// When the lengths were latched, on the board's free-running clock, µs (not the host's
    /// clock: the receiver stamps each sample at receipt).
    pub board_time_us: u64,
    /// String lengths s1 … s6, nm (resolution 1 nm, range 0 … 2,147,483,647 nm ≈ 2147.48 mm; the
    /// board's real resolution is its ADC's, about 1 µm).
    pub lengths_nm: [i32; 6],
    /// The status word.
    pub status: BoardStatus,
}

impl BoardSample {
    /// A sample from lengths in mm (string s1 first), each rounded to the nearest nm; refused
    /// when a length is not finite or outside 0 … 2147.48 mm.
    ///
    /// ```
    /// use endoctl::board::{BoardSample, BoardStatus};
    /// let s = BoardSample::from_lengths_mm(1, 2_000, &[120.5f32, 110.0, 100.0, 90.0, 80.0, 70.25], BoardStatus::OK)?;
    /// assert_eq!(s.lengths_nm[0], 120_500_000);
    /// assert!(BoardSample::from_lengths_mm(1, 0, &[-1.0f64; 6], BoardStatus::OK).is_err());
    /// # Ok::<(), endoctl::board::BoardError>(())
    /// ```
    pub fn from_lengths_mm<T: Real>(
        sequence: u32,
        board_time_us: u64,
        lengths_mm: &[T; 6],
        status: BoardStatus,
    ) -> Result<Self, BoardError> {
        let mut lengths_nm = [0i32; 6];
        for ((string, nm), &mm) in (0u8..).zip(lengths_nm.iter_mut()).zip(lengths_mm) {
            // Through f64: an f32 length in mm has only 24 bits, so scale after widening.
            let wide: f64 = mm.to_subset_unchecked();
            let scaled = wide * NM_PER_MM;
            // NaN fails both comparisons (F2); [-0.5, i32::MAX + 0.5) rounds into range.
            if !(scaled >= -0.5 && scaled < f64::from(i32::MAX) + 0.5) {
                return Err(BoardError::LengthRange {
                    string,
                    mm: wide as f32,
                });
            }
            // Round half up (non-negative after the +0.5; `as` truncates toward zero).
            *nm = (scaled + 0.5) as i32;
        }
        Ok(Self {
            sequence,
            board_time_us,
            lengths_nm,
            status,
        })
    }

    /// The string lengths s1 … s6 in mm (exact to the nearest `T`).
    ///
    /// ```
    /// use endoctl::board::BoardSample;
    /// let s = BoardSample { lengths_nm: [1_500_000; 6], ..Default::default() };
    /// assert_eq!(s.lengths_mm::<f32>(), [1.5; 6]);
    /// ```
    pub fn lengths_mm<T: Real>(&self) -> [T; 6] {
        self.lengths_nm.map(|nm| lit(f64::from(nm) / NM_PER_MM))
    }

    /// The 48-byte little-endian datagram with its CRC.
    ///
    /// ```
    /// use endoctl::board::{BoardSample, SAMPLE_LEN};
    /// let bytes = BoardSample { sequence: 1, ..Default::default() }.encode();
    /// assert_eq!((bytes.len(), &bytes[0..3], bytes[4]), (SAMPLE_LEN, &b"PS\x01"[..], 1));
    /// ```
    pub fn encode(&self) -> [u8; SAMPLE_LEN] {
        let mut out = [0u8; SAMPLE_LEN];
        let (body, crc) = out.split_at_mut(SAMPLE_LEN - 4);
        let (head, rest) = body.split_at_mut(4);
        head.copy_from_slice(&[b'P', b'S', BOARD_VERSION, 0]);
        let (sequence, rest) = rest.split_at_mut(4);
        sequence.copy_from_slice(&self.sequence.to_le_bytes());
        let (time, rest) = rest.split_at_mut(8);
        time.copy_from_slice(&self.board_time_us.to_le_bytes());
        let (lengths, status) = rest.split_at_mut(24);
        for (chunk, nm) in lengths.chunks_exact_mut(4).zip(self.lengths_nm) {
            chunk.copy_from_slice(&nm.to_le_bytes());
        }
        status.copy_from_slice(&self.status.bits().to_le_bytes());
        crc.copy_from_slice(&board_crc(body).to_le_bytes());
        out
    }

    /// Decodes a datagram: length, magic, version, CRC, reserved byte, lengths ≥ 0, reserved
    /// status bits, in this order (the first failing check is reported).
    ///
    /// ```
    /// use endoctl::board::{BoardError, BoardSample};
    /// let mut bytes = BoardSample { sequence: 9, lengths_nm: [80_000_000; 6], ..Default::default() }.encode();
    /// assert_eq!(BoardSample::decode(&bytes)?.sequence, 9);
    /// bytes[20] ^= 1;
    /// assert!(matches!(BoardSample::decode(&bytes), Err(BoardError::Crc { .. })));
    /// # Ok::<(), BoardError>(())
    /// ```
    pub fn decode(bytes: &[u8]) -> Result<Self, BoardError> {
        let bytes: &[u8; SAMPLE_LEN] = bytes.try_into().map_err(|_| BoardError::Length {
            expected: SAMPLE_LEN,
            got: bytes.len(),
        })?;
        let (body, crc) = bytes.split_at(SAMPLE_LEN - 4);
        let words = le_words::<11>(body);
        let crc = le_u32(crc);
        let [
            head,
            sequence,
            time_lo,
            time_hi,
            l0,
            l1,
            l2,
            l3,
            l4,
            l5,
            status,
        ] = words;
        let [m0, m1, version, reserved] = head.to_le_bytes();
        let magic = u16::from_le_bytes([m0, m1]);
        if magic != SAMPLE_MAGIC {
            return Err(BoardError::Magic {
                expected: SAMPLE_MAGIC,
                got: magic,
            });
        }
        if version != BOARD_VERSION {
            return Err(BoardError::Version { got: version });
        }
        let computed = board_crc(body);
        if computed != crc {
            return Err(BoardError::Crc {
                expected: crc,
                computed,
            });
        }
        if reserved != 0 {
            return Err(BoardError::Reserved {
                offset: 3,
                got: u32::from(reserved),
            });
        }
        let lengths_nm = [l0, l1, l2, l3, l4, l5].map(|w| w as i32);
        if let Some((string, &nm)) = (0u8..).zip(&lengths_nm).find(|(_, nm)| **nm < 0) {
            return Err(BoardError::NegativeLength { string, nm });
        }
        Ok(Self {
            sequence,
            board_time_us: u64::from(time_lo) | (u64::from(time_hi) << 32),
            lengths_nm,
            status: BoardStatus::from_bits(status)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn example() -> BoardSample {
        BoardSample {
            sequence: 0x0403_0201,
            board_time_us: 0x0C0B_0A09_0807_0605,
            lengths_nm: [100_000_000, 1, i32::MAX, 0, 0x1234_5678, 250_000_000],
            status: BoardStatus::OK.with_adc_fault(1).with_motor_watchdog(true),
        }
    }

    #[test]
    fn exact_byte_layout() {
        let b = example().encode();
        assert_eq!(b.len(), 48);
        assert_eq!(b[0..4], [b'P', b'S', 1, 0]);
        assert_eq!(b[4..8], [1, 2, 3, 4]);
        assert_eq!(b[8..16], [5, 6, 7, 8, 9, 10, 11, 12]);
        assert_eq!(b[16..20], 100_000_000i32.to_le_bytes());
        assert_eq!(b[20..24], [1, 0, 0, 0]);
        assert_eq!(b[24..28], [0xff, 0xff, 0xff, 0x7f]);
        assert_eq!(b[28..32], [0; 4]);
        assert_eq!(b[32..36], [0x78, 0x56, 0x34, 0x12]);
        assert_eq!(b[36..40], 250_000_000i32.to_le_bytes());
        assert_eq!(b[40..44], [0x02, 0x00, 0x02, 0x00]);
        assert_eq!(b[44..48], board_crc(&b[..44]).to_le_bytes());
        assert_eq!(BoardSample::decode(&b), Ok(example()));
    }

    // A datagram built by hand from the table (not by `encode`) decodes to the same fields: the
    // layout is pinned independently of the encoder.
    #[test]
    fn hand_built_datagram_decodes() {
        let mut b = [0u8; 48];
        b[..4].copy_from_slice(b"PS\x01\x00");
        b[4..8].copy_from_slice(&7u32.to_le_bytes());
        b[8..16].copy_from_slice(&2_000u64.to_le_bytes());
        for (i, chunk) in b[16..40].chunks_exact_mut(4).enumerate() {
            chunk.copy_from_slice(&((i as i32 + 1) * 10_000_000).to_le_bytes());
        }
        b[40..44].copy_from_slice(&(1u32 << 16).to_le_bytes());
        let crc = board_crc(&b[..44]);
        b[44..].copy_from_slice(&crc.to_le_bytes());
        let s = BoardSample::decode(&b).unwrap();
        assert_eq!(s.sequence, 7);
        assert_eq!(s.board_time_us, 2_000);
        assert_eq!(s.lengths_mm::<f64>(), [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        assert!(s.status.board_fault());
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        let good = example().encode();
        for byte in 0..SAMPLE_LEN {
            for bit in 0..8 {
                let mut b = good;
                b[byte] ^= 1 << bit;
                assert!(BoardSample::decode(&b).is_err(), "byte {byte} bit {bit}");
            }
        }
    }

    #[test]
    fn every_truncation_and_extension_is_refused() {
        let good = example().encode();
        for n in 0..SAMPLE_LEN {
            assert_eq!(
                BoardSample::decode(&good[..n]),
                Err(BoardError::Length {
                    expected: SAMPLE_LEN,
                    got: n
                })
            );
        }
        let mut long = [0u8; SAMPLE_LEN + 1];
        long[..SAMPLE_LEN].copy_from_slice(&good);
        assert!(matches!(
            BoardSample::decode(&long),
            Err(BoardError::Length { got: 49, .. })
        ));
    }

    /// Re-signs a datagram whose body was edited, so that the field checks behind the CRC run.
    fn resign(mut b: [u8; SAMPLE_LEN]) -> [u8; SAMPLE_LEN] {
        let crc = board_crc(&b[..44]);
        b[44..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn field_errors_carry_the_numbers() {
        let good = example().encode();
        let mut b = good;
        b[0] = b'X';
        assert_eq!(
            BoardSample::decode(&b),
            Err(BoardError::Magic {
                expected: SAMPLE_MAGIC,
                got: u16::from_le_bytes([b'X', b'S'])
            })
        );
        let mut b = good;
        b[2] = 2;
        assert_eq!(BoardSample::decode(&b), Err(BoardError::Version { got: 2 }));
        let mut b = good;
        b[44] ^= 0xff;
        let computed = board_crc(&good[..44]);
        assert_eq!(
            BoardSample::decode(&b),
            Err(BoardError::Crc {
                expected: computed ^ 0xff,
                computed
            })
        );
        let mut b = good;
        b[3] = 5;
        assert_eq!(
            BoardSample::decode(&resign(b)),
            Err(BoardError::Reserved { offset: 3, got: 5 })
        );
        let mut b = good;
        b[28..32].copy_from_slice(&(-3i32).to_le_bytes());
        assert_eq!(
            BoardSample::decode(&resign(b)),
            Err(BoardError::NegativeLength { string: 3, nm: -3 })
        );
        let mut b = good;
        b[43] = 0x80;
        assert!(matches!(
            BoardSample::decode(&resign(b)),
            Err(BoardError::Reserved { offset: 40, .. })
        ));
        // A command is not a sample.
        assert!(matches!(
            BoardSample::decode(&[b'H', b'C', 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
            Err(BoardError::Length { .. })
        ));
    }

    #[test]
    fn from_mm_refuses_what_does_not_fit() {
        let ok = [1.0f64; 6];
        let s = |l: &[f64; 6]| BoardSample::from_lengths_mm(0, 0, l, BoardStatus::OK);
        assert!(s(&ok).is_ok());
        for (i, bad) in [f64::NAN, -0.001, 2147.484, f64::INFINITY]
            .into_iter()
            .enumerate()
        {
            let mut l = ok;
            l[i + 1] = bad;
            assert!(
                matches!(s(&l), Err(BoardError::LengthRange { string, .. }) if usize::from(string) == i + 1),
                "{bad}"
            );
        }
        // The edges: 0 and i32::MAX nm; half a nanometre rounds up.
        let edge = s(&[0.0, -0.0, 2147.483647, 1e-6, 0.5e-6, 0.49e-6]).unwrap();
        assert_eq!(edge.lengths_nm, [0, 0, i32::MAX, 1, 1, 0]);
    }

    proptest! {
        #[test]
        fn round_trip_any_valid_sample(
            sequence in any::<u32>(),
            board_time_us in any::<u64>(),
            lengths_nm in proptest::array::uniform6(0..=i32::MAX),
            status in any::<u32>(),
        ) {
            let s = BoardSample {
                sequence,
                board_time_us,
                lengths_nm,
                status: BoardStatus::from_bits(status & crate::board::STATUS_DEFINED).unwrap(),
            };
            prop_assert_eq!(BoardSample::decode(&s.encode()), Ok(s));
        }

        #[test]
        fn lengths_round_trip_f64(mm in proptest::array::uniform6(0.0f64..2000.0)) {
            let s = BoardSample::from_lengths_mm(0, 0, &mm, BoardStatus::OK).unwrap();
            let back = BoardSample::decode(&s.encode()).unwrap().lengths_mm::<f64>();
            for (a, b) in mm.iter().zip(back) {
                prop_assert!((a - b).abs() <= 0.5e-6 + 1e-12, "{} {}", a, b);
            }
        }

        #[test]
        fn lengths_round_trip_f32(mm in proptest::array::uniform6(0.0f32..2000.0)) {
            let s = BoardSample::from_lengths_mm(0, 0, &mm, BoardStatus::OK).unwrap();
            let back = BoardSample::decode(&s.encode()).unwrap().lengths_mm::<f32>();
            for (a, b) in mm.iter().zip(back) {
                // The nm rounding (0.5e-6 mm) is below f32's resolution at these lengths, so
                // the length comes back as the nearest f32: within half an ulp plus 1 nm.
                prop_assert!((a - b).abs() <= a.abs() * f32::EPSILON + 1e-6, "{} {}", a, b);
            }
        }

        #[test]
        fn arbitrary_bytes_never_panic_and_round_trip(bytes in proptest::collection::vec(any::<u8>(), 40..56)) {
            if let Ok(s) = BoardSample::decode(&bytes) {
                prop_assert_eq!(&s.encode()[..], &bytes[..]);
            }
        }
    }
}
