// Watch a Foxglove WebSocket server the way Foxglove does, and print what came as JSON lines.
//
// Usage: node watch.mjs URL [SECONDS]
//
// The connection is the protocol's own client library (@foxglove/ws-protocol's
// FoxgloveClient over the `ws` package: node 20 has no global WebSocket); every
// advertised channel is subscribed, and each ros2msg/CDR message is decoded with the
// libraries Foxglove decodes ROS 2 channels with (@foxglove/rosmsg parses the schema,
// @foxglove/rosmsg2-serialization reads the CDR). One JSON object per line on stdout:
//   {"op":"serverInfo","name":...}
//   {"op":"advertise","channels":[{"topic","encoding","schemaName","schemaEncoding"}]}
//   {"op":"message","topic":...,"logTime":NANOSECONDS,"message":{...}}  (image bytes as their length)
//   {"op":"error","message":...} when the server refuses the connection or a message does not decode
//   {"op":"close","code":...} at the end
// It exits when the server closes the connection, or after SECONDS (default 300).

import wsProtocol from "@foxglove/ws-protocol"; // CommonJS packages: their exports hang off the default
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = rosmsg2;
// The Foxglove SDK's server (what `vinum run --foxglove` runs) speaks the same protocol under this name
// and refuses a handshake that offers only the library's "foxglove.websocket.v1" (400).
const SDK_SUBPROTOCOL = "foxglove.sdk.v1";

const [url, seconds = "300"] = process.argv.slice(2);
if (!url) {
  console.error("usage: node watch.mjs URL [SECONDS]");
  process.exit(2);
}

const print = (object, done) =>
  process.stdout.write(JSON.stringify(object, (_key, value) => (typeof value === "bigint" ? Number(value) : value)) + "\n", done);

// Byte arrays (JPEG bytes, raw images) are replaced by their length: the test needs their size, not their content.
const summarise = (value) => {
  if (value instanceof Uint8Array || value instanceof Int8Array) return { bytes: value.byteLength };
  if (ArrayBuffer.isView(value)) return Array.from(value);
  if (Array.isArray(value)) return value.map(summarise);
  if (value && typeof value === "object") return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, summarise(v)]));
  return value;
};

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, SDK_SUBPROTOCOL]) });
const subscribed = new Map(); // subscription id -> {topic, reader}

client.on("serverInfo", (info) => print({ op: "serverInfo", name: info.name, capabilities: info.capabilities }));
client.on("advertise", (channels) => {
  print({
    op: "advertise",
    channels: channels.map(({ topic, encoding, schemaName, schemaEncoding }) => ({ topic, encoding, schemaName, schemaEncoding })),
  });
  for (const channel of channels) {
    let reader;
    try {
      reader = channel.schemaEncoding === "ros2msg" && channel.encoding === "cdr" ? new MessageReader(parse(channel.schema, { ros2: true })) : undefined;
    } catch (error) {
      print({ op: "error", topic: channel.topic, message: `schema does not parse: ${error.message}` });
    }
    subscribed.set(client.subscribe(channel.id), { topic: channel.topic, reader });
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const { topic, reader } = subscribed.get(subscriptionId) ?? { topic: `?subscription ${subscriptionId}` };
  if (!reader) {
    print({ op: "message", topic, logTime: timestamp, message: null });
    return;
  }
  try {
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    print({ op: "message", topic, logTime: timestamp, message: summarise(reader.readMessage(bytes)) });
  } catch (error) {
    print({ op: "error", topic, message: `message does not decode: ${error.message}` });
  }
});
client.on("error", (error) => print({ op: "error", message: error.message }));
client.on("close", (event) => {
  // exit once stdout has taken this last line: process.exit() drops writes still queued
  // for a full pipe, which cut the last lines (the reader saw half a line and no "close")
  print({ op: "close", code: event.code }, () => process.exit(0));
});

setTimeout(() => {
  print({ op: "timeout", seconds: Number(seconds) }, () => process.exit(1));
}, Number(seconds) * 1000).unref();
