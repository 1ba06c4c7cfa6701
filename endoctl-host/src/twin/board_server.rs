//! The simulated PTM acquisition board: the firmware's duties (docs/io-board.md) on a loopback
//! UDP socket. It learns the host's address from the first valid command, streams one sample per
//! call to [`BoardServer::send_sample`] there, and turns the motor off when no valid command has
//! arrived for [`WATCHDOG_PERIODS`] control periods. Time is passed in (µs on the twin's clock).
//!
//! The decisions sit in the I/O-free [`BoardModel`]; [`BoardServer`] only moves its bytes.

use std::io;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};

use endoctl::board::{
    BoardCommand, BoardError, BoardSample, BoardStatus, COMMAND_LEN, WATCHDOG_PERIODS,
};
use endoctl::ft::SampleSequence;
use endoctl::workflow::Direction;

use crate::board::BoardLinkError;

/// What the board drives the handpiece motor with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MotorState {
    /// Whether the motor runs.
    pub enabled: bool,
    /// Speed, rpm (0 when off).
    pub rpm: u32,
    /// Rotation direction (Forward when off).
    pub direction: Direction,
}

impl MotorState {
    /// Motor off: disabled, 0 rpm, Forward.
    pub const OFF: Self = Self {
        enabled: false,
        rpm: 0,
        direction: Direction::Forward,
    };
}

/// Why a command datagram was not taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandRefused {
    /// It does not decode.
    Invalid(BoardError),
    /// Its sequence did not advance (a duplicate or a replay): it does not feed the watchdog.
    Stale,
}

/// The board's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BoardServerStats {
    /// Commands taken (decoded, sequence advanced).
    pub commands: u64,
    /// Command datagrams whose CRC did not match.
    pub crc_errors: u64,
    /// Command datagrams refused for their length, magic, version or a field.
    pub format_errors: u64,
    /// Valid commands whose sequence did not advance.
    pub stale_commands: u64,
    /// Samples sent to the host.
    pub samples_sent: u64,
    /// Samples taken while silent (the `ptm-loss` fault): numbered, never sent.
    pub samples_suppressed: u64,
    /// Socket errors (receive or send).
    pub socket_errors: u64,
}

/// The board's logic without I/O: the command sequence, the motor watchdog, the sample counter.
#[derive(Clone, Copy, Debug)]
pub struct BoardModel {
    watchdog_us: u64,
    commands: SampleSequence,
    last_command: Option<(u64, BoardCommand)>,
    next_sample: u32,
    estop: bool,
    stats: BoardServerStats,
}

impl BoardModel {
    /// A board with control period `period_us` (µs, ≥ 1; clamped to 1): its watchdog expires
    /// [`WATCHDOG_PERIODS`] periods after the last valid command.
    ///
    /// ```
    /// use endoctl_host::twin::board_server::{BoardModel, MotorState};
    /// let board = BoardModel::new(2_000);
    /// assert_eq!(board.motor(0), MotorState::OFF);
    /// ```
    pub fn new(period_us: u64) -> Self {
        Self {
            watchdog_us: period_us.max(1).saturating_mul(WATCHDOG_PERIODS),
            commands: SampleSequence::new(),
            last_command: None,
            next_sample: 0,
            estop: false,
            stats: BoardServerStats::default(),
        }
    }

