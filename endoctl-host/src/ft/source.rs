//! One F/T source per station, read once per tick without waiting: the driver's
//! [`FtSample`] becomes the controller's [`WrenchSample`].
//!
//! A tick on which no new record arrived (the Net F/T streams at its own rate; a UDP datagram
//! can be late) passes the last valid reading again **with its old receipt time**, so that the
//! controller's max-age check, not this glue, decides when the data is stale (F1): one late
//! record costs nothing, a stalled sensor is seen after `max_age_wrench`. A saturated or
//! faulted reading is passed as such (F6); a record that cannot be decoded is counted and
//! treated like a missing one.

use endoctl::ft::{FtFault, FtSample};
use endoctl::host::drivers::ethercat::EthercatFt;
use endoctl::host::drivers::netft_udp::NetFtUdp;
use endoctl::{Instant, WrenchSample};

/// Counters of the F/T source.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FtStats {
    /// Valid readings received.
    pub valid: u64,
    /// Ticks with no new reading (timeout or repeated sample counter).
    pub missing: u64,
    /// Readings flagged saturated, full scale or faulted (F6).
    pub flagged: u64,
    /// Records refused by the decoder or transport errors.
    pub errors: u64,
}

/// The station's F/T sensor.
#[derive(Debug)]
pub enum FtSource {
    /// ATI Net F/T (or the twin's sensor) over UDP.
    NetFt(NetFtUdp<f64>),
    /// ATI EtherCAT F/T.
    Ethercat(Box<EthercatFt<f64>>),
}

/// An [`FtSource`] with its last reading and counters.
#[derive(Debug)]
pub struct FtInput {
    source: FtSource,
    last: Option<WrenchSample<f64>>,
    stats: FtStats,
}

impl FtSource {
    /// Wraps the source with its bookkeeping.
    ///
    /// ```no_run
    /// use endoctl::ft::{AtiScaling, ForceUnit, TorqueUnit};
    /// use endoctl::host::drivers::netft_udp::NetFtUdp;
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre).unwrap();
    /// let ft = NetFtUdp::connect("192.168.1.1:49152".parse()?, s, std::time::Duration::from_micros(1))?;
    /// let mut input = endoctl_host::ft::FtSource::NetFt(ft).into_input();
    /// let _w = input.read(endoctl::Instant::ZERO);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn into_input(self) -> FtInput {
        FtInput {
            source: self,
            last: None,
            stats: FtStats::default(),
        }
    }
}

impl FtInput {
    /// This tick's reading (see the module docs), never blocking beyond the driver's read
    /// timeout (set it to a few µs for Net F/T).
    pub fn read(&mut self, now: Instant) -> Option<WrenchSample<f64>> {
        let sample: FtSample<f64> = match &mut self.source {
            FtSource::NetFt(d) => d.read(now),
            FtSource::Ethercat(d) => d.cycle(now),
        };
        match sample.fault {
            None => {
                self.stats.valid += 1;
                self.last = sample.to_controller_input();
            }
            Some(FtFault::Timeout | FtFault::Stale(_)) => self.stats.missing += 1,
            Some(
                FtFault::Saturated { .. } | FtFault::FullScale { .. } | FtFault::SensorFault { .. },
            ) => {
                self.stats.flagged += 1;
                self.last = sample.to_controller_input();
            }
            Some(FtFault::Decode { .. } | FtFault::Link) => self.stats.errors += 1,
        }
        self.last
    }

    /// The counters.
    pub fn stats(&self) -> FtStats {
        self.stats
    }

    /// Asks the sensor for a bias (tare), where the transport has one.
    pub fn bias(&mut self) {
        match &mut self.source {
            FtSource::NetFt(d) => {
                if let Err(e) = d.bias() {
                    tracing::warn!(%e, "Net F/T bias request failed");
                }
            }
            FtSource::Ethercat(d) => d.request_bias(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::ft::{AtiScaling, ForceUnit, NetFtRecord, NetFtRequest, TorqueUnit};
    use std::net::UdpSocket;
    use std::time::Duration;

    fn pair() -> (UdpSocket, FtInput) {
        let sensor = UdpSocket::bind("127.0.0.1:0").unwrap();
        let s = AtiScaling::<f64>::new(
            1_000_000,
            1_000_000,
            ForceUnit::Newton,
            TorqueUnit::NewtonMetre,
        )
        .unwrap();
        let d =
            NetFtUdp::connect(sensor.local_addr().unwrap(), s, Duration::from_millis(20)).unwrap();
        let mut buf = [0u8; 64];
        sensor
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        let (n, from) = sensor.recv_from(&mut buf).unwrap();
        NetFtRequest::decode(&buf[..n]).unwrap();
        sensor.connect(from).unwrap();
        (sensor, FtSource::NetFt(d).into_input())
    }

    fn record(seq: u32, fz: i32, status: u32) -> [u8; 36] {
        NetFtRecord {
            rdt_sequence: seq,
            ft_sequence: seq,
            status,
            counts: [0, 0, fz, 0, 0, 0],
        }
        .encode()
    }

    #[test]
    fn f1_a_missing_record_repeats_the_last_reading_with_its_old_time() {
        let (sensor, mut ft) = pair();
        sensor.send(&record(1, -500_000, 0)).unwrap();
        let first = ft.read(Instant::from_micros(2_000)).unwrap();
        assert_eq!(first.raw.force.z, -0.5);
        assert_eq!(first.at, Instant::from_micros(2_000));
        // Nothing sent: the read times out and the old reading comes back unchanged.
        let again = ft.read(Instant::from_micros(4_000)).unwrap();
        assert_eq!(again, first);
        assert_eq!(ft.stats().missing, 1);
        // A repeated sequence is no new reading either.
        sensor.send(&record(1, -700_000, 0)).unwrap();
        assert_eq!(ft.read(Instant::from_micros(6_000)).unwrap(), first);
        assert_eq!(ft.stats().missing, 2);
    }

    #[test]
    fn f6_a_faulted_record_is_passed_flagged() {
        let (sensor, mut ft) = pair();
        sensor.send(&record(1, -500_000, 0x8000_0000)).unwrap();
        let w = ft.read(Instant::from_micros(2_000)).unwrap();
        assert!(w.fault);
        assert_eq!(ft.stats().flagged, 1);
    }
}
