//! The handpiece motor and e-stop adapters against embedded-hal-mock (pin states, PWM duties),
//! plus a recording fake for the order of the writes across pins (disable is enable-first).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use std::cell::RefCell;
use std::io::ErrorKind as IoKind;

use embedded_hal::digital::{ErrorType as PinErrorType, OutputPin};
use embedded_hal::pwm::{ErrorType as PwmErrorType, SetDutyCycle};
use embedded_hal_mock::eh1::MockError;
use embedded_hal_mock::eh1::digital::{Mock as Pin, State as L, Transaction as P};
use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as W};
use endoctl::hal::{ActiveLevel, EStop, EStopError, HandpieceMotor, MotorConfig, MotorError};
use endoctl::workflow::{Direction, Handpiece, State};
use endoctl::{Duration, Instant};

const T0: Instant = Instant::from_millis(2);

fn hp(rpm: f32, direction: Direction, enabled: bool) -> Handpiece<f32> {
    Handpiece {
        rpm,
        direction,
        enabled,
    }
}

#[test]
fn forward_then_reverse_then_off() {
    let mut pwm = Pwm::new(&[
        W::max_duty_cycle(1000),
        W::set_duty_cycle(0),   // new: off
        W::set_duty_cycle(300), // 150 rpm of 500
        W::set_duty_cycle(500), // 250 rpm reverse
        W::set_duty_cycle(0),   // off
    ]);
    let mut dir = Pin::new(&[P::set(L::High), P::set(L::Low)]);
    let mut en = Pin::new(&[
        P::set(L::Low),  // new
        P::set(L::High), // forward on
        P::set(L::Low),  // stop before reversing
        P::set(L::High), // reverse on
        P::set(L::Low),  // off
    ]);
    {
        let mut m =
            HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0)).unwrap();
        let o = m.apply(T0, &hp(150.0, Direction::Forward, true)).unwrap();
        assert_eq!((o.duty, o.max_duty, o.enabled), (300, 1000, true));
        // The same command again writes nothing (the mocks would see an extra transaction).
        assert_eq!(
            m.apply(T0, &hp(150.0, Direction::Forward, true)).unwrap(),
            o
        );
        let o = m.apply(T0, &hp(250.0, Direction::Reverse, true)).unwrap();
        assert_eq!(
            (o.duty, o.direction, o.enabled),
            (500, Direction::Reverse, true)
        );
        let o = m.apply(T0, &Handpiece::off()).unwrap();
        assert_eq!((o.duty, o.enabled), (0, false));
    }
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn inverted_levels() {
    let mut pwm = Pwm::new(&[
        W::max_duty_cycle(255),
        W::set_duty_cycle(0),
        W::set_duty_cycle(255),
    ]);
    let mut dir = Pin::new(&[P::set(L::Low)]); // forward = low
    let mut en = Pin::new(&[P::set(L::High), P::set(L::Low)]); // active low
    {
        let mut c = MotorConfig::new(350.0);
        c.forward_high = false;
        c.enable_active_high = false;
        let mut m = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, c).unwrap();
        let o = m.apply(T0, &hp(350.0, Direction::Forward, true)).unwrap();
        assert_eq!((o.duty, o.enabled), (255, true));
    }
    pwm.done();
    dir.done();
    en.done();
}

/// Commands the motor cannot execute exactly disable it and say why (F2 for NaN).
#[test]
fn refused_commands_disable_the_motor() {
    for (cmd, err) in [
        (
            hp(f32::NAN, Direction::Forward, true),
            MotorError::NonFiniteRpm,
        ),
        (
            hp(f32::INFINITY, Direction::Forward, true),
            MotorError::NonFiniteRpm,
        ),
        (
            hp(600.0, Direction::Forward, true),
            MotorError::RpmOutOfRange {
                rpm: 600.0,
                max_rpm: 500.0,
            },
        ),
        (
            hp(-150.0, Direction::Forward, true),
            MotorError::RpmOutOfRange {
                rpm: -150.0,
                max_rpm: 500.0,
            },
        ),
    ] {
        let mut pwm = Pwm::new(&[
            W::max_duty_cycle(1000),
            W::set_duty_cycle(0),
            W::set_duty_cycle(300),
            W::set_duty_cycle(0),
        ]);
        let mut dir = Pin::new(&[P::set(L::High)]);
        let mut en = Pin::new(&[P::set(L::Low), P::set(L::High), P::set(L::Low)]);
        {
            let mut m =
                HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0)).unwrap();
            m.apply(T0, &hp(150.0, Direction::Forward, true)).unwrap();
            assert_eq!(m.apply(T0, &cmd).unwrap_err(), err);
            assert!(!m.output().enabled && m.output().duty == 0);
            assert!(!err.to_string().is_empty());
        }
        pwm.done();
        dir.done();
        en.done();
    }
}

