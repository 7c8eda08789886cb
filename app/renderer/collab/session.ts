/**
 * The collaboration session of one window: the scene Y.Doc, Awareness, the session clock, per-user
 * undo, and the providers. y-webrtc carries the document peer to peer, through our signaling
 * server only (never y-webrtc's public defaults), with the room secret as its password (signaling
 * messages are encrypted with it) and no public STUN server; the y-websocket relay on the same
 * server carries it where WebRTC cannot connect.
 *
 * Transports: 'direct' (WebRTC only), 'relay' (relay only: what a peer behind a UDP-blocking
 * firewall has), 'auto' (both: Yjs merges duplicates, so a peer that reaches some colleagues
 * directly and others only through the relay still converges with all of them).
 */
import * as Y from 'yjs';
import { Awareness, removeAwarenessStates } from 'y-protocols/awareness';
import { WebrtcProvider } from 'y-webrtc';
import { WebsocketProvider } from 'y-websocket';
import { createClockSync, type ClockSync } from '../../shared/scene/clock.ts';
import { relayUrl, type Invite } from '../../shared/scene/invite.ts';
import { adaptWebrtc, adaptWebsocket } from './providerAdapter.ts';

export type Transport = 'auto' | 'direct' | 'relay';

export interface SessionStatus {
  online: boolean;
  invite: Invite | null;
  transport: Transport;
  signalingConnected: boolean;
  relayConnected: boolean;
  /** Remote clients reached over WebRTC data channels. */
  directPeers: number;
  /** Everyone present in awareness (including this window). */
  participants: number;
  /** Updates from peers refused whole (malformed, oversized): counted, never applied. */
  rejectedUpdates: number;
}

export interface Session {
  doc: Y.Doc;
  awareness: Awareness;
  clock: ClockSync;
  undo: Y.UndoManager;
  /** The origin of this user's own writes (bindings skip it; undo tracks it). */
  origin: { user: number };
  join(invite: Invite): void;
  setOnline(on: boolean): void;
  status(): SessionStatus;
  on(fn: () => void): void;
  destroy(): void;
}

export function createSession(opts: {
  transport: Transport;
  iceServers: RTCIceServer[];
  localNow: () => number;
}): Session {
  const doc = new Y.Doc();
  const awareness = new Awareness(doc);
  const origin = { user: doc.clientID };
  const undo = new Y.UndoManager(
    ['playback', 'occluder', 'channels', 'render', 'clip', 'comments'].map((k) => doc.getMap(k)),
    { trackedOrigins: new Set([origin]), captureTimeout: 400 },
  );
  const clock = createClockSync(awareness, opts.localNow);
  let webrtc: WebrtcProvider | null = null;
  let relay: WebsocketProvider | null = null;
  let invite: Invite | null = null;
  let online = true;
  let directPeers = 0;
  let signalingConnected = false;
  let rejectedUpdates = 0;
  const reject = () => {
    rejectedUpdates++;
    emit();
  };
  const listeners = new Set<() => void>();
  const emit = () => listeners.forEach((f) => f());
  awareness.on('change', emit);
  clock.on(emit);
  // Providers remove this window's presence when they close (y-webrtc asynchronously); this
  // window is still here, offline or about to reconnect: put it back.
  let mine = awareness.getLocalState();
  let closed = false;
  awareness.on('update', ({ removed }: { removed: number[] }) => {
    const now = awareness.getLocalState();
    if (now !== null) mine = now;
    else if (!closed && mine && removed.includes(doc.clientID))
      queueMicrotask(() => !closed && awareness.setLocalState(mine));
  });

  function connect() {
    if (!invite) return;
    if (opts.transport !== 'relay' && !webrtc) {
      webrtc = new WebrtcProvider(invite.room, doc, {
        signaling: [invite.signal],
        password: invite.secret,
        awareness,
        maxConns: 32,
        filterBcConns: true,
        peerOpts: { config: { iceServers: opts.iceServers } },
      });
      void adaptWebrtc(webrtc, reject);
      webrtc.on('peers', (e: { webrtcPeers: string[] }) => {
        directPeers = e.webrtcPeers.length;
        emit();
      });
      webrtc.on('status', (e: { connected: boolean }) => {
        signalingConnected = e.connected;
        emit();
      });
    }
    if (opts.transport !== 'direct' && !relay) {
      relay = new WebsocketProvider(relayUrl(invite.signal), invite.room, doc, {
        awareness,
        disableBc: true,
        maxBackoffTime: 4000,
      });
      relay.on('status', emit);
      adaptWebsocket(relay, awareness, reject);
    }
  }
  function disconnect() {
    webrtc?.destroy();
    relay?.destroy();
    webrtc = null;
    relay = null;
    directPeers = 0;
    signalingConnected = false;
    // The others are gone from this window's view until it is back.
    const others = [...awareness.getStates().keys()].filter((id) => id !== doc.clientID);
    removeAwarenessStates(awareness, others, 'offline');
    emit();
  }

  return {
    doc,
    awareness,
    clock,
    undo,
    origin,
    join(i) {
      disconnect();
      invite = i;
      if (online) connect();
      emit();
    },
    setOnline(on) {
      if (on === online) return;
      online = on;
      if (on) connect();
      else disconnect();
      emit();
    },
    status: () => ({
      online,
      invite,
      transport: opts.transport,
      signalingConnected,
      relayConnected: !!relay?.wsconnected,
      directPeers,
      participants: awareness.getStates().size,
      rejectedUpdates,
    }),
    on: (fn) => void listeners.add(fn),
    destroy() {
      closed = true;
      disconnect();
      clock.destroy();
      awareness.destroy();
      doc.destroy();
    },
  };
}
