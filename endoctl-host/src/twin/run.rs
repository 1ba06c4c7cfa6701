//! `endoctl-host twin`: the whole station against the digital twin, in real time, over real
//! sockets on loopback.
//!
//! What runs, each on its own thread:
//! - the Meca500 protocol simulator (TCP; the one mecademicpy accepts), the twin's Net F/T (UDP)
//!   and the twin's PTM acquisition board (UDP), all bound on 127.0.0.1 with ports the OS picks;
//! - the [world](super::world): the plant and the scripted dentist, 1 kHz;
//! - the station exactly as on real hardware ([`launch`] and [`spawn_control`]: the robot's
//!   bring-up and supervisor, the library's Net F/T driver, the board's UDP link, the telemetry
//!   hub, the priming, then one control thread on absolute deadlines).
//!
//! The station's configuration is `twin.toml` with the device addresses replaced by the bound
//! ports; the plant is the closed-loop simulation's (`SurgeryConfig::new(seed)`, the first
//! `files` files).

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration as StdDuration, Instant as StdInstant};

use endoctl::host::meca500_sim::{SimConfig, Simulator};
use endoctl::host::rng::Noise;
use endoctl::host::sim::plant::Plant;
use endoctl::host::sim::surgery::{SurgeryConfig, initial_joints};

use super::board_server::BoardServer;
use super::fault::FaultSpec;
use super::netft_server::NetFtServer;
use super::summary::{
    TwinCounters, TwinFault, TwinFile, TwinLink, TwinLoop, TwinSummary, TwinTransport,
};
use super::world::{S2_LATERAL_N, S2_TORQUE_NMM, World};
use crate::board::PtmSource;
use crate::config::{FtDevice, StationConfig};
use crate::launch::{Launched, LoopEnd, launch, spawn_control};
use crate::operator::CommandSender;
use crate::record::RecordTo;
use crate::runtime::MonotonicClock;

/// The longest twin run, s ([`TwinOptions::max_time_s`]).
pub const MAX_TIME_S: f64 = 86_400.0;

/// The twin's options.
#[derive(Clone, Debug, PartialEq)]
pub struct TwinOptions {
    /// Files to use (1–3: S1, S2, F1).
    pub files: usize,
    /// Seed of the plant (patient motion, noise, canal).
    pub seed: u64,
    /// A fault to inject.
    pub fault: Option<FaultSpec>,
    /// The run ends after this long whatever happens, s.
    pub max_time_s: f64,
    /// The station (default `twin.toml`).
    pub config: StationConfig,
    /// Serve the live monitor page (`--monitor`, `docs/monitor.md`).
    pub monitor: Option<crate::monitor::MonitorOptions>,
    /// Record the run to this MCAP file, with this station text (`--record`).
    pub record: Option<RecordTo>,
}

impl TwinOptions {
    /// One file, seed 1, no fault, the built-in `twin.toml`.
    ///
    /// ```
    /// let o = endoctl_host::twin::TwinOptions::new()?;
    /// assert_eq!((o.files, o.seed), (1, 1));
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn new() -> Result<Self, crate::config::ConfigError> {
        Ok(Self {
            files: 1,
            seed: 1,
            fault: None,
            max_time_s: 180.0,
            config: StationConfig::twin()?,
            monitor: None,
            record: None,
        })
    }
}

/// Why the twin could not run.
#[derive(Debug)]
pub enum TwinError {
    /// A simulator or socket could not be set up.
    Setup(String),
    /// A device did not come up.
    Device(String),
}

impl core::fmt::Display for TwinError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Setup(m) => write!(f, "twin setup: {m}"),
            Self::Device(m) => write!(f, "twin device: {m}"),
        }
    }
}

impl std::error::Error for TwinError {}

fn setup<E: core::fmt::Display>(what: &'static str) -> impl Fn(E) -> TwinError {
    move |e| TwinError::Setup(format!("{what}: {e}"))
}

