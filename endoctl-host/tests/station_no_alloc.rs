//! The station's tick allocates nothing with the real glue and drivers: the Meca500 driver over
//! TCP (against the protocol simulator), the Net F/T driver and the board's UDP link (against
//! the twin's Net F/T and board), the controller and the status queue. The simulators are
//! pumped between ticks, outside the count; the counter counts this thread only.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::net::SocketAddr;
use std::time::Duration as StdDuration;

use endoctl::board::BoardStatus;
use endoctl::ft::{AtiScaling, ForceUnit, NETFT_DEFAULT_COUNTS, TorqueUnit, Wrench};
use endoctl::host::drivers::meca500::DriverConfig;
use endoctl::host::drivers::netft_udp::NetFtUdp;
use endoctl::host::meca500_sim::{SimConfig, Simulator};
use endoctl::host::sim::{Q0, frames, handpiece_load};
use endoctl::ptm::Geometry;
use endoctl::time::Duration;
use endoctl::workflow::State;
use endoctl::{Controller, ControllerConfig, Instant};
use endoctl_host::board::{PtmSource, UdpBoard};
use endoctl_host::ft::FtSource;
use endoctl_host::operator::{Command, CommandChannel};
use endoctl_host::robot::{RobotLink, Supervisor, bring_up};
use endoctl_host::runtime::{Clock, MonotonicClock};
use endoctl_host::station::Station;
use endoctl_host::twin::board_server::BoardServer;
use endoctl_host::twin::netft_server::NetFtServer;

#[test]
fn a_tick_with_the_real_drivers_allocates_nothing() {
    let loopback = SocketAddr::from(([127, 0, 0, 1], 0));
    let sim =
        Simulator::start(SimConfig::new(loopback).with_initial_joints_deg(Q0.map(f64::to_degrees)))
            .unwrap();
    let driver = DriverConfig::default().with_monitoring_interval_s(0.001);
    let robot = bring_up(sim.local_addr(), driver).unwrap();
    let (_sup, port) = Supervisor::start(sim.local_addr(), driver).unwrap();
    let mut netft = NetFtServer::bind(loopback).unwrap();
    let mut board = BoardServer::bind_loopback(2_000).unwrap();
    let scaling = AtiScaling::<f64>::new(
        NETFT_DEFAULT_COUNTS,
        NETFT_DEFAULT_COUNTS,
        ForceUnit::Newton,
        TorqueUnit::NewtonMetre,
    )
    .unwrap();
    let ft = NetFtUdp::connect(netft.local_addr().unwrap(), scaling, StdDuration::ZERO).unwrap();
    let udp = UdpBoard::connect(board.local_addr().unwrap()).unwrap();
    let geometry = Geometry::<f64>::posterior();
    let lengths = geometry.string_lengths(&geometry.nominal_pose());
    let mut config = ControllerConfig::new(19.5, frames(), geometry, handpiece_load().unwrap());
    // The test thread pumps the simulators between ticks: allow it generous sample ages.
    config.max_age_strings = Duration::from_millis(50);
    config.max_age_wrench = Duration::from_millis(50);
    config.max_age_joints = Duration::from_millis(50);
    config.overrun_factor = 1_000;
    let controller = Controller::new(config).unwrap();
    let (commands, sender) = CommandChannel::new();
    let (mut station, mut statuses) = Station::new(
        controller,
        RobotLink::new(robot, port),
        FtSource::NetFt(ft).into_input(),
        udp,
        commands,
        64,
    )
    .unwrap();
    let clock = MonotonicClock::new();
    let pump = |netft: &mut NetFtServer, board: &mut BoardServer, now: Instant| {
        netft.poll();
        netft.publish(&Wrench::zero(), false);
        board.recv_commands(now.as_micros());
        board
            .send_sample(now.as_micros(), &lengths, BoardStatus::OK)
            .unwrap();
    };
    // Warm up outside the count: the first datagrams, the first feed.
    for _ in 0..200 {
        let now = clock.now();
        pump(&mut netft, &mut board, now);
        station.tick(now, 0);
        statuses.drain(|_| {});
        std::thread::sleep(StdDuration::from_millis(2));
    }
    assert_eq!(station.state(), State::Idle);
    let (mut count, mut bytes) = (0, 0);
    for k in 0..500 {
        let now = clock.now();
        pump(&mut netft, &mut board, now);
        if k == 400 {
            sender.send(Command::Stop).unwrap();
        }
        let info = allocation_counter::measure(|| {
            std::hint::black_box(station.tick(now, 0));
        });
        count += info.count_total;
        bytes += info.bytes_total;
        statuses.drain(|_| {});
        std::thread::sleep(StdDuration::from_millis(2));
    }
    assert_eq!(station.state(), State::Halted);
    let s = station.stats();
    assert_eq!(s.ticks, 700);
    assert!(
        station.robot().stats().feed_samples > 100,
        "{:?}",
        station.robot().stats()
    );
    assert!(
        station.ft().stats().valid > 100,
        "{:?}",
        station.ft().stats()
    );
    assert!(
        station.board().stats().samples > 100,
        "{:?}",
        station.board().stats()
    );
    assert_eq!((count, bytes), (0, 0));
}
