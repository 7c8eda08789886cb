/**
 * The provider adapter (app/renderer/collab/providerAdapter.ts) relies on private shapes of the
 * pinned y-webrtc and y-websocket. This fails when an upgrade changes them, and shows that the
 * guarded paths refuse malformed updates whole. (The real providers between browser processes
 * are exercised by tests/e2e/collab.test.ts, a hostile relay peer included.)
 */
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import * as encoding from 'lib0/encoding';
import * as decoding from 'lib0/decoding';
import { Awareness } from 'y-protocols/awareness';
import { WebrtcProvider } from 'y-webrtc';
import { WebsocketProvider } from 'y-websocket';
import { WebSocket } from 'ws';
import {
  adaptWebrtc,
  adaptWebsocket,
  refuseSyncMessage,
  type WebrtcRoomShape,
  type WebsocketShape,
} from '../../app/renderer/collab/providerAdapter.ts';
import { inviteKeys, newInvite } from '../../app/shared/scene/invite.ts';
import { createFrameCodec } from '../../app/shared/trust/frames.ts';

const pkg = (name: string) =>
  JSON.parse(readFileSync(`node_modules/${name}/package.json`, 'utf8')) as { version: string };
const sync = (step: number, payload: Uint8Array) => {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 0);
  encoding.writeVarUint(e, step);
  encoding.writeVarUint8Array(e, payload);
  return encoding.toUint8Array(e);
};
const edit = () => {
  const d = new Y.Doc();
  d.getMap('playback').set('bpm', 91);
  return Y.encodeStateAsUpdate(d);
};

describe('provider adapter', () => {
  it('is written against the pinned versions', () => {
    expect(pkg('y-webrtc').version).toBe('10.3.0');
    expect(pkg('y-websocket').version).toBe('3.1.0');
    const src = readFileSync('node_modules/y-webrtc/src/y-webrtc.js', 'utf8');
    // The connection's one data handler, which the adapter wraps.
    expect(src).toContain("this.peer.on('data', data => {");
    expect(src).toContain('readPeerMessage(this, data)');
    // Every message y-webrtc sends goes through the connection's peer.send, which is sealed.
    expect(src.match(/peer\.send\(/g)).toHaveLength(2);
    expect(src).toContain('this.connected = true');
    // The signaling connections whose state the session reads (its 'status' event is the room's).
    expect(src).toContain('this.signalingConns.push(signalingConn)');
    // The study transfer paces itself by the data channel's buffered bytes.
    expect(readFileSync('node_modules/simple-peer/index.js', 'utf8')).toContain(
      'get bufferSize ()',
    );
    const ws = readFileSync('node_modules/y-websocket/src/y-websocket.js', 'utf8');
    // The sealing socket stands in for the WebSocket class; the watchdog field it feeds.
    expect(ws).toContain('new provider._WS(provider.url, provider.protocols)');
    expect(ws).toContain('provider.wsLastMessageReceived = time.getUnixTime()');
  });

  it("y-webrtc's room has the handlers and maps the adapter replaces", async () => {
    const doc = new Y.Doc();
    const p = new WebrtcProvider('adapter-shape-test', doc, {
      signaling: [],
      password: 'x'.repeat(32),
    });
    const keys = await inviteKeys(await newInvite('ws://127.0.0.1:9'));
    const port = { receive: () => undefined, changed: () => undefined };
    const adapted = adaptWebrtc(p, createFrameCodec(keys), () => undefined, port);
    await adapted.ready;
    expect(adapted.links()).toEqual([]);
    const room = (p as unknown as { room: WebrtcRoomShape }).room;
    expect(room.webrtcConns).toBeInstanceOf(Map);
    for (const k of ['_docUpdateHandler', '_awarenessUpdateHandler', '_bcSubscriber'] as const)
      expect(typeof room[k], k).toBe('function');
    expect(room.doc).toBe(doc);
    p.destroy();
  });

  it("y-websocket's sync handler applies through tryApplyUpdate and refuses a bad update whole", () => {
    const doc = new Y.Doc();
    const awareness = new Awareness(doc);
    const p = new WebsocketProvider('ws://127.0.0.1:9', 'adapter-shape-test', doc, {
      connect: false,
      awareness,
      disableBc: true,
      WebSocketPolyfill: WebSocket as unknown as typeof globalThis.WebSocket,
    });
    const shape = p as unknown as WebsocketShape;
    expect(typeof shape.messageHandlers[0]).toBe('function');
    expect(typeof shape._awarenessUpdateHandler).toBe('function');
    const refused: string[] = [];
    adaptWebsocket(p, awareness, (why) => refused.push(why));
    const run = (msg: Uint8Array) => {
      const d = decoding.createDecoder(msg);
      decoding.readVarUint(d); // the message type, read by y-websocket before the handler
      shape.messageHandlers[0]!(encoding.createEncoder(), d, shape, true, 0);
    };
    const good = edit();
    run(sync(2, good.subarray(0, good.length - 2)));
    expect(refused).toHaveLength(1);
    expect(doc.getMap('playback').has('bpm')).toBe(false);
    run(sync(1, good));
    expect(doc.getMap('playback').get('bpm')).toBe(91);
    expect(shape.synced).toBe(true);
    p.destroy();
  });

  it('a WebRTC sync message is checked before y-webrtc reads it', () => {
    const good = edit();
    expect(refuseSyncMessage(sync(2, good))).toBeNull();
    expect(refuseSyncMessage(sync(1, good))).toBeNull();
    expect(refuseSyncMessage(sync(2, good.subarray(0, 7)))).toMatch(/malformed update/);
    expect(refuseSyncMessage(sync(2, new Uint8Array(2 * 1024 * 1024)))).toMatch(/over the/);
    expect(refuseSyncMessage(Uint8Array.of(0, 2, 200))).toMatch(/unparsable/);
    // Not an update (step 1, awareness): left to y-webrtc.
    expect(refuseSyncMessage(sync(0, Y.encodeStateVector(new Y.Doc())))).toBeNull();
    expect(refuseSyncMessage(Uint8Array.of(1, 0))).toBeNull();
  });
});
