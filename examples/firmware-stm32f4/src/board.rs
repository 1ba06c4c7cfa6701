//! What is particular to this board and this build: the clocks, the pin map (README.md has the
//! wiring table), the periods, and the construction of the controller and the drivers' settings.
//! Nothing here runs per tick.

use endoctl::hal::{ActiveLevel, ChannelCalibration, MotorConfig, StringPotConfig};
use endoctl::ptm::Geometry;
use endoctl::{ConfigError, Controller, Duration};

/// The control period, µs (500 Hz: the controller configuration's period and the host's).
pub const PERIOD_US: u32 = 2_000;
/// The control rate, Hz.
pub const TICK_HZ: u32 = 1_000_000 / PERIOD_US;
/// Frames the receive interrupt can hand to the tick between two ticks (one command per period
/// normally; a host's jitter can bunch a few).
pub const COMMAND_QUEUE: usize = 16;
/// The rate of the motor's command-deadline check, Hz (TIM4; the deadline is 3 periods, 6 ms).
pub const DEADLINE_HZ: u32 = 1_000;
/// The host link's UART rate, baud (8N1): a 50-byte sample frame takes 0.54 ms of the period,
/// an 18-byte command frame 0.2 ms. USART1 sits on APB2 (84 MHz): 0.15 % rate error.
pub const LINK_BAUD: u32 = 921_600;
/// The handpiece motor's PWM frequency, Hz (above hearing; TIM3 at 84 MHz: 4,200 steps).
pub const MOTOR_PWM_HZ: u32 = 20_000;
/// The motor's speed at 100 % duty, rpm (the driver's scaling; the procedure uses 150–350 rpm).
pub const MOTOR_MAX_RPM: f32 = 1_000.0;
/// The ADS131M06's SPI clock, Hz (the part takes up to 25 MHz).
pub const ADC_SPI_HZ: u32 = 10_000_000;
/// The e-stop input's pressed level: a normally-closed loop to ground with the MCU's pull-up,
/// so pressed (loop open) and a broken wire both read high.
pub const ESTOP_ACTIVE: ActiveLevel = ActiveLevel::High;
/// Telemetry: one summary line every this many ticks (2 Hz at 500 Hz); faults are logged when
/// they change.
pub const TELEMETRY_EVERY: u32 = 250;
/// The independent watchdog's timeout, ms: a tick that stops for this long resets the MCU (the
/// motor enable line has a pull-down, so a reset leaves the motor off).
pub const IWDG_MS: u32 = 20;

/// The pins the panic and fault handlers drive directly (they cannot borrow the drivers): the
/// motor enable line on GPIOC and the PWM compare register on TIM3 channel 1.
pub const MOTOR_ENABLE_PIN: u32 = 8;

/// Configures the controller in place with the rig preset's configuration (a unit's own
/// calibration would be applied in `adjust`): `init_from_parts` writes the defaults and the four
/// parts into the controller's own configuration, so neither the controller (an RTIC `init`
/// local, a `static` holding `Controller::uninit()`) nor its configuration passes through the
/// stack. Until this succeeds the controller commands nothing (F14).
pub fn init_controller(controller: &mut Controller<f32>) -> Result<(), ConfigError> {
    controller.init_from_parts(
        endoctl::preset::WORKING_LENGTH_MM as f32,
        &endoctl::preset::frames(),
        &Geometry::posterior(),
        &endoctl::preset::gravity(),
        |_| {},
    )
}

/// The string potentiometers' calibration: each channel ±20 mm around the string's length at the
/// PTM's nominal pose over the ADC's ±2²³ codes, plausible within ±19 mm of it (F3). A unit's
/// calibration (`docs/ptm-calibration.md`) replaces this.
pub fn string_pot_config() -> StringPotConfig<f32> {
    let geometry = Geometry::<f32>::posterior();
    let nominal = geometry.string_lengths(&geometry.nominal_pose());
    let scale = 20.0 / 8_388_608.0;
    let cal = nominal.map(|l| ChannelCalibration {
        offset_mm: l,
        mm_per_count: scale,
    });
    let lo = nominal.iter().fold(f32::INFINITY, |a, b| a.min(*b)) - 19.0;
    let hi = nominal.iter().fold(f32::NEG_INFINITY, |a, b| a.max(*b)) + 19.0;
    StringPotConfig::new(cal, lo, hi)
}

/// The motor driver's settings: enable active high, forward = direction pin high, the command
/// deadline three periods.
pub fn motor_config() -> MotorConfig<f32> {
    MotorConfig::new(MOTOR_MAX_RPM).with_deadline(Duration::from_micros(3 * PERIOD_US as u64))
}
