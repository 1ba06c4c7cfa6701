//! The PTM I/O board's link as both ends run it (docs/io-board.md, "Over a UART"): the board end
//! (`BoardEnd`, what the STM32F4 firmware runs) builds samples and frames them with
//! `encode_frame`; the host decodes them with the shared `FrameDecoder` + `BoardSample::decode`;
//! the host's commands (`BoardCommand::from_handpiece`) go the other way. Corrupted frames are
//! typed errors; the motor watchdog turns the motor off on the third missed period and not the
//! second. No test here reads a clock: periods are counted.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::board::{
    BoardCommand, BoardEnd, BoardError, BoardSample, BoardStatus, CommandRefused, FrameDecoder,
    FrameError, MAX_FRAME_LEN, WATCHDOG_PERIODS, encode_frame, read_fault_status,
};
use endoctl::hal::StringPotError;
use endoctl::workflow::{Direction, Handpiece};

const LENGTHS: [f32; 6] = [101.25, 98.5, 110.0, 87.125, 95.0, 120.75];

fn frame(datagram: &[u8]) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode_frame(datagram, &mut out).unwrap();
    out[..n].to_vec()
}

/// Everything a byte stream yields: each frame's datagram or why it was dropped.
fn receive(rx: &mut FrameDecoder, bytes: &[u8]) -> Vec<Result<Vec<u8>, FrameError>> {
    bytes
        .iter()
        .filter_map(|&b| rx.push(b).map(|r| r.map(<[u8]>::to_vec)))
        .collect()
}

/// What the host makes of the bytes: the samples that decode, and the typed errors.
#[derive(Debug, Default)]
struct HostView {
    samples: Vec<BoardSample>,
    frame_errors: Vec<FrameError>,
    datagram_errors: Vec<BoardError>,
}

fn host_decodes(rx: &mut FrameDecoder, bytes: &[u8]) -> HostView {
    let mut v = HostView::default();
    for r in receive(rx, bytes) {
        match r {
            Ok(d) => match BoardSample::decode(&d) {
                Ok(s) => v.samples.push(s),
                Err(e) => v.datagram_errors.push(e),
            },
            Err(e) => v.frame_errors.push(e),
        }
    }
    v
}

fn running(sequence: u32) -> BoardCommand {
    BoardCommand::from_handpiece(
        sequence,
        &Handpiece {
            rpm: 250.0f64,
            direction: Direction::Reverse,
            enabled: true,
        },
    )
}

/// The board receives one framed command through its own decoder.
fn board_receives(board: &mut BoardEnd, rx: &mut FrameDecoder, bytes: &[u8]) -> Vec<bool> {
    let mut taken = Vec::new();
    for &b in bytes {
        match rx.push(b) {
            Some(Ok(d)) => taken.push(board.on_command(d).is_ok()),
            Some(Err(_)) => {
                board.frame_dropped();
                taken.push(false);
            }
            None => {}
        }
    }
    taken
}

#[test]
fn board_samples_round_trip_through_the_host_decoder() {
    let mut board = BoardEnd::new();
    let mut board_rx = FrameDecoder::new();
    let mut host_rx = FrameDecoder::new();
    // The host initiates: nothing is sent before its first command, but samples are counted.
    assert_eq!(board.sample(0, &LENGTHS, BoardStatus::OK), None);
    let cmd = frame(&running(0).encode());
    assert_eq!(board_receives(&mut board, &mut board_rx, &cmd), [true]);
    assert_eq!(board.end_period(false), running(0));
    let mut wire = Vec::new();
    for k in 1..=5u64 {
        let s = board.sample(k * 2_000, &LENGTHS, BoardStatus::OK).unwrap();
        wire.extend(frame(&s.encode()));
    }
    let v = host_decodes(&mut host_rx, &wire);
    assert!(v.frame_errors.is_empty() && v.datagram_errors.is_empty());
    assert_eq!(
        v.samples.iter().map(|s| s.sequence).collect::<Vec<_>>(),
        [1, 2, 3, 4, 5]
    );
    for s in &v.samples {
        assert_eq!(s.lengths_mm::<f32>(), LENGTHS);
        assert_eq!(s.status, BoardStatus::OK);
        assert_eq!(s.board_time_us, u64::from(s.sequence) * 2_000);
    }
}

