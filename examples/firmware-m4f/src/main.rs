//! endoctl on a Cortex-M4F under QEMU (mps2-an386): runs the scripted procedure of
//! `scenario.rs` through `Controller<f32>`, checks every tick against the host's run of the
//! same file (`build.rs`), measures instructions per `step`, peak stack and flash, prints
//!
//! `endoctl-firmware: ticks=N instructions_per_tick=X stack_bytes=Y flash_bytes=Z`
//!
//! and exits (semihosting) with status 0 only if every tick matched.
//!
//! # Method
//! - **Instructions.** QEMU's DWT cycle counter reads 0, but with `-icount shift=0` virtual
//!   time advances 1 ns per instruction, and SysTick (core clock) counts that time. The number of
//!   instructions per SysTick count is calibrated at start-up with a loop of known length
//!   (`subs`/`bne`, 2 instructions per turn, two lengths so the fixed overhead cancels), then
//!   each `step` is timed with SysTick reads around it. Resolution: one count.
//! - **Stack.** RAM from the end of `.bss` up to just below the current stack pointer is painted
//!   with a pattern and scanned after the construction (`build`, out of line: the controller
//!   lives in a static initialised with `Controller::uninit` and is configured in place with
//!   `init_from_parts`; the scenario is moved into a static). In the loop a 32 KiB window below main's stack pointer
//!   is scanned and repainted before each `step` (the deepest use by everything else) and after
//!   it (the `step`'s own). Peak = top of the stack − deepest address touched.
//! - **Flash.** From cortex-m-rt's linker symbols: the image ends at the load address of
//!   `.data` plus its size (vector table, `.text`, `.rodata`, `.data` initialisers).
#![no_std]
#![no_main]

#[cfg(not(feature = "panic-link-check"))]
mod fastmath;
mod scenario;

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use core::sync::atomic::{AtomicBool, Ordering};

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use endoctl::workflow::State;
use endoctl::{Controller, Inputs, Tick};

use scenario::{Record, Scenario, TICKS};

include!(concat!(env!("OUT_DIR"), "/expected.rs"));

/// Tolerances of the comparison with the host's f64 and f32 runs (states, faults, hold and the
/// handpiece flags are compared exactly). Joint velocities: rad/s plus relative; depth mm; rpm.
const QD_ABS: f64 = 2e-4;
const QD_REL: f64 = 1e-2;
const DEPTH_ABS: f64 = 2e-3;
const RPM_ABS: f64 = 1e-3;

const PAINT: u32 = 0xA5C3_5A3C;
const WINDOW_BYTES: usize = 32 * 1024;

unsafe extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
    static __sidata: u32;
    static __sdata: u32;
    static __edata: u32;
}

fn now_counts() -> u32 {
    SYST::get_current()
}

/// SysTick counts elapsed between two readings of the down-counter (24 bit).
fn elapsed(before: u32, after: u32) -> u32 {
    before.wrapping_sub(after) & 0x00FF_FFFF
}

#[inline(never)]
fn spin(turns: u32) {
    // 2 instructions per turn.
    unsafe {
        core::arch::asm!(
            "1:",
            "subs {0}, {0}, #1",
            "bne 1b",
            inout(reg) turns => _,
            options(nomem, nostack),
        );
    }
}

/// Instructions per SysTick count, as (instructions, counts) of the calibration.
fn calibrate() -> (u64, u64) {
    let (n1, n2) = (250_000u32, 750_000u32);
    let t = now_counts();
    spin(n1);
    let c1 = elapsed(t, now_counts());
    let t = now_counts();
    spin(n2);
    let c2 = elapsed(t, now_counts());
    (2 * u64::from(n2 - n1), u64::from(c2.saturating_sub(c1)))
}

fn sp() -> usize {
    cortex_m::register::msp::read() as usize
}

