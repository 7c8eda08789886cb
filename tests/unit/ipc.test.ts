/**
 * The IPC contract: every handler refuses a foreign sender and malformed arguments (wrong
 * types, wrong arity, huge strings, `__proto__` keys, room ids that try to escape) before it
 * touches the store — checked against a real SQLite store, whose rows stay as they were. The
 * preload exposes one function per channel and nothing else.
 */
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import { CHANNELS, bridgeName, type Channel } from '../../app/shared/ipc.ts';
import { createHandlers, type IpcCaller } from '../../app/main/ipc.ts';
import { openStore } from '../../app/main/store.ts';
import { openLibrary } from '../../app/main/library.ts';
import { addComment } from '../../app/shared/scene/sceneDoc.ts';
import { plainComment } from '../support/comments.ts';
import { part10 } from '../support/part10.ts';

const dir = mkdtempSync(join(tmpdir(), 'atrium-ipc-'));
afterAll(() => rmSync(dir, { recursive: true, force: true }));
const store = openStore(join(dir, 'store.sqlite'));
const library = openLibrary(join(dir, 'library'));
const savedReports: string[] = [];
const handlers = createHandlers({
  store,
  library,
  recent: () => ['phantom'],
  saveReport: async (html) => (savedReports.push(html), '/chosen/plan-report.html'),
});
const ID = 'ab'.repeat(32);
const libraryFiles = () => JSON.stringify(library.list());
const app: IpcCaller = { senderFrame: { url: 'atrium://app/index.html', parent: null } };
const doc = new Y.Doc();
addComment(doc, plainComment('A', 'kept'), 'me');
const update = Y.encodeStateAsUpdate(doc);

const valid: Record<Channel, unknown[]> = {
  'store:append': ['room1', update],
  'store:load': ['room1'],
  'store:compact': ['room1'],
  'comments:export': ['room1', 'csv'],
  'comments:search': ['room1', 'kept'],
  'study:recent': [],
  'library:list': [],
  'library:free': [],
  'library:read': [ID, 'manifest.json'],
  'library:keep': [ID, 'chunks/mr-000.gz', new Uint8Array([1, 2, 3])],
  'library:mark': [ID, 100, false],
  'library:remove': [ID],
  'report:save': ['<!doctype html><title>plan</title>'],
  // The PACS channels' own tests: tests/unit/pacsIpc.test.ts.
  'pacs:servers': [],
  'pacs:remember': ['https://pacs.example/dicom-web', { token: 'abc' }, 'session'],
  'pacs:forget': ['https://pacs.example/dicom-web'],
  'pacs:search': ['https://pacs.example/dicom-web', { patientName: 'DOE*' }],
  'pacs:series': ['https://pacs.example/dicom-web', '1.2.3'],
  'pacs:import': ['https://pacs.example/dicom-web', '1.2.3', ['1.2.3.4'], 'cine'],
  'pacs:source': ['https://pacs.example/dicom-web', '1.2.3', '1.2.3.4'],
  'pacs:store': [
    'https://pacs.example/dicom-web',
    '1.2.3',
    [{ name: 'sr.dcm', bytes: part10(), sopInstanceUid: '1.2.3.9' }],
  ],
  'import:cancel': [],
};

