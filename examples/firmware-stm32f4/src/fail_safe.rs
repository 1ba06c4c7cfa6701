//! The motor off whatever happened: the panic handler, the hard-fault handler and the start-up
//! failures drive the motor's enable line inactive and the PWM compare to 0 through the
//! registers (they cannot borrow the drivers), log what happened over defmt, and stop. On the
//! board the independent watchdog then resets the MCU (once started); the enable line's
//! pull-down holds the motor off through the reset.
//!
//! With the `qemu` feature it also holds what the QEMU run needs: the timer clock QEMU uses, and
//! the semihosting summary and exit after [`QEMU_TICKS`].

use cortex_m_rt::{ExceptionFrame, exception};
use stm32f4xx_hal::pac;

use crate::board::MOTOR_ENABLE_PIN;

/// Enable line inactive (PC8 low), then duty 0 (TIM3 CCR1), by register writes.
pub fn motor_off() {
    // SAFETY: two single-register writes that only ever turn the motor off; whoever owns the
    // pins through the HAL is not running again (we are in a handler that never returns).
    unsafe {
        let gpioc = &*pac::GPIOC::ptr();
        gpioc.bsrr().write(|w| w.bits(1 << (MOTOR_ENABLE_PIN + 16)));
        let tim3 = &*pac::TIM3::ptr();
        tim3.ccr1().write(|w| w.bits(0));
    }
}

/// Times the motor's command deadline turned the motor off (the tick stopped applying commands).
static DEADLINE_TRIPS: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// The `deadline` task turned the motor off: counted and logged.
pub fn deadline_tripped() {
    let n = DEADLINE_TRIPS.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
    defmt::warn!("motor command deadline: motor off (trip {})", n + 1);
}

/// Times the motor's command deadline tripped since start.
pub fn deadline_trips() -> u32 {
    DEADLINE_TRIPS.load(core::sync::atomic::Ordering::Relaxed)
}

/// Frames dropped by the receive interrupt for a full queue.
static RX_OVERFLOWS: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// The receive interrupt dropped a frame (the queue to the tick was full).
pub fn rx_overflowed() {
    RX_OVERFLOWS.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
}

/// Frames dropped by the receive interrupt since start.
pub fn rx_overflows() -> u32 {
    RX_OVERFLOWS.load(core::sync::atomic::Ordering::Relaxed)
}

/// A start-up failure: motor off, log, stop.
pub fn halt(what: &str, error: impl defmt::Format) -> ! {
    motor_off();
    defmt::error!("start-up failed ({}): {}; the motor is off", what, error);
    stop(1)
}

fn stop(code: i32) -> ! {
    #[cfg(feature = "qemu")]
    {
        cortex_m_semihosting::hprintln!("endoctl-stm32f4: stopped with motor off (code {})", code);
        cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    }
    let _ = code;
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    motor_off();
    defmt::error!("panic: {}; the motor is off", defmt::Display2Format(info));
    stop(101)
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    motor_off();
    defmt::error!("hard fault at pc {=u32:#x}; the motor is off", frame.pc());
    stop(102)
}

/// QEMU clocks the STM32F405's timers at 1 GHz whatever the RCC says.
#[cfg(feature = "qemu")]
pub const QEMU_TIMER_HZ: u32 = 1_000_000_000;

/// Ticks the QEMU run lasts before it prints its summary and exits (10 s of virtual time).
#[cfg(feature = "qemu")]
pub const QEMU_TICKS: u32 = 5_000;

/// TIM2 (500 Hz) and TIM4 (1 kHz) on QEMU's 1 GHz timer clock (the HAL computed their
/// prescalers for 16 MHz): a 1 MHz count, and the period in µs.
#[cfg(feature = "qemu")]
pub fn qemu_timer_clocks() {
    let psc = QEMU_TIMER_HZ / 1_000_000 - 1;
    // SAFETY: both timers are reconfigured before their interrupts are unmasked (RTIC unmasks
    // them after init).
    unsafe {
        let tim2 = &*pac::TIM2::ptr();
        tim2.psc().write(|w| w.bits(psc));
        tim2.arr().write(|w| w.bits(crate::board::PERIOD_US - 1));
        tim2.egr().write(|w| w.ug().set_bit());
        tim2.sr().write(|w| w.bits(0));
        let tim4 = &*pac::TIM4::ptr();
        tim4.psc().write(|w| w.bits(psc));
        tim4.arr()
            .write(|w| w.bits(1_000_000 / crate::board::DEADLINE_HZ - 1));
        tim4.egr().write(|w| w.ug().set_bit());
        tim4.sr().write(|w| w.bits(0));
    }
}

