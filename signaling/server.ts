/**
 * Signaling server (and, on the same port at /relay/<relay room>, the blind relay) speaking
 * y-webrtc's protocol (subscribe, unsubscribe, publish, ping) with no trust in clients: frame
 * size cap, a token bucket per connection, a cap on topics per connection; caps on connections
 * for the whole process (signaling and relay sockets together) and per remote address, on raw
 * TCP sockets per address (half-open requests count), header and request timeouts (slowloris),
 * an optional Origin allow-list, heartbeats, a health endpoint. A frame that does not parse
 * closes that connection and nothing else. Logs carry counts and close reasons only — never a
 * topic (a room id) or message content. The signaling messages themselves are encrypted by
 * y-webrtc with the invite's read key; the server routes them by topic and sees nothing else.
 */
import { createTokenBucket, type TokenBucket } from '../app/shared/tokenBucket.ts';
import { createServer, type IncomingMessage, type ServerResponse } from 'node:http';
import type { Duplex } from 'node:stream';
import { WebSocketServer, type RawData, type WebSocket } from 'ws';
import { createRelay, type Relay, type RelayOptions } from './relay.ts';
import { createRedisBus, type RedisBusOptions, type RoomBus } from './redisBus.ts';

/** A Redis URL for a log line: its password never printed. */
const redactUrl = (u: string) => u.replace(/\/\/[^@/]*@/, '//***@');

export interface SignalingOptions {
  host: string;
  port: number;
  maxMessageBytes: number;
  maxTopicsPerConnection: number;
  maxTopicLength: number;
  /** Sustained messages per second per connection, and the burst above it. */
  messagesPerSecond: number;
  burst: number;
  /** Signaling and relay sockets together. */
  maxConnections: number;
  /** WebSocket connections from one remote address. */
  maxConnectionsPerAddress: number;
  /** Raw TCP sockets from one address (a half-open request holds one too). */
  maxSocketsPerAddress: number;
  /** Time allowed for a request's headers, and for the whole request (slowloris). */
  headersTimeoutMs: number;
  /** Origins allowed to open a socket (the page's own); empty: any, non-browser clients too. */
  allowedOrigins: string[];
  heartbeatMs: number;
  log: (line: string) => void;
  relay?: Partial<RelayOptions>;
  /** Share relay rooms with other processes through this Redis (redisBus.ts); none: in-memory. */
  redis?: string;
  redisBus?: Partial<Omit<RedisBusOptions, 'url'>>;
}

export const DEFAULT_SIGNALING: SignalingOptions = {
  host: '127.0.0.1',
  port: 4444,
  maxMessageBytes: 64 * 1024,
  maxTopicsPerConnection: 32,
  maxTopicLength: 128,
  messagesPerSecond: 100,
  burst: 200,
  maxConnections: 2000,
  maxConnectionsPerAddress: 128,
  maxSocketsPerAddress: 256,
  headersTimeoutMs: 5_000,
  allowedOrigins: [],
  heartbeatMs: 30_000,
  log: (line) => process.stderr.write(`${line}\n`),
};

export interface SignalingServer {
  url: string;
  port: number;
  stats(): {
    connections: number;
    topics: number;
    closedForAbuse: number;
    messages: number;
    relay: ReturnType<Relay['stats']>;
    refused: Record<string, number>;
  };
  close(): Promise<void>;
}

interface Conn {
  ws: WebSocket;
  topics: Set<string>;
  bucket: TokenBucket;
  alive: boolean;
}

/** Close codes (RFC 6455 §7.4.1): 1008 policy violation, 1009 too big. */
const POLICY = 1008;

