/**
 * The served app loads the phantom and renders a frame in real Chromium (SwiftShader WebGL2)
 * that matches the float64 CPU reference of the same ray integral.
 */
import type { ProbeWindow } from '../../app/renderer/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { renderPixel, renderReference } from '../../app/shared/render/cpuRaycast.ts';
import { referenceScene, type Snapshot } from '../support/reference.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import {
  launchChromium,
  waitForApp,
  watchConsole,
  type PageLog,
  waitForResident,
} from '../support/browser.ts';
import { compareImages, saveComparison } from '../support/imageCompare.ts';

let server: StaticServer, browser: Browser, page: Page, log: PageLog, study: Study;

beforeAll(async () => {
  const studyDir = inject('studyDir');
  study = await openStudy(dirSource(studyDir));
  server = await startStaticServer({ webRoot: 'dist/web', studyDir });
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 640, height: 420 } });
  log = watchConsole(page);
  await page.goto(`${server.url}?probe=1&dpr=1`);
});

afterAll(async () => {
  await browser?.close();
  await server?.close();
});

async function snapshot(): Promise<Snapshot> {
  return page.evaluate(() => (window as unknown as ProbeWindow).__atrium.snapshot());
}

async function expectMatchesReference(name: string) {
  const snap = await snapshot();
  const gpu = new Uint8Array(Buffer.from(snap.pixelsBase64, 'base64'));
  const params = await referenceScene(study, snap);
  const cpu = renderReference(params);
  const stats = compareImages(gpu, cpu, snap.background);
  const where =
    stats.meanError >= 0.5 || stats.p99Error > 3
      ? saveComparison(name, snap.width, snap.height, gpu, cpu)
      : '';
  // Stated tolerance: SwiftShader samples in float32 with fixed-point filter weights; the
  // reference is float64. Mean under 0.5/255, 99 % of pixels within 3/255.
  expect(stats.nonBackgroundFraction, 'the heart covers part of the frame').toBeGreaterThan(0.05);
  expect(stats.meanError, `mean error (diff images in ${where})`).toBeLessThan(0.5);
  expect(stats.p99Error, `p99 error (diff images in ${where})`).toBeLessThanOrEqual(3);

  // Probe pixels along the middle row: each within 6/255 of the reference's exact pixel.
  const y = Math.floor(snap.height / 2);
  for (const fx of [0.3, 0.4, 0.5, 0.6]) {
    const x = Math.floor(snap.width * fx);
    const want = renderPixel(params, x, y)
      .slice(0, 3)
      .map((v) => v * 255);
    const got = Array.from(gpu.subarray((y * snap.width + x) * 4, (y * snap.width + x) * 4 + 3));
    got.forEach((g, c) =>
      expect(Math.abs(g - want[c]!), `probe (${x}, ${y}) channel ${c}`).toBeLessThanOrEqual(6),
    );
  }
  return { snap, stats };
}

describe('first render', () => {
  it('loads the phantom and shows phase 0 without console errors', async () => {
    const state = await waitForApp(page);
    expect(state.error).toBeNull();
    expect(state.ready).toBe(true);
    await waitForResident(page, 120_000);
    await expect
      .poll(() => page.locator('#status').textContent())
      .toContain('20 MR phases + 14 ultrasound volumes resident');
    expect(log.errors).toEqual([]);
  });

  it('renders phase 0 as the CPU reference does', async () => {
    const { snap, stats } = await expectMatchesReference('phase0');
    expect(snap.renderer).toMatch(/SwiftShader/);
    console.log(
      `phase 0 vs reference: mean ${stats.meanError.toFixed(3)}, p99 ${stats.p99Error}, max ${stats.maxError} (8-bit), renderer ${snap.renderer}`,
    );
  });

  it('changes phase and lookup table through accessible controls and still matches', async () => {
    const before = await snapshot();
    await page.getByLabel('Phase', { exact: true }).fill('7');
    await page.waitForFunction(() => (window as unknown as ProbeWindow).__atrium.mr.k0 === 7);
    await page.getByLabel('MR lookup table').selectOption('blood and muscle');
    const { snap } = await expectMatchesReference('phase7');
    expect(snap.mr.k0).toBe(7);
    expect(snap.pixelsBase64).not.toBe(before.pixelsBase64);
    expect(log.errors).toEqual([]);
  });
});
