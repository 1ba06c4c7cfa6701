//! [`EthercatConfig`]: the driver's settings (calibration select, bias pulse, timeouts, the
//! full-scale check). Plain data used by the transport and the driver.

use std::time::Duration as StdDuration;

use crate::ft::DEFAULT_BIAS_CYCLES;

/// Driver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct EthercatConfig {
    /// Calibration select sent in Control 1 bits 8–11 every cycle (0–15).
    pub calibration: u8,
    /// Cycles the bias bit is held after [`EthercatFt::request_bias`](super::EthercatFt::request_bias).
    pub bias_cycles: u16,
    /// How long a frame may take to come back (each cycle, and each PDU during bring-up).
    pub pdu_timeout: StdDuration,
    /// How long a state transition (INIT → PRE-OP → SAFE-OP → OP) may take.
    pub state_timeout: StdDuration,
    /// How long the sensor may take to answer one SDO upload.
    pub sdo_timeout: StdDuration,
    /// How long one SII EEPROM read may take during bring-up, the round trips of the frames that
    /// poll the EEPROM's busy bit included.
    ///
    /// ethercrab's own default is 10 ms. endoctl's is 100 ms: the wait includes scheduling the
    /// TX/RX thread, and on a two-core host with both cores saturated 19 of 40 runs of the driver
    /// tests (`tests/ft_ethercat.rs`, 17 bring-ups each) failed their bring-up at 10 ms. A
    /// healthy EEPROM is not slowed down by a longer bound; only a dead one is reported later.
    pub eeprom_timeout: StdDuration,
    /// Flag a channel at or beyond its max counts (read from the calibration) as full scale (F6).
    pub check_full_scale: bool,
}

impl Default for EthercatConfig {
    fn default() -> Self {
        Self {
            calibration: 0,
            bias_cycles: DEFAULT_BIAS_CYCLES,
            pdu_timeout: StdDuration::from_micros(1_500),
            state_timeout: StdDuration::from_secs(5),
            sdo_timeout: StdDuration::from_secs(1),
            eeprom_timeout: StdDuration::from_millis(100),
            check_full_scale: true,
        }
    }
}

impl EthercatConfig {
    /// The defaults: calibration 0, a 10-cycle bias pulse, 1.5 ms PDU timeout, 5 s state
    /// transitions, 1 s per SDO, 100 ms per EEPROM read, full-scale check on.
    ///
    /// ```
    /// use endoctl::host::drivers::ethercat::EthercatConfig;
    /// let mut config = EthercatConfig::new();
    /// config.calibration = 1;
    /// assert_eq!(config.bias_cycles, 10);
    /// assert_eq!(config.eeprom_timeout, std::time::Duration::from_millis(100));
    /// ```
    pub fn new() -> Self {
        Self::default()
    }
}
