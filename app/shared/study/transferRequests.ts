/**
 * The study fetch's requests: which peer is asked for which file, and when. It keeps the peers
 * that have the study, the files still to fetch in order, and the requests in flight with their
 * stall timers; it assembles each file's pieces and drops a peer that stalls, sends pieces out
 * of order or of the wrong size, or refuses after claiming the study, putting its files back in
 * the queue. Whether the bytes are right is transferFetch.ts's to judge. What reaches it is signed
 * by the tag it claims (peerTransfer.ts): a piece or nack counts for a request only from the
 * provider asked, on the link it was asked on, and a piece seen already (a replay: the relay shows
 * every member every message) is ignored, not blamed. Pure.
 */
import { MANIFEST_FILE, MAX_MANIFEST_BYTES, type Manifest } from './schema.ts';
import {
  type TransferLink,
  type TransferMessage,
  type TransferSpeaker,
  type TransferStatus,
} from './transferProtocol.ts';

/** A peer, on one link, that says it has the study. */
export interface Provider {
  key: string;
  link: TransferLink;
  tag: string;
  serving: boolean;
  dropped: string | null;
  inflight: number;
}
/** One file asked of one provider (`file` −1: the manifest). */
export interface Request {
  req: number;
  file: number;
  path: string;
  provider: Provider;
  expected: { bytes: number; sha256: string } | null;
  buf: Uint8Array | null;
  received: number;
  timer: ReturnType<typeof setTimeout> | undefined;
}
type Piece = Extract<TransferMessage, { op: 'piece' }>;
type Nack = Extract<TransferMessage, { op: 'nack' }>;

const usable = (p: Provider) => !p.dropped && p.serving;

/** The status's peer counts, rate and ETA, from the providers and the bytes so far. */
export function updateStatus(st: TransferStatus, providers: Iterable<Provider>): void {
  const ps = [...providers];
  st.peers = new Set(ps.filter(usable).map((p) => p.tag)).size;
  st.declined = new Set(ps.filter((p) => !p.serving).map((p) => p.tag)).size;
  if (st.firstFileAt !== null && st.bytesDone > 0) {
    const s = (Date.now() - st.startedAt!) / 1000;
    st.bytesPerSecond = st.bytesDone / Math.max(s, 1e-3);
    st.etaSeconds =
      st.state === 'done' ? 0 : (st.bytesTotal - st.bytesDone) / Math.max(st.bytesPerSecond, 1);
  }
}

/**
 * The provider the next request goes to: the least loaded usable one under `perPeer` requests
 * whose link is still open, the faster link on a tie, never the relay to a peer whose direct
 * link serves.
 */
function pickProvider(
  providers: Map<string, Provider>,
  links: () => TransferLink[],
  perPeer: number,
): Provider | null {
  const direct = new Set(
    [...providers.values()].filter((p) => usable(p) && !p.link.broadcast).map((p) => p.tag),
  );
  let best: Provider | null = null;
  for (const p of providers.values()) {
    if (!usable(p) || p.inflight >= perPeer) continue;
    if (p.link.broadcast && direct.has(p.tag)) continue; // the direct link to that peer is better
    if (!links().some((l) => l.id === p.link.id)) continue;
    if (
      !best ||
      p.inflight < best.inflight ||
      (p.inflight === best.inflight && p.link.rate > best.link.rate)
    )
      best = p;
  }
  return best;
}

/** Why a piece is refused — `refused` when it also counts as a refused file — or null. */
function pieceProblem(r: Request, m: Piece): { why: string; refused: boolean } | null {
  const limit = r.expected ? r.expected.bytes : MAX_MANIFEST_BYTES;
  if (m.total !== (r.expected?.bytes ?? m.total) || m.total > limit)
    return {
      why: `sent ${r.path} with ${m.total} bytes, the manifest says ${limit}`,
      refused: true,
    };
  if (r.buf && m.total !== r.buf.length)
    return { why: `changed ${r.path}'s size mid-file`, refused: true };
  if (m.offset !== r.received) return { why: 'sent pieces out of order', refused: false };
  return null;
}

export interface TransferRequests {
  readonly providers: ReadonlyMap<string, Provider>;
  /** Requests in flight. */
  size(): number;
  /** A `have` for the study asked for. */
  have(link: TransferLink, m: Extract<TransferMessage, { op: 'have' }>): void;
  piece(link: TransferLink, m: Piece): void;
  nack(link: TransferLink, m: Nack): void;
  /** Forget the providers whose link closed, their requests back in the queue. */
  prune(): void;
  /** Send requests while there are files to fetch, room in flight and a provider free. */
  pump(): void;
  drop(p: Provider, why: string): void;
  /** The files to fetch, in order. */
  setQueue(files: number[]): void;
  /** Put a file back at the queue's head (the manifest always; a chunk unless queued). */
  retry(file: number): void;
  /** Fetch this file next, if it is queued. */
  prioritize(file: number): void;
  /** Take this file out of the queue (found kept already). */
  remove(file: number): void;
  /** Stop every request in flight (the queue stays). */
  cancel(): void;
}

