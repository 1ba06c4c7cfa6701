//! The station's serial transport (`SerialBoard`) over a real serial device: a pseudo-terminal
//! pair, the station on one end and, on the other, the board firmware's own end of the link
//! (`endoctl::board::BoardEnd` with the COBS framing, what `examples/firmware-stm32f4` runs).
//! Bounded: every wait for bytes is a loop of at most 200 polls 1 ms apart. What is asserted
//! is what arrived, never how long it took.
#![cfg(unix)]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::io::{Read, Write};
use std::time::Duration as StdDuration;

use endoctl::Instant;
use endoctl::board::{BoardEnd, BoardStatus, FrameDecoder, MAX_FRAME_LEN, encode_frame};
use endoctl::workflow::{Direction, Handpiece};
use endoctl_host::board::{PtmSource, SerialBoard};
use endoctl_host::station::BoardPort;
use serialport::{SerialPort, TTYPort};

const PERIOD_US: u64 = 2_000;
const LENGTHS: [f64; 6] = [101.0, 99.5, 110.25, 87.0, 95.125, 120.5];

/// The firmware's end: a raw pseudo-terminal with the board's state and its frame decoder.
struct FirmwareEnd {
    port: TTYPort,
    board: BoardEnd,
    rx: FrameDecoder,
}

impl FirmwareEnd {
    /// Reads the commands that arrived (waiting for at least `want` of them, bounded).
    fn take_commands(&mut self, want: usize) -> usize {
        let mut got = 0;
        let mut buf = [0u8; 256];
        for _ in 0..200 {
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
                Err(e) => panic!("{e}"),
            };
            for &b in &buf[..n] {
                if let Some(Ok(d)) = self.rx.push(b) {
                    self.board.on_command(d).unwrap();
                    got += 1;
                }
            }
            if got >= want {
                break;
            }
            std::thread::sleep(StdDuration::from_millis(1));
        }
        got
    }

    fn send_sample(&mut self, k: u64, status: BoardStatus) {
        let sample = self.board.sample(k * PERIOD_US, &LENGTHS, status).unwrap();
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode_frame(&sample.encode(), &mut frame).unwrap();
        self.port.write_all(&frame[..n]).unwrap();
        self.port.flush().unwrap();
    }
}

fn pair() -> (SerialBoard, FirmwareEnd) {
    let (station, mut firmware) = TTYPort::pair().expect("a pseudo-terminal pair");
    firmware.set_timeout(StdDuration::ZERO).unwrap();
    (
        SerialBoard::from_port(Box::new(station)),
        FirmwareEnd {
            port: firmware,
            board: BoardEnd::new(),
            rx: FrameDecoder::new(),
        },
    )
}

/// Polls the station until it yields a sample (bounded).
fn poll_sample(station: &mut SerialBoard, now: Instant) -> Option<endoctl::Sample<[f64; 6]>> {
    for _ in 0..200 {
        if let Some(s) = station.poll(now) {
            return Some(s);
        }
        std::thread::sleep(StdDuration::from_millis(1));
    }
    None
}

fn hp(rpm: f64) -> Handpiece<f64> {
    Handpiece {
        rpm,
        direction: Direction::Forward,
        enabled: true,
    }
}

// Period after period through a real serial device: the station's commands reach the board's
// motor, the board's samples reach the station with the lengths measured (none stale, F1).
#[test]
fn the_station_drives_the_board_firmware_over_a_serial_device() {
    let (mut station, mut fw) = pair();
    for k in 0..20u64 {
        let now = Instant::from_micros(k * PERIOD_US);
        station.send(now, &hp(150.0 + k as f64)).unwrap();
        assert_eq!(fw.take_commands(1), 1, "period {k}");
        let motor = fw.board.end_period(false);
        assert_eq!((motor.rpm, motor.enabled), (150 + k as u32, true));
        fw.send_sample(k, BoardStatus::OK);
        let s = poll_sample(&mut station, now).expect("a sample");
        assert_eq!((s.value, s.at), (LENGTHS, now));
    }
    let st = station.stats();
    assert_eq!(
        (st.samples, st.stale, st.crc_errors, st.format_errors),
        (20, 0, 0, 0)
    );
    assert_eq!(st.commands_sent, 20);
}

// Line noise and a corrupted frame between good ones: the broken frames are counted and dropped,
// the decoder resynchronises at the next delimiter, and a faulted sample (F2) is never a
// length; the e-stop bit of a fresh sample reaches the station's BoardPort.
#[test]
fn f2_noise_and_faults_on_the_serial_line_never_become_lengths() {
    let (mut station, mut fw) = pair();
    station.send(Instant::ZERO, &hp(200.0)).unwrap();
    assert_eq!(fw.take_commands(1), 1);
    fw.board.end_period(false);
    // Noise (no delimiter inside a frame's worth), then its delimiter, then a good sample.
    fw.port.write_all(&[0x13, 0x37, 0xFF, 0x02, 0x00]).unwrap();
    fw.send_sample(0, BoardStatus::OK);
    let s = poll_sample(&mut station, Instant::from_micros(2_000)).expect("resynchronised");
    assert_eq!(s.value, LENGTHS);
    assert!(station.stats().format_errors + station.stats().crc_errors >= 1);
    // A faulted read (ADC 3): no sample.
    fw.send_sample(1, BoardStatus::OK.with_adc_fault(3));
    let mut faulted = None;
    for _ in 0..200 {
        faulted = station.poll(Instant::from_micros(4_000));
        if station.stats().faults == 1 {
            break;
        }
        std::thread::sleep(StdDuration::from_millis(1));
    }
    assert!(faulted.is_none());
    assert_eq!(station.stats().faults, 1);
    // The e-stop, pressed on the board (the board sets the bit in its next sample).
    fw.board.end_period(true);
    fw.send_sample(2, BoardStatus::OK);
    let s = poll_sample(&mut station, Instant::from_micros(6_000));
    assert!(s.is_some());
    let board = endoctl_host::board::Board::Serial(station);
    assert!(board.estop());
}
