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

/// Why a recording could not be replayed.
#[derive(Debug)]
pub enum ReplayError {
    /// The recording's config format is not one replay knows.
    UnknownFormat(String),
    /// The configuration could not be read or is invalid.
    Config(String),
}

impl core::fmt::Display for ReplayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::UnknownFormat(s) => write!(f, "replay: unknown config format {s:?}"),
            Self::Config(s) => write!(f, "replay: config: {s}"),
        }
    }
}

impl std::error::Error for ReplayError {}

/// The `surgery` example's controller configuration from the recorded options (a JSON object
/// `{"seed": S, "files": N}`): the closed-loop simulation's controller, whose geometry and
/// gravity model come from the seeded plant, built as `Surgery::new` builds it.
pub fn surgery_config(text: &str) -> Result<ControllerConfig<f64>, ReplayError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| ReplayError::Config(e.to_string()))?;
    let seed = key(&v, "seed")
        .as_u64()
        .ok_or_else(|| ReplayError::Config("surgery options: no seed".into()))?;
    let mut sc = endoctl::host::sim::surgery::SurgeryConfig::new(seed);
    if let Some(n) = key(&v, "files").as_u64() {
        sc.files
            .truncate(usize::try_from(n).unwrap_or(usize::MAX).max(1));
    }
    let sim = endoctl::host::sim::surgery::Surgery::new(sc)
        .map_err(|e| ReplayError::Config(format!("surgery: {e:?}")))?;
    Ok(*sim.controller().config())
}

/// The controller configuration a recording was made with.
pub fn controller_config(rec: &Recording) -> Result<ControllerConfig<f64>, ReplayError> {
    match rec.config.format.as_str() {
        FORMAT_STATION_TOML => StationConfig::from_toml_str(&rec.config.text)
            .map(|c| c.controller)
            .map_err(|e| ReplayError::Config(e.to_string())),
        FORMAT_SURGERY => surgery_config(&rec.config.text),
        other => Err(ReplayError::UnknownFormat(other.into())),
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
    let mut controller = Controller::new(config).map_err(|e| ReplayError::Config(e.to_string()))?;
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
