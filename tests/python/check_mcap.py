#!/usr/bin/env python3
"""Checks an endoctl recording (docs/recording.md) with the reference MCAP reader from PyPI.

    check_mcap.py FILE.mcap [TWIN_SUMMARY.json]

Checks: the four channels with their JSON schemas; the endoctl.config metadata (format, config,
its SHA-256, the crate version) and the config attachment; the endoctl.run metadata; as many
/tick messages as ticks (the run metadata's count, and the twin summary's station tick count
when given); increasing tick times; every /tick message a JSON object with inputs and tick;
every message of every channel valid against its channel's JSON schema (the `jsonschema`
package, draft 2020-12), and every field of every message described by that schema (so that a
tool that builds its plot tree from the schema, as Foxglove and Lichtblick do, shows them all).
Exit status 0 when everything holds; prints one line per check.
"""

import hashlib
import json
import sys

from jsonschema import Draft202012Validator
from mcap.reader import make_reader

CHANNELS = {
    "/tick": "endoctl.TickRecord",
    "/audit": "endoctl.Transition",
    "/commands": "endoctl.Command",
    "/loop": "endoctl.LoopTiming",
}


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def resolve(schema, root):
    """The schema behind a local `$ref` (`#/$defs/NAME`)."""
    while "$ref" in schema:
        ref = schema["$ref"]
        if not ref.startswith("#/$defs/"):
            fail(f"unsupported $ref {ref}")
        schema = root["$defs"][ref[len("#/$defs/"):]]
    return schema


def undescribed(value, schema, root, path):
    """The paths of the object keys in `value` that `schema` does not describe."""
    schema = resolve(schema, root)
    out = []
    if isinstance(value, dict):
        props = schema.get("properties")
        if props is None:
            return out if "additionalProperties" in schema else [path or "/"]
        for k, v in value.items():
            if k not in props:
                out.append(f"{path}.{k}")
            else:
                out.extend(undescribed(v, props[k], root, f"{path}.{k}"))
    elif isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            out.extend(undescribed(v, schema["items"], root, f"{path}[{i}]"))
    return out


def main():
    if len(sys.argv) not in (2, 3):
        fail(__doc__.strip().splitlines()[2].strip())
    path = sys.argv[1]
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        topics = {}
        validators = {}
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            if schema is None:
                fail(f"{channel.topic}: no schema")
            if channel.message_encoding != "json" or schema.encoding != "jsonschema":
                fail(f"{channel.topic}: encodings {channel.message_encoding}/{schema.encoding}")
            parsed = json.loads(schema.data)
            Draft202012Validator.check_schema(parsed)
            validators[channel.id] = (Draft202012Validator(parsed), parsed)
            topics[channel.topic] = schema.name
        if topics != CHANNELS:
            fail(f"channels {topics}")
        print(f"ok: channels and JSON schemas {sorted(topics)}")

        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        config = metadata.get("endoctl.config")
        run = metadata.get("endoctl.run")
        if config is None or run is None:
            fail(f"metadata records {sorted(metadata)}")
        for key in ("format", "config", "config_sha256", "endoctl_version"):
            if not config.get(key):
                fail(f"endoctl.config has no {key}")
        digest = hashlib.sha256(config["config"].encode()).hexdigest()
        if digest != config["config_sha256"]:
            fail("config_sha256 does not match the config")
        print(
            f"ok: metadata endoctl.config (format {config['format']}, endoctl "
            f"{config['endoctl_version']}, sha256 {digest[:12]}...), endoctl.run {run}"
        )
        attachments = {a.name: a.data.decode() for a in reader.iter_attachments()}
        if attachments.get("config") != config["config"]:
            fail("the config attachment")
        named = {k[len("file:"):]: v for k, v in config.items() if k.startswith("file:")}
        if set(attachments) - {"config"} != set(named):
            fail(f"attachments {sorted(attachments)}, files named {sorted(named)}")
        for name, digest in named.items():
            if hashlib.sha256(attachments[name].encode()).hexdigest() != digest:
                fail(f"attachment {name} does not match its SHA-256")
        print(f"ok: config attachment, files {sorted(named)}")

        ticks = 0
        counts = {t: 0 for t in CHANNELS}
        last_t = -1
        for _schema, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            record = json.loads(message.data)
            validator, parsed = validators[channel.id]
            errors = sorted(validator.iter_errors(record), key=lambda e: list(e.path))
            if errors:
                e = errors[0]
                fail(f"{channel.topic} message {message.sequence}: {list(e.path)}: {e.message}")
            extra = undescribed(record, parsed, parsed, "")
            if extra:
                fail(f"{channel.topic} message {message.sequence}: not in the schema: {extra[:5]}")
            if channel.topic != "/tick":
                continue
            if not {"t_us", "lateness_us", "inputs", "tick"} <= record.keys():
                fail(f"tick {ticks}: keys {sorted(record)}")
            if record["t_us"] <= last_t:
                fail(f"tick {ticks}: time {record['t_us']} after {last_t}")
            if message.log_time != record["t_us"] * 1000:
                fail(f"tick {ticks}: log time {message.log_time}")
            last_t = record["t_us"]
            ticks += 1
        expected = int(run["ticks"])
        if ticks != expected:
            fail(f"{ticks} /tick messages, the run says {expected} ticks")
        if counts["/loop"] != ticks:
            fail(f"{counts['/loop']} /loop messages for {ticks} ticks")
        if counts["/audit"] < 1:
            fail("no /audit message")
        if len(sys.argv) == 3:
            with open(sys.argv[2]) as s:
                station_ticks = json.load(s)["counters"]["station"]["ticks"]
            dropped = int(run["dropped"])
            if ticks + dropped != station_ticks:
                fail(f"{ticks} ticks + {dropped} dropped, the station ran {station_ticks}")
        print(f"ok: {counts} messages, {ticks} ticks, {run['dropped']} dropped")
        print("ok: every message valid against its JSON schema, every field described")


if __name__ == "__main__":
    main()
