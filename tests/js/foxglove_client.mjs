// foxglove_client.mjs PORT: a live check of the resident's --foxglove server with Foxglove's own
// client library, npm @foxglove/ws-protocol (over npm ws; both pinned in package.json): while a
// second client subscribes to everything and then stops reading (stalled), the first subscribes
// to /state and /tf, must receive >= 90 messages per second of each for 3 s, and decodes them
// with the schemas the server advertised. Prints one JSON line; exit 0 when it all holds, 1 with
// one line naming the problem.
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const url = `ws://127.0.0.1:${process.argv[2]}`;
const fail = (why) => {
  console.log("foxglove_client.mjs: " + why);
  process.exit(1);
};
setTimeout(() => fail("timed out"), 20000).unref();

// the stalled client: subscribes to every channel, then never reads again
const stalled = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
await new Promise((resolve, reject) => {
  stalled.on("error", reject);
  stalled.on("message", (data, isBinary) => {
    if (isBinary) return;
    const m = JSON.parse(data.toString());
    if (m.op !== "advertise") return;
    stalled.send(JSON.stringify({ op: "subscribe", subscriptions: m.channels.map((c) => ({ id: c.id, channelId: c.id })) }));
    stalled.pause();
    resolve();
  });
});

// the live client
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const subs = new Map(); // subscription id → { topic, type, n }
let serverName = null, t0 = null;
client.on("serverInfo", (info) => (serverName = info.name));
client.on("advertise", (channels) => {
  for (const c of channels) {
    if (c.topic !== "/state" && c.topic !== "/tf") continue;
    if (c.encoding !== "protobuf" || c.schemaEncoding !== "protobuf") fail(c.topic + " is not protobuf");
    const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(Buffer.from(c.schema, "base64")));
    subs.set(client.subscribe(c.id), { topic: c.topic, type: root.lookupType(c.schemaName), n: 0, last: null });
  }
});
const result = await new Promise((resolve) => {
  client.on("message", ({ subscriptionId, data }) => {
    const s = subs.get(subscriptionId);
    if (!s) return;
    t0 ??= performance.now();
    const elapsed = (performance.now() - t0) / 1000;
    if (elapsed > 3) return resolve(elapsed);
    ++s.n;
    s.last = data;
  });
});
const counts = {};
for (const s of subs.values()) {
  counts[s.topic] = s.n / result;
  const msg = s.type.toObject(s.type.decode(new Uint8Array(s.last.buffer, s.last.byteOffset, s.last.byteLength)), { longs: Number });
  if (s.topic === "/state" && (msg.servos?.length !== 18 || !(msg.cycle > 0))) fail("a /state message does not decode as an 18-servo StateFrame");
  if (s.topic === "/tf" && (msg.transforms?.length < 19 || msg.transforms[0].parent_frame_id !== "world")) fail("a /tf message does not decode as world → torso → links");
}
for (const t of ["/state", "/tf"]) if (!(counts[t] >= 90)) fail(`${t}: ${counts[t]?.toFixed(1)} messages/s (expected >= 90)`);
console.log(JSON.stringify({ server: serverName, per_second: counts }));
client.close();
stalled.terminate();
process.exit(0);
