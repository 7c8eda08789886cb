/**
 * The desktop store at rest (issue 33): app/main/desktopStore.ts on real SQLite files in a
 * temporary userData, SQLCipher through better-sqlite3-multiple-ciphers, the key sealed by a
 * real AES-256-GCM keychain (tests/support/testKeychain.ts) standing in for Electron's
 * safeStorage, which cannot run here.
 *
 * Asserted: comments written through the store's API leave no text or author in clear in any
 * file of the folder — the database, its -wal and -shm, the key file — while open and after
 * close, and come back on reopening; a wrong key, a lost key file or a damaged file is a clear
 * message and the folder is left byte for byte as it was (never a new empty store); where the
 * keychain cannot encrypt nothing is written and the run keeps the document in memory; a plain
 * store of an earlier version is encrypted once — no plain backup kept, the canary in no file
 * of the folder, every comment, row count, state vector and AUTOINCREMENT counter equal — and
 * a migration that cannot complete leaves the plain store as it was.
 */
import { randomBytes } from 'node:crypto';
import {
  mkdirSync,
  mkdtempSync,
  readdirSync,
  readFileSync,
  rmSync,
  statSync,
  writeFileSync,
} from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
// The store's own binding for raw access too: two SQLite libraries in one process do not see
// each other's locks (a close by one would checkpoint and remove a WAL the other still uses).
import Database from 'better-sqlite3-multiple-ciphers';
import * as Y from 'yjs';
import {
  KEY_FILE,
  openDesktopStore,
  readStoreKey,
  STORE_FILE,
} from '../../app/main/desktopStore.ts';
import { MIGRATIONS, openStore, StoreError, type Store } from '../../app/main/store.ts';
import { fileKind } from '../../app/main/storeCipher.ts';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { filesHolding, folderDigest } from '../support/atRest.ts';
import { plainComment } from '../support/comments.ts';
import { testKeychain } from '../support/testKeychain.ts';

const root = mkdtempSync(join(tmpdir(), 'atrium-at-rest-'));
afterAll(() => rmSync(root, { recursive: true, force: true }));
let n = 0;
const userData = () => {
  const d = join(root, `user-${n++}`);
  mkdirSync(d);
  return d;
};
const TEXT = 'canary-text-7f3a91 aortic rim';
const AUTHOR = 'Dr Canary-b42e';
const CANARIES = [TEXT, AUTHOR];
const ROOM = 'room-at-rest';

/** Canary comments, written through the store's API as main writes the page's updates. */
function writeComments(store: Store, room = ROOM, count = 3) {
  const doc = new Y.Doc();
  Y.applyUpdate(doc, store.load(room), 'load');
  doc.on('update', (u: Uint8Array, origin: unknown) => {
    if (origin !== 'load') store.append(room, u);
  });
  for (let i = 0; i < count; i++)
    addComment(doc, plainComment(AUTHOR, `${TEXT} #${i}`, { time: 1_800_000_000_000 + i }), 'me');
  doc.destroy();
}
/** A room as the store gives it back: its comments and its document's state vector. */
const roomOf = (store: Store, room = ROOM) => {
  const doc = new Y.Doc();
  Y.applyUpdate(doc, store.load(room));
  const out = {
    comments: store.comments(room),
    doc: doc.getMap('comments').toJSON(),
    stateVector: Buffer.from(Y.encodeStateVector(doc)).toString('hex'),
    rows: store.rows(room),
  };
  doc.destroy();
  return out;
};
const errorOf = (f: () => unknown) => {
  try {
    f();
  } catch (e) {
    return e as StoreError;
  }
  throw new Error('expected an error');
};

