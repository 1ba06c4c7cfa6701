//! endoctl on an STM32F405/F407 under RTIC 2: the 500 Hz control tick on a timer interrupt,
//! defmt telemetry over RTT, and the PTM I/O board's side of the host link over a UART.
//!
//! # Tasks (RTIC 2; a higher number preempts a lower)
//! | task | kind | priority | does |
//! |---|---|---|---|
//! | `deadline` | hardware, TIM4 update, 1 kHz | 5 | the motor's command deadline (`HandpieceMotor::watchdog`): the motor off when no tick has applied a command for 3 periods |
//! | `uart_rx` | hardware, USART1 | 4 | one received byte → the frame decoder; a complete frame → the command queue (a few µs) |
//! | `tick` | hardware, TIM2 update, 500 Hz | 3 | feeds the IWDG; reads the ADS131M06 (`StringPots`) and the e-stop; steps `Controller<f32>`; takes the queued host commands (`BoardEnd`); drives `HandpieceMotor`; spawns the sample and the telemetry |
//! | `link_tx` | software | 2 | frames one `BoardSample` (COBS) and writes it to USART1 |
//! | `telemetry` | software | 1 | defmt lines: a summary every 250 ticks, each change of state or faults |
//! | `idle` | | 0 | `wfi` |
//!
//! The receive interrupt sits above the tick because the USART holds one byte: at 921,600 baud a
//! byte comes every 10.9 µs, shorter than a tick, so below the tick it would overrun. It shares
//! nothing with the tick but a lock-free single-producer single-consumer queue.
//!
//! # Modes (the MODE strap, read once at start-up)
//! - **Controller** (strap open, reads high): the motor follows `Controller<f32>`'s handpiece
//!   command. This board has no F/T sensor or robot link: without them the controller holds,
//!   then halts on F1 (no wrench, no joints), with the motor off (the inputs that would carry
//!   them are marked in `tick`).
//! - **I/O board** (strap to ground): the board of the host runtime (docs/io-board.md). The
//!   motor follows the host's `BoardCommand`s, and turns off when none has been valid for
//!   `WATCHDOG_PERIODS` = 3 periods; every period's string lengths go out in a `BoardSample`
//!   (after the host's first command). The controller still runs, as a shadow: its output is
//!   logged, never driven.
//!
//! In both modes the motor is off on any fault: a failed read leaves the last good sample to age
//! into F1 (controller) or sends the sample with its fault bits (board); an e-stop, a driver
//! error, a panic or a hard fault turns the enable line off; a stopped tick stops feeding the
//! independent watchdog (a reset in 20 ms) and lets the motor's own command deadline (the
//! `deadline` task, 6 ms) turn it off.
//!
//! # Why a UART and not Ethernet
//! The STM32F405 has no Ethernet MAC (the F407 has), QEMU's STM32F405 models a USART and no
//! Ethernet, and the fixed-size datagrams framed with COBS (`endoctl::board::encode_frame`) keep
//! the same codec, CRC and sequence rules as UDP with no network stack on the board; at 921,600
//! baud both directions fit in a 2 ms period with room to spare (README.md, "The link").
#![no_std]
#![no_main]

mod board;
mod fail_safe;

use defmt_rtt as _;

#[rtic::app(device = stm32f4xx_hal::pac, peripherals = true, dispatchers = [SPI2, SPI3])]
mod app {
    use embedded_hal_bus::spi::{ExclusiveDevice, NoDelay};
    use endoctl::board::{
        BoardEnd, BoardSample, BoardStatus, COMMAND_LEN, FrameDecoder, MAX_FRAME_LEN, encode_frame,
        read_fault_status,
    };
    use endoctl::hal::{EStop, HandpieceMotor, StringPots};
    use endoctl::workflow::State;
    use endoctl::{Controller, Inputs, Instant};
    use heapless::spsc::{Consumer, Producer, Queue};
    use stm32f4xx_hal::gpio::{Input, Output, PA4, PB12, PC7, PC8};
    use stm32f4xx_hal::pac::{self, TIM2, TIM3, TIM4, USART1};
    use stm32f4xx_hal::prelude::*;
    use stm32f4xx_hal::rcc::Config;
    use stm32f4xx_hal::serial::{self, Rx, Serial, Tx};
    use stm32f4xx_hal::spi::{Mode, Phase, Polarity, Spi};
    use stm32f4xx_hal::timer::{CounterHz, Event, Flag, PwmChannel};
    use stm32f4xx_hal::watchdog::IndependentWatchdog;

