//! [`ConfigError`]: why a station file was refused, always naming where: the path of a file that
//! cannot be read, the line of a TOML syntax error, or the key (`[controller] hold_time_ms`) with
//! the number that was refused and the rule it broke ([`Problem`]).

use std::fmt;
use std::io;
use std::path::PathBuf;

/// A key of the station file: its table and its name within the table, with an index for an
/// array element (`[ptm] anchors[2]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Key {
    /// The table, dotted (`controller.envelope`); empty for the top level.
    pub table: String,
    /// The key within the table, possibly with an index (`anchors[2]`).
    pub name: String,
}

impl Key {
    /// The key `name` of `table`.
    ///
    /// ```
    /// use endoctl_host::config::Key;
    /// assert_eq!(Key::new("ptm", "anchors[2]").to_string(), "[ptm] anchors[2]");
    /// assert_eq!(Key::new("", "ptm").to_string(), "ptm");
    /// assert_eq!(Key::new("devices.robot", "").to_string(), "[devices.robot]");
    /// ```
    pub fn new(table: impl Into<String>, name: impl Into<String>) -> Self {
        Self {
            table: table.into(),
            name: name.into(),
        }
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.table.is_empty(), self.name.is_empty()) {
            (true, _) => f.write_str(&self.name),
            (false, true) => write!(f, "[{}]", self.table),
            (false, false) => write!(f, "[{}] {}", self.table, self.name),
        }
    }
}

/// The rule a value broke, with the numbers.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Problem {
    /// NaN or infinite.
    NotFinite {
        /// The value.
        got: f64,
    },
    /// Must be > 0.
    NotPositive {
        /// The value.
        got: f64,
    },
    /// Must not be zero.
    Zero,
    /// Must be ≥ 0.
    Negative {
        /// The value.
        got: f64,
    },
    /// Must lie in `[min, max]`.
    OutOfRange {
        /// The value.
        got: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A duration that is not a whole number of microseconds.
    NotWholeMicros {
        /// The duration, µs.
        got_us: f64,
    },
    /// Must be shorter than the control period.
    NotShorterThanPeriod {
        /// The duration, µs.
        got_us: u64,
        /// The control period, µs.
        period_us: u64,
    },
    /// Must be longer than the control period.
    NotLongerThanPeriod {
        /// The duration, µs.
        got_us: u64,
        /// The control period, µs.
        period_us: u64,
    },
    /// Must compare with another key's value (or the period) as `relation` says.
    Compare {
        /// The value.
        got: f64,
        /// `">"`, `">="`, `"<"` or `"<="`.
        relation: &'static str,
        /// The other key.
        other: &'static str,
        /// The other key's value.
        limit: f64,
    },
    /// The control period does not divide one second into whole ticks, or the force loop rate
    /// does not divide the tick rate.
    Rate {
        /// The value (µs for a period, Hz for a rate).
        got: f64,
        /// What it must divide or be divided by.
        rule: &'static str,
    },
    /// Not an `ip:port` address of a device.
    Address {
        /// The text.
        got: String,
        /// Why.
        reason: &'static str,
    },
    /// A name that is none of the known ones.
    UnknownName {
        /// The name given.
        got: String,
        /// The names accepted, comma-separated.
        known: String,
    },
    /// Two keys that exclude each other were both given, or neither of two alternatives.
    Choice {
        /// What to give instead.
        expected: &'static str,
    },
    /// A duplicate name.
    Duplicate {
        /// The name.
        name: String,
    },
    /// A PTM point too close to another of its set.
    Coincident {
        /// `"anchor"` or `"base"`.
        point: &'static str,
        /// The other point's index.
        other: u8,
        /// Their distance, mm.
        distance_mm: f64,
        /// The smallest accepted distance, mm.
        min_mm: f64,
    },
    /// A PTM point set on one line.
    Collinear {
        /// The largest distance of a point from the line, mm.
        spread_mm: f64,
        /// The smallest accepted spread, mm.
        min_mm: f64,
    },
    /// A value refused by the library, with the library's message.
    Library(String),
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite { got } => write!(f, "must be finite (got {got})"),
            Self::NotPositive { got } => write!(f, "must be > 0 (got {got})"),
            Self::Zero => f.write_str("must not be zero"),
            Self::Negative { got } => write!(f, "must be >= 0 (got {got})"),
            Self::OutOfRange { got, min, max } => {
                write!(f, "must be in [{min}, {max}] (got {got})")
            }
            Self::NotWholeMicros { got_us } => {
                write!(
                    f,
                    "must be a whole number of microseconds (got {got_us} us)"
                )
            }
            Self::NotShorterThanPeriod { got_us, period_us } => write!(
                f,
                "must be shorter than the control period (got {got_us} us, period {period_us} us)"
            ),
            Self::NotLongerThanPeriod { got_us, period_us } => write!(
                f,
                "must be longer than the control period (got {got_us} us, period {period_us} us)"
            ),
            Self::Compare {
                got,
                relation,
                other,
                limit,
            } => write!(f, "must be {relation} {other} = {limit} (got {got})"),
            Self::Rate { got, rule } => write!(f, "{rule} (got {got})"),
            Self::Address { got, reason } => write!(f, "{reason} (got \"{got}\")"),
            Self::UnknownName { got, known } => {
                write!(f, "unknown name \"{got}\" (known: {known})")
            }
            Self::Choice { expected } => write!(f, "give {expected}"),
            Self::Duplicate { name } => write!(f, "\"{name}\" is defined twice"),
            Self::Coincident {
                point,
                other,
                distance_mm,
                min_mm,
            } => write!(
                f,
                "the {point} is {distance_mm} mm from {point} {other} (at least {min_mm} mm apart)"
            ),
            Self::Collinear { spread_mm, min_mm } => write!(
                f,
                "the six points lie on one line (spread {spread_mm} mm, at least {min_mm} mm)"
            ),
            Self::Library(message) => f.write_str(message),
        }
    }
}

