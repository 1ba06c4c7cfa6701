//! The Meca500 driver against the protocol simulator on loopback (std only): normal flow and
//! each F10 fault (docs/faults.md). Every test starts its own simulator on a free port.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::needless_range_loop
)]

use std::io::Read;
use std::net::TcpStream;
use std::thread;
use std::time::{Duration, Instant};

use endoctl::host::drivers::meca500::{DriverConfig, DriverError, Homed, LinkState, Meca500};
use endoctl::host::meca500_sim::{Injection, SimConfig, SimError, SimHandle, Simulator};
use endoctl::meca500::protocol::Command;

const TICK: Duration = Duration::from_millis(10);
const VEL_TIMEOUT_S: f64 = 0.05;

fn sim() -> SimHandle {
    let config = SimConfig::new("127.0.0.1:0".parse().unwrap())
        .with_max_runtime(Duration::from_secs(30))
        .with_log(std::env::var_os("MECA500_SIM_LOG").is_some());
    Simulator::start(config).unwrap()
}

fn config() -> DriverConfig {
    DriverConfig::default()
        .with_reply_timeout(Duration::from_secs(2))
        .with_feed_timeout(Duration::from_millis(150))
        .with_vel_timeout_s(VEL_TIMEOUT_S)
        .with_monitoring_interval_s(0.005)
}

fn homed(sim: &SimHandle) -> Meca500<Homed> {
    Meca500::connect(sim.local_addr(), config())
        .unwrap()
        .activate()
        .unwrap()
        .home()
        .unwrap()
}

/// Streams `w` every tick until the driver reports a fault (at most `max_ticks`).
fn stream_until_fault(robot: &mut Meca500<Homed>, w: &[f64; 6], max_ticks: u32) -> DriverError {
    for _ in 0..max_ticks {
        if let Err(e) = robot.move_joints_vel(w) {
            return e;
        }
        thread::sleep(TICK);
    }
    panic!("no fault within {max_ticks} ticks");
}

fn stream(robot: &mut Meca500<Homed>, w: &[f64; 6], ticks: u32) {
    for _ in 0..ticks {
        robot.move_joints_vel(w).unwrap();
        thread::sleep(TICK);
    }
}

/// A hang guard, not a timing check: how long [`wait_still`] waits for the robot to stop at
/// all (100 times the velocity timeout). When the robot stops is the model's business and is
/// checked on the robot's own clock (`RobotModel::step`'s tests); these tests check that it
/// stops, and that the driver set the timeout it stops by.
const STILL_GUARD: Duration = Duration::from_secs(5);

/// Waits until the simulated robot stands still (bounded by [`STILL_GUARD`]).
fn wait_still(sim: &SimHandle) {
    let start = Instant::now();
    while sim.robot().is_moving() {
        assert!(
            start.elapsed() < STILL_GUARD,
            "the robot still moves after {STILL_GUARD:?}"
        );
        thread::sleep(Duration::from_millis(1));
    }
}

/// The latched fault stays: more ticks return it and send nothing.
fn assert_latched(robot: &mut Meca500<Homed>, expected: DriverError) {
    for _ in 0..3 {
        assert_eq!(robot.move_joints_vel(&[5.0; 6]), Err(expected));
    }
    assert_eq!(robot.fault(), Some(expected));
    assert!(robot.is_faulted());
    assert_eq!(robot.state(), LinkState::Faulted(expected));
}

