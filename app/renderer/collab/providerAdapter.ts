/**
 * Every place the session reaches into a provider's private parts, in one small adapter over
 * the pinned versions (y-webrtc 10.3.0, y-websocket 3.1.0). tests/unit/providerAdapter.test.ts
 * fails when either changes a shape relied on here, so an upgrade cannot silently bypass it.
 *
 * - Sealed frames (app/shared/trust/frames.ts): each WebRTC connection's `send` seals what
 *   y-webrtc sends, and its data handler opens what arrives, in order, before y-webrtc reads it;
 *   a frame that does not open, or a document update without the write key's signature, is
 *   dropped and counted. (The relay's socket seals in the same way: sealedSocket.ts.)
 * - Untrusted updates: both providers apply what peers send to the document. The relay's sync
 *   handler is replaced by one that applies through `tryApplyUpdate`; on WebRTC a sync message
 *   whose update fails `checkUpdate` is dropped (and counted) before y-webrtc applies it. y-webrtc's BroadcastChannel path (same-browser tabs,
 *   a second way in that this adapter cannot check) is switched off: such tabs meet over WebRTC.
 * - Full mesh: y-webrtc forwards every update it receives to all its other peers so a partial
 *   mesh still floods; in a full mesh that is n·(n − 1) copies (8 peers: ~90× slower
 *   convergence than 2). Updates from a direct peer are not forwarded; this window's and the
 *   relay's still go to every direct peer (bridging relay-only peers).
 * - The relay already sends everyone's presence to everyone: it is not echoed back.
 */
import type { Awareness } from 'y-protocols/awareness';
import * as syncProtocol from 'y-protocols/sync';
import * as bc from 'lib0/broadcastchannel';
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import type * as Y from 'yjs';
import type { WebrtcProvider } from 'y-webrtc';
import type { WebsocketProvider } from 'y-websocket';
import { checkUpdate, tryApplyUpdate } from '../../shared/scene/remote.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import type { FrameCodec } from '../../shared/trust/frames.ts';
import { FRAME_KINDS } from '../../shared/trust/keys.ts';

/** The sync protocol's message kinds (y-protocols/sync). */
const MESSAGE_SYNC = 0;
const STEP1 = 0,
  STEP2 = 1,
  UPDATE = 2;

/** What y-webrtc's room looks like to this adapter (private API of 10.3.0). */
export interface WebrtcRoomShape {
  name: string;
  doc: Y.Doc;
  awareness: Awareness;
  webrtcConns: Map<
    string,
    { connected: boolean; peer: { listeners(e: 'data'): ((d: Uint8Array) => void)[] } }
  >;
  _bcSubscriber: (data: ArrayBuffer) => void;
  _docUpdateHandler: (u: Uint8Array, origin: unknown) => void;
  _awarenessUpdateHandler: (ch: unknown, origin: unknown) => void;
}
/** What y-websocket's provider looks like to this adapter (3.1.0). */
export interface WebsocketShape {
  doc: Y.Doc;
  synced: boolean;
  messageHandlers: ((
    encoder: encoding.Encoder,
    decoder: decoding.Decoder,
    provider: WebsocketShape,
    emitSynced: boolean,
    messageType: number,
  ) => void)[];
  _awarenessUpdateHandler: (ch: unknown, origin: unknown) => void;
}

/** A further check of remote updates (a window refuses another study's document). */
export type UpdateGuard = (update: Uint8Array) => string | null;

/** Why a sync message carrying an update must be dropped, or null (not an update, or fine). */
export function refuseSyncMessage(message: Uint8Array, guard?: UpdateGuard): string | null {
  try {
    const d = decoding.createDecoder(message);
    if (decoding.readVarUint(d) !== MESSAGE_SYNC) return null;
    const step = decoding.readVarUint(d);
    if (step !== STEP2 && step !== UPDATE) return null;
    const update = decoding.readVarUint8Array(d);
    return checkUpdate(update) ?? guard?.(update) ?? null;
  } catch (e) {
    return `unparsable sync message (${(e as Error).message})`;
  }
}

interface PeerShape {
  listeners(e: 'data'): ((d: Uint8Array) => void)[];
  removeListener(e: 'data', f: (d: Uint8Array) => void): void;
  on(e: 'data' | 'connect', f: (d: Uint8Array) => void): void;
  send(d: Uint8Array): void;
  /** simple-peer: the data channel's bufferedAmount. */
  readonly bufferSize?: number;
}

/** Where study-transfer messages go, and who is told that the links changed. */
export interface StudyPort {
  receive(link: TransferLink, message: Uint8Array): void;
  changed(): void;
}

