/**
 * The browser build's key for what it keeps at rest (issue 33): one AES-256-GCM CryptoKey made
 * once per browser profile and origin, non-extractable, kept in IndexedDB itself (a structured
 * clone of a CryptoKey stays non-extractable: the page can seal and unseal with it, nothing can
 * read it out, and it never travels). It guards against the files of the profile being read
 * (a copied disk, a backup, another program): the comments in them are sealed. It cannot guard
 * against script running in this origin, which holds the key as the page does.
 *
 * A sealed value is `{ v: 1, iv, data }`: a random 96-bit IV and the ciphertext with its tag;
 * `aad` binds it to where it is stored (a value moved to another room's log does not open).
 */
import { done, openDb, request } from './idb.ts';

const DB = 'atrium-keys';
const STORE = 'keys';
const NAME = 'seal';

export interface Sealed {
  v: 1;
  iv: Uint8Array<ArrayBuffer>;
  data: ArrayBuffer;
}

let loaded: Promise<CryptoKey> | null = null;

async function loadKey(): Promise<CryptoKey> {
  if (!globalThis.crypto?.subtle)
    throw new Error('WebCrypto is unavailable here (the page is not a secure context)');
  const db = await openDb(DB, (d) => d.createObjectStore(STORE));
  try {
    const get = () => request(db.transaction(STORE).objectStore(STORE).get(NAME) as IDBRequest);
    const held: unknown = await get();
    if (held instanceof CryptoKey) return held;
    const key = await crypto.subtle.generateKey({ name: 'AES-GCM', length: 256 }, false, [
      'encrypt',
      'decrypt',
    ]);
    const tx = db.transaction(STORE, 'readwrite');
    // add, not put: another tab that made its key first keeps it, and this one reads it.
    tx.objectStore(STORE).add(key, NAME);
    try {
      await done(tx);
      return key;
    } catch {
      const theirs: unknown = await get();
      if (theirs instanceof CryptoKey) return theirs;
      throw new Error('the sealing key could not be kept in IndexedDB');
    }
  } finally {
    db.close();
  }
}

/** This browser's sealing key, made on first use. */
export function sealingKey(): Promise<CryptoKey> {
  loaded ??= loadKey().catch((e: unknown) => {
    loaded = null; // tried again next time
    throw e;
  });
  return loaded;
}

export async function seal(
  key: CryptoKey,
  plain: Uint8Array,
  aad: Uint8Array<ArrayBuffer>,
): Promise<Sealed> {
  const iv = crypto.getRandomValues(new Uint8Array(12));
  // A copy: WebCrypto takes views of a plain ArrayBuffer only (Yjs's may be any).
  const data = await crypto.subtle.encrypt(
    { name: 'AES-GCM', iv, additionalData: aad },
    key,
    new Uint8Array(plain),
  );
  return { v: 1, iv, data };
}

/** The plain bytes of `value`; throws when it is not a sealed value or does not open. */
export async function unseal(
  key: CryptoKey,
  value: unknown,
  aad: Uint8Array<ArrayBuffer>,
): Promise<Uint8Array> {
  const s = value as Partial<Sealed> | null;
  if (!s || s.v !== 1 || !(s.iv instanceof Uint8Array) || !(s.data instanceof ArrayBuffer))
    throw new Error('not a sealed value');
  const plain = await crypto.subtle.decrypt(
    { name: 'AES-GCM', iv: s.iv, additionalData: aad },
    key,
    s.data,
  );
  return new Uint8Array(plain);
}
