//! The files of one procedure, in order, each with its own deflection model: a fixed-capacity,
//! `Copy` list ([`FileSequence`]) that the controller indexes by the workflow's file index
//! (docs/table-vi.md). No allocation; an empty or over-full list is refused.

use super::{DeflectionError, FileModel};
use crate::num::Real;

/// Most files one procedure can hold (the ProTaper Universal sequence S1 … F5 has eight).
pub const MAX_FILES: usize = 8;

/// One [`FileModel`] per file of a procedure, in the order the dentist uses them (1 to
/// [`MAX_FILES`] models; every model is valid, as a [`FileModel`] always is).
///
/// [`get`](Self::get) past the last file gives the last file's model, the way a procedure that
/// goes on with its last file does.
///
/// ```
/// use endoctl::deflection::{FileModel, FileSequence};
/// let s1 = FileModel::<f64>::protaper_s1();
/// let s2 = s1.scaled(0.5).unwrap();
/// let files = FileSequence::new(&[s1, s2]).unwrap();
/// assert_eq!((files.len(), files.get(1), files.get(7)), (2, &s2, &s2));
/// assert!(FileSequence::<f64>::new(&[]).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FileSequence<T: Real> {
    /// The models; slots from `len` on repeat the last model.
    models: [FileModel<T>; MAX_FILES],
    /// Number of files, 1 ..= [`MAX_FILES`].
    len: usize,
}

impl<T: Real> FileSequence<T> {
    /// One file for the whole procedure (every index gives `model`).
    pub fn single(model: FileModel<T>) -> Self {
        Self {
            models: [model; MAX_FILES],
            len: 1,
        }
    }

    /// The files `models` in order. Refused ([`DeflectionError::InvalidModel`] with field
    /// `"files"` and the count as value): no model, or more than [`MAX_FILES`].
    pub fn new(models: &[FileModel<T>]) -> Result<Self, DeflectionError> {
        let (Some(first), true) = (models.first(), models.len() <= MAX_FILES) else {
            return Err(DeflectionError::InvalidModel {
                field: "files",
                value: models.len() as f32,
            });
        };
        let mut out = Self::single(*first);
        let mut last = *first;
        for (k, slot) in out.models.iter_mut().enumerate() {
            if let Some(m) = models.get(k) {
                last = *m;
            }
            *slot = last;
        }
        out.len = models.len();
        Ok(out)
    }

    /// Number of files (≥ 1).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: a sequence holds at least one file.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The model of file `index` (0-based); past the last file, the last file's.
    pub fn get(&self, index: usize) -> &FileModel<T> {
        // Slots from `len` on repeat the last file, and the array's own last slot is one of them.
        let [.., last] = &self.models;
        self.models.get(index).unwrap_or(last)
    }

    /// The files' models in order.
    pub fn as_slice(&self) -> &[FileModel<T>] {
        self.models.get(..self.len).unwrap_or(&[])
    }
}

impl<T: Real> FileSequence<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            models: [FileModel::blank(); MAX_FILES],
            len: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sequence_holds_one_to_max_files_and_clamps_past_the_last() {
        let s1 = FileModel::<f64>::protaper_s1();
        let many = [s1; MAX_FILES + 1];
        assert_eq!(
            FileSequence::new(&many),
            Err(DeflectionError::InvalidModel {
                field: "files",
                value: 9.0
            })
        );
        let full = FileSequence::new(&many[..MAX_FILES]).unwrap();
        assert_eq!(full.len(), MAX_FILES);
        let models: std::vec::Vec<_> = (1..=3)
            .map(|k| s1.scaled(1.0 / f64::from(k)).unwrap())
            .collect();
        let seq = FileSequence::new(&models).unwrap();
        assert_eq!(seq.as_slice(), &models[..]);
        for (k, m) in models.iter().enumerate() {
            assert_eq!(seq.get(k), m);
        }
        assert_eq!(seq.get(3), &models[2]);
        assert_eq!(seq.get(usize::MAX), &models[2]);
        let one = FileSequence::single(s1);
        assert_eq!((one.len(), one.get(5), one.is_empty()), (1, &s1, false));
        assert_eq!(FileSequence::new(&[s1]).unwrap(), one);
    }
}
