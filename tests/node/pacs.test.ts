/**
 * The desktop's Open from PACS, main's side (app/main/pacs.ts, issue 32), through the IPC
 * handlers the page calls (sender and arguments checked), against a real PACS: Debian's Orthanc
 * with its DICOMweb plugin (tests/support/orthanc.ts) seeded with the DICOMweb tests' cine
 * (tests/support/testCine.ts), one open and one with a user (HTTP basic, 401 without it). The
 * credentials are kept by the real store over a real file, sealed by a real AES-256-GCM cipher
 * standing in for the OS keychain (tests/support/testKeychain.ts; Electron's safeStorage cannot
 * run here); the import runs on the real import thread and opens through the real menu
 * commands (dialogs answered by the test, a real SQLite store).
 *
 * Asserted: search and series (with frames) as the page gets them; the locked Orthanc asks for
 * credentials in the app's words, refuses wrong ones without showing them, and answers once the
 * right ones are stored — the page never sends them again, the file never holds them; an import
 * of the chosen series from the locked Orthanc lands where File ▸ Import's land (the folder the
 * dialog gave, opened, in Open Recent) with the source UIDs and no patient, progress reported
 * throughout; a wrong choice or wrong credentials fail before the folder is asked for; and a
 * Cancel mid-retrieve (a forwarder in front of Orthanc holds the body halfway, so the moment
 * is the test's, never a sleep) leaves nothing at the folder and keeps the instances that
 * arrived whole, so the same import asks Orthanc only for the rest, while a second import in
 * the meantime is told another runs.
 */
import { existsSync, mkdirSync, readdirSync, readFileSync, statSync, watch } from 'node:fs';
import { createServer, request as httpRequest, type Server } from 'node:http';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import { createCommands, type Dialogs } from '../../app/main/commands.ts';
import { createHandlers, type IpcCaller } from '../../app/main/ipc.ts';
import { openLibrary } from '../../app/main/library.ts';
import { createPacs } from '../../app/main/pacs.ts';
import { openPacsCredentials } from '../../app/main/pacsCredentials.ts';
import { openRecentStudies } from '../../app/main/recent.ts';
import { openStore, type Store } from '../../app/main/store.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { instanceFolder } from '../../preprocess/import/nodeInstanceStore.ts';
import type { Progress } from '../../preprocess/import/pipeline.ts';
import { tempDir } from '../support/importFixtures.ts';
import {
  dicomFiles,
  orthancMissing,
  startOrthanc,
  type OrthancProcess,
} from '../support/orthanc.ts';
import { refusal } from '../support/ipcCaller.ts';
import { testKeychain } from '../support/testKeychain.ts';
import { CINE_PATIENT, CINE_SERIES, CINE_STUDY, writeTestCine } from '../support/testCine.ts';

const missing = orthancMissing();
const { dir, remove } = tempDir();
const USER = { name: 'radiographer-3', password: 'right-Secret-4711' };
const WRONG = 'wrong-Secret-0815';
let open: OrthancProcess | null = null;
let locked: OrthancProcess | null = null;
let store: Store | null = null;
const app: IpcCaller = { senderFrame: { url: 'atrium://app/index.html', parent: null } };

// ---- a forwarder in front of the open Orthanc that can hold a series' body halfway ----
let forwarder: Server | null = null;
let forwardUrl = '';
const forwarded: string[] = [];
/** While set, a whole-series retrieve gets this many bytes of its body, then nothing more. */
let holdAfter: number | null = null;
function startForwarder(target: string) {
  forwarder = createServer((req, res) => {
    forwarded.push(req.url ?? '');
    const wholeSeries = /\/series\/[0-9.]+$/.test(req.url ?? '');
    const up = httpRequest(
      `${target}${req.url}`,
      { method: req.method, headers: req.headers },
      (r) => {
        res.writeHead(r.statusCode ?? 502, r.headers);
        const limit = wholeSeries ? holdAfter : null;
        if (limit === null) return void r.pipe(res);
        let sent = 0;
        r.on('data', (b: Buffer) => {
          if (sent < limit) res.write(b.subarray(0, limit - sent));
          sent += b.length; // the rest is held: the connection stays open, silent
        });
      },
    );
    req.pipe(up);
    res.on('close', () => up.destroy());
  });
  return new Promise<void>((ok) =>
    forwarder!.listen(0, '127.0.0.1', () => {
      const a = forwarder!.address();
      forwardUrl = `http://127.0.0.1:${typeof a === 'object' && a ? a.port : 0}/dicom-web`;
      ok();
    }),
  );
}

