/**
 * The blind relay, for peers that cannot connect directly (a hospital firewall without UDP):
 * ws(s)://host:port/relay/<relay room>. It holds no Y.Doc and parses no Yjs: it forwards opaque
 * sealed frames (app/shared/trust/frames.ts) among the members of a relay room, whose name is
 * derived from the invite's read key (so the signaling topic, the room id, does not reach it).
 * Members sync with each other through it: a late joiner's sync request goes to everyone, the
 * editors online answer, sealed and signed.
 *
 * No trust in clients, and a budget for everything: a frame cap, a token bucket (frames and
 * bytes) per connection, caps on rooms and on connections per room (the server adds per-address
 * and whole-process caps, an Origin allow-list and header timeouts), a heartbeat, an idle
 * timeout, a ceiling on what one slow reader may have queued (it is dropped, not waited for) and
 * a memory budget for what the whole process has queued, shared fairly among the rooms (the
 * sender whose room is over its share is dropped; one room cannot starve the others). A frame that is not sealed closes that connection and nothing else.
 *
 * The relay speaks to its members only in control frames (version byte 0): the member count,
 * on every join and leave and as a keepalive. They are not sealed and carry nothing but that.
 *
 * Document frames: a member of this build (relay level 3) sends each one signed for the relay
 * by the session's write key, whose public half the room's name carries, and the relay passes on
 * only those that verify — a read-key holder's forged or junk update closes its connection and
 * reaches neither the members nor the room's stream. An older build's bare document frame (which
 * the relay cannot check) is passed on to the members online, who check it, but never kept in
 * the stream, so what a late joiner catches up from is all the writer's; a room whose name
 * carries no writer keeps nothing in Redis at all.
 */
import type { IncomingMessage } from 'node:http';
import type { Duplex } from 'node:stream';
import { WebSocketServer, type RawData, type WebSocket } from 'ws';
import {
  MAX_UPDATE_BYTES,
  RELAY_BYTES_PER_SECOND,
  ROOM_ID_CHARS,
} from '../app/shared/schema/limits.ts';
import { createTokenBucket, type TokenBucket } from '../app/shared/tokenBucket.ts';
import { FRAME_OVERHEAD, FRAME_VERSION } from '../app/shared/trust/frames.ts';
import { FRAME_KINDS } from '../app/shared/trust/keys.ts';
import {
  chooseRelayProtocol,
  CONTROL_AUDIENCE,
  CONTROL_SIGNED_SNAPSHOT,
  CONTROL_SIGNED_UPDATE,
  CONTROL_SNAPSHOT,
  CONTROL_VERSION_BYTE,
  logFrame,
  membersFrame,
  RELAY_LEVEL_SIGNED_UPDATES,
  relayLevelOf,
  SIGNED_SNAPSHOT_HEAD,
} from '../app/shared/trust/relayControl.ts';
import type { RoomBus } from './redisBus.ts';
import { createWriterChecks, isSealedUpdate, type WriterChecks } from './writerChecks.ts';

export interface RelayOptions {
  maxFrameBytes: number;
  messagesPerSecond: number;
  burst: number;
  /** Sustained bytes per second per connection, and the burst above it. */
  bytesPerSecond: number;
  byteBurst: number;
  maxRooms: number;
  maxConnectionsPerRoom: number;
  /** What one receiver may have queued before it is dropped as a slow reader. */
  maxBufferedBytes: number;
  /**
   * What the whole process may have queued for all receivers together. At the budget, only a
   * room holding more than its fair share (the budget over the rooms with something queued)
   * is refused — its sender dropped — so one room (an attacker's paused readers) cannot take
   * the budget from the others; the others go on up to 1.25 × the budget.
   */
  memoryBudgetBytes: number;

  heartbeatMs: number;
  /** A member that sends nothing for this long is closed (honest peers renew presence ~15 s). */
  idleMs: number;
  keepaliveMs: number;
  reason: (why: string) => void;
  /** Rooms shared with other relay processes through Redis (redisBus.ts); none: this process only. */
  bus?: RoomBus | null;
  /** One snapshot per room per this long is kept (a member compacting the stream). */
  snapshotEveryMs?: number;
}

