//! The station's tick against fake devices: the glue from device data and faults to `Inputs`,
//! the operator's commands, and the non-blocking status queue.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use endoctl::host::sim::{Q0, frames, handpiece_load};
use endoctl::meca500::DOF;
use endoctl::ptm::{Geometry, STRINGS};
use endoctl::workflow::{Handpiece, State};
use endoctl::{Controller, ControllerConfig, Fault, Instant, Sample, WrenchSample};
use endoctl_host::operator::{Command, CommandChannel};
use endoctl_host::robot::RobotInput;
use endoctl_host::station::{BoardPort, RobotPort, Station, WrenchPort};

#[derive(Debug, Default)]
struct FakeRobot {
    fault: bool,
    sent: Vec<[f64; DOF]>,
    resets: u32,
}

impl RobotPort for FakeRobot {
    fn poll(&mut self, now: Instant) -> RobotInput {
        RobotInput {
            joints: Some(Sample { value: Q0, at: now }),
            robot_fault: self.fault,
        }
    }
    fn command(&mut self, _now: Instant, qd: &[f64; DOF]) {
        if !self.fault {
            self.sent.push(*qd);
        }
    }
    fn reset(&mut self) -> bool {
        self.resets += 1;
        !self.fault
    }
}

#[derive(Debug, Default)]
struct FakeFt;

impl WrenchPort for FakeFt {
    fn read(&mut self, now: Instant) -> Option<WrenchSample<f64>> {
        Some(WrenchSample {
            raw: endoctl::ft::Wrench::zero(),
            at: now,
            saturated: false,
            fault: false,
        })
    }
}

#[derive(Debug)]
struct FakeBoard {
    lengths: [f64; STRINGS],
    handpiece: Vec<Handpiece<f64>>,
    estop: bool,
}

impl BoardPort for FakeBoard {
    fn strings(&mut self, now: Instant) -> Option<Sample<[f64; STRINGS]>> {
        Some(Sample {
            value: self.lengths,
            at: now,
        })
    }
    fn estop(&self) -> bool {
        self.estop
    }
    fn handpiece(&mut self, _now: Instant, command: &Handpiece<f64>) {
        self.handpiece.push(*command);
    }
}

type TestStation = Station<FakeRobot, FakeFt, FakeBoard>;

fn station(
    capacity: usize,
) -> (
    TestStation,
    endoctl_host::runtime::queue::Receiver<endoctl_host::station::Status>,
    endoctl_host::operator::CommandSender,
) {
    let geometry = Geometry::<f64>::posterior();
    let lengths = geometry.string_lengths(&geometry.nominal_pose());
    let config = ControllerConfig::new(19.5, frames(), geometry, handpiece_load().unwrap());
    let controller = Controller::new(config).unwrap();
    let (commands, sender) = CommandChannel::new();
    let board = FakeBoard {
        lengths,
        handpiece: Vec::new(),
        estop: false,
    };
    let (s, rx) = Station::new(
        controller,
        FakeRobot::default(),
        FakeFt,
        board,
        commands,
        capacity,
    )
    .unwrap();
    (s, rx, sender)
}

fn at(k: u64) -> Instant {
    Instant::from_micros(2_000 * k)
}

#[test]
fn f10_a_robot_fault_halts_at_once_and_a_reset_waits_for_the_link() {
    let (mut s, _rx, tx) = station(4096);
    for k in 0..10 {
        s.tick(at(k), 0);
    }
    assert_eq!(s.state(), State::Idle);
    s_robot(&mut s).fault = true;
    let t = s.tick(at(10), 0);
    assert_eq!(t.state, State::Halted);
    assert!(t.faults.contains(Fault::F10));
    assert_eq!(t.joint_velocities_rad_s, [0.0; DOF]);
    assert!(!t.handpiece.enabled);
    // A Reset while the link is down is held, not given to the controller.
    tx.send(Command::Reset).unwrap();
    for k in 11..20 {
        assert_eq!(s.tick(at(k), 0).state, State::Halted);
    }
    assert_eq!(s.stats().resets_held, 1);
    // The link comes back: the held Reset goes through on the next tick.
    s_robot(&mut s).fault = false;
    let t = s.tick(at(20), 0);
    assert_eq!(t.state, State::Idle, "{:?}", t.faults);
}

fn s_robot(s: &mut TestStation) -> &mut FakeRobot {
    s.robot_mut()
}

#[test]
fn stop_is_taken_even_behind_a_full_queue() {
    let (mut s, _rx, tx) = station(4096);
    for _ in 0..endoctl_host::operator::CAPACITY {
        tx.send(Command::PtmConnected).unwrap();
    }
    tx.send(Command::Stop).unwrap();
    let t = s.tick(at(0), 0);
    assert_eq!(t.state, State::Halted);
}

#[test]
fn the_estop_of_the_board_halts() {
    let (mut s, _rx, _tx) = station(16);
    s.tick(at(0), 0);
    s.board_mut().estop = true;
    let t = s.tick(at(1), 0);
    assert_eq!(t.state, State::Halted);
    assert!(!s.board().handpiece.last().unwrap().enabled);
}

#[test]
fn a_full_status_queue_drops_and_counts_without_blocking() {
    let (mut s, mut rx, _tx) = station(8);
    for k in 0..20 {
        s.tick(at(k), 0);
    }
    assert_eq!(s.stats().status_dropped, 12);
    let mut got = Vec::new();
    rx.drain(|st| got.push(st.tick));
    assert_eq!(got, (0..8).collect::<Vec<_>>());
}

#[test]
fn the_status_carries_the_command_and_the_reason_of_a_change() {
    let (mut s, mut rx, tx) = station(64);
    s.tick(at(0), 0);
    tx.send(Command::Stop).unwrap();
    s.tick(at(1), 0);
    let mut st = Vec::new();
    rx.drain(|x| st.push(x));
    assert_eq!(st[1].command, Some(Command::Stop));
    assert_eq!(st[1].state, State::Halted);
    assert!(st[1].reason.is_some());
    assert_eq!(st[0].reason, None);
}
