/**
 * The store's encryption at rest (issue 33): SQLCipher's scheme (version 4: AES-256-CBC pages,
 * HMAC-SHA512 per page) through better-sqlite3-multiple-ciphers, under a 32-byte random key
 * given raw — `PRAGMA key = "x'…'"`, so no passphrase derivation: the key is already random
 * (desktopStore.ts makes it and keeps it sealed by the OS keychain). The WAL's frames are
 * encrypted pages too; the -shm file holds only the WAL's index, never a page.
 */
import { closeSync, openSync, readSync } from 'node:fs';
import type Database from 'better-sqlite3-multiple-ciphers';
import { classify, StoreError } from './storeError.ts';

export const STORE_KEY_BYTES = 32;

/** The first 16 bytes of every plain SQLite file (an encrypted one starts with its salt). */
const SQLITE_HEADER = Buffer.from('SQLite format 3\0', 'latin1');

/**
 * Key `db` before anything else reads it, and prove the key opens it: a wrong key or a damaged
 * file is a StoreError ('key') here, before a pragma or a migration could write anything.
 */
export function applyStoreKey(db: Database.Database, key: Uint8Array, path: string): void {
  if (!(key instanceof Uint8Array) || key.length !== STORE_KEY_BYTES)
    throw new StoreError(`the store's key must be ${STORE_KEY_BYTES} bytes`, 'invalid');
  db.pragma(`cipher = 'sqlcipher'`);
  db.pragma('legacy = 4');
  db.pragma(`key = "x'${Buffer.from(key).toString('hex')}'"`);
  try {
    db.prepare('SELECT count(*) FROM sqlite_master').get();
  } catch (e) {
    throw classify(e, path);
  }
}

/**
 * What the file at `path` is, by its first bytes: absent, empty (SQLite makes a database of
 * it), a plain SQLite file, or something else — an encrypted store, or not a store at all.
 */
export function fileKind(path: string): 'absent' | 'empty' | 'plain' | 'other' {
  let fd: number;
  try {
    fd = openSync(path, 'r');
  } catch (e) {
    if ((e as NodeJS.ErrnoException).code === 'ENOENT') return 'absent';
    throw classify(e, path);
  }
  try {
    const head = Buffer.alloc(SQLITE_HEADER.length);
    const n = readSync(fd, head, 0, head.length, 0);
    if (n === 0) return 'empty';
    return n === head.length && head.equals(SQLITE_HEADER) ? 'plain' : 'other';
  } finally {
    closeSync(fd);
  }
}
