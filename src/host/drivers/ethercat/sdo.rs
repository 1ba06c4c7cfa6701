//! Reading the sensor's calibration by SDO in PRE-OP: object 0x2040 (EtherCAT F/T) or 0x2021
//! (Axia), integers at whatever width the sensor declares them.

use ethercrab::EtherCrabWireReadSized;

use super::error::EthercatError;
use super::{ABORT_OBJECT_DOES_NOT_EXIST, ATI_PRODUCT_CODE, ATI_VENDOR_ID, PreOpRef};
use crate::ft::CalibrationLayout;

/// The serial string of the calibration object, as bytes (up to 32).
pub type SerialString = heapless::Vec<u8, 32>;

async fn sdo<V: EtherCrabWireReadSized>(
    sd: &PreOpRef<'_>,
    index: u16,
    sub_index: u8,
) -> Result<V, EthercatError> {
    sd.sdo_read::<V>(index, sub_index)
        .await
        .map_err(|e| EthercatError::sdo(index, sub_index, e))
}

/// Reads an integer object of whatever width the sensor declares it with (1, 2 or 4 bytes, as
/// the SDO upload says): 1- and 2-byte values are taken as unsigned, 4-byte values as i32. Every
/// quantity read this way (unit codes, counts per unit, max counts) is positive on a working
/// sensor, so a narrower signed object reads the same, and a negative 4-byte value is refused
/// later by the scaling.
async fn sdo_int(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<i64, EthercatError> {
    let raw: heapless08::Vec<u8, 4> = sdo(sd, index, sub_index).await?;
    match *raw.as_slice() {
        [a] => Ok(i64::from(a)),
        [a, b] => Ok(i64::from(u16::from_le_bytes([a, b]))),
        [a, b, c, d] => Ok(i64::from(i32::from_le_bytes([a, b, c, d]))),
        _ => Err(EthercatError::SdoSize {
            index,
            sub_index,
            len: raw.len(),
        }),
    }
}

async fn sdo_u8(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<u8, EthercatError> {
    let value = sdo_int(sd, index, sub_index).await?;
    u8::try_from(value).map_err(|_| EthercatError::SdoValue {
        index,
        sub_index,
        value,
    })
}

async fn sdo_i32(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<i32, EthercatError> {
    let value = sdo_int(sd, index, sub_index).await?;
    i32::try_from(value).map_err(|_| EthercatError::SdoValue {
        index,
        sub_index,
        value,
    })
}

pub(super) async fn read_calibration(sd: &PreOpRef<'_>) -> Result<SensorInfoPart, EthercatError> {
    let mut layout = CalibrationLayout::Ati2040;
    let force_unit_code = match sdo_u8(sd, layout.index(), layout.force_unit_sub()).await {
        Ok(code) => code,
        Err(EthercatError::SdoAbort {
            code: ABORT_OBJECT_DOES_NOT_EXIST,
            ..
        }) => {
            layout = CalibrationLayout::Axia2021;
            sdo_u8(sd, layout.index(), layout.force_unit_sub()).await?
        }
        Err(e) => return Err(e),
    };
    let index = layout.index();
    let torque_unit_code = sdo_u8(sd, index, layout.torque_unit_sub()).await?;
    let counts_per_force = sdo_i32(sd, index, layout.counts_per_force_sub()).await?;
    let counts_per_torque = sdo_i32(sd, index, layout.counts_per_torque_sub()).await?;
    let mut max_counts = [0i32; 6];
    for (sub, slot) in (layout.max_counts_sub()..).zip(max_counts.iter_mut()) {
        *slot = sdo_i32(sd, index, sub).await?;
    }
    let serial_string = match layout {
        // Informational only (a sensor that does not serve it still works); up to 32 bytes,
        // NUL padding dropped.
        CalibrationLayout::Ati2040 => sdo::<heapless08::Vec<u8, 32>>(sd, index, 0x01)
            .await
            .ok()
            .map(|raw| {
                let mut s = SerialString::default();
                for &b in raw.iter().filter(|b| **b != 0) {
                    let _ = s.push(b);
                }
                s
            }),
        CalibrationLayout::Axia2021 => None,
    };
    Ok(SensorInfoPart {
        layout,
        force_unit_code,
        torque_unit_code,
        counts_per_force,
        counts_per_torque,
        max_counts,
        serial_string,
    })
}

pub(super) struct SensorInfoPart {
    pub(super) layout: CalibrationLayout,
    pub(super) force_unit_code: u8,
    pub(super) torque_unit_code: u8,
    pub(super) counts_per_force: i32,
    pub(super) counts_per_torque: i32,
    pub(super) max_counts: [i32; 6],
    pub(super) serial_string: Option<SerialString>,
}

pub(super) fn is_ati(sd: &PreOpRef<'_>) -> bool {
    let id = sd.identity();
    id.vendor_id == ATI_VENDOR_ID && id.product_id == ATI_PRODUCT_CODE
}
