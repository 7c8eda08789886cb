/**
 * Relay rooms across processes, on Redis (`npm run signaling -- --redis redis://…`). Any number
 * of relay processes share rooms:
 *   - pub/sub carries each sealed frame to the processes that have members of its room (channel
 *     `atrium:relay:<room>`; each message is this process's 8-byte id, then the frame, so a
 *     process skips its own), and each process's member count (so every member sees the room's);
 *   - a capped Redis Stream per room (`atrium:log:<room>`, MAXLEN ~) keeps the document frames
 *     (kind syncUpdate: updates and sync replies) so that a late joiner, or a member whose relay
 *     process died, catches up without an online peer;
 *   - a writer's sealed snapshot (`atrium:snap:<room>`: the frame, the writer's time and the
 *     stream id it covers; the relay has checked its signature against the writer the room's name
 *     carries) lets the stream be trimmed behind it — compaction is done by an editor: the server
 *     cannot merge, it holds only ciphertext — and an older snapshot never replaces a newer one.
 * The server still never holds a key or parses Yjs. Keys expire a day after a room's last frame.
 * Redis restarted: ioredis reconnects (with backoff) and resubscribes; while Redis is away this
 * process refuses new joins (`ready()` is false) and keeps serving the members it has, among
 * themselves. What survives a Redis restart is what Redis's persistence keeps: with the default
 * RDB snapshots, frames since the last save are lost; with `appendonly yes` and `appendfsync
 * everysec`, at most a second of them (see the signaling CONTEXT).
 */
import { randomBytes } from 'node:crypto';
import { Redis } from 'ioredis';

export interface RoomBus {
  /** Whether Redis is reachable (new joins are refused while it is not). */
  ready(): boolean;
  /** This process has its first member of `room`: receive the room's frames from other processes. */
  subscribe(room: string, onFrame: (frame: Buffer) => void, onCount: () => void): Promise<void>;
  /** This process's last member of `room` left. */
  unsubscribe(room: string): void;
  /** A member's frame to the other processes; `log` keeps it in the room's stream. */
  publish(room: string, frame: Buffer, log: boolean): void;
  /** Keep `frame` in the room's stream without sending it to anyone (a snapshot past the rate). */
  append(room: string, frame: Buffer): void;
  /** This process's member count of `room`, for the others (on join, leave and keepalive). */
  announce(room: string, count: number): void;
  /** The room's member count over all processes (this one's counted by the caller). */
  othersCount(room: string): number;
  /**
   * What a joiner catches up from: the latest snapshot, then the stream's frames after it, read
   * from Redis a page at a time (a long stream is never held whole for one joiner).
   */
  backlog(room: string): AsyncIterable<Buffer>;
  /** The number of frames in the room's stream (after compaction: since the trim point). */
  logLength(room: string): Promise<number>;
  /**
   * Keep `frame`, a writer's snapshot made at `t` (ms), as the room's and trim the stream behind
   * it; false (nothing changed) when the room already holds a snapshot as new or newer (an old
   * one replayed). Atomic in Redis: processes racing to compact leave the newest.
   */
  snapshot(room: string, frame: Buffer, t: number): Promise<boolean>;
  stats(): { connected: boolean; subscribedRooms: number; published: number; received: number };
  close(): Promise<void>;
}

export interface RedisBusOptions {
  url: string;
  /** Stream cap per room (approximate, MAXLEN ~): past it the oldest frames go. */
  maxLogEntries: number;
  /** A room's keys expire this long after its last frame. */
  ttlSeconds: number;
  /** Another process's member count is forgotten after this long without a word from it. */
  countStaleMs: number;
  /** A snapshot trims only the stream's entries older than this (delivery lag to its member). */
  trimMarginMs: number;
}

export const DEFAULT_REDIS_BUS: Omit<RedisBusOptions, 'url'> = {
  maxLogEntries: 20_000,
  ttlSeconds: 24 * 3600,
  countStaleMs: 30_000,
  trimMarginMs: 30_000,
};

const FRAME = 1,
  COUNT = 2;
/** Pages of this many stream entries per read in a joiner's catch-up. */
const BACKLOG_PAGE = 256;
/**
 * KEYS: snapshot hash, stream. ARGV: frame, t (ms), trim id. Keeps the snapshot only if newer
 * than the one held, then trims the stream behind the trim id (an older one is ignored: it
 * would replace a newer snapshot whose trim point is already past it).
 */
const SNAPSHOT_SCRIPT = `
local held = tonumber(redis.call('HGET', KEYS[1], 't') or '-1')
if held >= tonumber(ARGV[2]) then return 0 end
redis.call('HSET', KEYS[1], 'f', ARGV[1], 'id', ARGV[3], 't', ARGV[2])
redis.call('XTRIM', KEYS[2], 'MINID', ARGV[3])
redis.call('EXPIRE', KEYS[1], ARGV[4])
return 1`;
const channel = (room: string) => `atrium:relay:${room}`;
const logKey = (room: string) => `atrium:log:${room}`;
const snapKey = (room: string) => `atrium:snap:${room}`;

