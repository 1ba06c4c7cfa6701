//! embedded-hal 1.0 adapters (`no_std`), layer 5: the edge between an MCU's peripherals and
//! [`Controller::step`](crate::Controller::step). This module owns the drivers that fill the
//! controller's [`Inputs`](crate::Inputs) (string lengths with their sample time, the e-stop)
//! and execute its [`Handpiece`](crate::workflow::Handpiece) command; it may use every core layer
//! below it (`num`, `time`, `ptm`, `workflow`, `controller`) and embedded-hal, and holds no
//! control logic.
//!
//! - [`StringPots`]: the six PTM string potentiometers through a TI ADS131M06 on an
//!   [`SpiDevice`](embedded_hal::spi::SpiDevice) ([`ads131m06`] holds the register-level
//!   details), with per-channel calibration, sample time and validity (F1, F3).
//! - [`HandpieceMotor`]: [`Handpiece`](crate::workflow::Handpiece) → PWM duty, direction pin,
//!   enable pin; disabling is immediate.
//! - [`EStop`]: the emergency-stop input with a configurable active level → [`Inputs::estop`](crate::Inputs).
//!
//! A firmware loop: `pots.read(now)` (errors are logged; `pots.last()` goes into the inputs, so
//! a failed read ages into F1), `estop.apply(&mut inputs)`, `tick = controller.step(now,
//! &inputs)`, `motor.apply(now, &tick.handpiece)` (an error there has already disabled the
//! motor), and `motor.watchdog(now)` from a timer interrupt (the command deadline).
//! `examples/firmware-m4f` runs this loop on a Cortex-M4F under QEMU.

pub mod ads131m06;
mod estop;
mod motor;
mod strings;

pub use estop::{ActiveLevel, EStop, EStopError};
pub use motor::{HandpieceMotor, MAX_DEADLINE, MotorConfig, MotorError, MotorOutput};
pub use strings::{ChannelCalibration, StringPotConfig, StringPotError, StringPots};

/// An SPI error kind, copied out of [`embedded_hal::spi::ErrorKind`] (which has no
/// `defmt::Format` for defmt 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SpiFault {
    /// Receive overrun.
    Overrun,
    /// Multi-master mode fault.
    ModeFault,
    /// Frame format error.
    FrameFormat,
    /// Chip-select fault.
    ChipSelectFault,
    /// Anything else.
    Other,
}

impl From<embedded_hal::spi::ErrorKind> for SpiFault {
    fn from(k: embedded_hal::spi::ErrorKind) -> Self {
        use embedded_hal::spi::ErrorKind as K;
        match k {
            K::Overrun => Self::Overrun,
            K::ModeFault => Self::ModeFault,
            K::FrameFormat => Self::FrameFormat,
            K::ChipSelectFault => Self::ChipSelectFault,
            _ => Self::Other,
        }
    }
}
