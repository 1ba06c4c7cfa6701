//! One tick as recorded: [`TickRecord`] (what the controller was given and what it returned),
//! its JSON form on the `/tick` channel (`schema::TICK`), the [`Inputs`] read back from it, and
//! [`first_difference`] between a recorded tick and a recomputed one.
//!
//! Every f64 goes through [`float`] (exact, NaN and ±∞ as strings); instants are
//! integer µs; a pose is its translation (mm) and unit quaternion `[i, j, k, w]`; faults are
//! their bit set; events, states, directions and reasons are their names.

use std::format;
use std::prelude::rust_2024::*;

use nalgebra::{Isometry3, Vector3};
use serde_json::{Map, Value, json};

use super::float;
use crate::controller::{Inputs, Sample, Tick, WrenchSample};
use crate::ft::Wrench;
use crate::time::Instant;
use crate::workflow::{Direction, Event, Reason};

/// What the control thread hands to the recorder each tick. `Copy` and without heap memory, so
/// that queueing it allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickRecord {
    /// The tick's `now`, µs on the controller's clock.
    pub t_us: u64,
    /// How late the tick woke after its deadline, µs.
    pub lateness_us: u64,
    /// What the controller was given.
    pub inputs: Inputs<f64>,
    /// What it returned.
    pub tick: Tick<f64>,
    /// The workflow's reason, when the state changed on this tick (the audit log).
    pub transition: Option<Reason>,
}

impl TickRecord {
    /// A record of one step.
    ///
    /// ```
    /// use endoctl::{Controller, Instant, host::record::{TickRecord, tick::NO_INPUTS}};
    /// let mut c = Controller::new(endoctl::preset::config())?;
    /// let inputs = NO_INPUTS;
    /// let tick = c.step(Instant::from_micros(2_000), &inputs);
    /// let r = TickRecord::new(2_000, 0, inputs, tick);
    /// assert_eq!(r.to_json()["t_us"], 2_000);
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn new(t_us: u64, lateness_us: u64, inputs: Inputs<f64>, tick: Tick<f64>) -> Self {
        Self {
            t_us,
            lateness_us,
            inputs,
            tick,
            transition: None,
        }
    }

    /// The same record with the reason of this tick's state change.
    pub fn with_transition(self, transition: Option<Reason>) -> Self {
        Self { transition, ..self }
    }

    /// The `/tick` message (`schema::TICK`).
    pub fn to_json(&self) -> Value {
        json!({
            "t_us": self.t_us,
            "lateness_us": self.lateness_us,
            "inputs": inputs_json(&self.inputs),
            "tick": tick_json(&self.tick),
        })
    }
}

/// Inputs with no sample, no event, no fault (the doc examples' and tests' empty tick).
pub const NO_INPUTS: Inputs<f64> = Inputs {
    strings: None,
    wrench: None,
    joints: None,
    robot_fault: false,
    event: None,
    estop: false,
};

fn f(x: f64) -> Value {
    float::encode(x)
}

fn fs(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| f(x)).collect())
}

fn v3(v: &Vector3<f64>) -> Value {
    fs(&[v.x, v.y, v.z])
}

fn wrench_json(w: &Wrench<f64>) -> Value {
    json!({ "force_n": v3(&w.force), "torque_nmm": v3(&w.torque) })
}

/// The name of an event on the `/tick` and `/commands` channels.
///
/// ```
/// use endoctl::workflow::Event;
/// assert_eq!(endoctl::host::record::tick::event_name(Event::FileExchange { resume: true }), "FileExchangeResume");
/// ```
pub fn event_name(e: Event) -> &'static str {
    match e {
        Event::PtmConnected => "PtmConnected",
        Event::Register => "Register",
        Event::Start => "Start",
        Event::FlushRequest => "FlushRequest",
        Event::Stop => "Stop",
        Event::Reset => "Reset",
        Event::FileExchange { resume: true } => "FileExchangeResume",
        Event::FileExchange { resume: false } => "FileExchangeNew",
        Event::PtmFault => "PtmFault",
        Event::SensorFault => "SensorFault",
        Event::RobotFault => "RobotFault",
        Event::Overrun => "Overrun",
        Event::FollowingError => "FollowingError",
        Event::WorkspaceExceeded => "WorkspaceExceeded",
    }
}

