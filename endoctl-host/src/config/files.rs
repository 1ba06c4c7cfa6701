//! `[workflow] files` and `[[workflow.file_spec]]` → the procedure's [`StationFile`]s: each name
//! a ProTaper preset or a spec of this file, specs checked and unique; and, unless
//! `[controller.file_model]` gives one model for all of them, each file's own deflection model.

use endoctl::deflection::{FileModel, FileSequence, MAX_FILES};
use endoctl::host::sim::canal::{FileSpec, PROTAPER};

use super::error::{ConfigError, Problem};
use super::file::RawWorkflow;
use super::station::StationFile;
use super::validate::At;

/// The files of the procedure, in order.
pub(crate) fn files(raw: &RawWorkflow) -> Result<Vec<StationFile>, ConfigError> {
    let at = At("workflow");
    let mut known: Vec<StationFile> = PROTAPER
        .iter()
        .map(|f| StationFile {
            name: f.name.to_owned(),
            tip_diameter_mm: f.tip_diameter_mm,
            taper: f.taper,
            taper_change: f.taper_change,
            max_diameter_mm: f.max_diameter_mm,
        })
        .collect();
    for (i, s) in raw.file_spec.iter().enumerate() {
        let table = format!("workflow.file_spec[{i}]");
        let sp = At(&table);
        if s.name.trim().is_empty() {
            return Err(sp.err(
                "name",
                Problem::Choice {
                    expected: "a non-empty name",
                },
            ));
        }
        if known.iter().any(|k| k.name == s.name) {
            return Err(sp.err(
                "name",
                Problem::Duplicate {
                    name: s.name.clone(),
                },
            ));
        }
        let file = StationFile {
            name: s.name.clone(),
            tip_diameter_mm: sp.positive("tip_diameter_mm", s.tip_diameter_mm)?,
            taper: sp.non_negative("taper", s.taper)?,
            taper_change: sp.finite("taper_change", s.taper_change)?,
            max_diameter_mm: sp.positive("max_diameter_mm", s.max_diameter_mm)?,
        };
        if !(file.max_diameter_mm >= file.tip_diameter_mm) {
            return Err(sp.err(
                "max_diameter_mm",
                Problem::Compare {
                    relation: ">=",
                    got: file.max_diameter_mm,
                    other: "tip_diameter_mm",
                    limit: file.tip_diameter_mm,
                },
            ));
        }
        known.push(file);
    }
    if raw.files.is_empty() {
        return Err(at.err(
            "files",
            Problem::Choice {
                expected: "at least one file, e.g. [\"S1\", \"S2\", \"F1\"]",
            },
        ));
    }
    raw.files
        .iter()
        .enumerate()
        .map(|(i, name)| {
            known
                .iter()
                .find(|k| &k.name == name)
                .cloned()
                .ok_or_else(|| {
                    at.err(
                        format!("files[{i}]"),
                        Problem::UnknownName {
                            got: name.clone(),
                            known: known
                                .iter()
                                .map(|k| k.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", "),
                        },
                    )
                })
        })
        .collect()
}

/// One deflection model per file, in the procedure's order: the library's ProTaper S1 fit
/// ([`FileModel::protaper_s1`]) scaled by the file's bending stiffness relative to S1's,
/// (D_S1 / D_file)⁴ at mid-length ([`FileSpec::deflection_model`], the simulation's plant law),
/// so S1 keeps the fit itself and a thicker file deflects less under the same force. More files
/// than [`MAX_FILES`] is an error at `workflow.files`.
pub(crate) fn models(files: &[StationFile]) -> Result<FileSequence<f64>, ConfigError> {
    let at = At("workflow");
    if files.len() > MAX_FILES {
        return Err(at.err(
            "files",
            Problem::OutOfRange {
                got: files.len() as f64,
                min: 1.0,
                max: MAX_FILES as f64,
            },
        ));
    }
    let models = files
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let spec = FileSpec {
                name: "",
                tip_diameter_mm: f.tip_diameter_mm,
                taper: f.taper,
                taper_change: f.taper_change,
                max_diameter_mm: f.max_diameter_mm,
            };
            spec.deflection_model()
                .map_err(|e| at.err(format!("files[{i}]"), Problem::Library(e.to_string())))
        })
        .collect::<Result<Vec<FileModel<f64>>, _>>()?;
    FileSequence::new(&models).map_err(|e| at.err("files", Problem::Library(e.to_string())))
}
