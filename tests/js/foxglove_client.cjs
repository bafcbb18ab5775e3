// An independent client of Tandem's Foxglove WebSocket bridge (`tandem monitor foxglove`):
// @foxglove/ws-protocol's FoxgloveClient over the `ws` package. It waits for serverInfo and
// the advertisement of TOPIC, subscribes to it, decodes every message with the advertised
// omgidl schema (@foxglove/omgidl-parser, @foxglove/omgidl-serialization), and meanwhile sends
// two bad requests on the same socket -- text that is not JSON, and a subscription to a
// channel that was never advertised -- to see the protocol's error status and that the bridge
// keeps serving. Prints one JSON object: serverInfo, the advertised topics, every status,
// the message count, the first and last decoded step and their receive times (a JSON channel:
// the first and last message itself).
// Usage: node foxglove_client.cjs URL TOPIC SECONDS [bad|good]   (good: no bad requests)
"use strict";
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

const [url, topic, seconds] = [process.argv[2], process.argv[3], Number(process.argv[4] || 2)];
const sendBadInput = (process.argv[5] || "bad") === "bad";
const out = { server_info: null, topics: [], statuses: [], count: 0, count_after_bad_input: 0, time_frames: 0 };
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let reader = null;
let subscription = null;
let badInputSent = false;

function finish(code) {
  process.stdout.write(JSON.stringify(out, (_k, v) => (typeof v === "bigint" ? v.toString() : v)) + "\n");
  process.exit(code);
}

client.on("error", (error) => { out.error = String(error); finish(1); });
client.on("serverInfo", (info) => { out.server_info = info; });
client.on("status", (status) => { out.statuses.push(status); });
client.on("time", () => { out.time_frames += 1; });
client.on("advertise", (channels) => {
  for (const channel of channels) {
    out.topics.push(channel.topic);
    if (channel.topic !== topic || subscription !== null) continue;
    out.schema_name = channel.schemaName;
    out.schema_encoding = channel.schemaEncoding;
    out.encoding = channel.encoding;
    // The bridge's derived channels (/scene, /tf) are JSON with a JSON Schema; the rest CDR.
    if (channel.encoding === "json") {
      JSON.parse(channel.schema);   // throws (and fails the client) if the schema is not JSON
      const text = new TextDecoder();
      reader = { readMessage: (bytes) => JSON.parse(text.decode(bytes)) };
    } else {
      reader = new MessageReader(channel.schemaName, parseIDL(channel.schema));
    }
    subscription = client.subscribe(channel.id);
    setTimeout(() => {
      // Garbage and an unknown channel, on the socket the subscription lives on.
      if (sendBadInput) {
        ws.send("this is not JSON");
        ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 4242, channelId: 987654 }] }));
      }
      badInputSent = true;
    }, (seconds * 1000) / 2);
    setTimeout(() => finish(0), seconds * 1000);
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  if (subscriptionId !== subscription) return;
  const sample = reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  out.count += 1;
  if (badInputSent) out.count_after_bad_input += 1;
  const seen = sample.header ? { step: sample.header.step, receive_ns: timestamp } : { sample, receive_ns: timestamp };
  if (out.count === 1) out.first = seen;
  out.last = seen;
});
setTimeout(() => { out.error = `no advertisement of ${topic} within 20 s`; finish(1); }, 20000 + seconds * 1000);
