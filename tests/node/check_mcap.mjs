// Reads an endoctl recording (docs/recording.md) with @mcap/core, the TypeScript MCAP library
// that Foxglove and Lichtblick read files with, streaming it as they do a file without a chunk
// index. Checks the four channels with their JSON-schema names and encodings, the two metadata
// records, the config attachment, as many /tick and /loop messages as the run's tick count, and
// that every message parses as JSON.
//
//     node tests/node/check_mcap.mjs FILE.mcap
//
// Exit status 0 when everything holds; prints one line per check.

import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";

const CHANNELS = {
  "/tick": "endoctl.TickRecord",
  "/audit": "endoctl.Transition",
  "/commands": "endoctl.Command",
  "/loop": "endoctl.LoopTiming",
};

function fail(message) {
  console.log(`FAIL: ${message}`);
  process.exit(1);
}

const path = process.argv[2];
if (!path) fail("usage: check_mcap.mjs FILE.mcap");
const reader = new McapStreamReader({ validateCrcs: true });
reader.append(new Uint8Array(readFileSync(path)));

const schemas = new Map();
const channels = new Map();
const metadata = new Map();
const attachments = [];
const counts = Object.fromEntries(Object.keys(CHANNELS).map((t) => [t, 0]));
let footer = false;
let lastTickNs = -1n;
for (let record; (record = reader.nextRecord()); ) {
  switch (record.type) {
    case "Schema":
      schemas.set(record.id, record);
      break;
    case "Channel":
      channels.set(record.id, record);
      break;
    case "Message": {
      const channel = channels.get(record.channelId);
      if (!channel) fail(`message ${record.sequence} on unknown channel ${record.channelId}`);
      counts[channel.topic] += 1;
      let value;
      try {
        value = JSON.parse(new TextDecoder().decode(record.data));
      } catch (e) {
        fail(`${channel.topic} message ${record.sequence}: not JSON (${e.message})`);
      }
      if (channel.topic === "/tick") {
        if (BigInt(value.t_us) * 1000n !== record.logTime) fail(`tick log time ${record.logTime}`);
        if (record.logTime <= lastTickNs) fail(`tick time ${record.logTime} after ${lastTickNs}`);
        lastTickNs = record.logTime;
      }
      break;
    }
    case "Metadata":
      metadata.set(record.name, record.metadata);
      break;
    case "Attachment":
      attachments.push(record);
      break;
    case "Footer":
      footer = true;
      break;
  }
}
if (!reader.done() || !footer) fail("the stream did not end with a footer");

const topics = {};
for (const c of channels.values()) {
  const s = schemas.get(c.schemaId);
  if (!s) fail(`${c.topic}: no schema`);
  if (c.messageEncoding !== "json" || s.encoding !== "jsonschema") {
    fail(`${c.topic}: encodings ${c.messageEncoding}/${s.encoding}`);
  }
  JSON.parse(new TextDecoder().decode(s.data));
  topics[c.topic] = s.name;
}
if (JSON.stringify(topics, Object.keys(CHANNELS)) !== JSON.stringify(CHANNELS)) {
  fail(`channels ${JSON.stringify(topics)}`);
}
console.log(`ok: channels and JSON schemas ${Object.keys(topics).sort().join(", ")}`);

const config = metadata.get("endoctl.config");
const run = metadata.get("endoctl.run");
if (!config || !run) fail(`metadata records ${[...metadata.keys()]}`);
for (const key of ["format", "config", "config_sha256", "endoctl_version"]) {
  if (!config.get(key)) fail(`endoctl.config has no ${key}`);
}
const byName = new Map(attachments.map((a) => [a.name, new TextDecoder().decode(a.data)]));
if (byName.get("config") !== config.get("config")) fail("the config attachment");
const named = [...config.keys()].filter((k) => k.startsWith("file:")).map((k) => k.slice(5));
if (byName.size !== named.length + 1 || !named.every((n) => byName.has(n))) {
  fail(`attachments ${[...byName.keys()]}, files named ${named}`);
}
console.log(`ok: metadata endoctl.config (format ${config.get("format")}), endoctl.run, config attachment`);

const ticks = Number(run.get("ticks"));
if (counts["/tick"] !== ticks) fail(`${counts["/tick"]} /tick messages, the run says ${ticks}`);
if (counts["/loop"] !== ticks) fail(`${counts["/loop"]} /loop messages for ${ticks} ticks`);
if (counts["/audit"] < 1) fail("no /audit message");
console.log(`ok: ${JSON.stringify(counts)} messages, CRCs valid, every message JSON`);
