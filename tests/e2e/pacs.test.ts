/**
 * Open from PACS in the browser build (issue 32), against a real Orthanc (tests/support/
 * orthanc.ts) reached through the app's own origin: a static server of this file forwards
 * /pacs/ to it (scripts/pacsForward.ts), as `npm start -- --pacs` does. Search by patient name,
 * the study's row and its series (modality, frame count), Retrieve — cancelled once the first
 * instances are whole, then again, asking only for what is missing — and the study opens and
 * renders with the cine's phases and grid. Errors name the server: a wrong URL, another
 * origin, and an Orthanc with a user given the wrong password (401). Credentials stay in
 * sessionStorage: not in localStorage, the shared document or the URL.
 *
 * Between the forward and Orthanc stands a gate (tests/support/pacsGate.ts): a plain HTTP
 * pass-through that counts requests and, when held, stops a series' body part-way (as a slow or
 * broken link would) until the page goes away — so Cancel has a retrieve in flight to stop.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy } from '../../app/shared/study/reader.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { CINE_PATIENT, CINE_SERIES, CINE_STUDY, writeTestCine } from '../support/testCine.ts';
import { sharedBrowser } from '../support/e2e.ts';
import { collabOf, waitForApp, watchConsole, type PageLog } from '../support/browser.ts';
import { tempDir } from '../support/importFixtures.ts';
import { storedPackage } from '../support/storedPackage.ts';
import { orthancMissing, startOrthanc, type OrthancProcess } from '../support/orthanc.ts';
import { startGate, type Gate } from '../support/pacsGate.ts';
import { pacsPanel } from '../support/pacsPanel.ts';

const [STUDY, SERIES, PATIENT] = [CINE_STUDY, CINE_SERIES, CINE_PATIENT];
const USER = { name: 'atrium', password: 'correct-horse' };
const [SLICES, PHASES, ROWS, COLS] = [3, 5, 48, 64];

const missing = orthancMissing();
const { dir, remove } = tempDir();
let pacs: OrthancProcess | null = null;
let locked: OrthancProcess | null = null;
let gate: Gate | null = null;
let app: StaticServer | null = null;
let lockedApp: StaticServer | null = null;
let browser: Browser, page: Page, log: PageLog;

/** The cine: SLICES × PHASES instances with the patient's name and ID (the package drops them). */
const writeCine = (folder: string): string[] =>
  writeTestCine(folder, {
    slices: SLICES,
    phases: PHASES,
    rows: ROWS,
    columns: COLS,
    pixelSpacing: [1.25, 1.25],
    position: (z) => [0, 0, 7 * z],
  });

beforeAll(async () => {
  if (missing) return;
  const files = writeCine(join(dir, 'cine'));
  [pacs, locked] = await Promise.all([startOrthanc(), startOrthanc({ user: USER })]);
  expect(await pacs.seed(files)).toBe(SLICES * PHASES);
  expect(await locked.seed(files)).toBe(SLICES * PHASES);
  gate = await startGate(pacs.url);
  const common = { webRoot: 'dist/web', studiesRoot: inject('studiesRoot') };
  app = await startStaticServer({ ...common, pacs: `${gate.url}/dicom-web` });
  lockedApp = await startStaticServer({ ...common, pacs: locked.dicomWeb });
  browser = await sharedBrowser();
  page = await browser.newPage({ viewport: { width: 1000, height: 800 } });
  log = watchConsole(page);
}, 120_000);
afterAll(async () => {
  await browser?.close();
  await Promise.all([app?.close(), lockedApp?.close(), gate?.close()]);
  await Promise.all([pacs?.stop(), locked?.stop()]);
  remove();
});
beforeEach((ctx) => ctx.skip(!!missing, missing ?? ''));

const { section, alert, status, button } = pacsPanel(() => page);

/** The app on `server`, with the small study open (what is retrieved is the point here). */
async function open(server: StaticServer) {
  await page.goto(`${server.url}?probe=1&dpr=1&study=./studies/small/`);
  expect((await waitForApp(page)).error).toBeNull();
}