#[test]
fn normal_flow_streams_and_stops_by_itself() {
    let sim = sim();
    let mut robot = homed(&sim);
    assert_eq!(robot.state(), LinkState::Homed);
    let status = robot.read_status().unwrap();
    assert!(status.activated && status.homed && !status.error);
    let q0 = robot.read_joints().unwrap();

    let w = [10.0, -5.0, 8.0, 20.0, -15.0, 30.0];
    let mut last_t = 0;
    for _ in 0..40 {
        robot.move_joints_vel(&w).unwrap();
        if let Some(j) = robot.joints() {
            assert!(j.t_us >= last_t, "feed timestamps are non-decreasing");
            last_t = j.t_us;
        }
        thread::sleep(TICK);
    }
    // Stop streaming: the robot's velocity timeout, which the driver set, stops it.
    assert_eq!(sim.robot().vel_timeout_s(), VEL_TIMEOUT_S);
    wait_still(&sim);
    let q1 = robot.read_joints().unwrap();
    assert!(q1.t_us > q0.t_us);
    // Every joint followed the same commands for the same robot time, so each moved in its
    // commanded direction by the same multiple of its commanded speed (to the acceleration
    // ramps, a few ms each): the host's scheduling changes that multiple, not the ratios.
    let follow_s = (q1.q_deg[0] - q0.q_deg[0]) / w[0];
    assert!(follow_s > 0.0, "joint 0 moved against its command");
    for i in 0..6 {
        let moved = q1.q_deg[i] - q0.q_deg[i];
        assert!(
            moved.signum() == w[i].signum() && (moved / w[i] / follow_s - 1.0).abs() < 0.05,
            "joint {i}: moved {moved} deg for {} deg/s; joint 0 followed for {follow_s} s",
            w[i]
        );
    }
    // The cyclic feed agrees.
    robot.poll().unwrap();
    let feed = robot.joints().unwrap();
    for i in 0..6 {
        assert!((feed.q_deg[i] - q1.q_deg[i]).abs() < 1e-6);
    }
    robot.wait_checkpoint(42).unwrap();
    let mut robot = robot.deactivate().unwrap();
    assert!(!robot.read_status().unwrap().activated);
}

#[test]
fn second_client_gets_3001() {
    // F10
    let sim = sim();
    let _first = Meca500::connect(sim.local_addr(), config()).unwrap();
    assert_eq!(
        Meca500::connect(sim.local_addr(), config()).unwrap_err(),
        DriverError::InUse
    );
    // On the wire: the [3001] frame, then the robot closes the connection.
    let mut raw = TcpStream::connect(sim.local_addr()).unwrap();
    raw.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut bytes = Vec::new();
    raw.read_to_end(&mut bytes).unwrap();
    assert!(bytes.starts_with(b"[3001]["), "{bytes:?}");
    assert_eq!(sim.rejected(), 2);
    assert_eq!(sim.sessions(), 1);
}

#[test]
fn motion_before_activation_or_homing_is_refused() {
    // F10
    let sim = sim();
    let mut robot = Meca500::connect(sim.local_addr(), config()).unwrap();
    robot
        .send_command(&Command::MoveJointsVel([10.0; 6]))
        .unwrap();
    assert_eq!(robot.sync(), Err(DriverError::Refused { code: 1005 }));
    assert_eq!(robot.fault(), Some(DriverError::Refused { code: 1005 }));
    // A fault latches: nothing is sent any more.
    assert_eq!(
        robot.send_command(&Command::ActivateRobot),
        Err(DriverError::Refused { code: 1005 })
    );

    let robot = robot.reconnect().unwrap().activate().unwrap();
    let mut robot = robot;
    robot
        .send_command(&Command::MoveJointsVel([10.0; 6]))
        .unwrap();
    assert_eq!(robot.sync(), Err(DriverError::Refused { code: 1006 }));
    assert_eq!(sim.robot().joints_deg(), [0.0; 6]);
}

#[test]
fn motion_error_halts_and_never_resumes() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 5);
    sim.inject(Injection::MotionError);
    let e = stream_until_fault(&mut robot, &[10.0; 6], 20);
    assert_eq!(e, DriverError::MotionError);
    assert_latched(&mut robot, e);
    wait_still(&sim);

    // Reconnect starts from Connected; the robot is still in error until an explicit reset.
    let mut robot = robot.reconnect().unwrap();
    assert!(robot.status().unwrap().error);
    let q = sim.robot().joints_deg();
    robot.reset_error().unwrap();
    let mut robot = robot.activate().unwrap().home().unwrap();
    thread::sleep(Duration::from_millis(100));
    robot.poll().unwrap();
    assert_eq!(sim.robot().joints_deg(), q, "nothing moved by itself");
    stream(&mut robot, &[-10.0; 6], 3);
}

