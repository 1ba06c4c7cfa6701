//! `endoctl-host`: the station binary.
//!
//! - `endoctl-host twin [--files N] [--seed S] [--fault KIND@SECONDS] [--json]`: the whole
//!   station against the digital twin over loopback sockets, in real time (`docs/twin.md`).
//! - `endoctl-host run --config station.toml`: the station on real devices
//!   (`docs/run-on-your-robot.md`); operator commands are read from the terminal, one per line.
//!   A station without its PTM unit's calibration is refused (exit 2) unless its file says
//!   `[ptm] nominal_geometry = true`.
//! - `endoctl-host check --config station.toml`: read and validate a station file.
//! - `endoctl-host replay FILE.mcap [--json]`: replay a recording (`twin --record`, `run
//!   --record`) bit for bit (`docs/recording.md`).
//!
//! `twin` and `run` take `--monitor ADDR` (the live page, `docs/monitor.md`; loopback unless
//! `--monitor-allow-remote`) and `--record FILE.mcap`.

use std::io::BufRead;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use endoctl_host::config::StationConfig;
use endoctl_host::monitor::MonitorOptions;
use endoctl_host::record::RecordTo;
use endoctl_host::twin::fault::FaultSpec;
use endoctl_host::twin::{TwinOptions, run};

/// `--record FILE` with the station file's text.
fn record_to(
    record: Option<PathBuf>,
    config: &std::path::Path,
    station: &StationConfig,
) -> Result<Option<RecordTo>, String> {
    record
        .map(|p| {
            std::fs::read_to_string(config)
                .map(|t| RecordTo::new(p, &t).with_files_of(station))
                .map_err(|e| format!("{}: {e}", config.display()))
        })
        .transpose()
}