fn paint(from: usize, to: usize) {
    let mut a = from & !3;
    while a + 4 <= to {
        unsafe { write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
}

/// The lowest address in `[from, to)` that no longer holds the paint (`to` if none).
fn deepest(from: usize, to: usize) -> usize {
    let mut a = from & !3;
    while a + 4 <= to {
        if unsafe { read_volatile(a as *const u32) } != PAINT {
            return a;
        }
        a += 4;
    }
    to
}

/// A float in scientific notation with 4 significant digits, formatted with integer arithmetic
/// (so that core's float formatting, and its panic paths, are not linked: see the
/// `panic-link-check` feature).
struct Sci(f64);

impl core::fmt::Display for Sci {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut x = self.0;
        if x.is_nan() {
            return f.write_str("NaN");
        }
        if x < 0.0 {
            f.write_str("-")?;
            x = -x;
        }
        if x == 0.0 {
            return f.write_str("0");
        }
        if x.is_infinite() {
            return f.write_str("inf");
        }
        let mut e = 0i32;
        while x >= 10.0 {
            x /= 10.0;
            e += 1;
        }
        while x < 1.0 {
            x *= 10.0;
            e -= 1;
        }
        let mut m = (x * 1000.0 + 0.5) as u32;
        if m >= 10_000 {
            m /= 10;
            e += 1;
        }
        write!(f, "{}.{:03}e{}", m / 1000, m % 1000, e)
    }
}

/// A [`Record`] for the mismatch message (no float formatting, see [`Sci`]).
struct Show<'a>(&'a Record);

impl core::fmt::Display for Show<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let r = self.0;
        write!(
            f,
            "{:?} faults={:#06x} hold={} enabled={} reverse={} rpm={} depth={} qd=[",
            r.state,
            r.faults,
            r.hold,
            r.enabled,
            r.reverse,
            Sci(r.rpm),
            Sci(r.depth)
        )?;
        for (i, q) in r.qd.iter().enumerate() {
            write!(f, "{}{}", if i == 0 { "" } else { ", " }, Sci(*q))?;
        }
        f.write_str("]")
    }
}

struct Check {
    mismatches: u32,
    first: Option<u32>,
    max_qd_f64: f64,
    max_qd_f32: f64,
    max_depth_f64: f64,
    max_depth_f32: f64,
}

impl Check {
    #[inline(never)]
    fn record(&mut self, k: u32, got: &Record) {
        let (Some(a), Some(b)) = (EXPECTED_F64.get(k as usize), EXPECTED_F32.get(k as usize))
        else {
            self.fail(k);
            return;
        };
        for (want, is64) in [(a, true), (b, false)] {
            let exact = got.state == want.state
                && got.faults == want.faults
                && got.hold == want.hold
                && got.enabled == want.enabled
                && got.reverse == want.reverse;
            let rpm_ok = (got.rpm - want.rpm).abs() <= RPM_ABS;
            let mut qd_ok = true;
            let mut qd_err: f64 = 0.0;
            for (g, w) in got.qd.iter().zip(want.qd) {
                let e = (g - w).abs();
                qd_err = qd_err.max(e);
                qd_ok &= e <= QD_ABS + QD_REL * w.abs();
            }
            let d_err = (got.depth - want.depth).abs();
            if is64 {
                self.max_qd_f64 = self.max_qd_f64.max(qd_err);
                self.max_depth_f64 = self.max_depth_f64.max(d_err);
            } else {
                self.max_qd_f32 = self.max_qd_f32.max(qd_err);
                self.max_depth_f32 = self.max_depth_f32.max(d_err);
            }
            if !(exact && rpm_ok && qd_ok && d_err <= DEPTH_ABS) {
                if self.first.is_none() {
                    hprintln!(
                        "endoctl-firmware: tick {} differs from the host {}: target {} host {}",
                        k,
                        if is64 { "f64" } else { "f32" },
                        Show(got),
                        Show(want)
                    );
                }
                self.fail(k);
            }
        }
    }

    fn fail(&mut self, k: u32) {
        self.mismatches += 1;
        self.first.get_or_insert(k);
    }
}

fn state_index(s: State) -> usize {
    match s {
        State::Idle => 0,
        State::Insertion => 1,
        State::CleaningShaping => 2,
        State::Reverse => 3,
        State::Disengage => 4,
        State::Troubleshooting => 5,
        State::Halted => 6,
    }
}

const STATE_NAMES: [&str; 7] = [
    "Idle",
    "Insertion",
    "CleaningShaping",
    "Reverse",
    "Disengage",
    "Troubleshooting",
    "Halted",
];

// Kept out of line so that their locals are not part of main's frame.
#[inline(never)]
fn inputs(s: &mut Scenario<f32>) -> Inputs<f32> {
    s.inputs()
}

