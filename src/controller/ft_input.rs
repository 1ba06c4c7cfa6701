//! The F/T layer's output as the controller's input: [`FtSample::to_controller_input`] and
//! `From<FtSample>` for `Option<WrenchSample>`. The conversion lives on the controller side so that
//! the F/T layer (`crate::ft`) never imports from the controller above it.

use super::WrenchSample;
use crate::ft::{FtFault, FtSample};
use crate::num::Real;

impl<T: Real> FtSample<T> {
    /// The controller's input for this sample:
    /// - valid → the reading;
    /// - saturated or at full scale → the reading as read with `saturated` set (F6: the
    ///   controller halts; the value is never clipped into a "max force");
    /// - sensor fault → the reading with `fault` set (F6);
    /// - stale, undecodable or not received → `None`, which the controller treats as missing
    ///   data (F1: hold, then halt).
    ///
    /// ```
    /// use endoctl::ft::{AtiDecoder, AtiInputs, AtiScaling, AtiStatus, ForceUnit, TorqueUnit};
    /// use endoctl::Instant;
    /// let scaling = AtiScaling::<f64>::new(1_000_000, 1_000_000, ForceUnit::Newton, TorqueUnit::NewtonMetre)?;
    /// let mut dec = AtiDecoder::new(scaling);
    /// let image = AtiInputs { counts: [0, 0, -400_000, 0, 0, 0], status: AtiStatus::from_raw(0), sample_counter: 1 }.encode();
    /// let input = dec.decode(Instant::from_micros(2_000), &image).to_controller_input().unwrap();
    /// assert_eq!((input.raw.force.z, input.saturated, input.fault), (-0.4, false, false));
    /// # Ok::<(), endoctl::ft::ScalingError>(())
    /// ```
    pub fn to_controller_input(&self) -> Option<WrenchSample<T>> {
        let raw = self.wrench?;
        let status = self.status.unwrap_or_default();
        match self.fault {
            None => Some(WrenchSample {
                raw,
                at: self.at,
                saturated: false,
                fault: false,
            }),
            Some(FtFault::Saturated { .. } | FtFault::FullScale { .. }) => Some(WrenchSample {
                raw,
                at: self.at,
                saturated: true,
                fault: status.faulted(),
            }),
            Some(FtFault::SensorFault { .. }) => Some(WrenchSample {
                raw,
                at: self.at,
                saturated: status.saturated(),
                fault: true,
            }),
            Some(_) => None,
        }
    }
}

impl<T: Real> From<FtSample<T>> for Option<WrenchSample<T>> {
    fn from(sample: FtSample<T>) -> Self {
        sample.to_controller_input()
    }
}