export const DEFAULT_RELAY: RelayOptions = {
  maxFrameBytes: MAX_UPDATE_BYTES + FRAME_OVERHEAD,
  messagesPerSecond: 400,
  burst: 800,
  bytesPerSecond: RELAY_BYTES_PER_SECOND,
  byteBurst: 8 * 1024 * 1024,
  maxRooms: 2000,
  // A teaching session: one presenter, a few editors, 200 residents (per process; with Redis,
  // a room spreads over several).
  maxConnectionsPerRoom: 256,
  maxBufferedBytes: 8 * 1024 * 1024,
  memoryBudgetBytes: 96 * 1024 * 1024,
  heartbeatMs: 15_000,
  idleMs: 60_000,
  keepaliveMs: 10_000,
  reason: () => undefined,
};

export const RELAY_PATH = new RegExp(`^/relay/(${ROOM_ID_CHARS})$`);

interface Member {
  ws: WebSocket;
  /** Its relay room (whose budget its deliveries count in). */
  room: string;
  frames: TokenBucket;
  bytes: TokenBucket;
  alive: boolean;
  lastFrame: number;
  dropped: boolean;
  /** Whether it takes audience presence (a viewer of a large room says it does not). */
  takesAudience: boolean;
  /** The relay level its handshake agreed on (relayControl.ts). */
  level: number;
}

/** A snapshot whose writer's clock is further ahead than this is not kept (a broken clock). */
const SNAPSHOT_CLOCK_SKEW_MS = 5 * 60_000;
export interface Relay {
  handleUpgrade(req: IncomingMessage, socket: Duplex, head: Buffer): void;
  stats(): {
    rooms: number;
    connections: number;
    queuedBytes: number;
    slowReaders: number;
    /** Audience presence not sent to viewers that said they do not take it. */
    audienceSkipped: number;
    /** Document frames passed on unchecked (an older build's), never kept in the stream. */
    uncheckedUpdates: number;
    redis?: ReturnType<RoomBus['stats']>;
  };
  close(): void;
}

/** Close a member, once: the reason logged, and terminated a second later if it lingers. */
function dropMember(o: RelayOptions, m: Member, code: number, why: string) {
  if (m.dropped) return;
  m.dropped = true;
  o.reason(`relay: ${why}`);
  m.ws.close(code, why);
  setTimeout(() => m.ws.terminate(), 1000).unref();
}

/**
 * What the process has queued for its receivers: each delivery within the receiver's ceiling (a
 * slow reader is terminated) and the process's budget (over it, the delivery is refused and the
 * caller drops the sender), and a joiner's catch-up paced by it.
 */
