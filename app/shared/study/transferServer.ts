/**
 * The serving side of the study transfer: answers `who` for the study this window has open and
 * sends the files asked for, in pieces, pacing each link by its buffered bytes (so the session's
 * own messages never queue behind much of a chunk) and, where the link has a byte rate (the
 * relay), under it. A requester gets a few files at once, a connection the study a few times over
 * at most (a flood of requests). Pure.
 */
import { MANIFEST_FILE } from './schema.ts';
import {
  encodeTransfer,
  PIECE_BYTES,
  sendOn,
  type ServedStudy,
  type TransferLink,
  type TransferMessage,
} from './transferProtocol.ts';

/** A connection is served the study at most this many times over (a flood of requests). */
const SERVE_TIMES = 3;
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
  /** This window's transfer tag. */
  me: string;
  links(): TransferLink[];
  served(): ServedStudy | null;
  serving(): boolean;
  /** Files in flight per requester the fetcher keeps; twice that is served at once. */
  perPeer: number;
  highWater: number;
  tamper?: (path: string, bytes: Uint8Array) => Uint8Array;
  onChange(): void;
}): TransferServer {
  const { me, perPeer, highWater } = o;
  let disposed = false;
  let servedBytes = 0;
  /** Per link: when the next piece may go (the relay's rate). */
  const pace = new Map<string, { nextAt: number }>();
  const active = new Map<string, number>(); // `${link}|${peer}` → files being sent
  /** Bytes sent per link: a peer may have the study about three times over, not endlessly. */
  const sentTo = new Map<string, number>();
  async function serve(link: TransferLink, m: Extract<TransferMessage, { op: 'get' }>) {
    const s = o.served();
    const nack = (why: string) =>
      void sendOn(link, { op: 'nack', from: me, to: m.from, req: m.req, why });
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
        await link.send(
          encodeTransfer({
            op: 'piece',
            from: me,
            to: m.from,
            req: m.req,
            offset,
            total: bytes.length,
            bytes: piece,
          }),
        );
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
        void sendOn(link, {
          op: 'have',
          from: me,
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
