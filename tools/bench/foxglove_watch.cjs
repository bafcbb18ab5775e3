// The bench's Foxglove client (tools/bench/harness.py, section recording, variant bridge): it
// connects to `tandem monitor foxglove`, subscribes to every channel as it is advertised (the
// derived /scene and /tf included), counts the messages and bytes it receives, and on SIGTERM
// prints one JSON object and exits. @foxglove/ws-protocol over `ws` (NODE_PATH: build/js).
// Usage: node foxglove_watch.cjs URL
"use strict";
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");

const out = { channels: 0, messages: 0, bytes: 0, by_topic: {} };
const topicOf = new Map();
const ws = new WebSocket(process.argv[2], [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
client.on("error", (error) => { out.error = String(error); });
client.on("advertise", (channels) => {
  for (const channel of channels) {
    topicOf.set(client.subscribe(channel.id), channel.topic);
    out.channels += 1;
  }
});
client.on("message", ({ subscriptionId, data }) => {
  out.messages += 1;
  out.bytes += data.byteLength;
  const topic = topicOf.get(subscriptionId);
  out.by_topic[topic] = (out.by_topic[topic] || 0) + 1;
});
process.on("SIGTERM", () => {
  process.stdout.write(JSON.stringify(out) + "\n");
  process.exit(0);
});
