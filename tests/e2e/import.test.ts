/**
 * The real Sunnybrook cine study (../shared/data/sunnybrook: 240 DICOM files, 12 short-axis
 * slices × 20 phases, oblique, 1.367 × 1.367 mm pixels, 10 mm slices) through the importer:
 * the package's geometry matches the DICOM tags, no patient tag reaches it, and it renders in
 * the app (real Chromium, WebGL2).
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { existsSync, readFileSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, beforeEach, describe, expect, inject, it } from 'vitest';
import { readDicomTagsNode } from '@itk-wasm/dicom';
import { cross } from '../../app/shared/math/vec3.ts';
import { verifyStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { waitForApp, watchConsole } from '../support/browser.ts';
import { appUrl, sharedBrowser } from '../support/e2e.ts';
import type { Browser } from 'playwright-core';

/** The shared data folder sits beside the repository; SUNNYBROOK_DICOM names another place. */
const DICOM = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
const present = existsSync(DICOM);
const missing = `${DICOM} is not there (set SUNNYBROOK_DICOM to its dicom/ folder)`;
// Imported into the shared server's studies (served at /studies/<folder>/).
const folder = `sunnybrook-${process.pid}`;
const out = join(inject('studiesRoot'), folder);
let browser: Browser | undefined;
afterAll(async () => {
  await browser?.close();
  rmSync(out, { recursive: true, force: true });
});

describe('Sunnybrook DICOM cine import', () => {
  beforeAll(async () => {
    if (present) await runImport({ mr: [DICOM], out, label: 'Sunnybrook short axis' });
  }, 180_000);
  beforeEach((ctx) => ctx.skip(!present, missing));

  it('keeps the DICOM geometry: 12 slices × 20 phases, spacing, oblique orientation', async () => {
    const m = await verifyStudy(dirSource(out));
    const g = m.grids.mr!;
    expect(g.dims).toEqual([256, 256, 12]);
    expect(m.modalities.mr!.phaseTimes).toHaveLength(20);
    // The files' HeartRate differs by slice (75–82 bpm): the rate is the first slice's, whose trigger
    // times give the phase times (one source).
    expect(m.heartRateBpm).toBe(75);
    // Orientation and pixel spacing are the same in every file of the series (the importer checks).
    const tags = new Map(
      (
        await readDicomTagsNode(join(DICOM, '1.dcm'), {
          tagsToRead: { tags: ['0020|0037', '0028|0030', '0018|0050'] },
        })
      ).tags,
    );
    const iop = tags.get('0020|0037')!.split('\\').map(Number);
    const ps = tags.get('0028|0030')!.split('\\').map(Number);
    expect(g.spacing[0]).toBeCloseTo(ps[1]!, 5);
    expect(g.spacing[1]).toBeCloseTo(ps[0]!, 5);
    expect(g.spacing[2]).toBeCloseTo(10, 2); // slice spacing from the positions
    const M = g.voxelToWorld;
    const col = (c: number) => [M[c]!, M[4 + c]!, M[8 + c]!].map((x) => x / g.spacing[c]!);
    col(0).forEach((x, i) => expect(x).toBeCloseTo(iop[i]!, 4)); // row direction
    col(1).forEach((x, i) => expect(x).toBeCloseTo(iop[3 + i]!, 4)); // column direction
    const n = cross(
      iop.slice(0, 3) as [number, number, number],
      iop.slice(3) as [number, number, number],
    );
    col(2).forEach((x, i) => expect(Math.abs(x)).toBeCloseTo(Math.abs(n[i]!), 3));
    const text = readFileSync(join(out, 'manifest.json'), 'utf8');
    expect(text).not.toMatch(/SCD0000101|SC-HF/); // no patient identifiers
  });

  it('renders in the app', async () => {
    browser = await sharedBrowser();
    const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
    const log = watchConsole(page);
    await page.goto(appUrl({ folder }, '&persist=0'));
    const state = await waitForApp(page);
    expect(state.error).toBeNull();
    expect(state.ready).toBe(true);
    const study = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.study);
    expect(study).toMatchObject({ mrPhases: 20, mrDims: [256, 256, 12] });
    // Something of the heart is drawn: the float render is finite and not empty.
    const nonFinite = await page.evaluate(() =>
      (window as unknown as ProbeWindow).__atrium.nonFinite(),
    );
    expect(nonFinite.nan + nonFinite.inf).toBe(0);
    const drawn = await page.evaluate(() => {
      const f = (window as unknown as ProbeWindow).__atrium.renderFloat();
      let lit = 0;
      for (let i = 3; i < f.length; i += 4) if (f[i]! > 0.05) lit++;
      return lit / (f.length / 4);
    });
    expect(drawn).toBeGreaterThan(0.01);
    // The manifest's label is what the Study section shows.
    expect(study!.label).toBe('Sunnybrook short axis');
    // No masks: the MR table comes from the study's histogram, and the heart shows with it — a
    // preset made for masked studies leaves most of the blood pool clear.
    const scene = await page.evaluate(
      () => (window as unknown as ProbeWindow).__atrium.collab().scene,
    );
    expect(scene.channels.mr.points).not.toBeNull();
    const lit = () =>
      page.evaluate(() => {
        const f = (window as unknown as ProbeWindow).__atrium.renderFloat();
        let n = 0;
        // Drawn anatomy: brighter than the dark background (float RGB, premultiplied over it).
        for (let i = 0; i < f.length; i += 4) if (f[i]! + f[i + 1]! + f[i + 2]! > 0.3) n++;
        return n / (f.length / 4);
      });
    const auto = await lit();
    await page.getByLabel('MR lookup table').selectOption('blood pool');
    await page.waitForFunction(
      () => (window as unknown as ProbeWindow).__atrium.collab().scene.channels.mr.points === null,
    );
    const preset = await lit();
    console.log(
      `Sunnybrook: ${(100 * auto).toFixed(1)} % of the view drawn with its own table, ${(100 * preset).toFixed(1)} % with the blood-pool preset`,
    );
    // Measured: 13 % of the view with its own table, 7 % with the preset.
    expect(auto).toBeGreaterThan(1.5 * preset);
    expect(auto).toBeGreaterThan(0.1);
    expect(log.errors).toEqual([]);
  });
});
