// A client of Tandem's Foxglove bridge that pushes the beam, as Foxglove's Teleop panel does
// (@foxglove/ws-protocol's FoxgloveClient over `ws`): it waits for serverInfo with the
// clientPublish capability, advertises a JSON geometry_msgs/msg/Twist channel and sends
// linear.y = LINEAR_Y at RATE_HZ for SECONDS, then one tandem::HumanForceCmd far above the
// plant's bound with a 1 ms hold. Meanwhile it sends three bad requests -- a channel with the
// cdr encoding, a message on a channel it never advertised, a Twist whose linear.x is a string
// -- to see the protocol's error status for each while its pushes go on.
// Prints one JSON object: serverInfo, every status, the messages sent.
// Usage: node foxglove_push.cjs URL SECONDS LINEAR_Y RATE_HZ
"use strict";
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");

const [url, seconds, linearY, rateHz] = [process.argv[2], Number(process.argv[3]), Number(process.argv[4]),
  Number(process.argv[5] || 20)];
const out = { server_info: null, statuses: [], twists_sent: 0, bad_sent: 0 };
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const encode = (object) => new TextEncoder().encode(JSON.stringify(object));

function finish(code) {
  process.stdout.write(JSON.stringify(out) + "\n");
  process.exit(code);
}

client.on("error", (error) => { out.error = String(error); finish(1); });
client.on("status", (status) => { out.statuses.push(status); });
client.on("serverInfo", (info) => {
  out.server_info = info;
  if (!info.capabilities.includes("clientPublish")) {
    out.error = "the server does not offer clientPublish";
    finish(1);
  }
  const twist = client.advertise({ topic: "/cmd_vel", encoding: "json", schemaName: "geometry_msgs/msg/Twist" });
  const direct = client.advertise({ topic: "/tandem_push", encoding: "json", schemaName: "tandem::HumanForceCmd" });
  client.advertise({ topic: "/in_cdr", encoding: "cdr", schemaName: "geometry_msgs/msg/Twist" });   // refused
  out.bad_sent += 1;
  const started = Date.now();
  const timer = setInterval(() => {
    if (Date.now() - started >= seconds * 1000) {
      clearInterval(timer);
      // Far above plant.live_push.max_force_n, held 1 ms: the plant applies its bound.
      client.sendMessage(direct, encode({ force_n: [0, 0, 500], hold_s: 0.001 }));
      setTimeout(() => finish(0), 1000);
      return;
    }
    client.sendMessage(twist, encode({ linear: { x: 0, y: linearY, z: 0 }, angular: { x: 0, y: 0, z: 0 } }));
    out.twists_sent += 1;
    if (out.twists_sent === 5) {
      client.sendMessage(777, encode({ linear: { x: 1, y: 0, z: 0 } }));            // never advertised
      client.sendMessage(twist, encode({ linear: { x: "fast", y: 0, z: 0 } }));      // not a number
      out.bad_sent += 2;
    }
  }, 1000 / rateHz);
});
setTimeout(() => { out.error = "no serverInfo within 20 s"; finish(1); }, 20000 + seconds * 1000 + 2000);
