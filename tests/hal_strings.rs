//! The ADS131M06 string-potentiometer driver against embedded-hal-mock: the SPI frames it
//! sends, the conversion, and the F1/F3 answers (CRC, not ready, status, SPI error, range).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use embedded_hal::spi::{ErrorKind, ErrorType, Operation, SpiDevice};
use embedded_hal_mock::eh1::spi::{Mock, Transaction};
use endoctl::hal::ads131m06::{
    CODE_MAX, CODE_MIN, command_frame, encode, mode, reg, rreg, status, wreg, wreg_ack,
};
use endoctl::hal::{ChannelCalibration, SpiFault, StringPotConfig, StringPotError, StringPots};
use endoctl::{Duration, Fault, Instant};

const READY: u16 = status::WLENGTH_24 | status::DRDY_MASK;

fn cal() -> [ChannelCalibration<f64>; 6] {
    core::array::from_fn(|i| ChannelCalibration {
        offset_mm: 100.0 + i as f64,
        mm_per_count: if i % 2 == 0 { 1e-4 } else { -2e-4 },
    })
}

fn config() -> StringPotConfig<f64> {
    StringPotConfig::new(cal(), 80.0, 140.0)
}

/// One full-duplex frame: what the driver must send and what the ADC answers.
fn frame(tx: [u8; 24], rx: [u8; 24]) -> [Transaction<u8>; 3] {
    [
        Transaction::transaction_start(),
        Transaction::transfer(tx.to_vec(), rx.to_vec()),
        Transaction::transaction_end(),
    ]
}

fn null_frame(response: u16, codes: [i32; 6]) -> [Transaction<u8>; 3] {
    frame(command_frame(0, &[]), encode(response, &codes))
}

fn init_frames(id: u16, ack: u16) -> Vec<Transaction<u8>> {
    let mut v = Vec::new();
    v.extend(frame(
        command_frame(rreg(reg::ID, 1), &[]),
        encode(0x0510, &[0; 6]),
    ));
    v.extend(frame(
        command_frame(wreg(reg::MODE, 1), &[mode::RUN]),
        encode(id, &[0; 6]),
    ));
    v.extend(null_frame(ack, [0; 6]));
    v
}

#[test]
fn init_sends_rreg_id_wreg_mode_null_and_checks_the_replies() {
    let ex = init_frames(0x2610, wreg_ack(reg::MODE, 1));
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, config()).unwrap();
    p.init().unwrap();
    spi.done();
    // The frames on the wire: WREG MODE = 0x6100 then 0x0110 (RESET flag cleared).
    let f = command_frame(wreg(reg::MODE, 1), &[mode::RUN]);
    assert_eq!(&f[..6], &[0x61, 0x00, 0x00, 0x01, 0x10, 0x00]);
}

#[test]
fn init_refuses_a_part_with_another_channel_count() {
    // An ADS131M08 answers ID 0x28xx. Only two frames are sent: the check fails before NULL.
    let mut ex = init_frames(0x2810, 0);
    ex.truncate(6);
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, config()).unwrap();
    let e = p.init().unwrap_err();
    assert_eq!(
        e,
        StringPotError::Device {
            response: 0x2810,
            expected: 0x0600
        }
    );
    assert_eq!(e.fault(), Some(Fault::F1));
    spi.done();
}

#[test]
fn init_refuses_a_missing_wreg_acknowledgement() {
    let ex = init_frames(0x2600, 0x0510);
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, config()).unwrap();
    assert_eq!(
        p.init().unwrap_err(),
        StringPotError::Device {
            response: 0x0510,
            expected: 0x4100
        }
    );
    spi.done();
}

