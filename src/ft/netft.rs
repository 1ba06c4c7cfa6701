//! The ATI Net F/T UDP protocol (port 49152): the 8-byte request and the 36-byte record, both
//! big-endian, and a per-record decoder.
//!
//! Request: u16 header 0x1234, u16 command ([`NetFtCommand`]), u32 sample count (0 = endless).
//! Record: u32 rdt_sequence, u32 ft_sequence, u32 status, i32 Fx, Fy, Fz, Tx, Ty, Tz in counts
//! (default 1,000,000 counts per N and per N·m; the sensor's `netftapi2.xml` has the real values).

use core::fmt;

use super::ati_decoder::MaxCountsError;
use super::ati_scaling::AtiScaling;
use super::ati_status::AtiStatus;
use super::sample::{FtFault, FtSample};
use super::sequence::SampleSequence;
use crate::num::Real;
use crate::time::Instant;

/// The Net F/T UDP port.
pub const NETFT_PORT: u16 = 49152;
/// The request header word.
pub const NETFT_HEADER: u16 = 0x1234;
/// Length of a request, bytes.
pub const NETFT_REQUEST_LEN: usize = 8;
/// Length of a record, bytes.
pub const NETFT_RECORD_LEN: usize = 36;
/// Default counts per N and per N·m of a Net F/T.
pub const NETFT_DEFAULT_COUNTS: i32 = 1_000_000;

/// A Net F/T record or request that could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum NetFtError {
    /// The datagram is not the expected length.
    Length {
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// A request whose header is not 0x1234.
    Header {
        /// The header found.
        found: u16,
    },
    /// A request command this codec does not know.
    Command {
        /// The command code.
        code: u16,
    },
}

impl fmt::Display for NetFtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Length { expected, got } => {
                write!(f, "Net F/T: expected {expected} bytes, got {got}")
            }
            Self::Header { found } => write!(f, "Net F/T: request header {found:#06x}, not 0x1234"),
            Self::Command { code } => write!(f, "Net F/T: unknown command {code:#06x}"),
        }
    }
}

impl core::error::Error for NetFtError {}

/// A Net F/T request command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum NetFtCommand {
    /// 0x0000: stop streaming.
    Stop,
    /// 0x0002: start high-speed real-time streaming.
    StartStreaming,
    /// 0x0042: software bias (tare).
    Bias,
}

impl NetFtCommand {
    /// The command code on the wire.
    pub const fn code(self) -> u16 {
        match self {
            Self::Stop => 0x0000,
            Self::StartStreaming => 0x0002,
            Self::Bias => 0x0042,
        }
    }

    /// The command of a code.
    pub const fn from_code(code: u16) -> Result<Self, NetFtError> {
        match code {
            0x0000 => Ok(Self::Stop),
            0x0002 => Ok(Self::StartStreaming),
            0x0042 => Ok(Self::Bias),
            _ => Err(NetFtError::Command { code }),
        }
    }
}

/// A Net F/T request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NetFtRequest {
    /// The command.
    pub command: NetFtCommand,
    /// Records to send for [`NetFtCommand::StartStreaming`]; 0 = until stopped.
    pub sample_count: u32,
}

impl NetFtRequest {
    /// The 8-byte big-endian request.
    ///
    /// ```
    /// use endoctl::ft::{NetFtCommand, NetFtRequest};
    /// let req = NetFtRequest { command: NetFtCommand::StartStreaming, sample_count: 0 };
    /// assert_eq!(req.encode(), [0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0]);
    /// assert_eq!(NetFtRequest::decode(&req.encode()), Ok(req));
    /// ```
    pub fn encode(&self) -> [u8; NETFT_REQUEST_LEN] {
        let mut out = [0u8; NETFT_REQUEST_LEN];
        let (head, count) = out.split_at_mut(4);
        let (header, command) = head.split_at_mut(2);
        header.copy_from_slice(&NETFT_HEADER.to_be_bytes());
        command.copy_from_slice(&self.command.code().to_be_bytes());
        count.copy_from_slice(&self.sample_count.to_be_bytes());
        out
    }

