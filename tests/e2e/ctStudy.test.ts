/**
 * A CT study shown as CT (issue 34 item 6), in real Chromium: a small synthetic CT package —
 * contrast-filled blood (400 HU) in a shell of muscle (60 HU) with a calcified nodule (900 HU),
 * in air (−900 HU), beating over 3 phases, on the importer's HU scale (byte 0 = −1024 HU, 12 HU
 * a step) — written here with the study writer. The page names the primary channel CT, lists
 * the CT presets only and shows the CT default while the document still holds the MR default;
 * the frame, with a CT preset placed through the study's scale, matches the CPU reference; the
 * slice views window in HU.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { join } from 'node:path';
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';
import { buildLut, LUT_SIZE } from '../../app/shared/render/lut.ts';
import { byteOfHu, CT_VALUES, huOfByte } from '../../app/shared/schema/ctValues.ts';
import { LUT_ROW } from '../../app/shared/schema/channels.ts';
import { lutPresetNames, presetPoints } from '../../app/shared/schema/lutPresets.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { writeStudy } from '../../app/shared/study/writer.ts';
import { dirSink, dirSource } from '../../preprocess/studyFs.ts';
import { appUrl, ownStudies, sharedBrowser } from '../support/e2e.ts';
import {
  callProbe,
  waitForApp,
  waitForResident,
  watchConsole,
  zUpCamera,
  type PageLog,
} from '../support/browser.ts';
import { expectMatchesReference, type Snapshot } from '../support/reference.ts';

const DIMS = 48,
  SPACING = 2;
const PHASES = 3;
/** The blood pool's radius by phase (mm); the muscle 9 mm around it. */
const BLOOD_MM = [22, 19, 16];
const SHELL_MM = 9;
const HU = { blood: 400, muscle: 60, air: -900, calcium: 900 };

/** One phase's voxels: HU by distance from the centre, each edge a 2 mm ramp, then bytes. */
function ctPhase(phase: number): Uint8Array {
  const out = new Uint8Array(DIMS ** 3);
  const rb = BLOOD_MM[phase]!,
    rm = rb + SHELL_MM;
  const c = (DIMS - 1) / 2;
  // A nodule in the shell, above the blood pool (moves with it).
  const nodule = [0, 0, rb + SHELL_MM / 2];
  const ramp = (d: number, r: number) => Math.min(1, Math.max(0, (d - r) / SPACING + 0.5));
  for (let k = 0, i = 0; k < DIMS; k++)
    for (let y = 0; y < DIMS; y++)
      for (let x = 0; x < DIMS; x++, i++) {
        const p = [x - c, y - c, k - c].map((v) => v * SPACING);
        const d = Math.hypot(...p);
        const outer = ramp(d, rm),
          inner = ramp(d, rb);
        let hu = HU.blood + (HU.muscle - HU.blood) * inner;
        hu += (HU.air - hu) * outer;
        const dn = Math.hypot(...p.map((v, a) => v - nodule[a]!));
        hu += (HU.calcium - hu) * (1 - ramp(dn, 3.5));
        out[i] = byteOfHu(CT_VALUES, hu);
      }
  return out;
}

let browser: Browser, page: Page, log: PageLog, study: Study;
let own: Awaited<ReturnType<typeof ownStudies>>;

beforeAll(async () => {
  own = await ownStudies('ct');
  const dir = join(own.dir, 'sphere');
  await writeStudy(
    dirSink(dir),
    {
      label: 'Synthetic CT sphere',
      heartRateBpm: 70,
      grids: { mr: centeredGrid([DIMS, DIMS, DIMS], [SPACING, SPACING, SPACING], [0, 0, 0]) },
      modalities: {
        mr: {
          grid: 'mr',
          phaseTimes: [0, 1 / 3, 2 / 3],
          scanner: 'CT',
          values: { ...CT_VALUES },
        },
      },
      channels: [{ id: 'mr', kind: 'intensity', modality: 'mr' }],
    },
    (_, phase) => ctPhase(phase),
  );
  study = await openStudy(dirSource(dir));
  browser = await sharedBrowser();
  page = await browser.newPage({ viewport: { width: 720, height: 460 } });
  log = watchConsole(page);
  await page.goto(appUrl(own.ref('sphere')));
  expect((await waitForApp(page)).error).toBeNull();
  await waitForResident(page);
}, 300_000);

afterAll(async () => {
  await browser?.close();
  await own?.remove();
});

const call = <T>(fn: string, ...args: unknown[]): Promise<T> => callProbe<T>(page, fn, ...args);
const docLut = () =>
  page.evaluate(() => (window as unknown as ProbeWindow).__atrium.collab().scene.channels.mr!.lut);