/// After each tick under QEMU: at [`QEMU_TICKS`] the summary line, then exit 0 if the motor is
/// off (the host's commands of the run have stopped by then, so the watchdog must have tripped).
#[cfg(feature = "qemu")]
pub fn qemu_after_tick(
    k: u32,
    motor_on: bool,
    stats: &endoctl::board::BoardEndStats,
    state: Option<endoctl::workflow::State>,
) {
    use core::sync::atomic::Ordering::Relaxed;
    if motor_on {
        MOTOR_ON_TICKS.fetch_add(1, Relaxed);
    }
    let now = cortex_m::peripheral::SYST::get_current();
    let last = LAST_SYST.swap(now, Relaxed);
    // After the first tick, and far below the 24-bit counter's 100 ms wrap at 168 MHz.
    if k > 1 {
        let d = last.wrapping_sub(now) & 0x00FF_FFFF;
        PERIOD_MIN.fetch_min(d, Relaxed);
        PERIOD_MAX.fetch_max(d, Relaxed);
    }
    if k < QEMU_TICKS {
        return;
    }
    cortex_m_semihosting::hprintln!(
        "endoctl-stm32f4: ticks={} state={:?} commands={} crc_errors={} format_errors={} stale_commands={} frame_errors={} watchdog_periods={} samples={} motor_on_ticks={} deadline_trips={} rx_overflows={} board_time_us={} period_core_clocks={}..{} motor_on={}",
        k,
        state,
        stats.commands,
        stats.crc_errors,
        stats.format_errors,
        stats.stale_commands,
        stats.frame_errors,
        stats.watchdog_periods,
        stats.samples,
        MOTOR_ON_TICKS.load(core::sync::atomic::Ordering::Relaxed),
        deadline_trips(),
        rx_overflows(),
        crate::clock::now_us(),
        PERIOD_MIN.load(Relaxed),
        PERIOD_MAX.load(Relaxed),
        motor_on
    );
    motor_off();
    cortex_m_semihosting::debug::exit(if motor_on {
        cortex_m_semihosting::debug::EXIT_FAILURE
    } else {
        cortex_m_semihosting::debug::EXIT_SUCCESS
    });
}

/// Under QEMU only: SysTick free-running on the core clock (QEMU's netduinoplus2 runs it at
/// 168 MHz of virtual time whatever the RCC says), to measure the tick period independently of
/// the STM32 timers.
#[cfg(feature = "qemu")]
pub fn qemu_systick(mut syst: cortex_m::peripheral::SYST) {
    syst.set_clock_source(cortex_m::peripheral::syst::SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();
}

/// The shortest and longest tick-to-tick SysTick interval seen (QEMU summary), core clocks.
#[cfg(feature = "qemu")]
static PERIOD_MIN: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(u32::MAX);
#[cfg(feature = "qemu")]
static PERIOD_MAX: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);
#[cfg(feature = "qemu")]
static LAST_SYST: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// Ticks at whose end the motor ran (QEMU summary).
#[cfg(feature = "qemu")]
static MOTOR_ON_TICKS: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// Under QEMU only: one frame delimiter on the link once the UART receives, so that the test's
/// host (`qemu/host_link.py`) knows when its commands will be heard (QEMU drops the bytes that
/// arrive before the USART is enabled). A delimiter alone is an empty frame, ignored by a
/// receiver; the board proper sends nothing before the host's first command.
#[cfg(feature = "qemu")]
pub fn qemu_link_ready(
    mut tx: stm32f4xx_hal::serial::Tx<pac::USART1>,
) -> stm32f4xx_hal::serial::Tx<pac::USART1> {
    let _ = nb::block!(embedded_hal_nb::serial::Write::write(
        &mut tx,
        endoctl::board::FRAME_DELIMITER
    ));
    tx
}