#[test]
fn read_converts_each_channel_with_its_calibration_and_dates_the_sample() {
    let codes = [0, 10_000, -20_000, 50_000, 1, -1];
    let ex = null_frame(READY, codes);
    let mut spi = Mock::new(&ex);
    let mut c = config();
    c.latency = Duration::from_micros(300);
    let mut p = StringPots::new(&mut spi, c).unwrap();
    assert!(p.last().is_none());
    let s = p.read(Instant::from_micros(10_000)).unwrap();
    let want = [
        100.0,
        101.0 - 2.0,
        102.0 - 2.0,
        103.0 - 10.0,
        104.0 + 1e-4,
        105.0 + 2e-4,
    ];
    for (got, w) in s.value.iter().zip(want) {
        assert!((got - w).abs() < 1e-12, "{got} {w}");
    }
    assert_eq!(s.at, Instant::from_micros(9_700));
    assert_eq!(p.last(), Some(s));
    spi.done();
}

/// A bad frame after a good one: the error, its fault, and `last()` keeps the old sample (with
/// its old time, so the controller's age check makes it F1).
fn after_good(rx: [u8; 24]) -> (StringPotError, Option<endoctl::Sample<[f64; 6]>>) {
    let mut ex = Vec::new();
    ex.extend(null_frame(READY, [0; 6]));
    ex.extend(frame(command_frame(0, &[]), rx));
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, config()).unwrap();
    let good = p.read(Instant::from_micros(2_000)).unwrap();
    let e = p.read(Instant::from_micros(4_000)).unwrap_err();
    assert_eq!(p.last(), Some(good));
    let last = p.last();
    spi.done();
    (e, last)
}

#[test]
fn f1_crc_error_rejects_the_frame() {
    let mut rx = encode(READY, &[5; 6]);
    rx[7] ^= 0x40; // one bit of channel 1
    let (e, last) = after_good(rx);
    assert!(matches!(e, StringPotError::Crc { computed, received } if computed != received));
    assert_eq!(e.fault(), Some(Fault::F1));
    assert_eq!(last.unwrap().at, Instant::from_micros(2_000));
}

#[test]
fn f1_channels_not_ready() {
    let (e, _) = after_good(encode(status::WLENGTH_24 | 0x1F, &[0; 6]));
    assert_eq!(e, StringPotError::NotReady { drdy: 0x1F });
    assert_eq!(e.fault(), Some(Fault::F1));
}

#[test]
fn f1_status_reset_resync_or_word_length() {
    for s in [
        READY | status::RESET,
        READY | status::F_RESYNC,
        READY | status::LOCK,
        (READY & !status::WLENGTH_MASK) | (0b10 << 8),
    ] {
        let (e, _) = after_good(encode(s, &[0; 6]));
        assert_eq!(e, StringPotError::Status { status: s });
        assert_eq!(e.fault(), Some(Fault::F1));
    }
}

/// An SPI device whose bus always fails.
#[derive(Debug)]
struct BrokenBus;
impl ErrorType for BrokenBus {
    type Error = ErrorKind;
}
impl SpiDevice for BrokenBus {
    fn transaction(&mut self, _: &mut [Operation<'_, u8>]) -> Result<(), ErrorKind> {
        Err(ErrorKind::Overrun)
    }
}

#[test]
fn f1_spi_error() {
    let mut p = StringPots::new(BrokenBus, config()).unwrap();
    let e = p.read(Instant::from_micros(2_000)).unwrap_err();
    assert_eq!(e, StringPotError::Spi(SpiFault::Overrun));
    assert_eq!(e.fault(), Some(Fault::F1));
    assert!(p.last().is_none());
    assert!(e.to_string().contains("Overrun"));
}

#[test]
fn f3_full_scale_code_is_a_sensor_fault() {
    for code in [CODE_MAX, CODE_MIN] {
        let (e, _) = after_good(encode(READY, &[0, 0, 0, code, 0, 0]));
        assert_eq!(e, StringPotError::Saturated { channel: 3, code });
        assert_eq!(e.fault(), Some(Fault::F3));
    }
}

#[test]
fn f3_length_out_of_range_carries_the_numbers() {
    // Channel 4: 104 mm + 1e-4 × 400_000 = 144 mm > 140 mm.
    let (e, _) = after_good(encode(READY, &[0, 0, 0, 0, 400_000, 0]));
    let StringPotError::OutOfRange {
        channel,
        length_mm,
        min_mm,
        max_mm,
    } = e
    else {
        panic!("{e:?}")
    };
    assert_eq!((channel, min_mm, max_mm), (4, 80.0, 140.0));
    assert!((length_mm - 144.0).abs() < 1e-4);
    assert_eq!(e.fault(), Some(Fault::F3));
    assert!(e.to_string().contains("s5"), "{e}");
    // Inside the range by one count: accepted.
    let ex = null_frame(READY, [0, 0, 0, 0, 359_999, 0]);
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, config()).unwrap();
    assert!(p.read(Instant::from_micros(2_000)).is_ok());
    spi.done();
}

