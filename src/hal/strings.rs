//! The six PTM string potentiometers read through an ADS131M06 on an
//! [`embedded_hal::spi::SpiDevice`]: counts → string lengths (mm) with a per-channel
//! calibration, the sample time, and validity (F1 for a bad transfer, F3 for a length out of
//! range). The register-level details are in [`ads131m06`](super::ads131m06).

use core::fmt;

use embedded_hal::spi::{Error as _, SpiDevice};

use super::SpiFault;
use super::ads131m06::{
    self as adc, CHANNELS, CODE_MAX, CODE_MIN, FRAME_BYTES, command, mode, reg, status,
};
use crate::controller::{Fault, Sample};
use crate::num::{Real, all_finite};
use crate::num::{lit, to_f32};
use crate::ptm::STRINGS;
use crate::time::{Duration, Instant};

/// One channel's calibration: `length_mm = offset_mm + mm_per_count × code`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ChannelCalibration<T: Real> {
    /// String length at code 0, mm.
    pub offset_mm: T,
    /// Length per ADC code, mm (non-zero; negative when the string shortens as the code rises).
    pub mm_per_count: T,
}

/// Configuration of [`StringPots`]. Build with [`StringPotConfig::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct StringPotConfig<T: Real> {
    /// Per-channel calibration, string s1 (ADC channel 0) first.
    pub calibration: [ChannelCalibration<T>; STRINGS],
    /// Shortest plausible length, mm (below: F3).
    pub min_mm: T,
    /// Longest plausible length, mm (above: F3).
    pub max_mm: T,
    /// Time from the conversion to the read (the ADC's group delay plus the wait for the
    /// read): the sample time is `now − latency`. Default 0.
    pub latency: Duration,
}

impl<T: Real> StringPotConfig<T> {
    /// A configuration with zero latency.
    ///
    /// ```
    /// use endoctl::hal::{ChannelCalibration, StringPotConfig};
    /// let cal = ChannelCalibration { offset_mm: 100.0, mm_per_count: 38.0 / 8_388_608.0 };
    /// let c = StringPotConfig::<f32>::new([cal; 6], 80.0, 140.0);
    /// assert!(c.validate().is_ok());
    /// ```
    pub fn new(calibration: [ChannelCalibration<T>; STRINGS], min_mm: T, max_mm: T) -> Self {
        Self {
            calibration,
            min_mm,
            max_mm,
            latency: Duration::from_micros(0),
        }
    }

    /// Finite calibration, non-zero scale, `min_mm < max_mm` (F14).
    pub fn validate(&self) -> Result<(), StringPotError> {
        for c in &self.calibration {
            if !all_finite([&c.offset_mm, &c.mm_per_count]) {
                return Err(StringPotError::Config {
                    field: "calibration",
                });
            }
            if c.mm_per_count == T::zero() {
                return Err(StringPotError::Config {
                    field: "calibration.mm_per_count",
                });
            }
        }
        if !(self.min_mm.is_finite() && self.max_mm.is_finite() && self.min_mm < self.max_mm) {
            return Err(StringPotError::Config {
                field: "min_mm/max_mm",
            });
        }
        Ok(())
    }
}

/// Why a read of the string potentiometers failed. The numbers are `f32` diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StringPotError {
    /// The SPI transfer failed (F1).
    Spi(SpiFault),
    /// The frame's output CRC is wrong (F1).
    Crc {
        /// CRC computed over the received bytes.
        computed: u16,
        /// CRC word received.
        received: u16,
    },
    /// Not every channel has a new conversion (STATUS.DRDY) (F1).
    NotReady {
        /// The DRDY bits, bit i = channel i.
        drdy: u8,
    },
    /// The STATUS word reports a reset, a resync, a locked interface or the wrong word length
    /// (F1: the data of this frame is not trusted).
    Status {
        /// The STATUS word.
        status: u16,
    },
    /// [`StringPots::init`]: an unexpected answer (the ID register's channel count, or the
    /// acknowledgement of the MODE write).
    Device {
        /// The response word received.
        response: u16,
        /// The response word expected (for the ID: the channel count 6 in bits 11:8).
        expected: u16,
    },
    /// A channel at ADC full scale: the potentiometer or its wiring is faulty (F3).
    Saturated {
        /// ADC channel (0 = string s1).
        channel: u8,
        /// The code.
        code: i32,
    },
    /// A calibrated length outside `[min_mm, max_mm]` (F3).
    OutOfRange {
        /// ADC channel (0 = string s1).
        channel: u8,
        /// The length, mm.
        length_mm: f32,
        /// The configured range, mm.
        min_mm: f32,
        /// The configured range, mm.
        max_mm: f32,
    },
    /// The configuration was refused (F14).
    Config {
        /// The field.
        field: &'static str,
    },
}

