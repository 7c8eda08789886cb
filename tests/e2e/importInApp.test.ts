/**
 * The in-app import of the browser build: the Import section runs the importer in a Web Worker
 * (itk-wasm pipelines from our own origin), shows the step and progress, can be cancelled
 * without storing anything, names the step and file of a bad input, and opens the package it
 * made. The phantom's package meets the importer's accuracy targets; the real Sunnybrook DICOM
 * folder gives the same voxels as the Node importer. Real Chromium, real IndexedDB.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy } from '../../app/shared/study/reader.ts';
import {
  diceOfPhase,
  exportPhantomInputs,
  SMALL_PHANTOM,
  tre,
  type PhantomInputs,
} from '../../preprocess/import/exportPhantom.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { writeNifti } from '../../preprocess/import/writeFormats.ts';
import { writeDicomSlice } from '../support/dicomWriter.ts';
import { writeUltrasoundOther } from '../support/dicomMultiFrame.ts';
import { waitForApp, type PageLog } from '../support/browser.ts';
import { appUrl, openApp } from '../support/e2e.ts';
import { storedPackage } from '../support/storedPackage.ts';

const dir = mkdtempSync(join(tmpdir(), 'atrium-inapp-import-'));
const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
let browser: Browser, page: Page, log: PageLog, inputs: PhantomInputs;

// The study open before an import is the small one: what is imported is the point here.
beforeAll(async () => {
  inputs = await exportPhantomInputs(join(dir, 'in'), SMALL_PHANTOM);
  ({ browser, page, log } = await openApp({
    viewport: { width: 900, height: 700 },
    study: 'small',
  }));
}, 120_000);
afterAll(async () => {
  await browser?.close();
  rmSync(dir, { recursive: true, force: true });
});

const section = () => page.locator('section[aria-label="Import"]');
const status = () => section().locator('.import-status');
const problem = () => section().locator('.study-problem');

async function pick(o: { mr?: string[]; dicom?: string; us?: string[]; labels?: string[] }) {
  if (o.dicom) await page.getByLabel('MR DICOM folder').setInputFiles(o.dicom);
  if (o.mr) await page.getByLabel('MR image files').setInputFiles(o.mr);
  await page.getByLabel('Ultrasound files').setInputFiles(o.us ?? []);
  await page.getByLabel('End-diastolic labels').setInputFiles(o.labels ?? []);
}
const importButton = () => page.getByRole('button', { name: 'Import', exact: true });

describe('in-app import (browser build, Web Worker)', () => {
  it('a bad file fails at its step, naming the file; the open study stays', async () => {
    const bad = join(dir, 'cut.nii.gz');
    writeFileSync(bad, readFileSync(inputs.mr[0]!).subarray(0, 2000));
    await pick({ mr: [bad] });
    await importButton().click();
    await expect.poll(() => problem().textContent(), { timeout: 60_000 }).toMatch(/cut\.nii\.gz/);
    expect(await problem().textContent()).toMatch(
      /Import failed at “read” \(cut\.nii\.gz\): compressed data is damaged|truncated/,
    );
    expect(page.url()).not.toContain('local');
    expect(await importButton().isEnabled()).toBe(true);
    expect(await storedPackage(page)).toBeNull();
    // Phase times that do not fit the volumes: the importer's own message, at its step.
    await pick({ mr: inputs.mr, us: inputs.us });
    await page.getByLabel('Ultrasound phase times').fill('0, 0.5');
    await importButton().click();
    await expect
      .poll(() => problem().textContent(), { timeout: 60_000 })
      .toBe('Import failed at “read ultrasound”: 2 phase times for 3 volumes');
    await page.getByLabel('Ultrasound phase times').fill('0, 1.5, 0.7');
    await importButton().click();
    expect(await problem().textContent()).toBe(
      'Ultrasound phase times: numbers in [0, 1), comma-separated',
    );
    await page.getByLabel('Ultrasound phase times').fill('');
    // Ultrasound DICOM in the vendor's private format: named at its step before the MR is read.
    const ge = join(dir, 'ge.dcm');
    writeUltrasoundOther(ge, {
      sopClass: '1.2.840.10008.5.1.4.1.1.3.1',
      manufacturer: 'GE Vingmed Ultrasound',
      creator: [0x7fe1, 'GEMS_Ultrasound_MovieGroup_001'],
    });
    await pick({ mr: inputs.mr, us: [ge] });
    await importButton().click();
    await expect
      .poll(() => problem().textContent(), { timeout: 60_000 })
      .toMatch(
        /^Import failed at “read ultrasound” \(ge\.dcm\): GE 3D\/4D ultrasound: its volumes are in GE's private MovieGroup/,
      );
  });

  it('MR files without a heart rate: the field is marked, focused and told why', async () => {
    // Two 3D files, one per phase: no time step between them, and no rate given.
    const phases = [1, 2].map((k) => {
      const f = join(dir, `phase-${k}.nii`);
      const data = Float32Array.from({ length: 120 }, (_, i) => (i * k) % 17);
      writeNifti(f, [{ dims: [6, 5, 4], spacing: [1, 1, 1], voxelToWorld: IDENTITY, data }]);
      return f;
    });
    await pick({ mr: phases });
    const rate = page.getByLabel('Heart rate of the import');
    await rate.fill('');
    await importButton().click();
    await expect.poll(() => rate.getAttribute('aria-invalid'), { timeout: 60_000 }).toBe('true');
    expect(await section().locator('#import-bpm-problem').textContent()).toMatch(
      /^no heart rate in the MR's files \(2 files, one per phase.*"Heart rate" field$/,
    );
    expect(await rate.evaluate((e) => e === document.activeElement)).toBe(true);
    expect(await problem().textContent()).toMatch(/^Import failed at “read MR”: no heart rate/);
    await rate.fill('72'); // typing a rate clears the mark
    expect(await rate.getAttribute('aria-invalid')).toBeNull();
    await rate.fill('');
  });

  it('shows the step and progress, and Cancel stops it with nothing stored', async () => {
    await pick({ mr: inputs.mr, us: inputs.us, labels: [inputs.labels!] });
    await importButton().click();
    // An explicit signal: the worker has reached the registration.
    await expect
      .poll(() => status().textContent(), { timeout: 60_000, interval: 100 })
      .toMatch(/register ultrasound — \d+ %/);
    expect(await section().locator('progress').isVisible()).toBe(true);
    await page.getByRole('button', { name: 'Cancel import' }).click();
    expect(await status().textContent()).toBe('Import cancelled; nothing was stored.');
    expect(await section().locator('progress').isVisible()).toBe(false);
    expect(await storedPackage(page)).toBeNull();
    expect(page.url()).not.toContain('local');
  }, 90_000);

  it('imports the phantom in the worker, stores and opens the package; TRE and Dice on target', async () => {
    await pick({ mr: inputs.mr, us: inputs.us, labels: [inputs.labels!] });
    await page.getByLabel('Study name').fill('Phantom import');
    await page.getByLabel('Ultrasound phase times').fill(inputs.usTimes.join(', '));
    const steps = new Set<string>();
    const watch = setInterval(() => {
      void status()
        .textContent()
        .then((t) => t && steps.add(t.split(' — ')[0]!))
        .catch(() => {});
    }, 200);
    await importButton().click();
    await page.waitForURL(/study=local%3A/, { timeout: 240_000 });
    clearInterval(watch);
    expect((await waitForApp(page)).ready).toBe(true);
    const probe = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(probe).toMatchObject({ label: 'Phantom import', mrPhases: 4, mrDims: [85, 58, 50] });
    expect(probe!.id).toMatch(/^[0-9a-f]{64}$/);
    expect([...steps]).toEqual(
      expect.arrayContaining(['register ultrasound', 'propagate segmentation']),
    );

    const pkg = (await storedPackage(page))!;
    const study = await openStudy(pkg.source);
    const m = study.manifest;
    expect(m.channels.map((c) => c.id)).toEqual(['mr', 'laa', 'myo', 'rav', 'us']);
    expect(m.registration?.usToMr).toHaveLength(3);
    expect(m.modalities.us!.phaseTimes).toEqual(inputs.usTimes); // the field's times, kept
    for (const t of m.registration!.usToMr) {
      const e = tre(t.flat(), inputs.truth);
      expect(e.mean).toBeLessThan(2);
      expect(e.max).toBeLessThan(3.5);
    }
    const d = await Promise.all([0, 1, 2, 3].map((k) => diceOfPhase(study, inputs, k)));
    expect(Math.min(...d.flat())).toBeGreaterThanOrEqual(0.85);
    expect(log.errors).toEqual([]);
  }, 300_000);
});

describe('a DICOM folder of several series', () => {
  it('lists them in a picker; the chosen series imports', async () => {
    const folder = join(dir, 'two-series');
    mkdirSync(folder);
    for (const [series, slices, phases] of [
      [1, 2, 4],
      [2, 3, 5],
    ] as const)
      for (let z = 0; z < slices; z++)
        for (let k = 0; k < phases; k++)
          writeDicomSlice(join(folder, `IM-${series}-${z}-${k}.dcm`), {
            rows: 8,
            columns: 8,
            position: [0, 0, 6 * z],
            triggerTimeMs: k * 200,
            heartRateBpm: 60,
            instance: z * phases + k + 1,
            seriesUid: `1.2.826.0.1.3680043.9.7777.1.${series}`,
            seriesNumber: series,
            seriesDescription: series === 1 ? 'cine SA' : 'cine 4CH',
            pixels: Uint16Array.from({ length: 64 }, (_, i) => 100 + ((i + 7 * k + 13 * z) % 50)),
          });
    writeFileSync(join(folder, 'README.txt'), 'exported from PACS');
    await page.goto(appUrl('small'));
    expect((await waitForApp(page)).ready).toBe(true);
    await pick({ dicom: folder });
    const picker = page.getByLabel('DICOM series');
    await expect
      .poll(() => picker.locator('option').allTextContents(), { timeout: 60_000 })
      .toEqual(['1: series 1 “cine SA”, 8 files', '2: series 2 “cine 4CH”, 15 files']);
    expect(await section().locator('.import-series').textContent()).toBe(
      '2 series: choose one (1 file(s) skipped, not DICOM)',
    );
    await picker.selectOption('2');
    await page.getByLabel('Study name').fill('Four-chamber');
    await importButton().click();
    await page.waitForURL(/study=local%3A/, { timeout: 120_000 });
    expect((await waitForApp(page)).ready).toBe(true);
    const probe = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(probe).toMatchObject({ label: 'Four-chamber', mrPhases: 5, mrDims: [8, 8, 3] });
  }, 180_000);
});

const DICOM = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';

describe('in-app import of a DICOM cine folder', () => {
  it('gives the same voxels and geometry as the Node importer (Sunnybrook, 240 files)', async (ctx) => {
    ctx.skip(!existsSync(DICOM), `${DICOM} is not there (set SUNNYBROOK_DICOM)`);
    const nodeOut = join(dir, 'sunnybrook-node');
    await runImport({ mr: [DICOM], out: nodeOut, label: 'Sunnybrook' });
    await page.goto(appUrl('small')); // back on the small study
    expect((await waitForApp(page)).ready).toBe(true);
    await pick({ dicom: DICOM });
    await page.getByLabel('Study name').fill('Sunnybrook');
    await importButton().click();
    await page.waitForURL(/study=local%3A/, { timeout: 180_000 });
    expect((await waitForApp(page)).ready).toBe(true);
    expect((await storedPackage(page))!.label).toBe('Sunnybrook');
    const inApp = await openStudy((await storedPackage(page))!.source);
    const viaNode = await openStudy(dirSource(nodeOut));
    expect(inApp.manifest.grids).toEqual(viaNode.manifest.grids);
    expect(inApp.manifest.modalities).toEqual(viaNode.manifest.modalities);
    // The first slice's rate, whose trigger times give the phase times (the files say 75–82 bpm).
    expect(inApp.manifest.heartRateBpm).toBe(75);
    for (const k of [0, 7, 19])
      expect(Buffer.compare(await inApp.loadChunk('mr', k), await viaNode.loadChunk('mr', k))).toBe(
        0,
      );
  }, 300_000);
});