fn event_from_name(name: &str) -> Option<Event> {
    crate::workflow::EVENTS
        .iter()
        .copied()
        .find(|&e| event_name(e) == name)
}

/// The `inputs` object of a `/tick` message.
pub fn inputs_json(i: &Inputs<f64>) -> Value {
    json!({
        "strings": i.strings.map(|s| json!({ "value_mm": fs(&s.value), "at_us": s.at.as_micros() })),
        "wrench": i.wrench.map(|w| json!({
            "raw": wrench_json(&w.raw),
            "at_us": w.at.as_micros(),
            "saturated": w.saturated,
            "fault": w.fault,
        })),
        "joints": i.joints.map(|s| json!({ "value_rad": fs(&s.value), "at_us": s.at.as_micros() })),
        "robot_fault": i.robot_fault,
        "event": i.event.map(event_name),
        "estop": i.estop,
    })
}

fn pose_json(p: &Isometry3<f64>) -> Value {
    let t = &p.translation.vector;
    let q = p.rotation.coords;
    json!({ "translation_mm": v3(t), "rotation_ijkw": fs(&[q.x, q.y, q.z, q.w]) })
}

/// The `tick` object of a `/tick` message.
pub fn tick_json(t: &Tick<f64>) -> Value {
    let m = &t.telemetry;
    json!({
        "joint_velocities_rad_s": fs(&t.joint_velocities_rad_s),
        "handpiece": {
            "rpm": f(t.handpiece.rpm),
            "direction": match t.handpiece.direction {
                Direction::Forward => "Forward",
                Direction::Reverse => "Reverse",
            },
            "enabled": t.handpiece.enabled,
        },
        "state": format!("{:?}", t.state),
        "faults": t.faults.bits(),
        "telemetry": {
            "pose": m.pose.as_ref().map(pose_json),
            "alignment_error_mm": f(m.alignment_error_mm),
            "depth_mm": f(m.depth_mm),
            "tilt_rad": f(m.tilt_rad),
            "patient_speed_mm_s": f(m.patient_speed_mm_s),
            "force_setpoint": wrench_json(&m.force_setpoint),
            "wrench": wrench_json(&m.wrench),
            "deflection": m.deflection.map(|d| json!({
                "l_unin_mm": f(d.l_unin_mm),
                "delta_mm": fs(&[d.delta_mm.x, d.delta_mm.y]),
            })),
            "hold": m.hold,
        },
    })
}

/// Why a `/tick` message could not be read: the path of the field that is missing or malformed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DecodeError {
    /// The field, e.g. `inputs.wrench.raw.force_n`.
    pub field: &'static str,
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "tick record: field {} missing or malformed", self.field)
    }
}

impl std::error::Error for DecodeError {}

fn num<const N: usize>(v: &Value, field: &'static str) -> Result<[f64; N], DecodeError> {
    let err = DecodeError { field };
    let a = v.as_array().ok_or(err)?;
    if a.len() != N {
        return Err(err);
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = float::decode(x).ok_or(err)?;
    }
    Ok(out)
}

/// The member `k` of `v`, or null (what `v[k]` does, without the lint's index).
pub fn key<'a>(v: &'a Value, k: &str) -> &'a Value {
    v.get(k).unwrap_or(&Value::Null)
}

fn u64_of(v: &Value, field: &'static str) -> Result<u64, DecodeError> {
    v.as_u64().ok_or(DecodeError { field })
}

fn bool_of(v: &Value, field: &'static str) -> Result<bool, DecodeError> {
    v.as_bool().ok_or(DecodeError { field })
}