async function search(patientName: string) {
  await section().getByLabel('Patient name').fill(patientName);
  await button('Search PACS').click();
}

describe('Open from PACS (browser build, a real Orthanc through the --pacs forward)', () => {
  it('searches, lists the series, and a cancelled retrieve completes on the second Retrieve', async () => {
    await open(app!);
    // The forward of the app's own server is the default server.
    const server = section().getByLabel('Server (DICOMweb base URL)');
    await expect.poll(() => server.inputValue()).toBe(`${app!.url}pacs`);
    await search('DOE*');
    const studies = section().locator('table', { hasText: 'Studies found' });
    await expect.poll(() => studies.locator('tbody tr').count(), { timeout: 20_000 }).toBe(1);
    expect(await studies.locator('thead th').allTextContents()).toEqual([
      'Patient',
      'Date',
      'Description',
      'Modalities',
      'Series',
      '',
    ]);
    // The cine has no study date or description.
    expect(await studies.locator('tbody tr').locator('th, td').allTextContents()).toEqual([
      `DOE, JANE (${PATIENT.id})`,
      '',
      '',
      'MR',
      '1',
      'Series…',
    ]);
    await section()
      .getByRole('button', { name: /^Series of DOE, JANE/ })
      .click();
    const series = section().locator('table', { hasText: 'Series (1)' });
    await expect.poll(() => series.locator('tbody tr').count(), { timeout: 20_000 }).toBe(2);
    const row = series.locator('tbody tr').first();
    expect(await row.locator('th, td').allTextContents()).toEqual([
      '',
      '',
      '',
      '1',
      'MR',
      String(SLICES * PHASES),
      'SA cine',
    ]);
    // Pre-chosen as the command line would: the one MR series; no ultrasound, no labels.
    expect(await section().getByLabel('MR cine: series 1 “SA cine”').isChecked()).toBe(true);
    expect(await section().getByLabel('Ultrasound: none').isChecked()).toBe(true);
    expect(await section().getByLabel('Labels: none').isChecked()).toBe(true);

    // A retrieve that stalls after a third of its bytes: Cancel stops it.
    const total = SLICES * PHASES;
    gate!.clear();
    gate!.holdAfter = Math.round(((ROWS * COLS * 2 + 600) * total) / 3);
    await button('Retrieve').click();
    await gate!.held;
    await expect
      .poll(() => status().textContent(), { timeout: 20_000 })
      .toMatch(new RegExp(`^Retrieving MR series 1: [1-9]\\d* of ${total} instances, [\\d.]+ kB$`));
    expect(
      await section().getByRole('progressbar', { name: 'Retrieve progress' }).isVisible(),
    ).toBe(true);
    await button('Cancel retrieve').click();
    await expect
      .poll(() => status().textContent())
      .toMatch(
        /^Retrieve cancelled with \d+ of \d+ instances held; Retrieve again fetches only what is missing\.$/,
      );
    const heldNow = Number(/with (\d+) of/.exec((await status().textContent())!)![1]);
    expect(heldNow).toBeGreaterThan(0);
    expect(heldNow).toBeLessThan(total);
    expect(
      await section().getByRole('progressbar', { name: 'Retrieve progress' }).isVisible(),
    ).toBe(false);
    expect(gate!.paths).toEqual([`/studies/${STUDY}/series/${SERIES}`]);

    // The second Retrieve asks for the instance list and the missing instances only.
    gate!.holdAfter = null;
    gate!.clear();
    await button('Retrieve').click();
    await page.waitForURL(/study=local%3A/, { timeout: 120_000 }).catch(async (e: Error) => {
      throw new Error(
        `${e.message}\nstatus: ${await status().textContent()}\nalert: ${await alert().textContent()}\nrequests: ${gate!.paths.join(' ')}\nconsole: ${log.errors.join(' | ')}`,
      );
    });
    expect(gate!.paths[0]).toBe(`/studies/${STUDY}/series/${SERIES}/instances`);
    expect(gate!.paths.length).toBe(1 + total - heldNow);
    expect(
      gate!.paths
        .slice(1)
        .every((p) => p.startsWith(`/studies/${STUDY}/series/${SERIES}/instances/`)),
    ).toBe(true);
    expect((await waitForApp(page)).ready).toBe(true);
    const probe = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(probe).toMatchObject({ mrPhases: PHASES, mrDims: [COLS, ROWS, SLICES] });
    expect(probe!.label).toBe('Study from PACS');
    // The package names its source by UIDs, as the command line's does; never the patient.
    const pkg = (await storedPackage(page))!;
    const manifest = new TextDecoder().decode(await pkg.source.read('manifest.json', 1 << 20));
    expect((await openStudy(pkg.source)).manifest.source).toEqual({
      series: [
        {
          role: 'mr',
          studyInstanceUid: STUDY,
          seriesInstanceUid: SERIES,
          sopInstanceUids: Array.from(
            { length: total },
            (_, i) => `1.2.826.0.1.3680043.9.7777.1.${i + 1}`,
          ).sort(),
        },
      ],
    });
    for (const phi of ['DOE', 'JANE', PATIENT.id]) expect(manifest).not.toContain(phi);
    expect(log.errors).toEqual([]);
  }, 180_000);

  it('a wrong URL and another origin are refused, naming the server', async () => {
    await open(app!);
    const server = section().getByLabel('Server (DICOMweb base URL)');
    await server.fill(`${app!.url}nopacs`);
    await search('DOE*');
    await expect
      .poll(() => alert().textContent(), { timeout: 20_000 })
      .toBe(`${app!.url}nopacs: the study search: not on the server (404 Not Found)`);
    await server.fill('http://127.0.0.1:9/dicom-web');
    await search('DOE*');
    await expect
      .poll(() => alert().textContent())
      .toMatch(
        /^http:\/\/127\.0\.0\.1:9\/dicom-web is another origin than this app's .*Content-Security-Policy.*--pacs/,
      );
  });

  it('a 401 names the server; credentials live in sessionStorage only', async () => {
    await open(lockedApp!);
    const server = section().getByLabel('Server (DICOMweb base URL)');
    await expect.poll(() => server.inputValue()).toBe(`${lockedApp!.url}pacs`);
    await search('DOE*');
    await expect
      .poll(() => alert().textContent(), { timeout: 20_000 })
      .toBe(
        `${lockedApp!.url}pacs: the study search: the server asks for credentials (401 Unauthorized): choose Credentials`,
      );
    await section().getByLabel('Credentials', { exact: true }).selectOption('basic');
    await section().getByLabel('User').fill(USER.name);
    await section().getByLabel('Password').fill('wrong');
    await search('DOE*');
    await expect
      .poll(() => alert().textContent(), { timeout: 20_000 })
      .toBe(
        `${lockedApp!.url}pacs: the study search: the server refused these credentials (401 Unauthorized)`,
      );
    await section().getByLabel('Password').fill(USER.password);
    await search('DOE*');
    await expect
      .poll(() => section().locator('table tbody tr').count(), { timeout: 20_000 })
      .toBe(1);
    expect(await alert().isVisible()).toBe(false);
    const stores = await page.evaluate(() => ({
      session: JSON.stringify({ ...sessionStorage }),
      local: JSON.stringify({ ...localStorage }),
    }));
    expect(stores.session).toContain(USER.password);
    expect(stores.local).not.toContain(USER.password);
    expect(stores.local).not.toContain(USER.name);
    expect(JSON.stringify((await collabOf(page)).scene)).not.toContain(USER.password);
    expect(page.url()).not.toContain(USER.password);
    // A reload of the tab keeps them (the session), filled in for the same server.
    await open(lockedApp!);
    await expect.poll(() => section().getByLabel('Password').inputValue()).toBe(USER.password);
  });
});
