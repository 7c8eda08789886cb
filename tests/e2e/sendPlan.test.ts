/**
 * Send Plan to PACS… in the browser build (issue 32), against a real Orthanc reached through
 * the app's own origin (the `--pacs` forward, scripts/pacsForward.ts, with the gate of
 * tests/support/pacsGate.ts between them). The study is one imported from that Orthanc
 * (tests/support/pacsStudy.ts: the small phantom's MR seeded as a cine and imported back over
 * DICOMweb, so the package names its source study, series and instances; the phantom's masks
 * and defect with it). The page measures the plan and places the device, then Send Plan to
 * PACS… — confirmed once, naming the server and the study — sends the SR, the SEG and the
 * report's PDF, made in the page. Then Orthanc, asked by QIDO and by its own REST API, holds
 * the three new series in the source study, and the independent readers agree: dcmtk's dsrdump
 * reads the SR's measurements as the page's plan has them (tests/support/srDump.ts), dcmdump
 * the SEG, poppler's pdftotext the PDF's text. Failures name the server and the cause and lose
 * nothing: a STOW the PACS refuses (the gate answers 507) and an Orthanc stopped — the three
 * files are offered as downloads, with the PACS's patient where it could be read.
 */
import { execFile } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { delimiter, join } from 'node:path';
import { promisify } from 'node:util';
import { PDFDocument, PageSizes } from 'pdf-lib';
import { afterAll, beforeAll, beforeEach, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { searchSeries } from '../../preprocess/import/dicomweb.ts';
import { measurePlan } from '../../scripts/headlessReport.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import {
  callProbe,
  waitForApp,
  waitForResident,
  watchConsole,
  type PageLog,
} from '../support/browser.ts';
import { ownStudies, sharedBrowser } from '../support/e2e.ts';
import { tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';
import { startGate, type Gate } from '../support/pacsGate.ts';
import { orthancSeriesFiles, PACS_PHANTOM, phantomFromPacs } from '../support/pacsStudy.ts';
import { readDicom } from '../support/segVariants.ts';
import { dcmtkMissing, expectSrDump, runDcmtk } from '../support/srDump.ts';

const { studyUid: STUDY, patient: PATIENT, cine: CINE } = PACS_PHANTOM;
const AUTHOR = 'Ada Lovelace';
const exec = promisify(execFile);
const popplerMissing = () =>
  (process.env.PATH ?? '').split(delimiter).some((d) => d && existsSync(join(d, 'pdftotext')))
    ? null
    : 'poppler-utils is not installed (apt-get install poppler-utils): pdftotext reads the PDF';
const missing = orthancMissing() ?? dcmtkMissing() ?? popplerMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let gate: Gate | null = null;
let app: StaticServer | null = null;
let studies: Awaited<ReturnType<typeof ownStudies>> | null = null;
let browser: Browser, page: Page, log: PageLog;

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc();
  studies = await ownStudies('send-plan');
  await phantomFromPacs(pacs, { work: dir, out: join(studies.dir, 'from-pacs') });
  gate = await startGate(pacs.url);
  app = await startStaticServer({
    webRoot: 'dist/web',
    studiesRoot: inject('studiesRoot'),
    pacs: `${gate.url}/dicom-web`,
  });
  browser = await sharedBrowser();
  page = await browser.newPage({ viewport: { width: 800, height: 600 }, acceptDownloads: true });
  await page.addInitScript((name) => localStorage.setItem('atrium.userName', name), AUTHOR);
  log = watchConsole(page);
  const folder = studies.ref('from-pacs') as { folder: string };
  await page.goto(`${app.url}?probe=1&dpr=1&persist=0&study=./studies/${folder.folder}/`);
  expect((await waitForApp(page)).error).toBeNull();
  await waitForResident(page);
  await measurePlan(page, null, () => undefined); // measured, the device placed in the defect
}, 300_000);
afterAll(async () => {
  await browser?.close();
  await Promise.all([app?.close(), gate?.close()]);
  await pacs?.stop();
  await studies?.remove();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

const plan = () => page.locator('#plan');
const status = () => plan().getByRole('status', { name: 'Send status' });
const alert = () => plan().locator('.plan-send [role="alert"]');
const forward = () => `${app!.url}pacs`;

/** Send Plan to PACS…, confirmed; resolves with the status line once it says how it ended. */
async function send(): Promise<string> {
  await plan().getByRole('button', { name: 'Send Plan to PACS…' }).click();
  const confirm = plan().getByRole('group', { name: 'Send the plan to the PACS' });
  expect(await confirm.locator('p').textContent()).toBe(
    `Send the plan — its measurements (SR), the masks (SEG) and the report (PDF) — to ${forward()}, as new series of study ${STUDY} (the study it was imported from)?`,
  );
  await confirm.getByRole('button', { name: 'Send', exact: true }).click();
  await expect
    .poll(() => status().textContent(), { timeout: 120_000 })
    .toMatch(/^(Sent to|Not sent)/);
  return (await status().textContent())!;
}

/** The download link `name` clicked; the file's bytes. */
async function download(name: string): Promise<Uint8Array> {
  const links = plan().getByLabel('Plan files to download').getByRole('link');
  expect(await links.allTextContents()).toEqual([
    expect.stringMatching(/^sr\.dcm \(\d+ kB\)$/),
    expect.stringMatching(/^seg\.dcm \(\d+ kB\)$/),
    expect.stringMatching(/^report\.dcm \(\d+ kB\)$/),
  ]);
  const [d] = await Promise.all([
    page.waitForEvent('download'),
    links.filter({ hasText: name }).click(),
  ]);
  expect(d.suggestedFilename()).toBe(name);
  const path = join(dir, `downloaded-${Date.now()}-${name}`);
  await d.saveAs(path);
  return new Uint8Array(readFileSync(path));
}

const seriesInStudy = async () => searchSeries({ url: pacs!.dicomWeb }, STUDY);

describe('Send Plan to PACS… (browser build, a real Orthanc through the --pacs forward)', () => {
  it('sends the SR, the SEG and the PDF into the source study; Orthanc holds them and dcmtk reads the measurements', async () => {
    // Asked once; Cancel sends nothing.
    gate!.clear();
    await plan().getByRole('button', { name: 'Send Plan to PACS…' }).click();
    await plan().getByRole('button', { name: 'Cancel', exact: true }).click();
    expect(await plan().getByRole('group', { name: 'Send the plan to the PACS' }).isVisible()).toBe(
      false,
    );
    expect(gate!.paths).toEqual([]);

    const line = await send();
    expect(line, (await alert().textContent()) ?? '').toBe(
      `Sent to ${forward()} (STOW-RS): 3 new series in study ${STUDY}.`,
    );
    expect(await alert().isVisible()).toBe(false);
    expect(gate!.paths).toContain(`/studies/${STUDY}`); // the STOW, to the source study
    const items = await plan()
      .getByRole('list', { name: 'Series sent' })
      .locator('li')
      .allTextContents();
    const sent = items.map((t) => {
      const m = /^(SR|SEG|DOC): series (2\.25\.\d+) \((sr|seg|report)\.dcm, \d+ kB\)$/.exec(t);
      expect(m, t).not.toBeNull();
      return { modality: m![1]!, uid: m![2]! };
    });
    expect(sent.map((s) => s.modality)).toEqual(['SR', 'SEG', 'DOC']);
    // QIDO on the Orthanc: the three new series beside the cine, one instance each.
    const series = await seriesInStudy();
    expect(series).toHaveLength(4);
    for (const s of sent)
      expect(series.find((x) => x.seriesInstanceUid === s.uid)).toMatchObject({
        modality: s.modality,
        instances: 1,
      });
    // The objects as Orthanc stores them, read by dcmtk and poppler.
    const [sr, seg, doc] = await Promise.all(sent.map((s) => orthancSeriesFiles(pacs!, s.uid)));
    const input = await callProbe<ReportInput>(page, 'reportInput');
    const srFile = join(dir, 'sr.dcm');
    writeFileSync(srFile, sr![0]!);
    await expectSrDump(srFile, input, {
      patientName: PATIENT.name,
      patientId: PATIENT.id,
      author: AUTHOR,
    });
    const segFile = join(dir, 'seg.dcm');
    writeFileSync(segFile, seg![0]!);
    expect((await runDcmtk('dcmdump', ['-q', segFile])).stderr).toBe('');
    const segDs = readDicom(seg![0]!);
    expect(segDs).toMatchObject({
      Modality: 'SEG',
      PatientID: PATIENT.id,
      FrameOfReferenceUID: CINE.frameOfReferenceUid,
    });
    const docDs = readDicom(doc![0]!);
    expect(docDs).toMatchObject({
      Modality: 'DOC',
      MIMETypeOfEncapsulatedDocument: 'application/pdf',
      PatientID: PATIENT.id,
    });
    const pdf = new Uint8Array((docDs.EncapsulatedDocument as ArrayBuffer[])[0]!).subarray(
      0,
      docDs.EncapsulatedDocumentLength as number,
    );
    const pdfDoc = await PDFDocument.load(pdf);
    expect(pdfDoc.getPages().map((p) => [p.getSize().width, p.getSize().height])).toEqual(
      pdfDoc.getPages().map(() => PageSizes.A4),
    );
    const pdfFile = join(dir, 'report.pdf');
    writeFileSync(pdfFile, pdf);
    const text = (await exec('pdftotext', ['-raw', pdfFile, '-'])).stdout.replace(/\s+/g, ' ');
    const largest = input.plan.largest!;
    expect(text).toContain(
      `Largest defect ${largest.maxDiameterMm.toFixed(1)} × ${largest.minDiameterMm.toFixed(1)} mm at phase ${largest.phase + 1}`,
    );
    expect(text).toContain(input.study.label);
    expect(text).toContain(`${AUTHOR} editor (this report's author)`);
    for (const v of ['Left atrium en face', 'Right atrium en face', 'Side'])
      expect(text).toContain(v);
    expect((await exec('pdfimages', ['-list', pdfFile])).stdout.split('\n').length).toBeGreaterThan(
      2 + 3,
    );
    expect(log.errors).toEqual([]);
  }, 240_000);

  it('a STOW the PACS refuses: the message names the server and the cause, the files are offered with the patient', async () => {
    gate!.refusePost = { status: 507, text: 'disk full' };
    try {
      expect(await send()).toBe('Not sent.');
    } finally {
      gate!.refusePost = null;
    }
    expect(await alert().textContent()).toBe(
      `${forward()}: storing sr.dcm, seg.dcm, report.dcm in study ${STUDY}: the server failed (507): disk full. Nothing is lost: sr.dcm, seg.dcm, report.dcm are offered below to download.`,
    );
    const sr = readDicom(await download('sr.dcm'));
    expect(sr).toMatchObject({ Modality: 'SR', StudyInstanceUID: STUDY, PatientID: PATIENT.id });
    expect(sr.PatientName).toEqual([{ Alphabetic: PATIENT.name }]);
    expect(await seriesInStudy()).toHaveLength(4); // nothing more was stored
  }, 240_000);

  it('the Orthanc stopped: the message names the server, the files are offered (made without the PACS)', async () => {
    await pacs!.stop();
    pacs = null;
    expect(await send()).toBe('Not sent.');
    expect(await alert().textContent()).toBe(
      `${forward()}: study ${STUDY}: the server failed (502): the PACS forward cannot reach its server. Nothing is lost: sr.dcm, seg.dcm, report.dcm are offered below to download (made without the PACS: an empty patient module, no reference to the source images).`,
    );
    const seg = readDicom(await download('seg.dcm'));
    expect(seg).toMatchObject({ Modality: 'SEG', StudyInstanceUID: STUDY });
    expect(seg.PatientName).toEqual([]);
    expect(await plan().getByRole('button', { name: 'Send Plan to PACS…' }).isEnabled()).toBe(true);
  }, 240_000);
});
