//! The handpiece motor: a [`Handpiece`] command (rpm, direction, enable) to a PWM duty
//! ([`SetDutyCycle`]), a direction pin and an enable pin ([`OutputPin`]).
//!
//! Disabling is immediate: the enable pin goes inactive first, then the duty goes to 0. That is
//! what [`Tick::handpiece`](crate::Tick) asks for in Halted and Troubleshooting (and in Idle and
//! Insertion), and what [`HandpieceMotor::apply`] does for any command it cannot execute
//! exactly (non-finite, negative or above the motor's maximum rpm): the file never rotates at a
//! speed that was not asked for. A direction change while running goes through a stop
//! (enable inactive, direction, duty, enable active) in the same call.
//!
//! # Command deadline
//! A motor that keeps turning because the control loop stopped calling it is a file spinning in
//! the canal with nobody in charge. Every [`HandpieceMotor::apply`] is dated (`now`, the
//! controller's clock), and [`HandpieceMotor::watchdog`] — called from something that keeps
//! running when the control loop does not, such as a timer interrupt or the idle loop — turns
//! the enable pin inactive once no command has arrived for [`MotorConfig::deadline`] (default
//! 6 ms, three 2 ms periods), or when its clock reads earlier than the last command's. Only the
//! next `apply` runs the motor again: the deadline never restarts it by itself.

use core::fmt;

use embedded_hal::digital::OutputPin;
use embedded_hal::pwm::SetDutyCycle;

use crate::num::Real;
use crate::num::to_f32;
use crate::time::{Duration, Instant};
use crate::workflow::{Direction, Handpiece};

/// Configuration of [`HandpieceMotor`]. Build with [`MotorConfig::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct MotorConfig<T: Real> {
    /// Speed at 100 % duty, rpm (> 0). Commands above it are refused.
    pub max_rpm: T,
    /// Direction pin level for [`Direction::Forward`] (`true` = high). Default high.
    pub forward_high: bool,
    /// Enable pin level that runs the motor (`true` = high). Default high.
    pub enable_active_high: bool,
    /// Longest time between two [`HandpieceMotor::apply`] calls before
    /// [`HandpieceMotor::watchdog`] disables the motor (> 0, at most [`MAX_DEADLINE`]). Default
    /// 6 ms: three periods of the 500 Hz loop (module docs).
    pub deadline: Duration,
}

/// Longest [`MotorConfig::deadline`] accepted: 100 ms. Beyond it a stalled control loop would
/// leave the file turning for longer than a dentist can react.
pub const MAX_DEADLINE: Duration = Duration::from_millis(100);

impl<T: Real> MotorConfig<T> {
    /// Forward = high, enable active high.
    ///
    /// ```
    /// use endoctl::hal::MotorConfig;
    /// let c = MotorConfig::new(500.0_f32);
    /// assert!(c.forward_high && c.enable_active_high);
    /// ```
    pub fn new(max_rpm: T) -> Self {
        Self {
            max_rpm,
            forward_high: true,
            enable_active_high: true,
            deadline: Duration::from_millis(6),
        }
    }

    /// Sets [`deadline`](Self::deadline).
    ///
    /// ```
    /// use endoctl::Duration;
    /// use endoctl::hal::MotorConfig;
    /// let c = MotorConfig::new(500.0_f32).with_deadline(Duration::from_millis(10));
    /// assert_eq!(c.deadline, Duration::from_millis(10));
    /// ```
    pub fn with_deadline(mut self, deadline: Duration) -> Self {
        self.deadline = deadline;
        self
    }
}

/// Why the motor could not be driven as asked. After any of these (except `Config`) the motor
/// has been disabled (as far as the pins let it). Numbers are `f32` diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum MotorError {
    /// The PWM refused the duty.
    Pwm,
    /// The direction pin could not be set.
    DirectionPin,
    /// The enable pin could not be set.
    EnablePin,
    /// The commanded rpm is NaN or infinite (F2).
    NonFiniteRpm,
    /// The commanded rpm is negative or above the maximum.
    RpmOutOfRange {
        /// Commanded, rpm.
        rpm: f32,
        /// The configured maximum, rpm.
        max_rpm: f32,
    },
    /// The configuration was refused (F14).
    Config {
        /// The field.
        field: &'static str,
    },
}

impl fmt::Display for MotorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Pwm => write!(f, "handpiece: PWM duty refused"),
            Self::DirectionPin => write!(f, "handpiece: direction pin failed"),
            Self::EnablePin => write!(f, "handpiece: enable pin failed"),
            Self::NonFiniteRpm => write!(f, "handpiece: non-finite rpm command"),
            Self::RpmOutOfRange { rpm, max_rpm } => {
                write!(f, "handpiece: {rpm} rpm outside [0, {max_rpm}] rpm")
            }
            Self::Config { field } => write!(f, "handpiece config: invalid {field}"),
        }
    }
}

