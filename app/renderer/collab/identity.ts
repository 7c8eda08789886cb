/**
 * This device's identity key, which signs the user's comments (app/shared/trust/authorship.ts):
 * an Ed25519 key pair made once and kept in IndexedDB (the browser build and the Electron
 * window alike), its private half non-extractable — the page can sign with it, nothing can read
 * it out. Where IndexedDB is unavailable (a private window that refuses it) the key lives for the
 * page only, and the panel says so.
 */
import { newIdentity, type Identity } from '../../shared/trust/authorship.ts';

const DB = 'atrium-identity';
const STORE = 'keys';

export interface DeviceIdentity extends Identity {
  /** The key is kept on this device (false: this page only). */
  persistent: boolean;
}

function request<T>(r: IDBRequest<T>): Promise<T> {
  return new Promise((ok, fail) => {
    r.onsuccess = () => ok(r.result);
    r.onerror = () => fail(r.error);
  });
}

async function open(): Promise<IDBDatabase> {
  const r = indexedDB.open(DB, 1);
  r.onupgradeneeded = () => r.result.createObjectStore(STORE);
  return request(r);
}

let loaded: Promise<DeviceIdentity> | null = null;

/** This device's identity, made on first use. */
export function deviceIdentity(): Promise<DeviceIdentity> {
  loaded ??= (async () => {
    try {
      const db = await open();
      const stored = (await request(
        db.transaction(STORE).objectStore(STORE).get('me') as IDBRequest<Identity | undefined>,
      )) as Identity | undefined;
      if (stored?.sign && typeof stored.publicKey === 'string')
        return { sign: stored.sign, publicKey: stored.publicKey, persistent: true };
      const id = await newIdentity();
      const keep: Identity = { sign: id.sign, publicKey: id.publicKey };
      const tx = db.transaction(STORE, 'readwrite');
      tx.objectStore(STORE).put(keep, 'me');
      await new Promise<void>((ok, fail) => {
        tx.oncomplete = () => ok();
        tx.onerror = () => fail(tx.error);
      });
      return { ...keep, persistent: true };
    } catch {
      const id = await newIdentity();
      return { sign: id.sign, publicKey: id.publicKey, persistent: false };
    }
  })();
  return loaded;
}
