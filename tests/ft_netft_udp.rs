//! The Net F/T UDP driver against a fake sensor on loopback (127.0.0.1, ephemeral ports): the
//! start request, records in SI units, bias, a repeated record (F1), a status error (F6), a
//! malformed datagram, silence (timeout, F1) and the stop request on drop. Every wait is bounded.
#![cfg(feature = "std")]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::net::UdpSocket;
use std::time::{Duration, Instant as StdInstant};

use endoctl::Instant;
use endoctl::ft::{
    AtiScaling, ForceUnit, FtFault, NETFT_DEFAULT_COUNTS, NetFtCommand, NetFtRecord, NetFtRequest,
    SequenceError, TorqueUnit,
};
use endoctl::host::drivers::netft_udp::{NetFtUdp, NetFtUdpError};

/// The fake sensor: a loopback socket the test drives datagram by datagram.
struct FakeNetFt {
    socket: UdpSocket,
    client: Option<std::net::SocketAddr>,
}

impl FakeNetFt {
    fn new() -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        Self {
            socket,
            client: None,
        }
    }

    fn expect_request(&mut self) -> NetFtRequest {
        let mut buf = [0u8; 64];
        let (n, from) = self.socket.recv_from(&mut buf).expect("request in time");
        self.client = Some(from);
        NetFtRequest::decode(&buf[..n]).unwrap()
    }

    fn send_raw(&self, bytes: &[u8]) {
        self.socket.send_to(bytes, self.client.unwrap()).unwrap();
    }

    fn send(&self, record: &NetFtRecord) {
        self.send_raw(&record.encode());
    }
}

fn scaling() -> AtiScaling<f64> {
    AtiScaling::new(
        NETFT_DEFAULT_COUNTS,
        NETFT_DEFAULT_COUNTS,
        ForceUnit::Newton,
        TorqueUnit::NewtonMetre,
    )
    .unwrap()
}

fn connect(fake: &mut FakeNetFt, timeout: Duration) -> NetFtUdp<f64> {
    let ft = NetFtUdp::connect(fake.socket.local_addr().unwrap(), scaling(), timeout).unwrap();
    assert!(ft.local_addr().unwrap().ip().is_loopback());
    assert_eq!(
        fake.expect_request(),
        NetFtRequest {
            command: NetFtCommand::StartStreaming,
            sample_count: 0
        }
    );
    ft
}

fn record(seq: u32, counts: [i32; 6]) -> NetFtRecord {
    NetFtRecord {
        rdt_sequence: seq,
        ft_sequence: seq * 4,
        status: 0,
        counts,
    }
}

#[test]
fn records_arrive_in_si_units_and_bias_is_sent() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_secs(2));
    fake.send(&record(1, [250_000, -100_000, -1_500_000, 2_000, 0, -500]));
    let s = ft.read(Instant::from_micros(2_000));
    let w = s.valid_wrench().unwrap();
    assert_eq!((w.force.x, w.force.y, w.force.z), (0.25, -0.1, -1.5));
    assert!((w.torque.x - 2.0).abs() < 1e-12); // 0.002 N·m = 2 N·mm
    assert!((w.torque.z - -0.5).abs() < 1e-12);
    assert_eq!(s.counter, Some(1));
    ft.bias().unwrap();
    assert_eq!(fake.expect_request().command, NetFtCommand::Bias);
    drop(ft);
    assert_eq!(fake.expect_request().command, NetFtCommand::Stop);
}

#[test]
fn the_newest_queued_record_is_used() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_secs(2));
    for seq in 1..=5 {
        fake.send(&record(
            seq,
            [i32::try_from(seq).unwrap() * 1_000_000, 0, 0, 0, 0, 0],
        ));
    }
    // All five are on loopback before the read; bounded wait until the last is queued.
    std::thread::sleep(Duration::from_millis(20));
    let s = ft.read(Instant::ZERO);
    assert_eq!(s.counter, Some(5));
    assert_eq!(s.valid_wrench().unwrap().force.x, 5.0);
}

// F1
#[test]
fn repeated_record_is_stale() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_secs(2));
    let rec = record(7, [0; 6]);
    fake.send(&rec);
    assert!(ft.read(Instant::ZERO).is_valid());
    fake.send(&rec);
    let s = ft.read(Instant::ZERO);
    assert_eq!(
        s.fault,
        Some(FtFault::Stale(SequenceError::Stuck { counter: 7 }))
    );
    assert_eq!(s.to_controller_input(), None);
}