function createDelivery(o: RelayOptions) {
  let queuedBytes = 0;
  let slowReaders = 0;
  /** What each room's receivers have queued (rooms with nothing queued are not held). */
  const roomQueued = new Map<string, number>();
  /** Catch-ups waiting for the process's queue to drain (each send's callback wakes them). */
  const drains: (() => void)[] = [];
  const drained = () => new Promise<void>((ok) => drains.push(ok));
  /** Queue bytes for one receiver, within its ceiling and the process's budget. */
  const deliver = (to: Member, bytes: Uint8Array): boolean => {
    if (to.ws.readyState !== to.ws.OPEN) return true;
    if (to.ws.bufferedAmount + bytes.length > o.maxBufferedBytes) {
      slowReaders++;
      o.reason('relay: slow reader');
      to.ws.terminate();
      return true;
    }
    const inRoom = roomQueued.get(to.room) ?? 0;
    if (queuedBytes + bytes.length > o.memoryBudgetBytes) {
      // At the budget: the room over its fair share is refused; the others go on, to a point.
      const fair = o.memoryBudgetBytes / Math.max(1, roomQueued.size);
      if (inRoom + bytes.length > fair) return false;
      if (queuedBytes + bytes.length > o.memoryBudgetBytes * 1.25) return false;
    }
    queuedBytes += bytes.length;
    roomQueued.set(to.room, inRoom + bytes.length);
    to.ws.send(bytes, (err) => {
      queuedBytes -= bytes.length;
      const left = (roomQueued.get(to.room) ?? 0) - bytes.length;
      if (left > 0) roomQueued.set(to.room, left);
      else roomQueued.delete(to.room);
      if (err) to.ws.terminate();
      if (drains.length) for (const ok of drains.splice(0)) ok();
    });
    return true;
  };
  /**
   * A joiner's catch-up from the room's stream (snapshot, then the frames after it, read a page
   * at a time), paced by what its socket has taken and counted in the process's queued bytes
   * like every delivery (it waits while they are over the budget), then the stream's length
   * (editors compact a long one).
   */
  const catchUp = async (bus: RoomBus | null, name: string, me: Member) => {
    if (!bus) return;
    try {
      for await (const f of bus.backlog(name)) {
        for (;;) {
          if (me.ws.readyState !== me.ws.OPEN) return;
          if (me.ws.bufferedAmount <= o.maxBufferedBytes / 4 && deliver(me, f)) break;
          await drained();
        }
      }
      deliver(me, logFrame(await bus.logLength(name)));
    } catch {
      o.reason('relay: catch-up from redis failed');
    }
  };
  return {
    deliver,
    catchUp,
    queuedBytes: () => queuedBytes,
    slowReaders: () => slowReaders,
  };
}

/** What a member's frames are handled with: the process's options, delivery, checks and stream. */
interface RelayContext {
  o: RelayOptions;
  bus: RoomBus | null;
  checks: WriterChecks;
  deliver(to: Member, bytes: Uint8Array): boolean;
  /** Whether `m` is spared `frame` (audience presence to a member that takes none), counted. */
  skips(m: Member, frame: Uint8Array): boolean;
  /** When each room's last snapshot was kept here. */
  lastSnapshot: Map<string, number>;
  counts: { uncheckedUpdates: number };
}

/**
 * One member's frames: each one rate-limited and checked, a sealed frame forwarded to the room's
 * other members (here and, through the bus, on other processes), a control frame handled
 * (`memberControl`); anything else drops the member.
 */
function memberFrames(c: RelayContext, name: string, room: Set<Member>, me: Member) {
  const { o, bus, checks } = c;
  const drop = (code: number, why: string) => dropMember(o, me, code, why);
  /** A sealed frame to the room's other members (here and on other processes). */
  function forward(bytes: Buffer, keep: boolean) {
    me.lastFrame = Date.now();
    for (const other of room) {
      if (other === me || c.skips(other, bytes)) continue;
      if (!c.deliver(other, bytes))
        return drop(1013, 'relay over its memory budget (this room’s or the relay’s)');
    }
    bus?.publish(name, bytes, keep);
  }
  return (data: RawData, isBinary: boolean) => {
    if (me.dropped) return;
    if (!me.frames.take()) return drop(1008, 'rate limit');
    if (!isBinary) return drop(1008, 'text frame');
    const bytes = data as Buffer;
    if (!me.bytes.take(bytes.length)) return drop(1008, 'byte rate limit');
    if (bytes[0] === CONTROL_VERSION_BYTE) return memberControl(c, name, me, bytes, forward);
    if (bytes.length > o.maxFrameBytes) return drop(1009, 'frame too large');
    if (bytes.length < FRAME_OVERHEAD || bytes[0] !== FRAME_VERSION)
      return drop(1008, 'not a sealed frame');
    let keep = false;
    if (bytes[1] === FRAME_KINDS.syncUpdate) {
      // A writer's room: its document frames come signed for the relay (control, below).
      const checkable = checks.namesWriter(name);
      if (checkable && me.level >= RELAY_LEVEL_SIGNED_UPDATES)
        return drop(1008, 'document frame not signed for the relay');
      // An older build's (or an older room's): the members check it. The stream keeps only
      // what the relay could check: a room whose name carries no writer keeps nothing in Redis
      // (anyone can name one; 24 sockets in such rooms filled Redis to 698 MiB in 50 s).
      keep = false;
      if (checkable) c.counts.uncheckedUpdates++;
    }
    forward(bytes, keep);
  };
}