#[inline(never)]
fn apply(s: &mut Scenario<f32>, t: &Tick<f32>) {
    s.apply(t)
}

#[inline(never)]
fn step(c: &mut Controller<f32>, s: &Scenario<f32>, i: &Inputs<f32>) -> Tick<f32> {
    c.step(s.now(), i)
}

fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// The controller, in a `static` initialised with the constant [`Controller::uninit`] (in
/// `.data`: no byte of it passes through the stack), handed out once.
fn controller_slot() -> Option<&'static mut Controller<f32>> {
    static TAKEN: AtomicBool = AtomicBool::new(false);
    static mut CONTROLLER: Controller<f32> = Controller::uninit();
    if TAKEN.swap(true, Ordering::AcqRel) {
        return None;
    }
    // SAFETY: `TAKEN` lets this run once, so the reference is the only one to the static.
    Some(unsafe { &mut *addr_of_mut!(CONTROLLER) })
}

/// Configures the controller in place (the rig preset's configuration written into the
/// controller's own field by field with `init_from_parts`: neither the controller nor its
/// configuration is built on the stack) and builds the scenario (with the ADC bring-up) into a
/// static (cortex-m's `singleton!`), out of line so that the construction's temporaries are not
/// part of main's frame.
#[inline(never)]
fn build() -> Option<(&'static mut Controller<f32>, &'static mut Scenario<f32>)> {
    let c = controller_slot()?;
    if c.init_from_parts(
        scenario::WORKING_LENGTH_MM as f32,
        &scenario::frames(),
        &endoctl::ptm::Geometry::posterior(),
        &endoctl::preset::gravity(),
        scenario::configure,
    )
    .is_err()
    {
        hprintln!("endoctl-firmware: the default configuration was refused");
        return None;
    }
    let Some(s) = Scenario::<f32>::new()
        .ok()
        .and_then(|s| cortex_m::singleton!(: Scenario<f32> = s))
    else {
        hprintln!("endoctl-firmware: the simulated ADC did not come up");
        return None;
    };
    Some((c, s))
}