#[test]
fn a_failing_pwm_still_drops_the_enable_pin() {
    let mut pwm = Pwm::new(&[
        W::max_duty_cycle(1000),
        W::set_duty_cycle(0),
        W::set_duty_cycle(300).with_error(MockError::Io(IoKind::NotConnected)),
        W::set_duty_cycle(0),
    ]);
    let mut dir = Pin::new(&[P::set(L::High)]);
    let mut en = Pin::new(&[P::set(L::Low), P::set(L::Low)]);
    {
        let mut m =
            HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0)).unwrap();
        assert_eq!(
            m.apply(T0, &hp(150.0, Direction::Forward, true))
                .unwrap_err(),
            MotorError::Pwm
        );
        assert!(!m.output().enabled);
    }
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn config_is_validated() {
    for max in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut pwm = Pwm::new(&[]);
        let mut dir = Pin::new(&[]);
        let mut en = Pin::new(&[]);
        let r = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(max));
        assert_eq!(r.unwrap_err(), MotorError::Config { field: "max_rpm" });
        pwm.done();
        dir.done();
        en.done();
    }
}

/// A fake PWM and pins that append to one shared log: the order across pins.
struct Log(RefCell<Vec<&'static str>>);
struct LogPin<'a>(&'a Log, &'static str, &'static str);
struct LogPwm<'a>(&'a Log);
impl PinErrorType for LogPin<'_> {
    type Error = core::convert::Infallible;
}
impl OutputPin for LogPin<'_> {
    fn set_high(&mut self) -> Result<(), Self::Error> {
        self.0.0.borrow_mut().push(self.1);
        Ok(())
    }
    fn set_low(&mut self) -> Result<(), Self::Error> {
        self.0.0.borrow_mut().push(self.2);
        Ok(())
    }
}
impl PwmErrorType for LogPwm<'_> {
    type Error = core::convert::Infallible;
}
impl SetDutyCycle for LogPwm<'_> {
    fn max_duty_cycle(&self) -> u16 {
        100
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Self::Error> {
        self.0
            .0
            .borrow_mut()
            .push(if duty == 0 { "duty 0" } else { "duty >0" });
        Ok(())
    }
}

/// A Halted tick of the controller turns the running motor off, enable pin first; a reverse
/// goes through a stop.
#[test]
fn halted_tick_disables_enable_first_and_reversal_goes_through_a_stop() {
    let log = Log(RefCell::new(Vec::new()));
    let mut m = HandpieceMotor::new(
        LogPwm(&log),
        LogPin(&log, "fwd", "rev"),
        LogPin(&log, "on", "off"),
        MotorConfig::new(400.0_f64),
    )
    .unwrap();
    assert_eq!(*log.0.borrow(), ["off", "duty 0", "fwd"]);
    log.0.borrow_mut().clear();
    m.apply(
        T0,
        &Handpiece {
            rpm: 150.0,
            direction: Direction::Forward,
            enabled: true,
        },
    )
    .unwrap();
    m.apply(
        T0,
        &Handpiece {
            rpm: 250.0,
            direction: Direction::Reverse,
            enabled: true,
        },
    )
    .unwrap();
    assert_eq!(
        *log.0.borrow(),
        ["duty >0", "on", "off", "rev", "duty >0", "on"]
    );
    log.0.borrow_mut().clear();
    // The e-stop through the controller: Halted, handpiece off.
    let mut r = common::rig::Rig::new(20.0);
    r.step();
    let t = r.step_with(|i, _| i.estop = true);
    assert_eq!(t.state, State::Halted);
    let o = m.apply(T0, &t.handpiece).unwrap();
    assert!(!o.enabled && o.duty == 0);
    assert_eq!(*log.0.borrow(), ["off", "duty 0"]);
}

