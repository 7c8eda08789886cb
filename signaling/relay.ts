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
 * a memory budget for what the whole process has queued (the sender that would exceed it is
 * dropped). A frame that is not sealed closes that connection and nothing else.
 *
 * The relay speaks to its members only in control frames (version byte 0): the member count,
 * on every join and leave and as a keepalive. They are not sealed and carry nothing but that.
 */
import type { IncomingMessage } from 'node:http';
import type { Duplex } from 'node:stream';
import { WebSocketServer, type RawData, type WebSocket } from 'ws';
import { MAX_UPDATE_BYTES, RELAY_BYTES_PER_SECOND, ROOM_ID_CHARS } from '../app/shared/limits.ts';
import { createTokenBucket, type TokenBucket } from '../app/shared/tokenBucket.ts';
import { FRAME_OVERHEAD, FRAME_VERSION } from '../app/shared/trust/frames.ts';
import { FRAME_KINDS } from '../app/shared/trust/keys.ts';
import {
  CONTROL_SNAPSHOT,
  CONTROL_VERSION_BYTE,
  logFrame,
  membersFrame,
} from '../app/shared/trust/relayControl.ts';
import type { RoomBus } from './redisBus.ts';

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
  /** What the whole process may have queued for all receivers together. */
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
  frames: TokenBucket;
  bytes: TokenBucket;
  alive: boolean;
  lastFrame: number;
  dropped: boolean;
}

export interface Relay {
  handleUpgrade(req: IncomingMessage, socket: Duplex, head: Buffer): void;
  stats(): {
    rooms: number;
    connections: number;
    queuedBytes: number;
    slowReaders: number;
    redis?: ReturnType<RoomBus['stats']>;
  };
  close(): void;
}

export function createRelay(options: Partial<RelayOptions> = {}): Relay {
  const o = { ...DEFAULT_RELAY, ...options };
  const rooms = new Map<string, Set<Member>>();
  let connections = 0;
  let queuedBytes = 0;
  let slowReaders = 0;
  const wss = new WebSocketServer({
    noServer: true,
    maxPayload: o.maxFrameBytes,
    perMessageDeflate: false,
  });

  const drop = (m: Member, code: number, why: string) => {
    if (m.dropped) return;
    m.dropped = true;
    o.reason(`relay: ${why}`);
    m.ws.close(code, why);
    setTimeout(() => m.ws.terminate(), 1000).unref();
  };
  /** Queue bytes for one receiver, within its ceiling and the process's budget. */
  const deliver = (to: Member, bytes: Uint8Array): boolean => {
    if (to.ws.readyState !== to.ws.OPEN) return true;
    if (to.ws.bufferedAmount + bytes.length > o.maxBufferedBytes) {
      slowReaders++;
      o.reason('relay: slow reader');
      to.ws.terminate();
      return true;
    }
    if (queuedBytes + bytes.length > o.memoryBudgetBytes) return false;
    queuedBytes += bytes.length;
    to.ws.send(bytes, (err) => {
      queuedBytes -= bytes.length;
      if (err) to.ws.terminate();
    });
    return true;
  };
  const bus = o.bus ?? null;
  const lastSnapshot = new Map<string, number>();
  /** The room's member count (over every process sharing it) to its members here. */
  const tell = (name: string, room: Set<Member>) => {
    const msg = membersFrame(room.size + (bus?.othersCount(name) ?? 0));
    for (const m of room) deliver(m, msg);
  };
  const announce = (name: string, room: Set<Member>) => {
    bus?.announce(name, room.size);
    tell(name, room);
  };
  /**
   * A joiner's catch-up from the room's stream (snapshot, then the frames after it), paced by
   * what its socket has taken, then the stream's length (editors compact a long one).
   */
  const catchUp = async (name: string, me: Member) => {
    if (!bus) return;
    try {
      for (const f of await bus.backlog(name)) {
        if (me.ws.readyState !== me.ws.OPEN) return;
        if (me.ws.bufferedAmount > o.maxBufferedBytes / 4)
          await new Promise<void>((ok) => me.ws.send(f, () => ok()));
        else deliver(me, f);
      }
      deliver(me, logFrame(await bus.logLength(name)));
    } catch {
      o.reason('relay: catch-up from redis failed');
    }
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
            for (const m of r) if (!deliver(m, frame)) break;
          },
          () => tell(name, r),
        )
        .catch(() => o.reason('relay: redis subscribe failed'));
    }
    if (room.size >= o.maxConnectionsPerRoom) return ws.close(1013, 'room full');
    const me: Member = {
      ws,
      frames: createTokenBucket(o.messagesPerSecond, o.burst),
      bytes: createTokenBucket(o.bytesPerSecond, o.byteBurst),
      alive: true,
      lastFrame: Date.now(),
      dropped: false,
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
        bus?.unsubscribe(name);
      } else announce(name, r);
    });
    ws.on('message', (data: RawData, isBinary: boolean) => {
      if (me.dropped) return;
      if (!me.frames.take()) return drop(me, 1008, 'rate limit');
      if (!isBinary) return drop(me, 1008, 'text frame');
      const bytes = data as Buffer;
      if (!me.bytes.take(bytes.length)) return drop(me, 1008, 'byte rate limit');
      if (bytes[0] === CONTROL_VERSION_BYTE && bytes[1] === CONTROL_SNAPSHOT) {
        // A member's snapshot: a sealed document frame, kept to compact the stream (one per
        // room per snapshotEveryMs); the relay cannot read it, only check its shape.
        const frame = bytes.subarray(2);
        if (
          frame.length < FRAME_OVERHEAD ||
          frame[0] !== FRAME_VERSION ||
          frame[1] !== FRAME_KINDS.syncUpdate
        )
          return drop(me, 1008, 'not a sealed snapshot');
        me.lastFrame = Date.now();
        if (!bus) return;
        const at = lastSnapshot.get(name) ?? 0;
        // Past the rate it is kept as an ordinary stream entry: no member's state is dropped.
        if (Date.now() - at < (o.snapshotEveryMs ?? 60_000))
          return bus.append(name, Buffer.from(frame));
        lastSnapshot.set(name, Date.now());
        void bus.snapshot(name, Buffer.from(frame)).catch(() => o.reason('relay: snapshot failed'));
        return;
      }
      if (bytes.length < FRAME_OVERHEAD || bytes[0] !== FRAME_VERSION)
        return drop(me, 1008, 'not a sealed frame');
      me.lastFrame = Date.now();
      for (const other of r) {
        if (other === me) continue;
        if (!deliver(other, bytes)) return drop(me, 1013, 'relay over its memory budget');
      }
      bus?.publish(name, bytes, bytes[1] === FRAME_KINDS.syncUpdate);
    });
    announce(name, r);
    void catchUp(name, me);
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
          drop(m, 1000, 'idle');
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
      queuedBytes,
      slowReaders,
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
