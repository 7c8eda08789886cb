/**
 * The study package travelling between the peers of a session (no server ever holds it). Each
 * message is one sealed frame of its own kind (trust/frames.ts) on the session's links — a
 * WebRTC data channel per direct peer, and the blind relay, which forwards ciphertext to every
 * member (messages carry the sender's and addressee's transfer tags inside the ciphertext).
 *
 *   who   (from, study)                       anyone who has this study?
 *   have  (from, to, study, serving)          I have it (and serve it, or decline to)
 *   get   (from, to, study, req, file)        send me file `file` (−1: the manifest; i: chunk i)
 *   piece (from, to, req, offset, total, b)   a piece of it, in order
 *   nack  (from, to, req, why)                I will not (declined, busy, not that file)
 *
 * Trust comes from the invite, not from the peers: the manifest must hash to the invite's study
 * id, and every chunk to the manifest's sha256, before anything uses it. A peer that sends wrong
 * bytes, stalls or claims a study it then does not serve is dropped for this transfer and
 * counted, and its file is fetched from another peer.
 *
 * The fetcher keeps several files in flight over several peers, in package order (phase 0
 * first) unless the reader asks for a file sooner; the server paces each link by its buffered
 * bytes (and the relay's byte rate), so the session's own messages never queue behind a chunk
 * for long. Pure (no DOM): the page, Node tests and the bench use the same code.
 */
import * as decoding from 'lib0/decoding';
import * as encoding from 'lib0/encoding';
import { toB64url, randomBytes } from '../trust/bytes.ts';
import { STUDY_MESSAGE } from '../trust/frames.ts';
import { STUDY_ID, type StudyIdentity } from './identity.ts';
import { MANIFEST_FILE, MAX_MANIFEST_BYTES, parseManifest, type Manifest } from './schema.ts';
import { sha256Hex } from './sha256.ts';

/** One way to the session's other peers. */
export interface TransferLink {
  /** Stable for the connection (`rtc:<peer>` or `relay`). */
  readonly id: string;
  /** Seal and hand over one message; resolves once the transport has it. */
  send(message: Uint8Array): Promise<void>;
  /** Bytes the transport has queued and not yet sent. */
  buffered(): number;
  /** Bytes per second this link may carry for the study (the relay's per-member rate), or Infinity. */
  readonly rate: number;
  /** The relay reaches every member: a message on it is seen by all, used by its addressee. */
  readonly broadcast: boolean;
}

/** What a peer serves: the package it has open. */
export interface ServedStudy {
  identity: StudyIdentity;
  /** File names by index: chunks in manifest order. */
  files: readonly string[];
  /** A file's stored bytes (the manifest, or a chunk's gzip, checked against the manifest). */
  read(path: string): Promise<Uint8Array>;
}

export const PIECE_BYTES = 60 * 1024;
/** A link is not given another piece while it has this much queued. */
export const HIGH_WATER_BYTES = 256 * 1024;
const MAX_TAG = 24;
/** A connection is served the study at most this many times over (a flood of requests). */
const SERVE_TIMES = 3;
const MAX_WHY = 200;
/** No package file is larger than this (a 2048³ chunk would not fit the GPU either). */
const MAX_FILE_BYTES = 1024 * 1024 * 1024;
const OP = { who: 0, have: 1, get: 2, piece: 3, nack: 4 } as const;

export type TransferMessage =
  | { op: 'who'; from: string; study: string }
  | { op: 'have'; from: string; to: string; study: string; serving: boolean }
  | { op: 'get'; from: string; to: string; study: string; req: number; file: number }
  | {
      op: 'piece';
      from: string;
      to: string;
      req: number;
      offset: number;
      total: number;
      bytes: Uint8Array;
    }
  | { op: 'nack'; from: string; to: string; req: number; why: string };

