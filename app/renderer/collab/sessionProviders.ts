/**
 * The session's providers (session.ts): y-webrtc peer to peer through our signaling server and
 * the sealed relay beside it as the fallback, how they are connected and closed, a viewer's
 * writes refused before they change anything, and this window's presence kept while a provider
 * reconnects.
 */
import type { SessionOptions } from './session.ts';
import * as Y from 'yjs';
import { Awareness, removeAwarenessStates } from 'y-protocols/awareness';
import { WebrtcProvider } from 'y-webrtc';
import type { WebsocketProvider } from 'y-websocket';
import { relayEndpoints, type Invite } from '../../shared/scene/invite.ts';
import { type FrameCodec } from '../../shared/trust/frames.ts';
import type { SocketClass } from '../../shared/trust/sealedSocket.ts';
import type { RoomKeys } from '../../shared/trust/keys.ts';
import { RELAY_STUDY_BYTES_PER_SECOND } from '../../shared/schema/limits.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import {
  adaptWebrtc,
  connectedPeers,
  pendingPeers,
  watchSignaling,
  type StudyPort,
} from './providerAdapter.ts';
import { openSealedRelay, relayLink } from './relayProvider.ts';
import { roomSize } from './roomSize.ts';

/** A room with this many peers on the signaling server is a large session (see connect). */
export const MAX_DIRECT_PEERS = 8;

export interface ProvidersContext {
  opts: SessionOptions;
  doc: Y.Doc;
  awareness: Awareness;
  /** The joined room and its keys; null until the keys are ready. */
  room(): { invite: Invite; keys: RoomKeys; codec: FrameCodec } | null;
  online(): boolean;
  closed(): boolean;
  emit(): void;
  reject(why: string): void;
  port: StudyPort;
  guard(update: Uint8Array): string | null;
}

/**
 * A viewer's writes are refused at the document: nothing changes, nothing is sent. `doc.transact`
 * with the user's origin does nothing while `refused()`, and calls `onRefused`.
 */
export function refuseViewerWrites(
  doc: Y.Doc,
  origin: { user: number },
  refused: () => boolean,
  onRefused: () => void,
) {
  const transact = doc.transact.bind(doc);
  doc.transact = (<T>(fn: (tr: Y.Transaction) => T, o?: unknown): T => {
    if (o === origin && refused()) {
      onRefused();
      return undefined as T;
    }
    return transact(fn, o);
  }) as Y.Doc['transact'];
}

/**
 * Providers remove this window's presence when they close (y-webrtc asynchronously); this window
 * is still here, offline or about to reconnect: put it back.
 */
export function keepOwnPresence(awareness: Awareness, doc: Y.Doc, closed: () => boolean) {
  let mine = awareness.getLocalState();
  awareness.on('update', ({ removed }: { removed: number[] }) => {
    const now = awareness.getLocalState();
    if (now !== null) mine = now;
    else if (!closed() && mine && removed.includes(doc.clientID))
      queueMicrotask(() => !closed() && awareness.setLocalState(mine));
  });
}

/**
 * The room's providers — y-webrtc, the sealed relay, or both — and when each is opened: the
 * transport asked for, auto's fallback to the relay (see the header), and a large session.
 */
