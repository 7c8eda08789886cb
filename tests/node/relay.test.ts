/**
 * The blind relay in the real signaling server process, used by real y-websocket providers over
 * the sealing socket (the page's own relay path, app/renderer/collab/relayProvider.ts, with `ws`
 * as the socket): members sync through it, a late joiner gets the full state from the members
 * online, what a joiner wrote offline reaches them, presence flows. Then as an attacker: a client
 * that eavesdrops in the relay room reads no plaintext; one that knows only the room id reaches
 * nobody; unsealed and forged frames are refused and change nothing; a document frame the
 * session's writer did not sign for the relay closes its sender before any member sees it (an
 * older build's is passed on for the members to check); garbage closes only its own connection; floods, room squatting and half-open requests (slowloris) leave the relay within
 * its memory and honest members working. Rooms are dropped from memory when empty.
 */
import { once } from 'node:events';
import { connect, type Socket } from 'node:net';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { Awareness } from 'y-protocols/awareness';
import { WebsocketProvider } from 'y-websocket';
import { inviteKeys, newInvite, viewerInvite, type Invite } from '../../app/shared/scene/invite.ts';
import {
  addComment,
  readScene,
  setOccluder,
  setPlayback,
} from '../../app/shared/scene/sceneDoc.ts';
import { createFrameCodec } from '../../app/shared/trust/frames.ts';
import { RELAY_PROTOCOLS } from '../../app/shared/trust/relayControl.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';
import { joinRelay } from '../support/relayClient.ts';
import { plainComment } from '../support/comments.ts';

let server: SignalingProcess;
let url = '';
let port = 0;

beforeAll(async () => {
  server = await startSignalingProcess();
  ({ url, port } = server);
});
afterAll(() => server?.stop());

interface Member {
  doc: Y.Doc;
  awareness: Awareness;
  p: WebsocketProvider;
  refused: string[];
  members: () => number;
}
const providers: WebsocketProvider[] = [];
async function join(invite: Invite, doc = new Y.Doc()): Promise<Member> {
  const m = await joinRelay(invite, { doc });
  providers.push(m.p);
  return m;
}
const until = async (ok: () => boolean, ms = 10_000) => {
  const t0 = Date.now();
  while (!ok()) {
    if (Date.now() - t0 > ms) throw new Error('timed out');
    await new Promise((r) => setTimeout(r, 10));
  }
};
const health = async () =>
  (await (await fetch(`http://127.0.0.1:${port}/health`)).json()) as {
    rssBytes: number;
    relay: {
      rooms: number;
      connections: number;
      queuedBytes: number;
      slowReaders: number;
      uncheckedUpdates: number;
    };
  };
const comment = (doc: Y.Doc, author: string, text: string) =>
  addComment(doc, plainComment(author, text), 'me');
/** A raw socket in a relay room (asking for a relay subprotocol, if given), recording what it hears. */
async function listener(room: string, protocol?: string) {
  const ws = new WebSocket(`${url}/relay/${room}`, protocol ?? []);
  const seen: Buffer[] = [];
  ws.on('message', (d: Buffer) => seen.push(d));
  ws.on('error', () => undefined);
  await once(ws, 'open');
  return { ws, seen };
}

