//! The JSON schemas of the recording's channels (message encoding `json`, schema encoding
//! `jsonschema`, as Foxglove, Lichtblick and Rerun read them). An f64 field is a JSON number, or
//! one of the strings `"NaN"`, `"inf"`, `"-inf"` (see [`float`](super::float)); plotting tools
//! plot the numbers and skip the strings.

/// The topic and schema of every tick's inputs and outputs.
pub const TICK_TOPIC: &str = "/tick";
/// The schema's name on `/tick`.
pub const TICK_NAME: &str = "endoctl.TickRecord";
/// `/tick`: `{t_us, lateness_us, inputs, tick}` (`tick::TickRecord::to_json`).
pub const TICK: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "endoctl.TickRecord",
  "description": "One controller tick: the inputs it was given and the outputs it returned. f64 fields are JSON numbers written shortest-round-trip, or the strings NaN, inf, -inf.",
  "type": "object",
  "$defs": {
    "f64": {"type": ["number", "string"], "description": "a number, or \"NaN\", \"inf\", \"-inf\""},
    "vec3": {"type": "array", "items": {"$ref": "#/$defs/f64"}, "minItems": 3, "maxItems": 3},
    "wrench": {"type": "object", "properties": {"force_n": {"$ref": "#/$defs/vec3"}, "torque_nmm": {"$ref": "#/$defs/vec3"}}},
    "six": {"type": "array", "items": {"$ref": "#/$defs/f64"}, "minItems": 6, "maxItems": 6}
  },
  "properties": {
    "t_us": {"type": "integer", "description": "the tick's now, µs"},
    "lateness_us": {"type": "integer", "description": "wake-up after the deadline, µs"},
    "inputs": {"type": "object", "properties": {
      "strings": {"type": ["object", "null"], "properties": {"value_mm": {"$ref": "#/$defs/six"}, "at_us": {"type": "integer"}}},
      "wrench": {"type": ["object", "null"], "properties": {"raw": {"$ref": "#/$defs/wrench"}, "at_us": {"type": "integer"}, "saturated": {"type": "boolean"}, "fault": {"type": "boolean"}}},
      "joints": {"type": ["object", "null"], "properties": {"value_rad": {"$ref": "#/$defs/six"}, "at_us": {"type": "integer"}}},
      "robot_fault": {"type": "boolean"},
      "event": {"type": ["string", "null"]},
      "estop": {"type": "boolean"}
    }},
    "tick": {"type": "object", "properties": {
      "joint_velocities_rad_s": {"$ref": "#/$defs/six"},
      "handpiece": {"type": "object", "properties": {"rpm": {"$ref": "#/$defs/f64"}, "direction": {"enum": ["Forward", "Reverse"]}, "enabled": {"type": "boolean"}}},
      "state": {"type": "string"},
      "faults": {"type": "integer", "description": "bit set, bit n = fault F(n)"},
      "telemetry": {"type": "object", "properties": {
        "pose": {"type": ["object", "null"], "properties": {"translation_mm": {"$ref": "#/$defs/vec3"}, "rotation_ijkw": {"type": "array", "items": {"$ref": "#/$defs/f64"}}}},
        "alignment_error_mm": {"$ref": "#/$defs/f64"},
        "depth_mm": {"$ref": "#/$defs/f64"},
        "tilt_rad": {"$ref": "#/$defs/f64"},
        "patient_speed_mm_s": {"$ref": "#/$defs/f64"},
        "force_setpoint": {"$ref": "#/$defs/wrench"},
        "wrench": {"$ref": "#/$defs/wrench"},
        "deflection": {"type": ["object", "null"], "properties": {"l_unin_mm": {"$ref": "#/$defs/f64"}, "delta_mm": {"type": "array", "items": {"$ref": "#/$defs/f64"}}}},
        "hold": {"type": "boolean"}
      }}
    }}
  }
}"##;

/// The topic of the audit log.
pub const AUDIT_TOPIC: &str = "/audit";
/// The schema's name on `/audit`.
pub const AUDIT_NAME: &str = "endoctl.Transition";
/// `/audit`: one message per workflow state change.
pub const AUDIT: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "endoctl.Transition",
  "type": "object",
  "properties": {
    "t_us": {"type": "integer"},
    "from": {"type": "string"},
    "to": {"type": "string"},
    "reason": {"type": "string"}
  },
  "required": ["t_us", "from", "to", "reason"]
}"#;

/// The topic of the operator's commands.
pub const COMMANDS_TOPIC: &str = "/commands";
/// The schema's name on `/commands`.
pub const COMMANDS_NAME: &str = "endoctl.Command";
/// `/commands`: one message per operator event handed to the controller.
pub const COMMANDS: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "endoctl.Command",
  "type": "object",
  "properties": {
    "t_us": {"type": "integer"},
    "event": {"type": "string"}
  },
  "required": ["t_us", "event"]
}"#;

/// The topic of the loop's timing.
pub const LOOP_TOPIC: &str = "/loop";
/// The schema's name on `/loop`.
pub const LOOP_NAME: &str = "endoctl.LoopTiming";
/// `/loop`: every tick's lateness and the records dropped so far.
pub const LOOP: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "endoctl.LoopTiming",
  "type": "object",
  "properties": {
    "t_us": {"type": "integer"},
    "lateness_us": {"type": "integer"},
    "dropped": {"type": "integer", "description": "tick records dropped so far (queue full)"}
  },
  "required": ["t_us", "lateness_us", "dropped"]
}"#;

/// Every channel: (topic, schema name, schema).
pub const CHANNELS: [(&str, &str, &str); 4] = [
    (TICK_TOPIC, TICK_NAME, TICK),
    (AUDIT_TOPIC, AUDIT_NAME, AUDIT),
    (COMMANDS_TOPIC, COMMANDS_NAME, COMMANDS),
    (LOOP_TOPIC, LOOP_NAME, LOOP),
];

/// The name of the metadata record holding the configuration.
pub const CONFIG_METADATA: &str = "endoctl.config";

#[cfg(test)]
mod tests {
    #[test]
    fn every_schema_is_json() {
        for (_, name, s) in super::CHANNELS {
            let v: serde_json::Value = serde_json::from_str(s).unwrap();
            assert_eq!(v["title"], name);
        }
    }
}
