//! The PTM acquisition board over UDP: one connected, non-blocking socket; `poll` drains a
//! bounded number of queued datagrams, `send` never waits.

use std::io;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};

use endoctl::board::{BoardSample, BoardStatus, COMMAND_LEN, SAMPLE_LEN};
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

use super::PtmSource;
use super::error::BoardLinkError;
use super::link::BoardLink;
use super::stats::BoardStats;

/// The most datagrams one `poll` reads: at 500 Hz the board sends one per tick, so 16 covers a
/// 30 ms stall of the loop; anything older stays queued for the next tick (and is stale by then
/// only if a newer one was already taken).
pub const MAX_DRAIN: usize = 16;

/// The board over a connected UDP socket (only the board's address gets through the kernel).
#[derive(Debug)]
pub struct UdpBoard {
    socket: UdpSocket,
    link: BoardLink,
}

impl UdpBoard {
    /// Binds an ephemeral local port (on loopback when the board is on loopback, else on every
    /// interface), connects it to `board` and makes it non-blocking. Nothing is sent: the board
    /// starts streaming on the first command ([`PtmSource::send`]).
    ///
    /// ```
    /// use endoctl_host::board::UdpBoard;
    /// let board = UdpBoard::connect("127.0.0.1:49153".parse().unwrap())?;
    /// assert!(board.local_addr()?.ip().is_loopback());
    /// # Ok::<(), endoctl_host::board::BoardLinkError>(())
    /// ```
    pub fn connect(board: SocketAddr) -> Result<Self, BoardLinkError> {
        let local = match (board.is_ipv4(), board.ip().is_loopback()) {
            (true, true) => SocketAddr::from((Ipv4Addr::LOCALHOST, 0)),
            (true, false) => SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)),
            (false, true) => SocketAddr::from((Ipv6Addr::LOCALHOST, 0)),
            (false, false) => SocketAddr::from((Ipv6Addr::UNSPECIFIED, 0)),
        };
        Self::bind(local, board)
    }

    /// The same on a chosen local address (a fixed port for a firewall rule, one interface).
    ///
    /// ```
    /// use endoctl_host::board::UdpBoard;
    /// let board = UdpBoard::bind("127.0.0.1:0".parse().unwrap(), "127.0.0.1:49153".parse().unwrap())?;
    /// # let _ = board;
    /// # Ok::<(), endoctl_host::board::BoardLinkError>(())
    /// ```
    pub fn bind(local: SocketAddr, board: SocketAddr) -> Result<Self, BoardLinkError> {
        let socket = UdpSocket::bind(local)?;
        socket.connect(board)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            link: BoardLink::new(),
        })
    }

    /// The local address (the one the board streams to).
    pub fn local_addr(&self) -> Result<SocketAddr, BoardLinkError> {
        Ok(self.socket.local_addr()?)
    }

    /// The status word of the last fresh sample, if any (the motor-watchdog bit, which does not
    /// invalidate a sample, is read here).
    pub fn last_status(&self) -> Option<BoardStatus> {
        self.link.last_status()
    }

    /// The last fresh sample as decoded (valid or faulted): the board's time and counter, for
    /// recordings.
    pub fn last_sample(&self) -> Option<BoardSample> {
        self.link.last_sample()
    }
}

impl PtmSource for UdpBoard {
    fn poll(&mut self, now: Instant) -> Option<Sample<[f64; 6]>> {
        // One byte longer than a sample, so that a longer datagram is seen as too long.
        let mut buf = [0u8; SAMPLE_LEN + 1];
        let mut newest = None;
        for _ in 0..MAX_DRAIN {
            match self.socket.recv(&mut buf) {
                Ok(n) => {
                    let bytes = buf.get(..n).unwrap_or(&buf);
                    self.link.fold_newest(&mut newest, now, bytes);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                // E.g. ConnectionRefused: the board's port was closed when a command arrived.
                Err(_) => {
                    self.link.recv_failed();
                    break;
                }
            }
        }
        newest
    }

    fn send(&mut self, now: Instant, handpiece: &Handpiece<f64>) -> Result<(), BoardLinkError> {
        let bytes = self.link.command(now, handpiece);
        match self.socket.send(&bytes) {
            Ok(n) if n == COMMAND_LEN => {
                self.link.sent();
                Ok(())
            }
            Ok(sent) => {
                self.link.send_failed();
                Err(BoardLinkError::Short {
                    expected: COMMAND_LEN,
                    sent,
                })
            }
            Err(e) => {
                self.link.send_failed();
                Err(e.into())
            }
        }
    }

    fn stats(&self) -> BoardStats {
        self.link.stats()
    }

    fn last_status(&self) -> Option<BoardStatus> {
        UdpBoard::last_status(self)
    }
}
