/**
 * The one-time migration of a plain store (the unencrypted atrium.sqlite of earlier versions)
 * to an encrypted one (issue 33). Never in place, never a plain copy: a new file beside it
 * (`<store>.encrypting`) is keyed first, the plain store is attached to it and copied in one
 * transaction — schema, rows, AUTOINCREMENT counters, schema version — and read back through a
 * fresh connection with the key: every table's row count and a digest of its rows, and every
 * room's Yjs state vector, must equal the plain store's. Only then is the new file renamed over
 * the plain one (atomic), which removes it. Should any step fail, the new file is removed and
 * the plain store is left as it is (its content untouched: attaching it may only fold its WAL
 * in, as any open does), and the error says so.
 *
 * No plain backup is kept: one would keep in clear exactly what the migration takes out of
 * clear. What stands in for it is the verification before the original goes. The limit: the
 * plain file's blocks are unlinked, not scrubbed (on an SSD or a copy-on-write file system
 * overwriting would not reach them either); full-disk encryption covers what was written
 * before this version.
 */
import { createHash } from 'node:crypto';
import {
  chmodSync,
  closeSync,
  existsSync,
  fsyncSync,
  openSync,
  renameSync,
  rmSync,
  statSync,
} from 'node:fs';
import { dirname } from 'node:path';
import Database from 'better-sqlite3-multiple-ciphers';
import * as Y from 'yjs';
import { applyStoreKey } from './storeCipher.ts';
import { classify, StoreError } from './storeError.ts';
import { MIGRATIONS } from './store.ts';

/** What a copy must keep: the schema version, per table its rows, per room its state vector. */
interface Summary {
  userVersion: number;
  tables: Record<string, { rows: number; digest: string }>;
  rooms: Record<string, string>;
}

const quoted = (name: string) => `"${name.replace(/"/g, '""')}"`;

function summarize(db: Database.Database, schema: 'main' | 'plain'): Summary {
  const userVersion = db.pragma(`${schema}.user_version`, { simple: true }) as number;
  const names = db
    .prepare(`SELECT name FROM ${schema}.sqlite_master WHERE type = 'table' ORDER BY name`)
    .all() as { name: string }[];
  const tables: Summary['tables'] = {};
  for (const { name } of names) {
    const h = createHash('sha256');
    let rows = 0;
    const all = db.prepare(`SELECT * FROM ${schema}.${quoted(name)} ORDER BY rowid`).raw();
    for (const row of all.iterate() as Iterable<unknown[]>) {
      rows++;
      for (const v of row) h.update(v instanceof Uint8Array ? v : JSON.stringify(v)).update('\0');
    }
    tables[name] = { rows, digest: h.digest('hex') };
  }
  const updates = new Map<string, Uint8Array[]>();
  if (tables.updates)
    for (const r of db
      .prepare(`SELECT room, bytes FROM ${schema}.updates ORDER BY seq`)
      .iterate() as Iterable<{ room: string; bytes: Buffer }>) {
      const list = updates.get(r.room) ?? [];
      list.push(new Uint8Array(r.bytes));
      updates.set(r.room, list);
    }
  const rooms: Summary['rooms'] = {};
  for (const room of [...updates.keys()].sort())
    rooms[room] = Buffer.from(
      Y.encodeStateVectorFromUpdate(Y.mergeUpdates(updates.get(room)!)),
    ).toString('hex');
  return { userVersion, tables, rooms };
}

/** What differs between the plain store and its copy, in words (null: nothing). */
function difference(a: Summary, b: Summary): string | null {
  if (a.userVersion !== b.userVersion)
    return `schema version ${b.userVersion}, not ${a.userVersion}`;
  for (const t of new Set([...Object.keys(a.tables), ...Object.keys(b.tables)])) {
    const x = a.tables[t];
    const y = b.tables[t];
    if (!x || !y) return `table ${t} ${x ? 'is missing' : 'was not in the plain store'}`;
    if (x.rows !== y.rows) return `table ${t} has ${y.rows} rows, not ${x.rows}`;
    if (x.digest !== y.digest) return `table ${t}'s rows differ`;
  }
  for (const r of new Set([...Object.keys(a.rooms), ...Object.keys(b.rooms)]))
    if (a.rooms[r] !== b.rooms[r]) return `room ${r}'s document (its state vector) differs`;
  return null;
}

