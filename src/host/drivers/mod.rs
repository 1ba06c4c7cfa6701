//! Device drivers (host only): the transports that move bytes between the `no_std` codecs and
//! the devices. [`meca500`] is the blocking TCP client of the arm, [`ethercat`] drives the ATI
//! F/T sensor over EtherCAT with ethercrab, [`netft_udp`] reads an ATI Net F/T box over UDP.
//!
//! A driver owns its socket or bus and its typed errors; it uses the core's codecs
//! ([`crate::meca500::protocol`], [`crate::ft`]) and std, never control logic (architecture
//! principle 7).

pub mod ethercat;
pub mod meca500;
pub mod netft_udp;
