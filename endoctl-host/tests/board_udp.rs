//! The station's board link against the twin's simulated board over real loopback sockets
//! (127.0.0.1, ephemeral ports): samples in mm, the newest queued sample, a repeated sequence
//! (F1), a corrupt datagram, a status fault (F2), the motor watchdog, the command round trip and
//! the `ptm-loss` silence. Time is passed in explicitly; every socket wait is a bounded retry
//! loop, and nothing asserts on a wall-clock duration.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::thread::sleep;
use std::time::Duration;

use endoctl::board::{BoardSample, BoardStatus};
use endoctl::workflow::{Direction, Handpiece};
use endoctl::{Instant, Sample};
use endoctl_host::board::{PtmSource, UdpBoard};
use endoctl_host::station::BoardPort;
use endoctl_host::twin::board_server::{BoardServer, MotorState};

const PERIOD_US: u64 = 2_000;
/// Bounded waits: at most this many retries of 1 ms each.
const RETRIES: usize = 2_000;

const LENGTHS: [f64; 6] = [101.25, 102.5, 103.75, 105.0, 106.125, 107.000_001];

fn pair() -> (UdpBoard, BoardServer) {
    let server = BoardServer::bind_loopback(PERIOD_US).unwrap();
    let board = UdpBoard::connect(server.local_addr().unwrap()).unwrap();
    (board, server)
}

/// Polls the host end until a sample arrives (bounded).
fn poll_sample(board: &mut UdpBoard, now: Instant) -> Option<Sample<[f64; 6]>> {
    for _ in 0..RETRIES {
        if let Some(s) = board.poll(now) {
            return Some(s);
        }
        sleep(Duration::from_millis(1));
    }
    None
}

/// Polls until the host end has read `n` datagrams in all (bounded); returns the last sample.
fn poll_until_received(board: &mut UdpBoard, now: Instant, n: u64) -> Option<Sample<[f64; 6]>> {
    let mut last = None;
    for _ in 0..RETRIES {
        if let Some(s) = board.poll(now) {
            last = Some(s);
        }
        if board.stats().received >= n {
            return last;
        }
        sleep(Duration::from_millis(1));
    }
    panic!("only {} of {n} datagrams arrived", board.stats().received);
}

/// Lets the board take commands until it has `n` in all (bounded).
fn recv_until(server: &mut BoardServer, now_us: u64, n: u64) {
    for _ in 0..RETRIES {
        server.recv_commands(now_us);
        if server.stats().commands >= n {
            return;
        }
        sleep(Duration::from_millis(1));
    }
    panic!("only {} of {n} commands arrived", server.stats().commands);
}

fn forward(rpm: f64) -> Handpiece<f64> {
    Handpiece {
        rpm,
        direction: Direction::Forward,
        enabled: true,
    }
}

/// Host sends one command, board learns the address.
fn handshake(board: &mut UdpBoard, server: &mut BoardServer, now_us: u64) {
    board
        .send(Instant::from_micros(now_us), &Handpiece::off())
        .unwrap();
    recv_until(server, now_us, 1);
    assert_eq!(server.host(), Some(board.local_addr().unwrap()));
}

#[test]
fn nothing_is_streamed_before_the_first_command() {
    let (mut board, mut server) = pair();
    assert!(!server.send_sample(0, &LENGTHS, BoardStatus::OK).unwrap());
    assert_eq!(server.stats().samples_sent, 0);
    assert_eq!(board.poll(Instant::ZERO), None);
}

#[test]
fn samples_arrive_in_mm_stamped_at_receipt() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    assert!(
        server
            .send_sample(2_000, &LENGTHS, BoardStatus::OK)
            .unwrap()
    );
    let now = Instant::from_micros(2_345);
    let s = poll_sample(&mut board, now).expect("a sample");
    assert_eq!(s.at, now);
    for (got, want) in s.value.iter().zip(LENGTHS) {
        assert!((got - want).abs() <= 0.5e-6, "{got} vs {want}");
    }
    let st = board.stats();
    assert_eq!((st.received, st.samples, st.commands_sent), (1, 1, 1));
}

#[test]
fn the_newest_queued_sample_is_used() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    for k in 1..=3u32 {
        let mm = [f64::from(k) * 10.0; 6];
        assert!(
            server
                .send_sample(u64::from(k) * 2_000, &mm, BoardStatus::OK)
                .unwrap()
        );
    }
    // All three are queued before the first poll (loopback delivers within the send; the wait
    // only gives a slow machine time, bounded).
    sleep(Duration::from_millis(50));
    let s = poll_until_received(&mut board, Instant::from_micros(6_500), 3).expect("a sample");
    assert_eq!(s.value, [30.0; 6]);
    let st = board.stats();
    assert_eq!((st.samples, st.superseded), (3, 2));
}

