/**
 * The virtual occluder in the beating heart: GPU image of device + volume against the CPU
 * reference, a NaN sweep with the device in view (grazing rays, camera inside the device), and
 * interaction through accessible controls.
 */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { createHeart } from '../../app/shared/phantom/anatomy.ts';
import { septalAxes } from '../../app/shared/plan/septalFrame.ts';
import { axisToQuaternion } from '../../app/shared/occluder/pose.ts';
import { suggestSize } from '../../app/shared/occluder/catalogue.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { openApp } from '../support/e2e.ts';
import { type PageLog, callProbe } from '../support/browser.ts';
import { expectMatchesReference, referenceScene, type Snapshot } from '../support/reference.ts';
import { renderPixel } from '../../app/shared/render/cpuRaycast.ts';
import { MIN_PICK_ALPHA } from '../../app/shared/render/pick.ts';

let browser: Browser, page: Page, log: PageLog, study: Study;
const septum = createHeart(0).septum;
const asd = septum.center as [number, number, number];
const normal = septum.normal as [number, number, number];
/** Looking at the defect obliquely from the right-atrial side. */
const deviceView = {
  position: [
    asd[0] - normal[0] * 160 + 40,
    asd[1] - normal[1] * 160 - 90,
    asd[2] - normal[2] * 160 + 30,
  ],
  target: asd,
  up: [0, 0, 1],
  fov: 30,
  near: 0.5,
  far: 3000,
};

const call = <T>(fn: string, arg?: unknown): Promise<T> => callProbe<T>(page, fn, arg);
/** A white lookup table from (value, opacity) stops: what is opaque matters here, not colour. */
const whiteTable = (...stops: [x: number, a: number][]) =>
  stops.map(([x, a]) => ({ x, r: 1, g: 1, b: 1, a }));

beforeAll(async () => {
  study = await openStudy(dirSource(inject('studyDir')));
  ({ browser, page, log } = await openApp({
    viewport: { width: 640, height: 420 },
    resident: true,
  }));
  // The device in the defect, its axis along the septal normal; looking at it from the RA side,
  // obliquely, with the right heart hidden so the device is in view.
  await call('configure', {
    occluder: {
      visible: true,
      pose: { position: asd, rotation: axisToQuaternion(normal), scale: 1 },
    },
  });
  await page.getByLabel('Show Right atrium + ventricle').uncheck();
  await call('setCamera', deviceView);
});
afterAll(async () => {
  await browser?.close();
});

async function compare(name: string, tol = { mean: 1, p99: 6 }) {
  const nf = await call<{ nan: number; inf: number }>('nonFinite');
  expect(nf, `${name}: non-finite`).toMatchObject({ nan: 0, inf: 0 });
  const snap = await call<Snapshot>('snapshot');
  return expectMatchesReference(study, snap, `occluder-${name}`, tol);
}