export async function startSignalingServer(
  options: Partial<SignalingOptions> = {},
): Promise<SignalingServer> {
  const o: SignalingOptions = { ...DEFAULT_SIGNALING, ...options };
  const topics = new Map<string, Set<Conn>>();
  const conns = new Set<Conn>();
  let closedForAbuse = 0;
  let messages = 0;

  const http = createServer(
    {
      headersTimeout: o.headersTimeoutMs,
      requestTimeout: o.headersTimeoutMs * 2,
      connectionsCheckingInterval: Math.min(1000, o.headersTimeoutMs),
    },
    (req: IncomingMessage, res: ServerResponse) => {
      if (req.method === 'GET' && req.url === '/health') {
        const body = JSON.stringify({
          ok: true,
          connections: conns.size,
          topics: topics.size,
          relay: relay.stats(),
          rssBytes: process.memoryUsage().rss,
        });
        res
          .writeHead(200, { 'content-type': 'application/json', 'cache-control': 'no-store' })
          .end(body);
        return;
      }
      res.writeHead(404).end();
    },
  );
  // Raw sockets per address: a client that opens many and never finishes a request (slowloris)
  // is refused past its share, and what it holds is closed by the header timeout.
  const sockets = new Map<string, number>();
  http.on('connection', (sock) => {
    const addr = sock.remoteAddress ?? '?';
    const n = (sockets.get(addr) ?? 0) + 1;
    if (n > o.maxSocketsPerAddress) {
      count('too many sockets from one address');
      return void sock.destroy();
    }
    sockets.set(addr, n);
    // Node's own header timeout is checked lazily; a socket that has not sent a whole request
    // within the limit is closed here, deterministically.
    const timer = setTimeout(() => {
      if (!answered.has(sock)) {
        count('request headers too slow');
        sock.destroy();
      }
    }, o.headersTimeoutMs);
    timer.unref();
    sock.once('close', () => {
      clearTimeout(timer);
      const left = (sockets.get(addr) ?? 1) - 1;
      if (left <= 0) sockets.delete(addr);
      else sockets.set(addr, left);
    });
  });
  const answered = new WeakSet<object>();
  http.on('request', (req: IncomingMessage) => answered.add(req.socket));
  const refused: Record<string, number> = {};
  const count = (why: string) => (refused[why] = (refused[why] ?? 0) + 1);
  /** WebSocket connections per remote address, signaling and relay together. */
  const perAddress = new Map<string, number>();
  const refuse = (socket: Duplex, status: string, why: string) => {
    count(why);
    pendingReasons.set(why, (pendingReasons.get(why) ?? 0) + 1);
    socket.end(`HTTP/1.1 ${status}\r\nConnection: close\r\nContent-Length: 0\r\n\r\n`);
    setTimeout(() => socket.destroy(), 1000).unref();
  };
  const wss = new WebSocketServer({
    noServer: true,
    maxPayload: o.maxMessageBytes,
    perMessageDeflate: false,
  });
  let bus: RoomBus | null = null;
  if (o.redis) {
    try {
      bus = await createRedisBus({ ...o.redisBus, url: o.redis });
    } catch (e) {
      throw new Error(`cannot reach Redis at ${redactUrl(o.redis)} (${(e as Error).message})`);
    }
  }
  const relay = createRelay({
    ...o.relay,
    bus,
    reason: (why) => pendingReasons.set(why, (pendingReasons.get(why) ?? 0) + 1),
  });
  // One port: /relay/<room> is the blind relay, anything else is signaling.
  http.on('upgrade', (req, socket, head) => {
    answered.add(socket);
    socket.on('error', () => undefined);
    const origin = req.headers.origin;
    if (o.allowedOrigins.length && !(origin && o.allowedOrigins.includes(origin)))
      return refuse(socket, '403 Forbidden', 'origin not allowed');
    if (conns.size + relay.stats().connections >= o.maxConnections)
      return refuse(socket, '503 Service Unavailable', 'server busy');
    const addr = req.socket.remoteAddress ?? '?';
    const mine = perAddress.get(addr) ?? 0;
    if (mine >= o.maxConnectionsPerAddress)
      return refuse(socket, '503 Service Unavailable', 'too many connections from one address');
    perAddress.set(addr, mine + 1);
    socket.once('close', () => {
      const left = (perAddress.get(addr) ?? 1) - 1;
      if (left <= 0) perAddress.delete(addr);
      else perAddress.set(addr, left);
    });
    const path = new URL(req.url ?? '/', 'http://x').pathname;
    if (path.startsWith('/relay/')) return relay.handleUpgrade(req, socket, head);
    // /size/<topic>: how many signaling connections are subscribed to a room (a newcomer past
    // the direct-peer cap joins through the relay only). One number, then the socket closes.
    const size = /^\/size\/([A-Za-z0-9_-]{1,128})$/.exec(path);
    if (size)
      return wss.handleUpgrade(req, socket, head, (ws) => {
        ws.send(JSON.stringify({ type: 'size', subscribers: topics.get(size[1]!)?.size ?? 0 }));
        ws.close(1000);
      });
    wss.handleUpgrade(req, socket, head, (ws) => wss.emit('connection', ws, req));
  });

  // Abuse is logged as counts at most once a second: a flood must not become a log flood.
  const pendingReasons = new Map<string, number>();
  const flushLog = setInterval(() => {
    if (pendingReasons.size === 0) return;
    o.log(
      `signaling: closed connections: ${[...pendingReasons].map(([r, n]) => `${n} × ${r}`).join(', ')}`,
    );
    pendingReasons.clear();
  }, 1000);
  flushLog.unref();
  const drop = (c: Conn, code: number, reason: string) => {
    closedForAbuse++;
    pendingReasons.set(reason, (pendingReasons.get(reason) ?? 0) + 1);
    c.ws.close(code, reason);
    setTimeout(() => c.ws.terminate(), 1000).unref();
  };
  const leave = (c: Conn, topic: string) => {
    const set = topics.get(topic);
    if (!set) return;
    set.delete(c);
    if (set.size === 0) topics.delete(topic);
  };
  const validTopic = (t: unknown): t is string =>
    typeof t === 'string' && t.length > 0 && t.length <= o.maxTopicLength;

  wss.on('connection', (ws) => {
    const c: Conn = {
      ws,
      topics: new Set(),
      bucket: createTokenBucket(o.messagesPerSecond, o.burst),
      alive: true,
    };
    conns.add(c);
    ws.on('pong', () => (c.alive = true));
    ws.on('error', () => undefined); // a broken socket is closed below; never crash the server
    ws.on('close', () => {
      for (const t of c.topics) leave(c, t);
      conns.delete(c);
    });
    ws.on('message', (data: RawData, isBinary: boolean) => {
      // Token bucket: sustained rate plus a burst.
      if (!c.bucket.take()) return drop(c, POLICY, 'rate limit');
      messages++;
      if (isBinary) return drop(c, POLICY, 'binary frame');
      let msg: unknown;
      try {
        msg = JSON.parse(data.toString());
      } catch {
        return drop(c, POLICY, 'unparsable frame');
      }
      if (typeof msg !== 'object' || msg === null || Array.isArray(msg))
        return drop(c, POLICY, 'not an object');
      const m = msg as Record<string, unknown>;
      switch (m.type) {
        case 'subscribe': {
          if (!Array.isArray(m.topics) || !m.topics.every(validTopic))
            return drop(c, POLICY, 'bad topics');
          for (const t of m.topics as string[]) {
            if (c.topics.has(t)) continue;
            if (c.topics.size >= o.maxTopicsPerConnection)
              return drop(c, POLICY, 'too many topics');
            c.topics.add(t);
            let set = topics.get(t);
            if (!set) topics.set(t, (set = new Set()));
            set.add(c);
          }
          return;
        }
        case 'unsubscribe': {
          if (!Array.isArray(m.topics) || !m.topics.every(validTopic))
            return drop(c, POLICY, 'bad topics');
          for (const t of m.topics as string[]) {
            c.topics.delete(t);
            leave(c, t);
          }
          return;
        }
        case 'publish': {
          if (!validTopic(m.topic)) return drop(c, POLICY, 'bad topic');
          if (!c.topics.has(m.topic)) return; // only members of a room may speak in it
          const receivers = topics.get(m.topic);
          if (!receivers) return;
          const out = JSON.stringify({ ...m, clients: receivers.size });
          for (const r of receivers) if (r.ws.readyState === r.ws.OPEN) r.ws.send(out);
          return;
        }
        case 'ping':
          ws.send(JSON.stringify({ type: 'pong' }));
          return;
        default:
          return drop(c, POLICY, 'unknown message type');
      }
    });
  });

  const heartbeat = setInterval(() => {
    for (const c of conns) {
      if (!c.alive) {
        c.ws.terminate();
        continue;
      }
      c.alive = false;
      c.ws.ping();
    }
  }, o.heartbeatMs);
  heartbeat.unref();

  await new Promise<void>((ok, fail) => {
    http.once('error', fail);
    http.listen(o.port, o.host, () => ok());
  });
  const addr = http.address();
  const port = typeof addr === 'object' && addr ? addr.port : o.port;
  o.log(`signaling: listening on ws://${o.host}:${port}`);
  return {
    url: `ws://${o.host}:${port}`,
    port,
    stats: () => ({
      connections: conns.size,
      topics: topics.size,
      closedForAbuse,
      messages,
      relay: relay.stats(),
      refused: { ...refused },
    }),
    close: () =>
      new Promise((ok) => {
        clearInterval(heartbeat);
        clearInterval(flushLog);
        for (const c of conns) c.ws.terminate();
        relay.close();
        void bus?.close();
        wss.close(() => http.close(() => ok()));
      }),
  };
}
