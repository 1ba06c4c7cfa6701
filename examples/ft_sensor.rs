//! Reads a real ATI F/T sensor at 500 Hz and prints the wrench (std only).
//!
//! ```text
//! # EtherCAT (needs CAP_NET_RAW, e.g. sudo):
//! cargo run --release --example ft_sensor -- --ethercat eth0 [--seconds 10] [--bias] [--calibration 0]
//! # Net F/T over UDP:
//! cargo run --release --example ft_sensor -- --netft 192.168.1.1:49152 [--seconds 10] [--bias]
//! cargo run --release --example ft_sensor -- --help
//! ```
//!
//! Prints the identity and calibration read at bring-up (EtherCAT), then every 0.1 s one line
//! with the force (N) and torque (N·mm) in the sensor frame, and at the end the number of valid
//! and invalid cycles by fault.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::time::{Duration, Instant as StdInstant};

use clap::Parser;
use endoctl::Instant;
use endoctl::ft::{AtiScaling, ForceUnit, FtSample, NETFT_DEFAULT_COUNTS, TorqueUnit};
use endoctl::host::drivers::ethercat::{EthercatConfig, EthercatFt};
use endoctl::host::drivers::netft_udp::NetFtUdp;

const PERIOD: Duration = Duration::from_millis(2);

/// Read an ATI F/T sensor at 500 Hz and print the wrench.
#[derive(Parser, Debug)]
#[command(long_about = None)]
#[command(group = clap::ArgGroup::new("source").required(true).args(["ethercat", "netft"]))]
struct Args {
    /// Read over EtherCAT on this network interface.
    #[arg(long, value_name = "IFACE")]
    ethercat: Option<String>,
    /// Read a Net F/T box over UDP at this address.
    #[arg(long, value_name = "ADDR:PORT")]
    netft: Option<SocketAddr>,
    /// How long to read.
    #[arg(long, value_name = "N", default_value_t = 10)]
    seconds: u64,
    /// Bias (tare) the sensor first.
    #[arg(long)]
    bias: bool,
    /// EtherCAT: the calibration to select.
    #[arg(long, value_name = "K", default_value_t = 0)]
    calibration: u8,
}

enum Source {
    Ethercat(Box<EthercatFt<f64>>),
    NetFt(NetFtUdp<f64>),
}

impl Source {
    fn read(&mut self, now: Instant) -> FtSample<f64> {
        match self {
            Self::Ethercat(ft) => ft.cycle(now),
            Self::NetFt(ft) => ft.read(now),
        }
    }
}

fn main() -> ExitCode {
    let Args {
        ethercat,
        netft,
        seconds,
        bias,
        calibration,
    } = Args::parse();
    let mut source = match (ethercat, netft) {
        (Some(interface), None) => {
            let mut config = EthercatConfig::new();
            config.calibration = calibration;
            match EthercatFt::<f64>::open(&interface, config) {
                Ok(mut ft) => {
                    println!("{:#x?}", ft.info());
                    if bias {
                        ft.request_bias();
                    }
                    Source::Ethercat(Box::new(ft))
                }
                Err(e) => {
                    eprintln!("ft_sensor: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        (None, Some(addr)) => {
            let scaling = match AtiScaling::new(
                NETFT_DEFAULT_COUNTS,
                NETFT_DEFAULT_COUNTS,
                ForceUnit::Newton,
                TorqueUnit::NewtonMetre,
            ) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("ft_sensor: scaling: {e:?}");
                    return ExitCode::FAILURE;
                }
            };
            match NetFtUdp::connect(addr, scaling, PERIOD) {
                Ok(mut ft) => {
                    if bias && let Err(e) = ft.bias() {
                        eprintln!("ft_sensor: bias: {e}");
                    }
                    Source::NetFt(ft)
                }
                Err(e) => {
                    eprintln!("ft_sensor: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        // The argument group admits exactly one source.
        _ => return ExitCode::from(2),
    };
    let start = StdInstant::now();
    let mut next = start;
    let mut valid = 0u64;
    let mut faults: BTreeMap<String, u64> = BTreeMap::new();
    let cycles = seconds * 500;
    for k in 0..cycles {
        let now = Instant::from_micros(start.elapsed().as_micros() as u64);
        let sample = source.read(now);
        match sample.fault {
            None => valid += 1,
            Some(f) => *faults.entry(format!("{f}")).or_default() += 1,
        }
        if k % 50 == 0 {
            match sample.wrench {
                Some(w) => println!(
                    "t={:8.3}s f=[{:8.4} {:8.4} {:8.4}] N  tau=[{:9.3} {:9.3} {:9.3}] N·mm  {}",
                    now.as_micros() as f64 * 1e-6,
                    w.force.x,
                    w.force.y,
                    w.force.z,
                    w.torque.x,
                    w.torque.y,
                    w.torque.z,
                    sample.fault.map_or("valid".into(), |f| f.to_string()),
                ),
                None => println!(
                    "t={:8.3}s no reading: {:?}",
                    now.as_micros() as f64 * 1e-6,
                    sample.fault
                ),
            }
        }
        next += PERIOD;
        if let Some(wait) = next.checked_duration_since(StdInstant::now()) {
            std::thread::sleep(wait);
        }
    }
    println!("{valid} valid of {cycles} cycles");
    for (fault, n) in faults {
        println!("{n:8} × {fault}");
    }
    ExitCode::SUCCESS
}
