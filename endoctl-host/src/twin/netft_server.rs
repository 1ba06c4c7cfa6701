//! The twin's F/T sensor: an ATI Net F/T on a loopback UDP port, fed the plant's reading each
//! plant step. It answers the requests a Net F/T answers (start streaming, endless or a count;
//! stop; software bias) and streams one 36-byte record per [`NetFtServer::publish`] to the
//! address the start request came from, as the real sensor does (`docs/ati-ft.md`).
//!
//! Counts: [`NETFT_DEFAULT_COUNTS`] per N and per N·m (the station config says the same), the
//! torque converted from the plant's N·mm. A channel beyond the i32 range saturates and sets
//! status bit 30; the plant's own saturation flag sets it too.
//!
//! Fault hook for the `ft-stall` fault: [`NetFtServer::set_silent`] stops the records while the
//! requests are still read (the sensor's stream stops, the socket stays).

use std::io;
use std::net::{SocketAddr, UdpSocket};

use endoctl::ft::{
    NETFT_DEFAULT_COUNTS, NMM_PER_NM, NetFtCommand, NetFtRecord, NetFtRequest, Wrench,
};

/// Status bit 30: sensing range exceeded.
const STATUS_SATURATED: u32 = 1 << 30;

/// Requests read per [`NetFtServer::poll`] at most.
const MAX_REQUESTS: usize = 16;

/// Counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct NetFtServerStats {
    /// Records sent.
    pub records: u64,
    /// Requests received (valid).
    pub requests: u64,
    /// Datagrams that were not a request.
    pub refused: u64,
}

/// The simulated Net F/T.
#[derive(Debug)]
pub struct NetFtServer {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    /// Records left; `None` = endless.
    left: Option<u32>,
    streaming: bool,
    silent: bool,
    sequence: u32,
    bias: [i32; 6],
    last: [i32; 6],
    stats: NetFtServerStats,
}

