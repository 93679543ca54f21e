// Watch a live run the way Lichtblick and older Foxglove apps do: with the npm
// `@foxglove/ws-protocol` client, subscribing to every advertised channel and decoding every
// message with the schema the server advertised for it (protobuf descriptors with
// protobufjs, JSON as JSON).
//
// Usage: node watch_live.js URL SUBPROTOCOL TIMEOUT_S
// Prints one JSON object: the negotiated subprotocol, the server's name, and per topic its
// schema, encodings, messages received and decoding failures (with the first error).

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");
const WebSocket = require("ws");

const [url, subprotocol, timeoutS] = process.argv.slice(2);

function decoderFor(channel) {
  if (channel.encoding === "protobuf" && channel.schemaEncoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64"));
    const type = protobuf.Root.fromDescriptor(set).lookupType(channel.schemaName);
    return (bytes) => type.toObject(type.decode(bytes));
  }
  if (channel.encoding === "json") {
    return (bytes) => JSON.parse(new TextDecoder().decode(bytes));
  }
  throw new Error(`${channel.topic}: no decoder for ${channel.encoding} / ${channel.schemaEncoding}`);
}

const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const topics = {};
const bySubscription = new Map();
const result = { protocol: null, serverName: null, topics, robotDescription: null };

function finish(code) {
  console.log(JSON.stringify(result));
  ws.terminate();
  process.exit(code);
}

client.on("open", () => {
  result.protocol = ws.protocol;
});
client.on("serverInfo", (info) => {
  result.serverName = info.name;
});
client.on("advertise", (channels) => {
  for (const channel of channels) {
    const entry = { schemaName: channel.schemaName, encoding: channel.encoding, messages: 0, failures: 0, firstError: null };
    topics[channel.topic] = entry;
    let decode;
    try {
      decode = decoderFor(channel);
    } catch (error) {
      entry.firstError = String(error);
      continue;
    }
    bySubscription.set(client.subscribe(channel.id), { entry, decode, topic: channel.topic });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const subscription = bySubscription.get(subscriptionId);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  try {
    const message = subscription.decode(bytes);
    subscription.entry.messages += 1;
    if (subscription.topic === "/robot_description") {
      result.robotDescription = message.data;
    }
  } catch (error) {
    subscription.entry.failures += 1;
    subscription.entry.firstError ??= String(error);
  }
  const all = Object.values(topics);
  if (all.length > 0 && all.every((t) => t.messages >= 2)) {
    finish(0);
  }
});
client.on("error", (error) => {
  result.error = String(error);
});
client.on("close", (event) => {
  result.closed = event.code ?? true;
  finish(1);
});
setTimeout(() => finish(1), Number(timeoutS) * 1000);