/// Runs the twin to the end (module docs) and returns its summary.
pub fn run(options: &TwinOptions) -> Result<TwinSummary, TwinError> {
    // A day at most: the simulators' own runtime bound is built from it.
    if !(options.max_time_s > 0.0 && options.max_time_s <= MAX_TIME_S) {
        return Err(TwinError::Setup(format!(
            "max time {} s: must be > 0 and at most {MAX_TIME_S} s",
            options.max_time_s
        )));
    }
    let epoch = StdInstant::now();
    // The plant.
    let mut sc = SurgeryConfig::new(options.seed);
    let n_files = options.files.clamp(1, sc.files.len().max(1));
    sc.files.truncate(n_files);
    sc.max_time_s = options.max_time_s;
    let mut noise = Noise::new(options.seed);
    let plant = Plant::new(&sc.plant(), &mut noise).map_err(setup("plant"))?;
    let q0_deg = initial_joints(&sc).map(f64::to_degrees);
    // The simulated devices on loopback.
    let runtime = StdDuration::from_secs_f64(options.max_time_s + 60.0);
    let sim = Simulator::start(
        SimConfig::new(SocketAddr::from(([127, 0, 0, 1], 0)))
            .with_initial_joints_deg(q0_deg)
            .with_max_runtime(runtime),
    )
    .map_err(setup("Meca500 simulator"))?;
    let netft =
        NetFtServer::bind(SocketAddr::from(([127, 0, 0, 1], 0))).map_err(setup("Net F/T"))?;
    let period_us = options.config.station.period.as_micros();
    let board_server = BoardServer::bind_loopback(period_us).map_err(setup("board"))?;
    let config = options.config.clone().with_device_addrs(
        sim.local_addr(),
        netft.local_addr().map_err(setup("Net F/T"))?,
        board_server.local_addr().map_err(setup("board"))?,
    );
    let transport = TwinTransport {
        robot: TwinLink {
            address: config.robot.addr.to_string(),
            protocol: "Meca500 control port, TCP (text protocol, real-time feed)",
        },
        ft: TwinLink {
            address: match &config.ft {
                FtDevice::NetFt { addr, .. } => addr.to_string(),
                FtDevice::Ethercat { interface, .. } => interface.clone(),
            },
            protocol: "ATI Net F/T RDT, UDP",
        },
        board: TwinLink {
            address: config.board.to_string(),
            protocol: "endoctl PTM board datagrams, UDP (docs/io-board.md)",
        },
    };
    if matches!(config.ft, FtDevice::Ethercat { .. }) {
        return Err(TwinError::Setup(
            "the twin serves a Net F/T, not EtherCAT".into(),
        ));
    }
    // The station, brought up exactly as on real hardware; the world must run first so that
    // the F/T and the board deliver while the station primes.
    let (world_tx, world_rx) =
        std::sync::mpsc::sync_channel(config.station.telemetry_capacity.max(1));
    let (early_tx, early_rx) = std::sync::mpsc::sync_channel::<CommandSender>(1);
    let sim = Arc::new(sim);
    let stop_world = Arc::new(AtomicBool::new(false));
    let world_thread = {
        let stop = Arc::clone(&stop_world);
        let robot = Arc::clone(&sim);
        let fault = options.fault;
        let max_time_s = options.max_time_s;
        let exchange_s = sc.exchange_s;
        std::thread::Builder::new()
            .name("twin-world".into())
            .spawn(move || {
                let mut world = World {
                    plant,
                    noise,
                    dentist: World::dentist(n_files, exchange_s),
                    robot,
                    board: board_server,
                    netft,
                    commands: None,
                    statuses: world_rx,
                    fault,
                    max_time_s,
                    epoch,
                };
                world.run(&stop, &early_rx)
            })
            .map_err(setup("world thread"))?
    };
    // The recorder first: a file that cannot be created fails the run before anything moves.
    let recording = match options.record.as_ref().map(RecordTo::start).transpose() {
        Ok(r) => r,
        Err(e) => {
            stop_world.store(true, Ordering::Release);
            let _ = world_thread.join();
            return Err(TwinError::Setup(e.to_string()));
        }
    };
    let clock = MonotonicClock::new().with_origin(epoch);
    let mut subscribers = vec![world_tx];
    let monitor = match crate::monitor::Monitor::start_for(
        options.monitor.as_ref(),
        crate::monitor::CanalGeometry::training(
            config.controller.workflow.working_length_mm.unwrap_or(0.0),
        ),
        &mut subscribers,
    ) {
        Ok(m) => m,
        Err(e) => {
            stop_world.store(true, Ordering::Release);
            let _ = world_thread.join();
            return Err(TwinError::Setup(e.to_string()));
        }
    };
    let launched = match launch(&config, clock, subscribers) {
        Ok(l) => l,
        Err(e) => {
            stop_world.store(true, Ordering::Release);
            let _ = world_thread.join();
            return Err(TwinError::Device(e.to_string()));
        }
    };
    let Launched {
        station,
        commands,
        supervisor,
        hub,
        clock,
    } = launched;
    let (station, recorder) = match recording {
        Some((tx, recorder)) => (station.with_recorder(tx), Some(recorder)),
        None => (station, None),
    };
    let _ = early_tx.send(commands.clone());
    if let Some(m) = &monitor {
        m.connect(commands.clone());
    }
    let stop_loop = Arc::new(AtomicBool::new(false));
    let control = spawn_control(station, clock, &config, Arc::clone(&stop_loop))
        .map_err(setup("control thread"))?;
    let world_report = world_thread
        .join()
        .map_err(|_| TwinError::Setup("the world thread panicked".into()))?;
    stop_loop.store(true, Ordering::Release);
    let LoopEnd {
        station,
        report,
        realtime: rt,
    } = control
        .join()
        .map_err(|_| TwinError::Setup("the control thread panicked".into()))?;
    drop(commands);
    stop_world.store(true, Ordering::Release);
    let report = report.map_err(setup("control loop"))?;
    let counters = TwinCounters {
        station: station.stats(),
        robot: station.robot().stats(),
        ft: station.ft().stats(),
        board: station.board().stats(),
        statuses_lost: 0,
        world_steps: world_report.steps,
        world_late_steps: world_report.late_steps,
    };
    let final_state = station.state();
    let working_length_mm = station
        .controller()
        .config()
        .workflow
        .working_length_mm
        .unwrap_or(f64::NAN);
    drop(station);
    let recording = recorder.map(endoctl::host::record::Recorder::join);
    supervisor.stop();
    let (summary, lost) = hub.join();
    let files: Vec<TwinFile> = summary
        .files
        .iter()
        .enumerate()
        .map(|(i, f)| TwinFile {
            file: f.file.clone(),
            reached_working_length: f.reached_working_length,
            reverses: f.reverses,
            duration_s: f.duration_s,
            max_tip_depth_mm: world_report.max_tip_depth_mm.get(i).copied().unwrap_or(0.0),
            max_depth_measured_mm: f.max_depth_mm,
        })
        .collect();
    let halted = summary.transitions.iter().any(|t| {
        matches!(
            t.to,
            endoctl::workflow::State::Halted | endoctl::workflow::State::Troubleshooting
        )
    });
    let success = world_report.script_done
        && files.len() == n_files
        && files.iter().all(|f| f.reached_working_length)
        && final_state == endoctl::workflow::State::Idle
        && !halted
        && world_report.max_lateral_force_n <= S2_LATERAL_N
        && world_report.max_axial_torque_nmm <= S2_TORQUE_NMM;
    let fault = world_report.answer.as_ref().map(|a| {
        TwinFault::new(
            a,
            (
                world_report.robot_commands_at_answer,
                world_report.robot_commands_before_reset,
            ),
            world_report.motor_off_after_halt,
        )
    });
    Ok(TwinSummary {
        success,
        seed: options.seed,
        variant: config.controller.hybrid.variant.label().to_string(),
        files,
        working_length_mm,
        final_state: format!("{final_state:?}"),
        fault,
        loop_: TwinLoop::new(&report, rt),
        transport,
        max_lateral_force_n: world_report.max_lateral_force_n,
        max_axial_torque_mnm: world_report.max_axial_torque_nmm,
        holds: summary.holds,
        hold_episodes: summary.hold_episodes.clone(),
        transitions: summary.transitions.clone(),
        counters: TwinCounters {
            statuses_lost: lost,
            ..counters
        },
        wall_time_s: epoch.elapsed().as_secs_f64(),
        recording,
    })
}