describe('blind relay', () => {
  it('members sync sealed through it: late joiner, offline edits of a joiner, presence', async () => {
    const invite = await newInvite(url);
    const a = await join(invite);
    const b = await join(invite);
    await until(() => a.members() === 2 && b.members() === 2);
    setOccluder(a.doc, { visible: true, position: [3, 4, 5] }, 'a');
    await until(() => readScene(b.doc).state.occluder.visible);
    expect(readScene(b.doc).state.occluder.position).toEqual([3, 4, 5]);
    setPlayback(b.doc, { bpm: 99 }, 'b');
    await until(() => readScene(a.doc).state.playback.bpm === 99);
    a.awareness.setLocalStateField('user', { name: 'A' });
    await until(() =>
      [...b.awareness.getStates().values()].some(
        (s) => (s as { user?: { name: string } }).user?.name === 'A',
      ),
    );
    // A late joiner that wrote while offline: it gets the room's state and the room gets its.
    const offline = new Y.Doc();
    comment(offline, 'Dr Late', 'written on the train');
    const c = await join(invite, offline);
    await until(() => readScene(c.doc).state.playback.bpm === 99);
    await until(() => Object.keys(readScene(a.doc).state.comments).length === 1);
    expect(readScene(c.doc).state.occluder.position).toEqual([3, 4, 5]);
    expect([a, b, c].flatMap((m) => m.refused)).toEqual([]);
  });

  it('an eavesdropper in the relay room reads no plaintext; the room id alone reaches nobody', async () => {
    const invite = await newInvite(url);
    const keys = await inviteKeys(invite);
    const spy = await listener(keys.relayRoom); // even knowing the derived name
    const byId = await listener(invite.room); // what the room id (signaling topic) gives
    const a = await join(invite);
    const b = await join(invite);
    a.awareness.setLocalStateField('user', { name: 'Dr Confidential', color: '#112233' });
    comment(a.doc, 'Dr Confidential', 'Aortic rim 2 mm, patient history of …');
    setOccluder(a.doc, { waistMm: 21 }, 'a');
    await until(() => Object.keys(readScene(b.doc).state.comments).length === 1);
    await until(() => readScene(b.doc).state.occluder.waistMm === 21);
    const all = Buffer.concat(spy.seen);
    expect(spy.seen.length).toBeGreaterThan(3);
    for (const plain of ['Dr Confidential', 'Aortic rim', 'patient', 'waistMm', 'comments'])
      expect(all.includes(plain), plain).toBe(false);
    // The room-id room holds only the listener itself: the members' frames never reach it.
    expect(byId.seen.every((f) => f[0] === 0)).toBe(true);
    spy.ws.close();
    byId.ws.close();
  });

  it('refuses what is not sealed for the room: plain y-websocket, forged and viewer updates', async () => {
    const invite = await newInvite(url);
    const keys = await inviteKeys(invite);
    const a = await join(invite);
    const b = await join(invite);
    setPlayback(a.doc, { bpm: 66 }, 'a');
    await until(() => readScene(b.doc).state.playback.bpm === 66);
    // 1. A plain y-websocket client in the relay room (as the old relay accepted): closed.
    const plainDoc = new Y.Doc();
    const plain = new WebsocketProvider(`${url}/relay`, keys.relayRoom, plainDoc, {
      WebSocketPolyfill: WebSocket as unknown as typeof globalThis.WebSocket,
      disableBc: true,
    });
    // It cannot parse the sealed frames the room's members send it (its own failing, which
    // would throw in this process): swallowed, since the test is what the relay does to it.
    const ws = plain.ws!;
    const handle = ws.onmessage!;
    ws.onmessage = (e) => {
      try {
        handle.call(ws, e);
      } catch {
        /* a sealed frame, unreadable to a plain client */
      }
    };
    const closed = new Promise<{ code: number }>((ok) =>
      plain.once('connection-close', (e) => ok(e as unknown as { code: number })),
    );
    expect((await closed).code).toBe(1008);
    plain.destroy();
    // 2. Frames that look sealed but are not under the room's key.
    const raw = await listener(keys.relayRoom);
    const stranger = createFrameCodec(await inviteKeys(await newInvite(url)));
    const forgedDoc = new Y.Doc();
    forgedDoc.getMap('occluder').set('waistMm', 38);
    const upd = Uint8Array.from([0, 2, ...lenPrefixed(Y.encodeStateAsUpdate(forgedDoc))]);
    raw.ws.send((await stranger.seal(upd))!);
    // 3. A viewer who forges: the read key, an update sealed right but signed by its own key.
    const viewerKeys = await inviteKeys(viewerInvite(invite));
    const other = await inviteKeys(await newInvite(url));
    const forger = createFrameCodec({ ...viewerKeys, sign: other.sign, canWrite: true });
    raw.ws.send((await forger.seal(upd))!);
    await until(() => a.refused.length >= 2 && b.refused.length >= 2);
    expect(a.refused).toEqual([
      expect.stringMatching(/does not open/),
      'document update with a wrong signature',
    ]);
    expect(readScene(a.doc).state.occluder.waistMm).not.toBe(38);
    expect(readScene(b.doc).state.occluder.waistMm).not.toBe(38);
    // The honest pair still works.
    setPlayback(b.doc, { bpm: 67 }, 'b');
    await until(() => readScene(a.doc).state.playback.bpm === 67);
    raw.ws.close();
  });

  it('passes on only the document frames the session’s writer signed for it', async () => {
    const unchecked = async () => (await health()).relay.uncheckedUpdates;
    const before = await unchecked();
    const invite = await newInvite(url);
    const keys = await inviteKeys(invite);
    const a = await join(invite);
    const b = await join(invite);
    setPlayback(a.doc, { bpm: 71 }, 'a');
    await until(() => readScene(b.doc).state.playback.bpm === 71);
    // The editors' frames went signed for the relay: none passed on unchecked.
    expect(await unchecked()).toBe(before);
    // A viewer (the read key) with a write key of its own, on this build's relay protocol.
    const viewerKeys = await inviteKeys(viewerInvite(invite));
    const other = await inviteKeys(await newInvite(url));
    const forger = createFrameCodec({ ...viewerKeys, sign: other.sign, canWrite: true });
    const forgedDoc = new Y.Doc();
    forgedDoc.getMap('occluder').set('waistMm', 38);
    const upd = Uint8Array.from([0, 2, ...lenPrefixed(Y.encodeStateAsUpdate(forgedDoc))]);
    const frame = (await forger.seal(upd))!;
    const attempt = async (protocol: string, bytes: Uint8Array) => {
      const { ws } = await listener(keys.relayRoom, protocol);
      ws.send(bytes);
      const [code, why] = (await once(ws, 'close')) as [number, Buffer];
      return `${code} ${why.toString()}`;
    };
    // 1. A bare document frame, from a member that speaks signed ones: closed.
    expect(await attempt(RELAY_PROTOCOLS[2], frame)).toBe(
      '1008 document frame not signed for the relay',
    );
    // 2. Signed for the relay, by a key that is not the session's writer: closed.
    expect(await attempt(RELAY_PROTOCOLS[2], (await forger.sealForRelay(upd))!)).toBe(
      '1008 document frame not signed by the session’s writer',
    );
    // 3. The writer's signature beside a frame changed after it signed, and a signed frame too
    //    short to hold one.
    const editor = createFrameCodec(keys);
    const moved = (await editor.sealForRelay(upd))!;
    moved.set(frame.subarray(2, 20), 2 + 64 + 2); // over its nonce and ciphertext
    expect(await attempt(RELAY_PROTOCOLS[2], moved)).toBe(
      '1008 document frame not signed by the session’s writer',
    );
    expect(await attempt(RELAY_PROTOCOLS[2], Uint8Array.of(0, 6, 1, 2, 3))).toBe(
      '1008 not a sealed document frame',
    );
    // None of it reached a member: nobody had anything to refuse, nothing changed.
    expect([a, b].flatMap((m) => m.refused)).toEqual([]);
    expect(readScene(b.doc).state.occluder.waistMm).not.toBe(38);
    // An older build's bare frame: passed on unchecked (the members check it), and counted.
    const old = (await listener(keys.relayRoom, RELAY_PROTOCOLS[1])).ws;
    old.send(frame);
    await until(() => a.refused.length === 1 && b.refused.length === 1);
    expect(a.refused).toEqual(['document update with a wrong signature']);
    expect(await unchecked()).toBe(before + 1);
    old.close();
    // The writer's own frame signed for the relay, from any socket: passed on.
    const raw = (await listener(keys.relayRoom, RELAY_PROTOCOLS[2])).ws;
    raw.send((await editor.sealForRelay(upd))!);
    await until(() => readScene(b.doc).state.occluder.waistMm === 38);
    raw.close();
  });

  it('closes only the connection that sends garbage', async () => {
    const invite = await newInvite(url);
    const keys = await inviteKeys(invite);
    const a = await join(invite);
    const frames: (Buffer | string)[] = [
      Buffer.from([0, 2, 50, 1, 2, 3]), // a y-websocket update in the clear
      Buffer.from([7]), // too short to be sealed
      'not binary',
      Buffer.alloc(2 * 1024 * 1024, 1), // over the frame cap
    ];
    for (const f of frames) {
      const ws = new WebSocket(`${url}/relay/${keys.relayRoom}`);
      ws.on('error', () => undefined);
      await once(ws, 'open');
      ws.send(f);
      const [code] = (await once(ws, 'close')) as [number];
      expect([1008, 1009]).toContain(code);
    }
    const late = await join(invite);
    setPlayback(late.doc, { bpm: 78 }, 'late');
    await until(() => readScene(a.doc).state.playback.bpm === 78);
    expect(a.p.wsconnected).toBe(true);
  });

  it('floods, squatting and half-open requests leave the relay bounded and honest rooms working', async () => {
    const invite = await newInvite(url);
    const keys = await inviteKeys(invite);
    const a = await join(invite);
    const b = await join(invite);
    await until(() => a.members() === 2);
    // A reader that never reads, and a flooder sending big frames as fast as it may.
    const slow = new WebSocket(`${url}/relay/${keys.relayRoom}`);
    slow.on('error', () => undefined);
    await once(slow, 'open');
    (slow as unknown as { _socket: Socket })._socket.pause();
    // Four flooders, each sending big frames as fast as it may: each is cut off at its byte
    // budget, and what they got through fills the paused reader's queue past its ceiling.
    const big = Buffer.alloc(256 * 1024, 7);
    big[0] = 1; // looks like a sealed frame: the relay cannot tell
    let sent = 0;
    await Promise.all(
      Array.from({ length: 4 }, async () => {
        const flood = new WebSocket(`${url}/relay/${keys.relayRoom}`);
        flood.on('error', () => undefined);
        await once(flood, 'open');
        const closed = new Promise((ok) => flood.on('close', ok));
        // As fast as the socket drains, yielding so that this process's honest members read.
        for (let i = 0; i < 400 && flood.readyState === WebSocket.OPEN; i++) {
          flood.send(big);
          sent++;
          while (flood.bufferedAmount > 1 << 20 && flood.readyState === WebSocket.OPEN)
            await new Promise((r) => setTimeout(r, 1));
        }
        await closed;
      }),
    );
    // The paused reader is dropped, not waited for (polled, bounded: a relay that never drops it
    // fails here with what it counted, instead of hanging the run).
    const deadline = Date.now() + 20_000;
    let counted = (await health()).relay;
    while (counted.slowReaders === 0) {
      if (Date.now() > deadline)
        throw new Error(`the paused reader was never dropped: ${JSON.stringify(counted)}`);
      await new Promise((r) => setTimeout(r, 20));
      counted = (await health()).relay;
    }
    // Squatting: many sockets in many rooms from one address are refused past its share.
    const squat: WebSocket[] = [];
    let refused = 0;
    await Promise.all(
      Array.from({ length: 200 }, async (_, i) => {
        const ws = new WebSocket(`${url}/relay/squat${i}xxxxxxxxxxxxxxxx`, {
          localAddress: '127.0.0.3',
        });
        squat.push(ws);
        await new Promise<void>((ok) => {
          ws.on('open', ok);
          ws.on('error', () => ok());
          ws.on('close', () => ok());
          ws.on('unexpected-response', (_req, res) => {
            refused += res.statusCode === 503 ? 1 : 0;
            ok();
          });
        });
      }),
    );
    expect(refused).toBeGreaterThan(0);
    // Slowloris: half-open requests from another address.
    const loris: Socket[] = [];
    for (let i = 0; i < 200; i++) {
      const s = connect({ host: '127.0.0.1', port, localAddress: '127.0.0.4' });
      s.on('error', () => undefined);
      s.write('GET /relay/x HTTP/1.1\r\nHost: 127.0.0.1\r\n');
      loris.push(s);
    }
    // Honest members still work, and a new room opens.
    setPlayback(a.doc, { bpm: 101 }, 'a');
    await until(() => readScene(b.doc).state.playback.bpm === 101);
    const fresh = await newInvite(url);
    const c = await join(fresh);
    const d = await join(fresh);
    setPlayback(c.doc, { bpm: 55 }, 'c');
    await until(() => readScene(d.doc).state.playback.bpm === 55);
    const h = await health();
    expect(h.rssBytes / 2 ** 20).toBeLessThan(300);
    expect(sent).toBeGreaterThan(0);
    // The half-open requests are closed by the header timeout.
    await Promise.all(loris.map((s) => (s.destroyed ? null : once(s, 'close'))));
    for (const ws of squat) ws.terminate();
    slow.terminate();
  }, 60_000);

  it("one room's paused readers cannot starve another room: its senders are dropped, the other's writes all arrive", async () => {
    // The attacker's own room: 24 readers that never read, 4 senders of big frames.
    const attackRoom = `starve${'x'.repeat(24)}`;
    const readers = await Promise.all(
      Array.from({ length: 24 }, async () => {
        const ws = new WebSocket(`${url}/relay/${attackRoom}`, { localAddress: '127.0.0.5' });
        ws.on('error', () => undefined);
        await once(ws, 'open');
        (ws as unknown as { _socket: Socket })._socket.pause();
        return ws;
      }),
    );
    const invite = await newInvite(url);
    const a = await join(invite);
    const b = await join(invite);
    await until(() => a.members() === 2);
    const big = Buffer.alloc(256 * 1024, 7);
    big[0] = 1; // looks like a sealed frame: the relay cannot tell
    const closes: string[] = [];
    const senders = Array.from({ length: 4 }, async () => {
      const ws = new WebSocket(`${url}/relay/${attackRoom}`, { localAddress: '127.0.0.5' });
      ws.on('error', () => undefined);
      ws.on('close', (_code, why) => closes.push(why.toString()));
      await once(ws, 'open');
      for (let i = 0; i < 200 && ws.readyState === WebSocket.OPEN; i++) {
        ws.send(big);
        while (ws.bufferedAmount > 1 << 20 && ws.readyState === WebSocket.OPEN)
          await new Promise((r) => setTimeout(r, 1));
      }
    });
    // The honest room writes while the attack runs: every write reaches the other member.
    const writes = 79;
    for (let i = 0; i < writes; i++) {
      comment(a.doc, 'Dr A', `honest write ${i}`);
      await new Promise((r) => setTimeout(r, 20));
    }
    await Promise.all(senders);
    await until(() => Object.keys(readScene(b.doc).state.comments).length === writes, 20_000);
    expect(a.p.wsconnected && b.p.wsconnected).toBe(true);
    // The attack did reach the budget, and it was the attacker's senders that were dropped.
    expect(closes.some((w) => /memory budget|rate limit/.test(w))).toBe(true);
    for (const ws of readers) ws.terminate();
  }, 60_000);

  it('drops empty rooms from memory', async () => {
    const bad = new WebSocket(`${url}/relay/not%20a%20room`);
    await new Promise((ok) => bad.once('error', ok).once('close', ok));
    for (const p of providers.splice(0)) p.destroy();
    const t0 = Date.now();
    let h = await health();
    while ((h.relay.rooms !== 0 || h.relay.connections !== 0) && Date.now() - t0 < 10_000)
      h = await health();
    expect(h.relay.rooms).toBe(0);
    expect(h.relay.connections).toBe(0);
  });
});

function lenPrefixed(b: Uint8Array): number[] {
  const out: number[] = [];
  let n = b.length;
  while (n > 127) {
    out.push((n & 127) | 128);
    n >>>= 7;
  }
  out.push(n);
  return [...out, ...b];
}
