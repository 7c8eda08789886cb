/**
 * The local store against real SQLite files: migrations (one before/after test each), the update
 * log and its compaction, comments materialized for search and export, bad input refused whole,
 * disk-full and read-only reported with nothing lost, kill -9 of a writer process at random
 * moments (hundreds of cycles), and two stores that edit one room offline across restarts and
 * then merge.
 */
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
import Database from 'better-sqlite3';
import * as Y from 'yjs';
import { MIGRATIONS, openStore, StoreError } from '../../app/main/store.ts';
import {
  addComment,
  readScene,
  restoreComment,
  setOccluder,
  setPlayback,
} from '../../app/shared/scene/sceneDoc.ts';
import { commentIdFor, newIdentity, signComment } from '../../app/shared/trust/authorship.ts';
import { runDurability } from '../support/durability.ts';
import { budgeted, TEST_SEED } from '../support/budget.ts';

const dir = mkdtempSync(join(tmpdir(), 'atrium-store-'));
afterAll(() => rmSync(dir, { recursive: true, force: true }));
let n = 0;
const fresh = () => join(dir, `s${n++}.sqlite`);
let clock = 0;
const comment = (text: string, parent: string | null = null) => ({
  author: 'Dr A',
  text,
  time: 1_800_000_000_000 + ++clock,
  phase: 3,
  anchor: [1, 2, 3] as [number, number, number],
  camera: null,
  parent,
});
/** A document whose updates go to a store, as the main process does for the renderer. */
function tracked(store: ReturnType<typeof openStore>, room: string) {
  const doc = new Y.Doc();
  Y.applyUpdate(doc, store.load(room), 'load');
  doc.on('update', (u: Uint8Array, origin: unknown) => {
    if (origin !== 'load') store.append(room, u);
  });
  return doc;
}

