//! The live monitor page in a real browser: Debian's Chromium, headless, driven over WebDriver
//! (chromedriver) during a twin run. The `state` text follows the procedure, the depth grows,
//! Stop (with the token) halts the twin, a screenshot goes to `target/monitor-screenshot.png`,
//! and the page shows `lost` once the host has gone.
//!
//! Without `chromium` and `chromedriver` the test passes with a note, unless
//! `ENDOCTL_BROWSER_TEST=required` (CI), which makes a missing browser a failure.
//!
//! The WebDriver client is this file's few lines of HTTP over a `TcpStream` (the protocol is
//! JSON over HTTP/1.1); chromedriver listens on loopback only.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

const CHROMIUM: &str = "/usr/bin/chromium";
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

fn find_driver() -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join("chromedriver"))
            .find(|p| p.is_file())
    })
}

/// Kills its child when dropped (the twin or chromedriver; only processes this test started).
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// One HTTP/1.1 request (Connection: close); returns the status code and the body.
fn http(addr: SocketAddr, method: &str, path: &str, body: Option<&Value>) -> (u16, String) {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let body = body.map(Value::to_string).unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut r = BufReader::new(s);
    let mut status = String::new();
    r.read_line(&mut status).unwrap();
    let code = status.split(' ').nth(1).unwrap().parse().unwrap();
    let (mut length, mut chunked) = (None, false);
    for _ in 0..200 {
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        let line = line.trim_end().to_ascii_lowercase();
        if line.is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            match name.trim() {
                "content-length" => length = value.trim().parse::<usize>().ok(),
                "transfer-encoding" => chunked = value.contains("chunked"),
                _ => {}
            }
        }
    }
    let body = match length {
        Some(n) => {
            let mut b = vec![0; n];
            r.read_exact(&mut b).unwrap();
            b
        }
        None => {
            let mut b = Vec::new();
            r.read_to_end(&mut b).unwrap();
            b
        }
    };
    let text = String::from_utf8_lossy(&body).into_owned();
    (code, if chunked { unchunk(&text) } else { text })
}

fn unchunk(mut rest: &str) -> String {
    let mut out = String::new();
    for _ in 0..100_000 {
        let Some((size, tail)) = rest.split_once("\r\n") else {
            break;
        };
        let n = usize::from_str_radix(size.trim(), 16).unwrap_or(0);
        if n == 0 {
            break;
        }
        out.push_str(&tail[..n]);
        rest = &tail[n + 2..];
    }
    out
}

struct Browser {
    driver: SocketAddr,
    session: String,
    _process: Killed,
}

