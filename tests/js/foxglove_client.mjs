// Foxglove's own client against rrcsim's live server (tests/test_foxglove_live.py):
// @foxglove/ws-protocol speaks foxglove.websocket.v1 over `ws`, @foxglove/rosmsg parses each
// channel's ros2msg schema and @foxglove/rosmsg2-serialization decodes its CDR messages.
//
//   node foxglove_client.mjs probe URL OUT
//     connect, wait for the channels the server advertises, try what a window must refuse
//     (advertise a channel and publish on it, call a service), then write OUT (JSON):
//     {serverInfo, channels, services, statuses (and service call failures), subprotocol} and exit.
//   node foxglove_client.mjs collect URL OUT TOPIC...
//     subscribe to TOPICs once advertised, print "subscribed TOPIC..." on stdout, then write
//     each message decoded as one JSON line {topic, log_time, msg} into OUT until the server
//     closes the connection or SIGTERM; print "collected N" and exit 0.
// Integers of 64 bits (BigInt) are written as strings; every float as JSON's shortest exact form.
import fs from "node:fs";
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

// CommonJS packages: their exports through the default import
const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = rosmsg2;

const [mode, url, out, ...topics] = process.argv.slice(2);
if (!["probe", "collect"].includes(mode) || !url || !out) {
  console.error("usage: node foxglove_client.mjs probe|collect URL OUT [TOPIC...]");
  process.exit(2);
}

function plain(value) {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

// The protocol's two names: foxglove-sdk (and foxglove_bridge 3) speak foxglove.websocket.v1 as
// "foxglove.sdk.v1", the same messages under a new name; ws-protocol's client speaks either
const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const state = { serverInfo: null, channels: [], services: [], statuses: [], subprotocol: null };
ws.on("open", () => (state.subprotocol = ws.protocol));
client.on("error", (err) => {
  console.error(`client error: ${err.message ?? err}`);
  process.exit(1);
});
client.on("serverInfo", (info) => (state.serverInfo = info));
client.on("status", (status) => state.statuses.push(status));
client.on("advertiseServices", (services) => state.services.push(...services));

if (mode === "probe") {
  client.on("advertise", (channels) => {
    state.channels.push(...channels);
    // what a window refuses: a client channel and a message on it, and a service call
    const id = client.advertise({ topic: "/velocity_command", encoding: "cdr",
      schemaName: "sensor_msgs/msg/JointState" });
    client.sendMessage(id, new Uint8Array([0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]));
    client.sendServiceCallRequest({ serviceId: 1, callId: 1, encoding: "cdr",
      data: new DataView(new Uint8Array([0, 1, 0, 0]).buffer) });
    // the server answers in order: once a parameter request (also refused: no capability) is
    // answered, the answers to the above are in
    client.getParameters(["x"], "last");
  });
  client.on("serviceCallFailure", (failure) => state.statuses.push(failure));
  client.on("status", (status) => {
    if (status.message.includes("parameters")) {
      fs.writeFileSync(out, JSON.stringify(plain(state)));
      client.close();
      process.exit(0);
    }
  });
} else {
  const readers = new Map(); // channel id -> {topic, reader}
  const fd = fs.openSync(out, "w");
  let count = 0;
  const finish = () => {
    fs.closeSync(fd);
    console.log(`collected ${count}`);
    process.exit(0);
  };
  client.on("advertise", (channels) => {
    const mine = channels.filter((c) => topics.includes(c.topic));
    for (const c of mine) {
      const definitions = parse(c.schema, { ros2: true });
      const subscription = client.subscribe(c.id);
      readers.set(subscription, { topic: c.topic, reader: new MessageReader(definitions) });
    }
    if (mine.length) console.log(`subscribed ${mine.map((c) => c.topic).join(" ")}`);
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const sub = readers.get(subscriptionId);
    if (!sub) return;
    const msg = sub.reader.readMessage(data);
    fs.writeSync(fd, JSON.stringify({ topic: sub.topic, log_time: timestamp.toString(),
      msg: plain(msg) }) + "\n");
    count += 1;
  });
  client.on("close", finish);
  process.on("SIGTERM", finish);
}
