//! Bringing a station up from its [`StationConfig`] and running its control thread: the same
//! code for real devices ([`run_station`]) and for the digital twin ([`crate::twin`]).
//!
//! # Bring-up order
//! 1. the robot: connect, clear, activate, home ([`bring_up`]), and its [`Supervisor`];
//! 2. the F/T sensor: Net F/T (start streaming) or EtherCAT (to OP);
//! 3. the PTM board's UDP link;
//! 4. the controller from the validated configuration;
//! 5. the telemetry [`Hub`] with its subscribers;
//! 6. [`Station::prime`]: every device has delivered once (2 s at most);
//! 7. the control thread: real-time scheduling and locked memory if the config asks and the
//!    process may, then [`run_loop`] on absolute deadlines until the stop flag.
//!
//! Threads are spawned before the control thread asks for `SCHED_FIFO` (a thread inherits
//! its creator's policy, `docs/realtime.md`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::SyncSender;
use std::thread::JoinHandle;

use endoctl::Controller;
use endoctl::host::drivers::ethercat::EthercatFt;
use endoctl::host::drivers::netft_udp::NetFtUdp;
use endoctl::time::Duration;

use crate::board::{Board, SerialBoard, UdpBoard};
use crate::config::{BoardDevice, FtDevice, StationConfig};
use crate::ft::{FtInput, FtSource};
use crate::operator::{CommandChannel, CommandSender};
use crate::record::RecordTo;
use crate::robot::{RobotLink, Supervisor, bring_up};
use crate::runtime::rt::{RtPriority, request_realtime};
use crate::runtime::{LatenessReport, LoopControl, MonotonicClock, ScheduleError, Until, run_loop};
use crate::station::{Station, Status};
use crate::telemetry::{Hub, RunSummary};

/// The station of real devices.
pub type DeviceStation = Station<RobotLink, FtInput, Board>;

/// The SCHED_FIFO priority of the control thread.
pub const CONTROL_PRIORITY: u8 = 80;

/// How long [`Station::prime`] waits for the devices.
pub const PRIME_TIMEOUT: Duration = Duration::from_millis(2_000);

/// Why a station could not start.
#[derive(Debug)]
pub struct LaunchError {
    /// The bring-up step that failed.
    pub step: &'static str,
    /// What went wrong.
    pub message: String,
}

impl core::fmt::Display for LaunchError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "station bring-up, {}: {}", self.step, self.message)
    }
}

impl std::error::Error for LaunchError {}

fn at<E: core::fmt::Display>(step: &'static str) -> impl Fn(E) -> LaunchError {
    move |e| LaunchError {
        step,
        message: e.to_string(),
    }
}

/// A station brought up (steps 1–6) and ready for its control thread.
#[derive(Debug)]
pub struct Launched {
    /// The station.
    pub station: DeviceStation,
    /// The operator's command sender (clone it for every source).
    pub commands: CommandSender,
    /// The robot's supervisor thread.
    pub supervisor: Supervisor,
    /// The telemetry hub.
    pub hub: Hub,
    /// The clock the station runs on.
    pub clock: MonotonicClock,
}

/// Steps 1–6 of the bring-up order (module docs). `subscribers` get every status.
pub fn launch(
    config: &StationConfig,
    clock: MonotonicClock,
    subscribers: Vec<SyncSender<Status>>,
) -> Result<Launched, LaunchError> {
    let robot = bring_up(config.robot.addr, config.robot.driver).map_err(at("robot"))?;
    let (supervisor, port) = Supervisor::start(config.robot.addr, config.robot.driver)
        .map_err(at("robot supervisor"))?;
    let link = RobotLink::new(robot, port);
    let ft = match &config.ft {
        FtDevice::NetFt {
            addr,
            scaling,
            max_counts,
            read_timeout,
        } => {
            let d = NetFtUdp::connect(*addr, *scaling, *read_timeout).map_err(at("Net F/T"))?;
            let d = match max_counts {
                Some(m) => d.with_max_counts(*m).map_err(at("Net F/T max counts"))?,
                None => d,
            };
            FtSource::NetFt(d)
        }
        FtDevice::Ethercat { interface, config } => {
            #[cfg(unix)]
            {
                FtSource::Ethercat(Box::new(
                    EthercatFt::open(interface, *config).map_err(at("EtherCAT F/T"))?,
                ))
            }
            #[cfg(not(unix))]
            {
                let _ = (interface, config);
                return Err(LaunchError {
                    step: "EtherCAT F/T",
                    message: "raw EtherCAT sockets need a Unix host".into(),
                });
            }
        }
    }
    .into_input();
    let board = match &config.board {
        BoardDevice::Udp { addr } => Board::Udp(UdpBoard::connect(*addr).map_err(at("PTM board"))?),
        BoardDevice::Serial { path, baud } => {
            Board::Serial(SerialBoard::open(path, *baud).map_err(at("PTM board"))?)
        }
    };
    let controller = Controller::new(config.controller).map_err(at("controller"))?;
    let (channel, commands) = CommandChannel::new();
    let (mut station, statuses) = Station::new(
        controller,
        link,
        ft,
        board,
        channel,
        config.station.telemetry_capacity,
    )
    .map_err(at("status queue"))?;
    let names = config.files.iter().map(|f| f.name.clone()).collect();
    let hub =
        Hub::start(statuses, RunSummary::new(names), subscribers).map_err(at("telemetry hub"))?;
    station
        .prime(&clock, PRIME_TIMEOUT)
        .map_err(at("first data"))?;
    Ok(Launched {
        station,
        commands,
        supervisor,
        hub,
        clock,
    })
}