#[test]
fn f14_config_is_validated() {
    let mut c = config();
    c.calibration[2].mm_per_count = 0.0;
    assert!(matches!(
        StringPots::new(BrokenBus, c).unwrap_err(),
        StringPotError::Config { .. }
    ));
    let mut c = config();
    c.calibration[0].offset_mm = f64::NAN;
    assert!(StringPots::new(BrokenBus, c).is_err());
    let c = StringPotConfig::new(cal(), 140.0, 80.0);
    let e = StringPots::new(BrokenBus, c).unwrap_err();
    assert_eq!(e.fault(), None);
}

/// The driver feeding the controller: strings read through the ADC drive a registration, then
/// CRC errors leave `last()` at its old time and the controller holds on F1 (then halts after
/// the hold time), never acting on the old lengths.
#[test]
fn f1_failed_reads_age_into_a_controller_hold() {
    use common::rig::{Rig, TICK_US};
    use endoctl::workflow::{Event, State};
    let scale = 1e-5;
    let flat = [ChannelCalibration {
        offset_mm: 0.0,
        mm_per_count: scale,
    }; 6];
    let mut r = Rig::new(20.0);
    let codes = |l: [f64; 6]| l.map(|x| (x / scale).round() as i32);
    let mut ex = Vec::new();
    let ticks_good = 4;
    for _ in 0..ticks_good {
        ex.extend(null_frame(READY, codes(r.lengths())));
    }
    let mut bad = encode(READY, &codes(r.lengths()));
    bad[4] ^= 1;
    for _ in 0..20 {
        ex.extend(frame(command_frame(0, &[]), bad));
    }
    let mut spi = Mock::new(&ex);
    let mut p = StringPots::new(&mut spi, StringPotConfig::new(flat, 0.0, 80.0)).unwrap();
    let events = [
        None,
        Some(Event::PtmConnected),
        Some(Event::Register),
        Some(Event::Start),
    ];
    for e in events {
        let now = Instant::from_micros(r.t + TICK_US);
        let s = p.read(now).unwrap();
        let t = r.step_with(|i, _| {
            i.strings = Some(s);
            i.event = e;
        });
        assert!(t.faults.is_empty(), "{t:?}");
    }
    assert_eq!(r.c.state(), State::Insertion);
    let mut held = 0;
    for k in 0..20 {
        let now = Instant::from_micros(r.t + TICK_US);
        assert!(p.read(now).unwrap_err().fault() == Some(Fault::F1));
        let last = p.last();
        let t = r.step_with(|i, _| i.strings = last);
        if k == 0 {
            // One period old = max_age_strings (2 ms): still accepted.
            assert!(t.faults.is_empty(), "{t:?}");
            continue;
        }
        assert!(t.joint_velocities_rad_s.iter().all(|v| *v == 0.0));
        // Until the halt; in Halted the strings are not needed, so no F1 is flagged there.
        if t.state == State::Insertion {
            assert!(t.faults.contains(Fault::F1), "{t:?}");
            assert!(t.telemetry.hold);
            assert_eq!(r.c.state(), State::Insertion);
            held += 1;
        } else {
            assert_eq!(t.state, State::Halted);
            assert!(!t.handpiece.enabled);
        }
    }
    // Hold for the 20 ms hold time (ticks 2..=11 at 2 ms), then Halt.
    assert!((9..=11).contains(&held), "{held}");
    assert_eq!(r.c.state(), State::Halted);
    spi.done();
}
