//! A page that stops reading can't delay a tick: a client opens the event stream and never
//! reads it while the twin runs with the monitor, and a second client reads all along. Proven
//! by counts, not by the clock (tests never assert on time; on a shared machine its load, not
//! the page, decides the loop's lateness, which the test prints and `docs/monitor.md` compares
//! with runs without the monitor): the control thread never waited on its status queue
//! (nothing dropped there), the hub lost nothing to the monitor's feed, every tick ran, the
//! reading client got the live stream all along, and the stalled one's socket held updates
//! nobody read. (Within a 12 s run on loopback the kernel's buffers absorb everything the
//! stalled connection is sent, so the server's task for it never has to wait; the station's
//! side does not depend on that, since it only ever hands statuses to a bounded queue with
//! `try_send`.)
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

#[test]
fn a_stalled_event_stream_does_not_touch_the_loop() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_endoctl-host"))
        .args([
            "twin",
            "--json",
            "--monitor",
            "127.0.0.1:0",
            "--max-time-s",
            "12",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let url = lines
        .by_ref()
        .take(50)
        .map_while(Result::ok)
        .find_map(|l| l.strip_prefix("monitor: ").map(str::to_owned))
        .expect("no monitor address");
    // Keep the rest of stderr: it explains a run that ended early.
    let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let sink = std::sync::Arc::clone(&log);
    std::thread::spawn(move || {
        for l in lines.map_while(Result::ok) {
            if let Ok(mut v) = sink.lock() {
                v.push(l);
            }
        }
    });
    let addr = url
        .strip_prefix("http://")
        .and_then(|u| u.split('/').next())
        .unwrap()
        .to_owned();
    let request =
        format!("GET /events HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n");
    // Open the stream and never read it while the twin runs: a 4 KiB receive buffer, set
    // before connecting (it fixes the TCP window).
    let sa: std::net::SocketAddr = addr.parse().unwrap();
    let socket = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    socket.connect(&sa.into()).unwrap();
    let mut stalled: TcpStream = socket.into();
    stalled.write_all(request.as_bytes()).unwrap();
    // The reading client: counts the updates it gets until the stream ends.
    let reader = {
        let mut s = TcpStream::connect(&addr).unwrap();
        s.write_all(request.as_bytes()).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        std::thread::spawn(move || {
            let mut got = Vec::new();
            let mut buf = [0u8; 65_536];
            for _ in 0..1_000_000 {
                match s.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => got.extend_from_slice(&buf[..n]),
                }
            }
            String::from_utf8_lossy(&got).matches("data: ").count()
        })
    };
    let mut out = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let exit = child.wait().unwrap();
    assert!(exit.code().is_some(), "{exit:?}");
    let s: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| {
        panic!(
            "no summary ({e}; {exit:?}); stderr:\n{}",
            log.lock().map(|v| v.join("\n")).unwrap_or_default()
        )
    });
    eprintln!("loop {}", s["loop"]);
    let c = &s["counters"];
    assert_eq!(c["station"]["status_dropped"], 0, "{c}");
    assert_eq!(c["statuses_lost"], 0, "{c}");
    assert!(c["station"]["ticks"].as_u64().unwrap() > 250, "{c}");
    // What waited in the stalled socket: the stream kept coming while nobody read.
    stalled
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 65_536];
    for _ in 0..10_000 {
        match stalled.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
    let stalled_updates = String::from_utf8_lossy(&got).matches("data: ").count();
    let read_updates = reader.join().unwrap();
    eprintln!(
        "updates: {read_updates} to the reading client, {stalled_updates} to the stalled one ({} bytes)",
        got.len()
    );
    // A client that reads gets 20 updates a second, one per 25 ticks at 500 Hz (240 in 12 s);
    // a loaded machine may halt the twin early, so the count is held to the ticks that ran.
    let ticks = c["station"]["ticks"].as_u64().unwrap();
    assert!(
        read_updates as u64 * 50 >= ticks,
        "{read_updates} updates to the reading client in {ticks} ticks"
    );
    assert!(
        stalled_updates >= 1,
        "the stalled client got nothing at all"
    );
}
