//! A page that stops reading can't delay a tick: a client opens the event stream and never
//! reads it while the twin runs with the monitor. The control thread never waited on its
//! status queue (nothing dropped there), the hub lost nothing to the monitor's feed, and the
//! stream did flow into the stalled client's socket. (No wall-clock assertion: the machine's
//! load, not the page, decides the loop's lateness.)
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
    // Open the stream and never read it while the twin runs.
    let mut stalled = TcpStream::connect(&addr).unwrap();
    write!(
        stalled,
        "GET /events HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n"
    )
    .unwrap();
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
    assert!(c["station"]["ticks"].as_u64().unwrap() > 1_000, "{c}");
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
    let text = String::from_utf8_lossy(&got);
    assert!(text.matches("data: ").count() >= 20, "{} bytes", got.len());
}