describe('occluder in the volume', () => {
  it('device + volume matches the CPU reference', async () => {
    const { snap } = await compare('in-defect');
    expect(snap.params.defines.USE_OCCLUDER).toBe('');
    // A translucent device (the seed's TransSurf) is composited among the volume samples.
    await call('configure', { occluder: { opacity: 0.5 } });
    await compare('translucent');
    await call('configure', { occluder: { opacity: 1 } });
  });

  it('stays finite with rays grazing the discs and the camera inside the device', async () => {
    // In the plane of the LA disc, looking across it.
    const side = [normal[1], -normal[0], 0];
    const l = Math.hypot(...side);
    const inPlane = [
      asd[0] + normal[0] * 4 - (side[0]! / l) * 150,
      asd[1] + normal[1] * 4 - (side[1]! / l) * 150,
      asd[2] + normal[2] * 4,
    ];
    await call('setCamera', {
      position: inPlane,
      target: [asd[0] + normal[0] * 4, asd[1] + normal[1] * 4, asd[2] + normal[2] * 4],
      up: [0, 0, 1],
      fov: 20,
      near: 0.5,
      far: 3000,
    });
    await compare('grazing');
    await call('setCamera', {
      position: asd,
      target: [asd[0] + normal[0], asd[1] + normal[1], asd[2] + normal[2]],
      up: [0, 0, 1],
      fov: 60,
      near: 0.5,
      far: 3000,
    });
    const { gpu } = await compare('inside');
    // Inside the device every pixel shows the device surface (it is opaque).
    expect(gpu.every((v, i) => i % 4 === 3 || v > 0)).toBe(true);
  });

  it('resize, detach and move through accessible controls change the rendered device', async () => {
    await call('setCamera', deviceView);
    const shot = async () => (await call<Snapshot>('snapshot')).pixelsBase64;
    const a = await shot();
    await page.getByLabel('Catalogue size').selectOption('ASO 30 mm');
    await expect.poll(() => page.getByLabel('Waist diameter (mm)').inputValue()).toBe('30');
    const b = await shot();
    expect(b).not.toBe(a);
    await page.getByRole('button', { name: 'Detach cable' }).click();
    await expect
      .poll(() => page.getByRole('button', { name: 'Attach cable' }).isVisible())
      .toBe(true);
    const c = await shot();
    expect(c).not.toBe(b);
    const x = page.getByLabel('Occluder x (mm)');
    await x.fill(String(asd[0] + 10));
    await x.press('Enter');
    const d = await compare('moved');
    expect(d.snap.params.uniforms.occluder.uOccPos[0]).toBeCloseTo(asd[0] + 10, 6);
    expect(d.snap.params.uniforms.occluder.uOccCable).toBe(0);
    await page.getByRole('button', { name: 'Reset occluder' }).click();
    expect(log.errors).toEqual([]);
  });

  it('moving the device rewrites nothing in the header; a new heart rate does', async () => {
    // Every scene change asks the header for its line; a line that says the same is not written
    // again (each write was a relayout and repaint on every peer, per remote change: bench:sync's
    // eight peers converged 8× slower for it).
    await page.evaluate(() => {
      const w = window as unknown as { headerWrites: number };
      w.headerWrites = 0;
      new MutationObserver((m) => (w.headerWrites += m.length)).observe(
        document.getElementById('status')!,
        { childList: true, characterData: true, subtree: true },
      );
    });
    const writes = () =>
      page.evaluate(() => (window as unknown as { headerWrites: number }).headerWrites);
    for (let i = 0; i < 20; i++) {
      await call('benchWrite', asd[0] + i);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(r)));
    }
    expect((await call<{ devicePosition: number[] }>('collab')).devicePosition[0]).toBe(
      asd[0] + 19,
    );
    expect(await writes()).toBe(0);
    const bpm = page.getByLabel('Heart rate (bpm)');
    const was = await bpm.inputValue();
    await bpm.fill('91');
    await bpm.press('Enter');
    await expect.poll(() => page.locator('#status').textContent()).toMatch(/· 91 bpm$/);
    expect(await writes()).toBeGreaterThan(0);
    await bpm.fill(was);
    await bpm.press('Enter');
    await page.getByRole('button', { name: 'Reset occluder' }).click();
    expect(log.errors).toEqual([]);
  });

  it('the caliper measures the defect on the anatomy and suggests the catalogue size', async () => {
    // Septum tissue opaque, blood and fat transparent, masks and device hidden; a clipping plane
    // 6 mm on the right-atrial side of the septum opens the view onto it.
    await call('configure', {
      shading: false,
      occluder: { visible: false },
      lutPoints: {
        mr: whiteTable([0, 0], [0.25, 0], [0.3, 0.6], [0.44, 0.6], [0.47, 0]),
      },
      clipPlanes: [
        [
          normal[0],
          normal[1],
          normal[2],
          -(normal[0] * asd[0] + normal[1] * asd[1] + normal[2] * asd[2]) + 6,
        ],
      ],
    });
    for (const n of ['Left atrium + aorta', 'LV myocardium'])
      await page.getByLabel(`Show ${n}`, { exact: true }).uncheck();
    await call('setCamera', {
      position: [asd[0] - normal[0] * 250, asd[1] - normal[1] * 250, asd[2] - normal[2] * 250],
      target: asd,
      up: [0, 0, 1],
      fov: 20,
      near: 0.5,
      far: 3000,
    });
    // Two points on the septum, 3 mm outside the hole's rim on opposite ends of its major axis
    // (supero-inferior, where the septum reaches furthest past the defect; a voxel is 1.5 mm).
    const up = septalAxes(normal).superior;
    const r = septum.asdMajorMm / 2 + 3;
    const rim = (k: number) => [0, 1, 2].map((i) => asd[i]! + k * r * up[i]!);
    await page.getByRole('button', { name: 'Measure defect' }).click();
    for (const k of [1, -1]) {
      const [x, y] = await call<[number, number]>('project', rim(k));
      await page.mouse.click(x, y);
    }
    const result = await call<{ points: number[][]; diameterMm: number }>('caliper');
    expect(result.points).toHaveLength(2);
    // Each point lies on the septum (within a voxel of its plane)…
    for (const p of result.points)
      expect(
        Math.abs(
          (p[0]! - asd[0]) * normal[0] +
            (p[1]! - asd[1]) * normal[1] +
            (p[2]! - asd[2]) * normal[2],
        ),
      ).toBeLessThan(3);
    // …and the distance is the rim-to-rim distance the anatomy has (the major axis + 2 × 3 mm).
    expect(result.diameterMm).toBeGreaterThan(2 * r - 1.5);
    expect(result.diameterMm).toBeLessThan(2 * r + 1.5);
    // The catalogue size for what was measured (2 mm over the diameter: 26 or 28 mm here).
    const model = suggestSize(result.diameterMm)!.model;
    await expect
      .poll(() => page.getByLabel('Defect diameter').textContent())
      .toBe(`Defect diameter ${result.diameterMm.toFixed(1)} mm — suggested ${model}`);
    expect(model).toMatch(/^ASO (26|28) mm$/);
    await page.getByRole('button', { name: 'Use suggested size' }).click();
    await expect.poll(() => page.getByLabel('Catalogue size').inputValue()).toBe(model);
    expect(log.errors).toEqual([]);
  });

  it('the caliper picks on translucent tissue, draws its line, clears, and Esc ends measuring', async () => {
    // A translucent view (no clip plane, a faint table): the ray never reaches ½ opacity there,
    // which is where the caliper used to say "No surface under that point".
    await call('configure', { clipPlanes: [] });
    const [x, y] = await call<[number, number]>('project', asd);
    const rect = (await page.locator('#viewport canvas').boundingBox())!;
    let found = false;
    for (const a of [0.02, 0.01, 0.005, 0.0025, 0.00125]) {
      await call('configure', {
        lutPoints: {
          mr: whiteTable([0, 0], [0.3, 0], [0.35, a], [1, a]),
        },
      });
      const scene = await referenceScene(study, await call<Snapshot>('snapshot'));
      const surface: { alpha: number; t: number; final?: number } = { alpha: 0.5, t: -1 };
      renderPixel(scene, Math.floor(x - rect.x), Math.floor(rect.y + rect.height - y), surface);
      if (surface.t < 0 && surface.final! >= MIN_PICK_ALPHA) {
        found = true;
        break;
      }
    }
    expect(found, 'a table under which the pixel stays below ½ opacity').toBe(true);
    await page.getByRole('button', { name: 'Measure defect' }).click();
    expect(await page.locator('#viewport').getAttribute('data-measuring')).toBe('');
    await page.getByRole('button', { name: 'Measuring… (Esc stops)' }).waitFor();
    await page.mouse.click(x, y);
    await page.mouse.click(x + 40, y);
    const result = await call<{ points: number[][]; diameterMm: number }>('caliper');
    expect(result.points).toHaveLength(2);
    // The line joins the two markers on the view.
    await page.locator('.caliper-line').waitFor();
    const line = page.locator('.caliper-line line');
    const ends = await line.evaluate((l) =>
      ['x1', 'y1', 'x2', 'y2'].map((k) => Number(l.getAttribute(k))),
    );
    const view = (await page.locator('#viewport').boundingBox())!;
    expect(Math.abs(view.x + ends[0]! - x)).toBeLessThan(3);
    expect(Math.abs(view.x + ends[2]! - (x + 40))).toBeLessThan(3);
    // Clear removes them.
    await page.getByRole('button', { name: 'Clear measurement' }).click();
    expect((await call<{ points: number[][] }>('caliper')).points).toHaveLength(0);
    await page.locator('.caliper-line').waitFor({ state: 'hidden' });
    // Esc ends a measurement in progress.
    await page.getByRole('button', { name: 'Measure defect' }).click();
    await page.keyboard.press('Escape');
    await page.getByRole('button', { name: 'Measure defect' }).waitFor();
    expect(await page.locator('#viewport').getAttribute('data-measuring')).toBeNull();
    expect(log.errors).toEqual([]);
  });
});