/**
 * A member's control frame: a document frame signed for the relay, its audience filter, or a
 * snapshot to compact the stream.
 */
function memberControl(
  c: RelayContext,
  name: string,
  me: Member,
  bytes: Buffer,
  forward: (frame: Buffer, keep: boolean) => void,
) {
  const { o, bus, checks } = c;
  const drop = (code: number, why: string) => dropMember(o, me, code, why);
  if (bytes[1] === CONTROL_SIGNED_UPDATE) {
    const u = checks.update(name, bytes);
    return u.ok ? forward(u.frame, true) : drop(1008, u.why);
  }
  if (bytes[1] === CONTROL_AUDIENCE && bytes.length === 3) {
    me.takesAudience = bytes[2] !== 0;
    me.lastFrame = Date.now();
    return;
  }
  if (bytes[1] === CONTROL_SNAPSHOT) {
    // An older build's snapshot: anyone with the read key could have made it, so it is never
    // kept (in an older build's room, whose name carries no writer, nothing is kept in Redis).
    // A writer's room was made by a build that signs its snapshots: there it is nobody's
    // honest frame, and the stream keeps only what the writer signed.
    const frame = bytes.subarray(2);
    if (!isSealedUpdate(frame) || frame.length > o.maxFrameBytes)
      return drop(1008, 'not a sealed snapshot');
    if (checks.namesWriter(name)) return drop(1008, 'snapshot not signed by the writer');
    me.lastFrame = Date.now();
    return;
  }
  if (bytes[1] !== CONTROL_SIGNED_SNAPSHOT) return drop(1008, 'unknown control frame');
  // A writer's snapshot (writerChecks.ts): kept, and trimming the stream behind it.
  const snap = checks.snapshot(name, bytes);
  if (!snap.ok) return drop(1008, snap.why);
  me.lastFrame = Date.now();
  if (!bus) return;
  const frame = snap.frame;
  const at = c.lastSnapshot.get(name) ?? 0;
  // Past the rate, or from a clock far ahead, it is kept as an ordinary stream entry: no
  // member's state is dropped, and the stream is not trimmed by it.
  if (
    Date.now() - at < (o.snapshotEveryMs ?? 60_000) ||
    snap.t > Date.now() + SNAPSHOT_CLOCK_SKEW_MS
  )
    return bus.append(name, frame);
  c.lastSnapshot.set(name, Date.now());
  void bus
    .snapshot(name, frame, snap.t)
    .then((kept) => kept || o.reason('relay: an older snapshot ignored'))
    .catch(() => o.reason('relay: snapshot failed'));
}

