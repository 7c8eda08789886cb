/**
 * The desktop's Send Plan to PACS…, main's side (app/main/pacs.ts `source` and `store`, issue
 * 32), through the IPC handlers the page calls (sender and arguments checked), against a real
 * PACS: Debian's Orthanc with its DICOMweb plugin and a user (HTTP basic, 401 without it),
 * seeded with the small phantom's cine under a patient's name and ID and imported back
 * (tests/support/pacsStudy.ts), so the package has a real import's `source` block. The
 * credentials are kept by the real store over a real file, sealed by a real AES-256-GCM cipher
 * standing in for the OS keychain (tests/support/testKeychain.ts).
 *
 * Asserted: the export's context read through `pacs:source` (the page's path in the desktop)
 * has the patient as the PACS holds it and every source instance; the plan's real files (the
 * export's `buildPlanExport` of the phantom's plan) STOWed through `pacs:store` land as three
 * new series of the source study, which QIDO finds, each holding the patient; wrong or missing
 * credentials are refused naming the server and the cause, never the password, and nothing
 * more is stored. And the desktop page's side (app/renderer/import/pacsDesktop.ts, with the
 * page's send, import/pacsSend.ts) over the same handlers through a stand-in for Electron's
 * invoke (tests/support/hostBridge.ts: the clone and the rejection's wording): `/pacs` refused,
 * credentials handed to main once, a search, Send Plan to PACS… sent, and with wrong
 * credentials not sent, the files offered, the message main's with Electron's prefix cut off.
 */
import { mkdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, it } from 'vitest';
import { createCommands } from '../../app/main/commands.ts';
import { createHandlers } from '../../app/main/ipc.ts';
import { openLibrary } from '../../app/main/library.ts';
import { createPacs } from '../../app/main/pacs.ts';
import { openPacsCredentials } from '../../app/main/pacsCredentials.ts';
import { openRecentStudies } from '../../app/main/recent.ts';
import { openStore, type Store } from '../../app/main/store.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import {
  buildPlanExport,
  exportContext,
  type PlanFile,
} from '../../preprocess/export/exportPlan.ts';
import { searchSeries } from '../../preprocess/import/dicomweb.ts';
import { desktopPacs } from '../../app/renderer/import/pacsDesktop.ts';
import { sendPlan } from '../../app/renderer/import/pacsSend.ts';
import { hostBridge } from '../support/hostBridge.ts';
import { APP_CALLER, refusal } from '../support/ipcCaller.ts';
import { tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';
import { orthancSeriesFiles, PACS_PHANTOM, phantomFromPacs } from '../support/pacsStudy.ts';
import { planReportInput, tinyPdf } from '../support/planInput.ts';
import { readDicom } from '../support/segVariants.ts';
import { testKeychain } from '../support/testKeychain.ts';

const { studyUid: STUDY, patient: PATIENT, cine: CINE } = PACS_PHANTOM;
const USER = { name: 'cardiologist-2', password: 'right-Secret-2718' };
const WRONG = 'wrong-Secret-3141';
const missing = orthancMissing();
const { dir, remove } = tempDir();
const app = APP_CALLER;
const credentialsFile = join(dir, 'userData', 'pacs-credentials.json');
let pacs: OrthancProcess | null = null;
let store: Store | null = null;
let handlers: ReturnType<typeof createHandlers>;
let study: Study;
let files: PlanFile[] = [];

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc({ user: USER });
  ({ study } = await phantomFromPacs(pacs, { work: dir, out: join(dir, 'with-source') }));
  // Main's side as main.ts wires it: credentials, the menu's commands, the PACS, the handlers.
  mkdirSync(join(dir, 'userData'), { recursive: true });
  store = openStore(join(dir, 'userData', 'atrium.sqlite'));
  const commands = createCommands({
    store,
    recent: openRecentStudies(join(dir, 'userData', 'recent.json')),
    dialogs: {
      pickFolder: async () => null,
      savePath: async () => null,
      showError: () => undefined,
      pickPackageFolder: async () => null,
    },
    showStudy: () => undefined,
    activeRoom: () => null,
  });
  handlers = createHandlers({
    store,
    library: openLibrary(join(dir, 'userData', 'library')),
    recent: () => [],
    pacs: createPacs({
      credentials: openPacsCredentials(credentialsFile, testKeychain()),
      imports: commands,
    }),
  });
}, 300_000);
afterAll(async () => {
  await pacs?.stop();
  store?.close();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

/** What the page hands `pacs:store`: only the channel's three fields. */
const sent = () =>
  files.map(({ name, bytes, sopInstanceUid }) => ({ name, bytes, sopInstanceUid }));
const right = () => ({
  url: pacs!.dicomWeb,
  credentials: { user: USER.name, password: USER.password },
});

describe('Send Plan to PACS… through main, against a real Orthanc with a user', () => {
  it('reads the source study and stores the plan with the keychain’s credentials; QIDO finds the three series', async () => {
    const url = pacs!.dicomWeb;
    await handlers['pacs:remember'](
      app,
      url,
      { user: USER.name, password: USER.password },
      'keychain',
    );
    // The export's context as the desktop's page makes it: main reads, the page builds.
    const source = await handlers['pacs:source'](app, url, STUDY, CINE.seriesUid);
    expect(source.modules).toMatchObject({
      studyInstanceUid: STUDY,
      patient: { PatientName: PATIENT.name, PatientID: PATIENT.id },
    });
    const imported = study.manifest.source!.series[0]!.sopInstanceUids;
    expect(source.instances.map((i) => i.instanceUid).sort()).toEqual([...imported].sort());
    const { ctx, warnings } = await exportContext(study, {
      name: url,
      readSource: (st, se) => handlers['pacs:source'](app, url, st, se),
    });
    expect(warnings).toEqual([]);
    const built = await buildPlanExport(
      study,
      await planReportInput(study, 'Ada Lovelace'),
      tinyPdf(),
      ctx,
    );
    files = built.files;
    expect(files.map((f) => f.name)).toEqual(['sr.dcm', 'seg.dcm', 'report.dcm']);

    expect(await handlers['pacs:store'](app, url, STUDY, sent())).toBe(true);
    const series = await searchSeries(right(), STUDY);
    expect(series).toHaveLength(4); // the cine and the plan's three
    for (const f of files) {
      expect(
        series.find((s) => s.seriesInstanceUid === f.seriesInstanceUid),
        f.name,
      ).toMatchObject({
        modality: f.modality,
        instances: 1,
      });
      const [stored] = await orthancSeriesFiles(pacs!, f.seriesInstanceUid);
      expect(readDicom(stored!), f.name).toMatchObject({
        SOPInstanceUID: f.sopInstanceUid,
        StudyInstanceUID: STUDY,
        PatientID: PATIENT.id,
      });
    }
    const file = readFileSync(credentialsFile, 'utf8');
    for (const secret of [USER.password, USER.name]) expect(file).not.toContain(secret);
  });

  it('wrong or no credentials: refused naming the server and the cause, never the password; nothing more stored', async () => {
    const url = pacs!.dicomWeb;
    expect(files).toHaveLength(3); // the test above made them
    await handlers['pacs:remember'](app, url, { user: USER.name, password: WRONG }, 'session');
    const stow = await refusal(handlers['pacs:store'](app, url, STUDY, sent()));
    expect(stow).toMatch(
      new RegExp(
        `^${esc(url)}: storing sr\\.dcm, seg\\.dcm, report\\.dcm in study ${esc(STUDY)}: the server refused these credentials \\(401`,
      ),
    );
    const read = await refusal(handlers['pacs:source'](app, url, STUDY, CINE.seriesUid));
    expect(read).toMatch(new RegExp(`^${esc(url)}: .*the server refused these credentials \\(401`));
    for (const m of [stow, read]) {
      expect(m).not.toContain(WRONG);
      expect(m).not.toContain(Buffer.from(`${USER.name}:${WRONG}`).toString('base64'));
    }
    expect(await handlers['pacs:forget'](app, url)).toBe(true);
    expect(await refusal(handlers['pacs:store'](app, url, STUDY, sent()))).toBe(
      `${url}: storing sr.dcm, seg.dcm, report.dcm in study ${STUDY}: the server asks for credentials (401 Unauthorized): store credentials for this server`,
    );
    expect(await searchSeries(right(), STUDY)).toHaveLength(4);
  });
});

describe('the desktop page’s side (pacsDesktop.ts) over the same handlers, as the preload bridges them', () => {
  it('Send Plan to PACS… ends sent with the keychain’s credentials, and not sent, with the files, with wrong ones', async () => {
    const url = pacs!.dicomWeb;
    const access = desktopPacs(hostBridge(handlers));
    // Main has no page origin: the browser build's forward path is refused, in main's words.
    expect(access.serverUrl('/pacs')).toEqual({
      problem: expect.stringMatching(/^server: an http or https URL/),
    });
    expect(access.serverUrl(`${url}/`)).toEqual({ url });
    await access.useCredentials(url, { user: USER.name, password: USER.password }, 'keychain');
    if (access.credentials.where !== 'main') throw new Error('the desktop keeps them in main');
    expect(await access.credentials.servers()).toEqual([
      { server: url, kind: 'basic', kept: 'keychain' },
    ]);
    expect(
      (await access.search(url, { patientName: 'ROE*' })).map((h) => h.studyInstanceUid),
    ).toEqual([STUDY]);
    const input = await planReportInput(study, 'Ada Lovelace');
    const report = async () => ({ input, pdf: tinyPdf(), warnings: [] });
    const steps: string[] = [];
    const to = access.destination(url);
    const ok = await sendPlan({ study, to, report, onStep: (t) => steps.push(t) });
    expect(ok).toMatchObject({ ok: true, server: url, studyInstanceUid: STUDY, warnings: [] });
    expect(steps[0]).toBe(`Reading study ${STUDY} from ${url}…`);
    expect(await searchSeries(right(), STUDY)).toHaveLength(7); // three more

    // Wrong credentials: the PACS cannot be read, the files are made all the same, offered.
    await access.useCredentials(url, { user: USER.name, password: WRONG }, 'session');
    const refused = await sendPlan({ study, to, report, onStep: () => undefined });
    if (refused.ok) throw new Error('it was sent');
    expect(refused.problem).toMatch(
      new RegExp(
        `^${esc(url)}: study ${esc(STUDY)}: the server refused these credentials \\(401[^)]*\\)[^]*\\. Nothing is lost: sr\\.dcm, seg\\.dcm, report\\.dcm are offered below to download \\(made without the PACS`,
      ),
    );
    expect(refused.problem).not.toContain(WRONG);
    expect(refused.files.map((f) => f.name)).toEqual(['sr.dcm', 'seg.dcm', 'report.dcm']);
    expect(await searchSeries(right(), STUDY)).toHaveLength(7);
    expect(await access.credentials.forget(url)).toBe(true);
  });
});

const esc = (s: string) => s.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');