/**
 * Seal what a WebRTC peer sends and open what it receives, each strictly in order. Study
 * messages go to the study port (never to y-webrtc); the returned link sends them sealed.
 */
function sealPeer(
  id: string,
  peer: PeerShape,
  codec: FrameCodec,
  reject: (why: string) => void,
  port: StudyPort,
  guard?: UpdateGuard,
): TransferLink {
  const rawSend = peer.send.bind(peer);
  const link: TransferLink = {
    id: `rtc:${id}`,
    broadcast: false,
    rate: Infinity,
    buffered: () => peer.bufferSize ?? 0,
    send: async (m) => {
      const frame = await codec.seal(m);
      if (frame) rawSend(frame);
    },
  };
  let out: Promise<void> = Promise.resolve();
  peer.send = (data) => {
    const message = new Uint8Array(data).slice();
    out = out
      .then(() => codec.seal(message))
      .then((frame) => void (frame && rawSend(frame)))
      .catch(() => undefined); // a closed channel: y-webrtc ignores failed sends too
  };
  for (const original of peer.listeners('data')) {
    peer.removeListener('data', original);
    let inq: Promise<void> = Promise.resolve();
    // The study transfer's frames are opened in their own order, so the session's messages never
    // wait behind the chunk pieces that arrived before them (the kind is the frame's header).
    let studyq: Promise<void> = Promise.resolve();
    peer.on('data', (data) => {
      const frame = new Uint8Array(data).slice();
      if (frame[1] === FRAME_KINDS.study) {
        studyq = studyq
          .then(() => codec.open(frame))
          .then((opened) => {
            if (!opened.ok) return reject(opened.error);
            if (opened.kind === FRAME_KINDS.study) port.receive(link, opened.message);
          })
          .catch((e: Error) => reject(`peer message failed (${e.message})`));
        return;
      }
      inq = inq
        .then(() => codec.open(frame))
        .then((opened) => {
          if (!opened.ok) return reject(opened.error);
          if (opened.kind === FRAME_KINDS.study) return reject('study frame out of its order');
          const why = refuseSyncMessage(opened.message, guard);
          if (why) return reject(why);
          original(opened.message);
        })
        .catch((e: Error) => reject(`peer message failed (${e.message})`));
    });
  }
  peer.on('connect', () => port.changed());
  return link;
}

/** What y-webrtc's signaling connections look like (lib0 WebsocketClient, 10.3.0). */
interface SignalingShape {
  connected: boolean;
  on(e: 'connect' | 'disconnect', f: () => void): void;
  off(e: 'connect' | 'disconnect', f: () => void): void;
}

/**
 * Whether any signaling server of the provider is connected, and a watch on it. (y-webrtc's own
 * 'status' event says only that the room was joined locally: it reads "connected" with no
 * server listening.) Returns the disposer.
 */
export function watchSignaling(
  provider: WebrtcProvider,
  onChange: (connected: boolean) => void,
): () => void {
  const conns = (provider as unknown as { signalingConns: SignalingShape[] }).signalingConns;
  assertShape(Array.isArray(conns), 'y-webrtc provider.signalingConns');
  const update = () => onChange(conns.some((c) => c.connected));
  for (const c of conns) {
    c.on('connect', update);
    c.on('disconnect', update);
  }
  update();
  return () => {
    for (const c of conns) {
      c.off('connect', update);
      c.off('disconnect', update);
    }
  };
}

/** Remote peers y-webrtc is trying to reach and has not (yet) connected to. */
export function pendingPeers(provider: WebrtcProvider): string[] {
  const room = (provider as unknown as { room: WebrtcRoomShape | null }).room;
  if (!room) return [];
  return [...room.webrtcConns].filter(([, c]) => !c.connected).map(([id]) => id);
}

/** Remote peers connected over a WebRTC data channel. */
export function connectedPeers(provider: WebrtcProvider): number {
  const room = (provider as unknown as { room: WebrtcRoomShape | null }).room;
  return room ? [...room.webrtcConns.values()].filter((c) => c.connected).length : 0;
}

/**
 * Guard y-webrtc's room: sealed frames, checked updates, full mesh, no BroadcastChannel. Returns
 * the study-transfer links of the connected peers (one per data channel), and `ready`, which
 * rejects when the pinned version's shapes are not there.
 */
