//! The per-cycle ATI EtherCAT decoder: input image → [`FtSample`] with status, full-scale and
//! freshness checks.

use core::fmt;

use super::ati_pdo::{AtiInputs, INPUT_LEN};
use super::ati_scaling::AtiScaling;
use super::sample::{FtFault, FtSample};
use super::sequence::SampleSequence;
use crate::num::Real;
use crate::time::Instant;

/// Max counts that cannot be used (must be > 0 on every axis).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MaxCountsError {
    /// Axis 0–5 (Fx … Tz).
    pub axis: u8,
    /// The value read.
    pub value: i32,
}

impl MaxCountsError {
    /// Every axis's max counts must be > 0; the first that is not is the error. Shared by the
    /// EtherCAT and Net F/T decoders.
    pub(crate) fn check(max_counts: &[i32; 6]) -> Result<(), Self> {
        for (axis, &value) in (0u8..).zip(max_counts.iter()) {
            if value <= 0 {
                return Err(MaxCountsError { axis, value });
            }
        }
        Ok(())
    }
}

impl fmt::Display for MaxCountsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "max counts of axis {} must be positive, got {}",
            self.axis, self.value
        )
    }
}

impl core::error::Error for MaxCountsError {}

/// Decodes each cycle's input image. Order of checks: image length, status fault (bits 31, 29,
/// 28), saturation (bit 30), full scale (|counts| ≥ max counts, if configured), then freshness
/// (the counter must advance). The counter is tracked on every decodable image, faulted or not.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AtiDecoder<T: Real> {
    scaling: AtiScaling<T>,
    max_counts: Option<[i32; 6]>,
    sequence: SampleSequence,
}

impl<T: Real> AtiDecoder<T> {
    /// A decoder with the sensor's scaling and no full-scale check.
    ///
    /// ```
    /// use endoctl::ft::{AtiDecoder, AtiScaling, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f32>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let dec = AtiDecoder::new(s);
    /// assert_eq!(dec.scaling().counts_per_force(), 1_000_000);
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub const fn new(scaling: AtiScaling<T>) -> Self {
        Self {
            scaling,
            max_counts: None,
            sequence: SampleSequence::new(),
        }
    }

    /// The same decoder flagging a channel at or beyond `max_counts` (per axis, > 0) as full
    /// scale (F6).
    ///
    /// ```
    /// use endoctl::ft::{AtiDecoder, AtiScaling, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(1, 1, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// assert!(AtiDecoder::new(s).with_max_counts([20, 20, 60, 1, 1, 1]).is_ok());
    /// assert!(AtiDecoder::new(s).with_max_counts([20, 0, 60, 1, 1, 1]).is_err());
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn with_max_counts(self, max_counts: [i32; 6]) -> Result<Self, MaxCountsError> {
        MaxCountsError::check(&max_counts)?;
        Ok(Self {
            max_counts: Some(max_counts),
            ..self
        })
    }

    /// The scaling in use.
    pub const fn scaling(&self) -> &AtiScaling<T> {
        &self.scaling
    }

    /// Forgets the last sample counter (after the sensor was re-initialized).
    pub fn reset(&mut self) {
        self.sequence.reset();
    }

    /// Decodes one 32-byte input image received at `now`.
    ///
    /// ```
    /// use endoctl::ft::{AtiDecoder, AtiInputs, AtiScaling, AtiStatus, FtFault, ForceUnit, TorqueUnit};
    /// use endoctl::Instant;
    /// let s = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let mut dec = AtiDecoder::new(s);
    /// let mut img = AtiInputs { counts: [0, 0, 0, 0, 0, 2_000], status: AtiStatus::from_raw(0), sample_counter: 5 };
    /// assert_eq!(dec.decode(Instant::ZERO, &img.encode()).valid_wrench().unwrap().torque.z, 2.0); // N·mm
    /// assert!(matches!(dec.decode(Instant::ZERO, &img.encode()).fault, Some(FtFault::Stale(_)))); // F1
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn decode(&mut self, now: Instant, image: &[u8]) -> FtSample<T> {
        let inputs = match AtiInputs::decode(image) {
            Ok(inputs) => inputs,
            // An image fails to decode only on its length (PdoError::Length).
            Err(_) => {
                let fault = FtFault::Decode {
                    expected: INPUT_LEN,
                    got: image.len(),
                };
                return FtSample::link_fault(now, fault);
            }
        };
        self.decode_inputs(now, &inputs)
    }