/// `replay FILE [--json]`: exit 0 when identical, 1 when not, 2 when the file cannot be read.
fn replay(file: &std::path::Path, json: bool) -> ExitCode {
    let rec = match std::fs::read(file)
        .map_err(|e| e.to_string())
        .and_then(|b| endoctl::host::record::read(&b).map_err(|e| e.to_string()))
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{}: {e}", file.display());
            return ExitCode::from(2);
        }
    };
    let report = match endoctl_host::replay::replay(&rec) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        match &report.first_difference {
            None => println!("{} ticks replayed: identical", report.ticks),
            Some(d) => println!(
                "{} ticks replayed: first difference at tick {} in {}",
                report.ticks, d.tick, d.field
            ),
        }
    }
    if report.identical {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "endoctl-host",
    version,
    about = "The endoctl station: the root-canal robot's control loop on real devices or on the digital twin"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

/// The live monitor page's options.
#[derive(Args, Debug, Clone, Copy)]
struct MonitorArgs {
    /// Serve the live monitor page on ADDR (e.g. 127.0.0.1:8080); it prints its address with
    /// the command token on stderr.
    #[arg(long, value_name = "ADDR")]
    monitor: Option<std::net::SocketAddr>,
    /// Allow a --monitor address that is not loopback (the page and token are not encrypted).
    #[arg(long, requires = "monitor")]
    monitor_allow_remote: bool,
}

impl MonitorArgs {
    fn options(self) -> Option<MonitorOptions> {
        self.monitor.map(|addr| MonitorOptions {
            addr,
            allow_remote: self.monitor_allow_remote,
        })
    }
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// The station against the digital twin (Meca500 over TCP, F/T and PTM board over UDP, on
    /// loopback), in real time, with the scripted dentist.
    Twin {
        /// Files to use: 1 (S1) to 3 (S1, S2, F1).
        #[arg(long, default_value_t = 1)]
        files: usize,
        /// Seed of the plant (patient motion, sensor noise, canal).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// A fault to inject, KIND@SECONDS: robot-disconnect, robot-error, ft-stall, ptm-loss,
        /// ptm-glitch.
        #[arg(long, value_name = "KIND@SECONDS")]
        fault: Option<FaultSpec>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// A station file instead of the built-in twin.toml (device addresses are replaced).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// End the run after this long, s, whatever happens.
        #[arg(long, default_value_t = 180.0)]
        max_time_s: f64,
        #[command(flatten)]
        monitor: MonitorArgs,
        /// Record the run to an MCAP file (docs/recording.md).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// The station on real devices (the station file's addresses).
    Run {
        /// The station file.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
        #[command(flatten)]
        monitor: MonitorArgs,
        /// Record the run to an MCAP file (docs/recording.md).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// Replays a recording through a fresh controller and compares every output bit for bit.
    Replay {
        /// The recording.
        file: PathBuf,
        /// Print the result as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Reads and validates a station file; prints what it describes.
    Check {
        /// The station file.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .init();
    match cli.command {
        Cmd::Twin {
            files,
            seed,
            fault,
            json,
            config,
            max_time_s,
            monitor,
            record,
        } => {
            let text = match &config {
                Some(p) => std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display())),
                None => Ok(endoctl_host::config::TWIN_TOML.to_string()),
            };
            let text = match text {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("{e}");
                    return ExitCode::from(2);
                }
            };
            // A station file given by path reads the files it names relative to its folder.
            let config = match &config {
                Some(p) => StationConfig::load(p),
                None => StationConfig::from_toml_str(&text),
            };
            let record = match &config {
                Ok(c) => record.map(|p| RecordTo::new(p, &text).with_files_of(c)),
                Err(_) => None,
            };
            let config = match config {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("{e}");
                    return ExitCode::from(2);
                }
            };
            let options = TwinOptions {
                files,
                seed,
                fault,
                max_time_s,
                config,
                monitor: monitor.options(),
                record,
            };
            match run(&options) {
                Ok(summary) => {
                    if json {
                        match serde_json::to_string(&summary) {
                            Ok(s) => println!("{s}"),
                            Err(e) => {
                                eprintln!("summary: {e}");
                                return ExitCode::FAILURE;
                            }
                        }
                    } else {
                        print_summary(&summary);
                    }
                    // The exit status says whether the run did what was asked: a clean run
                    // succeeds; a fault run is judged by its JSON.
                    if summary.success || fault.is_some() {
                        ExitCode::SUCCESS
                    } else {
                        ExitCode::FAILURE
                    }
                }
                Err(e) => {
                    eprintln!("{e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::Replay { file, json } => replay(&file, json),
        Cmd::Run {
            config,
            monitor,
            record,
        } => match StationConfig::load(&config) {
            Ok(c) => {
                // Refused before any device is opened (run_station_with would refuse it too).
                if let Some(why) = c.ptm_geometry_refusal() {
                    eprintln!(
                        "{}: {why}; {}",
                        config.display(),
                        endoctl_host::config::PTM_UNCALIBRATED_COST
                    );
                    return ExitCode::from(2);
                }
                warn_uncalibrated(&c);
                match record_to(record, &config, &c).and_then(|r| {
                    endoctl_host::launch::run_station_with(
                        &c,
                        std::io::stdin().lock().lines(),
                        monitor.options().as_ref(),
                        r.as_ref(),
                    )
                    .map_err(|e| e.to_string())
                }) {
                    Ok(_) => ExitCode::SUCCESS,
                    Err(e) => {
                        eprintln!("{e}");
                        ExitCode::FAILURE
                    }
                }
            }
            Err(e) => {
                eprintln!("{e}");
                ExitCode::from(2)
            }
        },
        Cmd::Check { config } => match StationConfig::load(&config) {
            Ok(c) => {
                warn_uncalibrated(&c);
                let ptm = match &c.controller.ptm_calibration {
                    Some(cal) => format!(
                        "PTM unit {} calibrated {} ({} poses, residual {:.4} mm)",
                        cal.serial, cal.date, cal.poses, cal.residual_mm
                    ),
                    None if c.ptm_geometry_refusal().is_some() => {
                        "PTM uncalibrated: `run` refuses it".into()
                    }
                    None => "PTM nominal geometry (nominal_geometry = true)".into(),
                };
                println!(
                    "{}: valid ({} Hz, robot {}, board {}, {} files, controller ({}), {ptm})",
                    config.display(),
                    1_000_000 / c.station.period.as_micros().max(1),
                    c.robot.addr,
                    c.board,
                    c.files.len(),
                    c.controller.hybrid.variant.label()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("{e}");
                ExitCode::from(2)
            }
        },
    }
}

/// A station without its PTM unit's calibration: `run` refuses it unless it accepts the written
/// geometry (`[ptm] nominal_geometry = true`); either way it is said on stderr, with what the
/// simulation measured for an uncalibrated built unit (docs/table-vi.md, docs/campaign.md).
fn warn_uncalibrated(c: &StationConfig) {
    if c.controller.ptm_calibration.is_some() {
        return;
    }
    let cost = endoctl_host::config::PTM_UNCALIBRATED_COST;
    match c.ptm_geometry_refusal() {
        Some(why) => eprintln!("warning: `run` refuses this station: {why}; {cost}."),
        None => eprintln!(
            "warning: no [ptm] unit_calibration, nominal_geometry = true: the PTM is tracked on \
             the station file's geometry; {cost}. Calibrate the unit (docs/ptm-calibration.md)."
        ),
    }
}

fn print_summary(s: &endoctl_host::twin::TwinSummary) {
    println!(
        "digital twin, seed {}: {}",
        s.seed,
        if s.success { "SUCCESS" } else { "no success" }
    );
    for f in &s.files {
        println!(
            "  {:<3} working length {:<3} reverses {:>2}  {:>6.1} s  deepest tip {:.3} mm (WL {:.1})",
            f.file,
            if f.reached_working_length {
                "yes"
            } else {
                "no"
            },
            f.reverses,
            f.duration_s,
            f.max_tip_depth_mm,
            s.working_length_mm
        );
    }
    println!("  final state {}", s.final_state);
    if let Some(f) = &s.fault {
        println!(
            "  fault {} at {:.3} s: answered at {} in {} ({})",
            f.kind,
            f.injected_at_s,
            f.answered_at_s.map_or("-".into(), |t| format!("{t:.3} s")),
            f.state.as_deref().unwrap_or("-"),
            f.reason.as_deref().unwrap_or("no halt")
        );
    }
    let l = &s.loop_;
    println!(
        "  loop: {} ticks, {} overruns, lateness p50 {} µs, p99 {} µs, max {} µs; realtime: {}",
        l.ticks, l.overruns, l.lateness_p50_us, l.lateness_p99_us, l.lateness_max_us, l.realtime
    );
    println!(
        "  links: robot {} ({}), F/T {} ({}), board {} ({})",
        s.transport.robot.address,
        s.transport.robot.protocol,
        s.transport.ft.address,
        s.transport.ft.protocol,
        s.transport.board.address,
        s.transport.board.protocol
    );
}
