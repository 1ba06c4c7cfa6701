//! Meca500 R3 protocol simulator on a loopback port (std only): `cargo run --release --example
//! meca500_sim -- --bind 127.0.0.1:10000`.
//!
//! Options: `--bind ADDR:PORT` (port 0 = any free port; default 127.0.0.1:10000),
//! `--allow-non-loopback`, `--max-seconds N` (stops by itself, default 3600), `--quiet` (no
//! exchange log on stderr). Prints `listening on ADDR:PORT` on stdout once bound.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::io::Write;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::time::Duration;

use endoctl::host::meca500_sim::{SimConfig, Simulator};

fn usage() -> ExitCode {
    eprintln!(
        "usage: meca500_sim [--bind ADDR:PORT] [--allow-non-loopback] [--max-seconds N] [--quiet]"
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut bind: SocketAddr = "127.0.0.1:10000".parse().unwrap();
    let mut allow = false;
    let mut max_seconds: u64 = 3600;
    let mut log = true;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--bind" => match args.next().and_then(|a| a.parse().ok()) {
                Some(a) => bind = a,
                None => return usage(),
            },
            "--allow-non-loopback" => allow = true,
            "--max-seconds" => match args.next().and_then(|a| a.parse().ok()) {
                Some(s) => max_seconds = s,
                None => return usage(),
            },
            "--quiet" => log = false,
            _ => return usage(),
        }
    }
    let config = SimConfig::new(bind)
        .with_allow_non_loopback(allow)
        .with_max_runtime(Duration::from_secs(max_seconds))
        .with_log(log);
    match Simulator::start(config) {
        Ok(sim) => {
            println!("listening on {}", sim.local_addr());
            let _ = std::io::stdout().flush();
            sim.wait();
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("meca500_sim: {e}");
            ExitCode::FAILURE
        }
    }
}