impl NetFtServer {
    /// Binds `addr` (loopback; port 0 = any), non-blocking.
    ///
    /// ```
    /// let server = endoctl_host::twin::netft_server::NetFtServer::bind("127.0.0.1:0".parse()?)?;
    /// assert!(server.local_addr()?.ip().is_loopback());
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        if !addr.ip().is_loopback() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the twin's Net F/T listens on loopback only",
            ));
        }
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            peer: None,
            left: None,
            streaming: false,
            silent: false,
            sequence: 0,
            bias: [0; 6],
            last: [0; 6],
            stats: NetFtServerStats::default(),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Reads the requests that arrived (bounded, never blocks).
    pub fn poll(&mut self) {
        let mut buf = [0u8; 64];
        for _ in 0..MAX_REQUESTS {
            let (n, from) = match self.socket.recv_from(&mut buf) {
                Ok(x) => x,
                Err(_) => return,
            };
            let Some(bytes) = buf.get(..n) else {
                return;
            };
            match NetFtRequest::decode(bytes) {
                Ok(req) => {
                    self.stats.requests += 1;
                    match req.command {
                        NetFtCommand::StartStreaming => {
                            self.peer = Some(from);
                            self.streaming = true;
                            self.left = (req.sample_count > 0).then_some(req.sample_count);
                        }
                        NetFtCommand::Stop => self.streaming = false,
                        NetFtCommand::Bias => self.bias = self.last,
                    }
                }
                Err(_) => self.stats.refused += 1,
            }
        }
    }

    /// Publishes one reading (in the sensor frame {S}; N and N·mm) if a client is streaming.
    pub fn publish(&mut self, reading: &Wrench<f64>, saturated: bool) {
        let per_n = f64::from(NETFT_DEFAULT_COUNTS);
        let raw = [
            reading.force.x * per_n,
            reading.force.y * per_n,
            reading.force.z * per_n,
            reading.torque.x / NMM_PER_NM * per_n,
            reading.torque.y / NMM_PER_NM * per_n,
            reading.torque.z / NMM_PER_NM * per_n,
        ];
        let mut status = if saturated { STATUS_SATURATED } else { 0 };
        let mut counts = [0i32; 6];
        for ((c, r), b) in counts.iter_mut().zip(raw).zip(self.bias) {
            let v = r.round();
            // `as` saturates (NaN → 0); a clipped channel is flagged like the sensor does.
            if !(v.abs() < f64::from(i32::MAX)) {
                status |= STATUS_SATURATED;
            }
            *c = (v as i32).saturating_sub(b);
        }
        // The unbiased reading, for the next Bias request.
        for ((l, c), b) in self.last.iter_mut().zip(counts).zip(self.bias) {
            *l = c.saturating_add(b);
        }
        let Some(peer) = self.peer else {
            return;
        };
        if !self.streaming || self.silent || self.left == Some(0) {
            return;
        }
        self.sequence = self.sequence.wrapping_add(1);
        let record = NetFtRecord {
            rdt_sequence: self.sequence,
            ft_sequence: self.sequence,
            status,
            counts,
        };
        if self.socket.send_to(&record.encode(), peer).is_ok() {
            self.stats.records += 1;
            if let Some(n) = self.left.as_mut() {
                *n -= 1;
            }
        }
    }

    /// Stops (`true`) or resumes the records (the `ft-stall` fault).
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// The counters.
    pub fn stats(&self) -> NetFtServerStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::Instant;
    use endoctl::ft::{AtiScaling, ForceUnit, TorqueUnit};
    use endoctl::host::drivers::netft_udp::NetFtUdp;
    use nalgebra::Vector3;
    use std::time::Duration;

    fn client(server: &mut NetFtServer) -> NetFtUdp<f64> {
        let s = AtiScaling::<f64>::new(
            NETFT_DEFAULT_COUNTS,
            NETFT_DEFAULT_COUNTS,
            ForceUnit::Newton,
            TorqueUnit::NewtonMetre,
        )
        .unwrap();
        let c =
            NetFtUdp::connect(server.local_addr().unwrap(), s, Duration::from_millis(50)).unwrap();
        for _ in 0..200 {
            server.poll();
            if server.peer.is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        c
    }

    #[test]
    fn the_library_driver_reads_the_plants_wrench_in_n_and_nmm() {
        let mut server = NetFtServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let mut ft = client(&mut server);
        let w = Wrench::new(
            Vector3::new(0.5, -0.25, -2.0),
            Vector3::new(3.0, 0.0, -12.5),
        );
        server.publish(&w, false);
        let s = ft.read(Instant::from_micros(1_000));
        assert_eq!(s.fault, None);
        let got = s.wrench.unwrap();
        assert!((got.force - w.force).norm() < 1e-6, "{got:?}");
        assert!((got.torque - w.torque).norm() < 1e-3, "{got:?}");
        assert_eq!(server.stats().records, 1);
    }

    #[test]
    fn f1_a_silent_sensor_times_out_and_f6_saturation_is_flagged() {
        let mut server = NetFtServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let mut ft = client(&mut server);
        server.set_silent(true);
        server.publish(&Wrench::zero(), false);
        assert_eq!(
            ft.read(Instant::from_micros(1_000)).fault,
            Some(endoctl::ft::FtFault::Timeout)
        );
        server.set_silent(false);
        server.publish(&Wrench::zero(), true);
        // A Net F/T reports any non-zero status as a fault; either flag halts (F6).
        let s = ft.read(Instant::from_micros(2_000));
        let input = s.to_controller_input().unwrap();
        assert!(input.fault || input.saturated, "{s:?}");
    }

    #[test]
    fn a_stop_request_stops_the_records() {
        let mut server = NetFtServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let ft = client(&mut server);
        drop(ft); // sends Stop
        for _ in 0..200 {
            server.poll();
            if !server.streaming {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        server.publish(&Wrench::zero(), false);
        assert_eq!(server.stats().records, 0);
    }

    #[test]
    fn a_non_loopback_address_is_refused() {
        assert!(NetFtServer::bind("0.0.0.0:0".parse().unwrap()).is_err());
    }
}
