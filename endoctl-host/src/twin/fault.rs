//! The faults the twin can inject behind its sockets (`--fault KIND@SECONDS`), and the answer
//! the station must give to each (`docs/twin.md`):
//!
//! | kind | what the twin does | expected answer |
//! |---|---|---|
//! | `robot-disconnect` | the Meca500 simulator closes the control connection | Halted within one tick of the loss being seen, rotation off, nothing sent afterwards, still Halted after the link comes back until Reset |
//! | `robot-error` | the simulated robot raises a motion error `[3005]` | the same |
//! | `ft-stall` | the Net F/T stops streaming (for the rest of the run) | Hold, then Halted past the hold time |
//! | `ptm-loss` | the board stops sending string samples | Hold, then Halted past the hold time |
//! | `ptm-glitch` | one board sample has string s1 1.5 mm long | one Hold, then the procedure goes on and succeeds |
//!
//! The time is seconds since the twin's loop started; the fault fires on the first plant step
//! at or after it.

use core::fmt;
use core::str::FromStr;

/// A kind of fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The robot's control connection closes.
    RobotDisconnect,
    /// The robot reports a motion error.
    RobotError,
    /// The F/T sensor stops streaming.
    FtStall,
    /// The PTM board stops streaming.
    PtmLoss,
    /// One PTM sample 1.5 mm off on string s1.
    PtmGlitch,
}

impl FaultKind {
    /// Every kind.
    pub const ALL: [FaultKind; 5] = [
        Self::RobotDisconnect,
        Self::RobotError,
        Self::FtStall,
        Self::PtmLoss,
        Self::PtmGlitch,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::RobotDisconnect => "robot-disconnect",
            Self::RobotError => "robot-error",
            Self::FtStall => "ft-stall",
            Self::PtmLoss => "ptm-loss",
            Self::PtmGlitch => "ptm-glitch",
        }
    }

    /// Whether the expected answer is a robot fault (F10: Halted at once, Reset after the link).
    pub fn is_robot(self) -> bool {
        matches!(self, Self::RobotDisconnect | Self::RobotError)
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A fault to inject: `KIND@SECONDS`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FaultSpec {
    /// The kind.
    pub kind: FaultKind,
    /// When, s since the loop started (≥ 0).
    pub at_s: f64,
}

/// A `--fault` value that could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaultParseError(String);

impl fmt::Display for FaultParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FaultParseError {}

impl FromStr for FaultSpec {
    type Err = FaultParseError;

    /// ```
    /// use endoctl_host::twin::fault::{FaultKind, FaultSpec};
    /// let f: FaultSpec = "ft-stall@12.5".parse().unwrap();
    /// assert_eq!((f.kind, f.at_s), (FaultKind::FtStall, 12.5));
    /// assert!("ft-stall".parse::<FaultSpec>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let kinds = || {
            FaultKind::ALL
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (kind, at) = s.split_once('@').ok_or_else(|| {
            FaultParseError(format!("{s:?}: expected KIND@SECONDS, KIND one of {}", kinds()))
        })?;
        let kind = FaultKind::ALL
            .into_iter()
            .find(|k| k.name() == kind.trim())
            .ok_or_else(|| FaultParseError(format!("unknown fault kind {kind:?}; one of {}", kinds())))?;
        let at_s: f64 = at
            .trim()
            .parse()
            .map_err(|_| FaultParseError(format!("{at:?}: not a time in seconds")))?;
        if !(at_s >= 0.0 && at_s.is_finite()) {
            return Err(FaultParseError(format!("{at_s}: the time must be ≥ 0 s")));
        }
        Ok(Self { kind, at_s })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses_and_bad_values_say_why() {
        for k in FaultKind::ALL {
            let f: FaultSpec = format!("{k}@3").parse().unwrap();
            assert_eq!((f.kind, f.at_s), (k, 3.0));
        }
        for (bad, says) in [
            ("robot@3", "unknown fault kind"),
            ("ptm-loss@-1", "≥ 0"),
            ("ptm-loss@soon", "not a time"),
            ("ptm-loss@NaN", "≥ 0"),
            ("ptm-loss", "KIND@SECONDS"),
        ] {
            let e = bad.parse::<FaultSpec>().unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }
}