export function adaptWebrtc(
  provider: WebrtcProvider,
  codec: FrameCodec,
  reject: (why: string) => void,
  port: StudyPort,
  guard?: UpdateGuard,
): { links(): TransferLink[]; ready: Promise<void> } {
  const links = new Map<string, { peer: object; link: TransferLink }>();
  const roomOf = () => (provider as unknown as { room: WebrtcRoomShape | null }).room;
  const ready = Promise.resolve(provider.key).then(() =>
    guardRoom(provider, codec, reject, port, links, guard),
  );
  return {
    ready,
    links() {
      const room = roomOf();
      if (!room) return [];
      return [...room.webrtcConns]
        .filter(([id, c]) => c.connected && links.get(id)?.peer === c.peer)
        .map(([id]) => links.get(id)!.link);
    },
  };
}

function guardRoom(
  provider: WebrtcProvider,
  codec: FrameCodec,
  reject: (why: string) => void,
  port: StudyPort,
  links: Map<string, { peer: object; link: TransferLink }>,
  guard?: UpdateGuard,
): void {
  const room = (provider as unknown as { room: WebrtcRoomShape | null }).room;
  if (!room) return;
  assertShape(typeof room._docUpdateHandler === 'function', 'y-webrtc room._docUpdateHandler');
  assertShape(room.webrtcConns instanceof Map, 'y-webrtc room.webrtcConns');
  // Full mesh: do not forward what a direct peer sent.
  const docHandler = room._docUpdateHandler;
  const awHandler = room._awarenessUpdateHandler;
  room.doc.off('update', docHandler);
  room.awareness.off('update', awHandler);
  room._docUpdateHandler = (u, origin) => void (origin !== room && docHandler(u, origin));
  room._awarenessUpdateHandler = (ch, origin) => void (origin !== room && awHandler(ch, origin));
  room.doc.on('update', room._docUpdateHandler);
  room.awareness.on('update', room._awarenessUpdateHandler);
  bc.unsubscribe(room.name, room._bcSubscriber as (d: unknown) => void);
  // Each new connection's data handler is wrapped before any message of it is read (the
  // data channel opens after the connection object exists).
  const guarded = new WeakSet<object>();
  const wrap = () => {
    for (const [id, conn] of room.webrtcConns) {
      const peer = conn.peer as unknown as PeerShape;
      if (guarded.has(peer)) continue;
      guarded.add(peer);
      links.set(id, { peer, link: sealPeer(id, peer, codec, reject, port, guard) });
    }
    for (const id of links.keys()) if (!room.webrtcConns.has(id)) links.delete(id);
    port.changed();
  };
  wrap();
  // y-webrtc creates a connection, then emits 'peers' synchronously in the same signaling
  // message handler, before the data channel can deliver anything.
  provider.on('peers', wrap);
}

/** Guard y-websocket's provider: its sync handler applies through tryApplyUpdate; no echo. */
export function adaptWebsocket(
  provider: WebsocketProvider,
  awareness: Awareness,
  reject: (why: string) => void,
  guard?: UpdateGuard,
): { alive(): void } {
  const p = provider as unknown as WebsocketShape & { wsLastMessageReceived: number };
  assertShape(
    typeof p.messageHandlers?.[MESSAGE_SYNC] === 'function',
    'y-websocket messageHandlers',
  );
  assertShape(
    typeof p._awarenessUpdateHandler === 'function',
    'y-websocket _awarenessUpdateHandler',
  );
  p.messageHandlers[MESSAGE_SYNC] = (encoder, decoder, prov, emitSynced) => {
    encoding.writeVarUint(encoder, MESSAGE_SYNC);
    const step = decoding.readVarUint(decoder);
    if (step === STEP1) return syncProtocol.readSyncStep1(decoder, encoder, prov.doc);
    if (step !== STEP2 && step !== UPDATE) return reject(`unknown sync step ${step}`);
    const update = decoding.readVarUint8Array(decoder);
    let why: string | null = null;
    try {
      why = guard?.(update) ?? null;
    } catch (e) {
      why = `malformed update (${(e as Error).message})`;
    }
    if (why) return reject(why);
    const r = tryApplyUpdate(prov.doc, update, provider);
    if (!r.ok) return reject(r.error);
    if (emitSynced && step === STEP2 && !prov.synced) prov.synced = true;
  };
  const send = p._awarenessUpdateHandler;
  awareness.off('update', send);
  p._awarenessUpdateHandler = (ch, origin) => void (origin !== provider && send(ch, origin));
  awareness.on('update', p._awarenessUpdateHandler);
  assertShape(typeof p.wsLastMessageReceived === 'number', 'y-websocket wsLastMessageReceived');
  // The blind relay's keepalive is not a y-protocols message: it feeds the watchdog here.
  return { alive: () => void (p.wsLastMessageReceived = Date.now()) };
}

function assertShape(ok: boolean, what: string): void {
  if (!ok) throw new Error(`provider adapter: ${what} is not what the pinned version had`);
}
