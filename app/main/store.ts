/**
 * The local store of the desktop app (owned by Electron main; a plain module so Node tests run it
 * against real SQLite files): an append-only log of Yjs updates per room, compaction by merging,
 * and the comments materialized in a table for search and export.
 *
 * Durability: WAL with synchronous=FULL, so an update is on disk when `append` returns (that is
 * the acknowledgement). Every write is one transaction: the update row and the comment rows it
 * implies commit together or not at all. Numbered migrations (PRAGMA user_version), STRICT
 * tables. Input is checked before anything is written: a malformed update, an oversized one or
 * a bad room id is refused whole and nothing already stored changes.
 *
 * Cost: an append applies the update to the room's live document and materializes only the
 * comments it touched (observed while it applies), so it stays flat as a room grows (10,000
 * comments: see bench:trust). Should the write fail after the update was applied, the live
 * document is dropped and read again from the log: memory never runs ahead of the disk.
 *
 * At rest (issue 33): given `key`, the file (and its WAL) is SQLCipher-encrypted under it
 * (storeCipher.ts), keyed before anything reads it; a wrong key or a damaged file is a
 * StoreError ('key') and the file is left as it is. The desktop opens it through
 * desktopStore.ts, which keeps the key sealed by the OS keychain; without `key` the file is
 * plain SQLite (the tests and benches that measure the log itself).
 */
import Database from 'better-sqlite3-multiple-ciphers';
import * as Y from 'yjs';
import { readComment, type Comment } from '../shared/scene/sceneDoc.ts';
import { verifyCommentSync } from './commentVerify.ts';
import { applyStoreKey } from './storeCipher.ts';
import { classify, StoreError } from './storeError.ts';
import { ROOM_ID, ROOM_ID_RULE } from '../shared/schema/limits.ts';
import { checkUpdate } from '../shared/scene/remote.ts';
import {
  commentsToCsv,
  commentsToJson,
  type ExportedComment,
} from '../shared/scene/commentsExport.ts';

/** Migration k takes the schema from version k to k + 1. Never edit a released one. */
export const MIGRATIONS: readonly string[] = [
  `CREATE TABLE updates (
     seq INTEGER PRIMARY KEY AUTOINCREMENT,
     room TEXT NOT NULL,
     bytes BLOB NOT NULL,
     created INTEGER NOT NULL
   ) STRICT;
   CREATE INDEX updates_room ON updates (room, seq);`,
  `CREATE TABLE comments (
     room TEXT NOT NULL,
     id TEXT NOT NULL,
     author TEXT NOT NULL,
     text TEXT NOT NULL,
     time INTEGER NOT NULL,
     phase REAL NOT NULL,
     parent TEXT,
     anchor TEXT,
     PRIMARY KEY (room, id)
   ) STRICT;
   CREATE INDEX comments_time ON comments (room, time);`,
  // The key whose signature the row's version verified under (null: an unsigned comment).
  `ALTER TABLE comments ADD COLUMN author_key TEXT;`,
];

/** Rows a room's log may reach before it is merged (a review session writes a few hundred). */
export const DEFAULT_COMPACT_AFTER_ROWS = 500;

export { StoreError };

/** A comment as the table holds it (and as it is exported). */
export type StoredComment = ExportedComment;

export interface Store {
  readonly path: string;
  /** Append one update (durable when this returns); returns its sequence number. */
  append(room: string, update: Uint8Array): number;
  /** The room's document as one update (all rows merged); empty document when none. */
  load(room: string): Uint8Array;
  /** Merge the room's rows into one, in one transaction. */
  compact(room: string): { rowsBefore: number; rowsAfter: number };
  rows(room: string): number;
  /** The rooms the log holds, sorted. */
  rooms(): string[];
  comments(room: string): StoredComment[];
  search(room: string, text: string): StoredComment[];
  exportComments(room: string, format: 'csv' | 'json'): string;
  integrity(): string;
  close(): void;
}