    use crate::board;

    /// The ADS131M06 on SPI1 with its chip select.
    type Pots = StringPots<ExclusiveDevice<Spi<pac::SPI1>, PA4<Output>, NoDelay>, f32>;
    /// The motor: TIM3 channel 1 PWM, direction and enable pins.
    type Motor = HandpieceMotor<PwmChannel<TIM3, 0>, PC7<Output>, PC8<Output>, f32>;

    /// What the receive interrupt hands to the tick: a command datagram, or a dropped frame.
    #[derive(Clone, Copy)]
    pub enum Received {
        /// A frame carrying 16 bytes (checked by `BoardEnd::on_command`).
        Command([u8; COMMAND_LEN]),
        /// A frame that was dropped (framing error, or not a command's length).
        Dropped,
    }

    /// Which source drives the motor (module docs).
    #[derive(Clone, Copy, PartialEq, Eq, defmt::Format)]
    pub enum RunMode {
        /// The on-board controller.
        Controller,
        /// The host, through the link.
        IoBoard,
    }

    /// One tick's report for the telemetry task.
    #[derive(Clone, Copy, defmt::Format)]
    pub struct Report {
        /// Ticks since start.
        pub tick: u32,
        /// The controller's state (`None`: it could not be built).
        pub state: Option<State>,
        /// The controller's fault bits.
        pub faults: u16,
        /// The motor runs.
        pub motor_on: bool,
        /// The motor's speed command, rpm.
        pub rpm: u32,
        /// The last read of the strings failed.
        pub read_failed: bool,
        /// The e-stop is pressed.
        pub estop: bool,
        /// Host commands taken.
        pub commands: u32,
        /// Command datagrams refused (CRC, format, stale).
        pub refused: u32,
        /// Frames dropped by the framing.
        pub frames_dropped: u32,
        /// Periods ended with the watchdog tripped.
        pub watchdog_periods: u32,
        /// Samples that could not be handed to `link_tx` (it was still sending).
        pub samples_dropped: u32,
        /// Times the motor's command deadline turned the motor off.
        pub deadline_trips: u32,
        /// Frames the receive interrupt dropped because the queue to the tick was full.
        pub rx_overflows: u32,
    }

    #[shared]
    struct Shared {
        motor: Motor,
    }

    #[local]
    struct Local {
        timer: CounterHz<TIM2>,
        deadline_timer: CounterHz<TIM4>,
        iwdg: IndependentWatchdog,
        pots: Pots,
        estop: EStop<PB12<Input>>,
        controller: &'static mut Controller<f32>,
        link: BoardEnd,
        mode: RunMode,
        commands: Consumer<'static, Received>,
        rx: Rx<USART1>,
        frames: FrameDecoder,
        queue_in: Producer<'static, Received>,
        tx: Tx<USART1>,
    }