describe('IPC handlers', () => {
  it('serve the application window', async () => {
    expect(await handlers['store:append'](app, 'room1', update)).toBeGreaterThan(0);
    expect(await handlers['comments:search'](app, 'room1', 'kept')).toHaveLength(1);
    expect(await handlers['study:recent'](app)).toEqual(['phantom']);
    expect(await handlers['report:save'](app, '<!doctype html><p>plan</p>')).toBe(
      '/chosen/plan-report.html',
    );
    expect(savedReports).toEqual(['<!doctype html><p>plan</p>']);
  });

  it('keep fetched studies in the library folder, atomically, and remove them', async () => {
    expect(await handlers['library:keep'](app, ID, 'manifest.json', new Uint8Array([123]))).toBe(
      true,
    );
    await handlers['library:keep'](app, ID, 'chunks/mr-000.gz', new Uint8Array([1, 2]));
    await handlers['library:mark'](app, ID, 3, true);
    expect(Array.from((await handlers['library:read'](app, ID, 'chunks/mr-000.gz'))!)).toEqual([
      1, 2,
    ]);
    expect(await handlers['library:read'](app, ID, 'chunks/us-000.gz')).toBeNull();
    expect((await handlers['library:list'](app)).map((k) => [k.identity, k.complete])).toEqual([
      [{ id: ID, bytes: 3 }, true],
    ]);
    expect(await handlers['library:free'](app)).toBeGreaterThan(0);
    await handlers['library:remove'](app, ID);
    expect(await handlers['library:list'](app)).toEqual([]);
  });

  it('refuse every foreign sender on every channel, with no side effect', async () => {
    const rows = store.rows('room1');
    const kept = libraryFiles();
    const foreign: IpcCaller[] = [
      { senderFrame: null },
      { senderFrame: { url: 'https://evil.example/index.html', parent: null } },
      { senderFrame: { url: 'file:///etc/passwd', parent: null } },
      { senderFrame: { url: 'atrium://app.evil/index.html', parent: null } },
      { senderFrame: { url: 'atrium://app/index.html', parent: {} } }, // a subframe
      { senderFrame: { url: 'not a url', parent: null } },
    ];
    for (const c of CHANNELS)
      for (const f of foreign)
        await expect(
          handlers[c](f, ...valid[c]),
          `${c} from ${f.senderFrame?.url}`,
        ).rejects.toThrow(/refused/);
    expect(store.rows('room1')).toBe(rows);
    expect(libraryFiles()).toBe(kept);
  });

  it('refuse malformed arguments on every channel, with no side effect', async () => {
    const rows = store.rows('room1');
    const hostile = JSON.parse('{"__proto__": {"polluted": true}, "length": 3}') as unknown;
    const bad: [Channel, unknown[]][] = [
      ['store:append', ['room1']],
      ['store:append', ['room1', update, 'extra']],
      ['store:append', ['room1', Array.from(update)]],
      ['store:append', ['room1', hostile]],
      ['store:append', ['room1', Buffer.from(update)]],
      ['store:append', ['room1', new Uint8Array(2 * 1024 * 1024)]],
      ['store:append', ['../../etc/passwd', update]],
      ['store:append', ['x'.repeat(10_000), update]],
      ['store:append', [{ toString: () => 'room1' }, update]],
      ['store:load', [42]],
      ['store:load', ['room/1']],
      ['store:compact', [null]],
      ['comments:export', ['room1', 'xml']],
      ['comments:export', ['room1', { format: 'csv' }]],
      ['comments:search', ['room1', 'x'.repeat(1_000_000)]],
      ['comments:search', ['room1', ['kept']]],
      ['study:recent', ['anything']],
      ['library:read', ['../../etc', 'manifest.json']],
      ['library:read', [ID, '../../../etc/passwd']],
      ['library:read', [ID, 'chunks/../../x.gz']],
      ['library:keep', [ID, 'kept.json', new Uint8Array(1)]],
      ['library:keep', [ID, 'chunks/a.gz', [1, 2]]],
      ['library:keep', [ID.toUpperCase(), 'chunks/a.gz', new Uint8Array(1)]],
      ['library:mark', [ID, -1, true]],
      ['library:mark', [ID, 10, 'yes']],
      ['library:remove', ['..']],
      ['library:list', [1]],
      ['report:save', ['not html']],
      ['report:save', [{ html: '<!doctype html>' }]],
      ['report:save', ['<!doctype html>' + 'x'.repeat(64 * 1024 * 1024)]],
    ];
    const kept = libraryFiles();
    for (const [c, args] of bad)
      await expect(
        handlers[c](app, ...args),
        `${c} ${String(args[0]).slice(0, 20)}`,
      ).rejects.toThrow();
    expect(store.rows('room1')).toBe(rows);
    expect(libraryFiles()).toBe(kept);
    expect(savedReports).toHaveLength(1); // only the valid one, from the test above
    expect(({} as Record<string, unknown>).polluted).toBeUndefined();
  });

  it('the preload exposes one function per channel and never ipcRenderer', () => {
    const src = readFileSync('app/preload/preload.ts', 'utf8');
    expect(src).toMatch(/exposeInMainWorld\('atriumHost'/);
    expect(src).not.toMatch(/exposeInMainWorld\([^)]*ipcRenderer\b/);
    expect(CHANNELS.map(bridgeName)).toEqual([
      'storeAppend',
      'storeLoad',
      'storeCompact',
      'commentsExport',
      'commentsSearch',
      'studyRecent',
      'libraryList',
      'libraryFree',
      'libraryRead',
      'libraryKeep',
      'libraryMark',
      'libraryRemove',
      'reportSave',
      'pacsServers',
      'pacsRemember',
      'pacsForget',
      'pacsSearch',
      'pacsSeries',
      'pacsImport',
      'pacsSource',
      'pacsStore',
      'importCancel',
    ]);
    for (const c of CHANNELS) expect(c).toMatch(/^[a-z]+:[a-z]+$/);
  });
});