impl Browser {
    fn start(driver: &Path) -> Browser {
        let port = free_port();
        let process = Killed(
            // The browser at the lowest CPU priority: on a two-core machine it must not take
            // the control thread's core (as on a station, where the loop runs SCHED_FIFO).
            Command::new("nice")
                .args(["-n", "19"])
                .arg(driver)
                .arg(format!("--port={port}"))
                .arg("--allowed-ips=127.0.0.1")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        let addr = SocketAddr::from(([127, 0, 0, 1], port));
        let t0 = Instant::now();
        while TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                         "--window-size=1600,1300", "--hide-scrollbars"]
            }
        }}});
        let (code, body) = http(addr, "POST", "/session", Some(&caps));
        assert_eq!(code, 200, "new session: {body}");
        let v: Value = serde_json::from_str(&body).unwrap();
        let session = v["value"]["sessionId"].as_str().unwrap().to_owned();
        Browser {
            driver: addr,
            session,
            _process: process,
        }
    }

    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let (code, text) = http(
            self.driver,
            method,
            &format!("/session/{}{path}", self.session),
            body.as_ref(),
        );
        assert_eq!(code, 200, "{method} {path}: {text}");
        serde_json::from_str::<Value>(&text).unwrap()["value"].clone()
    }

    fn go(&self, url: &str) {
        self.call("POST", "/url", Some(json!({ "url": url })));
    }

    fn element(&self, testid: &str) -> String {
        let v = self.call(
            "POST",
            "/element",
            Some(json!({"using": "css selector", "value": format!("[data-testid=\"{testid}\"]")})),
        );
        v[ELEMENT].as_str().unwrap().to_owned()
    }

    fn text(&self, testid: &str) -> String {
        let e = self.element(testid);
        self.call("GET", &format!("/element/{e}/text"), None)
            .as_str()
            .unwrap()
            .to_owned()
    }

    fn click(&self, testid: &str) {
        let e = self.element(testid);
        self.call("POST", &format!("/element/{e}/click"), Some(json!({})));
    }

    fn screenshot(&self, to: &Path) {
        let b64 = self.call("GET", "/screenshot", None);
        let png = base64(b64.as_str().unwrap());
        assert_eq!(&png[1..4], b"PNG");
        std::fs::write(to, png).unwrap();
    }

    /// Polls `testid`'s text every 100 ms until `ok` holds (at most `within`); returns it.
    fn wait_for(&self, testid: &str, within: Duration, ok: impl Fn(&str) -> bool) -> String {
        let t0 = Instant::now();
        loop {
            let t = self.text(testid);
            if ok(&t) {
                return t;
            }
            assert!(t0.elapsed() < within, "{testid} stayed {t:?}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = http(
            self.driver,
            "DELETE",
            &format!("/session/{}", self.session),
            None,
        );
    }
}