    #[init(local = [
        controller_slot: Controller<f32> = Controller::uninit(),
        queue: Queue<Received, { board::COMMAND_QUEUE }> = Queue::new(),
    ])]
    fn init(cx: init::Context) -> (Shared, Local) {
        let dp = cx.device;
        #[cfg(feature = "qemu")]
        crate::fail_safe::qemu_systick(cx.core.SYST);
        #[cfg(not(feature = "qemu"))]
        let clocks = Config::hse(8.MHz())
            .sysclk(168.MHz())
            .pclk1(42.MHz())
            .pclk2(84.MHz());
        // QEMU models no RCC: the PLL would never lock. Stay on the 16 MHz HSI.
        #[cfg(feature = "qemu")]
        let clocks = Config::hsi();
        let mut rcc = dp.RCC.freeze(clocks);

        // The motor first, to off, before anything can fail.
        let gpioa = dp.GPIOA.split(&mut rcc);
        let gpiob = dp.GPIOB.split(&mut rcc);
        let gpioc = dp.GPIOC.split(&mut rcc);
        let (_pwm, (ch1, ..)) = dp.TIM3.pwm_hz(board::MOTOR_PWM_HZ.Hz(), &mut rcc);
        let mut pwm = ch1.with(gpioc.pc6);
        pwm.enable();
        let dir = gpioc.pc7.into_push_pull_output();
        let en = gpioc.pc8.into_push_pull_output();
        let motor = match HandpieceMotor::new(pwm, dir, en, board::motor_config()) {
            Ok(m) => m,
            Err(e) => crate::fail_safe::halt("motor driver", e),
        };

        let estop = EStop::new(gpiob.pb12.into_pull_up_input(), board::ESTOP_ACTIVE);
        let strap = gpiob.pb13.into_pull_up_input();
        let mode = if strap.is_low() {
            RunMode::IoBoard
        } else {
            RunMode::Controller
        };

        // The ADS131M06: SPI mode 1 (CPOL 0, CPHA 1), chip select PA4.
        let spi = Spi::new(
            dp.SPI1,
            (Some(gpioa.pa5), Some(gpioa.pa6), Some(gpioa.pa7)),
            Mode {
                polarity: Polarity::IdleLow,
                phase: Phase::CaptureOnSecondTransition,
            },
            board::ADC_SPI_HZ.Hz(),
            &mut rcc,
        );
        let mut cs = gpioa.pa4.into_push_pull_output();
        cs.set_high();
        let Ok(device) = ExclusiveDevice::new_no_delay(spi, cs);
        let mut pots = match StringPots::new(device, board::string_pot_config()) {
            Ok(p) => p,
            Err(e) => crate::fail_safe::halt("string ADC configuration", e),
        };
        if let Err(e) = pots.init() {
            // Not fatal: every read fails the same way, the controller sees F1 and the host a
            // board fault, and the motor stays off.
            defmt::error!("string ADC init failed: {}", e);
        }

        // The host link: USART1 (PA9 TX, PA10 RX), 8N1, receive interrupt.
        let serial: Serial<USART1> = match Serial::new(
            dp.USART1,
            (gpioa.pa9, gpioa.pa10),
            serial::Config::default().baudrate(board::LINK_BAUD.bps()),
            &mut rcc,
        ) {
            Ok(s) => s,
            Err(_) => crate::fail_safe::halt("link UART", ()),
        };
        let (tx, mut rx) = serial.split();
        rx.listen();
        #[cfg(feature = "qemu")]
        let tx = crate::fail_safe::qemu_link_ready(tx);
        let (queue_in, commands) = cx.local.queue.split();

        if board::init_controller(cx.local.controller_slot).is_err() {
            defmt::error!("controller configuration refused: the motor stays off");
        }

        let mut iwdg = IndependentWatchdog::new(dp.IWDG);
        iwdg.start(board::IWDG_MS.millis());

        let mut timer = dp.TIM2.counter_hz(&mut rcc);
        if timer.start(board::TICK_HZ.Hz()).is_err() {
            crate::fail_safe::halt("tick timer", ());
        }
        let mut deadline_timer = dp.TIM4.counter_hz(&mut rcc);
        if deadline_timer.start(board::DEADLINE_HZ.Hz()).is_err() {
            crate::fail_safe::halt("deadline timer", ());
        }
        #[cfg(feature = "qemu")]
        crate::fail_safe::qemu_timer_clocks();
        timer.listen(Event::Update);
        deadline_timer.listen(Event::Update);
        crate::clock::start(dp.TIM5, &mut rcc);

        defmt::info!(
            "endoctl-firmware-stm32f4: mode {}, sysclk {} Hz",
            mode,
            rcc.clocks.sysclk().raw()
        );
        (
            Shared { motor },
            Local {
                timer,
                deadline_timer,
                iwdg,
                pots,
                estop,
                controller: cx.local.controller_slot,
                link: BoardEnd::new(),
                mode,
                commands,
                rx,
                frames: FrameDecoder::new(),
                queue_in,
                tx,
            },
        )
    }

    #[idle]
    fn idle(_: idle::Context) -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// One byte from the host: framing only; the datagram is judged in `tick`.
    #[task(binds = USART1, priority = 4, local = [rx, frames, queue_in])]
    fn uart_rx(cx: uart_rx::Context) {
        // Each read takes a byte or clears an error (overrun, noise, framing); an error ends
        // the frame being received (it is then refused by its COBS structure or its CRC).
        while let Ok(byte) = embedded_hal_nb::serial::Read::read(cx.local.rx) {
            let Some(frame) = cx.local.frames.push(byte) else {
                continue;
            };
            let item = match frame {
                Ok(bytes) => match <[u8; COMMAND_LEN]>::try_from(bytes) {
                    Ok(datagram) => Received::Command(datagram),
                    Err(_) => Received::Dropped,
                },
                Err(_) => Received::Dropped,
            };
            // A full queue means the tick has stopped taking commands: drop and count (the
            // watchdog covers it).
            if cx.local.queue_in.enqueue(item).is_err() {
                crate::fail_safe::rx_overflowed();
            }
        }
    }

    /// The motor's command deadline, independent of the tick (module docs, "Tasks").
    #[task(binds = TIM4, priority = 5, shared = [motor], local = [deadline_timer])]
    fn deadline(mut cx: deadline::Context) {
        cx.local.deadline_timer.clear_flags(Flag::Update);
        let now = Instant::from_micros(crate::clock::now_us());
        match cx.shared.motor.lock(|m| m.watchdog(now)) {
            Ok(false) => {}
            Ok(true) => crate::fail_safe::deadline_tripped(),
            // A pin that cannot be written: the registers directly.
            Err(_) => crate::fail_safe::motor_off(),
        }
    }

    /// The control period (module docs, "Tasks").
    #[task(binds = TIM2, priority = 3, shared = [motor], local = [
        timer, iwdg, pots, estop, controller, link, mode, commands,
        k: u32 = 0, last_state: Option<State> = None, last_faults: u16 = 0, samples_dropped: u32 = 0,
    ])]
    fn tick(cx: tick::Context) {
        let mut motor = cx.shared.motor;
        let l = cx.local;
        l.timer.clear_flags(Flag::Update);
        l.iwdg.feed();
        let now = Instant::from_micros(crate::clock::now_us());
        *l.k = l.k.wrapping_add(1);

        // Sense.
        let read = l.pots.read(now);
        // Pressed, or unreadable (fail-safe).
        let estop = l.estop.pressed();
        let inputs = Inputs::<f32> {
            strings: l.pots.last(),
            // This board has no F/T sensor and no robot link: wire them here.
            wrench: None,
            joints: None,
            robot_fault: false,
            event: None,
            estop,
        };

        // Decide.
        // `None` when the configuration was refused (the controller then commands nothing).
        let tick = l.controller.try_step(now, &inputs).ok();
        while let Some(item) = l.commands.dequeue() {
            match item {
                Received::Command(bytes) => {
                    let _ = l.link.on_command(&bytes);
                }
                Received::Dropped => l.link.frame_dropped(),
            }
        }
        let host = l.link.end_period(estop);
        let command = match *l.mode {
            RunMode::IoBoard => host.to_handpiece::<f32>(),
            RunMode::Controller => match &tick {
                Some(t) if !estop => t.handpiece,
                _ => endoctl::workflow::Handpiece::off(),
            },
        };

        // Act: any error has already disabled the motor.
        let out = motor.lock(|m| m.apply(now, &command));
        let motor_on = out.map(|o| o.enabled).unwrap_or(false);

        // Report.
        // A failed read goes out as zeros with its fault bits (never the last good lengths
        // under a new number), stamped now; a good one with the time it was latched.
        let (lengths, latched, status) = match &read {
            Ok(s) => (s.value, s.at, BoardStatus::OK),
            Err(e) => ([0.0f32; 6], now, read_fault_status(e)),
        };
        if let Some(sample) = l.link.sample(latched.as_micros(), &lengths, status)
            && link_tx::spawn(sample).is_err()
        {
            *l.samples_dropped = l.samples_dropped.wrapping_add(1);
        }
        let state = tick.as_ref().map(|t| t.state);
        let faults = tick.as_ref().map_or(0, |t| t.faults.bits());
        let changed = state != *l.last_state || faults != *l.last_faults;
        *l.last_state = state;
        *l.last_faults = faults;
        if changed || l.k.is_multiple_of(board::TELEMETRY_EVERY) {
            let st = l.link.stats();
            let _ = telemetry::spawn(Report {
                tick: *l.k,
                state,
                faults,
                motor_on,
                rpm: command.rpm as u32,
                read_failed: read.is_err(),
                estop,
                commands: st.commands,
                refused: st
                    .crc_errors
                    .saturating_add(st.format_errors)
                    .saturating_add(st.stale_commands),
                frames_dropped: st.frame_errors,
                watchdog_periods: st.watchdog_periods,
                samples_dropped: *l.samples_dropped,
                deadline_trips: crate::fail_safe::deadline_trips(),
                rx_overflows: crate::fail_safe::rx_overflows(),
            });
        }
        #[cfg(feature = "qemu")]
        crate::fail_safe::qemu_after_tick(*l.k, motor_on, &l.link.stats(), state);
    }

    /// Sends one sample to the host: COBS frame, blocking byte writes (0.54 ms at 921,600 baud,
    /// preempted by the tick and the receive interrupt).
    #[task(priority = 2, local = [tx])]
    async fn link_tx(cx: link_tx::Context, sample: BoardSample) {
        let mut frame = [0u8; MAX_FRAME_LEN];
        let Ok(n) = encode_frame(&sample.encode(), &mut frame) else {
            return;
        };
        for &b in frame.get(..n).unwrap_or(&[]) {
            let _ = nb::block!(embedded_hal_nb::serial::Write::write(cx.local.tx, b));
        }
    }

    /// The telemetry lines (defmt over RTT).
    #[task(priority = 1)]
    async fn telemetry(_: telemetry::Context, r: Report) {
        defmt::info!("tick {}", r);
    }
}

