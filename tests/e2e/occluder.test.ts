/**
 * The virtual occluder in the beating heart: GPU image of device + volume against the CPU
 * reference, a NaN sweep with the device in view (grazing rays, camera inside the device), and
 * interaction through accessible controls.
 */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { createHeart } from '../../app/shared/phantom/anatomy.ts';
import { axisToQuaternion } from '../../app/renderer/ui/occluderPanel.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { startStaticServer, type StaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp, watchConsole, type PageLog } from '../support/browser.ts';
import { referenceImage, type Snapshot } from '../support/reference.ts';
import { compareImages, saveComparison } from '../support/imageCompare.ts';

let server: StaticServer, browser: Browser, page: Page, log: PageLog, study: Study;
const septum = createHeart(0).septum;
const asd = septum.center as [number, number, number];
const normal = septum.normal as [number, number, number];

const call = <T>(fn: string, arg?: unknown): Promise<T> =>
  page.evaluate(
    ([f, a]) =>
      (window as unknown as Record<string, Record<string, (x: unknown) => unknown>>).__atrium![
        f as string
      ]!(a) as T,
    [fn, arg] as const,
  );

beforeAll(async () => {
  study = await openStudy(dirSource(inject('studyDir')));
  server = await startStaticServer({ webRoot: 'dist/web', studyDir: inject('studyDir') });
  browser = await launchChromium();
  page = await browser.newPage({ viewport: { width: 640, height: 420 } });
  log = watchConsole(page);
  await page.goto(`${server.url}?dpr=1`);
  expect((await waitForApp(page)).ready).toBe(true);
  await page.waitForFunction(
    () => (window as unknown as { __atrium: { allResident: boolean } }).__atrium.allResident,
    null,
    { timeout: 120_000 },
  );
  // The device in the defect, its axis along the septal normal; looking at it from the RA side,
  // obliquely, with the right heart hidden so the device is in view.
  await call('configure', {
    occluder: {
      visible: true,
      pose: { position: asd, rotation: axisToQuaternion(normal), scale: 1 },
    },
  });
  await page.getByLabel('Show Right atrium + ventricle').uncheck();
  const eye = [
    asd[0] - normal[0] * 160 + 40,
    asd[1] - normal[1] * 160 - 90,
    asd[2] - normal[2] * 160 + 30,
  ];
  await call('setCamera', {
    position: eye,
    target: asd,
    up: [0, 0, 1],
    fov: 30,
    near: 0.5,
    far: 3000,
  });
});
afterAll(async () => {
  await browser?.close();
  await server?.close();
});

async function compare(name: string, tol = { mean: 1, p99: 6 }) {
  const nf = await call<{ nan: number; inf: number }>('nonFinite');
  expect(nf, `${name}: non-finite`).toMatchObject({ nan: 0, inf: 0 });
  const snap = await call<Snapshot>('snapshot');
  const gpu = new Uint8Array(Buffer.from(snap.pixelsBase64, 'base64'));
  const cpu = await referenceImage(study, snap);
  const st = compareImages(gpu, cpu, snap.background);
  if (st.meanError >= tol.mean || st.p99Error > tol.p99)
    saveComparison(`occluder-${name}`, snap.width, snap.height, gpu, cpu);
  expect(st.meanError, `${name}: mean error`).toBeLessThan(tol.mean);
  expect(st.p99Error, `${name}: p99 error`).toBeLessThanOrEqual(tol.p99);
  return { gpu, snap };
}

describe('occluder in the volume', () => {
  it('device + volume matches the CPU reference', async () => {
    const { snap } = await compare('in-defect');
    expect(snap.params.defines.USE_OCCLUDER).toBe('');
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
    const eye = [
      asd[0] - normal[0] * 160 + 40,
      asd[1] - normal[1] * 160 - 90,
      asd[2] - normal[2] * 160 + 30,
    ];
    await call('setCamera', {
      position: eye,
      target: asd,
      up: [0, 0, 1],
      fov: 30,
      near: 0.5,
      far: 3000,
    });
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
});
