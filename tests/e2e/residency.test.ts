/**
 * The residency in real Chromium: texels packed to what the study has (one byte a voxel for an
 * MR-only cine, two for MR and one mask) and decoded by the page's workers, and a study past the
 * GPU budget made resident at a coarser level — each frame held to the CPU reference that reads
 * the same layout and level.
 */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { writeMrVariant } from '../support/mrVariant.ts';
import { appUrl, ownStudies, sharedBrowser } from '../support/e2e.ts';
import { waitForApp, waitForResident, callProbe, zUpCamera } from '../support/browser.ts';
import { expectMatchesReference, type Snapshot } from '../support/reference.ts';
import type { AtriumProbe } from '../../app/renderer/probe/probeTypes.ts';

let browser: Browser, own: Awaited<ReturnType<typeof ownStudies>>;
const studies: Record<string, Study> = {};
const PHASES = 3;

/** The phantom with `keep` channels only (no ultrasound), PHASES MR phases. */
async function writeVariant(name: string, keep: string[]) {
  studies[name] = await writeMrVariant(own.dir, name, { mrPhases: PHASES, channels: keep });
}

beforeAll(async () => {
  own = await ownStudies('residency');
  studies.demo = await openStudy(dirSource(inject('studyDir')));
  await writeVariant('mrOnly', ['mr']);
  await writeVariant('mrLaa', ['mr', 'laa']);
  browser = await sharedBrowser();
}, 300_000);

afterAll(async () => {
  await browser?.close();
  await own?.remove();
});

async function open(study: string, query = ''): Promise<Page> {
  const page = await browser.newPage({ viewport: { width: 420, height: 320 } });
  await page.goto(appUrl(study === 'demo' ? 'demo' : own.ref(study), query));
  expect((await waitForApp(page)).error).toBeNull();
  await waitForResident(page, 240_000);
  return page;
}
const call = <T>(page: Page, fn: string, arg?: unknown): Promise<T> => callProbe<T>(page, fn, arg);
type ResidencyInfo = ReturnType<AtriumProbe['residency']>;

async function expectResidentMatches(page: Page, study: string, name: string) {
  await call(page, 'configure', { jitter: false });
  await call(
    page,
    'setCamera',
    zUpCamera([60, -560, 120], [5, 8, 10], { fov: 30, near: 1, far: 3000 }),
  );
  const snap = await call<Snapshot>(page, 'snapshot');
  await expectMatchesReference(studies[study]!, snap, `residency-${name}`, {
    mean: 0.5,
    p99: 3,
    drawn: 0.05,
  });
  return snap;
}

describe('residency', () => {
  it('an MR-only cine is one byte a voxel, decoded in workers, and renders as the reference', async () => {
    const page = await open('mrOnly');
    const r = await call<ResidencyInfo>(page, 'residency');
    const [nx, ny, nz] = r.mrDims;
    expect(r).toMatchObject({ components: 1, level: 0 });
    expect(r.residentBytes).toBe(PHASES * nx! * ny! * nz!);
    expect(r.workers).toBeGreaterThanOrEqual(1);
    expect(r.firstMs).toBeLessThanOrEqual(r.allMs!);
    const defines = await page.evaluate(
      () => (window as unknown as { __atrium: AtriumProbe }).__atrium.compiledDefines,
    );
    expect(defines).toContain('CH_MR');
    expect(defines).not.toMatch(/CH_(LAA|MYO|RAV)/);
    await expectResidentMatches(page, 'mrOnly', 'mr-only');
    await expect
      .poll(() => page.locator('#status').textContent())
      .toMatch(/resident \([\d.]+ MB on the GPU\)/);
    await page.close();
  }, 300_000);

  it('MR and one mask share a two-byte texel; the mask renders where the table puts it', async () => {
    const page = await open('mrLaa');
    const r = await call<ResidencyInfo>(page, 'residency');
    expect(r.components).toBe(2);
    const snap = await expectResidentMatches(page, 'mrLaa', 'mr+laa');
    expect(snap.params.defines.TEXEL_LAA).toBe('1');
    await page.close();
  }, 300_000);

  it('past the GPU budget the demo is resident at half resolution, said, and still exact', async () => {
    // The demo takes 223 MB at full resolution (MR + 3 masks RGBA8, ultrasound R8); 100 MB fits
    // level 1 (every axis halved: 1/8 of the bytes).
    const page = await open('demo', '&gpuBudgetMB=100');
    const r = await call<ResidencyInfo>(page, 'residency');
    expect(r.level).toBe(1);
    expect(r.mrDims).toEqual([85, 58, 50]);
    expect(r.residentBytes).toBeLessThan(100 * 2 ** 20);
    await expect
      .poll(() => page.locator('#status').textContent())
      .toContain('at 1/2 resolution (85×58×50) to fit the GPU budget');
    await expectResidentMatches(page, 'demo', 'demo-level1');
    await page.close();
  }, 300_000);
});
