#!/usr/bin/env python3
"""Checks an endoctl recording (docs/recording.md) with the reference MCAP reader from PyPI.

    check_mcap.py FILE.mcap [TWIN_SUMMARY.json]

Checks: the four channels with their JSON schemas; the endoctl.config metadata (format, config,
its SHA-256, the crate version) and the config attachment; the endoctl.run metadata; as many
/tick messages as ticks (the run metadata's count, and the twin summary's station tick count
when given); increasing tick times; every /tick message a JSON object with inputs and tick.
Exit status 0 when everything holds; prints one line per check.
"""

import hashlib
import json
import sys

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
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            if schema is None:
                fail(f"{channel.topic}: no schema")
            if channel.message_encoding != "json" or schema.encoding != "jsonschema":
                fail(f"{channel.topic}: encodings {channel.message_encoding}/{schema.encoding}")
            json.loads(schema.data)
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
        attachments = list(reader.iter_attachments())
        if [a.name for a in attachments] != ["config"] or attachments[0].data.decode() != config["config"]:
            fail("the config attachment")
        print("ok: config attachment")

        ticks = 0
        counts = {t: 0 for t in CHANNELS}
        last_t = -1
        for _schema, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            if channel.topic != "/tick":
                continue
            record = json.loads(message.data)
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


if __name__ == "__main__":
    main()