// F6
#[test]
fn status_error_is_a_sensor_fault() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_secs(2));
    let mut rec = record(1, [80_000_000, 0, 0, 0, 0, 0]);
    rec.status = 0x8001_0000;
    fake.send(&rec);
    let s = ft.read(Instant::ZERO);
    assert_eq!(
        s.fault,
        Some(FtFault::SensorFault {
            status: 0x8001_0000
        })
    );
    assert_eq!(s.wrench.unwrap().force.x, 80.0); // kept as read, not clipped
    assert!(s.to_controller_input().unwrap().fault);
}

// F6: with the full scale configured, a healthy-status record at or beyond it on an axis is
// refused with the axis, the counts and the max, kept as read, and reaches the controller as
// saturated (Halt); just inside full scale is valid.
#[test]
fn a_record_beyond_full_scale_is_a_sensor_fault() {
    let mut fake = FakeNetFt::new();
    let full = [
        20_000_000, 20_000_000, 60_000_000, 1_000_000, 1_000_000, 1_000_000,
    ];
    let mut ft = connect(&mut fake, Duration::from_secs(2))
        .with_max_counts(full)
        .unwrap();
    fake.send(&record(1, [0, 0, -59_999_999, 0, 0, 0]));
    assert!(ft.read(Instant::ZERO).is_valid());
    fake.send(&record(2, [0, 0, 0, 0, 1_000_000, 0]));
    let s = ft.read(Instant::ZERO);
    assert_eq!(
        s.fault,
        Some(FtFault::FullScale {
            axis: 4,
            counts: 1_000_000,
            max: 1_000_000
        })
    );
    assert_eq!(s.wrench.unwrap().torque.y, 1_000.0); // 1 N·m = 1000 N·mm, not clipped
    let input = s.to_controller_input().unwrap();
    assert!(input.saturated && !input.fault);
    let err = connect(&mut fake, Duration::from_secs(2))
        .with_max_counts([0; 6])
        .unwrap_err();
    assert_eq!((err.axis, err.value), (0, 0));
}

#[test]
fn malformed_datagrams_are_refused() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_secs(2));
    fake.send_raw(&[0u8; 35]);
    assert_eq!(
        ft.read(Instant::ZERO).fault,
        Some(FtFault::Decode {
            expected: 36,
            got: 35
        })
    );
    fake.send_raw(&[0u8; 40]);
    assert_eq!(
        ft.read(Instant::ZERO).fault,
        Some(FtFault::Decode {
            expected: 36,
            got: 37
        })
    );
}

// F1
#[test]
fn silence_times_out_after_the_read_timeout() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::from_millis(20));
    let t0 = StdInstant::now();
    let s = ft.read(Instant::ZERO);
    let waited = t0.elapsed();
    assert_eq!(s.fault, Some(FtFault::Timeout));
    assert_eq!(s.wrench, None);
    assert_eq!(ft.last_error(), Some(NetFtUdpError::Timeout));
    // A lower bound only: the read waited for its timeout (less the socket's rounding); how much
    // longer a loaded machine takes to wake the thread is not the driver's behaviour.
    assert!(waited >= Duration::from_millis(15), "{waited:?}");
    fake.send(&record(1, [0; 6]));
    assert!(ft.read(Instant::ZERO).is_valid());
    assert_eq!(ft.last_error(), None);
}

#[test]
fn f1_a_zero_read_timeout_never_waits() {
    let mut fake = FakeNetFt::new();
    let mut ft = connect(&mut fake, Duration::ZERO);
    // Silence: the read returns at once with a timeout (a blocking socket would hang here).
    for _ in 0..3 {
        assert_eq!(ft.read(Instant::ZERO).fault, Some(FtFault::Timeout));
    }
    fake.send(&record(1, [0; 6]));
    fake.send(&record(2, [0, 0, 500_000, 0, 0, 0]));
    // The records are read once they have arrived (loopback: a few retries at most).
    let mut got = None;
    for _ in 0..1_000 {
        let s = ft.read(Instant::ZERO);
        if s.is_valid() {
            got = s.wrench;
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(got.map(|w| w.force.z), Some(0.5));
}
