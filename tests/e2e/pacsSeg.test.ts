/**
 * A SEG from the PACS gives a study its masks (issue 32, item 5), in the browser build's Open
 * from PACS, against a real Orthanc reached through the app's `--pacs` forward (with the gate
 * of tests/support/pacsGate.ts between them, counting what is asked for). The PACS holds one
 * study: the small phantom's MR as a cine (tests/support/pacsStudy.ts `phantomAsCine`), the
 * export's SEG of the phantom's masks in a series of its own (buildPlanExport, with the study's
 * patient and source instances read from that Orthanc, as Send Plan to PACS… makes it), and a
 * series holding two SEG instances. Two SEG series: the browser pre-chooses no labels.
 *
 * - The two-instance series chosen as Labels is refused with the panel's message, and nothing
 *   is imported (the page keeps no package).
 * - The SEG series chosen: the MR and that series are retrieved (not the other), the study
 *   opens, and its masks are the SEG's — at every voxel of every phase and mask the phantom's
 *   masks at the SEG's 50 % (tests/support/segMasks.ts), binary as a SEG gives them (masks
 *   carried by registration from one phase are smoothed soft values), the source the cine's.
 */
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { newUid } from '../../preprocess/export/dicomDataset.ts';
import { buildPlanExport, exportContext } from '../../preprocess/export/exportPlan.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { waitForApp, watchConsole, type PageLog } from '../support/browser.ts';
import { sharedBrowser } from '../support/e2e.ts';
import { tempDir } from '../support/importFixtures.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';
import { startGate, type Gate } from '../support/pacsGate.ts';
import { pacsPanel } from '../support/pacsPanel.ts';
import { PACS_PHANTOM, phantomAsCine } from '../support/pacsStudy.ts';
import { planReportInput, tinyPdf } from '../support/planInput.ts';
import { allZero, wrongAt50 } from '../support/segMasks.ts';
import { editSeg, readDicom } from '../support/segVariants.ts';
import { storedPackage } from '../support/storedPackage.ts';

const { studyUid: STUDY, cine: CINE } = PACS_PHANTOM;
const TWICE = { uid: newUid(), number: 9004, description: 'Chamber masks, twice' };

const missing = orthancMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let gate: Gate | null = null;
let app: StaticServer | null = null;
let plain: Study; // the phantom: the masks the SEG was made of
let study: Study; // the phantom with the cine as its source
let seg: { uid: string; number: number; description: string };
let browser: Browser, page: Page, log: PageLog;