export function createRelay(options: Partial<RelayOptions> = {}): Relay {
  const o = { ...DEFAULT_RELAY, ...options };
  const rooms = new Map<string, Set<Member>>();
  let connections = 0;
  const counts = { audienceSkipped: 0, uncheckedUpdates: 0 };
  const wss = new WebSocketServer({
    noServer: true,
    // A signed snapshot carries its time and signature beside one frame (a signed document
    // frame only its signature).
    maxPayload: o.maxFrameBytes + SIGNED_SNAPSHOT_HEAD,
    // What this relay understands, agreed in the handshake (relayControl.ts).
    handleProtocols: (asked) => chooseRelayProtocol(asked),
    perMessageDeflate: false,
  });

  const { deliver, catchUp, queuedBytes, slowReaders } = createDelivery(o);
  const skips = (m: Member, frame: Uint8Array) => {
    const skip = frame[1] === FRAME_KINDS.audience && !m.takesAudience;
    if (skip) counts.audienceSkipped++;
    return skip;
  };
  const bus = o.bus ?? null;
  const lastSnapshot = new Map<string, number>();
  const checks = createWriterChecks(o.maxFrameBytes);
  const context: RelayContext = { o, bus, checks, deliver, skips, lastSnapshot, counts };
  /** The room's member count (over every process sharing it) to its members here. */
  const tell = (name: string, room: Set<Member>) => {
    const msg = membersFrame(room.size + (bus?.othersCount(name) ?? 0));
    for (const m of room) deliver(m, msg);
  };
  const announce = (name: string, room: Set<Member>) => {
    bus?.announce(name, room.size);
    tell(name, room);
  };

  function onConnection(ws: WebSocket, name: string) {
    if (bus && !bus.ready()) {
      o.reason('relay: redis unreachable');
      return ws.close(1013, 'this relay cannot reach its Redis: try another relay');
    }
    let room = rooms.get(name);
    if (!room) {
      if (rooms.size >= o.maxRooms) return ws.close(1013, 'relay busy');
      rooms.set(name, (room = new Set()));
      const r = room;
      // Frames from the room's members on other processes, to every member here.
      void bus
        ?.subscribe(
          name,
          (frame) => {
            for (const m of r) if (!skips(m, frame) && !deliver(m, frame)) break;
          },
          () => tell(name, r),
        )
        .catch(() => o.reason('relay: redis subscribe failed'));
    }
    if (room.size >= o.maxConnectionsPerRoom) return ws.close(1013, 'room full');
    const me: Member = {
      ws,
      room: name,
      frames: createTokenBucket(o.messagesPerSecond, o.burst),
      bytes: createTokenBucket(o.bytesPerSecond, o.byteBurst),
      alive: true,
      lastFrame: Date.now(),
      dropped: false,
      takesAudience: true,
      level: relayLevelOf(ws.protocol),
    };
    room.add(me);
    connections++;
    const r = room;
    ws.on('error', () => undefined);
    ws.on('pong', () => (me.alive = true));
    ws.on('close', () => {
      connections--;
      r.delete(me);
      if (r.size === 0) {
        rooms.delete(name);
        lastSnapshot.delete(name);
        checks.forget(name);
        bus?.unsubscribe(name);
      } else announce(name, r);
    });
    ws.on('message', memberFrames(context, name, r, me));
    announce(name, r);
    void catchUp(bus, name, me);
  }

  const heartbeat = setInterval(() => {
    const now = Date.now();
    for (const room of rooms.values())
      for (const m of room) {
        if (!m.alive) {
          m.ws.terminate();
          continue;
        }
        if (now - m.lastFrame > o.idleMs) {
          dropMember(o, m, 1000, 'idle');
          continue;
        }
        m.alive = false;
        m.ws.ping();
      }
  }, o.heartbeatMs);
  heartbeat.unref();
  // Keepalive: the clients' watchdogs expect traffic; the member count is all it says.
  const keepalive = setInterval(() => {
    for (const [name, room] of rooms) {
      announce(name, room);
      // The stream's length, so a long-connected editor compacts a long one.
      void bus
        ?.logLength(name)
        .then((n) => {
          const f = logFrame(n);
          for (const m of room) deliver(m, f);
        })
        .catch(() => undefined);
    }
  }, o.keepaliveMs);
  keepalive.unref();

  return {
    handleUpgrade(req, socket, head) {
      const m = RELAY_PATH.exec(new URL(req.url ?? '/', 'http://x').pathname);
      if (!m) return void socket.destroy();
      wss.handleUpgrade(req, socket, head, (ws) => onConnection(ws, m[1]!));
    },
    stats: () => ({
      rooms: rooms.size,
      connections,
      queuedBytes: queuedBytes(),
      slowReaders: slowReaders(),
      audienceSkipped: counts.audienceSkipped,
      uncheckedUpdates: counts.uncheckedUpdates,
      ...(bus ? { redis: bus.stats() } : {}),
    }),
    close() {
      clearInterval(heartbeat);
      clearInterval(keepalive);
      for (const r of rooms.values()) for (const m of r) m.ws.terminate();
      wss.close();
    },
  };
}
