// check_mcap.mjs FILE.mcap LOG_INFO.json: an independent reading of a protobuf MCAP export with
// the ecosystem's own reader, @mcap/core (npm, pinned in tests/js/package.json; zstd by fzstd,
// protobuf by protobufjs): the indexed reader opens the file from its summary, finds the
// chunks, reads every message (CRCs validated), seeks to the middle, and decodes messages with
// the schemas the file embeds. Exit 0 when it all holds, 1 with one line naming the problem.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import { open, readFile } from "node:fs/promises";

function fail(why) {
  console.log("check_mcap.mjs: " + why);
  process.exit(1);
}

const [file, infoFile] = process.argv.slice(2);
const info = JSON.parse((await readFile(infoFile, "utf8")).trim().split("\n").pop());
const handle = await open(file, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const buf = new Uint8Array(Number(size));
    const { bytesRead } = await handle.read(buf, 0, Number(size), Number(offset));
    if (bytesRead !== Number(size)) throw new Error("short read");
    return buf;
  },
};
const decompressHandlers = { zstd: (buf, size) => decompress(buf, new Uint8Array(Number(size))) };

const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
if (reader.chunkIndexes.length === 0) fail("the indexed reader finds no chunks");
if (!reader.chunkIndexes.every((c) => c.compression === "zstd")) fail("chunks not zstd");
if (!reader.statistics) fail("no Statistics in the summary");

const topicOf = (id) => reader.channelsById.get(id).topic;
const counts = {};
let last = -1n, n = 0, first = null;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const t = topicOf(m.channelId);
  counts[t] = (counts[t] ?? 0) + 1;
  if (m.logTime < last) fail("messages out of log-time order");
  last = m.logTime;
  first ??= m.logTime;
  ++n;
}
if (BigInt(n) !== reader.statistics.messageCount) fail(`read ${n} messages, Statistics say ${reader.statistics.messageCount}`);
const frames = info.counts.state;
for (const t of ["/state", "/tf"])
  if (counts[t] !== frames) fail(`${counts[t]} messages on ${t}, the log has ${frames} state records`);
for (const [type, topic] of [["mode_command", "/commands/mode"], ["server_info", "/server_info"], ["mode_change", "/mode"]])
  if ((info.counts[type] ?? 0) !== (counts[topic] ?? 0)) fail(`${counts[topic]} messages on ${topic}, the log has ${info.counts[type]} ${type} records`);

// seek: from the middle of the session, the reader starts there
const mid = first + (last - first) / 2n;
let after = 0, firstAfter = null;
for await (const m of reader.readMessages({ topics: ["/state"], startTime: mid })) {
  firstAfter ??= m.logTime;
  ++after;
}
if (firstAfter === null || firstAfter < mid || after >= frames || after === 0) fail("seeking to the middle does not work");

// decode with the embedded schemas
const types = new Map();
function decoder(channelId) {
  if (types.has(channelId)) return types.get(channelId);
  const ch = reader.channelsById.get(channelId);
  const schema = reader.schemasById.get(ch.schemaId);
  if (ch.messageEncoding !== "protobuf" || schema.encoding !== "protobuf") return null;
  const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(schema.data));
  const type = root.lookupType(schema.name);
  types.set(channelId, type);
  return type;
}
let state = null, tf = null;
for await (const m of reader.readMessages({ topics: ["/state", "/tf"], startTime: mid })) {
  const type = decoder(m.channelId);
  if (!type) fail(topicOf(m.channelId) + " is not a protobuf channel");
  const msg = type.toObject(type.decode(m.data), { longs: Number, defaults: true });
  if (topicOf(m.channelId) === "/state") state ??= msg;
  else tf ??= msg;
  if (state && tf) break;
}
if (!state || state.servos.length !== 18 || !(state.cycle > 0) || !(state.time > 0))
  fail("a /state message does not decode as an 18-servo bipedlab.wire.StateFrame");
if (!tf || tf.transforms.length < 19 || tf.transforms[0].parent_frame_id !== "world" || tf.transforms[0].child_frame_id !== "torso")
  fail("a /tf message does not decode as foxglove.FrameTransforms world → torso → links");
let urdf = null;
for await (const a of reader.readAttachments({ name: "robot.urdf", validateCrcs: true })) urdf = new TextDecoder().decode(a.data);
if (!urdf || !urdf.includes("<robot name=")) fail("no robot.urdf attachment");

// and the streaming reader (no index) reads the same number of messages
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(await readFile(file));
let streamed = 0;
for (let r; (r = stream.nextRecord()); ) if (r.type === "Message") ++streamed;
if (!stream.done()) fail("the streaming reader did not reach the end");
if (streamed !== n) fail(`the streaming reader reads ${streamed} messages, the indexed one ${n}`);

await handle.close();
console.log(`check_mcap.mjs: ok, ${reader.chunkIndexes.length} zstd chunks, ${n} messages on ${reader.channelsById.size} channels, ` +
  `${after} /state messages from the middle on, /state cycle ${state.cycle} and ${tf.transforms.length} transforms decoded`);
