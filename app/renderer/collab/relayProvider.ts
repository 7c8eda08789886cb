/**
 * The relay path of a session: y-websocket over a sealing socket (sealedSocket.ts) to the blind
 * relay room whose name the room keys derive. Its sync handler applies through the adapter's
 * checks; a member's HELLO (it has just joined) is answered with this window's own sync request,
 * so what the joiner wrote offline comes back too. The WebSocket class is passed in (the page's,
 * or `ws` in Node tests and benches).
 */
import * as encoding from 'lib0/encoding';
import * as syncProtocol from 'y-protocols/sync';
import type { Awareness } from 'y-protocols/awareness';
import * as Y from 'yjs';
import { WebsocketProvider } from 'y-websocket';
import type { FrameCodec } from '../../shared/trust/frames.ts';
import type { RoomKeys } from '../../shared/trust/keys.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import {
  endpointRotation,
  sealedSocketClass,
  type SocketClass,
  type SocketLike,
} from '../../shared/trust/sealedSocket.ts';
import { MAX_UPDATE_BYTES } from '../../shared/schema/limits.ts';
import { FRAME_OVERHEAD } from '../../shared/trust/frames.ts';
import { adaptWebsocket } from './providerAdapter.ts';

/** Up to this many relay members a viewer asks a joiner back too (see `hello`). */
export const SMALL_ROOM = 8;
/**
 * The presence field that says a member's build opens audience presence (keys.ts
 * FRAME_KINDS.audience). A member of an older build lacks it and refuses that kind unopened, so a
 * viewer sends audience presence only while every other member it sees has the field.
 */
export const PRESENCE_PROTOCOL = { field: 'protocol', audience: 2 } as const;
export const markPresenceProtocol = (awareness: Awareness) => {
  const mine = awareness.getLocalState();
  if (mine && mine[PRESENCE_PROTOCOL.field] !== PRESENCE_PROTOCOL.audience)
    awareness.setLocalStateField(PRESENCE_PROTOCOL.field, PRESENCE_PROTOCOL.audience);
};
/** Every other member this window sees opens audience presence (none of an older build). */
const othersOpenAudience = (awareness: Awareness) => {
  for (const [id, st] of awareness.getStates())
    if (
      id !== awareness.clientID &&
      (st as Record<string, unknown>)[PRESENCE_PROTOCOL.field] !== PRESENCE_PROTOCOL.audience
    )
      return false;
  return true;
};

/** An editor told the room's stream holds more document frames than this compacts it. */
export const COMPACT_AFTER_FRAMES = 200;
/** …once its connection has been open this long (what it applied covers the stream by then). */
export const COMPACT_AFTER_CONNECTED_MS = 30_000;

