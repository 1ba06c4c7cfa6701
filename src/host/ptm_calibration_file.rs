//! The calibration file of one PTM unit (std only): a [`UnitCalibration<f64>`] as TOML, written
//! by [`to_toml`] and read back by [`from_toml`] (`docs/ptm-calibration.md` has a full example).
//!
//! ```toml
//! [unit]
//! serial = 1042
//! date = "2026-12-18"          # UTC, YYYY-MM-DD
//! [geometry]
//! anchors_mm = [[x, y, z], ...] # 6 points a_i in the calibrated {A}, mm
//! bases_mm = [[x, y, z], ...]   # 6 points b_i in {B}, mm
//! [reading]                     # raw_i = o_i + g_i d_i + c_i (d_i − m_i)²
//! offset_mm = [...]             # 6 × o_i, mm
//! gain = [...]                  # 6 × g_i (> 0)
//! quadratic_per_mm = [...]      # 6 × c_i, 1/mm
//! reference_mm = [...]          # 6 × m_i, mm
//! [fit]
//! residual_mm = 0.0034
//! poses = 64
//! ```
//!
//! Numbers are written with Rust's shortest round-trip representation (`{:?}`), so a file read
//! back gives the same bits. Reading refuses an unknown or missing key, a wrong array length, a
//! non-finite number (TOML `nan`, `inf`), a non-positive gain, a date that is not a real day from
//! 2000 to 9999, points [`Geometry::new`] refuses and anything [`UnitCalibration::validate`]
//! refuses; every error names the key.

use std::fmt::{self, Write as _};
use std::format;
use std::string::String;
use std::vec::Vec;

use nalgebra::Vector3;
use serde::Deserialize;

use crate::ptm::calibration::{CalibrationDate, CalibrationError, ReadingModel, UnitCalibration};
use crate::ptm::{Geometry, PtmError, STRINGS};

/// Why [`from_toml`] refused a calibration file. Keys are written as `[table] key` with a
/// 0-based index where one element is meant.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum CalibrationFileError {
    /// Not TOML, or not the file's shape: an unknown or missing key, a wrong type. The parser's
    /// message (it names the key) and where it is (1-based line and column), if known.
    Toml {
        /// The parser's message.
        message: String,
        /// 1-based line and column of the offending text.
        at: Option<(usize, usize)>,
    },
    /// An array with the wrong number of elements.
    Length {
        /// The key, e.g. `[reading] gain` or `[geometry] anchors_mm[3]`.
        key: &'static str,
        /// For a point of the geometry, its index; else `None`.
        point: Option<usize>,
        /// Elements found.
        found: usize,
        /// Elements expected (6, or 3 for a point).
        expected: usize,
    },
    /// A NaN or infinite number.
    NotFinite {
        /// The key.
        key: &'static str,
        /// The index of the element (the point's, for the geometry), `None` for a scalar.
        index: Option<usize>,
    },
    /// A number that must be positive (a gain) or non-negative (the residual) is not.
    OutOfRange {
        /// The key.
        key: &'static str,
        /// The index of the element, `None` for a scalar.
        index: Option<usize>,
        /// The value found.
        value: f64,
    },
    /// `[unit] date` is not YYYY-MM-DD of a real day from 2000 to 9999.
    Date {
        /// The text found.
        text: String,
    },
    /// The points were refused by [`Geometry::new`].
    Geometry(PtmError),
    /// The calibration was refused by [`UnitCalibration::validate`].
    Calibration(CalibrationError),
}

impl fmt::Display for CalibrationFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = |index: &Option<usize>| index.map(|i| format!("[{i}]")).unwrap_or_default();
        match self {
            Self::Toml { message, at } => match at {
                Some((line, column)) => write!(
                    f,
                    "calibration file, line {line} column {column}: {}",
                    message.trim()
                ),
                None => write!(f, "calibration file: {}", message.trim()),
            },
            Self::Length {
                key,
                point,
                found,
                expected,
            } => write!(f, "{key}{}: {found} values, expected {expected}", at(point)),
            Self::NotFinite { key, index } => write!(f, "{key}{}: must be finite", at(index)),
            Self::OutOfRange { key, index, value } => {
                let what = if *key == GAIN { "positive" } else { "≥ 0" };
                write!(f, "{key}{}: must be {what} (is {value})", at(index))
            }
            Self::Date { text } => write!(
                f,
                "[unit] date: {text:?} is not a day YYYY-MM-DD from 2000 to 9999"
            ),
            Self::Geometry(e) => write!(f, "[geometry]: {e}"),
            Self::Calibration(e) => write!(f, "calibration refused: {e}"),
        }
    }
}