/** The plain store's tables, indexes and rows into `main` of `db` (keyed), one transaction. */
function copyPlain(db: Database.Database) {
  db.transaction(() => {
    const objects = db
      .prepare(
        `SELECT type, name, sql FROM plain.sqlite_master
         WHERE sql IS NOT NULL AND name NOT LIKE 'sqlite_%' ORDER BY type = 'table' DESC, rowid`,
      )
      .all() as { type: string; name: string; sql: string }[];
    // Unqualified CREATE statements make their object in main.
    for (const o of objects) if (o.type === 'table') db.exec(o.sql);
    for (const o of objects)
      if (o.type === 'table')
        db.exec(`INSERT INTO main.${quoted(o.name)} SELECT * FROM plain.${quoted(o.name)}`);
    for (const o of objects) if (o.type !== 'table') db.exec(o.sql);
    // AUTOINCREMENT's high-water marks (compaction deletes rows below them).
    if (db.prepare(`SELECT 1 FROM plain.sqlite_master WHERE name = 'sqlite_sequence'`).get())
      db.exec(
        'DELETE FROM main.sqlite_sequence; INSERT INTO main.sqlite_sequence SELECT * FROM plain.sqlite_sequence',
      );
    db.pragma(`main.user_version = ${db.pragma('plain.user_version', { simple: true }) as number}`);
  })();
}

const removeWithAux = (p: string) => {
  for (const s of ['', '-wal', '-shm', '-journal']) rmSync(p + s, { force: true });
};

/**
 * Encrypt the plain store at `path` under `key`, verified, in place of it. Throws a StoreError
 * (the plain store then untouched) when it cannot.
 */
export function encryptPlainStore(path: string, key: Uint8Array): void {
  const tmp = `${path}.encrypting`;
  // A leftover of a migration that stopped: encrypted, never the original.
  removeWithAux(tmp);
  const ours = new WeakSet<Error>();
  const failed = (why: string) => {
    const e = new StoreError(
      `the plain store ${path} could not be encrypted (${why}); it was left as it is`,
      'io',
    );
    ours.add(e);
    return e;
  };
  let db: Database.Database | undefined;
  try {
    db = new Database(tmp);
    applyStoreKey(db, key, tmp);
    db.prepare(`ATTACH DATABASE ? AS plain KEY ''`).run(path);
    if ((db.pragma('plain.quick_check', { simple: true }) as string) !== 'ok')
      throw failed('it does not pass its own integrity check');
    const plainVersion = db.pragma('plain.user_version', { simple: true }) as number;
    if (plainVersion > MIGRATIONS.length)
      throw failed(`it was written by a newer Atrium, schema ${plainVersion}`);
    const before = summarize(db, 'plain');
    copyPlain(db);
    db.exec('DETACH DATABASE plain');
    db.close();
    db = undefined;
    // Read back through a fresh connection: the key opens it and everything is there.
    db = new Database(tmp, { readonly: true, fileMustExist: true });
    applyStoreKey(db, key, tmp);
    if ((db.pragma('integrity_check', { simple: true }) as string) !== 'ok')
      throw failed('the encrypted copy does not pass its integrity check');
    const diff = difference(before, summarize(db, 'main'));
    if (diff) throw failed(`the encrypted copy does not match it: ${diff}`);
    db.close();
    db = undefined;
    // Closing the last connection folded the plain store's WAL into it and removed it; a WAL
    // still holding frames (another process has it open) must not be lost nor replayed onto
    // the encrypted file.
    if (existsSync(`${path}-wal`) && statSync(`${path}-wal`).size > 0)
      throw failed('its WAL is still in use: is another Atrium running?');
    rmSync(`${path}-wal`, { force: true });
    rmSync(`${path}-shm`, { force: true });
    chmodSync(tmp, 0o600);
    renameSync(tmp, path);
  } catch (e) {
    db?.close();
    removeWithAux(tmp);
    throw e instanceof Error && ours.has(e) ? e : failed(classify(e, tmp).message);
  }
  try {
    const fd = openSync(dirname(path), 'r');
    fsyncSync(fd); // the rename itself durable (POSIX; Windows opens no folder: best effort)
    closeSync(fd);
  } catch {
    /* the rename is done; only its durability across a power cut is less certain */
  }
}
