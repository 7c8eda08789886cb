/**
 * IndexedDB's requests and transactions as promises, for the page's own stores (the sealed
 * document log, its key). Nothing here knows what is stored.
 */

export function request<T>(r: IDBRequest<T>): Promise<T> {
  return new Promise((ok, fail) => {
    r.onsuccess = () => ok(r.result);
    r.onerror = () => fail(r.error ?? new Error('IndexedDB request failed'));
  });
}

/** Resolves when `tx` commits; rejects when it aborts (nothing it wrote is kept). */
export function done(tx: IDBTransaction): Promise<void> {
  return new Promise((ok, fail) => {
    tx.oncomplete = () => ok();
    tx.onerror = () => fail(tx.error ?? new Error('IndexedDB transaction failed'));
    tx.onabort = () => fail(tx.error ?? new Error('IndexedDB transaction aborted'));
  });
}

/** Open (and make at version 1) a database whose object stores `stores` makes. */
export function openDb(name: string, stores: (db: IDBDatabase) => void): Promise<IDBDatabase> {
  const r = indexedDB.open(name, 1);
  r.onupgradeneeded = () => stores(r.result);
  return request(r);
}

/** Open a database only if it exists (null otherwise, and none is made). */
export function openExisting(name: string): Promise<IDBDatabase | null> {
  return new Promise((ok, fail) => {
    const r = indexedDB.open(name);
    let absent = false;
    r.onupgradeneeded = (ev) => {
      // Version 0 before: it did not exist. Aborting the upgrade leaves no database behind.
      if (ev.oldVersion === 0) {
        absent = true;
        r.transaction?.abort();
      }
    };
    r.onsuccess = () => ok(r.result);
    r.onerror = (ev) => {
      if (!absent) return fail(r.error ?? new Error(`IndexedDB cannot open ${name}`));
      ev.preventDefault();
      ok(null);
    };
  });
}

/** Delete a database; resolves at once when another page still holds it (it goes when that closes). */
export function deleteDb(name: string): Promise<void> {
  return new Promise((ok, fail) => {
    const r = indexedDB.deleteDatabase(name);
    r.onsuccess = () => ok();
    r.onblocked = () => ok();
    r.onerror = () => fail(r.error ?? new Error(`IndexedDB cannot delete ${name}`));
  });
}
