// Copyright 2026 The lv_aeroelastic Authors
// SPDX-License-Identifier: Apache-2.0
//
// A Foxglove WebSocket client for the live-view tests: the protocol side is
// @foxglove/ws-protocol's FoxgloveClient, the decoding @foxglove/rosmsg (ros2msg schemas) and
// @foxglove/rosmsg2-serialization (CDR), as the Foxglove app does it; nothing of the server's.
//
// node client.mjs '<plan JSON>'  prints one JSON line: what it saw and what it was answered.
// plan: {url, waitTopics: [topic, ...], timeoutMs,
//        steps: [{op: "get"} | {op: "set", name, value} | {op: "setMany", name, values, count} |
//                {op: "call", service, request, extra} | {op: "wait", topics: [...]} |
//                {op: "waitTime", count} | {op: "mark"} | {op: "sleep", ms} |
//                {op: "subscribeParams", names} | {op: "waitParam", name, value} |
//                {op: "stall", ms} | {op: "stall", signal, until, topic} |
//                {op: "waitMore", topic, count}]}

import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";
import fs from "node:fs";

const { FoxgloveClient } = wsProtocol;  // CommonJS packages: their default export
const { parse } = rosmsg;
const { MessageReader, MessageWriter } = serialization;

const plan = JSON.parse(process.argv[2]);
const SUBPROTOCOL = "foxglove.sdk.v1";
const report = {
  subprotocol: null, serverInfo: null, channels: {}, messages: {}, services: [],
  parameters: {}, statuses: [], times: 0, lastTime: null, answers: [], errors: [],
};
const readers = new Map();     // subscription id -> {topic, reader}
const services = new Map();    // service name -> advertised service
const pending = new Map();     // request id / call id -> resolve
let callId = 1;

