//! The driver: bring-up (discovery, identification, calibration, OP) and the per-cycle exchange
//! of [`EthercatFt`], with its settings and what the bring-up read.

use std::borrow::ToOwned;
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::thread::{self, JoinHandle};

use ethercrab::{MainDevice, SubDeviceState};
use futures_lite::future::block_on;

use super::config::EthercatConfig;
use super::error::{ConfigFault, EthercatError};
use super::sdo::{SerialString, is_ati, read_calibration};
use super::transport::{FrameTransport, StopGuard, new_bus, run_transport, stop_thread};
use super::{MAX_PDI, MAX_SUBDEVICES, OpGroup};
use crate::ft::{
    AtiDecoder, AtiOutputs, AtiScaling, BiasSequencer, CalibrationLayout, FtSample, INPUT_LEN,
    OUTPUT_LEN,
};
use crate::num::Real;
use crate::time::Instant;

/// What the bring-up read from the sensor.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct SensorInfo {
    /// Vendor ID from the SII EEPROM.
    pub vendor_id: u32,
    /// Product code.
    pub product_code: u32,
    /// Revision.
    pub revision: u32,
    /// SII serial number.
    pub serial: u32,
    /// Which calibration object the sensor has.
    pub layout: CalibrationLayout,
    /// Raw force unit code as read.
    pub force_unit_code: u8,
    /// Raw torque unit code as read.
    pub torque_unit_code: u8,
    /// Counts per force unit.
    pub counts_per_force: i32,
    /// Counts per torque unit.
    pub counts_per_torque: i32,
    /// Max counts per axis (Fx … Tz).
    pub max_counts: [i32; 6],
    /// 0x2040:01, the sensor's serial string as bytes, NUL padding removed (`None` on the
    /// 0x2021 layout or if not served).
    pub serial_string: Option<SerialString>,
    /// Position of the sensor among the sub-devices.
    pub position: usize,
}

/// The ATI EtherCAT F/T sensor, in OP, exchanging process data once per [`EthercatFt::cycle`].
pub struct EthercatFt<T: Real> {
    maindevice: &'static MainDevice<'static>,
    group: OpGroup,
    position: usize,
    expected_wkc: u16,
    decoder: AtiDecoder<T>,
    bias: BiasSequencer,
    outputs: AtiOutputs,
    info: SensorInfo,
    last_error: Option<EthercatError>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl<T: Real> fmt::Debug for EthercatFt<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EthercatFt")
            .field("info", &self.info)
            .field("expected_wkc", &self.expected_wkc)
            .field("last_error", &self.last_error)
            .finish_non_exhaustive()
    }
}

impl<T: Real> EthercatFt<T> {
    /// Opens the raw socket on `interface` (e.g. `"eth0"`), starts ethercrab's TX/RX task on its
    /// own thread and brings the sensor up (see the module docs). Unix only.
    ///
    /// ```no_run
    /// use endoctl::host::drivers::ethercat::{EthercatConfig, EthercatFt};
    /// let mut ft = EthercatFt::<f64>::open("eth0", EthercatConfig::new())?;
    /// let sample = ft.cycle(endoctl::Instant::from_micros(0));
    /// println!("{:?}", sample.valid_wrench());
    /// # Ok::<(), endoctl::host::drivers::ethercat::EthercatError>(())
    /// ```
    #[cfg(unix)]
    pub fn open(interface: &str, config: EthercatConfig) -> Result<Self, EthercatError> {
        Self::check_config(&config)?;
        let (tx, rx, maindevice) = new_bus(&config)?;
        let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
        let name = interface.to_owned();
        thread::Builder::new()
            .name("endoctl-ethercat-txrx".into())
            .spawn(move || match ethercrab::std::tx_rx_task(&name, tx, rx) {
                Ok(task) => {
                    let _ = ready_tx.send(Ok(()));
                    let _ = block_on(task);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            })
            .map_err(|_| EthercatError::Thread)?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(EthercatError::from_open(&e)),
            Err(_) => return Err(EthercatError::Thread),
        }
        Self::bring_up(maindevice, config, Arc::new(AtomicBool::new(false)), None)
    }