export function openSealedRelay(o: {
  /** The relay endpoint (`<signal>/relay`). */
  url: string;
  /** Further relay endpoints serving the same rooms (processes on one Redis): failed over to. */
  fallbacks?: string[];
  /** Compaction's thresholds (tests shorten them). */
  compact?: { afterFrames: number; connectedMs: number };
  keys: RoomKeys;
  codec: FrameCodec;
  doc: Y.Doc;
  awareness: Awareness;
  reject(why: string): void;
  members(n: number): void;
  /** A study-transfer message arrived (see app/shared/study/peerTransfer.ts). */
  study?(message: Uint8Array): void;
  /** Why a remote update must be refused besides the usual checks (another study's), or null. */
  guard?(update: Uint8Array): string | null;
  /** The relay told the room stream's length (after this member's catch-up, and at keepalives). */
  logged?(frames: number): void;
  WebSocket: SocketClass;
}): WebsocketProvider {
  let fed = () => undefined as void;
  const told = new WeakSet<object>();
  let memberCount = 0;
  const large = () => !o.codec.canWrite && memberCount > SMALL_ROOM;
  /** The last answer: this viewer's presence goes as audience presence (sent, or about to be). */
  let audienceNow = false;
  markPresenceProtocol(o.awareness);
  const Sealed = sealedSocketClass(
    o.WebSocket,
    o.codec,
    {
      refused: o.reject,
      // A joiner said hello: ask it back for what it wrote offline. In a large room only editors
      // ask (a viewer's question would go to every member and be answered to every member:
      // O(n²) frames per join); a viewer still asks in a small one, where it may be the only
      // member online when an editor comes back.
      hello: (socket) => {
        if (!o.codec.canWrite && memberCount > SMALL_ROOM) return;
        const e = encoding.createEncoder();
        encoding.writeVarUint(e, 0); // sync
        syncProtocol.writeSyncStep1(e, o.doc);
        socket.send(encoding.toUint8Array(e));
      },
      alive: () => fed(),
      // A viewer of a large room whose editors all open audience presence (an editor of an
      // older build would refuse it: then plain presence, O(n²) but seen).
      audience: () => (audienceNow = large() && othersOpenAudience(o.awareness)),
      members: (n) => {
        memberCount = n;
        o.members(n);
      },
      study: o.study,
      // A long stream, and this editor connected long enough to hold all of it: post the
      // document as one signed update (the relay keeps it and trims the stream behind it).
      // And on its first word after the catch-up, an editor with content posts its state too:
      // what it wrote offline reaches the stream though nobody online asks for it.
      log: (frames, socket) => {
        o.logged?.(frames);
        const c = o.compact ?? {
          afterFrames: COMPACT_AFTER_FRAMES,
          connectedMs: COMPACT_AFTER_CONNECTED_MS,
        };
        if (!o.codec.canWrite) return;
        const first = !told.has(socket);
        told.add(socket);
        const long =
          frames > c.afterFrames &&
          !!socket.openedAt &&
          Date.now() - socket.openedAt >= c.connectedMs;
        if (!long && !(first && Y.encodeStateVector(o.doc).length > 1)) return;
        const e = encoding.createEncoder();
        encoding.writeVarUint(e, 0); // sync
        syncProtocol.writeUpdate(e, Y.encodeStateAsUpdate(o.doc));
        void socket.sendSnapshot(encoding.toUint8Array(e), MAX_UPDATE_BYTES + FRAME_OVERHEAD);
      },
    },
    o.fallbacks?.length ? endpointRotation([o.url, ...o.fallbacks]) : undefined,
  );
  const relay = new WebsocketProvider(o.url, o.keys.relayRoom, o.doc, {
    awareness: o.awareness,
    disableBc: true,
    maxBackoffTime: 4000,
    WebSocketPolyfill: Sealed as unknown as typeof WebSocket,
  });
  fed = adaptWebsocket(relay, o.awareness, o.reject, o.guard).alive;
  // A member of an older build has appeared: renew this viewer's presence at once as plain
  // presence (what it sent as audience presence, that member refused).
  o.awareness.on('change', () => {
    if (!audienceNow || othersOpenAudience(o.awareness)) return;
    audienceNow = false;
    const mine = o.awareness.getLocalState();
    if (mine) o.awareness.setLocalState({ ...mine });
  });
  return relay;
}

/**
 * The relay as a link for the study transfer: every member sees its frames (sealed). `relay`
 * gives the provider now (a window that went offline and back has another).
 */
export function relayLink(
  relay: () => WebsocketProvider | null,
  bytesPerSecond: number,
): TransferLink {
  const socket = () =>
    relay()?.ws as unknown as (SocketLike & { sendSealed?(m: Uint8Array): Promise<void> }) | null;
  return {
    id: 'relay',
    broadcast: true,
    rate: bytesPerSecond,
    buffered: () => socket()?.bufferedAmount ?? 0,
    send: (m) =>
      socket()?.sendSealed?.(m) ?? Promise.reject(new Error('the relay is not connected')),
  };
}