    /// Decodes a request (what a Net F/T receives; used by fakes and tests).
    pub fn decode(bytes: &[u8]) -> Result<Self, NetFtError> {
        let bytes: &[u8; NETFT_REQUEST_LEN] = bytes.try_into().map_err(|_| NetFtError::Length {
            expected: NETFT_REQUEST_LEN,
            got: bytes.len(),
        })?;
        let [h0, h1, c0, c1, n0, n1, n2, n3] = *bytes;
        let found = u16::from_be_bytes([h0, h1]);
        if found != NETFT_HEADER {
            return Err(NetFtError::Header { found });
        }
        Ok(Self {
            command: NetFtCommand::from_code(u16::from_be_bytes([c0, c1]))?,
            sample_count: u32::from_be_bytes([n0, n1, n2, n3]),
        })
    }
}

/// One Net F/T record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NetFtRecord {
    /// Record sequence number (+1 per UDP record sent, wraps).
    pub rdt_sequence: u32,
    /// The sensor's internal sample sequence number.
    pub ft_sequence: u32,
    /// Status word: 0 when healthy.
    pub status: u32,
    /// Fx, Fy, Fz, Tx, Ty, Tz in counts.
    pub counts: [i32; 6],
}

impl NetFtRecord {
    /// Decodes a 36-byte big-endian record.
    ///
    /// ```
    /// use endoctl::ft::NetFtRecord;
    /// let rec = NetFtRecord { rdt_sequence: 1, ft_sequence: 77, status: 0, counts: [0, 0, -1_000_000, 0, 0, 0] };
    /// assert_eq!(NetFtRecord::decode(&rec.encode()), Ok(rec));
    /// assert!(NetFtRecord::decode(&[0; 35]).is_err());
    /// ```
    pub fn decode(bytes: &[u8]) -> Result<Self, NetFtError> {
        if bytes.len() != NETFT_RECORD_LEN {
            return Err(NetFtError::Length {
                expected: NETFT_RECORD_LEN,
                got: bytes.len(),
            });
        }
        let mut words = [0u32; 9];
        for (word, chunk) in words.iter_mut().zip(bytes.chunks_exact(4)) {
            let mut be = [0u8; 4];
            be.copy_from_slice(chunk);
            *word = u32::from_be_bytes(be);
        }
        let [rdt_sequence, ft_sequence, status, fx, fy, fz, tx, ty, tz] = words;
        Ok(Self {
            rdt_sequence,
            ft_sequence,
            status,
            counts: [fx, fy, fz, tx, ty, tz].map(|w| w as i32),
        })
    }

    /// The 36-byte big-endian record (what a Net F/T sends; used by fakes and tests).
    pub fn encode(&self) -> [u8; NETFT_RECORD_LEN] {
        let [fx, fy, fz, tx, ty, tz] = self.counts.map(|c| c as u32);
        let words = [
            self.rdt_sequence,
            self.ft_sequence,
            self.status,
            fx,
            fy,
            fz,
            tx,
            ty,
            tz,
        ];
        let mut out = [0u8; NETFT_RECORD_LEN];
        for (chunk, word) in out.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&word.to_be_bytes());
        }
        out
    }
}

/// Decodes each Net F/T record: length, status (any non-zero status invalidates the record: the
/// bit meanings are not part of endoctl's specification, so none is trusted), full scale
/// (|counts| ≥ max counts on an axis, if configured: [`FtFault::FullScale`] with the axis, the
/// counts and the max, F6), then freshness of `rdt_sequence` (F1).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NetFtDecoder<T: Real> {
    scaling: AtiScaling<T>,
    max_counts: Option<[i32; 6]>,
    sequence: SampleSequence,
}

impl<T: Real> NetFtDecoder<T> {
    /// A decoder with the sensor's counts per force / torque.
    ///
    /// ```
    /// use endoctl::ft::{AtiScaling, ForceUnit, NETFT_DEFAULT_COUNTS, NetFtDecoder, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(NETFT_DEFAULT_COUNTS, NETFT_DEFAULT_COUNTS, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let dec = NetFtDecoder::new(s);
    /// # let _ = dec;
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub const fn new(scaling: AtiScaling<T>) -> Self {
        Self {
            scaling,
            max_counts: None,
            sequence: SampleSequence::new(),
        }
    }