beforeAll(async () => {
  if (missing) return;
  pacs = await startOrthanc();
  let cine: string[];
  ({ plain, study, cine } = await phantomAsCine({
    work: dir,
    out: join(dir, 'phantom'),
    tags: CINE,
  }));
  expect(await pacs.seed(cine)).toBe(cine.length);
  // The SEG as Send Plan to PACS… makes it: the patient and the source instances from the PACS.
  const { ctx, warnings } = await exportContext(study, { url: pacs.dicomWeb });
  expect(warnings).toEqual([]);
  const input = await planReportInput(study, 'Ada Lovelace');
  const made = (await buildPlanExport(study, input, tinyPdf(), ctx)).files;
  const file = made.find((f) => f.name === 'seg.dcm')!;
  const tags = readDicom(file.bytes);
  seg = {
    uid: file.seriesInstanceUid,
    number: Number(tags.SeriesNumber),
    description: String(tags.SeriesDescription),
  };
  // The same SEG twice more, as two instances of one series of its own.
  const again = (n: number) =>
    editSeg(file.bytes, (ds) =>
      Object.assign(ds, {
        SeriesInstanceUID: TWICE.uid,
        SeriesNumber: TWICE.number,
        SeriesDescription: TWICE.description,
        SOPInstanceUID: newUid(),
        InstanceNumber: n,
      }),
    );
  const segs = [file.bytes, again(1), again(2)].map((b, i) => {
    const path = join(dir, `seg-${i}.dcm`);
    writeFileSync(path, b);
    return path;
  });
  expect(await pacs.seed(segs)).toBe(3);
  gate = await startGate(pacs.url);
  app = await startStaticServer({
    webRoot: 'dist/web',
    studiesRoot: inject('studiesRoot'),
    pacs: `${gate.url}/dicom-web`,
  });
  browser = await sharedBrowser();
  page = await browser.newPage({ viewport: { width: 1000, height: 800 } });
  log = watchConsole(page);
}, 180_000);
afterAll(async () => {
  await browser?.close();
  await Promise.all([app?.close(), gate?.close()]);
  await pacs?.stop();
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

const { section, alert, status, button } = pacsPanel(() => page);
/** The series whole-series retrieves asked the gate for since its last `clear()`. */
const retrieved = () =>
  gate!.paths.filter((p) => p.startsWith(`/studies/${STUDY}/series/`) && !p.includes('/instances'));

/**
 * The app on the small study; Open from PACS: the study searched, its series listed (checked),
 * `labels` chosen as the Labels, Retrieve.
 */
async function retrieveWith(labels: { number: number; description: string }) {
  await page.goto(`${app!.url}?probe=1&dpr=1&study=./studies/small/`);
  expect((await waitForApp(page)).error).toBeNull();
  const server = section().getByLabel('Server (DICOMweb base URL)');
  await expect.poll(() => server.inputValue()).toBe(`${app!.url}pacs`);
  await section().getByLabel('Patient name').fill('ROE*');
  await button('Search PACS').click();
  await section()
    .getByRole('button', { name: /^Series of ROE, RICHARD/ })
    .click();
  const series = section().locator('table', { hasText: 'Series (3)' });
  await expect.poll(() => series.locator('tbody tr').count(), { timeout: 20_000 }).toBe(4);
  const modalities = await series.locator('tbody tr td:nth-child(5)').allTextContents();
  expect(modalities).toEqual(['MR', 'SEG', 'SEG']);
  // The one MR pre-chosen; of two SEG series none (the user's to choose, never a guess).
  expect(await section().getByLabel('MR cine: series 3 “SA cine (phantom)”').isChecked()).toBe(
    true,
  );
  expect(await section().getByLabel('Labels: none').isChecked()).toBe(true);
  await section().getByLabel(`Labels: series ${labels.number} “${labels.description}”`).check();
  gate!.clear();
  await button('Retrieve').click();
}

describe('Open from PACS with a SEG series as the labels (browser build, a real Orthanc)', () => {
  it('a label series of two instances is refused, and nothing is imported', async () => {
    await retrieveWith(TWICE);
    await expect
      .poll(() => alert().textContent(), { timeout: 120_000 })
      .toBe(
        "The label series holds 2 instances: one DICOM SEG of the study's masks is imported. Choose “none” for Labels.",
      );
    expect(retrieved()).toEqual([
      `/studies/${STUDY}/series/${CINE.seriesUid}`,
      `/studies/${STUDY}/series/${TWICE.uid}`,
    ]);
    expect(await storedPackage(page)).toBeNull();
    expect(page.url()).not.toMatch(/study=local/);
    expect(await button('Retrieve').isEnabled()).toBe(true);
  }, 180_000);

  it("the SEG series chosen: the study opens with the SEG's masks, voxel for voxel at 50 %", async () => {
    await retrieveWith(seg);
    await page.waitForURL(/study=local%3A/, { timeout: 150_000 }).catch(async (e: Error) => {
      throw new Error(
        `${e.message}\nstatus: ${await status().textContent()}\nalert: ${await alert().textContent()}\nconsole: ${log.errors.join(' | ')}`,
      );
    });
    // What was retrieved: the cine and the chosen SEG series, not the other.
    expect(retrieved()).toEqual([
      `/studies/${STUDY}/series/${CINE.seriesUid}`,
      `/studies/${STUDY}/series/${seg.uid}`,
    ]);
    expect((await waitForApp(page)).ready).toBe(true);
    const m = plain.manifest;
    const probe = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(probe).toMatchObject({
      mrPhases: m.modalities.mr!.phaseTimes.length,
      mrDims: m.grids.mr!.dims,
    });
    const pkg = await openStudy((await storedPackage(page))!.source);
    expect(pkg.manifest.channels.filter((c) => c.kind === 'mask').map((c) => c.id)).toEqual(
      MASK_CHANNELS.map((c) => c.id),
    );
    const wrong = await wrongAt50(pkg, plain);
    expect(allZero(wrong), JSON.stringify(wrong)).toBe(true);
    // Binary, as the SEG holds them, in every phase: not propagated (that gives soft values).
    for (const c of MASK_CHANNELS)
      for (let p = 0; p < m.modalities.mr!.phaseTimes.length; p++) {
        const v = await pkg.loadChunk(c.id, p);
        expect(
          v.every((x) => x === 0 || x === 255),
          `${c.id} phase ${p + 1}`,
        ).toBe(true);
        expect(v.filter((x) => x).length, `${c.id} phase ${p + 1}`).toBeGreaterThan(100);
      }
    // The MR is the cine (the package names it as the command line's import does).
    expect(pkg.manifest.source).toEqual(study.manifest.source);
    expect(log.errors).toEqual([]);
  }, 240_000);
});
