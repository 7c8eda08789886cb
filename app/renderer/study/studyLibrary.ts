/**
 * Studies kept on this machine after they were fetched from a session's peers: in Electron the
 * study library folder of main (`<userData>/library/<id>/`, through the preload's named
 * functions), in the browser build IndexedDB. Each verified file is stored as it arrives, so an
 * interrupted fetch resumes, and a complete one is found again by its identity the next time an
 * invite names it. The user can remove one. The reader checks every file again when it is
 * opened (`kept:<id>`).
 */
import { STUDY_ID, type StudyIdentity } from '../../shared/study/identity.ts';
import { TooLargeError, type StudySource } from '../../shared/study/io.ts';
import { desktopHost } from '../dom/desktopHost.ts';

export const KEPT_PREFIX = 'kept:';
const DB = 'atrium-library';
const STUDIES = 'studies';
const FILES = 'files';

export interface KeptStudy {
  identity: StudyIdentity;
  /** Every file is stored and verified. */
  complete: boolean;
  keptAt: number;
}

function open(): Promise<IDBDatabase> {
  return new Promise((ok, fail) => {
    const req = indexedDB.open(DB, 1);
    req.onupgradeneeded = () => {
      req.result.createObjectStore(STUDIES);
      req.result.createObjectStore(FILES);
    };
    req.onsuccess = () => ok(req.result);
    req.onerror = () => fail(req.error);
  });
}
async function tx<T>(
  stores: string[],
  mode: IDBTransactionMode,
  fn: (t: IDBTransaction) => IDBRequest<T> | void,
): Promise<T | undefined> {
  const d = await open();
  try {
    return await new Promise<T | undefined>((ok, fail) => {
      const t = d.transaction(stores, mode);
      const req = fn(t);
      t.oncomplete = () => ok(req ? req.result : undefined);
      t.onerror = () => fail(t.error);
      t.onabort = () => fail(t.error ?? new Error('aborted'));
    });
  } finally {
    d.close();
  }
}

export async function keptStudy(id: string): Promise<KeptStudy | null> {
  if (!STUDY_ID.test(id)) return null;
  const host = desktopHost();
  if (host) return (await host.libraryList()).find((k) => k.identity.id === id) ?? null;
  return ((await tx([STUDIES], 'readonly', (t) => t.objectStore(STUDIES).get(id))) ??
    null) as KeptStudy | null;
}

export async function listKept(): Promise<KeptStudy[]> {
  const host = desktopHost();
  if (host) return host.libraryList();
  return ((await tx([STUDIES], 'readonly', (t) => t.objectStore(STUDIES).getAll())) ??
    []) as KeptStudy[];
}

/** Record the study (incomplete until `complete`). */
export async function markKept(identity: StudyIdentity, complete: boolean): Promise<void> {
  const host = desktopHost();
  if (host) return void (await host.libraryMark(identity.id, identity.bytes, complete));
  await tx([STUDIES], 'readwrite', (t) => {
    t.objectStore(STUDIES).put({ identity, complete, keptAt: Date.now() }, identity.id);
  });
}

export async function keepFile(id: string, path: string, bytes: Uint8Array): Promise<void> {
  const host = desktopHost();
  if (host) return void (await host.libraryKeep(id, path, bytes));
  await tx([FILES], 'readwrite', (t) => {
    t.objectStore(FILES).put(bytes, `${id}/${path}`);
  });
}

export async function keptFile(id: string, path: string): Promise<Uint8Array | null> {
  const host = desktopHost();
  if (host) return host.libraryRead(id, path);
  const v = await tx([FILES], 'readonly', (t) => t.objectStore(FILES).get(`${id}/${path}`));
  return v instanceof Uint8Array ? v : null;
}

/** Remove a kept study and its files. */
export async function removeKept(id: string): Promise<void> {
  const host = desktopHost();
  if (host) return void (await host.libraryRemove(id));
  await tx([STUDIES, FILES], 'readwrite', (t) => {
    t.objectStore(STUDIES).delete(id);
    t.objectStore(FILES).delete(IDBKeyRange.bound(`${id}/`, `${id}/\uffff`));
  });
}

export function keptSource(id: string): StudySource {
  return {
    location: `kept study ${id.slice(0, 12)}`,
    async read(path, maxBytes) {
      const b = await keptFile(id, path);
      if (!b) throw new Error('not kept on this machine');
      if (b.length > maxBytes) throw new TooLargeError(`${b.length} bytes`);
      return b;
    },
  };
}

/**
 * What this window may keep: the free disk of the library folder (Electron), the origin's free
 * storage (the browser's estimate), or the test override `?studyBudgetMB=`.
 */
export async function storageBudget(overrideMb: number | null): Promise<number> {
  if (overrideMb !== null && overrideMb > 0) return overrideMb * 1e6;
  const host = desktopHost();
  if (host) return host.libraryFree();
  const e = await navigator.storage?.estimate?.().catch(() => null);
  if (!e?.quota) return 2 * 1024 ** 3;
  return Math.max(0, e.quota - (e.usage ?? 0));
}
