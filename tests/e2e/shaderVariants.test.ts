/**
 * Every define combination of the volume shader compiles and links in real Chromium
 * (SwiftShader WebGL2): all 2⁵ channel subsets × shading × interpolation × jitter × skipping ×
 * occluder,
 * with the clipping-plane count cycling through 0…6, and the fetch-counting variant.
 */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp } from '../support/browser.ts';

let server: StaticServer, browser: Browser, page: Page;

beforeAll(async () => {
  server = await startStaticServer({ webRoot: 'dist/web', studyDir: inject('studyDir') });
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 200, height: 150 } });
  await page.goto(`${server.url}?dpr=1`);
  expect((await waitForApp(page)).ready).toBe(true);
});
afterAll(async () => {
  await browser?.close();
  await server?.close();
});

function allVariants(): Record<string, string>[] {
  const flags = [
    'CH_MR',
    'CH_LAA',
    'CH_MYO',
    'CH_RAV',
    'CH_US',
    'USE_SHADING',
    'USE_TEMPORAL_INTERP',
    'USE_JITTER',
    'USE_SKIPPING',
    'USE_OCCLUDER',
  ];
  const out: Record<string, string>[] = [];
  for (let mask = 0; mask < 1 << flags.length; mask++) {
    const d: Record<string, string> = { NUM_CLIP_PLANES: String(mask % 7) };
    flags.forEach((f, i) => {
      if (mask & (1 << i)) d[f] = '';
    });
    out.push(d);
  }
  out.push({
    CH_MR: '',
    CH_US: '',
    USE_SHADING: '',
    USE_SKIPPING: '',
    USE_TEMPORAL_INTERP: '',
    COUNT_FETCHES: '',
    NUM_CLIP_PLANES: '6',
  });
  return out;
}

describe('shader variants', () => {
  it('all 1025 define combinations compile', async () => {
    const variants = allVariants();
    const failures: { defines: string; log: string }[] = [];
    // In batches, so one evaluate stays short and progress is visible.
    for (let i = 0; i < variants.length; i += 64) {
      const batch = variants.slice(i, i + 64);
      failures.push(
        ...(await page.evaluate(
          (sets) =>
            (
              window as unknown as {
                __atrium: {
                  compileVariants(s: Record<string, string>[]): { defines: string; log: string }[];
                };
              }
            ).__atrium.compileVariants(sets),
          batch,
        )),
      );
    }
    expect(failures.slice(0, 3)).toEqual([]);
  }, 600_000);
});