#[test]
fn a_repeated_sequence_is_stale() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    let first = BoardSample::from_lengths_mm(7, 2_000, &LENGTHS, BoardStatus::OK).unwrap();
    server.send_raw(&first.encode()).unwrap();
    assert!(poll_sample(&mut board, Instant::from_micros(2_000)).is_some());
    server.send_raw(&first.encode()).unwrap();
    let older = BoardSample {
        sequence: 6,
        ..first
    };
    server.send_raw(&older.encode()).unwrap();
    assert_eq!(
        poll_until_received(&mut board, Instant::from_micros(4_000), 3),
        None
    );
    assert_eq!(board.stats().stale, 2);
    // A gap is counted, and the sample is taken.
    let later = BoardSample {
        sequence: 10,
        ..first
    };
    server.send_raw(&later.encode()).unwrap();
    assert!(poll_until_received(&mut board, Instant::from_micros(6_000), 4).is_some());
    // 7 → (6: backwards, resync) → 10: the advance from 6 is 4, 3 missed.
    assert_eq!(board.stats().sequence_gaps, 3);
}

#[test]
fn a_corrupt_datagram_is_counted_and_refused() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    let good = BoardSample::from_lengths_mm(1, 2_000, &LENGTHS, BoardStatus::OK).unwrap();
    let mut corrupt = good.encode();
    corrupt[17] ^= 0x04;
    server.send_raw(&corrupt).unwrap();
    server.send_raw(&corrupt[..40]).unwrap();
    server
        .send_raw(b"not a board datagram, far too long for one; really")
        .unwrap();
    assert_eq!(
        poll_until_received(&mut board, Instant::from_micros(2_000), 3),
        None
    );
    let st = board.stats();
    assert_eq!((st.crc_errors, st.format_errors, st.samples), (1, 2, 0));
    // The good one still goes through afterwards.
    server.send_raw(&good.encode()).unwrap();
    assert!(poll_until_received(&mut board, Instant::from_micros(4_000), 4).is_some());
}

#[test]
fn a_status_fault_gives_no_sample() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    for (k, status) in [
        BoardStatus::OK.with_adc_fault(0),
        BoardStatus::OK.with_out_of_range(5),
        BoardStatus::OK.with_board_fault(),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(server.send_sample(2_000, &LENGTHS, status).unwrap());
        assert_eq!(
            poll_until_received(&mut board, Instant::from_micros(2_000), k as u64 + 1),
            None,
            "{status:?}"
        );
    }
    assert_eq!(board.stats().faults, 3);
    assert!(board.last_status().unwrap().board_fault());
    // A later healthy sample is valid again.
    server
        .send_sample(8_000, &LENGTHS, BoardStatus::OK)
        .unwrap();
    assert!(poll_until_received(&mut board, Instant::from_micros(8_000), 4).is_some());
}

#[test]
fn commands_round_trip_speed_direction_enable() {
    let (mut board, mut server) = pair();
    let cases = [
        (
            forward(150.0),
            MotorState {
                enabled: true,
                rpm: 150,
                direction: Direction::Forward,
            },
        ),
        (
            Handpiece {
                rpm: 249.7,
                direction: Direction::Reverse,
                enabled: true,
            },
            MotorState {
                enabled: true,
                rpm: 250,
                direction: Direction::Reverse,
            },
        ),
        (
            Handpiece {
                rpm: 300.0,
                direction: Direction::Reverse,
                enabled: false,
            },
            MotorState::OFF,
        ),
        (forward(f64::NAN), MotorState::OFF),
        (forward(-5.0), MotorState::OFF),
    ];
    for (k, (hp, want)) in cases.into_iter().enumerate() {
        let now_us = k as u64 * PERIOD_US;
        board.send(Instant::from_micros(now_us), &hp).unwrap();
        recv_until(&mut server, now_us, k as u64 + 1);
        assert_eq!(server.motor(now_us), want, "{hp:?}");
    }
    assert_eq!(board.stats().commands_sent, 5);
}

