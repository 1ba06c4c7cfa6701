//! Host only (std): a blocking ATI Net F/T driver over UDP (port 49152) on the core's
//! [`NetFtDecoder`] codec. It owns the socket and its typed error ([`NetFtUdpError`]); it uses the
//! core's F/T codec and std's UDP.
//!
//! [`NetFtUdp::connect`] sends "start streaming" (endless); each [`NetFtUdp::read`] waits up to
//! the read timeout for a record, then takes every further record already queued and decodes the
//! newest (a sensor streaming faster than the host loop never builds up latency). No record in
//! time is an invalid sample ([`FtFault::Timeout`]), never a repeated old value. Dropping the
//! driver sends "stop streaming".

use std::fmt;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration as StdDuration;

use crate::ft::{
    AtiScaling, FtFault, FtSample, MaxCountsError, NETFT_RECORD_LEN, NetFtCommand, NetFtDecoder,
    NetFtRequest,
};
use crate::num::Real;
use crate::time::Instant;

/// At most this many queued records are drained per [`NetFtUdp::read`].
pub const MAX_DRAIN: usize = 64;

/// A Net F/T transport failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NetFtUdpError {
    /// No record before the read timeout.
    Timeout,
    /// The socket failed.
    Io {
        /// The operating system's error kind.
        kind: io::ErrorKind,
    },
}

impl fmt::Display for NetFtUdpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Timeout => f.write_str("Net F/T: no record before the read timeout"),
            Self::Io { kind } => write!(f, "Net F/T socket: {kind}"),
        }
    }
}

impl std::error::Error for NetFtUdpError {}

impl From<io::Error> for NetFtUdpError {
    fn from(e: io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => Self::Timeout,
            kind => Self::Io { kind },
        }
    }
}

/// A Net F/T sensor streaming records to this host.
#[derive(Debug)]
pub struct NetFtUdp<T: Real> {
    socket: UdpSocket,
    decoder: NetFtDecoder<T>,
    last_error: Option<NetFtUdpError>,
    /// `read_timeout` was zero: the socket never waits.
    nonblocking: bool,
}