impl std::error::Error for CalibrationFileError {}

const ANCHORS: &str = "[geometry] anchors_mm";
const BASES: &str = "[geometry] bases_mm";
const OFFSET: &str = "[reading] offset_mm";
const GAIN: &str = "[reading] gain";
const QUADRATIC: &str = "[reading] quadratic_per_mm";
const REFERENCE: &str = "[reading] reference_mm";
const RESIDUAL: &str = "[fit] residual_mm";

/// The file's shape (arrays as vectors so that a wrong length is reported with its key).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    unit: UnitTable,
    geometry: GeometryTable,
    reading: ReadingTable,
    fit: FitTable,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitTable {
    serial: u32,
    date: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryTable {
    anchors_mm: Vec<Vec<f64>>,
    bases_mm: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReadingTable {
    offset_mm: Vec<f64>,
    gain: Vec<f64>,
    quadratic_per_mm: Vec<f64>,
    reference_mm: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FitTable {
    residual_mm: f64,
    poses: u32,
}

/// `xs` as a TOML array, each number in its shortest round-trip form.
fn array(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

fn points(ps: &[Vector3<f64>; STRINGS]) -> String {
    let mut s = String::from("[\n");
    for p in ps {
        let _ = writeln!(s, "  {},", array(&[p.x, p.y, p.z]));
    }
    s.push(']');
    s
}

/// The calibration file of `cal` (module docs): commented TOML whose numbers read back
/// bit-exactly.
///
/// ```
/// use endoctl::host::ptm_calibration_file::{from_toml, to_toml};
/// use endoctl::ptm::{Geometry, calibration::{CalibrationDate, ReadingModel, UnitCalibration}};
/// let cal = UnitCalibration { serial: 1042, date: CalibrationDate::new(2026, 12, 18).unwrap(),
///     geometry: Geometry::<f64>::posterior(), reading: ReadingModel::identity(),
///     residual_mm: 0.0034, poses: 64 };
/// let text = to_toml(&cal);
/// assert!(text.contains("serial = 1042") && text.contains("date = \"2026-12-18\""));
/// assert_eq!(from_toml(&text).unwrap(), cal);
/// ```
pub fn to_toml(cal: &UnitCalibration<f64>) -> String {
    let r = &cal.reading;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# PTM unit calibration (endoctl::host::ptm_calibration_file, docs/ptm-calibration.md).\n\
         # A controller refuses it for a unit with another serial number.\n\
         \n\
         [unit]\n\
         serial = {}\n\
         # UTC day of the calibration.\n\
         date = \"{}\"\n\
         \n\
         # The calibrated geometry, mm: anchors a_i in the calibrated bite-block frame {{A}},\n\
         # string exits b_i in the PTM base frame {{B}}, strings s1..s6 in order.\n\
         [geometry]\n\
         anchors_mm = {}\n\
         bases_mm = {}\n\
         \n\
         # The potentiometers' reading model, raw_i = o_i + g_i d_i + c_i (d_i - m_i)^2,\n\
         # d_i the geometric length (mm); one value per string s1..s6.\n\
         [reading]\n\
         # o_i, mm\n\
         offset_mm = {}\n\
         # g_i, dimensionless (> 0)\n\
         gain = {}\n\
         # c_i, 1/mm\n\
         quadratic_per_mm = {}\n\
         # m_i, mm (the nominal lengths at the nominal pose)\n\
         reference_mm = {}\n\
         \n\
         # The identification: RMS reading residual (mm) and the number of poses.\n\
         [fit]\n\
         residual_mm = {:?}\n\
         poses = {}",
        cal.serial,
        cal.date,
        points(cal.geometry.anchors()),
        points(cal.geometry.bases()),
        array(&r.offset_mm),
        array(&r.gain),
        array(&r.quadratic_per_mm),
        array(&r.reference_mm),
        cal.residual_mm,
        cal.poses,
    );
    s
}

/// 1-based line and column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn six(key: &'static str, xs: &[f64]) -> Result<[f64; STRINGS], CalibrationFileError> {
    let out: [f64; STRINGS] = xs.try_into().map_err(|_| CalibrationFileError::Length {
        key,
        point: None,
        found: xs.len(),
        expected: STRINGS,
    })?;
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(CalibrationFileError::NotFinite {
            key,
            index: Some(i),
        });
    }
    Ok(out)
}

fn six_points(
    key: &'static str,
    ps: &[Vec<f64>],
) -> Result<[Vector3<f64>; STRINGS], CalibrationFileError> {
    if ps.len() != STRINGS {
        return Err(CalibrationFileError::Length {
            key,
            point: None,
            found: ps.len(),
            expected: STRINGS,
        });
    }
    let mut out = [Vector3::zeros(); STRINGS];
    for (i, (o, p)) in out.iter_mut().zip(ps).enumerate() {
        let [x, y, z]: [f64; 3] =
            p.as_slice()
                .try_into()
                .map_err(|_| CalibrationFileError::Length {
                    key,
                    point: Some(i),
                    found: p.len(),
                    expected: 3,
                })?;
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(CalibrationFileError::NotFinite {
                key,
                index: Some(i),
            });
        }
        *o = Vector3::new(x, y, z);
    }
    Ok(out)
}