    /// Takes one command datagram received at `now_us`.
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// use endoctl_host::twin::board_server::{BoardModel, CommandRefused};
    /// let mut board = BoardModel::new(2_000);
    /// let on = BoardCommand { rpm: 150, enabled: true, ..BoardCommand::off(1) };
    /// assert_eq!(board.on_command(0, &on.encode()), Ok(on));
    /// assert_eq!(board.on_command(100, &on.encode()), Err(CommandRefused::Stale));
    /// assert_eq!(board.motor(5_999).rpm, 150);
    /// assert!(!board.motor(6_000).enabled);
    /// ```
    pub fn on_command(
        &mut self,
        now_us: u64,
        bytes: &[u8],
    ) -> Result<BoardCommand, CommandRefused> {
        let command = BoardCommand::decode(bytes).map_err(|e| {
            if matches!(e, BoardError::Crc { .. }) {
                self.stats.crc_errors += 1;
            } else {
                self.stats.format_errors += 1;
            }
            CommandRefused::Invalid(e)
        })?;
        if self.commands.observe(command.sequence).is_err() {
            self.stats.stale_commands += 1;
            return Err(CommandRefused::Stale);
        }
        self.stats.commands += 1;
        self.last_command = Some((now_us, command));
        Ok(command)
    }

    /// Whether the watchdog has turned the motor off at `now_us`: a command was taken once, and
    /// the last one is [`WATCHDOG_PERIODS`] periods old or older.
    pub fn watchdog_tripped(&self, now_us: u64) -> bool {
        self.last_command
            .is_some_and(|(at, _)| now_us.saturating_sub(at) >= self.watchdog_us)
    }

    /// Presses (`true`) or releases the emergency stop wired to the board: the motor stays off
    /// while it is pressed, and every sample says so.
    pub fn set_estop(&mut self, pressed: bool) {
        self.estop = pressed;
    }

    /// The motor at `now_us`: the last command's, or off before the first command, once the
    /// watchdog has tripped, and while the emergency stop is pressed.
    pub fn motor(&self, now_us: u64) -> MotorState {
        match self.last_command {
            Some((_, c)) if c.enabled && !self.estop && !self.watchdog_tripped(now_us) => {
                MotorState {
                    enabled: true,
                    rpm: c.rpm,
                    direction: c.direction,
                }
            }
            _ => MotorState::OFF,
        }
    }

    /// Whether a host has commanded yet (the board streams only then).
    pub fn commanded(&self) -> bool {
        self.last_command.is_some()
    }

    /// The next sample, taken at `now_us` (numbered, then the number advances), with the
    /// motor-watchdog and emergency-stop bits set from the board's own state.
    ///
    /// ```
    /// use endoctl::board::BoardStatus;
    /// use endoctl_host::twin::board_server::BoardModel;
    /// let mut board = BoardModel::new(2_000);
    /// let s = board.next_sample(0, &[100.0; 6], BoardStatus::OK)?;
    /// assert_eq!((s.sequence, s.lengths_nm[0]), (0, 100_000_000));
    /// # Ok::<(), endoctl::board::BoardError>(())
    /// ```
    pub fn next_sample(
        &mut self,
        now_us: u64,
        lengths_mm: &[f64; 6],
        status: BoardStatus,
    ) -> Result<BoardSample, BoardError> {
        let status = status
            .with_motor_watchdog(self.watchdog_tripped(now_us))
            .with_estop(self.estop);
        let sample = BoardSample::from_lengths_mm(self.next_sample, now_us, lengths_mm, status)?;
        self.next_sample = self.next_sample.wrapping_add(1);
        Ok(sample)
    }

    /// The counters.
    pub fn stats(&self) -> BoardServerStats {
        self.stats
    }
}

/// The simulated board on a UDP socket (non-blocking).
#[derive(Debug)]
pub struct BoardServer {
    socket: UdpSocket,
    model: BoardModel,
    host: Option<SocketAddr>,
    silent: bool,
}

/// The most command datagrams one [`BoardServer::recv_commands`] reads.
pub const MAX_COMMAND_DRAIN: usize = 16;

