//! The output of the F/T codecs and drivers: a timestamped wrench with its validity and a
//! transport-neutral [`FtFault`]. This file imports nothing above the F/T layer: the controller
//! side converts a sample into its input (`controller/ft_input.rs`).

use core::fmt;

use nalgebra::Vector3;

use super::ati_status::AtiStatus;
use super::sequence::SequenceError;
use super::wrench::Wrench;
use crate::num::Real;
use crate::num::lit;
use crate::time::Instant;

/// N·mm per N·m: the sensor reports torque in N·m (after scaling), endoctl's [`Wrench`] carries
/// N·mm.
pub const NMM_PER_NM: f64 = 1_000.0;

/// Why an F/T sample must not be used. Transport-neutral: every codec and driver reports one of
/// these, and keeps its own typed cause (the EtherCAT driver's `EthercatError` with the working
/// counter and AL state, the Net F/T codec's [`NetFtError`](super::NetFtError), the UDP
/// transport's error) for the engineer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FtFault {
    /// The sample counter did not advance or went back (F1).
    Stale(SequenceError),
    /// Status bit 30: sensing range exceeded (F6). The reading is kept as read, never clipped.
    Saturated {
        /// The raw status word.
        status: u32,
    },
    /// A channel at or beyond the sensor's max counts (F6).
    FullScale {
        /// Axis 0–5 (Fx, Fy, Fz, Tx, Ty, Tz).
        axis: u8,
        /// The counts read.
        counts: i32,
        /// The sensor's max counts on that axis.
        max: i32,
    },
    /// Status bit 31, 29 or 28: fault, calibration checksum or simulated error (F6).
    SensorFault {
        /// The raw status word.
        status: u32,
    },
    /// The process image or record received could not be decoded: it has the wrong length.
    Decode {
        /// Bytes the image or record has.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// No reply within the transport's timeout (F1).
    Timeout,
    /// The transport failed in another way (F1: e.g. an EtherCAT working counter below the
    /// expected value, a sub-device out of OP, a socket error); the driver's error has the
    /// details.
    Link,
}

impl fmt::Display for FtFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stale(e) => write!(f, "F/T sample stale: {e}"),
            Self::Saturated { status } => write!(f, "F/T saturated (status {status:#010x})"),
            Self::FullScale { axis, counts, max } => write!(
                f,
                "F/T axis {axis} at full scale ({counts} counts, max {max})"
            ),
            Self::SensorFault { status } => {
                write!(f, "F/T sensor fault (status {status:#010x})")
            }
            Self::Decode { expected, got } => {
                write!(f, "F/T: expected {expected} bytes, got {got}")
            }
            Self::Timeout => f.write_str("F/T: no reply before the timeout"),
            Self::Link => f.write_str("F/T: transport error"),
        }
    }
}

impl core::error::Error for FtFault {}

/// One F/T reading (or the absence of one) at one cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FtSample<T: Real> {
    /// When the host received it, on the controller's clock.
    pub at: Instant,
    /// The reading in the sensor frame {S}, force in N, torque in N·mm (converted from the
    /// sensor's N·m by ×[`NMM_PER_NM`]), with the sensor's sign convention (the wrench the tool
    /// side applies to the sensor, before gravity and bias compensation). `None` when nothing was
    /// received (link faults): no value is ever invented.
    pub wrench: Option<Wrench<T>>,
    /// The sensor's sample counter, when a reading was received.
    pub counter: Option<u32>,
    /// The status word (Net F/T: its status word), when a reading was received.
    pub status: Option<AtiStatus>,
    /// `None` if the reading is valid; otherwise why it must not be used.
    pub fault: Option<FtFault>,
}

impl<T: Real> FtSample<T> {
    /// A sample reporting a transport fault: no reading.
    ///
    /// ```
    /// use endoctl::ft::{FtFault, FtSample};
    /// use endoctl::Instant;
    /// let s = FtSample::<f64>::link_fault(Instant::from_micros(2_000), FtFault::Timeout);
    /// assert!(s.valid_wrench().is_none() && s.to_controller_input().is_none());
    /// ```
    pub const fn link_fault(at: Instant, fault: FtFault) -> Self {
        Self {
            at,
            wrench: None,
            counter: None,
            status: None,
            fault: Some(fault),
        }
    }

    /// A sample from a reading in N and N·m (sensor units after scaling), converted to N·mm.
    pub(crate) fn from_si(
        at: Instant,
        force_n: [T; 3],
        torque_nm: [T; 3],
        counter: u32,
        status: AtiStatus,
        fault: Option<FtFault>,
    ) -> Self {
        let k = lit::<T>(NMM_PER_NM);
        let [fx, fy, fz] = force_n;
        let [tx, ty, tz] = torque_nm;
        Self {
            at,
            wrench: Some(Wrench::new(
                Vector3::new(fx, fy, fz),
                Vector3::new(tx * k, ty * k, tz * k),
            )),
            counter: Some(counter),
            status: Some(status),
            fault,
        }
    }

    /// No fault.
    pub fn is_valid(&self) -> bool {
        self.fault.is_none()
    }

    /// The wrench (N, N·mm) if the sample is valid.
    pub fn valid_wrench(&self) -> Option<Wrench<T>> {
        match self.fault {
            None => self.wrench,
            Some(_) => None,
        }
    }
}
