//! The emergency-stop input ([`InputPin`]) with a configurable active level, feeding
//! [`Inputs::estop`]. Fail-safe: a pin that cannot be read counts as pressed.

use core::fmt;

use embedded_hal::digital::InputPin;

use crate::controller::Inputs;
use crate::num::Real;

/// The pin level at which the e-stop is pressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ActiveLevel {
    /// Pressed = high.
    High,
    /// Pressed = low (the usual normally-closed loop to ground with a pull-up: a broken wire
    /// reads high, so use this only where the wiring makes low the unsafe state).
    Low,
}

/// The e-stop pin could not be read (treated as pressed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EStopError;

impl fmt::Display for EStopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "e-stop input unreadable: treated as pressed")
    }
}

impl core::error::Error for EStopError {}

/// The e-stop input.
#[derive(Debug)]
pub struct EStop<P> {
    pin: P,
    active: ActiveLevel,
}

impl<P: InputPin> EStop<P> {
    /// An e-stop on `pin`, pressed at `active`.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use endoctl::hal::{ActiveLevel, EStop};
    /// let mut pin = Pin::new(&[P::get(State::Low)]);
    /// let mut e = EStop::new(&mut pin, ActiveLevel::Low);
    /// assert!(e.pressed());
    /// pin.done();
    /// ```
    pub fn new(pin: P, active: ActiveLevel) -> Self {
        Self { pin, active }
    }

    /// Reads the pin: `Ok(true)` when pressed.
    pub fn read(&mut self) -> Result<bool, EStopError> {
        let high = self.pin.is_high().map_err(|_| EStopError)?;
        Ok(high == (self.active == ActiveLevel::High))
    }

    /// Pressed, or unreadable (fail-safe).
    pub fn pressed(&mut self) -> bool {
        self.read().unwrap_or(true)
    }

    /// Sets [`Inputs::estop`] from the pin (fail-safe); returns the read error if any.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use endoctl::Inputs;
    /// use endoctl::hal::{ActiveLevel, EStop};
    /// let mut pin = Pin::new(&[P::get(State::High)]);
    /// let mut e = EStop::new(&mut pin, ActiveLevel::High);
    /// let mut inputs = Inputs::<f32> {
    ///     strings: None, wrench: None, joints: None, robot_fault: false, event: None, estop: false,
    /// };
    /// e.apply(&mut inputs)?;
    /// assert!(inputs.estop);
    /// pin.done();
    /// # Ok::<(), endoctl::hal::EStopError>(())
    /// ```
    pub fn apply<T: Real>(&mut self, inputs: &mut Inputs<T>) -> Result<(), EStopError> {
        let r = self.read();
        inputs.estop = *r.as_ref().unwrap_or(&true);
        r.map(|_| ())
    }

    /// Gives the pin back.
    pub fn release(self) -> P {
        self.pin
    }
}
