/**
 * Local persistence of the scene document, one adapter chosen once at boot: in Electron the
 * store of main (SQLite, encrypted at rest, through the preload's named functions), in the
 * browser build IndexedDB, every stored update sealed by the browser's own key (sealedIdb.ts;
 * issue 33). Edits persist at once, offline or not; when peers are reachable the document
 * merges through the normal sync.
 */
import * as Y from 'yjs';
import { desktopHost } from '../dom/desktopHost.ts';
import { attachSealedLog } from './sealedIdb.ts';

const LOADED = Symbol('persisted');

export interface Persistence {
  kind: 'sqlite' | 'indexeddb';
  /** The stored document has been applied. */
  ready: Promise<void>;
  /** Writes refused by the host (disk full, read-only), with their message. */
  readonly errors: string[];
  destroy(): void;
}

/**
 * Persist `doc` under `key`. `seed`: the document already holds content the key's log lacks (a
 * solo review becoming a session's): the whole state is stored once first.
 */
export function attachPersistence(doc: Y.Doc, key: string, seed = false): Persistence {
  const host = desktopHost();
  const errors: string[] = [];
  if (host) {
    const onUpdate = (u: Uint8Array, origin: unknown) => {
      if (origin === LOADED) return;
      host.storeAppend(key, u).catch((e: Error) => errors.push(e.message));
    };
    const ready = host.storeLoad(key).then((u) => {
      Y.applyUpdate(doc, u, LOADED);
      if (seed) onUpdate(Y.encodeStateAsUpdate(doc), null);
      doc.on('update', onUpdate);
    });
    // Updates made before the load finished are stored too.
    const early: Uint8Array[] = [];
    const buffer = (u: Uint8Array, origin: unknown) => origin !== LOADED && early.push(u);
    doc.on('update', buffer);
    void ready.then(() => {
      doc.off('update', buffer);
      for (const u of early) onUpdate(u, null);
    });
    return { kind: 'sqlite', ready, errors, destroy: () => doc.off('update', onUpdate) };
  }
  const log = attachSealedLog(doc, key, seed, LOADED);
  return { kind: 'indexeddb', ready: log.ready, errors: log.errors, destroy: log.destroy };
}

/** A stable local key for a study opened without a shared session (not a patient id: a hash). */
export function soloKey(studyUrl: string, manifestDigest: string): string {
  let h = 0x811c9dc5;
  for (const ch of `${studyUrl}|${manifestDigest}`) h = Math.imul(h ^ ch.charCodeAt(0), 0x01000193);
  return `solo-${(h >>> 0).toString(16)}`;
}