fn wrench_of(v: &Value, field: &'static str) -> Result<Wrench<f64>, DecodeError> {
    let [fx, fy, fz] = num::<3>(key(v, "force_n"), field)?;
    let [tx, ty, tz] = num::<3>(key(v, "torque_nmm"), field)?;
    Ok(Wrench {
        force: Vector3::new(fx, fy, fz),
        torque: Vector3::new(tx, ty, tz),
    })
}

/// The [`Inputs`] of a `/tick` message's `inputs` object, exactly as they were given.
///
/// ```
/// use endoctl::{Inputs, host::record::tick::{inputs_from_json, inputs_json}};
/// let i = Inputs::<f64> { strings: None, wrench: None, joints: None, robot_fault: false, event: None, estop: true };
/// assert_eq!(inputs_from_json(&inputs_json(&i)), Ok(i));
/// ```
pub fn inputs_from_json(v: &Value) -> Result<Inputs<f64>, DecodeError> {
    let at = |s: &Value, field| u64_of(key(s, "at_us"), field).map(Instant::from_micros);
    let strings = match key(v, "strings") {
        Value::Null => None,
        s => Some(Sample {
            value: num(key(s, "value_mm"), "inputs.strings.value_mm")?,
            at: at(s, "inputs.strings.at_us")?,
        }),
    };
    let wrench = match key(v, "wrench") {
        Value::Null => None,
        w => Some(WrenchSample {
            raw: wrench_of(key(w, "raw"), "inputs.wrench.raw")?,
            at: at(w, "inputs.wrench.at_us")?,
            saturated: bool_of(key(w, "saturated"), "inputs.wrench.saturated")?,
            fault: bool_of(key(w, "fault"), "inputs.wrench.fault")?,
        }),
    };
    let joints = match key(v, "joints") {
        Value::Null => None,
        s => Some(Sample {
            value: num(key(s, "value_rad"), "inputs.joints.value_rad")?,
            at: at(s, "inputs.joints.at_us")?,
        }),
    };
    let event = match key(v, "event") {
        Value::Null => None,
        Value::String(name) => Some(event_from_name(name).ok_or(DecodeError {
            field: "inputs.event",
        })?),
        _ => {
            return Err(DecodeError {
                field: "inputs.event",
            });
        }
    };
    Ok(Inputs {
        strings,
        wrench,
        joints,
        robot_fault: bool_of(key(v, "robot_fault"), "inputs.robot_fault")?,
        event,
        estop: bool_of(key(v, "estop"), "inputs.estop")?,
    })
}

/// The first field, in the message's order, where `recorded` (a `/tick` message's `tick`
/// object) and `fresh` differ: f64 compared by bits (any NaN equals any NaN), everything else
/// by value. `None` when they are the same. The path reads like `joint_velocities_rad_s[3]` or
/// `telemetry.wrench.force_n[2]`.
///
/// ```
/// use endoctl::{Controller, Instant, host::record::tick::{NO_INPUTS, first_difference, tick_json}};
/// let mut c = Controller::new(endoctl::preset::config())?;
/// let mut t = c.step(Instant::from_micros(2_000), &NO_INPUTS);
/// let recorded = tick_json(&t);
/// assert_eq!(first_difference(&recorded, &t), None);
/// t.telemetry.depth_mm = f64::from_bits(t.telemetry.depth_mm.to_bits() ^ 1);
/// assert_eq!(first_difference(&recorded, &t).as_deref(), Some("telemetry.depth_mm"));
/// # Ok::<(), endoctl::ConfigError>(())
/// ```
pub fn first_difference(recorded: &Value, fresh: &Tick<f64>) -> Option<String> {
    let mut path = String::new();
    if diff(recorded, &tick_json(fresh), &mut path) {
        Some(path)
    } else {
        None
    }
}

fn same_leaf(a: &Value, b: &Value) -> bool {
    match (float::decode(a), float::decode(b)) {
        (Some(x), Some(y)) => float::same(x, y),
        _ => a == b,
    }
}

