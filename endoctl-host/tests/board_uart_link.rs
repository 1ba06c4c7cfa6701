//! The board firmware's end (`endoctl::board::BoardEnd` with the COBS framing, what
//! `examples/firmware-stm32f4` runs) against the station's own end (`BoardLink`, the judge of
//! `UdpBoard`) and against the twin's simulated board (`BoardModel`): the same datagrams and the
//! same watchdog rule on both sides of the link. Periods are counted; no clock is read.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::Instant;
use endoctl::board::{
    BoardCommand, BoardEnd, BoardStatus, FrameDecoder, MAX_FRAME_LEN, WATCHDOG_PERIODS,
    encode_frame,
};
use endoctl::workflow::{Direction, Handpiece};
use endoctl_host::board::{BoardLink, Received};
use endoctl_host::twin::board_server::BoardModel;

const PERIOD_US: u64 = 2_000;
const LENGTHS: [f64; 6] = [101.0, 99.5, 110.25, 87.0, 95.125, 120.5];

fn frame(datagram: &[u8]) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode_frame(datagram, &mut out).unwrap();
    out[..n].to_vec()
}

/// Each datagram the byte stream carries (frames that fail are left out and counted).
fn deframe(rx: &mut FrameDecoder, bytes: &[u8], dropped: &mut u32) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for &b in bytes {
        match rx.push(b) {
            Some(Ok(d)) => out.push(d.to_vec()),
            Some(Err(_)) => *dropped += 1,
            None => {}
        }
    }
    out
}

fn hp(rpm: f64) -> Handpiece<f64> {
    Handpiece {
        rpm,
        direction: Direction::Reverse,
        enabled: true,
    }
}

// The station commands, the board answers, period after period, through the framing: the
// station's judge takes every sample with the lengths the board measured (F1: none stale), and
// the board runs the station's commands.
#[test]
fn the_station_and_the_board_firmware_agree_through_the_framing() {
    let mut station = BoardLink::new();
    let mut board = BoardEnd::new();
    let (mut to_board, mut to_station) = (FrameDecoder::new(), FrameDecoder::new());
    let mut dropped = 0;
    for k in 0..50u64 {
        let now = Instant::from_micros(k * PERIOD_US);
        let wire = frame(&station.command(now, &hp(150.0 + k as f64)));
        for d in deframe(&mut to_board, &wire, &mut dropped) {
            board.on_command(&d).unwrap();
        }
        let motor = board.end_period(false);
        assert_eq!((motor.rpm, motor.enabled), (150 + k as u32, true));
        assert_eq!(motor.direction, Direction::Reverse);
        let sample = board
            .sample(k * PERIOD_US, &LENGTHS, BoardStatus::OK)
            .unwrap();
        let wire = frame(&sample.encode());
        for d in deframe(&mut to_station, &wire, &mut dropped) {
            match station.on_datagram(now, &d) {
                Received::Sample(s) => assert_eq!(s.value, LENGTHS),
                other => panic!("period {k}: {other:?}"),
            }
        }
    }
    let st = station.stats();
    assert_eq!(
        (st.samples, st.stale, st.crc_errors, st.faults),
        (50, 0, 0, 0)
    );
    assert_eq!((board.stats().commands, dropped), (50, 0));
}

// A faulted read on the board (F2 at the station) and the board's watchdog bit as the station
// sees them: the faulted sample is never a length; the watchdog bit alone still is.
#[test]
fn f2_board_faults_and_the_watchdog_bit_reach_the_station() {
    let mut station = BoardLink::new();
    let mut board = BoardEnd::new();
    let mut rx = FrameDecoder::new();
    let mut dropped = 0;
    board
        .on_command(&BoardCommand::from_handpiece(0, &hp(200.0)).encode())
        .unwrap();
    board.end_period(false);
    let faulted = board
        .sample(0, &LENGTHS, BoardStatus::OK.with_adc_fault(3))
        .unwrap();
    let d = deframe(&mut rx, &frame(&faulted.encode()), &mut dropped);
    assert!(matches!(
        station.on_datagram(Instant::ZERO, &d[0]),
        Received::Fault(s) if s.adc_fault(3)
    ));
    for _ in 0..WATCHDOG_PERIODS {
        board.end_period(false);
    }
    let tripped = board.sample(0, &LENGTHS, BoardStatus::OK).unwrap();
    let d = deframe(&mut rx, &frame(&tripped.encode()), &mut dropped);
    assert!(matches!(
        station.on_datagram(Instant::ZERO, &d[0]),
        Received::Sample(_)
    ));
    assert_eq!(
        station.last_status().map(|s| s.motor_watchdog()),
        Some(true)
    );
}

// The firmware's watchdog (counted in periods) and the twin's simulated board (timed in µs)
// give the same motor state at the end of every period for the same pattern of lost commands.
#[test]
fn the_firmware_watchdog_matches_the_twins_board() {
    // true: the period's command arrives; false: it is lost.
    let pattern = [
        true, true, false, true, false, false, true, false, false, false, false, true, true, false,
        false, false, true,
    ];
    let mut board = BoardEnd::new();
    let mut twin = BoardModel::new(PERIOD_US);
    let mut seq = 0u32;
    let mut offs = 0;
    for (k, &arrives) in pattern.iter().enumerate() {
        let t = k as u64 * PERIOD_US;
        if arrives {
            let bytes = BoardCommand::from_handpiece(seq, &hp(250.0)).encode();
            board.on_command(&bytes).unwrap();
            twin.on_command(t, &bytes).unwrap();
            seq += 1;
        }
        let firmware = board.end_period(false).enabled;
        // The twin's board judged at the end of the period (just before the next one begins).
        let simulated = twin.motor(t + PERIOD_US - 1).enabled;
        assert_eq!(firmware, simulated, "period {k}");
        if !firmware {
            offs += 1;
        }
    }
    // Off at periods 9, 10 (the 3rd and 4th missed) and 15 (the 3rd missed): three periods.
    assert_eq!(offs, 3);
}
