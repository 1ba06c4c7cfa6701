//! `endoctl-host replay FILE.mcap`: a recording fed back through a fresh [`Controller`], tick by
//! tick, with every output compared bit for bit (`docs/recording.md`).
//!
//! The controller is rebuilt from the recording's configuration: a station file (format
//! `station-toml`: its `[controller]` and files, read as `endoctl-host run` reads them) or the
//! `surgery` example's options (format `surgery`, see [`surgery_config`]). Each recorded tick's
//! inputs go to `step(now = recorded t_us, &inputs)`; the output is compared with the recorded
//! one field by field ([`first_difference`]), f64 by their bits.

use endoctl::host::record::tick::{first_difference, key};
use endoctl::host::record::{FORMAT_STATION_TOML, Recording};
use endoctl::{Controller, ControllerConfig, Instant};

use crate::config::StationConfig;

/// The recording's config format written by the `surgery` example.
pub const FORMAT_SURGERY: &str = "surgery";

/// Where a replay first differed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Difference {
    /// The tick's index in the recording (0 = first).
    pub tick: u64,
    /// The output field, e.g. `joint_velocities_rad_s[3]`.
    pub field: String,
}

/// The replay's result (printed by `replay --json`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ReplayReport {
    /// Ticks replayed.
    pub ticks: u64,
    /// Every output of every tick was the same, bit for bit.
    pub identical: bool,
    /// The first difference, if any.
    pub first_difference: Option<Difference>,
}

/// Why a recording could not be replayed: typed, with the numbers of the error it wraps.
#[derive(Debug)]
pub enum ReplayError {
    /// The recording's config format is neither `station-toml` nor `surgery` (the recording's
    /// own `config.format` names it).
    UnknownFormat,
    /// The recorded station file is refused: the key and why (as `endoctl-host check` says).
    Station(crate::config::ConfigError),
    /// The recorded `surgery` options are not `{"seed": S, "files": N}`: what is wrong.
    SurgeryOptions(&'static str),
    /// The seeded simulation refused to build from the recorded options.
    Surgery(endoctl::host::sim::surgery::SimError),
    /// The controller refused the configuration (F14).
    Controller(endoctl::ConfigError),
}

impl core::fmt::Display for ReplayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::UnknownFormat => write!(
                f,
                "replay: the recording's config format is neither {FORMAT_STATION_TOML:?} nor {FORMAT_SURGERY:?}"
            ),
            Self::Station(e) => write!(f, "replay: the recorded station file: {e}"),
            Self::SurgeryOptions(what) => write!(f, "replay: the recorded surgery options: {what}"),
            Self::Surgery(e) => write!(f, "replay: the recorded simulation: {e:?}"),
            Self::Controller(e) => {
                write!(f, "replay: the controller refused the configuration: {e}")
            }
        }
    }
}

impl std::error::Error for ReplayError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Station(e) => Some(e),
            _ => None,
        }
    }
}

/// The `surgery` example's controller configuration from the recorded options (a JSON object
/// `{"seed": S, "files": N}`): the closed-loop simulation's controller, whose geometry and
/// gravity model come from the seeded plant, built as `Surgery::new` builds it.
pub fn surgery_config(text: &str) -> Result<ControllerConfig<f64>, ReplayError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|_| ReplayError::SurgeryOptions("not JSON"))?;
    let seed = key(&v, "seed")
        .as_u64()
        .ok_or(ReplayError::SurgeryOptions("no unsigned \"seed\""))?;
    let mut sc = endoctl::host::sim::surgery::SurgeryConfig::new(seed);
    if let Some(n) = key(&v, "files").as_u64() {
        sc.files
            .truncate(usize::try_from(n).unwrap_or(usize::MAX).max(1));
    }
    let sim = endoctl::host::sim::surgery::Surgery::new(sc).map_err(ReplayError::Surgery)?;
    Ok(*sim.controller().config())
}

/// The controller configuration a recording was made with.
pub fn controller_config(rec: &Recording) -> Result<ControllerConfig<f64>, ReplayError> {
    match rec.config.format.as_str() {
        FORMAT_STATION_TOML => StationConfig::from_toml_str_with(&rec.config.text, &|name| {
            rec.config.file(name).map(str::to_owned)
        })
        .map(|c| c.controller)
        .map_err(ReplayError::Station),
        FORMAT_SURGERY => surgery_config(&rec.config.text),
        _ => Err(ReplayError::UnknownFormat),
    }
}

/// Replays `rec` with its own configuration.
///
/// ```no_run
/// let rec = endoctl::host::record::read(&std::fs::read("run.mcap")?)?;
/// let report = endoctl_host::replay::replay(&rec)?;
/// assert!(report.identical);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn replay(rec: &Recording) -> Result<ReplayReport, ReplayError> {
    replay_with(rec, controller_config(rec)?)
}

/// Replays `rec` on a controller built from `config` (e.g. the recorded one with a gain
/// changed, to see where the run would have gone otherwise).
pub fn replay_with(
    rec: &Recording,
    config: ControllerConfig<f64>,
) -> Result<ReplayReport, ReplayError> {
    let mut controller = Controller::new(config).map_err(ReplayError::Controller)?;
    let mut first = None;
    let mut ticks = 0_u64;
    for (i, t) in rec.ticks.iter().enumerate() {
        let out = controller.step(Instant::from_micros(t.t_us), &t.inputs);
        ticks += 1;
        if first.is_none()
            && let Some(field) = first_difference(&t.tick, &out)
        {
            first = Some(Difference {
                tick: i as u64,
                field,
            });
        }
    }
    Ok(ReplayReport {
        ticks,
        identical: first.is_none(),
        first_difference: first,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use endoctl::host::record::RecordConfig;

    use super::*;

    fn recording(format: &str, text: &str) -> Recording {
        let config = RecordConfig::new(format, text);
        Recording {
            version: "0.0.0".into(),
            config_sha256: config.sha256_hex(),
            config,
            ticks: Vec::new(),
        }
    }

    #[test]
    fn a_recording_that_cannot_be_rebuilt_says_why_with_a_typed_error() {
        let e = replay(&recording("rosbag", "")).unwrap_err();
        assert!(matches!(e, ReplayError::UnknownFormat), "{e}");
        let e = replay(&recording(FORMAT_SURGERY, "{\"files\": 1}")).unwrap_err();
        assert!(
            matches!(e, ReplayError::SurgeryOptions(w) if w.contains("seed")),
            "{e}"
        );
        let e = replay(&recording(FORMAT_SURGERY, "not json")).unwrap_err();
        assert!(matches!(e, ReplayError::SurgeryOptions("not JSON")), "{e}");
        let e = replay(&recording(
            FORMAT_STATION_TOML,
            "[station]\nperiod_ms = 2\nbogus = 1\n",
        ))
        .unwrap_err();
        assert!(matches!(e, ReplayError::Station(_)), "{e}");
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn an_empty_recording_of_a_valid_config_replays_identically() {
        let r = replay(&recording(FORMAT_STATION_TOML, crate::config::TWIN_TOML)).unwrap();
        assert_eq!((r.ticks, r.identical), (0, true));
        let r = replay(&recording(FORMAT_SURGERY, "{\"seed\": 1, \"files\": 1}")).unwrap();
        assert!(r.identical);
    }
}