#[test]
fn estop_levels_and_fail_safe() {
    let mut pin = Pin::new(&[
        P::get(L::High),
        P::get(L::Low),
        P::get(L::Low).with_error(MockError::Io(IoKind::BrokenPipe)),
    ]);
    {
        let mut e = EStop::new(&mut pin, ActiveLevel::High);
        assert_eq!(e.read(), Ok(true));
        assert!(!e.pressed());
        // Unreadable: pressed.
        assert!(e.pressed());
    }
    pin.done();
    let mut pin = Pin::new(&[P::get(L::Low), P::get(L::High)]);
    {
        let mut e = EStop::new(&mut pin, ActiveLevel::Low);
        assert!(e.pressed());
        assert!(!e.pressed());
    }
    pin.done();
}

/// The e-stop feeding `Inputs`: pressed → the controller halts; unreadable → also pressed.
#[test]
fn estop_feeds_the_controller() {
    let mut pin = Pin::new(&[
        P::get(L::High),
        P::get(L::High).with_error(MockError::Io(IoKind::BrokenPipe)),
    ]);
    let mut r = common::rig::Rig::new(20.0);
    {
        let mut e = EStop::new(&mut pin, ActiveLevel::Low);
        let t = r.step_with(|i, _| e.apply(i).unwrap());
        assert_eq!(t.state, State::Idle);
        let mut err = None;
        let t = r.step_with(|i, _| err = e.apply(i).err());
        assert_eq!(err, Some(EStopError));
        assert_eq!(t.state, State::Halted);
        assert!(!t.handpiece.enabled && common::rig::zero(&t));
    }
    pin.done();
}

#[test]
fn the_motor_stops_when_the_commands_stop() {
    // F9/F15 (issue 14 gap c): `apply` not called for three periods (6 ms) → the enable pin
    // goes inactive at the first watchdog call past the deadline, and stays so until the next
    // `apply`.
    let mut pwm = Pwm::new(&[
        W::max_duty_cycle(1000),
        W::set_duty_cycle(0),
        W::set_duty_cycle(300), // runs
        W::set_duty_cycle(0),   // the deadline
        W::set_duty_cycle(300), // the next command runs it again
    ]);
    let mut dir = Pin::new(&[P::set(L::High)]);
    let mut en = Pin::new(&[
        P::set(L::Low),
        P::set(L::High),
        P::set(L::Low), // the deadline: enable inactive
        P::set(L::High),
    ]);
    {
        let mut m =
            HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0)).unwrap();
        let run = hp(150.0, Direction::Forward, true);
        m.apply(T0, &run).unwrap();
        let ms = |t: u64| Instant::from_micros(T0.as_micros() + t * 1_000);
        for t in 1..=6 {
            assert!(!m.watchdog(ms(t)).unwrap(), "{t} ms");
            assert!(m.output().enabled);
        }
        assert!(
            m.watchdog(Instant::from_micros(ms(6).as_micros() + 1))
                .unwrap()
        );
        assert!(!m.output().enabled && m.output().duty == 0);
        // Already off: later calls write nothing (the mocks would see it).
        assert!(!m.watchdog(ms(50)).unwrap());
        m.apply(ms(50), &run).unwrap();
        assert!(m.output().enabled);
    }
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn a_watchdog_clock_behind_the_last_command_disables() {
    // F9: a clock that reads earlier than the last command is not trusted.
    let mut pwm = Pwm::new(&[
        W::max_duty_cycle(1000),
        W::set_duty_cycle(0),
        W::set_duty_cycle(300),
        W::set_duty_cycle(0),
    ]);
    let mut dir = Pin::new(&[P::set(L::High)]);
    let mut en = Pin::new(&[P::set(L::Low), P::set(L::High), P::set(L::Low)]);
    {
        let mut m =
            HandpieceMotor::new(&mut pwm, &mut dir, &mut en, MotorConfig::new(500.0)).unwrap();
        m.apply(
            Instant::from_millis(10),
            &hp(150.0, Direction::Forward, true),
        )
        .unwrap();
        assert!(m.watchdog(Instant::from_millis(9)).unwrap());
        assert!(!m.output().enabled);
    }
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn the_deadline_is_validated() {
    // F14
    use endoctl::hal::MAX_DEADLINE;
    for d in [
        Duration::from_micros(0),
        Duration::from_micros(MAX_DEADLINE.as_micros() + 1),
    ] {
        let mut pwm = Pwm::new(&[]);
        let mut dir = Pin::new(&[]);
        let mut en = Pin::new(&[]);
        let c = MotorConfig::new(500.0_f32).with_deadline(d);
        let r = HandpieceMotor::new(&mut pwm, &mut dir, &mut en, c);
        assert_eq!(r.unwrap_err(), MotorError::Config { field: "deadline" });
        pwm.done();
        dir.done();
        en.done();
    }
}