// ---- main's side as main.ts wires it: credentials, commands, PACS, handlers ----
const keepIn = join(dir, 'kept');
const kept = () => (existsSync(keepIn) ? readdirSync(keepIn) : []);
/** Resolves once `folder` holds `n` whole instances, on its watcher's events (never a sleep). */
function onDisk(folder: string, n: number) {
  return new Promise<void>((ok) => {
    const check = () => {
      if (readdirSync(folder).filter((f) => f.endsWith('.dcm')).length < n) return;
      w.close();
      ok();
    };
    const w = watch(folder, check);
    check();
  });
}
const keptInstances = () =>
  kept().flatMap((d) => readdirSync(join(keepIn, d)).filter((f) => f.endsWith('.dcm')));
const answers: { folder: string | null } = { folder: null };
const asked: { title: string; name: string }[] = [];
const shown: string[] = [];
const errors: string[] = [];
const progress: Progress[] = [];
let onProgress: ((p: Progress) => void) | null = null;
const credentialsFile = join(dir, 'userData', 'pacs-credentials.json');
let handlers: ReturnType<typeof createHandlers>;
let commands: ReturnType<typeof createCommands>;

function wire(s: Store) {
  const dialogs: Dialogs = {
    pickFolder: async () => null,
    savePath: async () => null,
    showError: (t, m) => errors.push(`${t}: ${m}`),
    pickPackageFolder: async (title, name) => (asked.push({ title, name }), answers.folder),
  };
  const recent = openRecentStudies(join(dir, 'userData', 'recent.json'));
  commands = createCommands({
    store: s,
    recent,
    dialogs,
    showStudy: (d) => shown.push(d),
    activeRoom: () => null,
  });
  const pacs = createPacs({
    credentials: openPacsCredentials(credentialsFile, testKeychain()),
    imports: commands,
    onProgress: (p) => (progress.push(p), onProgress?.(p)),
    keepIn,
  });
  handlers = createHandlers({
    store: s,
    library: openLibrary(join(dir, 'userData', 'library')),
    recent: () => recent.list().map((r) => r.label),
    pacs,
  });
}

