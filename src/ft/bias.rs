//! The bias (tare) sequencer: raise Control 1's bias bit for a configured number of cycles, then
//! clear it.

use core::fmt;

/// ATI's recommended bias pulse: about 10 cycles.
pub const DEFAULT_BIAS_CYCLES: u16 = 10;

/// A bias sequencer built with zero cycles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BiasCyclesError;

impl fmt::Display for BiasCyclesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("bias sequencer: the bias bit must be held for at least one cycle")
    }
}

impl core::error::Error for BiasCyclesError {}

/// Holds the bias bit high for `cycles` consecutive process-data cycles after each
/// [`BiasSequencer::request`], then low. A request while a pulse is running restarts it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BiasSequencer {
    cycles: u16,
    remaining: u16,
}

impl BiasSequencer {
    /// A sequencer holding the bit for `cycles` ≥ 1 cycles.
    ///
    /// ```
    /// use endoctl::ft::BiasSequencer;
    /// let mut bias = BiasSequencer::new(2)?;
    /// bias.request();
    /// assert_eq!([bias.step(), bias.step(), bias.step()], [true, true, false]);
    /// # Ok::<(), endoctl::ft::BiasCyclesError>(())
    /// ```
    pub const fn new(cycles: u16) -> Result<Self, BiasCyclesError> {
        if cycles == 0 {
            return Err(BiasCyclesError);
        }
        Ok(Self {
            cycles,
            remaining: 0,
        })
    }

    /// Starts (or restarts) a bias pulse at the next [`BiasSequencer::step`].
    pub fn request(&mut self) {
        self.remaining = self.cycles;
    }

    /// The bias bit for this cycle; call exactly once per process-data cycle.
    pub fn step(&mut self) -> bool {
        if self.remaining == 0 {
            return false;
        }
        self.remaining -= 1;
        true
    }

    /// A pulse is under way (the next [`BiasSequencer::step`] returns `true`).
    pub const fn is_active(&self) -> bool {
        self.remaining > 0
    }

    /// The configured pulse length, cycles.
    pub const fn cycles(&self) -> u16 {
        self.cycles
    }
}

impl Default for BiasSequencer {
    /// [`DEFAULT_BIAS_CYCLES`] cycles.
    fn default() -> Self {
        Self {
            cycles: DEFAULT_BIAS_CYCLES,
            remaining: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pulse_length_and_restart() {
        assert_eq!(BiasSequencer::new(0), Err(BiasCyclesError));
        let mut b = BiasSequencer::default();
        assert!(!b.step());
        b.request();
        let high = (0..30).filter(|_| b.step()).count();
        assert_eq!(high, 10);
        b.request();
        for _ in 0..5 {
            assert!(b.step());
        }
        b.request();
        let high = (0..30).filter(|_| b.step()).count();
        assert_eq!(high, 10);
        assert!(!b.is_active());
    }
}