export function openStore(
  path: string,
  opts: {
    readonly?: boolean;
    /** Tests: cap the file (SQLite's SQLITE_FULL). */ maxPageCount?: number;
    /**
     * The log compacts itself: a room with more rows than this is merged into one row when the
     * store opens, and again each time appends take it past this.
     */
    compactAfterRows?: number;
    /** The file's 32-byte SQLCipher key (storeCipher.ts); none: a plain SQLite file. */
    key?: Uint8Array;
  } = {},
): Store {
  const compactAfter = Math.max(2, opts.compactAfterRows ?? DEFAULT_COMPACT_AFTER_ROWS);
  let db: Database.Database | undefined;
  try {
    db = new Database(path, { readonly: !!opts.readonly, fileMustExist: !!opts.readonly });
    if (opts.key) applyStoreKey(db, opts.key, path);
    if (!opts.readonly) {
      db.pragma('journal_mode = WAL');
      db.pragma('synchronous = FULL');
    }
    db.pragma('foreign_keys = ON');
    if (!opts.readonly) migrate(db);
    if (opts.maxPageCount) db.pragma(`max_page_count = ${Math.floor(opts.maxPageCount)}`);
  } catch (e) {
    db?.close(); // a file refused at its key was not written to: it stays as it was
    throw classify(e, path);
  }
  const insert = db.prepare('INSERT INTO updates (room, bytes, created) VALUES (?, ?, ?)');
  const selectRoom = db.prepare('SELECT seq, bytes FROM updates WHERE room = ? ORDER BY seq');
  const countRoom = db.prepare('SELECT count(*) AS n FROM updates WHERE room = ?');
  const deleteUpTo = db.prepare('DELETE FROM updates WHERE room = ? AND seq <= ?');
  const upsertComment = db.prepare(
    `INSERT INTO comments (room, id, author, text, time, phase, parent, anchor, author_key)
     VALUES (@room, @id, @author, @text, @time, @phase, @parent, @anchor, @authorKey)
     ON CONFLICT (room, id) DO UPDATE SET author = excluded.author, text = excluded.text,
       time = excluded.time, phase = excluded.phase, parent = excluded.parent,
       anchor = excluded.anchor, author_key = excluded.author_key`,
  );
  const deleteComments = db.prepare('DELETE FROM comments WHERE room = ? AND id = ?');
  const listComments = db.prepare('SELECT * FROM comments WHERE room = ? ORDER BY time, id');
  const docs = new Map<string, Y.Doc>();

  const checkRoom = (room: unknown): string => {
    if (typeof room !== 'string' || !ROOM_ID.test(room))
      throw new StoreError(`room id: ${ROOM_ID_RULE}`, 'invalid');
    return room;
  };
  /** The room's live document, loaded from the log once. */
  const docOf = (room: string) => {
    let d = docs.get(room);
    if (!d) {
      d = new Y.Doc();
      const rows = selectRoom.all(room) as { bytes: Buffer }[];
      if (rows.length) Y.applyUpdate(d, Y.mergeUpdates(rows.map((r) => new Uint8Array(r.bytes))));
      docs.set(room, d);
    }
    return d;
  };
  /**
   * What the comments table holds per room (id → its row's JSON and the key it verified
   * under), so a write touches only what changed and knows which rows are signed.
   */
  const tableOf = new Map<string, Map<string, { key: string; signedBy: string | null }>>();
  const table = (room: string) => {
    let t = tableOf.get(room);
    if (!t) {
      t = new Map(
        (listComments.all(room) as Row[]).map((r) => [
          r.id,
          { key: JSON.stringify(rowOf(r.id, fromRow(r))), signedBy: r.author_key ?? null },
        ]),
      );
      tableOf.set(room, t);
    }
    return t;
  };
  /** The row of one comment, as the table holds it. */
  const rowOf = (
    id: string,
    c: Pick<Comment, 'author' | 'text' | 'time' | 'phase' | 'parent' | 'anchor'>,
  ) => ({
    id,
    author: c.author,
    text: c.text,
    time: Math.round(c.time),
    phase: c.phase,
    parent: c.parent,
    anchor: c.anchor,
  });
  /**
   * Bring the rows of the comments `ids` up to the document (inside the caller's transaction),
   * by the window's rule (commentsSection.ts): each comment as its author last signed it. A
   * version that does not verify is not written (the row keeps the last signed one); an
   * unsigned comment is written only where no signed version was; a signed row leaves the
   * table only by its author's signed tombstone, not by someone removing it.
   */
  const materialize = (room: string, doc: Y.Doc, ids: Iterable<string>) => {
    const t = table(room);
    for (const id of ids) {
      const c = readComment(doc, id);
      const held = t.get(id);
      const a = c ? verifyCommentSync(id, c) : null;
      if (!c || a === 'forged' || (a === 'unsigned' && held?.signedBy)) {
        if (!c && held && !held.signedBy && t.delete(id)) deleteComments.run(room, id);
        continue;
      }
      // A deleted comment (its author's tombstone) leaves the table: search and export skip it.
      if (c.status === 'deleted') {
        if (t.delete(id)) deleteComments.run(room, id);
        continue;
      }
      const row = rowOf(id, c);
      const key = JSON.stringify(row);
      const signedBy = a === 'verified' ? c.authorKey : null;
      if (held?.key === key && held.signedBy === signedBy) continue;
      upsertComment.run({
        ...row,
        room,
        anchor: row.anchor ? JSON.stringify(row.anchor) : null,
        authorKey: signedBy,
      });
      t.set(id, { key, signedBy });
    }
  };
  /** Apply an update to the live document; the ids of the comments it touched. */
  const applyTracked = (doc: Y.Doc, update: Uint8Array): Set<string> => {
    const ids = new Set<string>();
    const cs = doc.getMap('comments');
    const seen = (events: Y.YEvent<Y.AbstractType<unknown>>[]) => {
      for (const ev of events)
        if (ev.target === cs) for (const k of (ev as Y.YMapEvent<unknown>).keysChanged) ids.add(k);
        else if (typeof ev.path[0] === 'string') ids.add(ev.path[0]);
    };
    cs.observeDeep(seen);
    try {
      Y.applyUpdate(doc, update);
    } finally {
      cs.unobserveDeep(seen);
    }
    return ids;
  };

  /** Rows per room as appends see them, so a long session compacts without a count query. */
  const rowCounts = new Map<string, number>();
  const compact = (room: string) => {
    try {
      const r = db.transaction(() => {
        const rows = selectRoom.all(room) as { seq: number; bytes: Buffer }[];
        if (rows.length <= 1) return { rowsBefore: rows.length, rowsAfter: rows.length };
        const merged = Y.mergeUpdates(rows.map((r) => new Uint8Array(r.bytes)));
        insert.run(room, Buffer.from(merged), Date.now());
        deleteUpTo.run(room, rows.at(-1)!.seq);
        return { rowsBefore: rows.length, rowsAfter: 1 };
      })();
      rowCounts.set(room, r.rowsAfter);
      return r;
    } catch (e) {
      throw classify(e);
    }
  };
  /** Compact a room whose log has grown past the threshold; a failure loses nothing. */
  const compactIfLong = (room: string) => {
    const n = rowCounts.get(room) ?? (countRoom.get(room) as { n: number }).n;
    rowCounts.set(room, n);
    if (n <= compactAfter) return;
    try {
      compact(room);
    } catch {
      /* the log is intact (one transaction); it compacts at the next chance */
    }
  };
  if (!opts.readonly)
    for (const { room } of db
      .prepare('SELECT room FROM updates GROUP BY room HAVING count(*) > ?')
      .all(compactAfter) as { room: string }[])
      compactIfLong(room);

  const appendTx = db.transaction((room: string, update: Uint8Array, doc: Y.Doc) => {
    const { lastInsertRowid } = insert.run(room, Buffer.from(update), Date.now());
    materialize(room, doc, applyTracked(doc, update));
    return Number(lastInsertRowid);
  });

  return {
    path,
    append(roomIn, update) {
      const room = checkRoom(roomIn);
      // Decoded whole before anything is written or applied: a refused update changes nothing.
      const why = checkUpdate(update);
      if (why) throw new StoreError(why, 'invalid');
      const live = docOf(room);
      table(room);
      try {
        const seq = appendTx(room, update, live);
        const n = rowCounts.get(room);
        if (n !== undefined) rowCounts.set(room, n + 1);
        compactIfLong(room);
        return seq;
      } catch (e) {
        // Rolled back on disk; the live document and the table cache may be ahead: drop both.
        docs.delete(room);
        tableOf.delete(room);
        live.destroy();
        throw e instanceof StoreError ? e : classify(e);
      }
    },
    load(roomIn) {
      return Y.encodeStateAsUpdate(docOf(checkRoom(roomIn)));
    },
    compact: (roomIn) => compact(checkRoom(roomIn)),
    rows: (room) => (countRoom.get(checkRoom(room)) as { n: number }).n,
    rooms: () =>
      (
        db.prepare('SELECT DISTINCT room FROM updates ORDER BY room').all() as { room: string }[]
      ).map((r) => r.room),
    comments: (room) => (listComments.all(checkRoom(room)) as Row[]).map(fromRow),
    search(room, text) {
      if (typeof text !== 'string' || text.length > 200)
        throw new StoreError('search text: at most 200 characters', 'invalid');
      const like = `%${text.replace(/[\\%_]/g, (c) => `\\${c}`)}%`;
      return (
        db
          .prepare(
            "SELECT * FROM comments WHERE room = ? AND (text LIKE ? ESCAPE '\\' OR author LIKE ? ESCAPE '\\') ORDER BY time, id",
          )
          .all(checkRoom(room), like, like) as Row[]
      ).map(fromRow);
    },
    exportComments(room, format) {
      const list = (listComments.all(checkRoom(room)) as Row[]).map(fromRow);
      return format === 'json' ? commentsToJson(list) : commentsToCsv(list);
    },
    integrity: () => db.pragma('integrity_check', { simple: true }) as string,
    close() {
      for (const d of docs.values()) d.destroy();
      db.close();
    },
  };
}

/** A comment's row: its room, and the anchor as JSON text. */
type Row = Omit<StoredComment, 'anchor'> & {
  room: string;
  anchor: string | null;
  author_key?: string | null;
};
const fromRow = (r: Row): StoredComment => ({
  id: r.id,
  author: r.author,
  text: r.text,
  time: r.time,
  phase: r.phase,
  parent: r.parent,
  anchor: r.anchor ? (JSON.parse(r.anchor) as [number, number, number]) : null,
});

function migrate(db: Database.Database) {
  const version = db.pragma('user_version', { simple: true }) as number;
  if (version > MIGRATIONS.length)
    throw new StoreError(
      `the store was written by a newer Atrium (schema ${version}, this one knows ${MIGRATIONS.length})`,
      'invalid',
    );
  for (let v = version; v < MIGRATIONS.length; v++)
    db.transaction(() => {
      db.exec(MIGRATIONS[v]!);
      db.pragma(`user_version = ${v + 1}`);
    })();
}