    /// The same decoder flagging a record with a channel at or beyond `max_counts` (counts per
    /// axis Fx … Tz, each > 0: the sensor's full scale in counts, e.g. 20 N × counts per force)
    /// as full scale (F6, [`FtFault::FullScale`]): the reading is kept as read, never clipped.
    ///
    /// ```
    /// use endoctl::ft::{AtiScaling, ForceUnit, FtFault, NetFtDecoder, NetFtRecord, TorqueUnit};
    /// use endoctl::Instant;
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let full = [20_000_000, 20_000_000, 60_000_000, 1_000_000, 1_000_000, 1_000_000];
    /// let mut dec = NetFtDecoder::new(s).with_max_counts(full).unwrap();
    /// let rec = NetFtRecord { rdt_sequence: 1, ft_sequence: 1, status: 0, counts: [0, 0, -60_000_000, 0, 0, 0] };
    /// assert_eq!(
    ///     dec.decode(Instant::ZERO, &rec.encode()).fault,
    ///     Some(FtFault::FullScale { axis: 2, counts: -60_000_000, max: 60_000_000 })
    /// );
    /// assert!(NetFtDecoder::new(s).with_max_counts([1, 1, 0, 1, 1, 1]).is_err());
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn with_max_counts(self, max_counts: [i32; 6]) -> Result<Self, MaxCountsError> {
        MaxCountsError::check(&max_counts)?;
        Ok(Self {
            max_counts: Some(max_counts),
            ..self
        })
    }