#[test]
fn estop_halts() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 5);
    sim.inject(Injection::EStop);
    let e = stream_until_fault(&mut robot, &[10.0; 6], 20);
    assert_eq!(e, DriverError::EStop);
    assert_eq!(e.robot_code(), Some(3070));
    assert_latched(&mut robot, e);
    assert!(!sim.robot().is_moving());
    assert!(!sim.robot().status().activated);
}

#[test]
fn safe_stop_halts() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 3);
    sim.inject(Injection::SafeStop(3081));
    let e = stream_until_fault(&mut robot, &[10.0; 6], 20);
    assert_eq!(e, DriverError::SafeStop { code: 3081 });
    assert_latched(&mut robot, e);
    wait_still(&sim);
}

#[test]
fn dropped_connection_halts_and_reconnect_does_not_resume() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 5);
    sim.inject(Injection::DropConnection);
    let e = stream_until_fault(&mut robot, &[10.0; 6], 20);
    assert!(
        matches!(e, DriverError::Closed | DriverError::Io { .. }),
        "{e:?}"
    );
    assert_latched(&mut robot, e);
    wait_still(&sim);
    assert!(sim.robot().status().paused, "safety stop on disconnect");

    // Reconnect starts from Connected, nothing moves by itself, and the paused robot cannot be
    // brought up again until the operator resumes it.
    let robot = robot.reconnect().unwrap();
    let q = sim.robot().joints_deg();
    thread::sleep(Duration::from_millis(100));
    assert_eq!(sim.robot().joints_deg(), q);
    assert!(!sim.robot().is_moving());
    assert_eq!(robot.activate().unwrap_err(), DriverError::Paused);

    let mut robot = Meca500::connect(sim.local_addr(), config()).unwrap();
    robot.resume_motion().unwrap();
    let mut robot = robot.activate().unwrap().home().unwrap();
    assert_eq!(sim.robot().joints_deg(), q);
    stream(&mut robot, &[-10.0; 6], 5);
    assert!(sim.robot().joints_deg()[0] < q[0]);
}

#[test]
fn stalled_replies_time_out() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 3);
    // The stall outlasts the 50 ticks below many times over: a fault within them is the
    // driver's feed timeout, never the stall's end.
    sim.inject(Injection::Stall(Duration::from_secs(5)));
    let e = stream_until_fault(&mut robot, &[10.0; 6], 50);
    match e {
        DriverError::Timeout { waited_ms } => assert!(waited_ms >= 150, "{e:?}"),
        _ => panic!("{e:?}"),
    }
    assert_latched(&mut robot, e);
    // The robot stopped by itself (velocity timeout) while the host stopped streaming.
    wait_still(&sim);

    // A synchronous read during a stall times out as well.
    let sim2 = self::sim();
    let mut robot = Meca500::connect(
        sim2.local_addr(),
        config().with_reply_timeout(Duration::from_millis(100)),
    )
    .unwrap();
    sim2.inject(Injection::Stall(Duration::from_secs(5)));
    thread::sleep(Duration::from_millis(5));
    assert_eq!(
        robot.read_joints(),
        Err(DriverError::Timeout { waited_ms: 100 })
    );
}

#[test]
fn garbage_is_a_malformed_frame() {
    // F10
    let sim = sim();
    let mut robot = homed(&sim);
    stream(&mut robot, &[10.0; 6], 3);
    sim.inject(Injection::Garbage);
    let e = stream_until_fault(&mut robot, &[10.0; 6], 20);
    assert!(matches!(e, DriverError::Malformed { .. }), "{e:?}");
    assert_latched(&mut robot, e);
    wait_still(&sim);
}

#[test]
fn non_finite_velocity_is_refused_before_the_wire() {
    // F10 (and F2: a non-finite value never reaches a command)
    let sim = sim();
    let mut robot = homed(&sim);
    let e = robot
        .move_joints_vel(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0])
        .unwrap_err();
    assert!(matches!(e, DriverError::Encode { .. }), "{e:?}");
    assert_latched(&mut robot, e);
    assert!(!sim.robot().is_moving());
}