export function encodeTransfer(m: TransferMessage): Uint8Array {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, STUDY_MESSAGE);
  encoding.writeVarUint(e, OP[m.op]);
  encoding.writeVarString(e, m.from);
  if (m.op !== 'who') encoding.writeVarString(e, m.to);
  if (m.op === 'who' || m.op === 'have' || m.op === 'get') encoding.writeVarString(e, m.study);
  if (m.op === 'have') encoding.writeUint8(e, m.serving ? 1 : 0);
  if (m.op === 'get' || m.op === 'piece' || m.op === 'nack') encoding.writeVarUint(e, m.req);
  if (m.op === 'get') encoding.writeVarInt(e, m.file);
  if (m.op === 'piece') {
    encoding.writeVarUint(e, m.offset);
    encoding.writeVarUint(e, m.total);
    encoding.writeVarUint8Array(e, m.bytes);
  }
  if (m.op === 'nack') encoding.writeVarString(e, m.why);
  return encoding.toUint8Array(e);
}

/** Decode and check one message; throws with what is wrong (the caller counts and drops it). */
export function decodeTransfer(message: Uint8Array): TransferMessage {
  const d = decoding.createDecoder(message);
  if (decoding.readVarUint(d) !== STUDY_MESSAGE) throw new Error('not a study message');
  const op = decoding.readVarUint(d);
  const tag = () => {
    const t = decoding.readVarString(d);
    if (!t || t.length > MAX_TAG) throw new Error('bad transfer tag');
    return t;
  };
  const study = () => {
    const s = decoding.readVarString(d);
    if (!STUDY_ID.test(s)) throw new Error('bad study id');
    return s;
  };
  const from = tag();
  let m: TransferMessage;
  if (op === OP.who) m = { op: 'who', from, study: study() };
  else {
    const to = tag();
    if (op === OP.have)
      m = { op: 'have', from, to, study: study(), serving: decoding.readUint8(d) === 1 };
    else if (op === OP.get) {
      const s = study();
      const req = decoding.readVarUint(d);
      m = { op: 'get', from, to, study: s, req, file: decoding.readVarInt(d) };
    } else if (op === OP.piece) {
      const req = decoding.readVarUint(d);
      const offset = decoding.readVarUint(d);
      const total = decoding.readVarUint(d);
      const bytes = decoding.readVarUint8Array(d);
      if (total > MAX_FILE_BYTES || bytes.length > PIECE_BYTES || offset + bytes.length > total)
        throw new Error('piece out of range');
      m = { op: 'piece', from, to, req, offset, total, bytes };
    } else if (op === OP.nack) {
      const req = decoding.readVarUint(d);
      m = { op: 'nack', from, to, req, why: decoding.readVarString(d).slice(0, MAX_WHY) };
    } else throw new Error(`unknown study message ${op}`);
  }
  if (d.pos !== message.length) throw new Error('trailing bytes');
  return m;
}

export interface TransferStatus {
  state: 'idle' | 'looking' | 'fetching' | 'done' | 'refused';
  study: StudyIdentity | null;
  bytesDone: number;
  bytesTotal: number;
  filesDone: number;
  files: number;
  /** Peers serving this transfer now. */
  peers: number;
  /** Peers that have the study and decline to serve it. */
  declined: number;
  /** Peers dropped for this transfer, and why (wrong bytes, stalled, claimed it, …). */
  dropped: { peer: string; why: string }[];
  /** Files whose bytes did not match the manifest (refused, fetched again). */
  refusedFiles: number;
  /** Bytes served to peers by this window. */
  servedBytes: number;
  /** Study messages refused as malformed. */
  malformed: number;
  startedAt: number | null;
  firstFileAt: number | null;
  doneAt: number | null;
  bytesPerSecond: number;
  etaSeconds: number | null;
  error: string | null;
}

interface Provider {
  key: string;
  link: TransferLink;
  tag: string;
  serving: boolean;
  dropped: string | null;
  inflight: number;
}
interface Request {
  req: number;
  file: number;
  path: string;
  provider: Provider;
  expected: { bytes: number; sha256: string } | null;
  buf: Uint8Array | null;
  received: number;
  timer: ReturnType<typeof setTimeout> | undefined;
}

export interface ExchangeOptions {
  /** The session's links now (direct peers connected, the relay if open). */
  links(): TransferLink[];
  /** The study this window serves, or null. */
  served(): ServedStudy | null;
  /** This window serves its study (the user's setting). */
  serving(): boolean;
  /** A peer sends nothing for a file this long: dropped for the transfer. */
  stallMs?: number;
  /** A link is given no further piece while it has this much queued (HIGH_WATER_BYTES). */
  highWaterBytes?: number;
  /** Files in flight per peer and in all. */
  perPeer?: number;
  inflight?: number;
  /** How often `who` is asked while the transfer still looks for peers. */
  askEveryMs?: number;
  /** Tests: what this window serves is damaged (a hostile peer's wrong bytes). */
  tamper?: (path: string, bytes: Uint8Array) => Uint8Array;
  onChange?: () => void;
}