    /// Decodes one UDP datagram received at `now`.
    ///
    /// ```
    /// use endoctl::ft::{AtiScaling, ForceUnit, NetFtDecoder, NetFtRecord, TorqueUnit};
    /// use endoctl::Instant;
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let mut dec = NetFtDecoder::new(s);
    /// let rec = NetFtRecord { rdt_sequence: 3, ft_sequence: 9, status: 0, counts: [500_000, 0, 0, 0, 0, 0] };
    /// assert_eq!(dec.decode(Instant::ZERO, &rec.encode()).valid_wrench().unwrap().force.x, 0.5);
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn decode(&mut self, now: Instant, datagram: &[u8]) -> FtSample<T> {
        let record = match NetFtRecord::decode(datagram) {
            Ok(r) => r,
            // A record fails to decode only on its length (NetFtError::Length).
            Err(_) => {
                let fault = FtFault::Decode {
                    expected: NETFT_RECORD_LEN,
                    got: datagram.len(),
                };
                return FtSample::link_fault(now, fault);
            }
        };
        let fresh = self.sequence.observe(record.rdt_sequence);
        let full_scale = self.max_counts.and_then(|max| {
            (0u8..)
                .zip(record.counts.iter().zip(max.iter()))
                .find(|(_, (c, m))| c.unsigned_abs() >= m.unsigned_abs())
                .map(|(axis, (&counts, &max))| FtFault::FullScale { axis, counts, max })
        });
        let fault = if record.status != 0 {
            Some(FtFault::SensorFault {
                status: record.status,
            })
        } else if full_scale.is_some() {
            full_scale
        } else {
            fresh.err().map(FtFault::Stale)
        };
        let (force, torque) = self.scaling.to_si(&record.counts);
        FtSample::from_si(
            now,
            force,
            torque,
            record.rdt_sequence,
            AtiStatus::from_raw(record.status),
            fault,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ft::{ForceUnit, TorqueUnit};

    #[test]
    fn request_errors() {
        assert_eq!(
            NetFtRequest::decode(&[0x12, 0x35, 0, 2, 0, 0, 0, 0]),
            Err(NetFtError::Header { found: 0x1235 })
        );
        assert_eq!(
            NetFtRequest::decode(&[0x12, 0x34, 0, 7, 0, 0, 0, 0]),
            Err(NetFtError::Command { code: 7 })
        );
        assert!(NetFtRequest::decode(&[0x12, 0x34]).is_err());
        let bias = NetFtRequest {
            command: NetFtCommand::Bias,
            sample_count: 0,
        };
        assert_eq!(bias.encode()[2..4], [0x00, 0x42]);
    }

    #[test]
    fn record_is_big_endian() {
        let rec = NetFtRecord {
            rdt_sequence: 0x0102_0304,
            ft_sequence: 0,
            status: 0,
            counts: [-1, 0, 0, 0, 0, 0],
        };
        let bytes = rec.encode();
        assert_eq!(bytes[0..4], [1, 2, 3, 4]);
        assert_eq!(bytes[12..16], [0xff; 4]);
    }

    // F1, F6
    #[test]
    fn decoder_status_and_staleness() {
        let s = AtiScaling::<f32>::new(
            1_000_000,
            1_000_000,
            ForceUnit::Newton,
            TorqueUnit::NewtonMetre,
        )
        .unwrap();
        let mut d = NetFtDecoder::new(s);
        let mut rec = NetFtRecord {
            rdt_sequence: 1,
            ..Default::default()
        };
        assert!(d.decode(Instant::ZERO, &rec.encode()).is_valid());
        assert!(matches!(
            d.decode(Instant::ZERO, &rec.encode()).fault,
            Some(FtFault::Stale(_))
        ));
        rec.rdt_sequence = 2;
        rec.status = 0x8000_0000;
        let sample = d.decode(Instant::ZERO, &rec.encode());
        assert!(sample.to_controller_input().unwrap().fault);
        assert!(matches!(
            d.decode(Instant::ZERO, &[1, 2, 3]).fault,
            Some(FtFault::Decode {
                expected: NETFT_RECORD_LEN,
                got: 3
            })
        ));
    }

    // F6: a record at or beyond the configured full scale on any axis is refused with the axis,
    // the counts and the max, kept as read (never clipped), and reaches the controller as
    // saturated; just inside it is valid. The status word is checked first.
    #[test]
    fn decoder_full_scale() {
        let s = AtiScaling::<f64>::new(
            1_000_000,
            1_000_000,
            ForceUnit::Newton,
            TorqueUnit::NewtonMetre,
        )
        .unwrap();
        let max = [
            20_000_000, 20_000_000, 60_000_000, 1_000_000, 1_000_000, 1_000_000,
        ];
        let mut d = NetFtDecoder::new(s).with_max_counts(max).unwrap();
        let mut seq = 0;
        let mut record = |counts: [i32; 6], status: u32| {
            seq += 1;
            NetFtRecord {
                rdt_sequence: seq,
                ft_sequence: seq,
                status,
                counts,
            }
            .encode()
        };
        let inside = d.decode(
            Instant::ZERO,
            &record([19_999_999, 0, -59_999_999, 0, 0, 999_999], 0),
        );
        assert!(inside.is_valid(), "{inside:?}");
        for axis in 0..6u8 {
            let mut counts = [0; 6];
            counts[usize::from(axis)] = -max[usize::from(axis)];
            let sample = d.decode(Instant::ZERO, &record(counts, 0));
            assert_eq!(
                sample.fault,
                Some(FtFault::FullScale {
                    axis,
                    counts: -max[usize::from(axis)],
                    max: max[usize::from(axis)]
                })
            );
            let input = sample.to_controller_input().unwrap();
            assert!(input.saturated && !input.fault);
        }
        // i32::MAX counts (2147 N): far beyond full scale, kept as read.
        let absurd = d.decode(Instant::ZERO, &record([i32::MAX, 0, 0, 0, 0, 0], 0));
        assert!(matches!(
            absurd.fault,
            Some(FtFault::FullScale { axis: 0, .. })
        ));
        assert_eq!(absurd.wrench.unwrap().force.x, f64::from(i32::MAX) / 1e6);
        // A faulted status wins over full scale.
        let both = d.decode(
            Instant::ZERO,
            &record([i32::MAX, 0, 0, 0, 0, 0], 0x8000_0000),
        );
        assert_eq!(
            both.fault,
            Some(FtFault::SensorFault {
                status: 0x8000_0000
            })
        );
        assert_eq!(
            NetFtDecoder::new(s).with_max_counts([1, 1, 1, -1, 1, 1]),
            Err(MaxCountsError { axis: 3, value: -1 })
        );
    }
}
