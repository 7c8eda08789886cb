/**
 * The browser build's local persistence of a room's document (issue 33), in place of
 * y-indexeddb, which stores updates in clear: a database `atrium-sealed-<key>` whose one object
 * store holds the room's Yjs updates, each sealed (sealKey.ts: AES-256-GCM, bound to the
 * database's name). Writes go one at a time, in order; past COMPACT_AFTER rows the log is
 * merged into one row — the other tabs' rows read into the document first, then the merged
 * state written and the rows it holds deleted in one transaction.
 *
 * A plain y-indexeddb database of earlier versions (`atrium-<key>`) is read once, its updates
 * merged and stored sealed, and deleted only after the sealed copy reads back equal; until then
 * it is left as it is. A row that does not open (another browser's key, damage) is reported,
 * kept, and stops compaction, which would drop it.
 */
import * as Y from 'yjs';
import { deleteDb, done, openDb, openExisting, request } from './idb.ts';
import { seal, sealingKey, unseal } from './sealKey.ts';

/** Rows a room's log may reach before it is merged (y-indexeddb's trim size). */
export const COMPACT_AFTER = 500;
const STORE = 'updates';

export interface SealedLog {
  ready: Promise<void>;
  /** What could not be stored or read, with the reason. */
  readonly errors: string[];
  destroy(): void;
}

const sameBytes = (a: Uint8Array, b: Uint8Array) =>
  a.length === b.length && a.every((x, i) => x === b[i]);

/** Every row of the log: its key and its sealed value, in order. */
async function readAll(db: IDBDatabase): Promise<{ keys: IDBValidKey[]; values: unknown[] }> {
  const tx = db.transaction(STORE);
  const s = tx.objectStore(STORE);
  const [keys, values] = await Promise.all([request(s.getAllKeys()), request(s.getAll())]);
  return { keys, values };
}

/**
 * The plain y-indexeddb log of earlier versions into `db`, sealed; deleted once the sealed
 * copy reads back equal. Returns what went wrong, or null.
 */
async function migratePlain(
  plainName: string,
  db: IDBDatabase,
  key: CryptoKey,
  aad: Uint8Array<ArrayBuffer>,
): Promise<string | null> {
  const old = await openExisting(plainName);
  if (!old) return null;
  try {
    const updates = old.objectStoreNames.contains(STORE)
      ? ((await request(old.transaction(STORE).objectStore(STORE).getAll())) as unknown[])
      : [];
    old.close();
    const plain = updates.filter((u): u is Uint8Array => u instanceof Uint8Array);
    if (plain.length) {
      const merged = Y.mergeUpdates(plain);
      const tx = db.transaction(STORE, 'readwrite');
      const at = tx.objectStore(STORE).add(await seal(key, merged, aad));
      await done(tx);
      const back = await request(db.transaction(STORE).objectStore(STORE).get(at.result));
      if (!sameBytes(await unseal(key, back, aad), merged))
        throw new Error('the sealed copy does not read back equal');
    }
    await deleteDb(plainName);
    return null;
  } catch (e) {
    old.close();
    return `the plain copy ${plainName} was not sealed (${(e as Error).message}); it was left as it is`;
  }
}

/**
 * Persist `doc` under `key` in this browser, sealed. `loaded`: the origin of what is read back
 * (not stored again). `seed`: the whole state is stored once first.
 */
export function attachSealedLog(
  doc: Y.Doc,
  key: string,
  seed: boolean,
  loaded: unknown,
): SealedLog {
  const name = `atrium-sealed-${key}`;
  const aad = new TextEncoder().encode(name);
  const errors: string[] = [];
  let db: IDBDatabase | null = null;
  let sealKey: CryptoKey | null = null;
  let live = false; // loaded: updates go straight to the queue
  let rows = 0;
  let unreadable = 0;
  const early: Uint8Array[] = [];
  let queue: Promise<void> = Promise.resolve();
  const enqueue = (what: string, f: () => Promise<void>) => {
    queue = queue.then(f).catch((e: Error) => void errors.push(`${what}: ${e.message}`));
  };

  const compact = async () => {
    if (!db || !sealKey || unreadable) return;
    const { keys, values } = await readAll(db);
    if (keys.length <= 1) return;
    // Rows other tabs wrote are in the document before the merged row replaces them.
    const updates: Uint8Array[] = [];
    for (const v of values) updates.push(await unseal(sealKey, v, aad));
    Y.applyUpdate(doc, Y.mergeUpdates(updates), loaded);
    const merged = await seal(sealKey, Y.encodeStateAsUpdate(doc), aad);
    const tx = db.transaction(STORE, 'readwrite');
    tx.objectStore(STORE).delete(IDBKeyRange.upperBound(keys.at(-1)!));
    tx.objectStore(STORE).add(merged);
    await done(tx);
    rows = 1;
  };
  const write = async (u: Uint8Array) => {
    if (!db || !sealKey) return;
    const tx = db.transaction(STORE, 'readwrite');
    tx.objectStore(STORE).add(await seal(sealKey, u, aad));
    await done(tx);
    if (++rows > COMPACT_AFTER) await compact();
  };
  const onUpdate = (u: Uint8Array, origin: unknown) => {
    if (origin === loaded) return;
    if (live) enqueue('not stored', () => write(u));
    else early.push(u);
  };
  doc.on('update', onUpdate);

  const ready = (async () => {
    try {
      sealKey = await sealingKey();
      db = await openDb(name, (d) => d.createObjectStore(STORE, { autoIncrement: true }));
      const problem = await migratePlain(`atrium-${key}`, db, sealKey, aad);
      if (problem) errors.push(problem);
      const { values } = await readAll(db);
      const updates: Uint8Array[] = [];
      for (const v of values)
        try {
          updates.push(await unseal(sealKey, v, aad));
        } catch {
          unreadable++;
        }
      if (unreadable)
        errors.push(
          `${unreadable} stored update(s) of ${name} do not open under this browser's key: kept as they are, the log is not compacted`,
        );
      if (updates.length) Y.applyUpdate(doc, Y.mergeUpdates(updates), loaded);
      rows = values.length;
    } catch (e) {
      errors.push(`the document is not kept in this browser: ${(e as Error).message}`);
      db = null;
    }
    live = true;
    if (seed) enqueue('not stored', () => write(Y.encodeStateAsUpdate(doc)));
    for (const u of early.splice(0)) enqueue('not stored', () => write(u));
    if (rows > COMPACT_AFTER) enqueue('not compacted', compact);
    await queue;
  })();

  return {
    ready,
    errors,
    destroy() {
      doc.off('update', onUpdate);
      // What was queued is still written; then the database is closed.
      void ready.then(() => queue).then(() => db?.close());
    },
  };
}
