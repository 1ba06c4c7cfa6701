//! `endoctl-host run --monitor`'s path: [`run_station_with`] on the Meca500 simulator and the
//! twin's Net F/T and board (as `tests/launch.rs`) with the monitor on loopback. While the
//! station runs, the page's endpoints show it: the straight nominal canal to the station's
//! working length, the latest status following the operator's lines, commands refused without
//! the token.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use endoctl_host::launch::run_station_with;
use endoctl_host::monitor::MonitorOptions;

fn request(addr: SocketAddr, method: &str, path: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let code = text.split(' ').nth(1).unwrap().parse().unwrap();
    (code, text)
}

#[test]
fn run_with_the_monitor_serves_the_station_on_loopback() {
    let devices = common::Devices::start();
    let config = devices.config.clone();
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let monitor = MonitorOptions::loopback(port);
    let addr = monitor.addr;
    // The operator: stop, reset, quit; before each line the page's view is read.
    let seen = Arc::new(Mutex::new(Vec::new()));
    let lines = {
        let seen = Arc::clone(&seen);
        ["stop", "reset", "quit"].into_iter().map(move |l| {
            std::thread::sleep(Duration::from_millis(400));
            seen.lock().unwrap().push(request(addr, "GET", "/status").1);
            Ok(l.to_string())
        })
    };
    let probe = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(200));
        (
            request(addr, "GET", "/geometry"),
            request(addr, "POST", "/command/start"),
        )
    });
    let summary = run_station_with(&config, lines, Some(&monitor), None).unwrap();
    devices.stop_pump();
    let ((geometry_code, geometry), (start_code, _)) = probe.join().unwrap();
    assert_eq!(geometry_code, 200);
    assert!(geometry.contains("straight (nominal)"), "{geometry}");
    assert!(geometry.contains("\"working_length_mm\":9.8"), "{geometry}");
    assert_eq!(start_code, 403);
    let seen = seen.lock().unwrap();
    assert!(seen[0].contains("\"state\":\"Idle\""), "{}", seen[0]);
    assert!(seen[1].contains("\"state\":\"Halted\""), "{}", seen[1]);
    assert!(seen[2].contains("\"state\":\"Idle\""), "{}", seen[2]);
    assert_eq!(summary.transitions.len(), 3, "{:?}", summary.transitions);
}