/// What the control thread gives back when it ends.
#[derive(Debug)]
pub struct LoopEnd {
    /// The station, for its counters.
    pub station: DeviceStation,
    /// The loop's timing.
    pub report: Result<LatenessReport, ScheduleError>,
    /// Real-time scheduling and memory locking, as granted or refused (one line each).
    pub realtime: String,
}

/// Step 7: the control thread, until `stop` is set.
pub fn spawn_control(
    mut station: DeviceStation,
    clock: MonotonicClock,
    config: &StationConfig,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<LoopEnd>> {
    let realtime = config.station.realtime;
    let period = config.station.period;
    std::thread::Builder::new()
        .name("control".into())
        .spawn(move || {
            let realtime = if realtime {
                let r =
                    request_realtime(RtPriority::new(CONTROL_PRIORITY).unwrap_or(RtPriority::MIN));
                r.log();
                r.to_string()
            } else {
                "not requested (station.realtime = false)".to_string()
            };
            let report = run_loop(&clock, period, Until::flag(&stop), |timing| {
                station.tick(timing.woke_at, timing.lateness_us);
                LoopControl::Continue
            });
            LoopEnd {
                station,
                report,
                realtime,
            }
        })
}

/// The station on real devices with the operator's commands read from `lines` (one per line:
/// `ptm`, `register`, `start`, `stop`, `flush`, `exchange`, `exchange-new`, `reset`; `quit`
/// stops the station after a Stop). Returns the run's summary when the input ends or on `quit`.
pub fn run_station<I>(config: &StationConfig, lines: I) -> Result<RunSummary, LaunchError>
where
    I: Iterator<Item = std::io::Result<String>>,
{
    run_station_with(config, lines, None, None)
}

/// [`run_station`], recording the run to `record` if given (`run --record`, [`crate::record`]).
pub fn run_station_recorded<I>(
    config: &StationConfig,
    lines: I,
    record: Option<&RecordTo>,
) -> Result<RunSummary, LaunchError>
where
    I: Iterator<Item = std::io::Result<String>>,
{
    run_station_with(config, lines, None, record)
}

/// [`run_station`] with the live monitor page (`--monitor`, `docs/monitor.md`) if `monitor`,
/// recording the run to `record` if given (`--record`, [`crate::record`]).
///
/// A station without its PTM unit's calibration that does not accept the written geometry
/// either ([`StationConfig::ptm_geometry_refusal`]) is refused here, at the step `"ptm
/// calibration"`, before the monitor, the recording or any device is opened.
pub fn run_station_with<I>(
    config: &StationConfig,
    lines: I,
    monitor: Option<&crate::monitor::MonitorOptions>,
    record: Option<&RecordTo>,
) -> Result<RunSummary, LaunchError>
where
    I: Iterator<Item = std::io::Result<String>>,
{
    if let Some(why) = config.ptm_geometry_refusal() {
        return Err(LaunchError {
            step: "ptm calibration",
            message: format!("{why}; {}", crate::config::PTM_UNCALIBRATED_COST),
        });
    }
    let mut subscribers = Vec::new();
    let monitor = crate::monitor::Monitor::start_for(
        monitor,
        crate::monitor::CanalGeometry::straight(
            config.controller.workflow.working_length_mm.unwrap_or(0.0),
        ),
        &mut subscribers,
    )
    .map_err(at("monitor"))?;
    let recording = record
        .map(RecordTo::start)
        .transpose()
        .map_err(at("recording"))?;
    let launched = launch(config, MonotonicClock::new(), subscribers)?;
    let Launched {
        station,
        commands,
        supervisor,
        hub,
        clock,
    } = launched;
    if let Some(m) = &monitor {
        m.connect(commands.clone());
    }
    let (station, recorder) = match recording {
        Some((tx, recorder)) => (station.with_recorder(tx), Some(recorder)),
        None => (station, None),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let control =
        spawn_control(station, clock, config, Arc::clone(&stop)).map_err(at("control thread"))?;
    eprintln!(
        "station running; commands: ptm register start stop flush exchange exchange-new reset quit"
    );
    for line in lines {
        let Ok(line) = line else { break };
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if t == "quit" {
            break;
        }
        match t.parse::<crate::operator::Command>() {
            Ok(c) => {
                if let Err(e) = commands.send(c) {
                    eprintln!("{e}");
                }
            }
            Err(e) => eprintln!("{e}"),
        }
    }
    // Leaving: Stop first (the robot halts), then the loop ends.
    let _ = commands.send(crate::operator::Command::Stop);
    std::thread::sleep(std::time::Duration::from_millis(50));
    stop.store(true, Ordering::Release);
    let end = control.join().map_err(|_| LaunchError {
        step: "control thread",
        message: "panicked".into(),
    })?;
    let record_dropped = end.station.stats().record_dropped;
    drop(end.station);
    if let Some(r) = recorder.map(endoctl::host::record::Recorder::join) {
        eprintln!(
            "recording: {} ticks, {} dropped, {} bytes{}",
            r.ticks,
            record_dropped,
            r.bytes,
            r.error.map_or(String::new(), |e| format!(", error: {e}"))
        );
    }
    supervisor.stop();
    let (summary, _) = hub.join();
    if let Ok(r) = end.report {
        eprintln!("loop: {r}; realtime: {}", end.realtime);
    }
    eprintln!(
        "{} state changes, {} holds",
        summary.transitions.len(),
        summary.holds
    );
    Ok(summary)
}
