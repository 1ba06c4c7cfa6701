//! The live monitor page in a real browser: Debian's Chromium, headless, driven over WebDriver
//! (chromedriver, through the `fantoccini` client) during a twin run. The `state` text follows
//! the procedure, the depth grows, Stop (with the token) halts the twin, a screenshot goes to
//! `target/monitor-screenshot.png`, and the page shows `lost` once the host has gone.
//!
//! Without `chromium` and `chromedriver` the test passes with a note, unless
//! `ENDOCTL_BROWSER_TEST=required` (CI), which makes a missing browser a failure.
//! chromedriver listens on loopback only; the client speaks plain HTTP to it.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::{Client, ClientBuilder, Locator};
use hyper_util::client::legacy::connect::HttpConnector;
use serde_json::{Map, json};
use tokio::time::sleep;

const CHROMIUM: &str = "/usr/bin/chromium";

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

struct Browser {
    client: Client,
    _driver: Killed,
}

impl Browser {
    async fn start(driver: &Path) -> Browser {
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
            sleep(Duration::from_millis(100)).await;
        }
        let mut caps = Map::new();
        caps.insert("browserName".into(), json!("chrome"));
        caps.insert(
            "goog:chromeOptions".into(),
            json!({
                "binary": CHROMIUM,
                "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                         "--window-size=1600,1300", "--hide-scrollbars"]
            }),
        );
        let client = ClientBuilder::new(HttpConnector::new())
            .capabilities(caps)
            .connect(&format!("http://{addr}"))
            .await
            .expect("a chromedriver session");
        Browser {
            client,
            _driver: process,
        }
    }

    async fn go(&self, url: &str) {
        self.client.goto(url).await.unwrap();
    }

    async fn element(&self, testid: &str) -> fantoccini::elements::Element {
        let css = format!("[data-testid=\"{testid}\"]");
        self.client
            .find(Locator::Css(&css))
            .await
            .unwrap_or_else(|e| panic!("{css}: {e}"))
    }

    async fn text(&self, testid: &str) -> String {
        self.element(testid).await.text().await.unwrap()
    }

    async fn click(&self, testid: &str) {
        self.element(testid).await.click().await.unwrap();
    }

    async fn screenshot(&self, to: &Path) {
        let png = self.client.screenshot().await.unwrap();
        assert_eq!(&png[1..4], b"PNG");
        std::fs::write(to, png).unwrap();
    }

    /// Polls `testid`'s text every 100 ms until `ok` holds (at most `within`); returns it.
    async fn wait_for(&self, testid: &str, within: Duration, ok: impl Fn(&str) -> bool) -> String {
        let t0 = Instant::now();
        loop {
            let t = self.text(testid).await;
            if ok(&t) {
                return t;
            }
            assert!(t0.elapsed() < within, "{testid} stayed {t:?}");
            sleep(Duration::from_millis(100)).await;
        }
    }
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
async fn watch(browser: &Browser) -> Result<(), Overloaded> {
    let (mut host, url) = twin();
    assert!(
        url.starts_with("http://127.0.0.1:") && url.contains("?token="),
        "{url}"
    );
    browser.go(&url).await;
    browser
        .wait_for("connection", Duration::from_secs(10), |t| t == "live")
        .await;
    let wl: f64 = browser
        .wait_for("working-length-mm", Duration::from_secs(10), |t| {
            t.parse::<f64>().is_ok()
        })
        .await
        .parse()
        .unwrap();
    assert!((wl - 9.8).abs() < 1e-9, "working length {wl}");
    let halted_by_itself = async |b: &Browser| {
        let state = b.text("state").await;
        if state == "Halted" || state == "Troubleshooting" {
            Some(Overloaded(format!(
                "{state}; audit: {}",
                b.text("audit").await
            )))
        } else {
            None
        }
    };
    // The state follows the procedure: Idle, then the file goes in.
    let mut seen: Vec<String> = Vec::new();
    let t0 = Instant::now();
    while !seen
        .last()
        .is_some_and(|s| s == "Insertion" || s == "CleaningShaping")
    {
        if let Some(e) = halted_by_itself(browser).await {
            return Err(e);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "states seen: {seen:?}; audit: {}",
            browser.text("audit").await
        );
        let s = browser.text("state").await;
        if s != "–" && seen.last() != Some(&s) {
            seen.push(s);
        }
        sleep(Duration::from_millis(40)).await;
    }
    // Idle on the page first; or, when the page's first update came after the dentist's Start
    // (the procedure starts 0.5 s into the run), the page's audit log shows the step.
    if seen.first().map(String::as_str) != Some("Idle") {
        let audit = browser.text("audit").await;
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
    let depth = async |b: &Browser| b.text("depth-mm").await.parse::<f64>().unwrap();
    let d0 = depth(browser).await;
    let t0 = Instant::now();
    let mut d1 = d0;
    while d1 < d0 + 1.0 {
        if let Some(e) = halted_by_itself(browser).await {
            return Err(e);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "depth stayed {d0} mm"
        );
        sleep(Duration::from_millis(100)).await;
        d1 = depth(browser).await;
    }
    eprintln!("states {seen:?}, depth {d0} mm then {d1} mm");
    browser
        .screenshot(&target_dir().join("monitor-screenshot.png"))
        .await;
    if let Some(e) = halted_by_itself(browser).await {
        return Err(e);
    }
    // Stop halts the twin.
    browser.click("stop").await;
    browser
        .wait_for("state", Duration::from_secs(5), |t| t == "Halted")
        .await;
    let audit = browser
        .wait_for("audit", Duration::from_secs(5), |t| {
            t.contains("Halted: operator stop")
        })
        .await;
    assert!(audit.contains("operator: stop"), "{audit}");
    sleep(Duration::from_millis(300)).await;
    browser
        .screenshot(&target_dir().join("monitor-screenshot-halted.png"))
        .await;
    // The host goes: the page says so.
    let _ = host.0.kill();
    let _ = host.0.wait();
    browser
        .wait_for("connection", Duration::from_secs(10), |t| t == "lost")
        .await;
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
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        // The browser first, so that the page is open before the dentist starts the procedure.
        let browser = Browser::start(&driver).await;
        let mut overloaded = Vec::new();
        for _ in 0..5 {
            match watch(&browser).await {
                Ok(()) => break,
                Err(e) => {
                    eprintln!("the twin halted by itself before the Stop, again: {}", e.0);
                    overloaded.push(e.0);
                }
            }
        }
        let _ = browser.client.close().await;
        assert!(
            overloaded.len() < 5,
            "five runs halted by themselves before the Stop: {overloaded:?}"
        );
    });
}

/// `target/` of the workspace (CARGO_TARGET_DIR if set).
fn target_dir() -> PathBuf {
    let dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
