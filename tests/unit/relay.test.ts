/**
 * The y-websocket relay in the real signaling server process: real y-websocket providers sync a
 * scene through it, a late joiner gets the full state, awareness flows, and hostile frames
 * (garbage, truncated updates, text frames, oversized frames) close only their own connection
 * and leave the room's document unchanged. Rooms are dropped from memory when empty.
 */
import { once } from 'node:events';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { WebsocketProvider } from 'y-websocket';
import { readScene, setOccluder, setPlayback } from '../../app/shared/scene/sceneDoc.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';

let server: SignalingProcess;
let url = '';
let port = 0;

beforeAll(async () => {
  server = await startSignalingProcess();
  ({ url, port } = server);
});
afterAll(() => server?.stop());

const providers: WebsocketProvider[] = [];
function join(room: string): { doc: Y.Doc; p: WebsocketProvider } {
  const doc = new Y.Doc();
  const p = new WebsocketProvider(`${url}/relay`, room, doc, {
    WebSocketPolyfill: WebSocket as unknown as typeof globalThis.WebSocket,
    disableBc: true,
  });
  providers.push(p);
  return { doc, p };
}
const synced = (p: WebsocketProvider) =>
  p.synced ? Promise.resolve() : new Promise<void>((ok) => p.once('sync', () => ok()));
const until = async (ok: () => boolean, ms = 10_000) => {
  const t0 = Date.now();
  while (!ok()) {
    if (Date.now() - t0 > ms) throw new Error('timed out');
    await new Promise((r) => setTimeout(r, 10));
  }
};
const health = async () =>
  (await (await fetch(`http://127.0.0.1:${port}/health`)).json()) as {
    relay: { rooms: number; connections: number };
  };

describe('y-websocket relay', () => {
  it('syncs peers, serves a late joiner the full state, carries awareness', async () => {
    const a = join('room-relay-1'),
      b = join('room-relay-1');
    await Promise.all([synced(a.p), synced(b.p)]);
    setOccluder(a.doc, { visible: true, position: [3, 4, 5] }, 'a');
    await until(() => readScene(b.doc).state.occluder.visible);
    expect(readScene(b.doc).state.occluder.position).toEqual([3, 4, 5]);
    setPlayback(b.doc, { bpm: 99 }, 'b');
    await until(() => readScene(a.doc).state.playback.bpm === 99);
    a.p.awareness.setLocalStateField('user', { name: 'A' });
    await until(() =>
      [...b.p.awareness.getStates().values()].some(
        (s) => (s as { user?: { name: string } }).user?.name === 'A',
      ),
    );
    const c = join('room-relay-1');
    await synced(c.p);
    await until(() => readScene(c.doc).state.playback.bpm === 99);
    expect(readScene(c.doc).state.occluder.position).toEqual([3, 4, 5]);
  });

  it('closes only the connection that sends garbage; the room document is unchanged', async () => {
    const a = join('room-relay-2');
    await synced(a.p);
    setPlayback(a.doc, { bpm: 77 }, 'a');
    const good = Y.encodeStateAsUpdate(a.doc);
    const frames: (Buffer | string)[] = [
      Buffer.from([0, 2, 50, 1, 2, 3]), // update whose declared length overruns
      Buffer.from([0, 2, 5, 0xff, 0xff, 0xff, 0xff, 0xff]), // random update bytes
      Buffer.from([0, 9, 0]), // unknown sync step
      Buffer.from([7]), // unknown message type
      Buffer.from([0, 2, ...good.subarray(0, good.length >> 1)]), // truncated
      'not binary',
      Buffer.alloc(2 * 1024 * 1024, 1), // over the frame cap
    ];
    for (const f of frames) {
      const ws = new WebSocket(`${url}/relay/room-relay-2`);
      await once(ws, 'open');
      ws.send(f);
      const [code] = (await once(ws, 'close')) as [number];
      expect([1008, 1009]).toContain(code);
    }
    // The well-behaved peer is still connected and the state is intact.
    const late = join('room-relay-2');
    await synced(late.p);
    await until(() => readScene(late.doc).state.playback.bpm === 77);
    expect(a.p.wsconnected).toBe(true);
    setPlayback(late.doc, { bpm: 78 }, 'late');
    await until(() => readScene(a.doc).state.playback.bpm === 78);
  });

  it('rejects paths that are not a room and drops empty rooms from memory', async () => {
    const bad = new WebSocket(`${url}/relay/not%20a%20room`);
    await new Promise((ok) => bad.once('error', ok).once('close', ok));
    for (const p of providers.splice(0)) p.destroy();
    const t0 = Date.now();
    let h = await health();
    while (h.relay.rooms !== 0 && Date.now() - t0 < 10_000) h = await health();
    expect(h.relay).toEqual({ rooms: 0, connections: 0 });
  });
});