impl StringPotError {
    /// The fault of docs/faults.md this error is (F1: no trusted data; F3: a length out of range);
    /// `None` for a refused configuration (F14, not a tick fault).
    pub fn fault(&self) -> Option<Fault> {
        match self {
            Self::Spi(_)
            | Self::Crc { .. }
            | Self::NotReady { .. }
            | Self::Status { .. }
            | Self::Device { .. } => Some(Fault::F1),
            Self::Saturated { .. } | Self::OutOfRange { .. } => Some(Fault::F3),
            Self::Config { .. } => None,
        }
    }
}

impl fmt::Display for StringPotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Spi(k) => write!(f, "string ADC: SPI transfer failed ({k:?})"),
            Self::Crc { computed, received } => write!(
                f,
                "string ADC: frame CRC {received:#06x} != computed {computed:#06x}"
            ),
            Self::NotReady { drdy } => {
                write!(f, "string ADC: channels not ready (DRDY {drdy:#04x})")
            }
            Self::Status { status } => write!(f, "string ADC: bad STATUS {status:#06x}"),
            Self::Device { response, expected } => write!(
                f,
                "string ADC: response {response:#06x}, expected {expected:#06x}"
            ),
            Self::Saturated { channel, code } => {
                write!(f, "string ADC: channel {channel} at full scale ({code})")
            }
            Self::OutOfRange {
                channel,
                length_mm,
                min_mm,
                max_mm,
            } => write!(
                f,
                "string s{}: {length_mm} mm outside [{min_mm}, {max_mm}] mm",
                u16::from(*channel) + 1
            ),
            Self::Config { field } => write!(f, "string ADC config: invalid {field}"),
        }
    }
}

impl core::error::Error for StringPotError {}

/// The string potentiometers on an ADS131M06.
///
/// [`StringPots::read`] runs one NULL frame (the response is STATUS) and returns the six
/// lengths; [`StringPots::last`] is what goes into [`Inputs::strings`](crate::Inputs): the last
/// valid sample with its own time, so a failed read is never refreshed and the controller's
/// age check turns it into F1 after `max_age_strings`.
#[derive(Debug)]
pub struct StringPots<SPI, T: Real> {
    spi: SPI,
    config: StringPotConfig<T>,
    last: Option<Sample<[T; STRINGS]>>,
}

impl<SPI: SpiDevice, T: Real> StringPots<SPI, T> {
    /// Validates the configuration (F14); no SPI traffic.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::spi::Mock;
    /// use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPots};
    /// let cal = ChannelCalibration { offset_mm: 100.0, mm_per_count: 1e-5 };
    /// let mut spi = Mock::<u8>::new(&[]);
    /// let pots = StringPots::new(&mut spi, StringPotConfig::<f32>::new([cal; 6], 80.0, 140.0));
    /// assert!(pots.is_ok());
    /// spi.done();
    /// ```
    pub fn new(spi: SPI, config: StringPotConfig<T>) -> Result<Self, StringPotError> {
        config.validate()?;
        Ok(Self {
            spi,
            config,
            last: None,
        })
    }

    /// Brings the ADC up: RREG ID, WREG MODE (clears the RESET flag; 24-bit words, CRC
    /// CCITT), then NULL; checks the ID's channel count and the WREG acknowledgement (each
    /// reply arrives one frame later).
    ///
    /// ```
    /// use embedded_hal_mock::eh1::spi::{Mock, Transaction as T};
    /// use endoctl::hal::ads131m06::{command_frame, encode, mode, reg, rreg, wreg, wreg_ack};
    /// use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPots};
    /// let frame = |cmd, data: &[u16], reply| {
    ///     let tx = command_frame(cmd, data).to_vec();
    ///     [T::transaction_start(), T::transfer(tx, encode(reply, &[0; 6]).to_vec()), T::transaction_end()]
    /// };
    /// let mut ex = Vec::new();
    /// ex.extend(frame(rreg(reg::ID, 1), &[], 0x0510));
    /// ex.extend(frame(wreg(reg::MODE, 1), &[mode::RUN], 0x2600));
    /// ex.extend(frame(0, &[], wreg_ack(reg::MODE, 1)));
    /// let mut spi = Mock::<u8>::new(&ex);
    /// let cal = ChannelCalibration { offset_mm: 100.0, mm_per_count: 1e-5 };
    /// let mut pots = StringPots::new(&mut spi, StringPotConfig::<f32>::new([cal; 6], 80.0, 140.0))?;
    /// pots.init()?;
    /// spi.done();
    /// # Ok::<(), endoctl::hal::StringPotError>(())
    /// ```
    pub fn init(&mut self) -> Result<(), StringPotError> {
        self.frame(adc::rreg(reg::ID, 1), &[])?;
        let id = self.frame(adc::wreg(reg::MODE, 1), &[mode::RUN])?.response;
        let expected_id = (CHANNELS as u16) << 8;
        if u16::from(adc::id_channel_count(id)) << 8 != expected_id {
            return Err(StringPotError::Device {
                response: id,
                expected: expected_id,
            });
        }
        let ack = self.frame(command::NULL, &[])?.response;
        let expected = adc::wreg_ack(reg::MODE, 1);
        if ack != expected {
            return Err(StringPotError::Device {
                response: ack,
                expected,
            });
        }
        Ok(())
    }