    /// Brings the sensor up over `transport`, with endoctl's TX/RX loop on its own thread (stopped
    /// and joined when the driver is dropped). This is how the tests put a fake sub-device on the
    /// wire.
    ///
    /// ```no_run
    /// # use endoctl::host::drivers::ethercat::{EthercatConfig, EthercatFt, FrameTransport};
    /// # fn demo(link: impl FrameTransport) -> Result<(), endoctl::host::drivers::ethercat::EthercatError> {
    /// let mut ft = EthercatFt::<f64>::with_transport(link, EthercatConfig::new())?;
    /// assert!(ft.cycle(endoctl::Instant::ZERO).is_valid());
    /// # Ok(()) }
    /// ```
    pub fn with_transport(
        transport: impl FrameTransport,
        config: EthercatConfig,
    ) -> Result<Self, EthercatError> {
        Self::check_config(&config)?;
        let (tx, rx, maindevice) = new_bus(&config)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = thread::Builder::new()
            .name("endoctl-ethercat-txrx".into())
            .spawn(move || run_transport(tx, rx, transport, &flag))
            .map_err(|_| EthercatError::Thread)?;
        Self::bring_up(maindevice, config, stop, Some(thread))
    }

    fn check_config(config: &EthercatConfig) -> Result<(), EthercatError> {
        AtiOutputs::new(config.calibration)
            .map_err(|e| EthercatError::Config(ConfigFault::Calibration(e)))?;
        BiasSequencer::new(config.bias_cycles)
            .map_err(|e| EthercatError::Config(ConfigFault::BiasCycles(e)))?;
        Ok(())
    }