/// `YYYY-MM-DD` of a real day, else `None`.
fn parse_date(text: &str) -> Option<CalibrationDate> {
    let b = text.as_bytes();
    let digits =
        |r: core::ops::Range<usize>| b.get(r).is_some_and(|d| d.iter().all(u8::is_ascii_digit));
    if b.len() != 10 || b.get(4) != Some(&b'-') || b.get(7) != Some(&b'-') {
        return None;
    }
    if !(digits(0..4) && digits(5..7) && digits(8..10)) {
        return None;
    }
    let year = text.get(0..4)?.parse().ok()?;
    let month = text.get(5..7)?.parse().ok()?;
    let day = text.get(8..10)?.parse().ok()?;
    CalibrationDate::new(year, month, day)
}

/// Reads a calibration file (module docs for what is refused).
///
/// ```
/// use endoctl::host::ptm_calibration_file::{from_toml, to_toml};
/// use endoctl::ptm::{Geometry, calibration::{CalibrationDate, ReadingModel, UnitCalibration}};
/// let cal = UnitCalibration { serial: 7, date: CalibrationDate::new(2026, 1, 2).unwrap(),
///     geometry: Geometry::<f64>::posterior(), reading: ReadingModel::identity(),
///     residual_mm: 0.003, poses: 48 };
/// let bad = to_toml(&cal).replace("gain = [1.0,", "gain = [-1.0,");
/// let e = from_toml(&bad).unwrap_err();
/// assert!(e.to_string().starts_with("[reading] gain[0]: must be positive"), "{e}");
/// ```
pub fn from_toml(text: &str) -> Result<UnitCalibration<f64>, CalibrationFileError> {
    let file: File = toml::from_str(text).map_err(|e| CalibrationFileError::Toml {
        message: String::from(e.message()),
        at: e.span().map(|s| line_column(text, s.start)),
    })?;
    let date = parse_date(&file.unit.date).ok_or_else(|| CalibrationFileError::Date {
        text: file.unit.date.clone(),
    })?;
    let anchors = six_points(ANCHORS, &file.geometry.anchors_mm)?;
    let bases = six_points(BASES, &file.geometry.bases_mm)?;
    let reading = ReadingModel {
        offset_mm: six(OFFSET, &file.reading.offset_mm)?,
        gain: six(GAIN, &file.reading.gain)?,
        quadratic_per_mm: six(QUADRATIC, &file.reading.quadratic_per_mm)?,
        reference_mm: six(REFERENCE, &file.reading.reference_mm)?,
    };
    if let Some((i, g)) = reading.gain.iter().enumerate().find(|(_, g)| !(**g > 0.0)) {
        return Err(CalibrationFileError::OutOfRange {
            key: GAIN,
            index: Some(i),
            value: *g,
        });
    }
    let residual = file.fit.residual_mm;
    if !residual.is_finite() {
        return Err(CalibrationFileError::NotFinite {
            key: RESIDUAL,
            index: None,
        });
    }
    if !(residual >= 0.0) {
        return Err(CalibrationFileError::OutOfRange {
            key: RESIDUAL,
            index: None,
            value: residual,
        });
    }
    let geometry = Geometry::new(anchors, bases).map_err(CalibrationFileError::Geometry)?;
    let cal = UnitCalibration {
        serial: file.unit.serial,
        date,
        geometry,
        reading,
        residual_mm: residual,
        poses: file.fit.poses,
    };
    cal.validate().map_err(CalibrationFileError::Calibration)?;
    Ok(cal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::rng::Noise;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    use crate::ptm::calibration::{CalibrationOptions, CalibrationSample, calibrate};

    /// A calibration from `calibrate` on a synthetic unit (not-round numbers in every field).
    fn calibrated() -> UnitCalibration<f64> {
        let g = Geometry::<f64>::posterior();
        let jig = Isometry3::translation(250.0, 0.0, 200.0);
        let mut n = Noise::new(3);
        let samples: Vec<_> = (0..40)
            .map(|_| {
                let rel = g.nominal_pose()
                    * Isometry3::from_parts(
                        Translation3::new(
                            n.uniform(-8.0, 8.0),
                            n.uniform(-8.0, 8.0),
                            n.uniform(-8.0, 8.0),
                        ),
                        UnitQuaternion::from_euler_angles(
                            n.uniform(-0.15, 0.15),
                            n.uniform(-0.15, 0.15),
                            n.uniform(-0.15, 0.15),
                        ),
                    );
                let raw = g
                    .string_lengths(&rel)
                    .map(|l| 0.1 + 1.002 * l + 1e-4 * (l - 50.0).powi(2) + 0.003 * n.normal());
                CalibrationSample::new(jig * rel.inverse(), raw)
            })
            .collect();
        let o = CalibrationOptions {
            quadratic_half_width_per_mm: 1e-3,
            ..CalibrationOptions::default()
        };
        let cal = calibrate(&samples, &g, &jig, &o).unwrap();
        let date = CalibrationDate::new(2026, 12, 18).unwrap();
        UnitCalibration::new(1042, date, &cal, 40).unwrap()
    }

    fn bits(c: &UnitCalibration<f64>) -> Vec<u64> {
        let mut v = Vec::new();
        for p in c.geometry.anchors().iter().chain(c.geometry.bases()) {
            v.extend(p.iter().map(|x| x.to_bits()));
        }
        let r = &c.reading;
        for xs in [&r.offset_mm, &r.gain, &r.quadratic_per_mm, &r.reference_mm] {
            v.extend(xs.iter().map(|x| x.to_bits()));
        }
        v.push(c.residual_mm.to_bits());
        v
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let cal = calibrated();
        let text = to_toml(&cal);
        let back = from_toml(&text).unwrap();
        assert_eq!(back, cal);
        assert_eq!(bits(&back), bits(&cal));
        assert_eq!(to_toml(&back), text);
        // Awkward values too: tiny, huge, negative zero, subnormal.
        let mut odd = cal;
        odd.reading.quadratic_per_mm = [1e-300, -0.0, 5e-324, 1.0 / 3.0, -2.5e-7, 0.0];
        odd.reading.offset_mm = [1e15, -1e-5, 0.1 + 0.2, 123456.789, -0.0, 7.0];
        let back = from_toml(&to_toml(&odd)).unwrap();
        assert_eq!(bits(&back), bits(&odd));
    }

    fn err(text: &str) -> String {
        from_toml(text).unwrap_err().to_string()
    }

    #[test]
    fn refuses_an_unknown_or_missing_key() {
        let text = to_toml(&calibrated());
        let extra = text.replace("poses = 40", "poses = 40\niterations = 3");
        let e = err(&extra);
        assert!(e.contains("iterations") && e.contains("line"), "{e}");
        let extra_table = format!("{text}\n[extra]\nx = 1\n");
        assert!(err(&extra_table).contains("extra"));
        let missing = text.replace("serial = 1042\n", "");
        assert!(err(&missing).contains("serial"), "{}", err(&missing));
    }

    #[test]
    fn refuses_a_bad_date() {
        let text = to_toml(&calibrated());
        for bad in [
            "2026-02-29",
            "2026-13-01",
            "1999-12-31",
            "2026-1-02",
            "18.12.2026",
        ] {
            let e = from_toml(&text.replace("2026-12-18", bad)).unwrap_err();
            assert_eq!(e, CalibrationFileError::Date { text: bad.into() });
            assert!(e.to_string().starts_with("[unit] date"));
        }
        // A TOML date (not a string) is the wrong type.
        let native = text.replace("\"2026-12-18\"", "2026-12-18");
        assert!(matches!(
            from_toml(&native),
            Err(CalibrationFileError::Toml { .. })
        ));
    }

    #[test]
    fn refuses_a_wrong_array_length() {
        let cal = calibrated();
        let text = to_toml(&cal);
        let g = array(&cal.reading.gain);
        let five = array(&cal.reading.gain[..5]);
        let e = from_toml(&text.replace(&g, &five)).unwrap_err();
        assert_eq!(
            e,
            CalibrationFileError::Length {
                key: GAIN,
                point: None,
                found: 5,
                expected: 6
            }
        );
        assert_eq!(e.to_string(), "[reading] gain: 5 values, expected 6");
        let p = cal.geometry.bases()[2];
        let e = err(&text.replace(&array(&[p.x, p.y, p.z]), &array(&[p.x, p.y])));
        assert_eq!(e, "[geometry] bases_mm[2]: 2 values, expected 3");
    }

    #[test]
    fn refuses_a_non_positive_gain_and_non_finite_numbers() {
        let cal = calibrated();
        let text = to_toml(&cal);
        let g = cal.reading.gain;
        let mut zero = g;
        zero[2] = 0.0;
        let e = err(&text.replace(&array(&g), &array(&zero)));
        assert!(e.starts_with("[reading] gain[2]: must be positive"), "{e}");
        let nan = text.replace(&format!("{:?}", g[4]), "nan");
        assert_eq!(
            from_toml(&nan).unwrap_err(),
            CalibrationFileError::NotFinite {
                key: GAIN,
                index: Some(4)
            }
        );
        let o = cal.reading.offset_mm;
        let inf = text.replace(&format!("{:?}", o[0]), "-inf");
        assert_eq!(err(&inf), "[reading] offset_mm[0]: must be finite");
        let a = cal.geometry.anchors()[1];
        let nan_point = text.replace(&format!("{:?}", a.y), "nan");
        assert_eq!(err(&nan_point), "[geometry] anchors_mm[1]: must be finite");
        let r = text.replace(
            &format!("residual_mm = {:?}", cal.residual_mm),
            "residual_mm = nan",
        );
        assert_eq!(err(&r), "[fit] residual_mm: must be finite");
        let r = text.replace(
            &format!("residual_mm = {:?}", cal.residual_mm),
            "residual_mm = -1.0",
        );
        assert!(err(&r).starts_with("[fit] residual_mm: must be ≥ 0"));
    }

    #[test]
    fn refuses_a_degenerate_geometry() {
        let cal = calibrated();
        let text = to_toml(&cal);
        let b = cal.geometry.bases();
        let (p0, p1) = (b[0], b[1]);
        let e = from_toml(&text.replace(&array(&[p1.x, p1.y, p1.z]), &array(&[p0.x, p0.y, p0.z])))
            .unwrap_err();
        assert!(matches!(e, CalibrationFileError::Geometry(_)), "{e}");
    }
}
