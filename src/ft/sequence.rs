//! Freshness from a wrapping sample counter (F1): a reading whose counter did not advance is
//! stale.

use core::fmt;

/// Why a counter value is not a new sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SequenceError {
    /// The counter did not advance: the sensor sent the same sample again (F1).
    Stuck {
        /// The repeated counter value.
        counter: u32,
    },
    /// The counter went backwards (more than half the counter range ahead, modulo 2³²): a
    /// sensor reset or a reordered record; treated as stale (F1).
    Backwards {
        /// The last accepted counter.
        previous: u32,
        /// The counter received.
        counter: u32,
    },
}

impl fmt::Display for SequenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stuck { counter } => write!(f, "sample counter stuck at {counter}"),
            Self::Backwards { previous, counter } => {
                write!(f, "sample counter went back from {previous} to {counter}")
            }
        }
    }
}

impl core::error::Error for SequenceError {}

/// Tracks a u32 sample counter that increments per new sample and wraps at 2³².
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SampleSequence {
    last: Option<u32>,
}

impl SampleSequence {
    /// A tracker that has seen no sample yet.
    ///
    /// ```
    /// use endoctl::ft::{SampleSequence, SequenceError};
    /// let mut seq = SampleSequence::new();
    /// assert_eq!(seq.observe(u32::MAX), Ok(None)); // first sample
    /// assert_eq!(seq.observe(1), Ok(Some(2)));     // wrapped, two samples later
    /// assert_eq!(seq.observe(1), Err(SequenceError::Stuck { counter: 1 }));
    /// ```
    pub const fn new() -> Self {
        Self { last: None }
    }

    /// Accepts `counter` if it advanced: `Ok(None)` for the first sample, `Ok(Some(n))` with the
    /// advance n ≥ 1 (n > 1: samples were skipped) otherwise. A refused counter leaves the
    /// tracker unchanged, except that a backwards jump re-synchronizes on the new value so that
    /// the following sample is judged against it.
    pub fn observe(&mut self, counter: u32) -> Result<Option<u32>, SequenceError> {
        let Some(previous) = self.last else {
            self.last = Some(counter);
            return Ok(None);
        };
        let advance = counter.wrapping_sub(previous);
        if advance == 0 {
            return Err(SequenceError::Stuck { counter });
        }
        self.last = Some(counter);
        if advance > u32::MAX / 2 {
            return Err(SequenceError::Backwards { previous, counter });
        }
        Ok(Some(advance))
    }

    /// The last accepted counter.
    pub const fn last(&self) -> Option<u32> {
        self.last
    }

    /// Forgets the last counter (after a re-initialization of the sensor).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_stuck_backwards() {
        let mut s = SampleSequence::new();
        assert_eq!(s.observe(10), Ok(None));
        assert_eq!(s.observe(11), Ok(Some(1)));
        assert_eq!(s.observe(11), Err(SequenceError::Stuck { counter: 11 }));
        assert_eq!(s.observe(14), Ok(Some(3)));
        assert_eq!(
            s.observe(5),
            Err(SequenceError::Backwards {
                previous: 14,
                counter: 5
            })
        );
        assert_eq!(s.observe(6), Ok(Some(1)));
        s.reset();
        assert_eq!(s.last(), None);
        assert_eq!(s.observe(6), Ok(None));
        let mut w = SampleSequence::new();
        w.observe(u32::MAX - 1).unwrap();
        assert_eq!(w.observe(0), Ok(Some(2)));
    }
}