/** Who asks, over which links, the status the requests fill in, and their limits. */
export interface RequestLimits {
  /** Signs and sends in this window's tag. */
  speaker: TransferSpeaker;
  links(): TransferLink[];
  st: TransferStatus;
  /** A peer sends nothing for a file this long: dropped for the transfer. */
  stallMs: number;
  /** Files in flight per peer and in all. */
  perPeer: number;
  inflight: number;
}

export function createTransferRequests(
  o: RequestLimits & {
    /** The study asked for and, once verified, its manifest; null when nothing is to be sent. */
    target(): { study: string; manifest: Manifest | null } | null;
    /** Whether a file is verified already (a dropped peer's request for it is not queued again). */
    isKept(path: string): boolean;
    /** A request whose bytes have all arrived, out of flight. */
    complete(r: Request): void;
    refresh(): void;
  },
): TransferRequests {
  const { speaker, st, stallMs, perPeer } = o;
  const providers = new Map<string, Provider>();
  const requests = new Map<number, Request>();
  let nextReq = 1;
  let queue: number[] = []; // file indices still to fetch, in order

  function drop(p: Provider, why: string) {
    if (p.dropped) return;
    p.dropped = why;
    st.dropped.push({ peer: p.tag.slice(0, 6), why });
    if (st.dropped.length > 32) st.dropped.shift();
    for (const r of [...requests.values()]) if (r.provider === p) requeue(r);
    o.refresh();
  }
  function requeue(r: Request) {
    clearTimeout(r.timer);
    requests.delete(r.req);
    r.provider.inflight--;
    if (r.file === -1) queue.unshift(-1);
    else if (!o.isKept(r.path) && !queue.includes(r.file)) queue.unshift(r.file);
  }
  function pump() {
    const t = o.target();
    if (!t) return;
    const { study, manifest } = t;
    while (requests.size < (manifest ? o.inflight : 1) && queue.length) {
      const provider = pickProvider(providers, () => o.links(), perPeer);
      if (!provider) break;
      const file = queue.shift()!;
      const entry = file === -1 ? null : manifest!.chunks[file]!;
      const r: Request = {
        req: nextReq++,
        file,
        path: entry ? entry.file : MANIFEST_FILE,
        provider,
        expected: entry ? { bytes: entry.bytes, sha256: entry.sha256 } : null,
        buf: null,
        received: 0,
        timer: undefined,
      };
      requests.set(r.req, r);
      provider.inflight++;
      arm(r);
      void speaker.say(provider.link, {
        op: 'get',
        to: provider.tag,
        study,
        req: r.req,
        file,
      });
    }
  }
  function arm(r: Request) {
    clearTimeout(r.timer);
    r.timer = setTimeout(() => {
      drop(r.provider, `stalled (nothing for ${Math.round(stallMs / 1000)} s)`);
      pump();
    }, stallMs);
  }
  function finish(r: Request) {
    requests.delete(r.req);
    clearTimeout(r.timer);
    r.provider.inflight--;
    o.complete(r);
  }

  return {
    providers,
    size: () => requests.size,
    have(link, m) {
      const key = `${link.id}|${m.from}`;
      const p: Provider = providers.get(key) ?? {
        key,
        link,
        tag: m.from,
        dropped: null,
        inflight: 0,
        serving: m.serving,
      };
      p.serving = m.serving;
      providers.set(key, p);
      o.refresh();
      pump();
    },
    piece(link, m) {
      const r = requests.get(m.req);
      if (!r || r.provider.tag !== m.from || r.provider.link.id !== link.id) return;
      // A copy of a piece taken already (a replay of the provider's own signed piece).
      if (m.offset + m.bytes.length <= r.received && m.bytes.length > 0) return;
      const problem = pieceProblem(r, m);
      if (problem) {
        if (problem.refused) st.refusedFiles++;
        drop(r.provider, problem.why);
        return pump();
      }
      r.buf ??= new Uint8Array(m.total);
      r.buf.set(m.bytes, m.offset);
      r.received += m.bytes.length;
      arm(r);
      if (r.received === m.total) finish(r);
    },
    nack(link, m) {
      const r = requests.get(m.req);
      if (!r || r.provider.tag !== m.from || r.provider.link.id !== link.id) return;
      if (m.why === 'busy') {
        requeue(r);
        return void setTimeout(pump, 200);
      }
      drop(r.provider, `claimed the study, then: ${m.why}`);
      pump();
    },
    prune() {
      // A provider whose link closed has nothing in flight any more.
      for (const p of providers.values())
        if (!o.links().some((l) => l.id === p.link.id)) {
          providers.delete(p.key);
          for (const r of [...requests.values()]) if (r.provider === p) requeue(r);
        }
    },
    pump,
    drop,
    setQueue(files) {
      queue = files;
    },
    retry(file) {
      if (file === -1 || !queue.includes(file)) queue.unshift(file);
    },
    prioritize(file) {
      if (queue.includes(file)) queue = [file, ...queue.filter((x) => x !== file)];
    },
    remove(file) {
      queue = queue.filter((f) => f !== file);
    },
    cancel() {
      for (const r of requests.values()) clearTimeout(r.timer);
      requests.clear();
    },
  };
}