describe('store', () => {
  it('each migration takes the schema from version k to k + 1', () => {
    const path = fresh();
    for (let k = 0; k < MIGRATIONS.length; k++) {
      const db = new Database(path);
      const before = db.pragma('user_version', { simple: true });
      const schema = () =>
        (db.prepare('SELECT sql FROM sqlite_master ORDER BY name').all() as { sql: string }[])
          .map((t) => t.sql)
          .join('\n');
      const schemaBefore = schema();
      expect(before).toBe(k);
      db.exec(MIGRATIONS[k]!);
      db.pragma(`user_version = ${k + 1}`);
      expect(schema()).not.toBe(schemaBefore); // each migration changes the schema
      // STRICT: a value of the wrong type is refused.
      const strict = db
        .prepare("SELECT sql FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'")
        .all() as { sql: string }[];
      expect(strict.every((t) => /STRICT\s*$/.test(t.sql))).toBe(true);
      db.close();
    }
    // openStore on a migrated file changes nothing; on a newer one it refuses.
    openStore(path).close();
    const db = new Database(path);
    expect(db.pragma('user_version', { simple: true })).toBe(MIGRATIONS.length);
    db.pragma(`user_version = ${MIGRATIONS.length + 1}`);
    db.close();
    expect(() => openStore(path)).toThrow(/newer Atrium/);
    const db2 = new Database(fresh());
    db2.exec(MIGRATIONS[0]!);
    expect(() =>
      db2.prepare('INSERT INTO updates (room, bytes, created) VALUES (?, ?, ?)').run('r', 'x', 'y'),
    ).toThrow(/cannot store/);
    db2.close();
  });

  it('WAL with synchronous=FULL; the log, compaction and a rebuild all give the live document', () => {
    const path = fresh();
    const store = openStore(path);
    const db = new Database(path);
    expect(db.pragma('journal_mode', { simple: true })).toBe('wal');
    db.close();
    const doc = tracked(store, 'room1');
    for (let i = 0; i < 50; i++) setOccluder(doc, { position: [i, 0, 0] }, 'me');
    const id = addComment(doc, comment('rim'), 'me');
    setPlayback(doc, { bpm: 88 }, 'me');
    expect(store.rows('room1')).toBe(52);
    const live = Y.encodeStateAsUpdate(doc);
    const fromLog = new Y.Doc();
    Y.applyUpdate(fromLog, store.load('room1'));
    expect(readScene(fromLog).state).toEqual(readScene(doc).state);
    expect(store.compact('room1')).toEqual({ rowsBefore: 52, rowsAfter: 1 });
    store.close();
    const again = openStore(path);
    const rebuilt = new Y.Doc();
    Y.applyUpdate(rebuilt, again.load('room1'));
    expect(readScene(rebuilt).state).toEqual(readScene(doc).state);
    expect(Y.encodeStateVector(rebuilt)).toEqual(Y.encodeStateVector(doc));
    expect(again.comments('room1').map((c) => c.id)).toEqual([id]);
    expect(live.length).toBeGreaterThan(0);
    again.close();
  });

  it('compacts its log by itself: on open past the threshold, and as appends pass it', () => {
    const path = fresh();
    // Written by a store that never compacts (a threshold above what is written).
    const big = openStore(path, { compactAfterRows: 10_000 });
    const doc = tracked(big, 'long');
    for (let i = 0; i < 40; i++) setOccluder(doc, { position: [i, 0, 0] }, 'me');
    const id = addComment(doc, comment('kept through compaction'), 'me');
    expect(big.rows('long')).toBe(41);
    big.close();
    // Opened with a threshold of 25 rows: merged to one row on open, the document the same.
    const store = openStore(path, { compactAfterRows: 25 });
    expect(store.rows('long')).toBe(1);
    const back = new Y.Doc();
    Y.applyUpdate(back, store.load('long'));
    expect(readScene(back).state).toEqual(readScene(doc).state);
    // Appends past the threshold merge again, with nothing lost.
    const again = tracked(store, 'long');
    for (let i = 0; i < 30; i++) setOccluder(again, { position: [100 + i, 0, 0] }, 'me');
    expect(store.rows('long')).toBeLessThanOrEqual(25);
    expect(store.rows('long')).toBeGreaterThanOrEqual(1);
    store.close();
    const reopened = openStore(path, { compactAfterRows: 25 });
    const last = new Y.Doc();
    Y.applyUpdate(last, reopened.load('long'));
    expect(readScene(last).state.occluder.position[0]).toBe(129);
    expect(reopened.comments('long').map((c) => c.id)).toEqual([id]);
    // The file on disk holds what the store says (a real SQLite file, read independently).
    const db = new Database(path, { readonly: true });
    expect(
      (db.prepare("SELECT count(*) AS n FROM updates WHERE room = 'long'").get() as { n: number })
        .n,
    ).toBe(reopened.rows('long'));
    db.close();
    reopened.close();
  });

  it('materializes comments for search and export (CSV quoted, formulas neutralised)', () => {
    const store = openStore(fresh());
    const doc = tracked(store, 'room2');
    const a = addComment(doc, comment('Aortic rim deficient, "3 mm"'), 'me');
    addComment(doc, comment('=HYPERLINK("http://x")', a), 'me');
    addComment(doc, comment('\t=1+2', a), 'me');
    addComment(doc, comment('\r-3+cmd', a), 'me');
    addComment(doc, comment('  @SUM(A1)', a), 'me');
    expect(store.search('room2', 'aortic').map((c) => c.id)).toEqual([a]);
    expect(store.search('room2', '100%')).toEqual([]);
    const csv = store.exportComments('room2', 'csv');
    expect(csv).toContain('"Aortic rim deficient, ""3 mm"""');
    expect(csv).toContain(`"'=HYPERLINK(""http://x"")"`);
    for (const cell of ['"\'\t=1+2"', '"\'\r-3+cmd"', '"\'  @SUM(A1)"'])
      expect(csv).toContain(cell);
    // The phase as the app shows it ("phase 4" for the document's phase 3).
    expect(csv.split('\r\n')[1]!.split(',')[3]).toBe('"4"');
    const json = JSON.parse(store.exportComments('room2', 'json')) as { parent: string | null }[];
    expect(json.map((c) => c.parent)).toEqual([null, a, a, a, a]);
    doc.getMap('comments').delete(a);
    expect(store.comments('room2').length).toBe(4);
    store.close();
  });

  it('the comments table holds what the window shows: each comment as its author last signed it', async () => {
    const store = openStore(fresh());
    const doc = tracked(store, 'room5');
    const me = await newIdentity();
    const signedId = await commentIdFor(me.publicKey);
    const signed = await signComment(me, signedId, comment('Signed by its author'));
    restoreComment(doc, signedId, signed, 'me');
    addComment(doc, comment('Unsigned, from before signatures'), 'me');
    const rows = () => Object.fromEntries(store.comments('room5').map((c) => [c.text, c.author]));
    expect(rows()).toEqual({
      'Signed by its author': 'Dr A',
      'Unsigned, from before signatures': 'Dr A',
    });
    // An insider's edit that its author did not sign, and an unsigned overwrite: not written.
    restoreComment(doc, signedId, { ...signed, text: 'FORGED-CANARY', author: 'Dr A' }, 'evil');
    restoreComment(
      doc,
      signedId,
      { ...signed, text: 'UNSIGNED-CANARY', authorKey: null, sig: null },
      'evil',
    );
    expect(Object.keys(rows())).toContain('Signed by its author');
    // Someone removing the signed comment does not remove it; its author's signed edit does change it.
    doc.getMap('comments').delete(signedId);
    expect(Object.keys(rows())).toContain('Signed by its author');
    const edited = await signComment(me, signedId, {
      ...comment('Edited by its author'),
      edited: 1_800_000_009_000,
    });
    restoreComment(doc, signedId, edited, 'me');
    expect(Object.keys(rows()).sort()).toEqual([
      'Edited by its author',
      'Unsigned, from before signatures',
    ]);
    for (const format of ['csv', 'json'] as const) {
      const out = store.exportComments('room5', format);
      expect(out).not.toContain('FORGED-CANARY');
      expect(out).not.toContain('UNSIGNED-CANARY');
    }
    expect(store.search('room5', 'CANARY')).toEqual([]);
    // And so after a restart (the key each row verified under is kept with it).
    store.close();
    const again = openStore(store.path);
    const d2 = tracked(again, 'room5');
    restoreComment(d2, signedId, { ...edited, text: 'FORGED-CANARY' }, 'evil');
    expect(
      again
        .comments('room5')
        .map((c) => c.text)
        .sort(),
    ).toEqual(['Edited by its author', 'Unsigned, from before signatures']);
    again.close();
  });

  it('refuses bad input whole; disk-full and read-only are reported and lose nothing', () => {
    const path = fresh();
    const store = openStore(path);
    const doc = tracked(store, 'room3');
    addComment(doc, comment('kept'), 'me');
    const before = store.load('room3');
    const good = Y.encodeStateAsUpdate(doc);
    for (const bad of [
      good.subarray(0, good.length - 3),
      new Uint8Array([0xff, 0xff, 0xff, 0xff, 0xff, 0x01]),
      new Uint8Array(2 * 1024 * 1024),
    ])
      expect(() => store.append('room3', bad)).toThrow(StoreError);
    expect(() => store.append('../etc', good)).toThrow(/room id/);
    expect(() => store.append('room3', 'x' as unknown as Uint8Array)).toThrow(/not bytes/);
    expect(store.load('room3')).toEqual(before);
    expect(store.rows('room3')).toBe(1);
    store.close();

    // Disk full: SQLite's own SQLITE_FULL, reached by capping the database's page count.
    const raw = new Database(path);
    const pages = raw.pragma('page_count', { simple: true }) as number;
    raw.close();
    const s2 = openStore(path, { maxPageCount: pages + 1 });
    const huge = new Y.Doc();
    huge.getText('t').insert(0, 'x'.repeat(900_000));
    expect(() => s2.append('room3', Y.encodeStateAsUpdate(huge))).toThrow(/disk is full/);
    expect(s2.load('room3')).toEqual(before);
    expect(s2.integrity()).toBe('ok');
    s2.close();

    const ro = openStore(path, { readonly: true });
    expect(() => ro.append('room3', Y.encodeStateAsUpdate(huge))).toThrow(/read-only/);
    expect(ro.load('room3')).toEqual(before);
    ro.close();
  });

  // 20 cycles at budget 1, 200 at budget 10 (npm run test:extensive); the moments are drawn
  // from the run's seed.
  const cycles = budgeted(20, 2_000);
  it(`kill -9 of the writer at random moments loses no acknowledged comment (${cycles} cycles, seed ${TEST_SEED})`, async () => {
    const r = await runDurability(cycles, join(dir, 'kill'), TEST_SEED);
    expect(r.acknowledged).toBeGreaterThan(cycles);
    expect(r).toMatchObject({ lost: 0, integrityFailures: 0, tableMismatches: 0 });
  }, 300_000);

  it('two stores edit one room offline across restarts, then merge: nothing lost or duplicated', () => {
    const pa = fresh(),
      pb = fresh();
    const room = 'sharedRoom';
    // Both start from the same document (a synced session).
    let sa = openStore(pa);
    let da = tracked(sa, room);
    addComment(da, comment('before the flight'), 'a');
    let sb = openStore(pb);
    sb.append(room, sa.load(room));
    // Offline, each edits across two restarts.
    for (let session = 0; session < 2; session++) {
      addComment(da, comment(`A offline ${session}`), 'a');
      setOccluder(da, { position: [session, 1, 2] }, 'a');
      sa.close();
      sa = openStore(pa);
      da = tracked(sa, room);
      let db = tracked(sb, room);
      addComment(db, comment(`B offline ${session}`), 'b');
      setPlayback(db, { bpm: 60 + session }, 'b');
      sb.close();
      sb = openStore(pb);
      db = tracked(sb, room);
      db.destroy();
    }
    // Back online: the sync protocol exchanges what each lacks (state vectors), stored by each.
    const docA = new Y.Doc(),
      docB = new Y.Doc();
    Y.applyUpdate(docA, sa.load(room));
    Y.applyUpdate(docB, sb.load(room));
    sa.append(room, Y.encodeStateAsUpdate(docB, Y.encodeStateVector(docA)));
    sb.append(room, Y.encodeStateAsUpdate(docA, Y.encodeStateVector(docB)));
    // Again, as a reconnect would: idempotent.
    sb.append(room, Y.encodeStateAsUpdate(docA));
    const final = [sa, sb].map((s) => {
      const d = new Y.Doc();
      Y.applyUpdate(d, s.load(room));
      return readScene(d).state;
    });
    expect(final[1]).toEqual(final[0]);
    const texts = sa
      .comments(room)
      .map((c) => c.text)
      .sort();
    expect(texts).toEqual(
      ['A offline 0', 'A offline 1', 'B offline 0', 'B offline 1', 'before the flight'].sort(),
    );
    expect(sb.comments(room)).toEqual(sa.comments(room));
    expect(final[0]!.playback.bpm).toBe(61);
    expect(final[0]!.occluder.position).toEqual([1, 1, 2]);
    sa.close();
    sb.close();
  });
});