export function createProviders(c: ProvidersContext) {
  const { opts, doc, awareness, emit, reject, port, guard } = c;
  let webrtc: WebrtcProvider | null = null;
  let relay: WebsocketProvider | null = null;
  let signalingConnected = false;
  let relayMembers = 0;
  let relayFallback = false;
  let largeSession = false;
  let rtcLinks: ReturnType<typeof adaptWebrtc> | null = null;
  let unwatchSignaling = () => undefined as void;
  const relayStudyLink = relayLink(() => relay, RELAY_STUDY_BYTES_PER_SECOND);

  const cap = opts.maxDirectPeers ?? MAX_DIRECT_PEERS;
  /**
   * A large session (past `cap` direct peers): a viewer joins through the relay only (no WebRTC
   * connection to anyone); an editor joins directly and opens the relay too, bridging the two
   * (both providers share one document and one awareness, so the presenter's clock, camera and
   * device reach the relay's viewers). Editors already in check again every `largeCheckMs`.
   */
  let largeTimer: ReturnType<typeof setInterval> | undefined;
  async function connect() {
    const r = c.room();
    if (!r) return;
    const { invite, codec } = r;
    if (opts.transport === 'auto' && !webrtc && !relay) {
      const n = await roomSize(invite);
      if (!c.online() || c.closed()) return;
      if (n !== null && n >= cap) {
        largeSession = true;
        openRelay();
        if (!codec.canWrite) return emit(); // a viewer: the relay only
      }
      if (codec.canWrite) {
        clearInterval(largeTimer);
        largeTimer = setInterval(() => {
          if (relay || !c.online()) return;
          void roomSize(invite).then((m) => {
            if (m !== null && m >= cap && c.online() && !relay) {
              largeSession = true;
              openRelay();
            }
          });
        }, opts.largeCheckMs ?? 10_000);
      }
    }
    if (opts.transport !== 'relay' && !webrtc) {
      webrtc = new WebrtcProvider(invite.room, doc, {
        signaling: [invite.signal],
        password: invite.secret,
        awareness,
        maxConns: 32,
        filterBcConns: true,
        peerOpts: {
          config: {
            iceServers: opts.iceServers,
            ...(opts.iceTransportPolicy ? { iceTransportPolicy: opts.iceTransportPolicy } : {}),
          },
        },
      });
      rtcLinks = adaptWebrtc(webrtc, codec, reject, port, guard);
      rtcLinks.ready.catch((e: Error) => reject(e.message));
      webrtc.on('peers', emit);
      unwatchSignaling = watchSignaling(webrtc, (connected) => {
        if (connected === signalingConnected) return;
        signalingConnected = connected;
        emit();
      });
    }
    if (opts.transport === 'relay' || relayFallback) openRelay();
    else if (opts.transport === 'auto') watchFallback();
  }
  function openRelay() {
    const r = c.room();
    if (relay || !r) return;
    const { invite, keys, codec } = r;
    relay = openSealedRelay({
      ...relayEndpoints(invite),
      keys,
      codec,
      doc,
      awareness,
      reject,
      members: (n) => {
        relayMembers = n;
        emit();
        port.changed(); // a member came or went: the transfer asks again
      },
      study: (m) => port.receive(relayStudyLink, m),
      guard,
      WebSocket: globalThis.WebSocket as unknown as SocketClass,
    });
    relay.on('status', () => {
      emit();
      port.changed();
    });
    emit();
  }
  /** Auto: open the relay when direct connections do not come (see the header). */
  let fallbackTimer: ReturnType<typeof setInterval> | undefined;
  function watchFallback() {
    clearInterval(fallbackTimer);
    const after = opts.relayAfterMs ?? 4000;
    const since = Date.now();
    const firstSeen = new Map<string, number>();
    fallbackTimer = setInterval(() => {
      if (!webrtc || relay) return clearInterval(fallbackTimer);
      const now = Date.now();
      const pending = pendingPeers(webrtc);
      for (const id of pending) if (!firstSeen.has(id)) firstSeen.set(id, now);
      const stuck = pending.some((id) => now - firstSeen.get(id)! > after);
      if (stuck || (!signalingConnected && now - since > after)) {
        relayFallback = true;
        clearInterval(fallbackTimer);
        openRelay();
      }
    }, 250);
  }
  function disconnect() {
    clearInterval(fallbackTimer);
    clearInterval(largeTimer);
    largeSession = false;
    unwatchSignaling();
    unwatchSignaling = () => undefined;
    webrtc?.destroy();
    relay?.destroy();
    webrtc = null;
    relay = null;
    rtcLinks = null;
    relayMembers = 0;
    signalingConnected = false;
    // The others are gone from this window's view until it is back.
    const others = [...awareness.getStates().keys()].filter((id) => id !== doc.clientID);
    removeAwarenessStates(awareness, others, 'offline');
    emit();
  }

  return {
    connect,
    disconnect,
    studyLinks: (): TransferLink[] => [
      ...(rtcLinks?.links() ?? []),
      ...(relay?.wsconnected ? [relayStudyLink] : []),
    ],
    status: () => ({
      signalingConnected,
      relayConnected: !!relay?.wsconnected,
      directPeers: webrtc ? connectedPeers(webrtc) : 0,
      relayMembers,
      relayFallback,
      largeSession,
    }),
  };
}