export async function createRedisBus(
  options: Partial<RedisBusOptions> & { url: string },
): Promise<RoomBus> {
  const o = { ...DEFAULT_REDIS_BUS, ...options };
  const id = randomBytes(8);
  const retry = (times: number) => Math.min(50 * 2 ** times, 2000);
  const cmd = new Redis(o.url, {
    retryStrategy: retry,
    maxRetriesPerRequest: 2,
    lazyConnect: true,
  });
  const sub = new Redis(o.url, {
    retryStrategy: retry,
    maxRetriesPerRequest: 2,
    lazyConnect: true,
  });
  for (const r of [cmd, sub]) r.on('error', () => undefined); // reconnects; `ready()` says
  await Promise.all([cmd.connect(), sub.connect()]);
  const rooms = new Map<string, { onFrame: (f: Buffer) => void; onCount: () => void }>();
  const counts = new Map<string, Map<string, { n: number; at: number }>>();
  let published = 0,
    received = 0;

  sub.on('messageBuffer', (ch: Buffer, message: Buffer) => {
    const room = ch.toString('latin1').slice('atrium:relay:'.length);
    const r = rooms.get(room);
    if (!r || message.length < 9 || message.subarray(0, 8).equals(id)) return;
    const from = message.subarray(0, 8).toString('hex');
    if (message[8] === FRAME) {
      received++;
      r.onFrame(message.subarray(9));
    } else if (message[8] === COUNT && message.length >= 11) {
      const n = message.readUInt16LE(9);
      const m = counts.get(room) ?? new Map<string, { n: number; at: number }>();
      if (n === 0) m.delete(from);
      else m.set(from, { n, at: Date.now() });
      counts.set(room, m);
      r.onCount();
    }
  });
  const send = (room: string, type: number, body: Buffer) => {
    if (cmd.status !== 'ready') return;
    cmd.publish(channel(room), Buffer.concat([id, Buffer.of(type), body])).catch(() => undefined);
  };

  const append = (room: string, frame: Buffer) => {
    if (cmd.status !== 'ready') return;
    cmd
      .multi()
      .xadd(logKey(room), 'MAXLEN', '~', String(o.maxLogEntries), '*', 'f', frame)
      .expire(logKey(room), o.ttlSeconds)
      .expire(snapKey(room), o.ttlSeconds)
      .exec()
      .catch(() => undefined);
  };

  return {
    ready: () => cmd.status === 'ready' && sub.status === 'ready',
    async subscribe(room, onFrame, onCount) {
      rooms.set(room, { onFrame, onCount });
      await sub.subscribe(channel(room));
    },
    unsubscribe(room) {
      rooms.delete(room);
      counts.delete(room);
      send(room, COUNT, Buffer.from([0, 0]));
      sub.unsubscribe(channel(room)).catch(() => undefined);
    },
    publish(room, frame, log) {
      send(room, FRAME, frame);
      published++;
      if (log) append(room, frame);
    },
    append: (room, frame) => append(room, frame),
    announce(room, count) {
      const b = Buffer.alloc(2);
      b.writeUInt16LE(Math.min(count, 0xffff));
      send(room, COUNT, b);
    },
    othersCount(room) {
      const m = counts.get(room);
      if (!m) return 0;
      const now = Date.now();
      let n = 0;
      for (const [k, v] of m) {
        if (now - v.at > o.countStaleMs) m.delete(k);
        else n += v.n;
      }
      return n;
    },
    async *backlog(room) {
      const snap = await cmd.hgetallBuffer(snapKey(room));
      if (snap.f) yield snap.f;
      let from = snap.id ? snap.id.toString('latin1') : '-';
      for (;;) {
        const entries = await cmd.xrangeBuffer(logKey(room), from, '+', 'COUNT', BACKLOG_PAGE);
        for (const [, fields] of entries) if (fields[1]) yield fields[1];
        if (entries.length < BACKLOG_PAGE) return;
        from = `(${entries.at(-1)![0].toString('latin1')}`;
      }
    },
    async logLength(room) {
      // After compaction the stream starts at the snapshot's trim point: its length is the count.
      return cmd.xlen(logKey(room));
    },
    async snapshot(room, frame, t) {
      // A snapshot covers what its member had applied when it made it, which may lag the stream
      // by a delivery: only entries older than the margin before it are trimmed (and the backlog
      // replays from there, overlapping the snapshot — Yjs applies an update twice as once).
      // Its time is the writer's clock; a clock ahead of Redis's trims no further than now.
      const [sec] = await cmd.time();
      const at = Math.min(Math.floor(t), Number(sec) * 1000);
      const minId = `${Math.max(0, at - o.trimMarginMs)}-0`;
      const kept = await cmd.eval(
        SNAPSHOT_SCRIPT,
        2,
        snapKey(room),
        logKey(room),
        frame,
        String(Math.floor(t)),
        minId,
        String(o.ttlSeconds),
      );
      return kept === 1;
    },
    stats: () => ({
      connected: cmd.status === 'ready' && sub.status === 'ready',
      subscribedRooms: rooms.size,
      published,
      received,
    }),
    async close() {
      for (const room of rooms.keys()) send(room, COUNT, Buffer.from([0, 0]));
      rooms.clear();
      await Promise.allSettled([cmd.quit(), sub.quit()]);
      cmd.disconnect();
      sub.disconnect();
    },
  };
}