describe('the desktop store at rest', () => {
  it('holds no comment text or author in clear: not in the file, its WAL, -shm or the key file', () => {
    const dir = userData();
    const keychain = testKeychain();
    const opened = openDesktopStore(dir, keychain);
    expect(opened.notice).toBeNull();
    expect(opened.migrated).toBe(false);
    writeComments(opened.store);
    // While open: the updates are in the WAL (synchronous=FULL: on disk when append returns).
    expect(readdirSync(dir).sort()).toEqual([
      STORE_FILE,
      `${STORE_FILE}-shm`,
      `${STORE_FILE}-wal`,
      KEY_FILE,
    ]);
    expect(statSync(join(dir, `${STORE_FILE}-wal`)).size).toBeGreaterThan(0);
    expect(filesHolding(dir, CANARIES)).toEqual([]);
    expect(opened.store.search(ROOM, 'canary-text')).toHaveLength(3);
    const before = roomOf(opened.store);
    opened.store.close();
    expect(filesHolding(dir, CANARIES)).toEqual([]);
    // Nor the key, in any form: it is sealed by the keychain.
    const key = Buffer.from(readStoreKey(join(dir, KEY_FILE), keychain)!);
    expect(filesHolding(dir, [key.toString('hex'), key.toString('base64')])).toEqual([]);
    expect(fileKind(join(dir, STORE_FILE))).toBe('other');
    if (process.platform !== 'win32')
      for (const f of [STORE_FILE, KEY_FILE])
        expect(statSync(join(dir, f)).mode & 0o777, f).toBe(0o600);
    // Reopened with its key: everything is there.
    const again = openDesktopStore(dir, keychain);
    expect(again.notice).toBeNull();
    expect(roomOf(again.store)).toEqual(before);
    expect(before.comments.map((c) => [c.author, c.text])).toEqual(
      [0, 1, 2].map((i) => [AUTHOR, `${TEXT} #${i}`]),
    );
    again.store.close();
  });

  it('a wrong key, a lost key or a damaged file: a clear message, the folder left as it was', () => {
    const dir = userData();
    const keychain = testKeychain();
    const first = openDesktopStore(dir, keychain);
    writeComments(first.store);
    first.store.close();
    const path = join(dir, STORE_FILE);
    const digest = folderDigest(dir);
    // The store itself, under another key or none.
    for (const key of [new Uint8Array(randomBytes(32)), undefined]) {
      const e = errorOf(() => openStore(path, key ? { key } : {}));
      expect(e).toBeInstanceOf(StoreError);
      expect(e.code).toBe('key');
      expect(e.message).toMatch(/does not open: it is encrypted under another key, or damaged/);
      expect(e.message).toMatch(/left as it is$/);
      expect(folderDigest(dir)).toEqual(digest);
    }
    // Another keychain (the OS keychain was reset): this run in memory, nothing replaced.
    const other = openDesktopStore(dir, testKeychain());
    expect(other.notice).toMatch(/key .* cannot be read: the OS keychain does not open it/);
    expect(other.notice).toMatch(/stays as it is, and this run keeps comments .* in memory only/);
    expect(other.store.path).toBe(':memory:');
    expect(other.store.comments(ROOM)).toEqual([]);
    other.store.close();
    expect(folderDigest(dir)).toEqual(digest);
    // The key file lost.
    rmSync(join(dir, KEY_FILE));
    const lost = openDesktopStore(dir, keychain);
    expect(lost.notice).toMatch(/is encrypted but its key .* is missing, so it cannot be opened/);
    lost.store.close();
    expect(folderDigest(dir)).toEqual({ [STORE_FILE]: digest[STORE_FILE] });
  });

  it('a damaged file is refused with its key too, never replaced by a new empty store', () => {
    const dir = userData();
    const keychain = testKeychain();
    const first = openDesktopStore(dir, keychain);
    writeComments(first.store);
    first.store.close();
    const path = join(dir, STORE_FILE);
    const damaged = readFileSync(path);
    damaged.fill(0, 0, 16); // the salt that keys every page
    writeFileSync(path, damaged);
    const digest = folderDigest(dir);
    const r = openDesktopStore(dir, keychain);
    expect(r.notice).toMatch(/does not open: it is encrypted under another key, or damaged/);
    expect(r.notice).toMatch(/in memory only/);
    r.store.close();
    expect(folderDigest(dir)).toEqual(digest);
  });

  it('where the keychain cannot encrypt, nothing is written: the run keeps the document in memory', () => {
    for (const keychain of [
      testKeychain({ available: false }),
      testKeychain({ backend: 'basic_text' }),
    ]) {
      const dir = userData();
      const r = openDesktopStore(dir, keychain);
      expect(r.notice).toMatch(/(not available|basic_text|no OS keychain)/);
      expect(r.notice).toMatch(/no store is kept on this computer unencrypted: this run keeps/);
      writeComments(r.store);
      expect(r.store.comments(ROOM)).toHaveLength(3);
      r.store.close();
      expect(readdirSync(dir)).toEqual([]);
      expect(keychain.sealed).toBe(0);
    }
    // A plain store of an earlier version: read into this run's memory, left as it was.
    const dir = userData();
    const plain = openStore(join(dir, STORE_FILE));
    writeComments(plain);
    const before = roomOf(plain);
    plain.close();
    const digest = folderDigest(dir);
    const r = openDesktopStore(dir, testKeychain({ backend: 'basic_text' }));
    expect(r.notice).toMatch(/not encrypted\) was read and left as it is$/);
    expect(roomOf(r.store).comments).toEqual(before.comments);
    r.store.close();
    expect(folderDigest(dir)).toEqual(digest);
  });

  it('a plain store is encrypted once: verified, no plain backup, the canary in no file, the data equal', () => {
    const dir = userData();
    const path = join(dir, STORE_FILE);
    // An earlier version's store, compacted (AUTOINCREMENT's counter above its rows), two rooms.
    const plain = openStore(path, { compactAfterRows: 4 });
    writeComments(plain, ROOM, 7);
    writeComments(plain, 'second-room', 2);
    const before = { a: roomOf(plain), b: roomOf(plain, 'second-room') };
    plain.close();
    const raw = new Database(path, { readonly: true });
    const maxSeq = (
      raw.prepare(`SELECT seq FROM sqlite_sequence WHERE name = 'updates'`).get() as {
        seq: number;
      }
    ).seq;
    raw.close();
    expect(maxSeq).toBeGreaterThan(before.a.rows + before.b.rows);
    // In clear before (the scan sees it), and a leftover of a migration that stopped.
    expect(filesHolding(dir, CANARIES)).toEqual([STORE_FILE]);
    writeFileSync(join(dir, `${STORE_FILE}.encrypting`), randomBytes(4096));

    const keychain = testKeychain();
    const r = openDesktopStore(dir, keychain, { compactAfterRows: 4 });
    expect(r.notice).toBeNull();
    expect(r.migrated).toBe(true);
    // No backup, no leftover: the encrypted store, its WAL and index, its key.
    expect(readdirSync(dir).sort()).toEqual([
      STORE_FILE,
      `${STORE_FILE}-shm`,
      `${STORE_FILE}-wal`,
      KEY_FILE,
    ]);
    expect(filesHolding(dir, CANARIES)).toEqual([]);
    expect({ a: roomOf(r.store), b: roomOf(r.store, 'second-room') }).toEqual(before);
    // The log goes on above the plain store's counter.
    const doc = new Y.Doc();
    doc.getMap('x').set('after', 1);
    expect(r.store.append(ROOM, Y.encodeStateAsUpdate(doc))).toBeGreaterThan(maxSeq);
    r.store.close();
    expect(filesHolding(dir, CANARIES)).toEqual([]);
    expect(fileKind(path)).toBe('other');
    // Once: the next open finds it encrypted.
    const again = openDesktopStore(dir, keychain, { compactAfterRows: 4 });
    expect(again.migrated).toBe(false);
    expect(roomOf(again.store, 'second-room')).toEqual(before.b);
    expect(again.store.comments(ROOM)).toEqual(before.a.comments);
    again.store.close();
  });

  it('a migration that cannot complete leaves the plain store as it was, and says so', () => {
    // A newer Atrium's plain store: not copied into a schema this version cannot vouch for.
    const dir = userData();
    const path = join(dir, STORE_FILE);
    const plain = openStore(path);
    writeComments(plain);
    plain.close();
    const db = new Database(path);
    db.pragma(`user_version = ${MIGRATIONS.length + 1}`);
    db.close();
    const digest = folderDigest(dir)[STORE_FILE];
    const r = openDesktopStore(dir, testKeychain());
    expect(r.notice).toMatch(
      /the plain store .* could not be encrypted \(it was written by a newer Atrium, schema \d+\); it was left as it is/,
    );
    r.store.close();
    expect(folderDigest(dir)[STORE_FILE]).toBe(digest);
    expect(readdirSync(dir).filter((f) => f.includes('encrypting'))).toEqual([]);

    // Its WAL still held by another connection: neither lost nor replayed onto the new file.
    const dir2 = userData();
    const path2 = join(dir2, STORE_FILE);
    const writer = openStore(path2);
    writeComments(writer);
    const held = new Database(path2);
    held.pragma('wal_autocheckpoint = 0');
    held
      .prepare(`INSERT INTO updates (room, bytes, created) VALUES ('held', ?, 0)`)
      .run(Buffer.from(Y.encodeStateAsUpdate(new Y.Doc())));
    writer.close();
    const r2 = openDesktopStore(dir2, testKeychain());
    expect(r2.notice).toMatch(/could not be encrypted \(its WAL is still in use/);
    expect(r2.store.comments(ROOM)).toHaveLength(3); // read into this run's memory
    r2.store.close();
    expect(fileKind(path2)).toBe('plain');
    expect(held.prepare(`SELECT count(*) AS n FROM updates WHERE room = 'held'`).get()).toEqual({
      n: 1,
    });
    held.close();
    expect(readdirSync(dir2).filter((f) => f.includes('encrypting'))).toEqual([]);
  });
});
