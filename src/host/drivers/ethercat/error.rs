//! The EtherCAT F/T driver's errors: each carries the numbers an engineer needs (working
//! counter, AL state, SDO index and abort code) and maps to the transport-neutral
//! [`FtFault`] that the invalid sample reports.

use std::fmt;
use std::io;

use ethercrab::error::{Error as BusError, MailboxError, TimeoutError};

use super::{ATI_PRODUCT_CODE, ATI_VENDOR_ID};
use crate::ft::{
    BiasCyclesError, FtFault, INPUT_LEN, MaxCountsError, OUTPUT_LEN, PdoError, ScalingError,
};

/// Why the driver could not bring the sensor up or exchange a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EthercatError {
    /// Opening the raw socket was refused: the process lacks `CAP_NET_RAW`.
    RawSocketPermission,
    /// The network interface could not be opened for another reason (e.g. it does not exist).
    Interface {
        /// The operating system's error kind.
        kind: io::ErrorKind,
        /// The operating system's error number, if any (e.g. 19, no such device).
        os_error: Option<i32>,
    },
    /// The bus answered with no sub-device.
    NoSubDevices,
    /// No sub-device has vendor 0x732 and product 0x26483052.
    NotFound {
        /// Sub-devices on the bus.
        subdevices: usize,
    },
    /// An SDO upload was aborted by the sensor.
    SdoAbort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// CoE abort code (0x0602_0000: object does not exist).
        code: u32,
    },
    /// An SDO upload got no answer in time.
    SdoTimeout {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
    },
    /// An SDO upload failed in another way.
    Sdo {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// ethercrab's error.
        error: BusError,
    },
    /// An integer object came back with a length other than 1, 2 or 4 bytes.
    SdoSize {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// Bytes received.
        len: usize,
    },
    /// An integer object holds a value out of range for what it means (e.g. a unit code > 255).
    SdoValue {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// The value read.
        value: i64,
    },
    /// The calibration values read cannot be used.
    Scaling(ScalingError),
    /// The max counts read cannot be used.
    MaxCounts(MaxCountsError),
    /// The calibration select or bias configuration is invalid.
    Config(ConfigFault),
    /// The mapped process images are not 32 input / 8 output bytes.
    ProcessImage {
        /// Input bytes mapped.
        inputs: usize,
        /// Output bytes mapped.
        outputs: usize,
    },
    /// The cyclic frame came back with an unexpected working counter (F1).
    WorkingCounter {
        /// Expected (1 per reading sub-device + 2 per writing one).
        expected: u16,
        /// Received.
        received: u16,
    },
    /// The sensor is no longer in OP.
    NotOperational {
        /// AL state reported (1 INIT, 2 PRE-OP, 4 SAFE-OP, 8 OP).
        al_state: u8,
    },
    /// No reply before a timeout: which one (PDU, state transition, EEPROM, or the mailbox of
    /// an SDO that ethercrab reads itself during bring-up, e.g. the PDO assignment).
    Timeout(TimeoutError),
    /// The TX/RX thread could not be started.
    Thread,
    /// Another ethercrab error.
    Bus(BusError),
}

/// An invalid driver configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigFault {
    /// The calibration select is above 15.
    Calibration(PdoError),
    /// The bias pulse has zero cycles.
    BiasCycles(BiasCyclesError),
}

