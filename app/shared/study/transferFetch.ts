/**
 * The fetching side of the study transfer. Trust comes from the invite, not from the peers: the
 * manifest must hash to the invite's study id, and every chunk to the manifest's sha256, before
 * anything uses it. A peer that sends wrong bytes, stalls or claims the study and then does not
 * serve it is dropped for this transfer and counted, and its file is fetched from another peer.
 * Several files are in flight over several peers, in package order (phase 0 first) unless the
 * reader asks for a file sooner; a peer's direct link is preferred over the relay (which peer is
 * asked for which file, and when one is dropped, is transferRequests.ts's). Pure.
 */
import { MANIFEST_FILE, parseManifest, type Manifest } from './schema.ts';
import { sha256Hex } from './sha256.ts';
import {
  type FetchOptions,
  type StudyFetch,
  type TransferLink,
  type TransferMessage,
} from './transferProtocol.ts';
import {
  createTransferRequests,
  updateStatus,
  type Request,
  type RequestLimits,
} from './transferRequests.ts';

/** A promise's two ends, kept until the transfer settles it. */
type Settle<T> = { ok: (v: T) => void; fail: (e: Error) => void };
const mb = (bytes: number) => `${(bytes / 1e6).toFixed(1)} MB`;
const overBudget = (bytes: number, budget: number) =>
  `the study is ${mb(bytes)}, over this window’s ${mb(budget)} budget`;

/**
 * The fetched manifest (its hash already checked against the invite), or why it is refused: it
 * must parse, declare with itself the invite's bytes, and fit this window's budget.
 */
function checkManifest(bytes: Uint8Array, want: FetchOptions): { m: Manifest } | { why: string } {
  let m: Manifest;
  try {
    m = parseManifest(JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(bytes)));
  } catch (e) {
    return { why: `the session’s manifest does not parse (${(e as Error).message})` };
  }
  const total = m.chunks.reduce((n, c) => n + c.bytes, bytes.length);
  if (total !== want.want.bytes)
    return { why: `the manifest declares ${total} bytes, the invite ${want.want.bytes}` };
  if (total > want.budgetBytes) return { why: overBudget(total, want.budgetBytes) };
  return { m };
}

/** Verified files on their way to the reader: handed to those waiting, or held until read. */
function createDelivery() {
  const ready = new Map<string, Uint8Array>(); // verified, not yet read
  const waiters = new Map<string, Settle<Uint8Array>[]>();
  return {
    deliver(path: string, bytes: Uint8Array) {
      const ws = waiters.get(path);
      if (ws) {
        waiters.delete(path);
        for (const w of ws) w.ok(bytes);
      } else ready.set(path, bytes);
    },
    /** The file, once, if it arrived before it was read. */
    take(path: string): Uint8Array | undefined {
      const r = ready.get(path);
      if (r) ready.delete(path);
      return r;
    },
    wait(path: string): Promise<Uint8Array> {
      return new Promise<Uint8Array>((ok, fail) => {
        const ws = waiters.get(path) ?? [];
        ws.push({ ok, fail });
        waiters.set(path, ws);
      });
    },
    failAll(e: Error) {
      for (const ws of waiters.values()) for (const w of ws) w.fail(e);
      waiters.clear();
    },
  };
}

/**
 * Looking for the peers that have the study: `who` on every link (or only on links not asked
 * yet), and again every `everyMs` until the fetch is done or refused — while fetching too, now
 * and then, for more peers.
 */
function createAsking(
  o: Pick<RequestLimits, 'speaker' | 'links' | 'st'> & {
    everyMs: number;
    /** Requests in flight. */
    busy(): number;
  },
) {
  const asked = new Set<string>();
  let timer: ReturnType<typeof setInterval> | undefined;
  function ask(study: string, onlyNew = false) {
    for (const link of o.links()) {
      if (onlyNew && asked.has(link.id)) continue;
      asked.add(link.id);
      void o.speaker.say(link, { op: 'who', study });
    }
  }
  return {
    ask,
    start(study: string) {
      ask(study);
      timer = setInterval(() => {
        if (o.st.state === 'done' || o.st.state === 'refused') return clearInterval(timer);
        asked.clear();
        if (o.st.peers === 0 || o.busy() === 0) ask(study);
        // Looking for more peers while fetching, too.
        else if (Math.random() < 0.34) ask(study);
      }, o.everyMs);
    },
    stop() {
      clearInterval(timer);
    },
  };
}

export interface TransferFetcher {
  /** A `have`, `piece` or `nack` addressed to this window. */
  receive(link: TransferLink, m: Exclude<TransferMessage, { op: 'who' | 'get' }>): void;
  linksChanged(): void;
  fetch(f: FetchOptions): StudyFetch;
  dispose(): void;
}

