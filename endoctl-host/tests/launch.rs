//! `endoctl-host run`'s path end to end: a station file, the bring-up order against the Meca500
//! simulator (TCP) and the twin's Net F/T and board (UDP, pumped by a helper thread here), the
//! control thread, operator commands read as lines, and a clean stop.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;

use std::time::Duration;

use endoctl_host::launch::run_station_recorded;
use endoctl_host::record::RecordTo;

#[test]
fn the_station_runs_on_devices_takes_commands_and_stops() {
    let devices = common::Devices::start();
    let config = devices.config.clone();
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
    let (sim, board_stats) = devices.stop_pump();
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
