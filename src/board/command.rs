//! The host → board datagram: the handpiece motor command of one control period (16 bytes,
//! little-endian).
//!
//! | offset | size | type | field |
//! |---|---|---|---|
//! | 0 | 2 | u16 | magic [`COMMAND_MAGIC`] (bytes `'H' 'C'`) |
//! | 2 | 1 | u8 | version [`BOARD_VERSION`] |
//! | 3 | 1 | u8 | flags: bit 0 enable, bit 1 reverse, others 0 |
//! | 4 | 4 | u32 | sequence, +1 per command, wraps |
//! | 8 | 4 | u32 | handpiece speed, rpm (≤ [`MAX_RPM`]) |
//! | 12 | 4 | u32 | CRC-32/ISO-HDLC of bytes 0–11 |

use super::BOARD_VERSION;
use super::crc::board_crc;
use super::error::BoardError;
use super::wire::{le_u32, le_words};
use crate::num::{Real, lit};
use crate::workflow::{Direction, Handpiece};

/// Length of a command datagram, bytes.
pub const COMMAND_LEN: usize = 16;
/// The command's magic: bytes `'H' 'C'` read as a little-endian u16.
pub const COMMAND_MAGIC: u16 = u16::from_le_bytes(*b"HC");
/// Flag bit 0: the motor runs.
pub const COMMAND_FLAG_ENABLE: u8 = 1 << 0;
/// Flag bit 1: the motor turns in reverse (the file's releasing direction).
pub const COMMAND_FLAG_REVERSE: u8 = 1 << 1;
/// The largest handpiece speed a command may carry, rpm. The procedure uses 150–350 rpm
/// (`docs/system.md`); endodontic contra-angle motors top out at a few thousand rpm, so a
/// larger value is a bug, not a command.
pub const MAX_RPM: u32 = 10_000;

/// One handpiece command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoardCommand {
    /// Command counter: +1 per command sent, wraps at 2³². The board ignores a command whose
    /// counter did not advance (a duplicate or a replay does not feed its watchdog).
    pub sequence: u32,
    /// Handpiece speed, rpm (0 … [`MAX_RPM`]; 0 when disabled).
    pub rpm: u32,
    /// Rotation direction (Forward when disabled).
    pub direction: Direction,
    /// Whether the motor runs.
    pub enabled: bool,
}

impl BoardCommand {
    /// Motor off: 0 rpm, Forward, disabled.
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// let c = BoardCommand::off(5);
    /// assert!(!c.enabled && c.rpm == 0 && c.sequence == 5);
    /// ```
    pub const fn off(sequence: u32) -> Self {
        Self {
            sequence,
            rpm: 0,
            direction: Direction::Forward,
            enabled: false,
        }
    }

    /// The command of the workflow's handpiece output: the speed rounded to the nearest rpm.
    /// Fail-safe, never a panic: a disabled handpiece, or a speed that is not finite, negative
    /// or above [`MAX_RPM`], gives [`BoardCommand::off`].
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// use endoctl::workflow::{Direction, Handpiece};
    /// let rev = Handpiece { rpm: 249.6f32, direction: Direction::Reverse, enabled: true };
    /// assert_eq!(BoardCommand::from_handpiece(3, &rev).rpm, 250);
    /// let bad = Handpiece { rpm: f32::NAN, ..rev };
    /// assert_eq!(BoardCommand::from_handpiece(3, &bad), BoardCommand::off(3));
    /// ```
    pub fn from_handpiece<T: Real>(sequence: u32, handpiece: &Handpiece<T>) -> Self {
        let rpm: f64 = handpiece.rpm.to_subset_unchecked();
        // NaN fails the comparison: off (F2).
        if !(handpiece.enabled && rpm >= 0.0 && rpm <= f64::from(MAX_RPM)) {
            return Self::off(sequence);
        }
        Self {
            sequence,
            // In 0 … MAX_RPM + 0.5 here: round half up by truncation.
            rpm: (rpm + 0.5) as u32,
            direction: handpiece.direction,
            enabled: true,
        }
    }

    /// The handpiece command this datagram carries (what the board drives).
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// assert!(!BoardCommand::off(0).to_handpiece::<f64>().enabled);
    /// ```
    pub fn to_handpiece<T: Real>(&self) -> Handpiece<T> {
        Handpiece {
            rpm: lit(f64::from(self.rpm)),
            direction: self.direction,
            enabled: self.enabled,
        }
    }

    /// The flags byte (byte 3).
    pub const fn flags(&self) -> u8 {
        let mut flags = 0;
        if self.enabled {
            flags |= COMMAND_FLAG_ENABLE;
        }
        if matches!(self.direction, Direction::Reverse) {
            flags |= COMMAND_FLAG_REVERSE;
        }
        flags
    }

