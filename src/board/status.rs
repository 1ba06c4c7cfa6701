//! The board's status word (a sample's bytes 40–43): which string readings are untrustworthy,
//! whether the board is healthy, whether its motor watchdog has tripped, whether its emergency
//! stop is pressed.

use super::error::BoardError;

/// Bit `STATUS_ADC_FAULT_SHIFT + i` (bits 0–5): string s(i+1)'s ADC channel failed (conversion
/// error, open or shorted wiper): its length is not a measurement.
pub const STATUS_ADC_FAULT_SHIFT: u32 = 0;
/// Bit `STATUS_OUT_OF_RANGE_SHIFT + i` (bits 8–13): string s(i+1) is at or beyond the end of the
/// potentiometer's calibrated travel: its length is clipped, not measured.
pub const STATUS_OUT_OF_RANGE_SHIFT: u32 = 8;
/// Bit 16: the board itself is faulted (failed self-test, reference voltage out of tolerance,
/// missed sampling deadline): none of the lengths is trusted.
pub const STATUS_BOARD_FAULT: u32 = 1 << 16;
/// Bit 17: the motor watchdog has turned the handpiece motor off because no valid command arrived
/// for 3 control periods (cleared by the next valid command). Says nothing about the lengths.
pub const STATUS_MOTOR_WATCHDOG: u32 = 1 << 17;
/// Bit 18: the emergency-stop input wired to the board is pressed (the board has cut the motor;
/// the station halts). Says nothing about the lengths.
pub const STATUS_ESTOP: u32 = 1 << 18;
/// The bits that invalidate a sample's lengths: every ADC-fault and out-of-range bit and the
/// board fault.
pub const STATUS_LENGTH_FAULTS: u32 =
    (0x3F << STATUS_ADC_FAULT_SHIFT) | (0x3F << STATUS_OUT_OF_RANGE_SHIFT) | STATUS_BOARD_FAULT;
/// Every bit version 1 defines; the others are reserved and must be zero.
pub const STATUS_DEFINED: u32 = STATUS_LENGTH_FAULTS | STATUS_MOTOR_WATCHDOG | STATUS_ESTOP;

/// A status word whose reserved bits are zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BoardStatus(u32);

impl BoardStatus {
    /// No bit set: every length measured, board healthy, motor commanded.
    pub const OK: Self = Self(0);

    /// The status of a raw word, refused when a reserved bit is set.
    ///
    /// ```
    /// use endoctl::board::{BoardStatus, STATUS_BOARD_FAULT};
    /// assert!(BoardStatus::from_bits(STATUS_BOARD_FAULT)?.length_fault());
    /// assert!(BoardStatus::from_bits(1 << 31).is_err());
    /// # Ok::<(), endoctl::board::BoardError>(())
    /// ```
    pub const fn from_bits(bits: u32) -> Result<Self, BoardError> {
        if bits & !STATUS_DEFINED != 0 {
            return Err(BoardError::Reserved {
                offset: 40,
                got: bits,
            });
        }
        Ok(Self(bits))
    }

    /// The raw word.
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// This status with string `string`'s (0 = s1 … 5 = s6) ADC-fault bit set (strings ≥ 6 are
    /// ignored).
    ///
    /// ```
    /// use endoctl::board::BoardStatus;
    /// let s = BoardStatus::OK.with_adc_fault(2);
    /// assert_eq!((s.bits(), s.first_string_fault()), (1 << 2, Some(2)));
    /// ```
    pub const fn with_adc_fault(self, string: u8) -> Self {
        if string < 6 {
            Self(self.0 | (1 << (STATUS_ADC_FAULT_SHIFT + string as u32)))
        } else {
            self
        }
    }

    /// This status with string `string`'s (0 = s1 … 5 = s6) out-of-range bit set (strings ≥ 6
    /// are ignored).
    pub const fn with_out_of_range(self, string: u8) -> Self {
        if string < 6 {
            Self(self.0 | (1 << (STATUS_OUT_OF_RANGE_SHIFT + string as u32)))
        } else {
            self
        }
    }

