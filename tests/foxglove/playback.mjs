// How Foxglove plays a hybridlab recording: read it with Foxglove's own MCAP libraries (@mcap/core's
// indexed reader, @mcap/support's zstd and protobuf descriptors, protobufjs), messages in log-time order
// as Foxglove's player takes them, every message decoded from the schema embedded in the file.
// Usage: node tests/foxglove/playback.mjs FILE.mcap  -> one JSON line on stdout (tests/view/test_rerun.py).
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";

const file = await open(process.argv[2], "r");
const size = BigInt((await file.stat()).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await file.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: await loadDecompressHandlers(),
});
const types = new Map(); // schema id -> protobufjs Type
for (const [id, schema] of reader.schemasById) {
  types.set(id, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
}
const topics = {};
let previous = -1n;
let inOrder = true;
for await (const message of reader.readMessages()) {
  if (message.logTime < previous) inOrder = false;
  previous = message.logTime;
  const channel = reader.channelsById.get(message.channelId);
  const type = types.get(channel.schemaId);
  const t = topics[channel.topic] ?? (topics[channel.topic] = {
    kind: channel.metadata.get("kind"), messages: 0, logTimes: new Set(), stepsRise: true,
    lastStep: -1, worstNs: 0, firstLogTime: null, lastLogTime: null, publishBeforeLog: 0,
  });
  const decoded = type.toObject(type.decode(message.data), { longs: Number, defaults: true });
  t.messages += 1;
  t.logTimes.add(message.logTime);
  const step = Number(decoded.step ?? 0);
  if (step < t.lastStep) t.stepsRise = false;
  t.lastStep = step;
  const off = Math.abs(Number(message.logTime) - Math.round(Number(decoded.t ?? 0) * 1e9));
  t.worstNs = Math.max(t.worstNs, off);
  t.firstLogTime ??= Number(message.logTime);
  t.lastLogTime = Number(message.logTime);
}
await file.close();
const out = {};
for (const [topic, t] of Object.entries(topics)) {
  out[topic] = {
    kind: t.kind, messages: t.messages, distinct_log_times: t.logTimes.size, steps_rise: t.stepsRise,
    worst_log_time_vs_t_ns: t.worstNs, first_log_time_ns: t.firstLogTime, last_log_time_ns: t.lastLogTime,
  };
}
console.log(JSON.stringify({ log_time_order: inOrder, topics: out }));