#[test]
fn simulator_refuses_non_loopback_binds() {
    let config = SimConfig::new("0.0.0.0:0".parse().unwrap());
    assert_eq!(Simulator::start(config).unwrap_err(), SimError::NonLoopback);
}

#[test]
fn speed_and_joint_limits_in_the_server() {
    let sim = sim();
    let mut robot = homed(&sim);
    robot.set_vel_timeout(1.0).unwrap();
    // J1 at 10 x its speed limit: clamped to 150 deg/s.
    stream(&mut robot, &[1500.0, 0.0, 0.0, 0.0, 0.0, 0.0], 3);
    let v = sim.robot().joint_velocities_deg_s();
    assert!(v[0] > 0.0 && v[0] <= 150.0 + 1e-9, "{v:?}");
    robot.move_joints_vel(&[0.0; 6]).unwrap();
    wait_still(&sim);
}

#[test]
fn feed_on_the_control_port_has_every_code_with_exact_fields() {
    use endoctl::meca500::protocol::{Message, MessageParser, Payload};
    use std::io::Write;
    let sim = Simulator::start(
        SimConfig::new("127.0.0.1:0".parse().unwrap())
            .with_max_runtime(Duration::from_secs(10))
            .with_initial_joints_deg([10.0, 0.0, 15.0, 0.0, -20.0, -50.0]),
    )
    .unwrap();
    let mut raw = TcpStream::connect(sim.local_addr()).unwrap();
    raw.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    raw.write_all(b"\0-SetCtrlPortMonitoring(1)\0SetMonitoringInterval(0.002)\0SetRealTimeMonitoring(2210,2211)\0")
        .unwrap();
    let mut parser: MessageParser = MessageParser::new();
    let mut msgs: Vec<Message> = Vec::new();
    let mut buf = [0u8; 4096];
    // Read until every expected code and 20 monitoring cycles arrived; the 5 s bound is a hang
    // guard (at the 2 ms interval that takes about 40 ms), not a rate check.
    let expected_codes = [2096, 2007, 2117, 2200, 2201, 2210, 2211, 2230];
    let complete = |msgs: &[Message]| {
        expected_codes
            .iter()
            .all(|c| msgs.iter().any(|m| m.code == *c))
            && msgs.iter().filter(|m| m.code == 2230).count() >= 20
    };
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(5) && !complete(&msgs) {
        if let Ok(n) = raw.read(&mut buf) {
            parser.push(&buf[..n], |m| msgs.push(m.expect("every frame parses")));
        }
    }
    assert_eq!(
        msgs[0],
        Message::text(3000, "Connected to Meca500 R3 v9.3.0").unwrap()
    );
    for code in expected_codes {
        assert!(msgs.iter().any(|m| m.code == code), "no [{code}]");
    }
    let mut last = 0;
    for m in &msgs {
        match &m.payload {
            Payload::TimedJoints { t_us, .. }
            | Payload::TimedPose { t_us, .. }
            | Payload::Timestamp(t_us) => {
                assert!(*t_us >= last, "timestamps are non-decreasing");
                last = *t_us;
            }
            _ => {}
        }
        if let (2201, Payload::TimedPose { pose, .. }) = (m.code, &m.payload) {
            // docs/meca500.md reference pair for q = (10, 0, 15, 0, -20, -50).
            let expected = [192.51, 33.945, 281.748, -63.26, 78.831, 13.697];
            for (a, b) in pose.iter().zip(expected) {
                assert!((a - b).abs() < 0.01, "{pose:?}");
            }
        }
    }
    let cycles = msgs.iter().filter(|m| m.code == 2230).count();
    assert!(cycles >= 20, "{cycles} monitoring cycles");
}