#[test]
fn the_motor_goes_off_three_periods_after_commands_stop() {
    let (mut board, mut server) = pair();
    let mut t = 0;
    for k in 1..=5u64 {
        t = k * PERIOD_US;
        board
            .send(Instant::from_micros(t), &forward(150.0))
            .unwrap();
        recv_until(&mut server, t, k);
        assert!(server.motor(t).enabled);
    }
    // The host stops at t = 10 ms: the motor runs through two missed periods and stops at the
    // third.
    assert!(server.motor(t + 2 * PERIOD_US).enabled);
    assert!(server.motor(t + 3 * PERIOD_US - 1).enabled);
    assert_eq!(server.motor(t + 3 * PERIOD_US), MotorState::OFF);
    // The samples say so.
    server
        .send_sample(t + 3 * PERIOD_US, &LENGTHS, BoardStatus::OK)
        .unwrap();
    let s = poll_sample(&mut board, Instant::from_micros(t + 3 * PERIOD_US));
    assert!(
        s.is_some(),
        "the watchdog bit does not invalidate the lengths"
    );
    assert!(board.last_status().unwrap().motor_watchdog());
    // The next command restarts it.
    let t2 = t + 4 * PERIOD_US;
    board
        .send(Instant::from_micros(t2), &forward(150.0))
        .unwrap();
    recv_until(&mut server, t2, 6);
    assert!(server.motor(t2).enabled);
}

#[test]
fn a_silent_board_sends_nothing_and_the_gap_shows() {
    let (mut board, mut server) = pair();
    handshake(&mut board, &mut server, 0);
    server
        .send_sample(2_000, &LENGTHS, BoardStatus::OK)
        .unwrap();
    assert!(poll_sample(&mut board, Instant::from_micros(2_000)).is_some());
    server.set_silent(true);
    for k in 2..=4u64 {
        assert!(
            !server
                .send_sample(k * PERIOD_US, &LENGTHS, BoardStatus::OK)
                .unwrap()
        );
    }
    sleep(Duration::from_millis(20));
    assert_eq!(board.poll(Instant::from_micros(8_000)), None);
    assert_eq!(server.stats().samples_suppressed, 3);
    server.set_silent(false);
    assert!(
        server
            .send_sample(10_000, &LENGTHS, BoardStatus::OK)
            .unwrap()
    );
    assert!(poll_sample(&mut board, Instant::from_micros(10_000)).is_some());
    assert_eq!(board.stats().sequence_gaps, 3);
}

#[test]
fn a_send_to_a_closed_port_is_an_error_not_a_wait() {
    // The board's port closes: the kernel answers the host's commands with "port unreachable",
    // which the connected socket reports on a later call; nothing blocks.
    let server = BoardServer::bind_loopback(PERIOD_US).unwrap();
    let addr = server.local_addr().unwrap();
    drop(server);
    let mut board = UdpBoard::connect(addr).unwrap();
    let mut errors = 0;
    for k in 0..50u64 {
        let now = Instant::from_micros(k * PERIOD_US);
        if board.send(now, &Handpiece::off()).is_err() {
            errors += 1;
        }
        assert_eq!(board.poll(now), None);
        sleep(Duration::from_millis(1));
    }
    let st = board.stats();
    assert!(errors > 0 || st.recv_errors > 0, "{st:?}");
    assert_eq!(st.commands_sent + st.send_errors, 50);
}

#[test]
fn the_board_port_reports_the_estop_and_drives_the_motor() {
    let (mut board, mut server) = pair();
    BoardPort::handpiece(&mut board, Instant::ZERO, &forward(150.0));
    recv_until(&mut server, 0, 1);
    assert_eq!(server.motor(0).rpm, 150);
    assert!(!BoardPort::estop(&board));
    server.set_estop(true);
    assert_eq!(server.motor(0), MotorState::OFF);
    server
        .send_sample(2_000, &LENGTHS, BoardStatus::OK)
        .unwrap();
    let mut strings = None;
    for _ in 0..RETRIES {
        strings = board.strings(Instant::from_micros(2_000));
        if strings.is_some() {
            break;
        }
        sleep(Duration::from_millis(1));
    }
    assert!(
        strings.is_some(),
        "the stop does not invalidate the lengths"
    );
    assert!(BoardPort::estop(&board));
    // Latched while nothing fresh comes; released by a fresh sample.
    assert_eq!(board.strings(Instant::from_micros(4_000)), None);
    assert!(BoardPort::estop(&board));
    server.set_estop(false);
    server
        .send_sample(6_000, &LENGTHS, BoardStatus::OK)
        .unwrap();
    assert!(poll_sample(&mut board, Instant::from_micros(6_000)).is_some());
    assert!(!BoardPort::estop(&board));
}
