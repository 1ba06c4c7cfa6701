//! [`Station::tick`]: the control thread's whole work each period. It allocates nothing, waits
//! on nothing (every port is non-blocking, the status queue is `try_send`), and always commands
//! the robot and the handpiece with what the controller returned.
//!
//! # The operator's Reset after a robot fault (F10)
//! A Reset while the robot link is faulted goes to the robot first (its supervisor brings the
//! robot up again) and is held here; it reaches the controller on the first tick the link
//! reports no fault. Until then the controller stays Halted with `robot_fault` set.

use endoctl::host::record::TickRecord;
use endoctl::workflow::{Direction, Event, State};
use endoctl::{Controller, Inputs, Instant, Tick};

use super::ports::{BoardPort, RobotPort, WrenchPort};
use super::status::Status;
use crate::operator::{Command, CommandChannel};
use crate::runtime::queue::{QueueError, Receiver, Sender, bounded};

/// Counters of the station's tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct StationStats {
    /// Ticks run.
    pub ticks: u64,
    /// Statuses dropped because the queue was full (the control thread never waits).
    pub status_dropped: u64,
    /// Resets held until the robot link came back.
    pub resets_held: u32,
    /// Tick records dropped because the record queue was full (the control thread never waits).
    pub record_dropped: u64,
}

/// The station: the controller and its devices.
#[derive(Debug)]
pub struct Station<R, F, B> {
    controller: Controller<f64>,
    robot: R,
    ft: F,
    board: B,
    commands: CommandChannel,
    status: Sender<Status>,
    record: Option<Sender<TickRecord>>,
    reset_held: bool,
    audit_seen: u32,
    stats: StationStats,
}

