/**
 * The study travelling with the session (app/shared/study/peerTransfer.ts over the session's
 * sealed links): this window serves the study it has open — unless its user declines — and
 * fetches the invite's study from the peers when it does not have it, keeping every verified
 * file in the local library (studyLibrary.ts) as it arrives.
 */
import {
  createStudyExchange,
  type StudyExchange,
  type TransferStatus,
} from '../../shared/study/peerTransfer.ts';
import type { StudyIdentity } from '../../shared/study/identity.ts';
import { TooLargeError, type StudySource } from '../../shared/study/io.ts';
import { openStudy, type Study } from '../../shared/study/reader.ts';
import { MANIFEST_FILE } from '../../shared/study/schema.ts';
import { keepFile, keptFile, markKept } from '../study/studyLibrary.ts';
import { safeStorage } from '../dom/dom.ts';
import type { Session } from './session.ts';

const SERVE_KEY = 'atrium.serveStudy';

export interface StudyShare {
  /** Serve this study (the one the window has open). */
  serve(study: Study): void;
  serving(): boolean;
  setServing(on: boolean): void;
  /**
   * Fetch `want` from the session's peers. Resolves with the study as soon as its manifest is
   * verified; its chunks arrive (verified, kept) while the page loads them, phase 0 first.
   */
  fetch(want: StudyIdentity, budgetBytes: number): Promise<Study>;
  /** `kept`: the fetched study is complete in the local library. */
  status(): TransferStatus & { serving: boolean; kept: boolean };
  on(fn: () => void): () => void;
  /** Tests only (`?probe=1`): serve damaged chunk bytes, as a hostile peer would. */
  tamper(on: boolean): void;
  dispose(): void;
}

export function createStudyShare(
  session: Session,
  opts: { highWaterBytes?: number } = {},
): StudyShare {
  let served: Study | null = null;
  let serving = safeStorage()?.getItem(SERVE_KEY) !== '0';
  let tampering = false;
  let kept = false;
  const listeners = new Set<() => void>();
  let pending = false;
  // Progress arrives per piece: the panel hears of it at most every 100 ms.
  const emit = () => {
    if (pending) return;
    pending = true;
    setTimeout(() => {
      pending = false;
      listeners.forEach((f) => f());
    }, 100);
  };
  const exchange: StudyExchange = createStudyExchange({
    links: () => session.studyLinks(),
    served: () =>
      served && {
        identity: served.identity,
        files: served.manifest.chunks.map((c) => c.file),
        read: (path) => served!.readFile(path),
      },
    serving: () => serving,
    tamper: (path, bytes) => {
      if (!tampering || path === MANIFEST_FILE) return bytes;
      const bad = bytes.slice();
      bad[bad.length >> 1]! ^= 0xff;
      return bad;
    },
    onChange: emit,
    highWaterBytes: opts.highWaterBytes,
  });
  session.setStudyPort({ receive: exchange.receive, changed: exchange.linksChanged });

  return {
    serve(study) {
      served = study;
    },
    serving: () => serving,
    setServing(on) {
      serving = on;
      safeStorage()?.setItem(SERVE_KEY, on ? '1' : '0');
      emit();
    },
    async fetch(want, budgetBytes) {
      const f = exchange.fetch({
        want,
        budgetBytes,
        kept: (path) => keptFile(want.id, path),
        keep: async (path, bytes) => void (await keepFile(want.id, path, bytes)),
      });
      await f.manifest;
      await markKept(want, false);
      void f.done
        .then(() => markKept(want, true))
        .then(() => {
          kept = true;
          emit();
        })
        .catch(() => undefined);
      const source: StudySource = {
        location: 'the session’s peers',
        async read(path, maxBytes) {
          const bytes = await f.read(path);
          if (bytes.length > maxBytes) throw new TooLargeError(`${bytes.length} bytes`);
          return bytes;
        },
      };
      return openStudy(source);
    },
    status: () => ({ ...exchange.status(), serving, kept }),
    on(fn) {
      listeners.add(fn);
      return () => listeners.delete(fn);
    },
    tamper(on) {
      tampering = on;
    },
    dispose: () => exchange.dispose(),
  };
}