let cineBytes = 0;
beforeAll(async () => {
  if (missing) return;
  const cine = join(dir, 'cine');
  writeTestCine(cine, {
    slices: 3,
    phases: 5,
    rows: 12,
    columns: 16,
    pixelSpacing: [1.25, 1.5],
    position: (z) => [0, 0, 7 * z],
    frameOfReferenceUid: '1.2.826.0.1.3680043.9.7777.1.0.1',
  });
  cineBytes = dicomFiles(cine).reduce((a, f) => a + statSync(f).size, 0);
  [open, locked] = await Promise.all([startOrthanc(), startOrthanc({ user: USER })]);
  expect(await open.seed(dicomFiles(cine))).toBe(15);
  expect(await locked.seed(dicomFiles(cine))).toBe(15);
  await startForwarder(open.url);
  mkdirSync(join(dir, 'userData'), { recursive: true });
  store = openStore(join(dir, 'userData', 'atrium.sqlite'));
  wire(store);
}, 120_000);
afterAll(async () => {
  forwarder?.closeAllConnections();
  await new Promise<void>((ok) => (forwarder ? forwarder.close(() => ok()) : ok()));
  await Promise.all([open?.stop(), locked?.stop()]);
  store?.close();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

describe('Open from PACS in main, against a real Orthanc', () => {
  it('search and series as the page gets them', async () => {
    expect(await handlers['pacs:servers'](app)).toEqual([]);
    const hits = await handlers['pacs:search'](app, open!.dicomWeb, { patientName: 'DOE*' });
    expect(hits).toEqual([
      {
        studyInstanceUid: CINE_STUDY,
        patientName: CINE_PATIENT.name,
        patientId: CINE_PATIENT.id,
        studyDate: expect.any(String),
        description: expect.any(String),
        modalities: ['MR'],
        series: 1,
        instances: 15,
      },
    ]);
    expect(await handlers['pacs:search'](app, open!.dicomWeb, { modality: 'US' })).toEqual([]);
    expect(await handlers['pacs:series'](app, `${open!.dicomWeb}/`, CINE_STUDY)).toEqual([
      {
        seriesInstanceUid: CINE_SERIES,
        modality: 'MR',
        number: 1,
        description: 'SA cine',
        instances: 15,
        frames: 15,
      },
    ]);
  });

  it('a locked Orthanc: asks for credentials, refuses wrong ones unshown, answers once they are stored', async () => {
    const url = locked!.dicomWeb;
    const ask = await refusal(handlers['pacs:search'](app, url, {}));
    expect(ask).toBe(
      `${url}: the study search: the server asks for credentials (401 Unauthorized): store credentials for this server`,
    );
    await handlers['pacs:remember'](app, url, { user: USER.name, password: WRONG }, 'keychain');
    for (const m of [
      await refusal(handlers['pacs:search'](app, url, { patientName: 'DOE*' })),
      await refusal(handlers['pacs:series'](app, url, CINE_STUDY)),
    ]) {
      expect(m).toMatch(new RegExp(`^${url}: .*the server refused these credentials \\(401`));
      expect(m).not.toContain(WRONG);
      expect(m).not.toContain(Buffer.from(`${USER.name}:${WRONG}`).toString('base64'));
    }
    // The right ones, stored in the keychain: the page names the server only from now on.
    expect(
      await handlers['pacs:remember'](
        app,
        url,
        { user: USER.name, password: USER.password },
        'keychain',
      ),
    ).toEqual({ server: url, kind: 'basic', kept: 'keychain' });
    const hits = await handlers['pacs:search'](app, url, { patientName: 'DOE*' });
    expect(hits.map((h) => h.studyInstanceUid)).toEqual([CINE_STUDY]);
    expect((await handlers['pacs:series'](app, url, CINE_STUDY))[0]!.frames).toBe(15);
    const file = readFileSync(credentialsFile, 'utf8');
    for (const secret of [USER.password, WRONG, USER.name]) expect(file).not.toContain(secret);
    expect(JSON.stringify(await handlers['pacs:servers'](app))).not.toContain(USER.password);
    // For this run only works too, and replaces the keychain's.
    await handlers['pacs:remember'](
      app,
      url,
      { user: USER.name, password: USER.password },
      'session',
    );
    expect(await handlers['pacs:search'](app, url, { patientId: CINE_PATIENT.id })).toHaveLength(1);
    expect(await handlers['pacs:servers'](app)).toEqual([
      { server: url, kind: 'basic', kept: 'session' },
    ]);
    await handlers['pacs:remember'](
      app,
      url,
      { user: USER.name, password: USER.password },
      'keychain',
    );
  });

  it('imports the chosen series from the locked Orthanc where File ▸ Import’s land, and opens it', async () => {
    const out = join(dir, 'from-pacs');
    answers.folder = out;
    progress.length = 0;
    const outcome = await handlers['pacs:import'](
      app,
      locked!.dicomWeb,
      CINE_STUDY,
      [CINE_SERIES],
      'SA cine 2024-01-02',
    );
    expect(outcome).toBe('opened');
    expect(asked.at(-1)).toEqual({
      title: 'Import from PACS: where to write the study package (a new folder)',
      name: 'SA cine 2024-01-02',
    });
    expect(shown).toEqual([out]);
    expect(await handlers['study:recent'](app)).toEqual(['from-pacs']);
    expect(errors).toEqual([]);
    expect(commands.isImporting()).toBe(false);
    // Progress through the retrieve, then the import, never back.
    expect(progress.some((p) => p.step === 'retrieve MR' && p.fraction > 0)).toBe(true);
    expect(progress.at(-1)).toEqual({ step: 'done', fraction: 1 });
    for (let i = 1; i < progress.length; i++)
      expect(progress[i]!.fraction).toBeGreaterThanOrEqual(progress[i - 1]!.fraction);
    const { manifest } = await openStudy(dirSource(out));
    expect(manifest.label).toBe('SA cine 2024-01-02');
    expect(manifest.source!.series).toEqual([
      expect.objectContaining({
        role: 'mr',
        studyInstanceUid: CINE_STUDY,
        seriesInstanceUid: CINE_SERIES,
      }),
    ]);
    const text = readFileSync(join(out, 'manifest.json'), 'utf8');
    for (const phi of [CINE_PATIENT.name, 'DOE', CINE_PATIENT.id]) expect(text).not.toContain(phi);
    expect(kept()).toEqual([]); // imported: nothing of the patient's kept
  });

  it('a wrong choice or wrong credentials fail before the folder is asked for; no folder, no import', async () => {
    const url = locked!.dicomWeb;
    const before = asked.length;
    answers.folder = join(dir, 'never');
    expect(await refusal(handlers['pacs:import'](app, url, CINE_STUDY, ['1.2.3.4'], ''))).toMatch(
      new RegExp(
        `^${url}: study ${CINE_STUDY}: series 1\\.2\\.3\\.4 is not in this study; its series: ${CINE_SERIES} \\(MR, series 1`,
      ),
    );
    expect(await refusal(handlers['pacs:import'](app, url, '1.2.3', [CINE_SERIES], ''))).toMatch(
      new RegExp(`^${url}: .*(no such study on the server|404)`),
    );
    await handlers['pacs:remember'](app, url, { user: USER.name, password: WRONG }, 'session');
    const m = await refusal(handlers['pacs:import'](app, url, CINE_STUDY, [CINE_SERIES], ''));
    expect(m).toMatch(/the server refused these credentials/);
    expect(m).not.toContain(WRONG);
    expect(asked.length).toBe(before);
    await handlers['pacs:forget'](app, url);
    expect(await handlers['pacs:servers'](app)).toEqual([]);
    // The dialog cancelled: nothing runs.
    answers.folder = null;
    expect(await handlers['pacs:import'](app, open!.dicomWeb, CINE_STUDY, [CINE_SERIES], '')).toBe(
      'no folder',
    );
    expect(asked.at(-1)!.name).toBe('atrium-study');
    expect(existsSync(join(dir, 'never'))).toBe(false);
  });

  it('Cancel mid-retrieve keeps what arrived whole; the same import then asks only for the rest', async () => {
    const out = join(dir, 'resumed');
    answers.folder = out;
    holdAfter = Math.floor(cineBytes / 2); // the body held halfway: about 7 of 15 instances
    let reached!: () => void;
    const halfway = new Promise<void>((ok) => (reached = ok));
    // The thread's own signal: five instances held (the retrieve is 0.3 of the bar).
    onProgress = (p) =>
      p.step === 'retrieve MR' && p.fraction >= 0.3 * (5 / 15) - 1e-9 && reached();
    const first = handlers['pacs:import'](app, forwardUrl, CINE_STUDY, [CINE_SERIES], 'resumed');
    await Promise.race([
      halfway,
      first.then((o) => Promise.reject(new Error(`the import ended (${o}) before halfway`))),
    ]);
    // …and three of them on disk (each renamed into place once whole): the folder's own events.
    await onDisk(instanceFolder(forwardUrl, CINE_STUDY, CINE_SERIES, keepIn), 3);
    expect(commands.isImporting()).toBe(true);
    expect(await handlers['pacs:import'](app, open!.dicomWeb, CINE_STUDY, [CINE_SERIES], '')).toBe(
      'busy',
    );
    expect(await commands.importStudy()).toBe(false); // File ▸ Import waits its turn too
    expect(await handlers['import:cancel'](app)).toBe(true);
    expect(await first).toBe('cancelled');
    expect(await handlers['import:cancel'](app)).toBe(false);
    expect(existsSync(out)).toBe(false);
    expect(readdirSync(dir).filter((f) => f.startsWith('resumed'))).toEqual([]);
    const held = keptInstances().length;
    expect(held).toBeGreaterThanOrEqual(3);
    expect(held).toBeLessThan(15);
    expect(statSync(join(keepIn, kept()[0]!)).mode & 0o777).toBe(0o700);

    holdAfter = null;
    onProgress = null;
    forwarded.length = 0;
    expect(
      await handlers['pacs:import'](app, forwardUrl, CINE_STUDY, [CINE_SERIES], 'resumed'),
    ).toBe('opened');
    const asks = forwarded.filter((u) => /\/instances\/[0-9.]+$/.test(u));
    expect(forwarded.some((u) => u.endsWith(`/series/${CINE_SERIES}`))).toBe(false);
    expect(asks.length).toBeGreaterThan(0);
    expect(asks.length).toBeLessThanOrEqual(15 - held);
    const { manifest } = await openStudy(dirSource(out));
    expect(manifest.source!.series[0]!.sopInstanceUids).toHaveLength(15);
    expect(shown.at(-1)).toBe(out);
    expect(kept()).toEqual([]);
    expect(errors).toEqual([]);
  });
});
