/**
 * The study package travelling between the peers of a session (no server ever holds it): one
 * exchange per window, which serves the study it has open (transferServer.ts) and fetches the
 * invite's study from the others (transferFetch.ts), over the messages of transferProtocol.ts.
 * Trust comes from the invite: the manifest must hash to its study id and every chunk to the
 * manifest's sha256 before anything uses it. Who speaks comes from the window's transfer key
 * (transferKey.ts): a message is acted on only when it is signed by the key its `from` tag names,
 * so a provider is dropped only for what it signed itself; a forged message is counted and
 * ignored. Messages from one link are acted on in the order they came, verified or not. Pure (no
 * DOM): the page, Node tests and the bench use the same code.
 */
import { createTransferFetcher } from './transferFetch.ts';
import {
  createSpeaker,
  createTransferKey,
  createTransferVerifier,
  type TransferKey,
} from './transferKey.ts';
import {
  decodeTransfer,
  HIGH_WATER_BYTES,
  type ReceivedTransfer,
  type FetchOptions,
  type StudyFetch,
  type ServedStudy,
  type TransferLink,
  type TransferStatus,
} from './transferProtocol.ts';
import { createTransferServer } from './transferServer.ts';

export {
  decodeTransfer,
  encodeTransfer,
  type FetchOptions,
  type StudyFetch,
  type ServedStudy,
  type TransferLink,
  type TransferMessage,
  type TransferStatus,
  type UnsentTransfer,
} from './transferProtocol.ts';
export { createTransferKey, signTransfer, type TransferKey } from './transferKey.ts';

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
  /** This window's transfer key (its public key is its tag); a fresh one by default. */
  key?: Promise<TransferKey>;
  /** Tests: what this window serves is damaged (a hostile peer's wrong bytes). */
  tamper?: (path: string, bytes: Uint8Array) => Uint8Array;
  onChange?: () => void;
}

export interface StudyExchange {
  /** This window's transfer key: its tag is the public key (fresh per window: not an identity). */
  readonly key: Promise<TransferKey>;
  /** A study message from a link (sealed frame opened). Never throws. */
  receive(link: TransferLink, message: Uint8Array): void;
  /** The links changed (a peer connected): ask the new ones at once. */
  linksChanged(): void;
  /** Fetch a study from the peers (one at a time). */
  fetch(opts: FetchOptions): StudyFetch;
  status(): TransferStatus;
  dispose(): void;
}

export function createStudyExchange(o: ExchangeOptions): StudyExchange {
  const key = o.key ?? createTransferKey();
  const speaker = createSpeaker(key);
  const verifier = createTransferVerifier();
  const perPeer = o.perPeer ?? 3;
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
    forged: 0,
    startedAt: null,
    firstFileAt: null,
    doneAt: null,
    bytesPerSecond: 0,
    etaSeconds: null,
    error: null,
  };
  const changed = () => o.onChange?.();
  const server = createTransferServer({
    speaker,
    links: o.links,
    served: o.served,
    serving: o.serving,
    perPeer,
    highWater: o.highWaterBytes ?? HIGH_WATER_BYTES,
    tamper: o.tamper,
    onChange: changed,
  });
  const fetcher = createTransferFetcher({
    speaker,
    links: o.links,
    st,
    stallMs: o.stallMs ?? 10_000,
    perPeer,
    inflight: o.inflight ?? 6,
    askEveryMs: o.askEveryMs ?? 1000,
    onChange: changed,
  });

  let disposed = false;
  /** Per link, the messages being verified, acted on in the order they came. */
  const lines = new Map<string, Promise<void>>();
  function act(link: TransferLink, { m }: ReceivedTransfer) {
    if (m.op === 'who') return server.who(link, m);
    if (m.op === 'get') return void server.get(link, m);
    fetcher.receive(link, m);
  }
  function receive(link: TransferLink, message: Uint8Array) {
    let r: ReceivedTransfer;
    try {
      r = decodeTransfer(message);
    } catch {
      st.malformed++;
      return changed();
    }
    // Only the addressee verifies (on the relay every member sees every piece).
    const verdict = key
      .then(({ tag }) =>
        r.m.from === tag || (r.m.op !== 'who' && r.m.to !== tag) ? null : verifier.verify(r),
      )
      .catch(() => false);
    const line = (lines.get(link.id) ?? Promise.resolve())
      .then(async () => {
        const ok = await verdict;
        if (ok === null || disposed) return;
        if (!ok) {
          st.forged++;
          return changed();
        }
        act(link, r);
      })
      .catch(() => {
        st.malformed++;
      });
    lines.set(link.id, line);
    void line.then(() => {
      if (lines.get(link.id) === line) lines.delete(link.id);
    });
  }

  return {
    key,
    receive(link, message) {
      try {
        receive(link, message);
      } catch {
        st.malformed++;
      }
    },
    linksChanged: () => fetcher.linksChanged(),
    fetch: (f) => fetcher.fetch(f),
    status: () => ({ ...st, servedBytes: server.servedBytes(), dropped: [...st.dropped] }),
    dispose() {
      disposed = true;
      server.dispose();
      fetcher.dispose();
    },
  };
}
