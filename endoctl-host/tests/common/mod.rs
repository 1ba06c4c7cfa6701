//! The devices the station tests run against, on loopback: the Meca500 protocol simulator (TCP)
//! and the twin's Net F/T and board servers (UDP), pumped by a helper thread with a still
//! handpiece in air and the strings at the nominal pose. Shared by `launch.rs` and
//! `monitor_run.rs` (`mod common;`).

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use endoctl::board::BoardStatus;
use endoctl::ft::Wrench;
use endoctl::host::meca500_sim::{SimConfig, SimHandle, Simulator};
use endoctl::host::sim::Q0;
use endoctl::ptm::Geometry;
use endoctl_host::config::StationConfig;
use endoctl_host::twin::board_server::{BoardServer, BoardServerStats};
use endoctl_host::twin::netft_server::NetFtServer;

/// The pump's bound: it stops by itself after this long even if the test never says so.
const PUMP_LIMIT: Duration = Duration::from_secs(60);

/// The running devices and the twin station file pointed at them.
pub struct Devices {
    /// The Meca500 simulator (kept alive for the test; its joints show the commands).
    pub sim: SimHandle,
    /// `StationConfig::twin()` with the three devices' addresses.
    pub config: StationConfig,
    stop: Arc<AtomicBool>,
    pump: JoinHandle<BoardServerStats>,
}

impl Devices {
    /// Starts the simulator and the two servers on loopback and the pump thread (every 1 ms:
    /// the handpiece's weight as a wrench, the nominal string lengths with a healthy status, and
    /// the station's motor commands received).
    pub fn start() -> Self {
        let loopback = SocketAddr::from(([127, 0, 0, 1], 0));
        let sim = Simulator::start(
            SimConfig::new(loopback).with_initial_joints_deg(Q0.map(f64::to_degrees)),
        )
        .unwrap();
        let mut netft = NetFtServer::bind(loopback).unwrap();
        let mut board = BoardServer::bind_loopback(2_000).unwrap();
        let config = StationConfig::twin().unwrap().with_device_addrs(
            sim.local_addr(),
            netft.local_addr().unwrap(),
            board.local_addr().unwrap(),
        );
        let stop = Arc::new(AtomicBool::new(false));
        let pump = {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let g = Geometry::<f64>::posterior();
                let lengths = g.string_lengths(&g.nominal_pose());
                let start = Instant::now();
                let weight = Wrench::new(
                    nalgebra::Vector3::new(0.15, -0.08, 0.30),
                    nalgebra::Vector3::zeros(),
                );
                while !stop.load(Ordering::Acquire) && start.elapsed() < PUMP_LIMIT {
                    let now_us = start.elapsed().as_micros() as u64;
                    netft.poll();
                    netft.publish(&weight, false);
                    board.recv_commands(now_us);
                    board
                        .send_sample(now_us, &lengths, BoardStatus::OK)
                        .unwrap();
                    std::thread::sleep(Duration::from_millis(1));
                }
                board.stats()
            })
        };
        Self {
            sim,
            config,
            stop,
            pump,
        }
    }

    /// Stops the pump and returns the board server's counts; the simulator stays up.
    pub fn stop_pump(self) -> (SimHandle, BoardServerStats) {
        self.stop.store(true, Ordering::Release);
        let stats = self.pump.join().unwrap();
        (self.sim, stats)
    }
}
