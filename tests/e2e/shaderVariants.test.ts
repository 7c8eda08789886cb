/**
 * The volume shader's define combinations compile and link in real Chromium (SwiftShader
 * WebGL2): every variant the shipped quality presets reach, on every MR-grid layout, always;
 * of the rest (every subset of the switches volumeMaterialParams emits, the clipping-plane
 * count cycling through 0…6, and the fetch-counting variant) a sample drawn with the run's seed
 * (tests/support/budget.ts: 320 at budget 1, every one of them at budget 10 — npm run
 * test:extensive). The seed is in the test's name, so a failure says how to rerun it.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import {
  definesKey,
  EXCLUSIVE_SWITCHES,
  SHADER_SWITCHES,
  variantDefines,
} from '../../app/shared/render/shaderSwitches.ts';
import {
  MAX_CLIP_PLANES,
  QUALITY_PRESETS,
  defaultVolumeConfig,
  volumeMaterialParams,
  type QualityPreset,
} from '../../app/shared/render/volumeParams.ts';
import { MR_GRID_CHANNELS, mrGridLayout } from '../../app/shared/schema/channels.ts';
import { budgeted, sample, TEST_BUDGET, TEST_SEED } from '../support/budget.ts';
import { openApp } from '../support/e2e.ts';

let browser: Browser, page: Page;

beforeAll(async () => {
  ({ browser, page } = await openApp({ viewport: { width: 200, height: 150 }, study: 'small' }));
});
afterAll(async () => {
  await browser?.close();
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

/**
 * What the shipped quality presets reach through volumeMaterialParams itself: each preset still
 * and moving (a moving frame shades by central differences, sceneProjection.ts), with and
 * without the device, the ultrasound, temporal interpolation and a clipping plane, on each MR
 * grid layout a study can have (MR alone, MR and one mask, all masks).
 */
function shippedVariants(): Record<string, string>[] {
  const layouts = [['mr'], ['mr', MR_GRID_CHANNELS[1]!], MR_GRID_CHANNELS].map(mrGridLayout);
  const out = new Map<string, Record<string, string>>();
  const on = [false, true];
  for (const preset of Object.keys(QUALITY_PRESETS) as QualityPreset[])
    for (const moving of on)
      for (const device of on)
        for (const us of on)
          for (const interp of on)
            for (const clip of on)
              for (const mrLayout of layouts) {
                const c = defaultVolumeConfig();
                const { stepVoxels: _, ...economies } = QUALITY_PRESETS[preset];
                Object.assign(c, economies);
                if (moving && c.gradient === 'texture') c.gradient = 'central';
                c.occluder.visible = device;
                c.temporalInterpolation = interp;
                c.clipPlanes = clip ? [[0, 0, 1, 0]] : [];
                const { defines } = volumeMaterialParams(c, { hasUltrasound: us, mrLayout });
                out.set(definesKey(defines), defines);
              }
  return [...out.values()];
}

async function compile(variants: Record<string, string>[]) {
  const failures: { defines: string; log: string }[] = [];
  // In batches, so one evaluate stays short and progress is visible.
  for (let i = 0; i < variants.length; i += 64)
    failures.push(
      ...(await page.evaluate(
        (sets) => (window as unknown as ProbeWindow).__atrium.compileVariants(sets),
        variants.slice(i, i + 64),
      )),
    );
  return failures;
}

const shipped = shippedVariants();
const shippedKeys = new Set(shipped.map(definesKey));
const rest = allVariants().filter((d) => !shippedKeys.has(definesKey(d)));
const sampled = sample(rest, budgeted(320, rest.length));

describe('shader variants', () => {
  it(`the shipped presets' ${shipped.length} variants compile`, async () => {
    expect(shipped.length).toBeGreaterThan(20);
    expect(await compile(shipped)).toEqual([]);
  }, 300_000);

  it(`${sampled.length} of the other ${rest.length} define combinations compile (seed ${TEST_SEED}, budget ${TEST_BUDGET}: ATRIUM_TEST_SEED=${TEST_SEED} reruns them)`, async () => {
    const failures = await compile(sampled);
    expect(failures.slice(0, 3)).toEqual([]);
  }, 600_000);
});