export interface FetchOptions {
  want: StudyIdentity;
  /** The most this window may store: a larger study is refused before anything is fetched. */
  budgetBytes: number;
  /** A file kept from an earlier (partial) fetch, or null. */
  kept(path: string): Promise<Uint8Array | null>;
  /** Keep a verified file (the local library). */
  keep(path: string, bytes: Uint8Array): Promise<void>;
}

export interface StudyFetch {
  /** The manifest, verified against the study id (rejects when refused). */
  manifest: Promise<{ bytes: Uint8Array; manifest: Manifest }>;
  /** A package file, verified; asked-for files jump the queue. */
  read(path: string): Promise<Uint8Array>;
  /** Every file verified and kept. */
  done: Promise<void>;
}

export interface StudyExchange {
  /** This window's transfer tag (random per window: not an identity). */
  readonly tag: string;
  /** A study message from a link (sealed frame opened). Never throws. */
  receive(link: TransferLink, message: Uint8Array): void;
  /** The links changed (a peer connected): ask the new ones at once. */
  linksChanged(): void;
  /** Fetch a study from the peers (one at a time). */
  fetch(opts: FetchOptions): StudyFetch;
  status(): TransferStatus;
  dispose(): void;
}

const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

export function createStudyExchange(o: ExchangeOptions): StudyExchange {
  const me = toB64url(randomBytes(9));
  const stallMs = o.stallMs ?? 10_000;
  const highWater = o.highWaterBytes ?? HIGH_WATER_BYTES;
  const perPeer = o.perPeer ?? 3;
  const maxInflight = o.inflight ?? 6;
  const st: TransferStatus = {
    state: 'idle',
    study: null,
    bytesDone: 0,
    bytesTotal: 0,
    filesDone: 0,
    files: 0,
    peers: 0,
    declined: 0,
    dropped: [],
    refusedFiles: 0,
    servedBytes: 0,
    malformed: 0,
    startedAt: null,
    firstFileAt: null,
    doneAt: null,
    bytesPerSecond: 0,
    etaSeconds: null,
    error: null,
  };
  let disposed = false;
  const changed = () => o.onChange?.();
  const send = (link: TransferLink, m: TransferMessage) =>
    link.send(encodeTransfer(m)).catch(() => undefined);

  // ---------------- serving ----------------
  /** Per link: when the next piece may go (the relay's rate), and the jobs it carries. */
  const pace = new Map<string, { nextAt: number; jobs: number }>();
  const active = new Map<string, number>(); // `${link}|${peer}` → files being sent
  /** Bytes sent per link: a peer may have the study about three times over, not endlessly. */
  const sentTo = new Map<string, number>();
  async function serve(link: TransferLink, m: Extract<TransferMessage, { op: 'get' }>) {
    const s = o.served();
    const nack = (why: string) =>
      void send(link, { op: 'nack', from: me, to: m.from, req: m.req, why });
    if (!s || s.identity.id !== m.study) return nack('does not have this study');
    if (!o.serving()) return nack('declines to serve');
    const path = m.file === -1 ? MANIFEST_FILE : s.files[m.file];
    if (path === undefined) return nack('no such file');
    const key = `${link.id}|${m.from}`;
    if ((active.get(key) ?? 0) >= perPeer * 2) return nack('busy');
    if ((sentTo.get(link.id) ?? 0) > SERVE_TIMES * s.identity.bytes)
      return nack('has served this connection the study several times over');
    active.set(key, (active.get(key) ?? 0) + 1);
    const p = pace.get(link.id) ?? { nextAt: 0, jobs: 0 };
    pace.set(link.id, p);
    p.jobs++;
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
        st.servedBytes += piece.length;
        sentTo.set(link.id, (sentTo.get(link.id) ?? 0) + piece.length);
        if (bytes.length === 0) break;
      }
    } catch (e) {
      nack(`cannot read it (${(e as Error).message.slice(0, 80)})`);
    } finally {
      active.set(key, active.get(key)! - 1);
      p.jobs--;
      changed();
    }
  }

  // ---------------- fetching ----------------
  let want: FetchOptions | null = null;
  let manifest: Manifest | null = null;
  let files: string[] = []; // index → path
  const providers = new Map<string, Provider>();
  const requests = new Map<number, Request>();
  let nextReq = 1;
  let queue: number[] = []; // file indices still to fetch, in order
  const ready = new Map<string, Uint8Array>(); // verified, not yet read
  const waiters = new Map<string, { ok: (b: Uint8Array) => void; fail: (e: Error) => void }[]>();
  const kept = new Set<string>(); // verified (and being stored)
  let keeping = 0; // stores in progress
  let manifestSettle: {
    ok: (v: { bytes: Uint8Array; manifest: Manifest }) => void;
    fail: (e: Error) => void;
  } | null = null;
  let doneSettle: { ok: () => void; fail: (e: Error) => void } | null = null;
  let askTimer: ReturnType<typeof setInterval> | undefined;
  const asked = new Set<string>();

  const usable = (p: Provider) => !p.dropped && p.serving;
  function refresh() {
    const ps = [...providers.values()];
    st.peers = new Set(ps.filter(usable).map((p) => p.tag)).size;
    st.declined = new Set(ps.filter((p) => !p.serving).map((p) => p.tag)).size;
    if (st.firstFileAt !== null && st.bytesDone > 0) {
      const s = (Date.now() - st.startedAt!) / 1000;
      st.bytesPerSecond = st.bytesDone / Math.max(s, 1e-3);
      st.etaSeconds =
        st.state === 'done' ? 0 : (st.bytesTotal - st.bytesDone) / Math.max(st.bytesPerSecond, 1);
    }
    changed();
  }
  function drop(p: Provider, why: string) {
    if (p.dropped) return;
    p.dropped = why;
    st.dropped.push({ peer: p.tag.slice(0, 6), why });
    if (st.dropped.length > 32) st.dropped.shift();
    for (const r of [...requests.values()]) if (r.provider === p) requeue(r);
    refresh();
  }
  function requeue(r: Request) {
    clearTimeout(r.timer);
    requests.delete(r.req);
    r.provider.inflight--;
    if (r.file === -1) queue.unshift(-1);
    else if (!kept.has(r.path) && !queue.includes(r.file)) queue.unshift(r.file);
  }
  function ask() {
    if (!want) return;
    for (const link of o.links()) {
      asked.add(link.id);
      void send(link, { op: 'who', from: me, study: want.want.id });
    }
  }
  function pickProvider(): Provider | null {
    const direct = new Set(
      [...providers.values()].filter((p) => usable(p) && !p.link.broadcast).map((p) => p.tag),
    );
    let best: Provider | null = null;
    for (const p of providers.values()) {
      if (!usable(p) || p.inflight >= perPeer) continue;
      if (p.link.broadcast && direct.has(p.tag)) continue; // the direct link to that peer is better
      if (!o.links().some((l) => l.id === p.link.id)) continue;
      if (
        !best ||
        p.inflight < best.inflight ||
        (p.inflight === best.inflight && p.link.rate > best.link.rate)
      )
        best = p;
    }
    return best;
  }
  function pump() {
    if (!want || disposed) return;
    while (requests.size < (manifest ? maxInflight : 1) && queue.length) {
      const provider = pickProvider();
      if (!provider) break;
      const file = queue.shift()!;
      const path = file === -1 ? MANIFEST_FILE : files[file]!;
      const entry = file === -1 ? null : manifest!.chunks[file]!;
      const r: Request = {
        req: nextReq++,
        file,
        path,
        provider,
        expected: entry ? { bytes: entry.bytes, sha256: entry.sha256 } : null,
        buf: null,
        received: 0,
        timer: undefined,
      };
      requests.set(r.req, r);
      provider.inflight++;
      arm(r);
      void send(provider.link, {
        op: 'get',
        from: me,
        to: provider.tag,
        study: want.want.id,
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
  function deliver(path: string, bytes: Uint8Array) {
    const ws = waiters.get(path);
    if (ws) {
      waiters.delete(path);
      for (const w of ws) w.ok(bytes);
    } else ready.set(path, bytes);
  }
  async function complete(r: Request) {
    requests.delete(r.req);
    clearTimeout(r.timer);
    r.provider.inflight--;
    const bytes = r.buf!;
    const digest = await sha256Hex(bytes);
    if (!want) return;
    if (r.file === -1) {
      if (digest !== want.want.id) {
        st.refusedFiles++;
        drop(r.provider, 'sent a manifest that is not the invite’s study');
        queue.unshift(-1);
        return pump();
      }
      return acceptManifest(bytes);
    }
    if (digest !== r.expected!.sha256) {
      st.refusedFiles++;
      drop(r.provider, `sent bytes of ${r.path} that do not match the manifest`);
      if (!queue.includes(r.file)) queue.unshift(r.file);
      return pump();
    }
    await keepFile(r.path, bytes);
    pump();
  }
  async function keepFile(path: string, bytes: Uint8Array) {
    if (kept.has(path)) return;
    kept.add(path);
    st.filesDone++;
    st.bytesDone += bytes.length;
    st.firstFileAt ??= Date.now();
    deliver(path, bytes);
    keeping++;
    await want!.keep(path, bytes).catch((e: Error) => {
      st.error = `could not keep ${path}: ${e.message}`;
    });
    keeping--;
    // Done once every file is verified and stored (not when the last one to arrive is).
    if (st.filesDone === st.files && keeping === 0 && st.state !== 'done') {
      st.state = 'done';
      st.doneAt = Date.now();
      clearInterval(askTimer);
      doneSettle?.ok();
    }
    refresh();
  }
  function acceptManifest(bytes: Uint8Array) {
    let m: Manifest;
    try {
      m = parseManifest(JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(bytes)));
    } catch (e) {
      return refuse(`the session’s manifest does not parse (${(e as Error).message})`);
    }
    const total = m.chunks.reduce((n, c) => n + c.bytes, bytes.length);
    if (total !== want!.want.bytes)
      return refuse(`the manifest declares ${total} bytes, the invite ${want!.want.bytes}`);
    if (total > want!.budgetBytes)
      return refuse(
        `the study is ${(total / 1e6).toFixed(1)} MB, over this window’s ${(want!.budgetBytes / 1e6).toFixed(1)} MB budget`,
      );
    manifest = m;
    st.state = 'fetching';
    files = m.chunks.map((c) => c.file);
    st.files = files.length + 1;
    queue = files.map((_, i) => i);
    manifestSettle?.ok({ bytes, manifest: m });
    void (async () => {
      await keepFile(MANIFEST_FILE, bytes);
      pump();
      // Files kept from an earlier, partial fetch are used as they are (checked again).
      for (let i = 0; i < files.length && !disposed; i++) {
        const path = files[i]!;
        if (kept.has(path)) continue;
        const k = await want!.kept(path).catch(() => null);
        if (k && (await sha256Hex(k)) === m.chunks[i]!.sha256) {
          queue = queue.filter((f) => f !== i);
          await keepFile(path, k);
        }
      }
    })();
  }
  function refuse(why: string) {
    st.state = 'refused';
    st.error = why;
    clearInterval(askTimer);
    const e = new Error(why);
    manifestSettle?.fail(e);
    doneSettle?.fail(e);
    for (const ws of waiters.values()) for (const w of ws) w.fail(e);
    waiters.clear();
    for (const r of requests.values()) clearTimeout(r.timer);
    requests.clear();
    queue = [];
    refresh();
  }
  function onPiece(link: TransferLink, m: Extract<TransferMessage, { op: 'piece' }>) {
    const r = requests.get(m.req);
    if (!r || r.provider.tag !== m.from || r.provider.link.id !== link.id) return;
    const limit = r.expected ? r.expected.bytes : MAX_MANIFEST_BYTES;
    if (m.total !== (r.expected?.bytes ?? m.total) || m.total > limit) {
      st.refusedFiles++;
      drop(r.provider, `sent ${r.path} with ${m.total} bytes, the manifest says ${limit}`);
      return pump();
    }
    if (m.offset !== r.received) {
      drop(r.provider, 'sent pieces out of order');
      return pump();
    }
    r.buf ??= new Uint8Array(m.total);
    r.buf.set(m.bytes, m.offset);
    r.received += m.bytes.length;
    arm(r);
    if (r.received === m.total) void complete(r);
  }

  function receive(link: TransferLink, message: Uint8Array) {
    let m: TransferMessage;
    try {
      m = decodeTransfer(message);
    } catch {
      st.malformed++;
      return changed();
    }
    if (m.from === me || (m.op !== 'who' && m.to !== me)) return;
    if (m.op === 'who') {
      const s = o.served();
      if (s && s.identity.id === m.study)
        void send(link, { op: 'have', from: me, to: m.from, study: m.study, serving: o.serving() });
      return;
    }
    if (m.op === 'get') return void serve(link, m);
    if (!want) return;
    if (m.op === 'have') {
      if (m.study !== want.want.id) return;
      const key = `${link.id}|${m.from}`;
      const p = providers.get(key);
      if (p) p.serving = m.serving;
      else
        providers.set(key, {
          key,
          link,
          tag: m.from,
          serving: m.serving,
          dropped: null,
          inflight: 0,
        });
      refresh();
      return pump();
    }
    if (m.op === 'piece') return onPiece(link, m);
    if (m.op === 'nack') {
      const r = requests.get(m.req);
      if (!r || r.provider.tag !== m.from) return;
      if (m.why === 'busy') {
        requeue(r);
        return void setTimeout(pump, 200);
      }
      drop(r.provider, `claimed the study, then: ${m.why}`);
      return pump();
    }
  }

  return {
    tag: me,
    receive(link, message) {
      try {
        receive(link, message);
      } catch {
        st.malformed++;
      }
    },
    linksChanged() {
      if (!want || (st.state !== 'looking' && st.state !== 'fetching')) return;
      for (const link of o.links())
        if (!asked.has(link.id)) {
          asked.add(link.id);
          void send(link, { op: 'who', from: me, study: want.want.id });
        }
      // A provider whose link closed has nothing in flight any more.
      for (const p of providers.values())
        if (!o.links().some((l) => l.id === p.link.id)) {
          providers.delete(p.key);
          for (const r of [...requests.values()]) if (r.provider === p) requeue(r);
        }
      refresh();
      pump();
    },
    fetch(f) {
      if (want) throw new Error('one study fetch per window');
      want = f;
      st.study = f.want;
      st.bytesTotal = f.want.bytes;
      st.startedAt = Date.now();
      const manifestP = new Promise<{ bytes: Uint8Array; manifest: Manifest }>((ok, fail) => {
        manifestSettle = { ok, fail };
      });
      const done = new Promise<void>((ok, fail) => {
        doneSettle = { ok, fail };
      });
      manifestP.catch(() => undefined);
      done.catch(() => undefined);
      if (f.want.bytes > f.budgetBytes) {
        refuse(
          `the study is ${(f.want.bytes / 1e6).toFixed(1)} MB, over this window’s ${(f.budgetBytes / 1e6).toFixed(1)} MB budget`,
        );
      } else {
        st.state = 'looking';
        queue = [-1];
        ask();
        askTimer = setInterval(() => {
          if (st.state === 'done' || st.state === 'refused') return clearInterval(askTimer);
          asked.clear();
          if (st.peers === 0 || requests.size === 0) ask();
          // Looking for more peers while fetching, too.
          else if (Math.random() < 0.34) ask();
        }, o.askEveryMs ?? 1000);
        refresh();
      }
      return {
        manifest: manifestP,
        done,
        async read(path) {
          await manifestP;
          const r = ready.get(path);
          if (r) {
            ready.delete(path);
            return r;
          }
          if (kept.has(path)) {
            const k = await f.kept(path);
            if (k) return k;
          }
          const i = files.indexOf(path);
          if (i < 0 && path !== MANIFEST_FILE) throw new Error(`${path} is not in the package`);
          if (i >= 0 && queue.includes(i)) queue = [i, ...queue.filter((x) => x !== i)];
          return new Promise<Uint8Array>((ok, fail) => {
            const ws = waiters.get(path) ?? [];
            ws.push({ ok, fail });
            waiters.set(path, ws);
            pump();
          });
        },
      };
    },
    status: () => ({ ...st, dropped: [...st.dropped] }),
    dispose() {
      disposed = true;
      clearInterval(askTimer);
      for (const r of requests.values()) clearTimeout(r.timer);
      requests.clear();
    },
  };
}
