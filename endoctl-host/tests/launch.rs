//! `endoctl-host run`'s path end to end: a station file, the bring-up order against the Meca500
//! simulator (TCP) and the twin's Net F/T and board (UDP, pumped by a helper thread here), the
//! control thread, operator commands read as lines, and a clean stop.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use endoctl::board::BoardStatus;
use endoctl::ft::Wrench;
use endoctl::host::meca500_sim::{SimConfig, Simulator};
use endoctl::host::sim::Q0;
use endoctl::ptm::Geometry;
use endoctl_host::config::StationConfig;
use endoctl_host::launch::run_station_recorded;
use endoctl_host::record::RecordTo;
use endoctl_host::twin::board_server::BoardServer;
use endoctl_host::twin::netft_server::NetFtServer;

#[test]
fn the_station_runs_on_devices_takes_commands_and_stops() {
    let loopback = SocketAddr::from(([127, 0, 0, 1], 0));
    let sim =
        Simulator::start(SimConfig::new(loopback).with_initial_joints_deg(Q0.map(f64::to_degrees)))
            .unwrap();
    let mut netft = NetFtServer::bind(loopback).unwrap();
    let mut board = BoardServer::bind_loopback(2_000).unwrap();
    let config = StationConfig::twin().unwrap().with_device_addrs(
        sim.local_addr(),
        netft.local_addr().unwrap(),
        board.local_addr().unwrap(),
    );
    // The sensors: a still handpiece in air, the strings at the nominal pose (bounded loop).
    let stop = Arc::new(AtomicBool::new(false));
    let pump = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let g = Geometry::<f64>::posterior();
            let lengths = g.string_lengths(&g.nominal_pose());
            let start = std::time::Instant::now();
            let weight = Wrench::new(
                nalgebra::Vector3::new(0.15, -0.08, 0.30),
                nalgebra::Vector3::zeros(),
            );
            while !stop.load(Ordering::Acquire) && start.elapsed() < Duration::from_secs(60) {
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
    // The operator: an unknown line (refused), stop, reset, then quit; 0.3 s between lines.
    let lines = ["no such command", "stop", "reset", "quit"]
        .into_iter()
        .map(|l| {
            std::thread::sleep(Duration::from_millis(300));
            Ok(l.to_string())
        });
    // Recorded (`run --record`): the station file's text goes into the recording.
    let file = std::env::temp_dir().join(format!("endoctl-launch-{}.mcap", std::process::id()));
    let record = RecordTo::new(&file, endoctl_host::config::TWIN_TOML);
    let summary = run_station_recorded(&config, lines, Some(&record)).unwrap();
    stop.store(true, Ordering::Release);
    let board_stats = pump.join().unwrap();
    // The station streamed motor commands to the board all along, and the robot's velocity
    // commands reached the simulator.
    assert!(board_stats.commands > 100, "{board_stats:?}");
    assert!(sim.joints_deg().1 > 100);
    let steps: Vec<_> = summary
        .transitions
        .iter()
        .map(|t| (t.from, t.to, t.reason))
        .collect();
    use endoctl::workflow::{Reason, State};
    assert_eq!(
        steps,
        [
            (State::Idle, State::Halted, Reason::OperatorStop),
            (State::Halted, State::Idle, Reason::OperatorReset),
            (State::Idle, State::Halted, Reason::OperatorStop),
        ]
    );
    // The recording holds the operator's events and replays bit for bit.
    let rec = endoctl::host::record::read(&std::fs::read(&file).unwrap()).unwrap();
    std::fs::remove_file(&file).unwrap();
    let events: Vec<_> = rec.ticks.iter().filter_map(|t| t.inputs.event).collect();
    use endoctl::workflow::Event;
    assert_eq!(events, [Event::Stop, Event::Reset, Event::Stop]);
    let replayed = endoctl_host::replay::replay(&rec).unwrap();
    assert!(replayed.identical, "{replayed:?}");
    assert!(replayed.ticks > 300, "{replayed:?}");
}
