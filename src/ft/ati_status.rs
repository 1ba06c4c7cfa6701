//! The ATI EtherCAT F/T status word (object 0x6010).

/// Bit 31: the sensor has an active fault.
pub const STATUS_FAULT: u32 = 1 << 31;
/// Bit 30: saturation, the sensing range is exceeded on some gauge.
pub const STATUS_SATURATION: u32 = 1 << 30;
/// Bit 29: calibration checksum error.
pub const STATUS_CHECKSUM: u32 = 1 << 29;
/// Bit 28: simulated error (set on request for testing the host's handling).
pub const STATUS_SIMULATED: u32 = 1 << 28;
/// The product-specific low bits (0–27), kept raw.
pub const STATUS_PRODUCT_MASK: u32 = (1 << 28) - 1;

/// The status word, decoded on demand; the raw word is kept.
///
/// A reading is usable only if [`AtiStatus::is_healthy`]: saturation, a fault, a calibration
/// checksum error or a simulated error all invalidate it (F6). The product-specific low bits
/// (EtherCAT F/T: 0 monitor condition, 1 supply out of range, 3 bridge voltage, 4 bridge current,
/// 5 DPOT, 6 EEPROM, 7 DAC) are reported raw and do not by themselves invalidate a reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AtiStatus(u32);

impl AtiStatus {
    /// Wraps a raw status word.
    ///
    /// ```
    /// use endoctl::ft::AtiStatus;
    /// let s = AtiStatus::from_raw(0x4000_0002);
    /// assert!(s.saturated() && !s.fault() && s.product_bits() == 2);
    /// assert!(!s.is_healthy());
    /// ```
    pub const fn from_raw(raw: u32) -> Self {
        Self(raw)
    }

    /// The raw word.
    pub const fn raw(self) -> u32 {
        self.0
    }

    /// Bit 31: active fault.
    pub const fn fault(self) -> bool {
        self.0 & STATUS_FAULT != 0
    }

    /// Bit 30: saturation / sensing range exceeded.
    pub const fn saturated(self) -> bool {
        self.0 & STATUS_SATURATION != 0
    }

    /// Bit 29: calibration checksum error.
    pub const fn checksum_error(self) -> bool {
        self.0 & STATUS_CHECKSUM != 0
    }

    /// Bit 28: simulated error.
    pub const fn simulated_error(self) -> bool {
        self.0 & STATUS_SIMULATED != 0
    }

    /// Bits 0–27, product-specific, raw.
    pub const fn product_bits(self) -> u32 {
        self.0 & STATUS_PRODUCT_MASK
    }

    /// A fault-class condition: fault, checksum error or simulated error (not saturation).
    pub const fn faulted(self) -> bool {
        self.fault() || self.checksum_error() || self.simulated_error()
    }

    /// None of bits 28–31 is set.
    pub const fn is_healthy(self) -> bool {
        self.0 & !STATUS_PRODUCT_MASK == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bit() {
        assert!(AtiStatus::from_raw(STATUS_FAULT).fault());
        assert!(AtiStatus::from_raw(STATUS_SATURATION).saturated());
        assert!(AtiStatus::from_raw(STATUS_CHECKSUM).checksum_error());
        assert!(AtiStatus::from_raw(STATUS_SIMULATED).simulated_error());
        for bit in 28..32 {
            assert!(!AtiStatus::from_raw(1 << bit).is_healthy());
        }
        let low = AtiStatus::from_raw(0x0fff_ffff);
        assert!(low.is_healthy() && !low.faulted());
        assert_eq!(low.product_bits(), 0x0fff_ffff);
        assert!(!AtiStatus::from_raw(STATUS_SATURATION).faulted());
    }
}
