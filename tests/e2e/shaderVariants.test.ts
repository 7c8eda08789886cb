/**
 * Every define combination of the volume shader compiles and links in real Chromium
 * (SwiftShader WebGL2): every subset of the switches volumeMaterialParams emits, with the
 * clipping-plane count cycling through 0…6, and the fetch-counting variant.
 */
import type { ProbeWindow } from '../../app/renderer/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp } from '../support/browser.ts';
import {
  EXCLUSIVE_SWITCHES,
  MAX_CLIP_PLANES,
  SHADER_SWITCHES,
  variantDefines,
} from '../../app/shared/render/volumeParams.ts';

let server: StaticServer, browser: Browser, page: Page;

beforeAll(async () => {
  server = await startStaticServer({ webRoot: 'dist/web', studyDir: inject('studyDir') });
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 200, height: 150 } });
  await page.goto(`${server.url}?probe=1&dpr=1`);
  expect((await waitForApp(page)).ready).toBe(true);
});
afterAll(async () => {
  await browser?.close();
  await server?.close();
});

/**
 * Every switch volumeMaterialParams can emit (SHADER_SWITCHES, the one list it emits them from)
 * in every combination (save those EXCLUSIVE_SWITCHES rules out), the clip-plane count cycling
 * 0…MAX; the bench-only fetch counter with everything on. A new switch joins the list and so this enumeration.
 */
function allVariants(): Record<string, string>[] {
  const flags = SHADER_SWITCHES.filter((f) => f !== 'COUNT_FETCHES');
  const out: Record<string, string>[] = [];
  for (let mask = 0; mask < 1 << flags.length; mask++) {
    const on = flags.filter((_, i) => mask & (1 << i));
    // Switches one config field chooses between are never on together.
    if (EXCLUSIVE_SWITCHES.some((group) => group.filter((f) => on.includes(f)).length > 1))
      continue;
    out.push(variantDefines(on, mask % (MAX_CLIP_PLANES + 1)));
  }
  out.push(
    variantDefines(
      SHADER_SWITCHES.filter((f) => f !== 'USE_FORWARD_GRADIENT'),
      MAX_CLIP_PLANES,
    ),
  );
  return out;
}

describe('shader variants', () => {
  it(`all ${allVariants().length} define combinations compile`, async () => {
    const variants = allVariants();
    const failures: { defines: string; log: string }[] = [];
    // In batches, so one evaluate stays short and progress is visible.
    for (let i = 0; i < variants.length; i += 64) {
      const batch = variants.slice(i, i + 64);
      failures.push(
        ...(await page.evaluate(
          (sets) => (window as unknown as ProbeWindow).__atrium.compileVariants(sets),
          batch,
        )),
      );
    }
    expect(failures.slice(0, 3)).toEqual([]);
  }, 600_000);
});
