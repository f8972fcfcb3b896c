// A real Foxglove WebSocket client for tests/live.rs: @foxglove/ws-protocol over `ws`.
//
//   node client.mjs URL [TOPICS] [TIMEOUT_S]
//
// Connects to URL (retrying until the server is up, or the timeout), subscribes to TOPICS
// (comma-separated; default /gripper/state, the run's samples) as they are advertised,
// and prints each message it receives as one line of JSON on stdout:
//   {"topic": ..., "schemaName": ..., "logTimeNs": "...", "raw": "...", "message": {...}}
// (the first line for a topic also carries its channel's schema, so the test can compare
// it with the log's). Exits 0 when the server closes the connection after having sent
// at least one message, 1 on the timeout or an error; notes go to stderr.
// The package is CommonJS: its exports come as the default export.
import wsProtocol from "@foxglove/ws-protocol";
const { FoxgloveClient } = wsProtocol;
import WebSocket from "ws";

const url = process.argv[2];
const topics = new Set((process.argv[3] ?? "/gripper/state").split(","));
const timeoutS = Number(process.argv[4] ?? "60");
if (!url) {
  console.error("usage: node client.mjs URL [TOPICS] [TIMEOUT_S]");
  process.exit(2);
}

const deadline = Date.now() + timeoutS * 1000;
const decoder = new TextDecoder();
let received = 0;

const timer = setTimeout(() => {
  console.error(`client: timed out after ${timeoutS} s with ${received} messages`);
  process.exit(1);
}, timeoutS * 1000);

function connect() {
  // The foxglove SDK's server (0.30) speaks `foxglove.sdk.v1`, the same wire protocol
  // as ws-protocol's `foxglove.websocket.v1` (channels advertised with inline schemas);
  // it answers 400 to a client that offers only the latter, so offer both.
  const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  let opened = false;
  ws.on("open", () => {
    opened = true;
  });
  ws.on("error", (error) => {
    if (!opened) {
      // Not up yet: try again shortly (the test starts the client first).
      ws.removeAllListeners("close");
      if (Date.now() < deadline) {
        setTimeout(connect, 100);
      }
      return;
    }
    console.error(`client: ${error.message ?? error}`);
  });
  const client = new FoxgloveClient({ ws });
  const channels = new Map();
  const schemaShown = new Set();
  client.on("advertise", (advertised) => {
    for (const channel of advertised) {
      if (topics.has(channel.topic)) {
        const subscription = client.subscribe(channel.id);
        channels.set(subscription, channel);
        console.error(`client: subscribed to ${channel.topic} (channel ${channel.id})`);
      }
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const channel = channels.get(subscriptionId);
    if (!channel) {
      return;
    }
    const text = decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    const line = {
      topic: channel.topic,
      schemaName: channel.schemaName,
      logTimeNs: timestamp.toString(),
      // The bytes as sent (JSON is text), to compare with the log's byte for byte.
      raw: text,
      message: JSON.parse(text),
    };
    if (!schemaShown.has(channel.topic)) {
      schemaShown.add(channel.topic);
      line.schemaEncoding = channel.schemaEncoding;
      line.encoding = channel.encoding;
      line.schema = channel.schema;
    }
    received += 1;
    process.stdout.write(JSON.stringify(line) + "\n");
  });
  client.on("close", () => {
    if (!opened) {
      return;
    }
    clearTimeout(timer);
    console.error(`client: server closed the connection after ${received} messages`);
    process.exitCode = received > 0 ? 0 : 1;
  });
}

connect();
