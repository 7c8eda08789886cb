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
import { Awareness } from 'y-protocols/awareness';
import { createClockSync, type ClockSync } from '../../shared/scene/clock.ts';
import { isEditorState, ROLE_FIELD } from '../../shared/scene/presence.ts';
import { inviteKeys, roleOf, type Invite, type Role } from '../../shared/scene/invite.ts';
import { createFrameCodec, type FrameCodec } from '../../shared/trust/frames.ts';
import type { RoomKeys } from '../../shared/trust/keys.ts';
import { refuseOtherStudy } from '../../shared/scene/studyBinding.ts';
import type { TransferLink } from '../../shared/study/peerTransfer.ts';
import { type StudyPort } from './providerAdapter.ts';
import { markPresenceProtocol } from './relayProvider.ts';
import { createProviders, keepOwnPresence, refuseViewerWrites } from './sessionProviders.ts';

export type Transport = 'auto' | 'direct' | 'relay';

export { MAX_DIRECT_PEERS } from './sessionProviders.ts';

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

export interface SessionOptions {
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
