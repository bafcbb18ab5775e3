// An independent reader of a Tandem MCAP recording (npm: @mcap/core, @mcap/nodejs,
// @mcap/support, @foxglove/omgidl-parser, @foxglove/omgidl-serialization). Reads the file twice:
// through its summary and chunk indexes (McapIndexedReader) and as a stream of records with
// every CRC checked (McapStreamReader); parses each schema's IDL and decodes every message with
// it. Prints one JSON object: per channel the counts of both readers, the schema's name, the
// decoded first and last sample (and every 500th step of tandem::PlantState); the Statistics record; the metadata; and any error.
// Usage: node read_mcap.cjs FILE.mcap
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { loadDecompressHandlers } = require("@mcap/support");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

function plain(value) {
  // BigInt (uint64/int64) as a decimal string, typed arrays as arrays: JSON-safe.
  return JSON.parse(JSON.stringify(value, (_k, v) =>
    typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? Array.from(v) : v));
}

async function main() {
  const path = process.argv[2];
  const decompressHandlers = await loadDecompressHandlers();
  const out = { channels: {}, metadata: {}, statistics: null };

  // 1. Indexed: summary, chunk indexes, message indexes.
  const handle = await fs.promises.open(path, "r");
  const indexed = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
  const readers = new Map();
  for (const [id, channel] of indexed.channelsById) {
    const schema = indexed.schemasById.get(channel.schemaId);
    if (channel.messageEncoding === "json") {
      // A derived JSON channel (the 3D scene): its JSON Schema must parse, its messages too.
      JSON.parse(new TextDecoder().decode(schema.data));
      const text = new TextDecoder();
      readers.set(id, { readMessage: (bytes) => JSON.parse(text.decode(bytes)) });
    } else {
      const definitions = parseIDL(new TextDecoder().decode(schema.data));
      readers.set(id, new MessageReader(schema.name, definitions));
    }
    out.channels[channel.topic] = { id, schema: schema.name, schema_encoding: schema.encoding,
                                    message_encoding: channel.messageEncoding, indexed_count: 0, stream_count: 0 };
  }
  const byId = new Map([...indexed.channelsById].map(([id, c]) => [id, out.channels[c.topic]]));
  for await (const message of indexed.readMessages()) {
    const entry = byId.get(message.channelId);
    const decoded = readers.get(message.channelId).readMessage(message.data);
    if (entry.indexed_count === 0) entry.first = plain({ log_time: message.logTime, publish_time: message.publishTime, sample: decoded });
    entry.last = plain({ log_time: message.logTime, publish_time: message.publishTime, sample: decoded });
    entry.indexed_count += 1;
    // Every 500th step of the plant state, decoded, for comparison with the run's own values.
    if (entry.schema === "tandem::PlantState" && decoded.header.step % 500n === 0n) {
      (entry.every_500 = entry.every_500 || []).push(plain(decoded));
    }
  }
  const stats = indexed.statistics;
  out.statistics = stats && plain({ ...stats, channelMessageCounts: Object.fromEntries(stats.channelMessageCounts) });
  for await (const m of indexed.readMetadata()) out.metadata[m.name] = Object.fromEntries(m.metadata);
  await handle.close();

  // 2. Streamed, with every CRC validated.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(await fs.promises.readFile(path));
  const streamTopics = new Map();
  let record;
  let footer = false;
  while ((record = stream.nextRecord())) {
    if (record.type === "Channel") streamTopics.set(record.id, record.topic);
    if (record.type === "Message") out.channels[streamTopics.get(record.channelId)].stream_count += 1;
    if (record.type === "Footer") footer = true;
  }
  out.stream_done = stream.done();
  out.footer = footer;
  process.stdout.write(JSON.stringify(out) + "\n");
}

main().catch((error) => {
  process.stdout.write(JSON.stringify({ error: String(error && error.stack || error) }) + "\n");
  process.exit(1);
});