/** The fetching side (see the header); it fills in its part of the exchange's status `st`. */
export function createTransferFetcher(
  o: RequestLimits & { askEveryMs: number; onChange(): void },
): TransferFetcher {
  const { askEveryMs, onChange, ...limits } = o;
  const { speaker, st } = limits;
  let disposed = false;
  let want: FetchOptions | null = null;
  let manifest: Manifest | null = null;
  let files: string[] = []; // index → path
  const delivery = createDelivery();
  const kept = new Set<string>(); // verified (and being stored)
  let keeping = 0; // stores in progress
  let manifestSettle: Settle<{ bytes: Uint8Array; manifest: Manifest }> | null = null;
  let doneSettle: Settle<void> | null = null;
  const requests = createTransferRequests({
    ...limits,
    target: () => (want && !disposed ? { study: want.want.id, manifest } : null),
    isKept: (path) => kept.has(path),
    complete: (r) => void complete(r),
    refresh,
  });
  const pump = () => requests.pump();
  const asking = createAsking({
    speaker,
    links: () => o.links(),
    st,
    everyMs: askEveryMs,
    busy: () => requests.size(),
  });

  function refresh() {
    updateStatus(st, requests.providers.values());
    onChange();
  }
  /** A request whose bytes have all arrived: checked against the invite or the manifest. */
  async function complete(r: Request) {
    const bytes = r.buf!;
    const digest = await sha256Hex(bytes);
    if (!want) return;
    if (r.file === -1) {
      if (digest !== want.want.id) {
        st.refusedFiles++;
        requests.drop(r.provider, 'sent a manifest that is not the invite’s study');
        requests.retry(-1);
        return pump();
      }
      return acceptManifest(bytes);
    }
    if (digest !== r.expected!.sha256) {
      st.refusedFiles++;
      requests.drop(r.provider, `sent bytes of ${r.path} that do not match the manifest`);
      requests.retry(r.file);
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
    delivery.deliver(path, bytes);
    keeping++;
    await want!.keep(path, bytes).catch((e: Error) => {
      st.error = `could not keep ${path}: ${e.message}`;
    });
    keeping--;
    // Done once every file is verified and stored (not when the last one to arrive is).
    if (st.filesDone === st.files && keeping === 0 && st.state !== 'done') {
      st.state = 'done';
      st.doneAt = Date.now();
      asking.stop();
      doneSettle?.ok();
    }
    refresh();
  }
  function acceptManifest(bytes: Uint8Array) {
    const checked = checkManifest(bytes, want!);
    if ('why' in checked) return refuse(checked.why);
    const { m } = checked;
    manifest = m;
    st.state = 'fetching';
    files = m.chunks.map((c) => c.file);
    st.files = files.length + 1;
    requests.setQueue(files.map((_, i) => i));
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
          requests.remove(i);
          await keepFile(path, k);
        }
      }
    })();
  }
  function refuse(why: string) {
    st.state = 'refused';
    st.error = why;
    asking.stop();
    const e = new Error(why);
    manifestSettle?.fail(e);
    doneSettle?.fail(e);
    delivery.failAll(e);
    requests.cancel();
    requests.setQueue([]);
    refresh();
  }

  function receive(link: TransferLink, m: Exclude<TransferMessage, { op: 'who' | 'get' }>) {
    if (!want) return;
    if (m.op === 'have') {
      if (m.study !== want.want.id) return;
      return requests.have(link, m);
    }
    if (m.op === 'piece') return requests.piece(link, m);
    if (m.op === 'nack') return requests.nack(link, m);
  }

  return {
    receive,
    linksChanged() {
      if (!want || (st.state !== 'looking' && st.state !== 'fetching')) return;
      asking.ask(want.want.id, true);
      requests.prune();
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
        requests.setQueue([-1]);
        asking.start(f.want.id);
        refresh();
      }
      return {
        manifest: manifestP,
        done,
        async read(path) {
          await manifestP;
          const r = delivery.take(path);
          if (r) return r;
          if (kept.has(path)) {
            const k = await f.kept(path);
            if (k) return k;
          }
          const i = files.indexOf(path);
          if (i < 0 && path !== MANIFEST_FILE) throw new Error(`${path} is not in the package`);
          if (i >= 0) requests.prioritize(i);
          const arrived = delivery.wait(path);
          pump();
          return arrived;
        },
      };
    },
    dispose() {
      disposed = true;
      asking.stop();
      requests.cancel();
    },
  };
}