/// Writes into `path` the first differing leaf; true if there is one.
fn diff(a: &Value, b: &Value, path: &mut String) -> bool {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => diff_objects(x, y, path),
        (Value::Array(x), Value::Array(y)) => {
            let len = path.len();
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                path.push_str(&format!("[{i}]"));
                if diff(p, q, path) {
                    return true;
                }
                path.truncate(len);
            }
            if x.len() != y.len() {
                path.push_str(&format!("[{}]", x.len().min(y.len())));
                return true;
            }
            false
        }
        _ => !same_leaf(a, b),
    }
}

fn diff_objects(x: &Map<String, Value>, y: &Map<String, Value>, path: &mut String) -> bool {
    let len = path.len();
    for (k, p) in y {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k);
        if diff(x.get(k).unwrap_or(&Value::Null), p, path) {
            return true;
        }
        path.truncate(len);
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Controller;

    #[test]
    fn inputs_with_every_field_and_non_finite_values_round_trip_exactly() {
        let mut w = Wrench::zero();
        w.force = Vector3::new(f64::NAN, -0.0, 1.0 / 3.0);
        w.torque = Vector3::new(f64::INFINITY, f64::NEG_INFINITY, 1e-310);
        for e in crate::workflow::EVENTS {
            let i = Inputs {
                strings: Some(Sample {
                    value: [0.1, 0.2, 0.3, 0.4, 0.5, f64::NAN],
                    at: Instant::from_micros(17),
                }),
                wrench: Some(WrenchSample {
                    raw: w,
                    at: Instant::from_micros(u64::MAX),
                    saturated: true,
                    fault: false,
                }),
                joints: Some(Sample {
                    value: [1.0, -2.0, 3.0, 4.5e-9, 5.0, 6.0],
                    at: Instant::from_micros(3),
                }),
                robot_fault: true,
                event: Some(e),
                estop: false,
            };
            let text = serde_json::to_string(&inputs_json(&i)).unwrap();
            let back = inputs_from_json(&serde_json::from_str(&text).unwrap()).unwrap();
            let bits = |i: &Inputs<f64>| {
                let mut v: Vec<u64> = i.strings.unwrap().value.map(f64::to_bits).to_vec();
                let r = i.wrench.unwrap().raw;
                v.extend(r.force.iter().chain(r.torque.iter()).map(|x| x.to_bits()));
                v
            };
            // NaN ≠ NaN under PartialEq: compare the bits; the encoding keeps NaN as the
            // canonical NaN, which is what the test put in.
            assert_eq!(bits(&back), bits(&i));
            assert_eq!(back.event, i.event);
            assert_eq!(back.joints, i.joints);
            assert_eq!(back.wrench.unwrap().at, i.wrench.unwrap().at);
        }
        assert_eq!(
            inputs_from_json(&json!({"strings": null})),
            Err(DecodeError {
                field: "inputs.robot_fault"
            })
        );
    }

    #[test]
    fn a_recorded_tick_matches_itself_and_names_the_field_that_changed() {
        let mut c = Controller::new(crate::preset::config()).unwrap();
        let t = c.step(Instant::from_micros(2_000), &NO_INPUTS);
        let rec: Value =
            serde_json::from_str(&serde_json::to_string(&tick_json(&t)).unwrap()).unwrap();
        assert_eq!(first_difference(&rec, &t), None);
        let mut u = t;
        u.joint_velocities_rad_s[3] = -0.0;
        let expect = if t.joint_velocities_rad_s[3].to_bits() == (-0.0_f64).to_bits() {
            None
        } else {
            Some("joint_velocities_rad_s[3]".to_string())
        };
        assert_eq!(first_difference(&rec, &u), expect);
        let mut u = t;
        u.handpiece.enabled = !u.handpiece.enabled;
        assert_eq!(
            first_difference(&rec, &u).as_deref(),
            Some("handpiece.enabled")
        );
        let mut u = t;
        u.telemetry.wrench.torque.z = f64::NAN;
        assert_eq!(
            first_difference(&rec, &u).as_deref(),
            Some("telemetry.wrench.torque_nmm[2]")
        );
    }
}
