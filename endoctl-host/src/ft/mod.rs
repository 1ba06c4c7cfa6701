//! The F/T sensor side of the station: one [`FtSource`] over either driver of the library (ATI
//! Net F/T over UDP, or the ATI EtherCAT F/T through ethercrab), chosen in the station config.

mod source;

pub use source::{FtInput, FtSource, FtStats};
