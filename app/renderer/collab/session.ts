/**
 * The collaboration session of one window: the scene Y.Doc, Awareness, the session clock, per-user
 * undo, and the providers. Every frame either provider sends is sealed under the invite's keys
 * (app/shared/trust): y-webrtc carries the document peer to peer, through our signaling server
 * only (never y-webrtc's public defaults), with the read key as its password (signaling messages
 * are encrypted with it) and no public STUN server; the blind relay on the same server carries
 * the same sealed frames where WebRTC cannot connect.
 *
 * Transports: 'direct' (WebRTC only), 'relay' (relay only), 'auto' (WebRTC; the relay joins as
 * a fallback when the signaling server cannot be reached, or when a colleague announced on it
 * cannot be connected to directly within `relayAfterMs` — what a peer behind a UDP-blocking
 * firewall looks like from both sides. Once open it stays open for that room: Yjs merges
 * duplicates, so a peer that reaches some colleagues directly and others only through the relay
 * still converges with all of them).
 *
 * Roles: an editor link carries the write key, a viewer link does not. A viewer's own writes to
 * the document are refused here, before they change anything (its controls are disabled too);
 * its presence is shared like anyone's.
 *
 * The study travels over the same links (studyShare.ts): each direct peer's data channel and the
 * relay are links of the study transfer, its frames sealed like the rest; a window refuses, whole,
 * any remote update that binds the document to another study than the one it has open.
 *
 * One document per room: the session joins one room for its lifetime (a solo document becomes
 * the session's when its user starts one). Following another room's invite opens a new page.
 */
import * as Y from 'yjs';
import { Awareness, removeAwarenessStates } from 'y-protocols/awareness';
import { WebrtcProvider } from 'y-webrtc';
import type { WebsocketProvider } from 'y-websocket';
import { createClockSync, type ClockSync } from '../../shared/scene/clock.ts';
import { isEditorState, ROLE_FIELD } from '../../shared/scene/presence.ts';
import {
  inviteKeys,
  relayEndpoints,
  roleOf,
  type Invite,
  type Role,
} from '../../shared/scene/invite.ts';
import { createFrameCodec, type FrameCodec } from '../../shared/trust/frames.ts';
import type { SocketClass } from '../../shared/trust/sealedSocket.ts';
import type { RoomKeys } from '../../shared/trust/keys.ts';
import { RELAY_STUDY_BYTES_PER_SECOND } from '../../shared/schema/limits.ts';
import { refuseOtherStudy } from '../../shared/scene/studyBinding.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import {
  adaptWebrtc,
  connectedPeers,
  pendingPeers,
  watchSignaling,
  type StudyPort,
} from './providerAdapter.ts';
import { markPresenceProtocol, openSealedRelay, relayLink } from './relayProvider.ts';
import { roomSize } from './roomSize.ts';

export type Transport = 'auto' | 'direct' | 'relay';

/** A room with this many peers on the signaling server is a large session (see connect). */
export const MAX_DIRECT_PEERS = 8;

export interface SessionStatus {
  online: boolean;
  invite: Invite | null;
  transport: Transport;
  signalingConnected: boolean;
  relayConnected: boolean;
  /** Remote clients reached over WebRTC data channels (connected, not merely attempted). */
  directPeers: number;
  /** Everyone present in awareness (including this window). */
  participants: number;
  /** Frames from peers refused whole (sealed under another key, unsigned or wrongly signed
   * updates, malformed, oversized): counted, never applied. */
  rejectedUpdates: number;
  /** The last few reasons a frame was refused (for the panel and tests). */
  rejectReasons: string[];
  /** 'editor' or 'viewer' once an invite is joined; null when solo. */
  role: Role | null;
  /** This window's own writes refused because it holds a viewer link. */
  refusedLocalWrites: number;
  /** Members of the relay room (the relay's count), or 0 when the relay is not in use. */
  relayMembers: number;
  /** The relay was opened as a fallback (auto). */
  relayFallback: boolean;
  /** The room was past the direct-peer cap when this window joined or checked (auto). */
  largeSession: boolean;
  /** The study this window has open (its updates binding the document to another are refused). */
  studyId: string | null;
}

export interface Session {
  doc: Y.Doc;
  awareness: Awareness;
  clock: ClockSync;
  undo: Y.UndoManager;
  /** The origin of this user's own writes (bindings skip it; undo tracks it). */
  origin: { user: number };
  /** Join a room (once: another room's invite opens a new page). Resolves when keys are ready. */
  join(invite: Invite): Promise<void>;
  /** This window may write the document (solo, or an editor link). */
  canWrite(): boolean;
  setOnline(on: boolean): void;
  /** The study this window has open: remote updates for another study's document are refused. */
  setStudy(id: string | null): void;
  /** The links the study transfer uses (connected direct peers, the relay when open). */
  studyLinks(): TransferLink[];
  /** Where study-transfer messages go (one port per session). */
  setStudyPort(port: StudyPort): void;
  status(): SessionStatus;
  on(fn: () => void): void;
  destroy(): void;
}