    /// This status with the board-fault bit set.
    pub const fn with_board_fault(self) -> Self {
        Self(self.0 | STATUS_BOARD_FAULT)
    }

    /// This status with the motor-watchdog bit set to `tripped`.
    pub const fn with_motor_watchdog(self, tripped: bool) -> Self {
        if tripped {
            Self(self.0 | STATUS_MOTOR_WATCHDOG)
        } else {
            Self(self.0 & !STATUS_MOTOR_WATCHDOG)
        }
    }

    /// This status with the emergency-stop bit set to `pressed`.
    pub const fn with_estop(self, pressed: bool) -> Self {
        if pressed {
            Self(self.0 | STATUS_ESTOP)
        } else {
            Self(self.0 & !STATUS_ESTOP)
        }
    }

    /// Whether the emergency stop is pressed.
    pub const fn estop(self) -> bool {
        self.0 & STATUS_ESTOP != 0
    }

    /// Whether string `string`'s (0 = s1 … 5 = s6) ADC channel failed.
    pub const fn adc_fault(self, string: u8) -> bool {
        string < 6 && self.0 & (1 << (STATUS_ADC_FAULT_SHIFT + string as u32)) != 0
    }

    /// Whether string `string` (0 = s1 … 5 = s6) is out of its travel.
    pub const fn out_of_range(self, string: u8) -> bool {
        string < 6 && self.0 & (1 << (STATUS_OUT_OF_RANGE_SHIFT + string as u32)) != 0
    }

    /// Whether the board reports itself faulted.
    pub const fn board_fault(self) -> bool {
        self.0 & STATUS_BOARD_FAULT != 0
    }

    /// Whether the motor watchdog has turned the motor off.
    pub const fn motor_watchdog(self) -> bool {
        self.0 & STATUS_MOTOR_WATCHDOG != 0
    }

    /// Whether any bit invalidates the lengths (an ADC fault, a string out of range, the board
    /// fault): such a sample must not reach the tracker (F2).
    pub const fn length_fault(self) -> bool {
        self.0 & STATUS_LENGTH_FAULTS != 0
    }

    /// The first string (0 = s1 … 5 = s6) with an ADC-fault or out-of-range bit, if any.
    pub fn first_string_fault(self) -> Option<u8> {
        (0u8..6).find(|&s| self.adc_fault(s) || self.out_of_range(s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_are_where_the_docs_say() {
        assert_eq!(STATUS_LENGTH_FAULTS, 0x0001_3F3F);
        assert_eq!(STATUS_DEFINED, 0x0007_3F3F);
        let s = BoardStatus::OK.with_out_of_range(5).with_adc_fault(0);
        assert_eq!(s.bits(), (1 << 13) | 1);
        assert!(s.length_fault() && s.adc_fault(0) && s.out_of_range(5));
        assert!(!s.adc_fault(5) && !s.out_of_range(0) && !s.adc_fault(6));
        assert_eq!(s.first_string_fault(), Some(0));
        assert_eq!(BoardStatus::OK.with_adc_fault(6), BoardStatus::OK);
        let w = BoardStatus::OK.with_motor_watchdog(true);
        assert!(w.motor_watchdog() && !w.length_fault());
        assert_eq!(w.with_motor_watchdog(false), BoardStatus::OK);
        assert!(BoardStatus::OK.with_board_fault().length_fault());
        let e = BoardStatus::OK.with_estop(true);
        assert!(e.estop() && !e.length_fault() && !e.motor_watchdog());
        assert_eq!(e.with_estop(false), BoardStatus::OK);
        assert_eq!(BoardStatus::OK.first_string_fault(), None);
    }

    #[test]
    fn reserved_bits_are_refused() {
        for bit in 0..32 {
            let r = BoardStatus::from_bits(1 << bit);
            assert_eq!(r.is_ok(), STATUS_DEFINED & (1 << bit) != 0, "bit {bit}");
        }
    }
}
