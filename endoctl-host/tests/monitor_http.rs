//! The monitor's endpoints without a browser: the page and its files are the project's own
//! (nothing from elsewhere), the canal and the status as JSON, the event stream, and the
//! token rule for commands (403 without it, through to the command channel with it). Loopback
//! only unless allowed.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use endoctl::workflow::State;
use endoctl_host::monitor::{CanalGeometry, Monitor, MonitorError, MonitorOptions};
use endoctl_host::operator::{Command, CommandChannel};
use endoctl_host::station::Status;

/// One request, read until the server closes (`Connection: close`) or `limit` bytes.
fn request(addr: SocketAddr, method: &str, path: &str, limit: usize) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut raw = Vec::new();
    let mut buf = [0u8; 4096];
    while raw.len() < limit {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
            Err(e) => panic!("{method} {path}: {e}"),
        }
    }
    let text = String::from_utf8_lossy(&raw).into_owned();
    let code = text.split(' ').nth(1).unwrap().parse().unwrap();
    (code, text)
}

fn status(tick: u64, state: State, depth_mm: f64) -> Status {
    Status {
        tick,
        t_us: tick * 2_000,
        lateness_us: 5,
        state,
        reason: None,
        faults: endoctl::Faults::NONE,
        depth_mm,
        alignment_mm: 0.2,
        setpoint_z_n: -1.0,
        force_z_n: -0.8,
        lateral_force_n: 0.3,
        torque_z_nmm: 2.0,
        patient_speed_mm_s: 0.4,
        rpm: 150.0,
        hold: false,
        robot_fault: false,
        command: None,
        strokes_mm: [1.0, -1.0, 0.5, -0.5, 0.0, 2.0],
    }
}

#[test]
fn the_page_and_its_files_are_served_and_reference_nothing_outside() {
    let (m, _tx) =
        Monitor::start(&MonitorOptions::loopback(0), CanalGeometry::straight(21.0)).unwrap();
    let addr = m.local_addr();
    for (path, needle) in [
        ("/", "data-testid=\"state\""),
        ("/monitor.js", "EventSource"),
        ("/monitor.css", "button.stop"),
    ] {
        let (code, text) = request(addr, "GET", path, 1 << 20);
        assert_eq!(code, 200, "{path}");
        assert!(text.contains(needle), "{path}");
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{path} links out"
        );
    }
    let (_, page) = request(addr, "GET", "/", 1 << 20);
    for id in [
        "state",
        "depth-mm",
        "working-length-mm",
        "connection",
        "stop",
    ] {
        assert!(page.contains(&format!("data-testid=\"{id}\"")), "{id}");
    }
    let (code, geometry) = request(addr, "GET", "/geometry", 1 << 20);
    assert_eq!(code, 200);
    assert!(
        geometry.contains("\"working_length_mm\":21.0"),
        "{geometry}"
    );
}

#[test]
fn status_and_events_carry_the_latest_tick_and_the_audit_log() {
    let (m, tx) =
        Monitor::start(&MonitorOptions::loopback(0), CanalGeometry::training(9.8)).unwrap();
    let addr = m.local_addr();
    let (_, none) = request(addr, "GET", "/status", 1 << 16);
    assert!(none.ends_with("null"), "{none}");
    tx.send(status(0, State::Idle, 0.0)).unwrap();
    tx.send(Status {
        command: Some(Command::Start),
        reason: Some(endoctl::workflow::Reason::Start),
        ..status(1, State::Insertion, 1.25)
    })
    .unwrap();
    // The feed thread takes them; the server's view follows (bounded wait).
    for _ in 0..200 {
        if m.live().latest().is_some_and(|s| s.tick == 1) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let (_, latest) = request(addr, "GET", "/status", 1 << 16);
    assert!(latest.contains("\"state\":\"Insertion\""), "{latest}");
    assert!(latest.contains("\"depth_mm\":1.25"), "{latest}");
    // Two events from the stream (it never ends while the station runs: read a bounded part).
    let (code, events) = request(addr, "GET", "/events", 2_500);
    assert_eq!(code, 200);
    assert!(events.contains("text/event-stream"), "{events}");
    assert!(events.contains("Idle → Insertion: start"), "{events}");
    assert!(events.contains("operator: start"), "{events}");
    assert!(events.matches("data: ").count() >= 2, "{events}");
    // The station has gone: the stream ends by itself.
    drop(tx);
    let (_, ended) = request(addr, "GET", "/events", 1 << 20);
    assert!(ended.contains("\"state\":\"Insertion\""), "{ended}");
}

#[test]
fn commands_need_the_token_and_go_through_the_command_channel() {
    let (m, _tx) =
        Monitor::start(&MonitorOptions::loopback(0), CanalGeometry::training(9.8)).unwrap();
    let addr = m.local_addr();
    let token = m.token().as_str().to_owned();
    assert_eq!(request(addr, "POST", "/command/start", 1 << 16).0, 403);
    assert_eq!(
        request(addr, "POST", "/command/stop?token=0123", 1 << 16).0,
        403
    );
    let with = |c: &str| format!("/command/{c}?token={token}");
    assert_eq!(request(addr, "POST", &with("start"), 1 << 16).0, 503); // not connected
    let (mut rx, sender) = CommandChannel::new();
    m.connect(sender);
    assert_eq!(request(addr, "POST", &with("register"), 1 << 16).0, 200);
    assert_eq!(request(addr, "POST", &with("stop"), 1 << 16).0, 200);
    assert_eq!(request(addr, "POST", &with("exchange"), 1 << 16).0, 200);
    assert_eq!(request(addr, "POST", &with("halt"), 1 << 16).0, 400);
    assert_eq!(request(addr, "GET", &with("start"), 1 << 16).0, 405);
    assert_eq!(rx.next(), Some(Command::Stop)); // Stop never queues
    assert_eq!(rx.next(), Some(Command::Register));
    assert_eq!(rx.next(), Some(Command::FileExchange { resume: true }));
    assert_eq!(rx.next(), None);
    drop(rx);
    assert_eq!(request(addr, "POST", &with("start"), 1 << 16).0, 410);
}

#[test]
fn only_loopback_unless_allowed() {
    let remote = MonitorOptions {
        addr: "0.0.0.0:0".parse().unwrap(),
        allow_remote: false,
    };
    assert!(matches!(
        Monitor::start(&remote, CanalGeometry::straight(20.0)),
        Err(MonitorError::NotLoopback(_))
    ));
    let v6 = MonitorOptions {
        addr: "[::1]:0".parse().unwrap(),
        allow_remote: false,
    };
    assert!(v6.check().is_ok());
}