impl<T: Real> NetFtUdp<T> {
    /// Binds an ephemeral local port, connects to `sensor` (normally port 49152) and starts
    /// endless streaming. `scaling`: counts per N and per N·m from the sensor's `netftapi2.xml`
    /// (default 1,000,000 each); `read_timeout` > 0 bounds every [`NetFtUdp::read`], and zero
    /// makes every read return at once (a non-blocking socket: no record queued is a
    /// [`FtFault::Timeout`]).
    ///
    /// A control loop should pass zero: Linux rounds a socket's receive timeout up to its
    /// scheduler tick, so a 200 µs timeout on a silent sensor made each read wait about 6 ms in
    /// the digital twin (`endoctl-host twin --fault ft-stall@8`: 389 missed 2 ms deadlines over
    /// 123 reads), which the controller then also sees as overruns (F9).
    ///
    /// ```no_run
    /// use endoctl::host::drivers::netft_udp::NetFtUdp;
    /// use endoctl::ft::{AtiScaling, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre).unwrap();
    /// let mut ft = NetFtUdp::connect("192.168.1.1:49152".parse().unwrap(), s, std::time::Duration::from_millis(2))?;
    /// let sample = ft.read(endoctl::Instant::ZERO);
    /// # let _ = sample; Ok::<(), endoctl::host::drivers::netft_udp::NetFtUdpError>(())
    /// ```
    pub fn connect(
        sensor: SocketAddr,
        scaling: AtiScaling<T>,
        read_timeout: StdDuration,
    ) -> Result<Self, NetFtUdpError> {
        // A sensor on loopback (a simulator) is reached from loopback only.
        let local: SocketAddr = match (sensor.is_ipv4(), sensor.ip().is_loopback()) {
            (true, true) => ([127, 0, 0, 1], 0).into(),
            (true, false) => ([0, 0, 0, 0], 0).into(),
            (false, true) => ([0, 0, 0, 0, 0, 0, 0, 1], 0).into(),
            (false, false) => ([0u16; 8], 0).into(),
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(sensor)?;
        let nonblocking = read_timeout.is_zero();
        if nonblocking {
            socket.set_nonblocking(true)?;
        } else {
            socket.set_read_timeout(Some(read_timeout))?;
        }
        let driver = Self {
            socket,
            decoder: NetFtDecoder::new(scaling),
            last_error: None,
            nonblocking,
        };
        driver.send(NetFtCommand::StartStreaming)?;
        Ok(driver)
    }

    /// The same driver checking full scale: a record with a channel at or beyond `max_counts`
    /// (counts per axis Fx … Tz, each > 0) is refused as [`FtFault::FullScale`] (F6; see
    /// [`NetFtDecoder::with_max_counts`]). Refused max counts drop the driver (streaming stops).
    ///
    /// ```no_run
    /// use endoctl::host::drivers::netft_udp::NetFtUdp;
    /// use endoctl::ft::{AtiScaling, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre).unwrap();
    /// let ft = NetFtUdp::connect("192.168.1.1:49152".parse().unwrap(), s, std::time::Duration::from_millis(2))?;
    /// let full = [20_000_000, 20_000_000, 60_000_000, 1_000_000, 1_000_000, 1_000_000];
    /// let ft = ft.with_max_counts(full).expect("positive max counts");
    /// # let _ = ft; Ok::<(), endoctl::host::drivers::netft_udp::NetFtUdpError>(())
    /// ```
    pub fn with_max_counts(mut self, max_counts: [i32; 6]) -> Result<Self, MaxCountsError> {
        // On an error the driver is dropped, which stops the streaming.
        self.decoder = self.decoder.with_max_counts(max_counts)?;
        Ok(self)
    }

    fn send(&self, command: NetFtCommand) -> Result<(), NetFtUdpError> {
        let request = NetFtRequest {
            command,
            sample_count: 0,
        };
        self.socket.send(&request.encode())?;
        Ok(())
    }

    /// Asks the sensor for a software bias (tare).
    pub fn bias(&mut self) -> Result<(), NetFtUdpError> {
        self.send(NetFtCommand::Bias)
    }

    /// The newest record received by `now`'s cycle, decoded; blocks for at most the read timeout
    /// (not at all with a zero timeout).
    ///
    /// ```no_run
    /// # fn tick(ft: &mut endoctl::host::drivers::netft_udp::NetFtUdp<f64>, now: endoctl::Instant) {
    /// let input = ft.read(now).to_controller_input(); // None = F1 (timeout or stale)
    /// # let _ = input; }
    /// ```
    pub fn read(&mut self, now: Instant) -> FtSample<T> {
        // One byte more than a record, so that an oversized datagram is seen as such.
        let mut buf = [0u8; NETFT_RECORD_LEN + 1];
        let mut len = match self.socket.recv(&mut buf) {
            Ok(n) => n,
            Err(e) => return self.fail(now, e.into()),
        };
        let mut newest = buf;
        if self.nonblocking || self.socket.set_nonblocking(true).is_ok() {
            for _ in 0..MAX_DRAIN {
                match self.socket.recv(&mut buf) {
                    Ok(n) => {
                        len = n;
                        newest = buf;
                    }
                    Err(_) => break,
                }
            }
            if !self.nonblocking
                && let Err(e) = self.socket.set_nonblocking(false)
            {
                return self.fail(now, e.into());
            }
        }
        self.last_error = None;
        self.decoder
            .decode(now, newest.get(..len).unwrap_or(&newest))
    }

    fn fail(&mut self, now: Instant, e: NetFtUdpError) -> FtSample<T> {
        self.last_error = Some(e);
        let fault = match e {
            NetFtUdpError::Timeout => FtFault::Timeout,
            NetFtUdpError::Io { .. } => FtFault::Link,
        };
        FtSample::link_fault(now, fault)
    }

    /// The last read's transport error; `None` after a record was received.
    pub fn last_error(&self) -> Option<NetFtUdpError> {
        self.last_error
    }

    /// The local address the sensor streams to.
    pub fn local_addr(&self) -> Result<SocketAddr, NetFtUdpError> {
        Ok(self.socket.local_addr()?)
    }
}

impl<T: Real> Drop for NetFtUdp<T> {
    fn drop(&mut self) {
        let _ = self.send(NetFtCommand::Stop);
    }
}