impl core::error::Error for MotorError {}

/// What the motor outputs after [`HandpieceMotor::apply`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotorOutput {
    /// PWM duty written.
    pub duty: u16,
    /// The PWM's full-scale duty.
    pub max_duty: u16,
    /// Direction pin state.
    pub direction: Direction,
    /// Whether the enable pin is active.
    pub enabled: bool,
}

/// The handpiece motor driver (module docs).
#[derive(Debug)]
pub struct HandpieceMotor<PWM, DIR, EN, T: Real> {
    pwm: PWM,
    dir: DIR,
    en: EN,
    config: MotorConfig<T>,
    out: MotorOutput,
    /// When the last command was applied; `None` before the first.
    last_apply: Option<Instant>,
}

impl<PWM: SetDutyCycle, DIR: OutputPin, EN: OutputPin, T: Real> HandpieceMotor<PWM, DIR, EN, T> {
    /// Validates the configuration (F14) and drives the outputs to off: enable inactive, duty
    /// 0, direction Forward.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as W};
    /// use endoctl::hal::{HandpieceMotor, MotorConfig};
    /// let mut pwm = Pwm::new(&[W::max_duty_cycle(1000), W::set_duty_cycle(0)]);
    /// let mut dir = Pin::new(&[P::set(State::High)]);
    /// let mut en = Pin::new(&[P::set(State::Low)]);
    /// let m = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0_f32))?;
    /// assert!(!m.output().enabled);
    /// pwm.done(); dir.done(); en.done();
    /// # Ok::<(), endoctl::hal::MotorError>(())
    /// ```
    pub fn new(pwm: PWM, dir: DIR, en: EN, config: MotorConfig<T>) -> Result<Self, MotorError> {
        if !(config.max_rpm.is_finite() && config.max_rpm > T::zero()) {
            return Err(MotorError::Config { field: "max_rpm" });
        }
        if config.deadline.as_micros() == 0 || config.deadline > MAX_DEADLINE {
            return Err(MotorError::Config { field: "deadline" });
        }
        let max_duty = pwm.max_duty_cycle();
        let mut m = Self {
            pwm,
            dir,
            en,
            config,
            out: MotorOutput {
                duty: 0,
                max_duty,
                direction: Direction::Forward,
                enabled: false,
            },
            last_apply: None,
        };
        m.set_enable(false)?;
        m.set_duty(0)?;
        m.set_direction(Direction::Forward)?;
        Ok(m)
    }