fn base64(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let (mut out, mut acc, mut bits) = (Vec::new(), 0u32, 0);
    for v in s.bytes().filter_map(value) {
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

/// twin.toml with `realtime = true`: the control thread asks for SCHED_FIFO (granted to root,
/// as in CI; refused and logged otherwise), so that the browser's rendering on the same cores
/// does not make the loop overrun.
fn realtime_config() -> PathBuf {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("twin.toml"))
        .unwrap()
        .replace("realtime = false", "realtime = true");
    let path = target_dir().join("monitor-browser-twin.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The twin with the monitor on a port the OS picks; returns it and the printed address.
fn twin() -> (Killed, String) {
    let config = realtime_config();
    let mut child = Command::new(env!("CARGO_BIN_EXE_endoctl-host"))
        .args([
            "twin",
            "--monitor",
            "127.0.0.1:0",
            "--max-time-s",
            "60",
            "--config",
        ])
        .arg(&config)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let child = Killed(child);
    let mut lines = BufReader::new(stderr).lines();
    let url = lines
        .by_ref()
        .take(50)
        .map_while(Result::ok)
        .find_map(|l| l.strip_prefix("monitor: ").map(str::to_owned))
        .expect("the twin printed no monitor address");
    // Keep reading the twin's stderr so that it never blocks on a full pipe.
    std::thread::spawn(move || lines.map_while(Result::ok).for_each(drop));
    (child, url)
}

/// Why one run could not show what it should, though the page did its part.
#[derive(Debug)]
struct Overloaded(String);

/// One twin run watched in the browser. `Err` when the twin halted by itself before the Stop
/// (a timing or link fault on an overloaded machine: the page showed it, the run proves
/// nothing about Stop); every other failure panics.
fn watch(browser: &Browser) -> Result<(), Overloaded> {
    let (mut host, url) = twin();
    assert!(
        url.starts_with("http://127.0.0.1:") && url.contains("?token="),
        "{url}"
    );
    browser.go(&url);
    browser.wait_for("connection", Duration::from_secs(10), |t| t == "live");
    let wl: f64 = browser
        .wait_for("working-length-mm", Duration::from_secs(10), |t| {
            t.parse::<f64>().is_ok()
        })
        .parse()
        .unwrap();
    assert!((wl - 9.8).abs() < 1e-9, "working length {wl}");
    let halted_by_itself = |b: &Browser| {
        let state = b.text("state");
        (state == "Halted" || state == "Troubleshooting")
            .then(|| Overloaded(format!("{state}; audit: {}", b.text("audit"))))
    };
    // The state follows the procedure: Idle, then the file goes in.
    let mut seen: Vec<String> = Vec::new();
    let t0 = Instant::now();
    while !seen
        .last()
        .is_some_and(|s| s == "Insertion" || s == "CleaningShaping")
    {
        if let Some(e) = halted_by_itself(browser) {
            return Err(e);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "states seen: {seen:?}; audit: {}",
            browser.text("audit")
        );
        let s = browser.text("state");
        if s != "–" && seen.last() != Some(&s) {
            seen.push(s);
        }
        std::thread::sleep(Duration::from_millis(40));
    }
    // Idle on the page first; or, when the page's first update came after the dentist's Start
    // (the procedure starts 0.5 s into the run), the page's audit log shows the step.
    if seen.first().map(String::as_str) != Some("Idle") {
        let audit = browser.text("audit");
        assert!(
            audit.contains("Idle → Insertion: start"),
            "{seen:?}; {audit}"
        );
        eprintln!("the page opened after the Start: {seen:?}, audit {audit:?}");
    }
    assert!(
        seen.iter()
            .all(|s| ["Idle", "Insertion", "CleaningShaping"].contains(&s.as_str())),
        "{seen:?}"
    );
    // The depth grows.
    let depth = |b: &Browser| b.text("depth-mm").parse::<f64>().unwrap();
    let d0 = depth(browser);
    let t0 = Instant::now();
    let mut d1 = d0;
    while d1 < d0 + 1.0 {
        if let Some(e) = halted_by_itself(browser) {
            return Err(e);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "depth stayed {d0} mm"
        );
        std::thread::sleep(Duration::from_millis(100));
        d1 = depth(browser);
    }
    eprintln!("states {seen:?}, depth {d0} mm then {d1} mm");
    browser.screenshot(&target_dir().join("monitor-screenshot.png"));
    if let Some(e) = halted_by_itself(browser) {
        return Err(e);
    }
    // Stop halts the twin.
    browser.click("stop");
    browser.wait_for("state", Duration::from_secs(5), |t| t == "Halted");
    let audit = browser.wait_for("audit", Duration::from_secs(5), |t| {
        t.contains("Halted: operator stop")
    });
    assert!(audit.contains("operator: stop"), "{audit}");
    std::thread::sleep(Duration::from_millis(300));
    browser.screenshot(&target_dir().join("monitor-screenshot-halted.png"));
    // The host goes: the page says so.
    let _ = host.0.kill();
    let _ = host.0.wait();
    browser.wait_for("connection", Duration::from_secs(10), |t| t == "lost");
    Ok(())
}

#[test]
fn the_page_follows_the_twin_and_its_stop_halts_it() {
    let required = std::env::var("ENDOCTL_BROWSER_TEST").is_ok_and(|v| v == "required");
    let driver = find_driver();
    let Some(driver) = driver.filter(|_| Path::new(CHROMIUM).is_file()) else {
        assert!(
            !required,
            "ENDOCTL_BROWSER_TEST=required but {CHROMIUM} or chromedriver is missing"
        );
        eprintln!("note: no {CHROMIUM} + chromedriver; the browser test is skipped");
        return;
    };
    // The browser first, so that the page is open before the dentist starts the procedure.
    let browser = Browser::start(&driver);
    let mut overloaded = Vec::new();
    for _ in 0..5 {
        match watch(&browser) {
            Ok(()) => return,
            Err(e) => {
                eprintln!("the twin halted by itself before the Stop, again: {}", e.0);
                overloaded.push(e.0);
            }
        }
    }
    panic!("five runs halted by themselves before the Stop: {overloaded:?}");
}

/// `target/` of the workspace (CARGO_TARGET_DIR if set).
fn target_dir() -> PathBuf {
    let dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