#[test]
fn simulator_answers_bad_commands_with_their_codes() {
    use endoctl::meca500::protocol::{MessageParser, Payload};
    use std::io::Write;
    let sim = sim();
    let mut raw = TcpStream::connect(sim.local_addr()).unwrap();
    raw.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let long = format!("MoveJointsVel({})\0", "1,".repeat(400));
    let mut bytes = b"FlyToTheMoon(1)\0Home(\0MoveJointsVel(1,2)\0".to_vec();
    bytes.extend_from_slice(long.as_bytes());
    bytes.extend_from_slice(b"SyncCmdQueue(9)\0");
    raw.write_all(&bytes).unwrap();
    let mut parser: MessageParser = MessageParser::new();
    let mut codes = Vec::new();
    let mut buf = [0u8; 4096];
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2) && !codes.contains(&2097) {
        if let Ok(n) = raw.read(&mut buf) {
            parser.push(&buf[..n], |m| {
                let m = m.unwrap();
                if m.code == 2097 {
                    assert_eq!(m.payload, Payload::Id(9));
                }
                codes.push(m.code);
            });
        }
    }
    // Unknown command, syntax error, argument count, too long; then the sync reply in order.
    assert_eq!(codes, vec![3000, 1001, 1002, 1003, 3003, 2097]);
}

#[test]
fn connect_to_a_silent_or_foreign_peer_fails_typed() {
    // F10
    use std::io::Write;
    use std::net::TcpListener;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let peer = thread::spawn(move || {
        // First client: accepted, never greeted. Second: greeted with something else.
        let (silent, _) = listener.accept().unwrap();
        let (mut foreign, _) = listener.accept().unwrap();
        foreign.write_all(b"[2007][0,0,0,0,0,1,1]\0").unwrap();
        thread::sleep(Duration::from_millis(300));
        drop((silent, foreign));
    });
    let cfg = config().with_reply_timeout(Duration::from_millis(100));
    assert_eq!(
        Meca500::connect(addr, cfg).unwrap_err(),
        DriverError::Timeout { waited_ms: 100 }
    );
    assert_eq!(
        Meca500::connect(addr, cfg).unwrap_err(),
        DriverError::BadWelcome { code: 2007 }
    );
    peer.join().unwrap();
}

#[test]
fn a_robot_that_stops_reading_never_blocks_the_tick() {
    // F10 (issue: a tick's write has a budget): the simulator stops reading; the host streams
    // without pausing until the socket's buffers are full. The write that no longer fits ends
    // in `WriteStalled` with the 1 ms budget, not in the 10 s reply timeout the bring-up uses
    // (before the budget, that write waited the reply timeout and then reported `Timeout`).
    let sim = sim();
    let cfg = config()
        .with_reply_timeout(Duration::from_secs(10))
        // The feed goes silent too: keep that check out of the way of the write budget.
        .with_feed_timeout(Duration::from_secs(20));
    let mut robot = Meca500::connect(sim.local_addr(), cfg)
        .unwrap()
        .activate()
        .unwrap()
        .home()
        .unwrap();
    sim.inject(Injection::Stall(Duration::from_secs(20)));
    // Bounded: loopback buffers hold a few MB; a 60-byte frame per call fills them long
    // before this count.
    let mut error = None;
    for _ in 0..2_000_000 {
        if let Err(e) = robot.move_joints_vel(&[1.0; 6]) {
            error = Some(e);
            break;
        }
    }
    let e = error.expect("the buffers never filled");
    match e {
        DriverError::WriteStalled {
            budget_us,
            written,
            len,
        } => {
            assert_eq!(budget_us, 1_000);
            assert!(written < len, "{written} of {len}");
        }
        other => panic!("expected WriteStalled, got {other:?}"),
    }
    // Latched: nothing more is written.
    assert_latched(&mut robot, e);
    drop(robot);
    sim.shutdown();
}

#[test]
fn the_tick_budget_is_validated() {
    // F14
    use endoctl::host::drivers::meca500::MAX_TICK_BUDGET;
    let sim = sim();
    for budget in [Duration::ZERO, MAX_TICK_BUDGET + Duration::from_micros(1)] {
        assert_eq!(
            Meca500::connect(sim.local_addr(), config().with_tick_budget(budget)).unwrap_err(),
            DriverError::InvalidConfig,
            "{budget:?}"
        );
    }
    assert!(Meca500::connect(sim.local_addr(), config().with_tick_budget(MAX_TICK_BUDGET)).is_ok());
}