#[test]
fn host_commands_round_trip_through_the_board_decoder() {
    let mut board = BoardEnd::new();
    let mut rx = FrameDecoder::new();
    let hp = Handpiece {
        rpm: 149.6f64,
        direction: Direction::Forward,
        enabled: true,
    };
    let mut wire = Vec::new();
    for seq in [7u32, 8, 9] {
        wire.extend(frame(&BoardCommand::from_handpiece(seq, &hp).encode()));
    }
    assert_eq!(board_receives(&mut board, &mut rx, &wire), [true; 3]);
    let motor = board.end_period(false);
    assert_eq!((motor.sequence, motor.rpm, motor.enabled), (9, 150, true));
    assert_eq!(motor.to_handpiece::<f32>().direction, Direction::Forward);
    assert_eq!(board.stats().commands, 3);
}

// Every single-bit flip of a framed sample, and every truncation, is refused with a typed error
// (a frame error or a datagram error) and never yields a sample; the stream is back in step at
// the next delimiter.
#[test]
fn corrupted_frames_are_typed_errors_and_the_stream_resyncs() {
    let mut board = BoardEnd::new();
    board.on_command(&running(0).encode()).unwrap();
    board.end_period(false);
    let good = board.sample(2_000, &LENGTHS, BoardStatus::OK).unwrap();
    let good_frame = frame(&good.encode());
    let next = board.sample(4_000, &LENGTHS, BoardStatus::OK).unwrap();
    let next_frame = frame(&next.encode());
    let mut flips = 0;
    for byte in 0..good_frame.len() - 1 {
        for bit in 0..8 {
            let mut bad = good_frame.clone();
            bad[byte] ^= 1 << bit;
            bad.extend(&next_frame);
            let mut rx = FrameDecoder::new();
            let v = host_decodes(&mut rx, &bad);
            assert_eq!(
                v.samples,
                [next],
                "byte {byte} bit {bit}: only the next, intact sample decodes"
            );
            assert!(!v.frame_errors.is_empty() || !v.datagram_errors.is_empty());
            flips += 1;
        }
    }
    assert_eq!(flips, 49 * 8);
    // A truncated frame (bytes lost, the delimiter kept) is refused, the next one decodes.
    for cut in 1..good_frame.len() - 1 {
        let mut bad = good_frame[..cut].to_vec();
        bad.push(0);
        bad.extend(&next_frame);
        let v = host_decodes(&mut FrameDecoder::new(), &bad);
        assert_eq!(v.samples, [next], "cut at {cut}");
        assert_eq!(v.frame_errors.len() + v.datagram_errors.len(), 1);
    }
    // A lost delimiter: two frames run together, past the longest frame.
    let mut joined = good_frame[..good_frame.len() - 1].to_vec();
    joined.extend(&next_frame);
    let v = host_decodes(&mut FrameDecoder::new(), &joined);
    assert_eq!(v.frame_errors, [FrameError::TooLong { max: 49 }]);
    assert!(v.samples.is_empty());
    // Noise and empty frames before a good one.
    let mut noisy = vec![0x13, 0x37, 0x00, 0x00];
    noisy.extend(&good_frame);
    let v = host_decodes(&mut FrameDecoder::new(), &noisy);
    assert_eq!(v.samples, [good]);
    // 0x13 says 18 bytes follow before the next zero: only one does.
    assert_eq!(v.frame_errors, [FrameError::Cobs, FrameError::Empty]);
    assert!(v.datagram_errors.is_empty());
    // A frame of the wrong length is the datagram's typed error.
    let v = host_decodes(&mut FrameDecoder::new(), &frame(&[0x50, 0x53]));
    assert_eq!(
        v.datagram_errors,
        [BoardError::Length {
            expected: 48,
            got: 2
        }]
    );
    // A code byte that runs past the end of the frame.
    let v = host_decodes(&mut FrameDecoder::new(), &[0x05, 0x01, 0x02, 0x00]);
    assert_eq!(v.frame_errors, [FrameError::Cobs]);
}

// The motor watchdog (docs/io-board.md, duty 2): two missed periods are ridden through, the
// third turns the motor off and sets bit 17 in every sample until the next valid command.
#[test]
fn watchdog_turns_the_motor_off_on_the_third_missed_period_not_the_second() {
    assert_eq!(WATCHDOG_PERIODS, 3);
    let mut board = BoardEnd::new();
    board.on_command(&running(1).encode()).unwrap();
    assert!(board.end_period(false).enabled, "commanded this period");
    for missed in 1..WATCHDOG_PERIODS {
        let motor = board.end_period(false);
        assert!(motor.enabled, "missed period {missed}: still running");
        let s = board.sample(0, &LENGTHS, BoardStatus::OK).unwrap();
        assert!(!s.status.motor_watchdog());
    }
    let motor = board.end_period(false);
    assert_eq!(motor, BoardCommand::off(1), "third missed period: off");
    let s = board.sample(0, &LENGTHS, BoardStatus::OK).unwrap();
    let seen = BoardSample::decode(&s.encode()).unwrap();
    assert!(seen.status.motor_watchdog() && !seen.status.length_fault());
    // It stays off, however long the silence.
    for _ in 0..10 {
        assert!(!board.end_period(false).enabled);
    }
    assert_eq!(board.stats().watchdog_periods, 11);
    // The next valid command restarts it and clears the bit.
    board.on_command(&running(2).encode()).unwrap();
    assert!(board.end_period(false).enabled);
    let s = board.sample(0, &LENGTHS, BoardStatus::OK).unwrap();
    assert!(!s.status.motor_watchdog());
}