impl fmt::Display for EthercatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::RawSocketPermission => f.write_str(
                "opening the EtherCAT raw socket was refused: the process needs CAP_NET_RAW \
                 (run as root, or `setcap cap_net_raw,cap_net_admin=eip` on the binary)",
            ),
            Self::Interface {
                os_error: Some(code),
                ..
            } => write!(
                f,
                "cannot open the network interface: {}",
                io::Error::from_raw_os_error(*code)
            ),
            Self::Interface { kind, .. } => {
                write!(f, "cannot open the network interface: {kind}")
            }
            Self::NoSubDevices => f.write_str("no EtherCAT sub-device answered"),
            Self::NotFound { subdevices } => write!(
                f,
                "none of the {subdevices} sub-devices is an ATI F/T sensor \
                 (vendor {ATI_VENDOR_ID:#010x}, product {ATI_PRODUCT_CODE:#010x})"
            ),
            Self::SdoAbort {
                index,
                sub_index,
                code,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} aborted with {code:#010x}"
            ),
            Self::SdoTimeout { index, sub_index } => {
                write!(f, "SDO upload {index:#06x}:{sub_index:#04x} timed out")
            }
            Self::Sdo {
                index,
                sub_index,
                error,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} failed: {error}"
            ),
            Self::SdoSize {
                index,
                sub_index,
                len,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} returned {len} bytes, expected 1, 2 or 4"
            ),
            Self::SdoValue {
                index,
                sub_index,
                value,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x}: value {value} out of range"
            ),
            Self::Scaling(e) => write!(f, "F/T calibration: {e}"),
            Self::MaxCounts(e) => write!(f, "F/T calibration: {e}"),
            Self::Config(ConfigFault::Calibration(e)) => write!(f, "F/T driver config: {e}"),
            Self::Config(ConfigFault::BiasCycles(e)) => write!(f, "F/T driver config: {e}"),
            Self::ProcessImage { inputs, outputs } => write!(
                f,
                "F/T process image is {inputs} input / {outputs} output bytes, expected \
                 {INPUT_LEN} / {OUTPUT_LEN}"
            ),
            Self::WorkingCounter { expected, received } => write!(
                f,
                "EtherCAT working counter {received}, expected {expected}"
            ),
            Self::NotOperational { al_state } => {
                write!(f, "F/T sensor left OP (AL state {al_state:#04x})")
            }
            Self::Timeout(which) => write!(f, "EtherCAT {which} timeout"),
            Self::Thread => f.write_str("cannot start the EtherCAT TX/RX thread"),
            Self::Bus(e) => write!(f, "EtherCAT: {e}"),
        }
    }
}

impl std::error::Error for EthercatError {}

impl EthercatError {
    /// Opening the raw socket failed: EPERM/EACCES means the capability is missing.
    pub(super) fn from_open(e: &io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::PermissionDenied => Self::RawSocketPermission,
            kind => Self::Interface {
                kind,
                os_error: e.raw_os_error(),
            },
        }
    }

    pub(super) fn from_bus(e: BusError) -> Self {
        match e {
            BusError::WorkingCounter { expected, received } => {
                Self::WorkingCounter { expected, received }
            }
            BusError::Timeout(which) => Self::Timeout(which),
            other => Self::Bus(other),
        }
    }

    pub(super) fn sdo(index: u16, sub_index: u8, e: BusError) -> Self {
        match e {
            BusError::Mailbox(MailboxError::Aborted { code, .. }) => Self::SdoAbort {
                index,
                sub_index,
                code: u32::from(code),
            },
            BusError::Timeout(
                TimeoutError::MailboxEcho | TimeoutError::MailboxResponse | TimeoutError::Pdu,
            ) => Self::SdoTimeout { index, sub_index },
            error => Self::Sdo {
                index,
                sub_index,
                error,
            },
        }
    }

    /// The transport-neutral fault carried by the invalid sample reporting this error: a timeout
    /// is [`FtFault::Timeout`], everything else (working counter, AL state, bus errors)
    /// [`FtFault::Link`]; the numbers stay here, in [`EthercatFt::last_error`](super::EthercatFt::last_error).
    pub fn to_fault(&self) -> FtFault {
        match *self {
            Self::Timeout(_) => FtFault::Timeout,
            _ => FtFault::Link,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_map_to_sample_faults() {
        let wkc = EthercatError::from_bus(BusError::WorkingCounter {
            expected: 3,
            received: 1,
        });
        assert_eq!(
            wkc,
            EthercatError::WorkingCounter {
                expected: 3,
                received: 1
            }
        );
        assert_eq!(wkc.to_fault(), FtFault::Link);
        let pdu = EthercatError::from_bus(BusError::Timeout(TimeoutError::Pdu));
        assert_eq!(pdu, EthercatError::Timeout(TimeoutError::Pdu));
        assert_eq!(pdu.to_fault(), FtFault::Timeout);
        assert_eq!(pdu.to_string(), "EtherCAT PDU timeout");
        let eeprom = EthercatError::from_bus(BusError::Timeout(TimeoutError::Eeprom));
        assert_eq!(eeprom.to_string(), "EtherCAT EEPROM timeout");
        assert_eq!(EthercatError::RawSocketPermission.to_fault(), FtFault::Link);
        // EPERM from socket(AF_PACKET, ...) without CAP_NET_RAW.
        assert_eq!(
            EthercatError::from_open(&io::Error::from_raw_os_error(1)),
            EthercatError::RawSocketPermission
        );
        assert_eq!(
            EthercatError::from_open(&io::Error::from_raw_os_error(19)),
            EthercatError::Interface {
                kind: io::Error::from_raw_os_error(19).kind(),
                os_error: Some(19)
            }
        );
        assert!(
            EthercatError::RawSocketPermission
                .to_string()
                .contains("CAP_NET_RAW")
        );
    }
}
