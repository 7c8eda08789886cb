/**
 * The desktop's local store as main opens it (issue 33): `<userData>/atrium.sqlite`, encrypted
 * at rest (storeCipher.ts) under a key of 32 random bytes made once and kept in
 * `<userData>/atrium.sqlite.key` (owner-only, written atomically), sealed by the OS keychain —
 * Electron's `safeStorage`, the `Keychain` of pacsCredentials.ts. Neither the comments nor the
 * key are ever on disk in clear.
 *
 * - A plain store (earlier versions) is encrypted once on open, verified before the plain file
 *   goes (storeEncrypt.ts); no plain backup is kept.
 * - Where the keychain cannot encrypt (none; Linux's `basic_text`, a fixed key) no store is
 *   made on disk: the document is kept in memory for this run only and `notice` says so (main
 *   shows it). A plain store already there is read into that memory, left as it is on disk,
 *   and encrypted on the first run with a keychain.
 * - A store that does not open — a wrong or lost key, a damaged file — is never replaced by a
 *   new empty one: it is left as it is, this run keeps the document in memory and `notice`
 *   says why and what to do. A key file that does not open while the store is plain or absent
 *   holds nothing: it is set aside (`.unreadable-<time>`, kept) and a new key made.
 */
import { randomBytes } from 'node:crypto';
import { chmodSync, existsSync, readFileSync, renameSync, rmSync, statSync } from 'node:fs';
import { join } from 'node:path';
import { writeFileAtomic } from './atomicFile.ts';
import { keychainProblem, type Keychain } from './pacsCredentials.ts';
import { openStore, type Store } from './store.ts';
import { fileKind, STORE_KEY_BYTES } from './storeCipher.ts';
import { encryptPlainStore } from './storeEncrypt.ts';
import { classify, StoreError } from './storeError.ts';

export const STORE_FILE = 'atrium.sqlite';
export const KEY_FILE = 'atrium.sqlite.key';
export const KEY_FORMAT = 'atrium-store-key';

export interface DesktopStore {
  store: Store;
  /** Null: the store is on disk, encrypted. Otherwise why this run keeps it in memory only. */
  notice: string | null;
  /** A plain store was encrypted by this open. */
  migrated: boolean;
}

/** The store's key from its sealed file; null when there is none. */
export function readStoreKey(file: string, keychain: Keychain): Uint8Array | null {
  let text: string;
  try {
    text = readFileSync(file, 'utf8');
  } catch (e) {
    if ((e as NodeJS.ErrnoException).code === 'ENOENT') return null;
    throw classify(e, file);
  }
  const unreadable = (why: string) =>
    new StoreError(`the store's key (${file}) cannot be read: ${why}`, 'key');
  let sealed: unknown;
  try {
    const f = JSON.parse(text) as { format?: unknown; version?: unknown; sealed?: unknown };
    if (f?.format !== KEY_FORMAT || f.version !== 1) throw new Error();
    sealed = f.sealed;
  } catch {
    throw unreadable(`it is not an ${KEY_FORMAT} file`);
  }
  if (typeof sealed !== 'string') throw unreadable('it holds no sealed key');
  let hex: string;
  try {
    hex = keychain.decryptString(Buffer.from(sealed, 'base64'));
  } catch {
    throw unreadable('the OS keychain does not open it (it was sealed under another key)');
  }
  if (!new RegExp(`^[0-9a-f]{${STORE_KEY_BYTES * 2}}$`).test(hex))
    throw unreadable('it is not a key this app made');
  return new Uint8Array(Buffer.from(hex, 'hex'));
}

/** A new random key, sealed into `file` and read back before anything is encrypted under it. */
export function createStoreKey(file: string, keychain: Keychain): Uint8Array {
  const key = randomBytes(STORE_KEY_BYTES);
  const sealed = keychain.encryptString(key.toString('hex')).toString('base64');
  writeFileAtomic(file, JSON.stringify({ format: KEY_FORMAT, version: 1, sealed }), 0o600);
  const back = readStoreKey(file, keychain);
  if (!back || !key.equals(back))
    throw new StoreError(`the store's key (${file}) does not read back as written`, 'key');
  return new Uint8Array(key);
}

/** This run's document in memory; a plain store's content read into it, the file untouched. */
function inMemory(notice: string, plain: string | null): DesktopStore {
  const store = openStore(':memory:');
  if (plain)
    try {
      // A read-only connection cannot remove the -wal and -shm it makes: removed here when they
      // were not there before and hold nothing (no connection is left on the file).
      const made = ['-wal', '-shm'].filter((s) => !existsSync(plain + s));
      const old = openStore(plain, { readonly: true });
      try {
        for (const room of old.rooms()) store.append(room, old.load(room));
      } finally {
        old.close();
        if (made.includes('-wal') && existsSync(`${plain}-wal`) && !statSync(`${plain}-wal`).size)
          for (const s of made) rmSync(plain + s, { force: true });
      }
      notice += `. The existing store (${plain}, not encrypted) was read and left as it is`;
    } catch (e) {
      notice += `. The existing store (${plain}) could not be read either: ${classify(e, plain).message}`;
    }
  return { store, notice, migrated: false };
}

/** Open the desktop store in `userData` under the key `keychain` keeps. */
export function openDesktopStore(
  userData: string,
  keychain: Keychain,
  opts: { now?: () => number; compactAfterRows?: number } = {},
): DesktopStore {
  const path = join(userData, STORE_FILE);
  const keyFile = join(userData, KEY_FILE);
  const memoryOnly = 'this run keeps comments and edits in memory only: they are not saved';
  const kind = fileKind(path);
  const problem = keychainProblem(keychain);
  if (problem)
    return inMemory(
      `${problem}, so no store is kept on this computer unencrypted: ${memoryOnly}`,
      kind === 'plain' ? path : null,
    );
  let key: Uint8Array | null;
  try {
    key = readStoreKey(keyFile, keychain);
  } catch (e) {
    if (kind === 'other' || !(e instanceof StoreError) || e.code !== 'key')
      return inMemory(
        `${classify(e, keyFile).message}; the store ${path} stays as it is, and ${memoryOnly}`,
        null,
      );
    // Nothing is encrypted under it (the store is plain or absent): set aside, kept.
    renameSync(keyFile, `${keyFile}.unreadable-${(opts.now ?? Date.now)()}`);
    key = null;
  }
  if (!key && kind === 'other')
    return inMemory(
      `the store ${path} is encrypted but its key (${keyFile}) is missing, so it cannot be opened; it stays as it is (move it aside to start a new store), and ${memoryOnly}`,
      null,
    );
  try {
    key ??= createStoreKey(keyFile, keychain);
  } catch (e) {
    return inMemory(
      `${classify(e, keyFile).message}: ${memoryOnly}`,
      kind === 'plain' ? path : null,
    );
  }
  let migrated = false;
  if (kind === 'plain')
    try {
      encryptPlainStore(path, key);
      migrated = true;
    } catch (e) {
      return inMemory(`${classify(e, path).message}: ${memoryOnly}`, path);
    }
  try {
    const store = openStore(path, { key, compactAfterRows: opts.compactAfterRows });
    chmodSync(path, 0o600); // its -wal and -shm are made with the same mode
    return { store, notice: null, migrated };
  } catch (e) {
    return inMemory(`${classify(e, path).message}: ${memoryOnly}`, null);
  }
}