    fn bring_up(
        maindevice: &'static MainDevice<'static>,
        config: EthercatConfig,
        stop: Arc<AtomicBool>,
        thread: Option<JoinHandle<()>>,
    ) -> Result<Self, EthercatError> {
        // Whatever happens below, a failed bring-up stops endoctl's TX/RX thread.
        let guard = StopGuard {
            stop: Arc::clone(&stop),
            thread,
            armed: true,
        };
        let outputs = AtiOutputs::new(config.calibration)
            .map_err(|e| EthercatError::Config(ConfigFault::Calibration(e)))?;
        let bias = BiasSequencer::new(config.bias_cycles)
            .map_err(|e| EthercatError::Config(ConfigFault::BiasCycles(e)))?;
        let (group, info) = block_on(async {
            let group = maindevice
                .init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercrab::std::ethercat_now)
                .await
                .map_err(EthercatError::from_bus)?;
            if group.is_empty() {
                return Err(EthercatError::NoSubDevices);
            }
            let position = group.iter(maindevice).position(|sd| is_ati(&sd)).ok_or(
                EthercatError::NotFound {
                    subdevices: group.len(),
                },
            )?;
            let sd = group
                .subdevice(maindevice, position)
                .map_err(EthercatError::from_bus)?;
            let part = read_calibration(&sd).await?;
            let id = sd.identity();
            let info = SensorInfo {
                vendor_id: id.vendor_id,
                product_code: id.product_id,
                revision: id.revision,
                serial: id.serial,
                layout: part.layout,
                force_unit_code: part.force_unit_code,
                torque_unit_code: part.torque_unit_code,
                counts_per_force: part.counts_per_force,
                counts_per_torque: part.counts_per_torque,
                max_counts: part.max_counts,
                serial_string: part.serial_string,
                position,
            };
            let group = group
                .into_op(maindevice)
                .await
                .map_err(EthercatError::from_bus)?;
            Ok((group, info))
        })?;
        let scaling = AtiScaling::from_codes(
            info.layout,
            info.force_unit_code,
            info.torque_unit_code,
            info.counts_per_force,
            info.counts_per_torque,
        )
        .map_err(EthercatError::Scaling)?;
        let decoder = AtiDecoder::new(scaling);
        let decoder = if config.check_full_scale {
            decoder
                .with_max_counts(info.max_counts)
                .map_err(EthercatError::MaxCounts)?
        } else {
            decoder
        };
        let mut expected_wkc = 0u16;
        for (i, sd) in group.iter(maindevice).enumerate() {
            let (inputs, outputs) = (sd.inputs_raw().len(), sd.outputs_raw().len());
            if i == info.position && (inputs != INPUT_LEN || outputs != OUTPUT_LEN) {
                return Err(EthercatError::ProcessImage { inputs, outputs });
            }
            expected_wkc = expected_wkc
                .saturating_add(u16::from(inputs > 0))
                .saturating_add(2 * u16::from(outputs > 0));
        }
        let thread = guard.disarm();
        Ok(Self {
            maindevice,
            group,
            position: info.position,
            expected_wkc,
            decoder,
            bias,
            outputs,
            info,
            last_error: None,
            stop,
            thread,
        })
    }

    /// One process-data cycle at `now` (the host's clock): outputs out, inputs in, decoded.
    /// Blocks for at most about the PDU timeout. Call once per control tick.
    ///
    /// ```no_run
    /// # use endoctl::host::drivers::ethercat::EthercatFt;
    /// # fn tick(ft: &mut EthercatFt<f64>, now: endoctl::Instant) {
    /// let sample = ft.cycle(now);
    /// let input = sample.to_controller_input(); // `Inputs::wrench`; None = F1
    /// # let _ = input; }
    /// ```
    pub fn cycle(&mut self, now: Instant) -> FtSample<T> {
        match self.exchange() {
            Ok(()) => {
                self.last_error = None;
                match self.group.subdevice(self.maindevice, self.position) {
                    Ok(sd) => self.decoder.decode(now, &sd.inputs_raw()),
                    Err(e) => self.fail(now, EthercatError::from_bus(e)),
                }
            }
            Err(e) => self.fail(now, e),
        }
    }

    fn fail(&mut self, now: Instant, e: EthercatError) -> FtSample<T> {
        self.last_error = Some(e);
        FtSample::link_fault(now, e.to_fault())
    }

    fn exchange(&mut self) -> Result<(), EthercatError> {
        let image = self.outputs.with_bias(self.bias.step()).encode();
        {
            let sd = self
                .group
                .subdevice(self.maindevice, self.position)
                .map_err(EthercatError::from_bus)?;
            let mut outputs = sd.outputs_raw_mut();
            for (dst, src) in outputs.iter_mut().zip(image) {
                *dst = src;
            }
        }
        let response =
            block_on(self.group.tx_rx(self.maindevice)).map_err(EthercatError::from_bus)?;
        // The state first: a sensor out of OP also shortens the working counter, and the state
        // is the more useful diagnosis.
        match response.subdevice_states.get(self.position) {
            Some(SubDeviceState::Op) => {}
            Some(state) => {
                return Err(EthercatError::NotOperational {
                    al_state: u8::from(*state),
                });
            }
            None => return Err(EthercatError::NotOperational { al_state: 0 }),
        }
        if response.working_counter != self.expected_wkc {
            return Err(EthercatError::WorkingCounter {
                expected: self.expected_wkc,
                received: response.working_counter,
            });
        }
        Ok(())
    }

    /// Starts a bias (tare) pulse: the bias bit is set for [`EthercatConfig::bias_cycles`]
    /// cycles from the next [`EthercatFt::cycle`] on (a cycle whose frame is lost still counts).
    pub fn request_bias(&mut self) {
        self.bias.request();
    }

    /// A bias pulse is under way.
    pub fn bias_active(&self) -> bool {
        self.bias.is_active()
    }

    /// What the bring-up read from the sensor.
    pub fn info(&self) -> &SensorInfo {
        &self.info
    }

    /// The scaling in use.
    pub fn scaling(&self) -> &AtiScaling<T> {
        self.decoder.scaling()
    }

    /// The typed cause of the last cycle's failure; `None` after a successful exchange.
    pub fn last_error(&self) -> Option<EthercatError> {
        self.last_error
    }

    /// The working counter a good cycle returns.
    pub fn expected_working_counter(&self) -> u16 {
        self.expected_wkc
    }
}

impl<T: Real> Drop for EthercatFt<T> {
    fn drop(&mut self) {
        stop_thread(&self.stop, self.thread.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_driver_can_move_to_the_control_thread() {
        fn send<S: Send>() {}
        send::<EthercatFt<f64>>();
        send::<EthercatError>();
    }
}