impl<R: RobotPort, F: WrenchPort, B: BoardPort> Station<R, F, B> {
    /// A station around a built controller and its devices; returns it and the receiving end
    /// of its status queue (`status_capacity` ≥ 1 records, preallocated; when full, records
    /// are dropped and counted; 0 is refused). More in `tests/station_tick.rs`; [`crate::launch`]
    /// builds one on real devices.
    ///
    /// ```
    /// use endoctl::{Controller, Instant, Sample, WrenchSample, ft::Wrench, workflow::{Handpiece, State}};
    /// use endoctl_host::{operator::{Command, CommandChannel}, robot::RobotInput, station::*};
    /// struct Robot; struct Ft; struct Board;
    /// impl RobotPort for Robot {
    ///     fn poll(&mut self, now: Instant) -> RobotInput {
    ///         RobotInput { joints: Some(Sample { value: endoctl::preset::q0(), at: now }), robot_fault: false }
    ///     }
    ///     fn command(&mut self, _: Instant, _: &[f64; 6]) {}
    ///     fn reset(&mut self) -> bool { true }
    /// }
    /// impl WrenchPort for Ft {
    ///     fn read(&mut self, at: Instant) -> Option<WrenchSample<f64>> {
    ///         Some(WrenchSample { raw: Wrench::zero(), at, saturated: false, fault: false })
    ///     }
    /// }
    /// impl BoardPort for Board {
    ///     fn strings(&mut self, _: Instant) -> Option<Sample<[f64; 6]>> { None }
    ///     fn estop(&self) -> bool { false }
    ///     fn handpiece(&mut self, _: Instant, _: &Handpiece<f64>) {}
    /// }
    /// let controller = Controller::new(endoctl::preset::config())?;
    /// let (commands, operator) = CommandChannel::new();
    /// let (mut station, _statuses) = Station::new(controller, Robot, Ft, Board, commands, 64)?;
    /// station.tick(Instant::from_micros(2_000), 0);
    /// operator.send(Command::Stop)?;
    /// assert_eq!(station.tick(Instant::from_micros(4_000), 0).state, State::Halted);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(
        controller: Controller<f64>,
        robot: R,
        ft: F,
        board: B,
        commands: CommandChannel,
        status_capacity: usize,
    ) -> Result<(Self, Receiver<Status>), QueueError> {
        let (status, rx) = bounded(status_capacity)?;
        let audit_seen = controller.workflow().transition_count();
        Ok((
            Self {
                controller,
                robot,
                ft,
                board,
                commands,
                status,
                record: None,
                reset_held: false,
                audit_seen,
                stats: StationStats::default(),
            },
            rx,
        ))
    }

    /// The same station, handing every tick's [`TickRecord`] to `record` (module docs). The
    /// queue is preallocated by its maker; pushing allocates nothing and never waits.
    ///
    /// ```
    /// # use endoctl::{Controller, Instant, Sample, WrenchSample, ft::Wrench, workflow::Handpiece};
    /// # use endoctl_host::{operator::CommandChannel, robot::RobotInput, station::*};
    /// # struct Robot; struct Ft; struct Board;
    /// # impl RobotPort for Robot {
    /// #     fn poll(&mut self, now: Instant) -> RobotInput { RobotInput { joints: Some(Sample { value: endoctl::preset::q0(), at: now }), robot_fault: false } }
    /// #     fn command(&mut self, _: Instant, _: &[f64; 6]) {}
    /// #     fn reset(&mut self) -> bool { true }
    /// # }
    /// # impl WrenchPort for Ft { fn read(&mut self, at: Instant) -> Option<WrenchSample<f64>> { Some(WrenchSample { raw: Wrench::zero(), at, saturated: false, fault: false }) } }
    /// # impl BoardPort for Board {
    /// #     fn strings(&mut self, _: Instant) -> Option<Sample<[f64; 6]>> { None }
    /// #     fn estop(&self) -> bool { false }
    /// #     fn handpiece(&mut self, _: Instant, _: &Handpiece<f64>) {}
    /// # }
    /// let (commands, _operator) = CommandChannel::new();
    /// let (station, _statuses) = Station::new(Controller::new(endoctl::preset::config())?, Robot, Ft, Board, commands, 8)?;
    /// let (tx, mut rx) = endoctl_host::runtime::queue::bounded(1)?;
    /// let mut station = station.with_recorder(tx);
    /// station.tick(Instant::from_micros(2_000), 0);
    /// station.tick(Instant::from_micros(4_000), 0);
    /// assert_eq!(rx.pop().map(|r| r.t_us), Some(2_000));
    /// assert_eq!(station.stats().record_dropped, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_recorder(self, record: Sender<TickRecord>) -> Self {
        Self {
            record: Some(record),
            ..self
        }
    }

    /// One tick at `now` (µs on the controller's clock), `lateness_us` after its deadline.
    pub fn tick(&mut self, now: Instant, lateness_us: u64) -> Tick<f64> {
        let command = self.commands.next();
        let robot = self.robot.poll(now);
        let mut event = None;
        let mut sent = None;
        match command {
            Some(Command::Reset) => {
                if self.robot.reset() {
                    event = Some(Event::Reset);
                    sent = command;
                } else {
                    self.reset_held = true;
                    self.stats.resets_held += 1;
                }
            }
            Some(c) => {
                event = Some(c.event());
                sent = command;
            }
            None => {}
        }
        if event.is_none() && self.reset_held && !robot.robot_fault {
            self.reset_held = false;
            event = Some(Event::Reset);
            sent = Some(Command::Reset);
        }
        let inputs = Inputs {
            strings: self.board.strings(now),
            wrench: self.ft.read(now),
            joints: robot.joints,
            robot_fault: robot.robot_fault,
            event,
            estop: self.board.estop(),
        };
        let tick = self.controller.step(now, &inputs);
        let strokes_mm = self.strokes(inputs.strings.map(|s| s.value));
        self.robot.command(now, &tick.joint_velocities_rad_s);
        self.board.handpiece(now, &tick.handpiece);
        self.stats.ticks += 1;
        let reason = self.new_reason();
        if let Some(q) = self.record.as_mut() {
            let r =
                TickRecord::new(now.as_micros(), lateness_us, inputs, tick).with_transition(reason);
            if q.try_push(r).is_err() {
                self.stats.record_dropped += 1;
            }
        }
        let t = &tick.telemetry;
        let status = Status {
            tick: self.stats.ticks - 1,
            t_us: now.as_micros(),
            lateness_us,
            state: tick.state,
            reason,
            faults: tick.faults,
            depth_mm: t.depth_mm,
            alignment_mm: t.alignment_error_mm,
            setpoint_z_n: t.force_setpoint.force.z,
            force_z_n: t.wrench.force.z,
            lateral_force_n: t.wrench.lateral_force(),
            torque_z_nmm: t.wrench.torque.z,
            patient_speed_mm_s: t.patient_speed_mm_s,
            rpm: match (tick.handpiece.enabled, tick.handpiece.direction) {
                (false, _) => 0.0,
                (true, Direction::Forward) => tick.handpiece.rpm,
                (true, Direction::Reverse) => -tick.handpiece.rpm,
            },
            hold: t.hold,
            robot_fault: robot.robot_fault,
            command: sent,
            strokes_mm,
        };
        if self.status.try_push(status).is_err() {
            self.stats.status_dropped += 1;
        }
        tick
    }

    /// The strings' strokes (see [`Status::strokes_mm`]).
    fn strokes(&self, lengths: Option<[f64; 6]>) -> [f64; 6] {
        let Some(mut lengths) = lengths else {
            return [f64::NAN; 6];
        };
        if let Some(registered) = self.controller.tracker().registered_lengths() {
            for (l, r) in lengths.iter_mut().zip(registered) {
                *l -= r;
            }
        }
        lengths
    }

    fn new_reason(&mut self) -> Option<endoctl::workflow::Reason> {
        let wf = self.controller.workflow();
        let count = wf.transition_count();
        if count == self.audit_seen {
            return None;
        }
        self.audit_seen = count;
        wf.audit().last().map(|t| t.reason)
    }

    /// The workflow state.
    pub fn state(&self) -> State {
        self.controller.state()
    }

    /// The controller.
    pub fn controller(&self) -> &Controller<f64> {
        &self.controller
    }

    /// The counters.
    pub fn stats(&self) -> StationStats {
        self.stats
    }

    /// The robot port.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The F/T port.
    pub fn ft(&self) -> &F {
        &self.ft
    }

    /// The board port.
    pub fn board(&self) -> &B {
        &self.board
    }

    /// The three ports at once, mutable.
    pub fn ports_mut(&mut self) -> (&mut R, &mut F, &mut B) {
        (&mut self.robot, &mut self.ft, &mut self.board)
    }

    /// The robot port, mutable (tests and the twin's fault hooks).
    pub fn robot_mut(&mut self) -> &mut R {
        &mut self.robot
    }

    /// The board port, mutable.
    pub fn board_mut(&mut self) -> &mut B {
        &mut self.board
    }
}
