// A Foxglove WebSocket client built on Foxglove's own libraries (@foxglove/ws-protocol,
// @foxglove/rosmsg2-serialization), as a peer of trifuse's live view.
//
// usage: node client.mjs ws://HOST:PORT SECONDS OUT.jsonl [--stall]
// Subscribes to every channel the server advertises; decodes the CDR ones with their
// ros2msg schemas and writes the imu/* messages as JSON lines (check_bag.py's format).
// --stall: subscribes, then never reads the socket again (a client that reads nothing).
// Prints one JSON summary at the end: the channels advertised and the messages decoded.
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";
import { writeFileSync } from "node:fs";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = rosmsg2;
const [url, seconds, out] = process.argv.slice(2);
const stall = process.argv.includes("--stall");
// The Foxglove SDK server speaks foxglove.sdk.v1 (the ws-protocol spec, inline schemas).
const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const channels = new Map(); // channel id -> {topic, reader}
const subs = new Map(); // subscription id -> channel id
const advertised = [];
const counts = {};
const lines = [];
let serverName = null;

const vec = (v) => [v.x, v.y, v.z];
function asLine(topic, m) {
  // Foxglove decodes builtin_interfaces/Time as {sec, nsec}.
  const s = m.header.stamp;
  const d = { topic, sec: s.sec, nanosec: s.nanosec ?? s.nsec, frame_id: m.header.frame_id };
  if (m.orientation) {
    const o = m.orientation;
    Object.assign(d, {
      orientation: [o.x, o.y, o.z, o.w],
      orientation_covariance: Array.from(m.orientation_covariance),
      angular_velocity: vec(m.angular_velocity),
      angular_velocity_covariance: Array.from(m.angular_velocity_covariance),
      linear_acceleration: vec(m.linear_acceleration),
      linear_acceleration_covariance: Array.from(m.linear_acceleration_covariance),
    });
  } else if (m.magnetic_field) {
    Object.assign(d, {
      magnetic_field: vec(m.magnetic_field),
      magnetic_field_covariance: Array.from(m.magnetic_field_covariance),
    });
  } else {
    Object.assign(d, { temperature: m.temperature, variance: m.variance });
  }
  return d;
}

client.on("serverInfo", (info) => { serverName = info.name; });
client.on("advertise", (chs) => {
  for (const ch of chs) {
    advertised.push({ topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding });
    let reader = null;
    if (ch.encoding === "cdr" && ch.schemaEncoding === "ros2msg") {
      reader = new MessageReader(parse(ch.schema, { ros2: true }));
    }
    channels.set(ch.id, { topic: ch.topic, reader });
    subs.set(client.subscribe(ch.id), ch.id);
  }
  if (stall) {
    // Subscribed to everything, then never read again: the server must not wait for us.
    setTimeout(() => ws._socket.pause(), 50);
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const ch = channels.get(subs.get(subscriptionId));
  if (!ch) return;
  counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
  if (ch.reader && /\/imu\/(data_raw|data|mag|temperature)$/.test(ch.topic)) {
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    lines.push(JSON.stringify(asLine(ch.topic, ch.reader.readMessage(bytes))));
  }
});
client.on("error", (e) => { console.error(`client error: ${e?.message ?? e}`); });

setTimeout(() => {
  if (out) writeFileSync(out, lines.map((l) => l + "\n").join(""));
  console.log(JSON.stringify({ server: serverName, advertised, counts }));
  process.exit(0);
}, Number(seconds) * 1000);
