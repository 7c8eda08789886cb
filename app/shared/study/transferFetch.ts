/**
 * The fetching side of the study transfer. Trust comes from the invite, not from the peers: the
 * manifest must hash to the invite's study id, and every chunk to the manifest's sha256, before
 * anything uses it. A peer that sends wrong bytes, stalls or claims the study and then does not
 * serve it is dropped for this transfer and counted, and its file is fetched from another peer.
 * Several files are in flight over several peers, in package order (phase 0 first) unless the
 * reader asks for a file sooner; a peer's direct link is preferred over the relay. Pure.
 */
import { MANIFEST_FILE, MAX_MANIFEST_BYTES, parseManifest, type Manifest } from './schema.ts';
import { sha256Hex } from './sha256.ts';
import {
  sendOn,
  type FetchOptions,
  type StudyFetch,
  type TransferLink,
  type TransferMessage,
  type TransferStatus,
} from './transferProtocol.ts';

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

/** A promise's two ends, kept until the transfer settles it. */
type Settle<T> = { ok: (v: T) => void; fail: (e: Error) => void };
const mb = (bytes: number) => `${(bytes / 1e6).toFixed(1)} MB`;
const overBudget = (bytes: number, budget: number) =>
  `the study is ${mb(bytes)}, over this window’s ${mb(budget)} budget`;

export interface TransferFetcher {
  /** A `have`, `piece` or `nack` addressed to this window. */
  receive(link: TransferLink, m: Exclude<TransferMessage, { op: 'who' | 'get' }>): void;
  linksChanged(): void;
  fetch(f: FetchOptions): StudyFetch;
  dispose(): void;
}

export function createTransferFetcher(o: {
  me: string;
  links(): TransferLink[];
  /** The exchange's status: this fills in the fetch's part of it. */
  st: TransferStatus;
  stallMs: number;
  perPeer: number;
  inflight: number;
  askEveryMs: number;
  onChange(): void;
}): TransferFetcher {
  const { me, st, stallMs, perPeer } = o;
  let disposed = false;
  let want: FetchOptions | null = null;
  let manifest: Manifest | null = null;
  let files: string[] = []; // index → path
  const providers = new Map<string, Provider>();
  const requests = new Map<number, Request>();
  let nextReq = 1;
  let queue: number[] = []; // file indices still to fetch, in order
  const ready = new Map<string, Uint8Array>(); // verified, not yet read
  const waiters = new Map<string, Settle<Uint8Array>[]>();
  const kept = new Set<string>(); // verified (and being stored)
  let keeping = 0; // stores in progress
  let manifestSettle: Settle<{ bytes: Uint8Array; manifest: Manifest }> | null = null;
  let doneSettle: Settle<void> | null = null;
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
    o.onChange();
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
  /** Ask every link (or only those not asked yet) who has the study. */
  function ask(onlyNew = false) {
    if (!want) return;
    for (const link of o.links()) {
      if (onlyNew && asked.has(link.id)) continue;
      asked.add(link.id);
      void sendOn(link, { op: 'who', from: me, study: want.want.id });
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
    while (requests.size < (manifest ? o.inflight : 1) && queue.length) {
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
      void sendOn(provider.link, {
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
    if (total > want!.budgetBytes) return refuse(overBudget(total, want!.budgetBytes));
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

  function receive(link: TransferLink, m: Exclude<TransferMessage, { op: 'who' | 'get' }>) {
    if (!want) return;
    if (m.op === 'have') {
      if (m.study !== want.want.id) return;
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
    receive,
    linksChanged() {
      if (!want || (st.state !== 'looking' && st.state !== 'fetching')) return;
      ask(true);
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
      if (f.want.bytes > f.budgetBytes) refuse(overBudget(f.want.bytes, f.budgetBytes));
      else {
        st.state = 'looking';
        queue = [-1];
        ask();
        askTimer = setInterval(() => {
          if (st.state === 'done' || st.state === 'refused') return clearInterval(askTimer);
          asked.clear();
          if (st.peers === 0 || requests.size === 0) ask();
          // Looking for more peers while fetching, too.
          else if (Math.random() < 0.34) ask();
        }, o.askEveryMs);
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
    dispose() {
      disposed = true;
      clearInterval(askTimer);
      for (const r of requests.values()) clearTimeout(r.timer);
      requests.clear();
    },
  };
}