// JSON-safe copy of a decoded message (BigInt, typed arrays)
function plain(value) {
  if (typeof value === "bigint") return Number(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

function finish(code) {
  process.stdout.write(JSON.stringify(report) + "\n");
  process.exit(code);
}

const deadline = setTimeout(() => {
  report.errors.push("timeout");
  finish(1);
}, plan.timeoutMs ?? 30000);

const ws = new WebSocket(plan.url, [SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });

function waitFor(id) {
  return new Promise((resolve) => pending.set(id, resolve));
}

function received(topics) {
  return topics.every((t) => (report.messages[t]?.count ?? 0) > 0);
}

async function until(predicate) {
  while (!predicate()) await new Promise((r) => setTimeout(r, 20));
}

client.on("open", () => { report.subprotocol = ws.protocol; });
client.on("error", (err) => report.errors.push(String(err?.message ?? err)));
client.on("close", () => report.errors.push("closed by the server"));
client.on("serverInfo", (info) => { report.serverInfo = info; });
client.on("status", (status) => report.statuses.push(status));
client.on("time", (event) => {
  report.times += 1;
  report.lastTime = Number(event.timestamp);
});
client.on("advertise", (channels) => {
  for (const channel of channels) {
    report.channels[channel.topic] = {
      encoding: channel.encoding, schemaName: channel.schemaName,
      schemaEncoding: channel.schemaEncoding,
    };
    try {
      const reader = new MessageReader(parse(channel.schema, { ros2: true }));
      const id = client.subscribe(channel.id);
      readers.set(id, { topic: channel.topic, reader });
    } catch (err) {
      report.errors.push(`${channel.topic}: schema: ${err.message}`);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const { topic, reader } = readers.get(subscriptionId);
  const entry = (report.messages[topic] ??= { count: 0, first: null, last: null });
  try {
    const msg = plain(reader.readMessage(data));
    entry.count += 1;
    entry.first ??= msg;
    entry.last = msg;
    entry.logTime = Number(timestamp);
  } catch (err) {
    report.errors.push(`${topic}: decode: ${err.message}`);
  }
});
client.on("advertiseServices", (list) => {
  for (const service of list) {
    services.set(service.name, service);
    report.services.push(service.name);
  }
});
client.on("parameterValues", ({ parameters, id }) => {
  for (const p of parameters) report.parameters[p.name] = p.value;
  if (id && pending.has(id)) pending.get(id)(parameters);
});
client.on("serviceCallResponse", (response) => {
  const resolve = pending.get(`call:${response.callId}`);
  if (resolve) resolve({ response });
});
client.on("serviceCallFailure", (failure) => {
  const resolve = pending.get(`call:${failure.callId}`);
  if (resolve) resolve({ failure });
});

async function callService(name, request, extra) {
  const service = services.get(name);
  if (!service) return { service: name, error: "not advertised" };
  // the SDK server puts the schemas under request/response (protocol v1.1)
  const reqSchema = service.request ?? { schema: service.requestSchema, encoding: "cdr" };
  const resSchema = service.response ?? { schema: service.responseSchema, encoding: "cdr" };
  const writer = new MessageWriter(parse(reqSchema.schema, { ros2: true }));
  const id = callId++;
  const answer = waitFor(`call:${id}`);
  let bytes = writer.writeMessage(request ?? {});
  if (extra) {   // bytes past the message: a payload the request type has no field for
    const longer = new Uint8Array(bytes.length + extra.length);
    longer.set(bytes);
    longer.set(new TextEncoder().encode(extra), bytes.length);
    bytes = longer;
  }
  client.sendServiceCallRequest({
    serviceId: service.id, callId: id, encoding: reqSchema.encoding ?? "cdr",
    data: new DataView(bytes.buffer),
  });
  const { response, failure } = await answer;
  if (failure) return { service: name, failure: failure.message };
  const reader = new MessageReader(parse(resSchema.schema, { ros2: true }));
  return { service: name, response: plain(reader.readMessage(response.data)) };
}

async function run() {
  await until(() => report.serverInfo !== null && Object.keys(report.channels).length > 0);
  await until(() => received(plan.waitTopics ?? []));
  let n = 0;
  for (const step of plan.steps ?? []) {
    n += 1;
    if (step.op === "get") {
      const id = `get:${n}`;
      const answer = waitFor(id);
      client.getParameters(step.names ?? [], id);
      const values = await answer;
      report.answers.push({ op: "get", count: values.length });
    } else if (step.op === "set") {
      const id = `set:${n}`;
      const answer = waitFor(id);
      client.setParameters([{ name: step.name, value: step.value }], id);
      const values = await answer;
      const now = values.find((p) => p.name === step.name);
      report.answers.push({ op: "set", name: step.name, value: now ? now.value : null });
    } else if (step.op === "setMany") {
      // one request of many entries: {op: "setMany", name, values, count}: count entries
      // of name, cycling through values
      const entries = Array.from({ length: step.count }, (_, k) => (
        { name: step.name, value: step.values[k % step.values.length] }));
      const id = `setMany:${n}`;
      const answer = waitFor(id);
      const sent = Date.now();
      client.setParameters(entries, id);
      const values = await answer;
      report.answers.push({ op: "setMany", sent, answered: Date.now(),
                            values: values.map((p) => ({ name: p.name, value: p.value })) });
    } else if (step.op === "call") {
      report.answers.push({ op: "call",
                            ...(await callService(step.service, step.request, step.extra)) });
    } else if (step.op === "wait") {
      await until(() => received(step.topics));
    } else if (step.op === "waitTime") {
      await until(() => report.times >= (step.count ?? 1));
    } else if (step.op === "sleep") {
      await new Promise((r) => setTimeout(r, step.ms));
    } else if (step.op === "subscribeParams") {
      client.subscribeParameterUpdates(step.names);
    } else if (step.op === "waitParam") {
      await until(() => report.parameters[step.name] === step.value);
      report.answers.push({ op: "waitParam", name: step.name, value: step.value });
    } else if (step.op === "mark") {
      report.answers.push({ op: "mark", times: report.times, lastTime: report.lastTime });
    } else if (step.op === "stall") {
      // stop reading the socket, as a client that hangs: the server must not wait for it.
      // For step.ms, or (step.until) until that file exists, having written step.signal
      ws._socket.pause();
      if (step.until) {
        fs.writeFileSync(step.signal, "stalled\n");
        await until(() => fs.existsSync(step.until));
      } else {
        await new Promise((r) => setTimeout(r, step.ms));
      }
      const count = report.messages[step.topic]?.count ?? 0;
      ws._socket.resume();
      report.answers.push({ op: "stall", ms: step.ms, count });
    } else if (step.op === "waitMore") {
      // until step.count more messages of step.topic than when the step began
      const start = report.messages[step.topic]?.count ?? 0;
      await until(() => (report.messages[step.topic]?.count ?? 0) >= start + step.count);
      report.answers.push({ op: "waitMore", topic: step.topic, count: step.count });
    }
  }
  clearTimeout(deadline);
  client.close();
  finish(0);
}

run().catch((err) => {
  report.errors.push(String(err?.stack ?? err));
  finish(1);
});
