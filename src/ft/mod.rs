//! Force/torque conditioning, layer 2: this module owns the [`Wrench`] type (force N, torque
//! N·mm, the wrench the environment applies to the tool) and its change of frame (Eq. 3), the
//! gravity and bias identification and compensation of the handpiece (Vougioukas 2001), and the
//! `no_std` byte codecs of the ATI sensors with their validity checks (F1 stale, F6 invalid). It
//! uses layer 1 (`num`, `time`) and nalgebra; the one exception still present is
//! [`FtSample::to_controller_input`], which builds the controller's input type.
//!
//! The ATI codecs: the EtherCAT
//! F/T process images ([`AtiInputs`], [`AtiOutputs`], [`AtiStatus`], [`AtiScaling`],
//! [`AtiDecoder`], [`BiasSequencer`]) and the Net F/T UDP records ([`NetFtRecord`],
//! [`NetFtDecoder`]). Both decoders produce an [`FtSample`] with a transport-neutral [`FtFault`];
//! the controller turns it into its [`WrenchSample`](crate::WrenchSample) input
//! ([`FtSample::to_controller_input`]). The transports (EtherCAT with ethercrab, UDP) are
//! host-only drivers under `crate::host::drivers` (`std` feature).

mod ati_decoder;
mod ati_pdo;
mod ati_scaling;
mod ati_status;
mod bias;
mod gravity;
mod netft;
mod sample;
mod sequence;
mod wrench;

pub use ati_decoder::{AtiDecoder, MaxCountsError};
pub use ati_pdo::{
    AtiInputs, AtiOutputs, CONTROL1_BIAS, CONTROL1_CALIBRATION_SHIFT, INPUT_LEN, MAX_CALIBRATION,
    OUTPUT_LEN, PdoError,
};
pub use ati_scaling::{AtiScaling, CalibrationLayout, ForceUnit, ScalingError, TorqueUnit};
pub use ati_status::{
    AtiStatus, STATUS_CHECKSUM, STATUS_FAULT, STATUS_PRODUCT_MASK, STATUS_SATURATION,
    STATUS_SIMULATED,
};
pub use bias::{BiasCyclesError, BiasSequencer, DEFAULT_BIAS_CYCLES};
pub use gravity::{
    DEFAULT_MAX_COM_MM, DEFAULT_MIN_EXCITATION, GravityConfig, GravityError, GravityIdentification,
    GravityModel, MIN_POSES, STANDARD_GRAVITY,
};
pub use netft::{
    NETFT_DEFAULT_COUNTS, NETFT_HEADER, NETFT_PORT, NETFT_RECORD_LEN, NETFT_REQUEST_LEN,
    NetFtCommand, NetFtDecoder, NetFtError, NetFtRecord, NetFtRequest,
};
pub use sample::{FtFault, FtSample, NMM_PER_NM};
pub use sequence::{SampleSequence, SequenceError};
pub use wrench::Wrench;