#[entry]
fn main() -> ! {
    let Some(mut p) = cortex_m::Peripherals::take() else {
        exit(false)
    };
    p.SYST.set_clock_source(SystClkSource::Core);
    p.SYST.set_reload(0x00FF_FFFF);
    p.SYST.clear_current();
    p.SYST.enable_counter();

    // Paint the free RAM below the stack.
    let heap_start = addr_of!(__sheap) as usize;
    let stack_top = addr_of!(_stack_start) as usize;
    paint(heap_start, sp() - 64);

    // The DWT cycle counter, for the record: QEMU does not model it (it reads 0).
    p.DCB.enable_trace();
    p.DWT.enable_cycle_counter();
    let cyc0 = cortex_m::peripheral::DWT::cycle_count();
    let (cal_instr, cal_counts) = calibrate();
    let dwt_cycles = cortex_m::peripheral::DWT::cycle_count().wrapping_sub(cyc0);
    if cal_counts == 0 {
        hprintln!("endoctl-firmware: SysTick does not count (is -icount set?)");
        exit(false)
    }

    let Some((c, s)) = build() else { exit(false) };

    // The construction's peak (Controller::new, the scenario, the ADC bring-up), then repaint
    // for the loop.
    let init_stack = stack_top - deepest(heap_start, stack_top);
    paint(heap_start, sp() - 64);

    let mut check = Check {
        mismatches: 0,
        first: None,
        max_qd_f64: 0.0,
        max_qd_f32: 0.0,
        max_depth_f64: 0.0,
        max_depth_f32: 0.0,
    };
    let mut counts_max = 0u32;
    let mut worst = [(0u32, 0u32, State::Idle); 5];
    let mut counts_sum = 0u64;
    let mut per_state = [(0u64, 0u32, 0u32); 7];
    let mut deepest_any = stack_top;
    let mut step_stack_max = 0usize;
    let mut other_stack_max = 0usize;
    let main_frame = stack_top - sp();
    for k in 0..TICKS {
        let i = inputs(s);
        let base = sp();
        let win = base - WINDOW_BYTES;
        let d_other = deepest(win, base - 64);
        other_stack_max = other_stack_max.max(base - d_other);
        deepest_any = deepest_any.min(d_other);
        paint(win, base - 64);
        let t0 = now_counts();
        let t = step(c, s, &i);
        let n = elapsed(t0, now_counts());
        let d = deepest(win, base - 64);
        deepest_any = deepest_any.min(d);
        step_stack_max = step_stack_max.max(base - d);
        paint(win, base - 64);
        counts_max = counts_max.max(n);
        if let Some(w) = worst.iter_mut().min_by_key(|w| w.1)
            && n > w.1
        {
            *w = (k, n, t.state);
        }
        counts_sum += u64::from(n);
        if let Some(e) = per_state.get_mut(state_index(t.state)) {
            e.0 += u64::from(n);
            e.1 += 1;
            e.2 = e.2.max(n);
        }
        check.record(k, &Record::of(&t));
        apply(s, &t);
    }
    deepest_any = deepest_any.min(deepest(heap_start, stack_top));

    let instr = |counts: u64| (counts * cal_instr).checked_div(cal_counts).unwrap_or(0);
    let flash =
        addr_of!(__sidata) as usize + (addr_of!(__edata) as usize - addr_of!(__sdata) as usize);
    let ok = check.mismatches == 0;
    hprintln!(
        "endoctl-firmware: ticks={} instructions_per_tick={} stack_bytes={} flash_bytes={}",
        TICKS,
        instr(u64::from(counts_max)),
        init_stack.max(stack_top - deepest_any),
        flash
    );
    hprintln!(
        "endoctl-firmware-detail: instructions_mean={} init_stack_bytes={} loop_stack_bytes={} main_frame_bytes={} step_stack_bytes={} other_stack_bytes={} controller_bytes={} controller_config_bytes={} scenario_bytes={} reference_tables_bytes={} calibration_instructions={} calibration_counts={} dwt_cycles_during_calibration={}",
        instr(counts_sum) / u64::from(TICKS),
        init_stack,
        stack_top - deepest_any,
        main_frame,
        step_stack_max,
        other_stack_max,
        core::mem::size_of::<Controller<f32>>(),
        core::mem::size_of::<endoctl::ControllerConfig<f32>>(),
        core::mem::size_of::<Scenario<f32>>(),
        core::mem::size_of_val(&EXPECTED_F64) + core::mem::size_of_val(&EXPECTED_F32),
        cal_instr,
        cal_counts,
        dwt_cycles
    );
    for (name, (sum, n, max)) in STATE_NAMES.iter().zip(per_state) {
        if n > 0 {
            hprintln!(
                "endoctl-firmware-state: {} ticks={} instructions_mean={} instructions_max={}",
                name,
                n,
                instr(sum).checked_div(u64::from(n)).unwrap_or(0),
                instr(u64::from(max))
            );
        }
    }
    worst.sort_unstable_by_key(|w| u32::MAX - w.1);
    for (k, n, st) in worst {
        hprintln!(
            "endoctl-firmware-worst: tick={} state={:?} instructions={}",
            k,
            st,
            instr(u64::from(n))
        );
    }
    // Not in the panic-link-check variant: its nalgebra LU and PTM calls have panic paths of
    // their own, and that variant asks about the control tick.
    #[cfg(not(feature = "panic-link-check"))]
    fastmath::profile(&|f: &mut dyn FnMut()| {
        let t0 = now_counts();
        f();
        instr(u64::from(elapsed(t0, now_counts())))
    });
    hprintln!(
        "endoctl-firmware-check: {} max_qd_diff_vs_host_f64={} max_qd_diff_vs_host_f32={} max_depth_diff_vs_host_f64={} max_depth_diff_vs_host_f32={} mismatched_ticks={}",
        if ok { "match" } else { "MISMATCH" },
        Sci(check.max_qd_f64),
        Sci(check.max_qd_f32),
        Sci(check.max_depth_f64),
        Sci(check.max_depth_f32),
        check.mismatches
    );
    exit(ok)
}

#[cfg(not(feature = "panic-link-check"))]
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("endoctl-firmware: panic: {}", info);
    exit(false)
}

#[cfg(feature = "panic-link-check")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "C" {
        /// Defined nowhere: the link fails if any panic path is still reachable.
        fn endoctl_firmware_panic_path_is_reachable() -> !;
    }
    unsafe { endoctl_firmware_panic_path_is_reachable() }
}
