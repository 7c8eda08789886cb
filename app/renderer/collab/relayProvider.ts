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
import type * as Y from 'yjs';
import { WebsocketProvider } from 'y-websocket';
import type { FrameCodec } from '../../shared/trust/frames.ts';
import type { RoomKeys } from '../../shared/trust/keys.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import {
  sealedSocketClass,
  type SocketClass,
  type SocketLike,
} from '../../shared/trust/sealedSocket.ts';
import { adaptWebsocket } from './providerAdapter.ts';

export function openSealedRelay(o: {
  /** The relay endpoint (`<signal>/relay`). */
  url: string;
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
  WebSocket: SocketClass;
}): WebsocketProvider {
  let fed = () => undefined as void;
  const Sealed = sealedSocketClass(o.WebSocket, o.codec, {
    refused: o.reject,
    hello: (socket) => {
      const e = encoding.createEncoder();
      encoding.writeVarUint(e, 0); // sync
      syncProtocol.writeSyncStep1(e, o.doc);
      socket.send(encoding.toUint8Array(e));
    },
    alive: () => fed(),
    members: o.members,
    study: o.study,
  });
  const relay = new WebsocketProvider(o.url, o.keys.relayRoom, o.doc, {
    awareness: o.awareness,
    disableBc: true,
    maxBackoffTime: 4000,
    WebSocketPolyfill: Sealed as unknown as typeof WebSocket,
  });
  fed = adaptWebsocket(relay, o.awareness, o.reject, o.guard).alive;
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