const CT = { scanner: 'CT', values: CT_VALUES } as const;
/** The primary channel's row of a snapshot's lookup-table texture. */
const mrRow = (snap: Snapshot) =>
  snap.lut.slice(LUT_ROW.mr * LUT_SIZE * 4, (LUT_ROW.mr + 1) * LUT_SIZE * 4);
const placed = (name: string) => Array.from(buildLut(presetPoints('mr', name, CT)));

async function frame(): Promise<Snapshot> {
  await call('configure', { jitter: false, position: 0 });
  await call('setCamera', zUpCamera([0, -260, 70], [0, 0, 0], { fov: 30, near: 1, far: 3000 }));
  return call<Snapshot>('snapshot');
}

describe('a CT study', () => {
  it('names its primary channel CT: channels, status line, slice source', async () => {
    const legends = await page.locator('fieldset > legend').allTextContents();
    expect(legends).toContain('CT');
    expect(legends).not.toContain('MR');
    expect(await page.getByLabel('Show CT', { exact: true }).count()).toBe(1);
    expect(await page.getByLabel('MR lookup table').count()).toBe(0);
    await expect
      .poll(() => page.locator('#status').textContent())
      .toMatch(new RegExp(`^${PHASES} CT phases resident`));
    expect(await page.getByLabel('Slice source').locator('option').allTextContents()).toEqual([
      'CT',
      'Ultrasound',
    ]);
  });

  it('lists the CT presets and shows the CT default, the document untouched', async () => {
    const table = page.getByLabel('CT lookup table');
    const options = await table
      .locator('option:not([disabled])')
      .evaluateAll((os) => os.map((o) => (o as HTMLOptionElement).value));
    expect(options).toEqual(lutPresetNames('mr', 'CT'));
    expect(await table.inputValue()).toBe('contrast blood pool');
    expect(await docLut()).toBe('blood pool'); // the MR default, still: nothing was written
  });

  it('renders the CT default placed in HU, as the CPU reference does', async () => {
    const snap = await frame();
    expect(snap.params.defines).toHaveProperty('CH_MR');
    expect(mrRow(snap)).toEqual(placed('contrast blood pool'));
    await expectMatchesReference(study, snap, 'ct-contrast-blood-pool', {
      mean: 0.5,
      p99: 3,
      drawn: 0.03,
    });
  }, 180_000);

  it('a preset chosen in the panel writes the document and renders as the reference', async () => {
    const table = page.getByLabel('CT lookup table');
    for (const name of ['calcium', 'greyscale', 'myocardium']) {
      await table.selectOption(name);
      await expect.poll(docLut).toBe(name);
      expect(mrRow(await frame()), name).toEqual(placed(name));
    }
    const snap = await frame();
    await expectMatchesReference(study, snap, 'ct-myocardium', {
      mean: 0.5,
      p99: 3,
      drawn: 0.05,
    });
    expect(log.errors).toEqual([]);
  }, 180_000);

  it('the slice views window in HU', async () => {
    await page.getByRole('button', { name: 'Show slice views' }).click();
    const slices = () => call<{ drawn: number }>('slices');
    await expect.poll(async () => (await slices()).drawn, { timeout: 20_000 }).toBeGreaterThan(0);
    const win = page.getByLabel('Slice window (HU)'),
      lev = page.getByLabel('Slice level (HU)');
    const bounds = async (l: typeof win) =>
      l.evaluate((e) => {
        const i = e as HTMLInputElement;
        return [Number(i.min), Number(i.max), Number(i.value)];
      });
    expect(await bounds(win)).toEqual([61, 3060, 800]);
    expect(await bounds(lev)).toEqual([-1024, 2036, 200]);
    const readout = page.locator('#slice-window-readout');
    await expect.poll(() => readout.textContent()).toBe('W 800 · L 200 HU');
    await win.fill('100');
    await lev.fill('400');
    await expect.poll(() => readout.textContent()).toBe('W 100 · L 400 HU');
    const r = await call<{ width: number; height: number; gpu: number[]; cpu: number[] }>(
      'sliceCheck',
      'axial',
      false,
    );
    let sum = 0;
    for (let i = 0; i < r.gpu.length; i++) sum += Math.abs(r.gpu[i]! - r.cpu[i]!);
    expect(sum / r.gpu.length, 'axial mean error vs CPU').toBeLessThan(1);
    // The centre is blood, byte 119 = 404 HU: (404 − (400 − 50)) / 100 of white.
    const centre = r.gpu[Math.floor(r.height / 2) * r.width + Math.floor(r.width / 2)]!;
    const want = (255 * (huOfByte(CT_VALUES, byteOfHu(CT_VALUES, HU.blood)) - 350)) / 100;
    expect(Math.abs(centre - want)).toBeLessThanOrEqual(3);
    expect(log.errors).toEqual([]);
  });
});