interface SessionOptions {
  transport: Transport;
  iceServers: RTCIceServer[];
  /** 'relay' makes WebRTC use TURN only (none configured: it cannot connect, as behind a firewall). */
  iceTransportPolicy?: RTCIceTransportPolicy;
  localNow: () => number;
  /** Auto transport: how long a direct connection may take before the relay joins. */
  relayAfterMs?: number;
  /** Auto transport: past this many peers in the room a viewer joins through the relay only. */
  maxDirectPeers?: number;
  /** How often an editor checks whether its room has become large. */
  largeCheckMs?: number;
}

/** What the room's providers are built from and report to (the session's parts). */
interface ProvidersContext {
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
function refuseViewerWrites(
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
function keepOwnPresence(awareness: Awareness, doc: Y.Doc, closed: () => boolean) {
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
function createProviders(c: ProvidersContext) {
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

export function createSession(opts: SessionOptions): Session {
  const doc = new Y.Doc();
  const awareness = new Awareness(doc);
  markPresenceProtocol(awareness);
  const origin = { user: doc.clientID };
  let keys: RoomKeys | null = null;
  let codec: FrameCodec | null = null;
  let refusedLocalWrites = 0;
  const canWrite = () => !invite || !!keys?.canWrite;
  refuseViewerWrites(
    doc,
    origin,
    () => !!invite && !keys?.canWrite,
    () => {
      refusedLocalWrites++;
      queueMicrotask(emit);
    },
  );
  const undo = new Y.UndoManager(
    ['playback', 'occluder', 'channels', 'render', 'clip', 'comments'].map((k) => doc.getMap(k)),
    { trackedOrigins: new Set([origin]), captureTimeout: 400 },
  );
  // The session's time is held by an editor (or by this window alone); a viewer follows it.
  const clock = createClockSync(awareness, opts.localNow, {
    eligible: isEditorState,
    canLead: canWrite,
  });
  let invite: Invite | null = null;
  let online = true;
  let rejectedUpdates = 0;
  const rejectReasons: string[] = [];
  let studyId: string | null = null;
  let studyPort: StudyPort | null = null;
  const port: StudyPort = {
    receive: (link, m) => studyPort?.receive(link, m),
    changed: () => studyPort?.changed(),
  };
  const guard = (update: Uint8Array) => refuseOtherStudy(update, studyId);
  const reject = (why: string) => {
    rejectedUpdates++;
    rejectReasons.push(why);
    if (rejectReasons.length > 8) rejectReasons.shift();
    emit();
  };
  const listeners = new Set<() => void>();
  const emit = () => listeners.forEach((f) => f());
  awareness.on('change', emit);
  clock.on(emit);
  let closed = false;
  keepOwnPresence(awareness, doc, () => closed);
  const providers = createProviders({
    opts,
    doc,
    awareness,
    room: () => (invite && keys && codec ? { invite, keys, codec } : null),
    online: () => online,
    closed: () => closed,
    emit,
    reject,
    port,
    guard,
  });

  return {
    doc,
    awareness,
    clock,
    undo,
    origin,
    async join(i) {
      if (invite && invite.room !== i.room)
        throw new Error('session: one room per document (open another room in a new page)');
      if (invite) return;
      invite = i;
      emit();
      try {
        keys = await inviteKeys(i);
      } catch (e) {
        invite = null;
        emit();
        throw e;
      }
      if (closed) return;
      codec = createFrameCodec(keys, { self: () => doc.clientID });
      // Presence says this window is an editor; only presence signed by the write key keeps it.
      awareness.setLocalStateField(ROLE_FIELD, keys.canWrite ? 'editor' : 'viewer');
      if (online) void providers.connect();
      emit();
    },
    canWrite,
    setStudy(id) {
      studyId = id;
    },
    studyLinks: providers.studyLinks,
    setStudyPort(p) {
      studyPort = p;
    },
    setOnline(on) {
      if (on === online) return;
      online = on;
      if (on) void providers.connect();
      else providers.disconnect();
      emit();
    },
    status: () => {
      const p = providers.status();
      return {
        online,
        invite,
        transport: opts.transport,
        signalingConnected: p.signalingConnected,
        relayConnected: p.relayConnected,
        directPeers: p.directPeers,
        participants: awareness.getStates().size,
        rejectedUpdates,
        rejectReasons: [...rejectReasons],
        role: invite ? roleOf(invite) : null,
        refusedLocalWrites,
        relayMembers: p.relayMembers,
        relayFallback: p.relayFallback,
        largeSession: p.largeSession,
        studyId,
      };
    },
    on: (fn) => void listeners.add(fn),
    destroy() {
      closed = true;
      providers.disconnect();
      clock.destroy();
      awareness.destroy();
      doc.destroy();
    },
  };
}