/// The controller's clock: TIM5, a 32-bit timer counting µs, extended to 64 bits.
mod clock {
    use core::sync::atomic::{AtomicU32, Ordering};

    use stm32f4xx_hal::pac::TIM5;
    use stm32f4xx_hal::rcc::{Enable, Rcc, Reset};

    static HIGH: AtomicU32 = AtomicU32::new(0);
    static LAST: AtomicU32 = AtomicU32::new(0);

    /// Starts TIM5 free-running at 1 MHz over the whole 32-bit range.
    pub fn start(tim: TIM5, rcc: &mut Rcc) {
        TIM5::enable(rcc);
        TIM5::reset(rcc);
        #[cfg(not(feature = "qemu"))]
        let clk = rcc.clocks.timclk1().raw();
        #[cfg(feature = "qemu")]
        let clk = crate::fail_safe::QEMU_TIMER_HZ;
        let psc = (clk / 1_000_000).saturating_sub(1);
        tim.psc().write(|w| w.psc().set(psc as u16));
        tim.arr().write(|w| w.arr().set(u32::MAX));
        tim.egr().write(|w| w.ug().set_bit());
        tim.cr1().modify(|_, w| w.cen().set_bit());
        // `tim` is dropped here: nobody else can take TIM5 (the PAC hands it out once), and
        // `now_us` only reads its counter.
    }

    /// µs since [`start`]. Called at least every 2 ms (the tick, the deadline), far below the
    /// 71-minute wrap; the extension runs in a critical section (a few instructions) because
    /// both callers may preempt each other.
    pub fn now_us() -> u64 {
        cortex_m::interrupt::free(|_| {
            // SAFETY: a read of the counter register of a timer that only `start` configured.
            let cnt = unsafe { (*TIM5::ptr()).cnt().read().bits() };
            let mut high = HIGH.load(Ordering::Relaxed);
            if cnt < LAST.load(Ordering::Relaxed) {
                high = high.wrapping_add(1);
                HIGH.store(high, Ordering::Relaxed);
            }
            LAST.store(cnt, Ordering::Relaxed);
            (u64::from(high) << 32) | u64::from(cnt)
        })
    }
}