/// Why a station file was refused.
#[derive(Debug)]
#[non_exhaustive]
pub enum ConfigError {
    /// The station file, or a file it names, cannot be read.
    Io {
        /// The path given.
        path: PathBuf,
        /// The operating system's error.
        source: io::Error,
    },
    /// Not TOML.
    Syntax {
        /// Line, 1-based (0 if unknown).
        line: usize,
        /// Column, 1-based (0 if unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key that the station file does not have, a missing key, or a value of the wrong TOML
    /// type or array length.
    Schema {
        /// The key (for an unknown key: the key itself; for a missing one: the key expected).
        key: Key,
        /// Line of the value, 1-based, when known.
        line: Option<usize>,
        /// The deserializer's message.
        message: String,
    },
    /// A value of the right type that breaks a rule.
    Invalid {
        /// The key.
        key: Key,
        /// The rule and the numbers.
        problem: Problem,
    },
}

impl ConfigError {
    /// An [`Invalid`](Self::Invalid) error at `table`/`name`.
    pub(crate) fn invalid(table: &str, name: impl Into<String>, problem: Problem) -> Self {
        Self::Invalid {
            key: Key::new(table, name),
            problem,
        }
    }

    /// The key the error is about, if it is about one.
    pub fn key(&self) -> Option<&Key> {
        match self {
            Self::Schema { key, .. } | Self::Invalid { key, .. } => Some(key),
            Self::Io { .. } | Self::Syntax { .. } => None,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => {
                write!(f, "cannot read {}: {source}", path.display())
            }
            Self::Syntax {
                line,
                column,
                message,
            } => write!(f, "line {line}, column {column}: {message}"),
            Self::Schema {
                key,
                line: Some(line),
                message,
            } => write!(f, "{key} (line {line}): {message}"),
            Self::Schema {
                key,
                line: None,
                message,
            } => write!(f, "{key}: {message}"),
            Self::Invalid { key, problem } => write!(f, "{key}: {problem}"),
        }
    }
}

impl std::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