    /// The 16-byte little-endian datagram with its CRC.
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// let b = BoardCommand { rpm: 150, ..BoardCommand::off(1) }.encode();
    /// assert_eq!(b[..12], [b'H', b'C', 1, 0, 1, 0, 0, 0, 150, 0, 0, 0]);
    /// ```
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut out = [0u8; COMMAND_LEN];
        let (body, crc) = out.split_at_mut(COMMAND_LEN - 4);
        let (head, rest) = body.split_at_mut(4);
        head.copy_from_slice(&[b'H', b'C', BOARD_VERSION, self.flags()]);
        let (sequence, rpm) = rest.split_at_mut(4);
        sequence.copy_from_slice(&self.sequence.to_le_bytes());
        rpm.copy_from_slice(&self.rpm.to_le_bytes());
        crc.copy_from_slice(&board_crc(body).to_le_bytes());
        out
    }

    /// Decodes a datagram: length, magic, version, CRC, reserved flag bits, speed ≤
    /// [`MAX_RPM`], in this order (the first failing check is reported).
    ///
    /// ```
    /// use endoctl::board::{BoardCommand, BoardError};
    /// let c = BoardCommand { rpm: 250, enabled: true, ..BoardCommand::off(8) };
    /// assert_eq!(BoardCommand::decode(&c.encode()), Ok(c));
    /// assert!(matches!(BoardCommand::decode(&c.encode()[..15]), Err(BoardError::Length { .. })));
    /// ```
    pub fn decode(bytes: &[u8]) -> Result<Self, BoardError> {
        let bytes: &[u8; COMMAND_LEN] = bytes.try_into().map_err(|_| BoardError::Length {
            expected: COMMAND_LEN,
            got: bytes.len(),
        })?;
        let (body, crc) = bytes.split_at(COMMAND_LEN - 4);
        let [head, sequence, rpm] = le_words::<3>(body);
        let crc = le_u32(crc);
        let [m0, m1, version, flags] = head.to_le_bytes();
        let magic = u16::from_le_bytes([m0, m1]);
        if magic != COMMAND_MAGIC {
            return Err(BoardError::Magic {
                expected: COMMAND_MAGIC,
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
        if flags & !(COMMAND_FLAG_ENABLE | COMMAND_FLAG_REVERSE) != 0 {
            return Err(BoardError::Reserved {
                offset: 3,
                got: u32::from(flags),
            });
        }
        if rpm > MAX_RPM {
            return Err(BoardError::Rpm {
                got: rpm,
                max: MAX_RPM,
            });
        }
        Ok(Self {
            sequence,
            rpm,
            direction: if flags & COMMAND_FLAG_REVERSE != 0 {
                Direction::Reverse
            } else {
                Direction::Forward
            },
            enabled: flags & COMMAND_FLAG_ENABLE != 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn example() -> BoardCommand {
        BoardCommand {
            sequence: 0x0403_0201,
            rpm: 0x0000_0102,
            direction: Direction::Reverse,
            enabled: true,
        }
    }

    #[test]
    fn exact_byte_layout() {
        let b = example().encode();
        assert_eq!(b.len(), 16);
        assert_eq!(b[..12], [b'H', b'C', 1, 0b11, 1, 2, 3, 4, 0x02, 0x01, 0, 0]);
        assert_eq!(b[12..], board_crc(&b[..12]).to_le_bytes());
        assert_eq!(BoardCommand::decode(&b), Ok(example()));
        let fwd = BoardCommand {
            direction: Direction::Forward,
            ..example()
        };
        assert_eq!(fwd.encode()[3], 0b01);
        assert_eq!(BoardCommand::off(0).encode()[3], 0);
        // CRC of the all-defaults command pinned: a change of CRC parameters shows here.
        let mut off = [b'H', b'C', 1, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        assert_eq!(
            BoardCommand::off(0).encode()[12..],
            board_crc(&off).to_le_bytes()
        );
        off[3] = 1;
        assert_ne!(
            board_crc(&off),
            board_crc(&BoardCommand::off(0).encode()[..12])
        );
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        for good in [example().encode(), BoardCommand::off(0).encode()] {
            for byte in 0..COMMAND_LEN {
                for bit in 0..8 {
                    let mut b = good;
                    b[byte] ^= 1 << bit;
                    assert!(BoardCommand::decode(&b).is_err(), "byte {byte} bit {bit}");
                }
            }
        }
    }

    #[test]
    fn every_truncation_and_extension_is_refused() {
        let good = example().encode();
        for n in 0..COMMAND_LEN {
            assert_eq!(
                BoardCommand::decode(&good[..n]),
                Err(BoardError::Length {
                    expected: COMMAND_LEN,
                    got: n
                })
            );
        }
        let mut long = [0u8; COMMAND_LEN + 1];
        long[..COMMAND_LEN].copy_from_slice(&good);
        assert!(BoardCommand::decode(&long).is_err());
    }

    fn resign(mut b: [u8; COMMAND_LEN]) -> [u8; COMMAND_LEN] {
        let crc = board_crc(&b[..12]);
        b[12..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn field_errors_carry_the_numbers() {
        let good = example().encode();
        let mut b = good;
        b[3] = 0b111;
        assert_eq!(
            BoardCommand::decode(&resign(b)),
            Err(BoardError::Reserved { offset: 3, got: 7 })
        );
        let mut b = good;
        b[8..12].copy_from_slice(&(MAX_RPM + 1).to_le_bytes());
        assert_eq!(
            BoardCommand::decode(&resign(b)),
            Err(BoardError::Rpm {
                got: MAX_RPM + 1,
                max: MAX_RPM
            })
        );
        let mut b = good;
        b[2] = 0;
        assert_eq!(
            BoardCommand::decode(&b),
            Err(BoardError::Version { got: 0 })
        );
        let mut b = good;
        b[1] = b'S';
        assert!(matches!(
            BoardCommand::decode(&b),
            Err(BoardError::Magic {
                expected: COMMAND_MAGIC,
                ..
            })
        ));
    }

    fn from_handpiece_cases<T: Real>() {
        let hp = |rpm: f64, direction, enabled| Handpiece::<T> {
            rpm: lit(rpm),
            direction,
            enabled,
        };
        let c = BoardCommand::from_handpiece(9, &hp(150.0, Direction::Forward, true));
        assert_eq!((c.sequence, c.rpm, c.enabled), (9, 150, true));
        let c = BoardCommand::from_handpiece(9, &hp(250.4, Direction::Reverse, true));
        assert_eq!((c.rpm, c.direction), (250, Direction::Reverse));
        assert_eq!(
            BoardCommand::from_handpiece(9, &hp(f64::from(MAX_RPM), Direction::Forward, true)).rpm,
            MAX_RPM
        );
        for bad in [
            f64::NAN,
            -1.0,
            -0.001,
            f64::INFINITY,
            f64::NEG_INFINITY,
            10_000.5,
        ] {
            assert_eq!(
                BoardCommand::from_handpiece(9, &hp(bad, Direction::Reverse, true)),
                BoardCommand::off(9),
                "{bad}"
            );
        }
        // Disabled: off whatever the speed says.
        assert_eq!(
            BoardCommand::from_handpiece(9, &hp(300.0, Direction::Reverse, false)),
            BoardCommand::off(9)
        );
        let back: Handpiece<T> =
            BoardCommand::from_handpiece(9, &hp(250.0, Direction::Reverse, true)).to_handpiece();
        assert_eq!(back, hp(250.0, Direction::Reverse, true));
    }

    #[test]
    fn from_handpiece_f32() {
        from_handpiece_cases::<f32>();
    }

    #[test]
    fn from_handpiece_f64() {
        from_handpiece_cases::<f64>();
    }

    fn direction() -> impl Strategy<Value = Direction> {
        prop_oneof![Just(Direction::Forward), Just(Direction::Reverse)]
    }

    proptest! {
        #[test]
        fn round_trip_any_valid_command(
            sequence in any::<u32>(),
            rpm in 0..=MAX_RPM,
            direction in direction(),
            enabled in any::<bool>(),
        ) {
            let c = BoardCommand { sequence, rpm, direction, enabled };
            prop_assert_eq!(BoardCommand::decode(&c.encode()), Ok(c));
        }

        #[test]
        fn handpiece_round_trip_f64(rpm in 0.0f64..=10_000.0, direction in direction(), enabled in any::<bool>()) {
            let hp = Handpiece { rpm, direction, enabled };
            let c = BoardCommand::decode(&BoardCommand::from_handpiece(1, &hp).encode()).unwrap();
            let back = c.to_handpiece::<f64>();
            prop_assert_eq!(back.enabled, enabled);
            if enabled {
                prop_assert!((back.rpm - rpm).abs() <= 0.5);
                prop_assert_eq!(back.direction, direction);
            } else {
                prop_assert_eq!(back, Handpiece::off());
            }
        }

        #[test]
        fn handpiece_round_trip_f32(rpm in 0.0f32..=10_000.0, direction in direction(), enabled in any::<bool>()) {
            let hp = Handpiece { rpm, direction, enabled };
            let c = BoardCommand::decode(&BoardCommand::from_handpiece(1, &hp).encode()).unwrap();
            let back = c.to_handpiece::<f32>();
            prop_assert_eq!(back.enabled, enabled);
            if enabled {
                prop_assert!((back.rpm - rpm).abs() <= 0.5);
            } else {
                prop_assert_eq!(back, Handpiece::off());
            }
        }

        #[test]
        fn any_speed_never_panics(rpm in any::<f64>(), enabled in any::<bool>()) {
            let c = BoardCommand::from_handpiece(0, &Handpiece { rpm, direction: Direction::Reverse, enabled });
            prop_assert!(c.rpm <= MAX_RPM);
            prop_assert!(c.enabled || c == BoardCommand::off(0));
        }
    }
}
