//! Meca500 R3 protocol simulator on a loopback port (std only):
//!
//! ```text
//! cargo run --release --example meca500_sim -- --bind 127.0.0.1:10000
//! cargo run --release --example meca500_sim -- --help
//! ```
//!
//! Options: `--bind ADDR:PORT` (port 0 = any free port; default 127.0.0.1:10000),
//! `--allow-non-loopback`, `--max-seconds N` (stops by itself, default 3600), `--quiet` (no
//! exchange log on stderr). Prints `listening on ADDR:PORT` on stdout once bound; a bad option
//! prints the usage on stderr and exits with status 2.

use std::io::Write;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use endoctl::host::meca500_sim::{SimConfig, Simulator};

/// Meca500 R3 protocol simulator on a loopback port.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// Address to listen on (port 0 = any free port).
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:10000")]
    bind: SocketAddr,
    /// Allow an address other than loopback.
    #[arg(long)]
    allow_non_loopback: bool,
    /// Stop by itself after N seconds.
    #[arg(long, value_name = "N", default_value_t = 3600)]
    max_seconds: u64,
    /// No exchange log on stderr.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let config = SimConfig::new(args.bind)
        .with_allow_non_loopback(args.allow_non_loopback)
        .with_max_runtime(Duration::from_secs(args.max_seconds))
        .with_log(!args.quiet);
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
