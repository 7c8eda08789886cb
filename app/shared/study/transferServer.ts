/**
 * The serving side of the study transfer: answers `who` for the study this window has open and
 * sends the files asked for, in pieces, pacing each link by its buffered bytes (so the session's
 * own messages never queue behind much of a chunk) and, where the link has a byte rate (the
 * relay), under it. A requester gets a few files at once, a connection the study a few times over
 * at most (a flood of requests). Every message goes signed in this window's tag (transferKey.ts),
 * and a `get` is answered once: a replayed one (the relay shows every member the requester's
 * signed `get`) would start the file again under a request already in flight. Pure.
 */
import { MANIFEST_FILE } from './schema.ts';
import {
  PIECE_BYTES,
  type ServedStudy,
  type TransferLink,
  type TransferMessage,
  type TransferSpeaker,
} from './transferProtocol.ts';

/** A connection is served the study at most this many times over (a flood of requests). */
const SERVE_TIMES = 3;
/** Requests remembered as answered, per requester tag, and requester tags remembered. */
const SEEN_REQS = 4096;
const SEEN_TAGS = 256;
const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

export interface TransferServer {
  /** Answer a `who` for the study served. */
  who(link: TransferLink, m: Extract<TransferMessage, { op: 'who' }>): void;
  /** Send the file a `get` asks for (or say why not). */
  get(link: TransferLink, m: Extract<TransferMessage, { op: 'get' }>): Promise<void>;
  /** Bytes sent to peers so far. */
  servedBytes(): number;
  dispose(): void;
}

export function createTransferServer(o: {
  /** Signs and sends in this window's tag. */
  speaker: TransferSpeaker;
  links(): TransferLink[];
  served(): ServedStudy | null;
  serving(): boolean;
  /** Files in flight per requester the fetcher keeps; twice that is served at once. */
  perPeer: number;
  highWater: number;
  tamper?: (path: string, bytes: Uint8Array) => Uint8Array;
  onChange(): void;
}): TransferServer {
  const { speaker, perPeer, highWater } = o;
  let disposed = false;
  let servedBytes = 0;
  /** Per link: when the next piece may go (the relay's rate). */
  const pace = new Map<string, { nextAt: number }>();
  const active = new Map<string, number>(); // `${link}|${peer}` → files being sent
  /** Bytes sent per link: a peer may have the study about three times over, not endlessly. */
  const sentTo = new Map<string, number>();
  /**
   * Per requester tag, the requests answered: a tag's request numbers only grow, so those under
   * the oldest remembered one count as answered too.
   */
  const answered = new Map<string, { floor: number; seen: Set<number> }>();
  function firstTime(m: Extract<TransferMessage, { op: 'get' }>): boolean {
    let a = answered.get(m.from);
    if (!a) {
      a = { floor: -1, seen: new Set() };
      answered.set(m.from, a);
      if (answered.size > SEEN_TAGS) answered.delete(answered.keys().next().value!);
    }
    if (m.req <= a.floor || a.seen.has(m.req)) return false;
    a.seen.add(m.req);
    if (a.seen.size > SEEN_REQS) {
      const oldest = Math.min(...a.seen);
      a.seen.delete(oldest);
      a.floor = Math.max(a.floor, oldest);
    }
    return true;
  }
  async function serve(link: TransferLink, m: Extract<TransferMessage, { op: 'get' }>) {
    const s = o.served();
    if (!firstTime(m)) return;
    const nack = (why: string) =>
      void speaker.say(link, { op: 'nack', to: m.from, req: m.req, why });
    if (!s || s.identity.id !== m.study) return nack('does not have this study');
    if (!o.serving()) return nack('declines to serve');
    const path = m.file === -1 ? MANIFEST_FILE : s.files[m.file];
    if (path === undefined) return nack('no such file');
    const key = `${link.id}|${m.from}`;
    if ((active.get(key) ?? 0) >= perPeer * 2) return nack('busy');
    if ((sentTo.get(link.id) ?? 0) > SERVE_TIMES * s.identity.bytes)
      return nack('has served this connection the study several times over');
    active.set(key, (active.get(key) ?? 0) + 1);
    const p = pace.get(link.id) ?? { nextAt: 0 };
    pace.set(link.id, p);
    try {
      let bytes = await s.read(path);
      if (o.tamper) bytes = o.tamper(path, bytes);
      for (let offset = 0; offset < bytes.length || offset === 0; offset += PIECE_BYTES) {
        while (!disposed && link.buffered() > highWater) await sleep(4);
        const piece = bytes.subarray(offset, Math.min(bytes.length, offset + PIECE_BYTES));
        if (Number.isFinite(link.rate)) {
          const now = Date.now();
          p.nextAt = Math.max(p.nextAt, now) + (piece.length / link.rate) * 1000;
          // Up to half a second of burst, then at the link's rate.
          if (p.nextAt - now > 500) await sleep(p.nextAt - now - 500);
        }
        if (disposed || !o.links().some((l) => l.id === link.id)) return;
        await speaker.send(link, {
          op: 'piece',
          to: m.from,
          req: m.req,
          offset,
          total: bytes.length,
          bytes: piece,
        });
        servedBytes += piece.length;
        sentTo.set(link.id, (sentTo.get(link.id) ?? 0) + piece.length);
        if (bytes.length === 0) break;
      }
    } catch (e) {
      nack(`cannot read it (${(e as Error).message.slice(0, 80)})`);
    } finally {
      active.set(key, active.get(key)! - 1);
      o.onChange();
    }
  }
  return {
    who(link, m) {
      const s = o.served();
      if (s && s.identity.id === m.study)
        void speaker.say(link, {
          op: 'have',
          to: m.from,
          study: m.study,
          serving: o.serving(),
        });
    },
    get: serve,
    servedBytes: () => servedBytes,
    dispose() {
      disposed = true;
    },
  };
}