impl BoardServer {
    /// A board on an ephemeral loopback port with control period `period_us` (µs).
    ///
    /// ```
    /// use endoctl_host::twin::board_server::BoardServer;
    /// let board = BoardServer::bind_loopback(2_000)?;
    /// assert!(board.local_addr()?.ip().is_loopback());
    /// # Ok::<(), endoctl_host::board::BoardLinkError>(())
    /// ```
    pub fn bind_loopback(period_us: u64) -> Result<Self, BoardLinkError> {
        Self::bind(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)), period_us)
    }

    /// A board on `addr` (e.g. loopback on the board's port) with control period `period_us`.
    ///
    /// ```
    /// use endoctl_host::twin::board_server::BoardServer;
    /// let board = BoardServer::bind("127.0.0.1:0".parse().unwrap(), 2_000)?;
    /// assert_eq!(board.host(), None);
    /// # Ok::<(), endoctl_host::board::BoardLinkError>(())
    /// ```
    pub fn bind(addr: SocketAddr, period_us: u64) -> Result<Self, BoardLinkError> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            model: BoardModel::new(period_us),
            host: None,
            silent: false,
        })
    }

    /// The address the board listens on.
    pub fn local_addr(&self) -> Result<SocketAddr, BoardLinkError> {
        Ok(self.socket.local_addr()?)
    }

    /// Reads at most [`MAX_COMMAND_DRAIN`] queued command datagrams without waiting, received at
    /// `now_us`; the samples go to the sender of the last valid one. Returns the commands taken.
    pub fn recv_commands(&mut self, now_us: u64) -> usize {
        // One byte longer than a command, so that a longer datagram is seen as too long.
        let mut buf = [0u8; COMMAND_LEN + 1];
        let mut taken = 0;
        for _ in 0..MAX_COMMAND_DRAIN {
            match self.socket.recv_from(&mut buf) {
                Ok((n, from)) => {
                    let bytes = buf.get(..n).unwrap_or(&buf);
                    if self.model.on_command(now_us, bytes).is_ok() {
                        self.host = Some(from);
                        taken += 1;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(_) => {
                    self.model.stats.socket_errors += 1;
                    break;
                }
            }
        }
        taken
    }

    /// The motor at `now_us` (see [`BoardModel::motor`]).
    pub fn motor(&self, now_us: u64) -> MotorState {
        self.model.motor(now_us)
    }

    /// Takes a sample of `lengths_mm` (s1 first) at `now_us` with `status` (the motor-watchdog
    /// bit is the board's own) and sends it to the host. `Ok(false)`: nothing sent, because no
    /// host has commanded yet (no sample is taken) or the board is silent (the sample is
    /// numbered and lost, as on a broken link).
    pub fn send_sample(
        &mut self,
        now_us: u64,
        lengths_mm: &[f64; 6],
        status: BoardStatus,
    ) -> Result<bool, BoardLinkError> {
        let Some(host) = self.host else {
            return Ok(false);
        };
        let sample = self.model.next_sample(now_us, lengths_mm, status)?;
        if self.silent {
            self.model.stats.samples_suppressed += 1;
            return Ok(false);
        }
        self.send_to(host, &sample.encode())?;
        self.model.stats.samples_sent += 1;
        Ok(true)
    }

    /// Sends arbitrary bytes to the host (fault injection: corrupt or foreign datagrams).
    /// `Ok(false)` before the first command or while silent.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<bool, BoardLinkError> {
        match self.host {
            Some(host) if !self.silent => {
                self.send_to(host, bytes)?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// Stops (`true`) or resumes (`false`) sending samples: the twin's `ptm-loss` fault. Commands
    /// are still taken and the watchdog still runs.
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// Presses or releases the board's emergency stop (see [`BoardModel::set_estop`]).
    pub fn set_estop(&mut self, pressed: bool) {
        self.model.set_estop(pressed);
    }

    /// The host's address, once a valid command came from it.
    pub fn host(&self) -> Option<SocketAddr> {
        self.host
    }

    /// The counters.
    pub fn stats(&self) -> BoardServerStats {
        self.model.stats()
    }

    fn send_to(&mut self, host: SocketAddr, bytes: &[u8]) -> Result<(), BoardLinkError> {
        match self.socket.send_to(bytes, host) {
            Ok(n) if n == bytes.len() => Ok(()),
            Ok(sent) => {
                self.model.stats.socket_errors += 1;
                Err(BoardLinkError::Short {
                    expected: bytes.len(),
                    sent,
                })
            }
            Err(e) => {
                self.model.stats.socket_errors += 1;
                Err(e.into())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(seq: u32, rpm: u32, direction: Direction) -> [u8; COMMAND_LEN] {
        BoardCommand {
            sequence: seq,
            rpm,
            direction,
            enabled: true,
        }
        .encode()
    }

    // The watchdog: off exactly 3 periods after the last valid command; a duplicate or a corrupt
    // command does not feed it.
    #[test]
    fn watchdog_three_periods() {
        let mut b = BoardModel::new(2_000);
        assert!(!b.watchdog_tripped(1_000_000));
        b.on_command(10_000, &cmd(1, 250, Direction::Reverse))
            .unwrap();
        let on = MotorState {
            enabled: true,
            rpm: 250,
            direction: Direction::Reverse,
        };
        assert_eq!(b.motor(10_000), on);
        assert_eq!(b.motor(15_999), on);
        assert_eq!(b.motor(16_000), MotorState::OFF);
        assert!(b.watchdog_tripped(16_000));
        // A repeat at 14 ms does not extend it.
        assert_eq!(
            b.on_command(14_000, &cmd(1, 250, Direction::Reverse)),
            Err(CommandRefused::Stale)
        );
        assert_eq!(b.motor(16_000), MotorState::OFF);
        let mut corrupt = cmd(2, 250, Direction::Reverse);
        corrupt[9] ^= 1;
        assert!(matches!(
            b.on_command(15_000, &corrupt),
            Err(CommandRefused::Invalid(BoardError::Crc { .. }))
        ));
        assert_eq!(b.motor(16_000), MotorState::OFF);
        // A fresh command restores it, and clears the status bit.
        b.on_command(17_000, &cmd(2, 150, Direction::Forward))
            .unwrap();
        assert_eq!(b.motor(17_000).rpm, 150);
        assert!(!b.watchdog_tripped(17_000));
        let s = b.stats();
        assert_eq!((s.commands, s.stale_commands, s.crc_errors), (2, 1, 1));
        // A disabled command: off.
        b.on_command(18_000, &BoardCommand::off(3).encode())
            .unwrap();
        assert_eq!(b.motor(18_000), MotorState::OFF);
    }

    #[test]
    fn samples_carry_the_watchdog_bit_and_count() {
        let mut b = BoardModel::new(2_000);
        b.on_command(0, &cmd(1, 150, Direction::Forward)).unwrap();
        let s0 = b.next_sample(2_000, &[80.0; 6], BoardStatus::OK).unwrap();
        let s1 = b
            .next_sample(6_000, &[80.0; 6], BoardStatus::OK.with_adc_fault(3))
            .unwrap();
        assert_eq!((s0.sequence, s1.sequence), (0, 1));
        assert!(!s0.status.motor_watchdog());
        assert!(s1.status.motor_watchdog() && s1.status.adc_fault(3));
        assert_eq!(s1.board_time_us, 6_000);
        assert!(b.next_sample(0, &[f64::NAN; 6], BoardStatus::OK).is_err());
        // The emergency stop: motor off while pressed, and said in the samples.
        b.on_command(7_000, &cmd(2, 150, Direction::Forward))
            .unwrap();
        b.set_estop(true);
        assert_eq!(b.motor(7_000), MotorState::OFF);
        assert!(
            b.next_sample(7_000, &[80.0; 6], BoardStatus::OK)
                .unwrap()
                .status
                .estop()
        );
        b.set_estop(false);
        assert!(b.motor(7_000).enabled);
        assert!(
            !b.next_sample(7_000, &[80.0; 6], BoardStatus::OK)
                .unwrap()
                .status
                .estop()
        );
    }
}