    /// Reads one frame (NULL command) at controller time `now` and converts it (module docs).
    /// A valid read becomes [`StringPots::last`]; an error leaves it as it was.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::spi::{Mock, Transaction as T};
    /// use endoctl::Instant;
    /// use endoctl::hal::ads131m06::{command_frame, encode};
    /// use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPots};
    /// let rx = encode(0x013F, &[0, 1000, -1000, 0, 0, 0]).to_vec();
    /// let ex = [T::transaction_start(), T::transfer(command_frame(0, &[]).to_vec(), rx), T::transaction_end()];
    /// let mut spi = Mock::<u8>::new(&ex);
    /// let cal = ChannelCalibration { offset_mm: 100.0, mm_per_count: 0.001 };
    /// let mut pots = StringPots::new(&mut spi, StringPotConfig::<f64>::new([cal; 6], 80.0, 140.0))?;
    /// let s = pots.read(Instant::from_micros(2_000))?;
    /// assert_eq!(s.value[1], 101.0);
    /// assert_eq!(s.value[2], 99.0);
    /// spi.done();
    /// # Ok::<(), endoctl::hal::StringPotError>(())
    /// ```
    pub fn read(&mut self, now: Instant) -> Result<Sample<[T; STRINGS]>, StringPotError> {
        let f = self.frame(command::NULL, &[])?;
        let s = f.response;
        let bad = status::LOCK | status::F_RESYNC | status::RESET;
        if s & bad != 0 || s & status::WLENGTH_MASK != status::WLENGTH_24 {
            return Err(StringPotError::Status { status: s });
        }
        let drdy = (s & status::DRDY_MASK) as u8;
        if u16::from(drdy) != status::DRDY_MASK {
            return Err(StringPotError::NotReady { drdy });
        }
        let mut value = [T::zero(); STRINGS];
        let c = &self.config;
        for (channel, ((v, code), cal)) in
            (0u8..).zip(value.iter_mut().zip(f.codes).zip(&c.calibration))
        {
            if code >= CODE_MAX || code <= CODE_MIN {
                return Err(StringPotError::Saturated { channel, code });
            }
            // |code| < 2^23: exact in f32 and f64.
            let l = cal.offset_mm + cal.mm_per_count * lit::<T>(f64::from(code));
            if !(l >= c.min_mm && l <= c.max_mm) {
                return Err(StringPotError::OutOfRange {
                    channel,
                    length_mm: to_f32(l),
                    min_mm: to_f32(c.min_mm),
                    max_mm: to_f32(c.max_mm),
                });
            }
            *v = l;
        }
        let at = now
            .checked_sub(c.latency)
            .unwrap_or(Instant::from_micros(0));
        let sample = Sample { value, at };
        self.last = Some(sample);
        Ok(sample)
    }

    /// The last valid sample (for [`Inputs::strings`](crate::Inputs)); `None` before the first.
    pub fn last(&self) -> Option<Sample<[T; STRINGS]>> {
        self.last
    }

    /// The configuration.
    pub fn config(&self) -> &StringPotConfig<T> {
        &self.config
    }

    /// The SPI device (e.g. to drive a simulated ADC, or to reach a shared bus's other users).
    pub fn spi_mut(&mut self) -> &mut SPI {
        &mut self.spi
    }

    /// Gives the SPI device back.
    pub fn release(self) -> SPI {
        self.spi
    }

    /// One full-duplex frame; the reply is checked against its CRC.
    fn frame(&mut self, cmd: u16, data: &[u16]) -> Result<adc::Frame, StringPotError> {
        let tx = adc::command_frame(cmd, data);
        let mut rx = [0u8; FRAME_BYTES];
        self.spi
            .transfer(&mut rx, &tx)
            .map_err(|e| StringPotError::Spi(SpiFault::from(e.kind())))?;
        adc::decode(&rx).map_err(|e| StringPotError::Crc {
            computed: e.computed,
            received: e.received,
        })
    }
}