// F1: a duplicated or replayed command (sequence not advanced) does not feed the watchdog; nor
// does a corrupted one (a CRC error is a typed refusal).
#[test]
fn f1_stale_and_corrupt_commands_do_not_feed_the_watchdog() {
    let mut board = BoardEnd::new();
    let cmd = running(5).encode();
    board.on_command(&cmd).unwrap();
    board.end_period(false);
    let mut corrupt = running(6).encode();
    corrupt[9] ^= 0x04;
    for period in 1..=WATCHDOG_PERIODS {
        assert_eq!(
            board.on_command(&cmd),
            Err(CommandRefused::Stale { sequence: 5 })
        );
        assert!(matches!(
            board.on_command(&corrupt),
            Err(CommandRefused::Invalid(BoardError::Crc { .. }))
        ));
        let motor = board.end_period(false);
        assert_eq!(motor.enabled, period < WATCHDOG_PERIODS, "period {period}");
    }
    let st = board.stats();
    assert_eq!((st.commands, st.stale_commands, st.crc_errors), (1, 3, 3));
    // A step back (the host restarted its numbering) is refused once, then followed.
    assert!(board.on_command(&running(2).encode()).is_err());
    assert!(board.on_command(&running(3).encode()).is_ok());
    assert!(board.end_period(false).enabled);
}

// The e-stop wired to the board (duty 5): the motor stays off whatever the commands say, and
// every sample carries bit 18; the lengths are still valid.
#[test]
fn estop_keeps_the_motor_off_and_is_reported() {
    let mut board = BoardEnd::new();
    for seq in 0..3 {
        board.on_command(&running(seq).encode()).unwrap();
        let motor = board.end_period(true);
        assert!(!motor.enabled && motor.rpm == 0);
        let s = board.sample(0, &LENGTHS, BoardStatus::OK).unwrap();
        let seen = BoardSample::decode(&s.encode()).unwrap();
        assert!(seen.status.estop() && !seen.status.length_fault());
    }
    board.on_command(&running(3).encode()).unwrap();
    assert!(
        board.end_period(false).enabled,
        "released: the command runs"
    );
}

// F2 at the host: a failed read of the string ADC goes out with the bits that invalidate the
// lengths, so the host's decoder sees a faulted sample and never a length.
#[test]
fn f2_read_faults_invalidate_the_lengths_on_the_wire() {
    let mut board = BoardEnd::new();
    board.on_command(&running(0).encode()).unwrap();
    board.end_period(false);
    let cases = [
        (
            StringPotError::Saturated {
                channel: 4,
                code: -0x80_0000,
            },
            BoardStatus::OK.with_adc_fault(4),
        ),
        (
            StringPotError::OutOfRange {
                channel: 1,
                length_mm: 150.0,
                min_mm: 80.0,
                max_mm: 140.0,
            },
            BoardStatus::OK.with_out_of_range(1),
        ),
        (
            StringPotError::Crc {
                computed: 1,
                received: 2,
            },
            BoardStatus::OK.with_board_fault(),
        ),
        (
            StringPotError::NotReady { drdy: 0x1F },
            BoardStatus::OK.with_board_fault(),
        ),
        (
            StringPotError::Saturated {
                channel: 9,
                code: 0,
            },
            BoardStatus::OK.with_board_fault(),
        ),
    ];
    for (error, expected) in cases {
        let status = read_fault_status(&error);
        assert_eq!(status, expected, "{error:?}");
        let s = board.sample(0, &LENGTHS, status).unwrap();
        let seen = BoardSample::decode(&s.encode()).unwrap();
        assert!(seen.status.length_fault(), "{error:?}");
        assert_eq!(seen.status, expected);
    }
    // Lengths that cannot be encoded (a NaN from a broken calibration) go out as a board fault.
    let s = board
        .sample(0, &[f32::NAN, 1.0, 1.0, 1.0, 1.0, 1.0], BoardStatus::OK)
        .unwrap();
    let seen = BoardSample::decode(&s.encode()).unwrap();
    assert!(seen.status.board_fault());
    assert_eq!(seen.lengths_nm, [0; 6]);
}