    /// Drives the motor to `cmd` at `now` (the controller's clock; module docs). `rpm == 0` or
    /// `enabled == false` disables. `now` starts the command deadline
    /// ([`watchdog`](Self::watchdog)).
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as W};
    /// use endoctl::hal::{HandpieceMotor, MotorConfig};
    /// use endoctl::workflow::{Direction, Handpiece};
    /// let mut pwm = Pwm::new(&[W::max_duty_cycle(1000), W::set_duty_cycle(0), W::set_duty_cycle(300)]);
    /// let mut dir = Pin::new(&[P::set(State::High)]);
    /// let mut en = Pin::new(&[P::set(State::Low), P::set(State::High)]);
    /// let mut m = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0_f32))?;
    /// let now = endoctl::Instant::from_millis(2);
    /// let out = m.apply(now, &Handpiece { rpm: 150.0, direction: Direction::Forward, enabled: true })?;
    /// assert_eq!((out.duty, out.enabled), (300, true));
    /// drop(m);
    /// pwm.done(); dir.done(); en.done();
    /// # Ok::<(), endoctl::hal::MotorError>(())
    /// ```
    pub fn apply(&mut self, now: Instant, cmd: &Handpiece<T>) -> Result<MotorOutput, MotorError> {
        self.last_apply = Some(now);
        let rpm = cmd.rpm;
        if !cmd.enabled || rpm == T::zero() {
            self.disable()?;
            return Ok(self.out);
        }
        if !rpm.is_finite() {
            let _ = self.disable();
            return Err(MotorError::NonFiniteRpm);
        }
        if !(rpm > T::zero() && rpm <= self.config.max_rpm) {
            let _ = self.disable();
            return Err(MotorError::RpmOutOfRange {
                rpm: to_f32(rpm),
                max_rpm: to_f32(self.config.max_rpm),
            });
        }
        // ratio ∈ (0, 1]: the cast cannot saturate.
        let ratio = to_f32(rpm / self.config.max_rpm);
        let duty = (ratio * f32::from(self.out.max_duty) + 0.5) as u16;
        let result = self.run(cmd.direction, duty);
        if result.is_err() {
            let _ = self.disable();
        }
        result.map(|()| self.out)
    }

    /// Stops the motor now: enable inactive first, then duty 0.
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as W};
    /// use endoctl::hal::{HandpieceMotor, MotorConfig};
    /// let mut pwm = Pwm::new(&[W::max_duty_cycle(100), W::set_duty_cycle(0), W::set_duty_cycle(0)]);
    /// let mut dir = Pin::new(&[P::set(State::High)]);
    /// let mut en = Pin::new(&[P::set(State::Low), P::set(State::Low)]);
    /// let mut m = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0_f32))?;
    /// m.disable()?;
    /// drop(m);
    /// pwm.done(); dir.done(); en.done();
    /// # Ok::<(), endoctl::hal::MotorError>(())
    /// ```
    pub fn disable(&mut self) -> Result<(), MotorError> {
        let en = self.set_enable(false);
        let duty = self.set_duty(0);
        en.and(duty)
    }

    /// The command deadline (module docs): disables the motor if it is enabled and no
    /// [`apply`](Self::apply) came within [`MotorConfig::deadline`] before `now`, or `now` is
    /// earlier than the last one. Returns whether it disabled the motor now. Call it from
    /// something that runs when the control loop does not (a timer interrupt).
    ///
    /// ```
    /// use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as P};
    /// use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as W};
    /// use endoctl::hal::{HandpieceMotor, MotorConfig};
    /// use endoctl::workflow::{Direction, Handpiece};
    /// use endoctl::Instant;
    /// let mut pwm = Pwm::new(&[W::max_duty_cycle(1000), W::set_duty_cycle(0), W::set_duty_cycle(300), W::set_duty_cycle(0)]);
    /// let mut dir = Pin::new(&[P::set(State::High)]);
    /// let mut en = Pin::new(&[P::set(State::Low), P::set(State::High), P::set(State::Low)]);
    /// let mut m = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0_f32))?;
    /// m.apply(Instant::from_millis(2), &Handpiece { rpm: 150.0, direction: Direction::Forward, enabled: true })?;
    /// assert!(!m.watchdog(Instant::from_millis(8))?); // 6 ms: on time
    /// assert!(m.watchdog(Instant::from_micros(8_001))?); // late: disabled
    /// assert!(!m.output().enabled);
    /// drop(m);
    /// pwm.done(); dir.done(); en.done();
    /// # Ok::<(), endoctl::hal::MotorError>(())
    /// ```
    pub fn watchdog(&mut self, now: Instant) -> Result<bool, MotorError> {
        if !self.out.enabled {
            return Ok(false);
        }
        let on_time = self
            .last_apply
            .and_then(|at| now.checked_duration_since(at))
            .is_some_and(|age| age <= self.config.deadline);
        if on_time {
            return Ok(false);
        }
        self.disable().map(|()| true)
    }

    /// The outputs as last written.
    pub fn output(&self) -> MotorOutput {
        self.out
    }

    /// Gives the PWM and the pins back.
    pub fn release(self) -> (PWM, DIR, EN) {
        (self.pwm, self.dir, self.en)
    }

    fn run(&mut self, direction: Direction, duty: u16) -> Result<(), MotorError> {
        if direction != self.out.direction {
            // Through a stop: never reverse a running motor.
            self.set_enable(false)?;
            self.set_direction(direction)?;
        }
        if duty != self.out.duty {
            self.set_duty(duty)?;
        }
        if !self.out.enabled {
            self.set_enable(true)?;
        }
        Ok(())
    }

    fn set_enable(&mut self, on: bool) -> Result<(), MotorError> {
        let high = on == self.config.enable_active_high;
        let r = if high {
            self.en.set_high()
        } else {
            self.en.set_low()
        };
        r.map_err(|_| MotorError::EnablePin)?;
        self.out.enabled = on;
        Ok(())
    }

    fn set_duty(&mut self, duty: u16) -> Result<(), MotorError> {
        self.pwm.set_duty_cycle(duty).map_err(|_| MotorError::Pwm)?;
        self.out.duty = duty;
        Ok(())
    }

    fn set_direction(&mut self, direction: Direction) -> Result<(), MotorError> {
        let high = (direction == Direction::Forward) == self.config.forward_high;
        let r = if high {
            self.dir.set_high()
        } else {
            self.dir.set_low()
        };
        r.map_err(|_| MotorError::DirectionPin)?;
        self.out.direction = direction;
        Ok(())
    }
}
