// Foxglove's MCAP readers (npm @mcap/core, decompression from @mcap/support) on a file:
// the stream reader with CRC validation (every record in order, each chunk's CRC and the
// data section's), and the indexed reader (summary, chunk and message indexes, CRCs
// validated), which must find the same messages per topic; every Imu and MagneticField
// payload is decoded with @foxglove/rosmsg2-serialization from the schema in the file.
// usage: node read_mcap.mjs FILE.mcap   -> prints {"topics": {...}, "messages": N}
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse as parseMsg } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

function fail(msg) {
  console.error(`read_mcap: FAIL: ${msg}`);
  process.exit(1);
}

const path = process.argv[2];
const bytes = new Uint8Array(await readFile(path));
const decompressHandlers = await loadDecompressHandlers();

// 1. Stream: every record, CRCs validated.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const streamed = {};
const channels = new Map();
let sawDataEnd = false;
let sawFooter = false;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type === "Channel") channels.set(r.id, r.topic);
  if (r.type === "Message") {
    const t = channels.get(r.channelId);
    if (t === undefined) fail(`message on channel ${r.channelId} before its Channel record`);
    streamed[t] = (streamed[t] ?? 0) + 1;
  }
  if (r.type === "DataEnd") sawDataEnd = true;
  if (r.type === "Footer") sawFooter = true;
}
if (!stream.done()) fail("the stream reader did not reach the end of the file");
if (!sawDataEnd || !sawFooter) fail("no Data End or Footer");

// 2. Indexed: through the summary and the indexes.
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
if (reader.header.profile !== "ros2") fail(`profile ${reader.header.profile}`);
const decoders = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (!schema || schema.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") {
    fail(`${ch.topic}: schema ${schema?.encoding}, messages ${ch.messageEncoding}`);
  }
  if (/sensor_msgs\/msg\/(Imu|MagneticField)$/.test(schema.name)) {
    const defs = parseMsg(new TextDecoder().decode(schema.data), { ros2: true });
    decoders.set(id, new MessageReader(defs));
  }
}
const indexed = {};
let decoded = 0;
let last = -1n;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const t = reader.channelsById.get(m.channelId).topic;
  indexed[t] = (indexed[t] ?? 0) + 1;
  if (m.logTime < last) fail("readMessages is not in log time order");
  last = m.logTime;
  const d = decoders.get(m.channelId);
  if (d) {
    const msg = d.readMessage(m.data);
    if (!msg.header || typeof msg.header.frame_id !== "string") fail(`${t}: no header`);
    decoded += 1;
  }
}
const a = JSON.stringify(Object.entries(streamed).sort());
const b = JSON.stringify(Object.entries(indexed).sort());
if (a !== b) fail(`stream reader ${a} != indexed reader ${b}`);
const total = Object.values(indexed).reduce((x, y) => x + y, 0);
if (reader.statistics && reader.statistics.messageCount !== BigInt(total)) {
  fail(`statistics say ${reader.statistics.messageCount} messages, the indexes give ${total}`);
}
console.log(JSON.stringify({ topics: indexed, messages: total, decoded }));
