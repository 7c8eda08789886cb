/**
 * The real signaling server process on an ephemeral loopback port, real WebSocket clients:
 * pub/sub between rooms, and hostile input — thousands of malformed frames, oversized messages,
 * floods, too many topics — closes only the offending connection, memory stays bounded, and
 * other rooms keep working.
 */
import { once } from 'node:events';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';

let server: SignalingProcess;
let url = '';
let serverLog: string[] = [];
let port = 0;

beforeAll(async () => {
  server = await startSignalingProcess();
  ({ url, port, log: serverLog } = server);
});
afterAll(() => server?.stop());

async function client(): Promise<
  WebSocket & {
    inbox: unknown[];
    next(pred?: (m: Record<string, unknown>) => boolean): Promise<Record<string, unknown>>;
  }
> {
  const ws = new WebSocket(url) as WebSocket & {
    inbox: unknown[];
    next: (pred?: (m: Record<string, unknown>) => boolean) => Promise<Record<string, unknown>>;
  };
  ws.inbox = [];
  const waiters: {
    pred: (m: Record<string, unknown>) => boolean;
    ok: (m: Record<string, unknown>) => void;
  }[] = [];
  ws.on('message', (d) => {
    const m = JSON.parse(d.toString()) as Record<string, unknown>;
    const w = waiters.findIndex((x) => x.pred(m));
    if (w >= 0) waiters.splice(w, 1)[0]!.ok(m);
    else ws.inbox.push(m);
  });
  ws.next = (pred = () => true) =>
    new Promise((ok) => {
      const i = (ws.inbox as Record<string, unknown>[]).findIndex(pred);
      if (i >= 0) return ok(ws.inbox.splice(i, 1)[0] as Record<string, unknown>);
      waiters.push({ pred, ok });
    });
  await once(ws, 'open');
  return ws;
}
const send = (ws: WebSocket, m: unknown) => ws.send(typeof m === 'string' ? m : JSON.stringify(m));
const closed = (ws: WebSocket) =>
  ws.readyState === ws.CLOSED ? Promise.resolve([1006]) : once(ws, 'close');
const health = async () =>
  (await (await fetch(`http://127.0.0.1:${port}/health`)).json()) as {
    ok: boolean;
    connections: number;
    topics: number;
    rssBytes: number;
  };

/** A pair in its own room that proves the server still relays. */
async function roundTrip(
  a: WebSocket & {
    next: (p?: (m: Record<string, unknown>) => boolean) => Promise<Record<string, unknown>>;
  },
  b: typeof a,
  topic: string,
  n: number,
) {
  send(a, { type: 'publish', topic, payload: `hello ${n}` });
  const m = await b.next((x) => x.type === 'publish' && x.payload === `hello ${n}`);
  expect(m.topic).toBe(topic);
}

describe('signaling server', () => {
  it('relays published messages to the room, answers ping, reports health', async () => {
    const [a, b, other] = await Promise.all([client(), client(), client()]);
    send(a, { type: 'subscribe', topics: ['room-a'] });
    send(b, { type: 'subscribe', topics: ['room-a'] });
    send(other, { type: 'subscribe', topics: ['room-b'] });
    send(b, { type: 'ping' });
    expect((await b.next()).type).toBe('pong'); // also orders: b's subscribe was handled
    send(a, { type: 'ping' });
    await a.next((m) => m.type === 'pong');
    await roundTrip(a, b, 'room-a', 1);
    expect(other.inbox).toEqual([]);
    const h = await health();
    expect(h.ok).toBe(true);
    expect(h.topics).toBeGreaterThanOrEqual(2);
    for (const ws of [a, b, other]) ws.close();
  });

  it('survives thousands of malformed frames, each closing only its own connection', async () => {
    const [a, b] = await Promise.all([client(), client()]);
    send(a, { type: 'subscribe', topics: ['steady'] });
    send(b, { type: 'subscribe', topics: ['steady'] });
    send(b, { type: 'ping' });
    await b.next((m) => m.type === 'pong');
    const garbage = [
      '{',
      'null',
      '[]',
      '42',
      '{"type":"subscribe","topics":"x"}',
      '{"type":"subscribe","topics":[1]}',
      '{"type":"nope"}',
      `{"type":"publish","topic":"${'x'.repeat(500)}"}`,
      '\u0000\u0001',
    ];
    let closedCount = 0;
    for (let batch = 0; batch < 20; batch++) {
      const bad = await Promise.all(Array.from({ length: 100 }, () => client()));
      bad.forEach((ws, i) => send(ws, garbage[(batch * 100 + i) % garbage.length]!));
      const codes = await Promise.all(bad.map((ws) => closed(ws)));
      closedCount += codes.filter(([code]) => code === 1008 || code === 1006).length;
      await roundTrip(a, b, 'steady', batch);
    }
    expect(closedCount).toBe(2000);
    // The log holds counts and reasons, never a room name or content.
    expect(serverLog.join('')).not.toMatch(/steady|hello/);
    a.close();
    b.close();
  }, 120_000);

  it('closes oversized messages, floods and topic hoarding, keeps memory bounded and other rooms working', async () => {
    const [a, b] = await Promise.all([client(), client()]);
    send(a, { type: 'subscribe', topics: ['calm'] });
    send(b, { type: 'subscribe', topics: ['calm'] });
    send(b, { type: 'ping' });
    await b.next((m) => m.type === 'pong');
    const before = await health();

    const big = await client();
    send(big, JSON.stringify({ type: 'publish', topic: 'calm', payload: 'x'.repeat(200 * 1024) }));
    expect((await closed(big))[0]).toBe(1009);

    const flood = await client();
    send(flood, { type: 'subscribe', topics: ['calm'] });
    for (let i = 0; i < 5000 && flood.readyState === flood.OPEN; i++)
      send(flood, { type: 'publish', topic: 'calm', payload: i });
    expect((await closed(flood))[0]).toBe(1008);

    const hoarder = await client();
    send(hoarder, { type: 'subscribe', topics: Array.from({ length: 1000 }, (_, i) => `t${i}`) });
    expect((await closed(hoarder))[0]).toBe(1008);

    await roundTrip(a, b, 'calm', 99);
    // The server forgets the closed connections' topics once their close completes.
    await expect.poll(async () => (await health()).topics).toBeLessThanOrEqual(before.topics);
    const after = await health();
    expect(after.rssBytes - before.rssBytes).toBeLessThan(64 * 1024 * 1024);
    a.close();
    b.close();
  }, 120_000);
});