    /// As [`AtiDecoder::decode`], from an already decoded image.
    ///
    /// ```
    /// use endoctl::ft::{AtiDecoder, AtiInputs, AtiScaling, AtiStatus, FtFault, ForceUnit, TorqueUnit};
    /// let s = AtiScaling::<f64>::new(1, 1, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let inputs = AtiInputs { counts: [0; 6], status: AtiStatus::from_raw(1 << 31), sample_counter: 1 };
    /// let sample = AtiDecoder::new(s).decode_inputs(endoctl::Instant::ZERO, &inputs);
    /// assert_eq!(sample.fault, Some(FtFault::SensorFault { status: 1 << 31 })); // F6
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn decode_inputs(&mut self, now: Instant, inputs: &AtiInputs) -> FtSample<T> {
        let fresh = self.sequence.observe(inputs.sample_counter);
        let status = inputs.status;
        let full_scale = self.max_counts.and_then(|max| {
            (0u8..)
                .zip(inputs.counts.iter().zip(max.iter()))
                .find(|(_, (c, m))| c.unsigned_abs() >= m.unsigned_abs())
                .map(|(axis, (&counts, &max))| FtFault::FullScale { axis, counts, max })
        });
        let fault = if status.faulted() {
            Some(FtFault::SensorFault {
                status: status.raw(),
            })
        } else if status.saturated() {
            Some(FtFault::Saturated {
                status: status.raw(),
            })
        } else if full_scale.is_some() {
            full_scale
        } else {
            fresh.err().map(FtFault::Stale)
        };
        let (force, torque) = self.scaling.to_si(&inputs.counts);
        FtSample::from_si(now, force, torque, inputs.sample_counter, status, fault)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ft::{AtiStatus, ForceUnit, SequenceError, TorqueUnit};

    fn decoder() -> AtiDecoder<f64> {
        AtiDecoder::new(
            AtiScaling::new(
                1_000_000,
                1_000_000,
                ForceUnit::Newton,
                TorqueUnit::NewtonMetre,
            )
            .unwrap(),
        )
    }

    fn image(counts: [i32; 6], status: u32, counter: u32) -> [u8; 32] {
        AtiInputs {
            counts,
            status: AtiStatus::from_raw(status),
            sample_counter: counter,
        }
        .encode()
    }

    #[test]
    fn torque_is_converted_to_newton_millimetres() {
        let mut d = decoder();
        let s = d.decode(
            Instant::ZERO,
            &image([1_000_000, 0, 0, 0, -12_000, 0], 0, 1),
        );
        let w = s.valid_wrench().unwrap();
        assert_eq!(w.force.x, 1.0);
        assert!((w.torque.y - -12.0).abs() < 1e-12); // −0.012 N·m = −12 N·mm
    }

    // F6
    #[test]
    fn saturation_and_fault_invalidate_without_clipping() {
        let mut d = decoder();
        let s = d.decode(
            Instant::ZERO,
            &image([90_000_000, 0, 0, 0, 0, 0], 1 << 30, 1),
        );
        assert_eq!(s.fault, Some(FtFault::Saturated { status: 1 << 30 }));
        assert_eq!(s.wrench.unwrap().force.x, 90.0);
        let input = s.to_controller_input().unwrap();
        assert!(input.saturated && !input.fault);
        let s = d.decode(Instant::ZERO, &image([0; 6], 1 << 31, 2));
        let input = s.to_controller_input().unwrap();
        assert!(input.fault && !input.saturated);
        let s = d.decode(Instant::ZERO, &image([0; 6], 1 << 28, 3));
        assert!(s.to_controller_input().unwrap().fault);
        let mut d = decoder().with_max_counts([20, 20, 60, 1, 1, 1]).unwrap();
        let s = d.decode(Instant::ZERO, &image([0, -20, 0, 0, 0, 0], 0, 1));
        assert_eq!(
            s.fault,
            Some(FtFault::FullScale {
                axis: 1,
                counts: -20,
                max: 20
            })
        );
        assert!(s.to_controller_input().unwrap().saturated);
    }

    // F1
    #[test]
    fn stuck_counter_is_stale_and_missing_for_the_controller() {
        let mut d = decoder();
        assert!(d.decode(Instant::ZERO, &image([0; 6], 0, 7)).is_valid());
        let s = d.decode(Instant::ZERO, &image([0; 6], 0, 7));
        assert_eq!(
            s.fault,
            Some(FtFault::Stale(SequenceError::Stuck { counter: 7 }))
        );
        assert_eq!(s.to_controller_input(), None);
        assert!(d.decode(Instant::ZERO, &image([0; 6], 0, 8)).is_valid());
        let s = d.decode(Instant::ZERO, &[0u8; 12]);
        assert!(matches!(s.fault, Some(FtFault::Decode { got: 12, .. })));
        assert_eq!(s.wrench, None);
    }
}
