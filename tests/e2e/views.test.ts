/**
 * Seeing the defect: the standard views computed from the study (camera and the clip plane that
 * opens them, against the septal plane and LV axis the masks give), the clip planes as rows and
 * outlines — each selectable and moved alone, its sign named —, and the slice views beside the
 * 3D view: each pane's pixels against the CPU's float64 twin of the same samples, the beat with
 * nothing uploaded, the crosshair, the mask outlines, the device's cross-section and the caliper
 * in a slice. Real Chromium, WebGL2 on SwiftShader, the demo phantom.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import type { ProbeWindow, ProbePane, ProbeSlices } from '../../app/renderer/probe/probeTypes.ts';
import { openApp } from '../support/e2e.ts';
import { callProbe, type PageLog } from '../support/browser.ts';

type V3 = [number, number, number];
let browser: Browser, page: Page, log: PageLog;
const call = <T>(fn: string, ...args: unknown[]): Promise<T> => callProbe<T>(page, fn, ...args);
const dot = (a: readonly number[], b: readonly number[]) =>
  a[0]! * b[0]! + a[1]! * b[1]! + a[2]! * b[2]!;
const unit = (a: number[]) => a.map((x) => x / Math.hypot(...a));
const deg = (a: readonly number[], b: readonly number[]) =>
  (Math.acos(Math.min(1, Math.abs(dot(unit([...a]), unit([...b]))))) * 180) / Math.PI;
const scene = () => page.evaluate(() => (window as unknown as ProbeWindow).__atrium.collab().scene);
const slices = () => call<ProbeSlices>('slices');
/** SwiftShader draws a frame of four panes and the 3D view in well under this, but not in 1 s. */
const T = { timeout: 20_000 };

beforeAll(async () => {
  ({ browser, page, log } = await openApp({
    viewport: { width: 1200, height: 760 },
    resident: true,
  }));
});
afterAll(async () => {
  await browser?.close();
});

describe('standard views', () => {
  it('left-atrial en face looks square onto the septum from the left atrium, its near side cut away, one undo step', async () => {
    await page.getByRole('button', { name: 'Left atrium en face' }).click();
    await expect
      .poll(() => page.getByRole('status', { name: 'View' }).innerText(), T)
      .toMatch(/^Left atrium en face, from the atrial masks’ interface at phase 1$/);
    const a = (await call<{ septum: { normal: V3; center: V3 } }>('anatomy')).septum;
    const cam = await call<{ position: V3; target: V3 }>('getCamera');
    const look = cam.target.map((x, i) => x - cam.position[i]!);
    expect(deg(look, a.normal)).toBeLessThan(0.5);
    expect(dot(look, a.normal)).toBeLessThan(0); // from the left atrium towards the right
    expect(Math.hypot(...cam.target.map((x, i) => x - a.center[i]!))).toBeLessThan(0.01);
    const planes = (await scene()).clipPlanes;
    expect(planes).toHaveLength(1);
    const [nx, ny, nz, d] = planes[0]!;
    expect(dot([nx, ny, nz], cam.position) + d).toBeLessThan(0); // the camera's side is cut
    expect(dot([nx, ny, nz], a.center) + d).toBeGreaterThan(0); // the septum is kept
    // The row names the sign by the atria; the outline is drawn.
    await expect
      .poll(() => page.getByLabel('Plane 1 depth (mm, + toward the right atrium)').isVisible(), T)
      .toBe(true);
    await expect.poll(() => page.locator('svg.clip-outlines polygon').count(), T).toBe(1);
    expect(
      (await page.locator('svg.clip-outlines polygon').getAttribute('points'))!.split(' ').length,
    ).toBeGreaterThanOrEqual(3);
    // The view's clip plane is one undo step.
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('Control+z');
    await expect.poll(async () => (await scene()).clipPlanes.length, T).toBe(0);
    await page.keyboard.press('Control+Shift+z');
    await expect.poll(async () => (await scene()).clipPlanes.length, T).toBe(1);
  });

  it('right-atrial en face and short axis come from the septum and the LV long axis', async () => {
    const a = await call<{ septum: { normal: V3 }; lv: { axis: V3; center: V3 } }>('anatomy');
    expect(await call<string>('standardView', 'ra-en-face')).toMatch(/^Right atrium en face/);
    let cam = await call<{ position: V3; target: V3 }>('getCamera');
    let look = cam.target.map((x, i) => x - cam.position[i]!);
    expect(deg(look, a.septum.normal)).toBeLessThan(0.5);
    expect(dot(look, a.septum.normal)).toBeGreaterThan(0); // from the right atrium
    await expect
      .poll(() => page.getByLabel('Plane 1 depth (mm, + toward the left atrium)').isVisible(), T)
      .toBe(true);
    expect(await call<string>('standardView', 'short-axis')).toMatch(/^Short axis/);
    cam = await call<{ position: V3; target: V3 }>('getCamera');
    look = cam.target.map((x, i) => x - cam.position[i]!);
    expect(deg(look, a.lv.axis)).toBeLessThan(0.5);
    expect(dot(look, a.lv.axis)).toBeLessThan(0); // from the apex towards the base
    expect(await call<string>('standardView', 'four-chamber')).toMatch(/^Four-chamber/);
    cam = await call<{ position: V3; target: V3 }>('getCamera');
    look = cam.target.map((x, i) => x - cam.position[i]!);
    expect(Math.abs(dot(unit(look), a.lv.axis))).toBeLessThan(0.01); // the long axis in the plane
  });

  it('with the device placed, the en face view looks along its axis at its centre', async () => {
    await page.getByLabel('Show occluder').check();
    const text = await call<string>('standardView', 'la-en-face');
    expect(text).toMatch(/from the device axis/);
    const s = await scene();
    const cam = await call<{ position: V3; target: V3 }>('getCamera');
    expect(Math.hypot(...cam.target.map((x, i) => x - s.occluder.position[i]!))).toBeLessThan(0.01);
    const look = cam.target.map((x, i) => x - cam.position[i]!);
    expect(deg(look, [1, 0, 0])).toBeLessThan(0.5); // the home pose's axis is +x
    await page.getByLabel('Show occluder').uncheck();
    await call('standardView', 'front');
    await expect.poll(async () => (await scene()).clipPlanes.length, T).toBe(0);
  });

  it('clip planes: each is selected and moved alone, by its row or its outline', async () => {
    const add = page.getByRole('button', { name: 'Add clip plane facing the view' });
    await add.click();
    await call('setCamera', { position: [400, 8, 10], target: [5, 8, 10], up: [0, 0, 1] });
    await add.click();
    await expect.poll(async () => (await scene()).clipPlanes.length, T).toBe(2);
    const before = (await scene()).clipPlanes;
    // From the front the first plane cuts toward posterior; the second, from the left, toward the right.
    await expect
      .poll(() => page.getByLabel(/^Plane 1 depth \(mm, \+ toward posterior\)$/).isVisible(), T)
      .toBe(true);
    await expect
      .poll(() => page.getByLabel(/^Plane 2 depth \(mm, \+ toward right\)$/).isVisible(), T)
      .toBe(true);
    const depth1 = page.getByLabel(/^Plane 1 depth/);
    const was = Number(await depth1.inputValue());
    await depth1.fill(String(was + 10));
    await expect.poll(async () => (await scene()).clipPlanes[0]![3], T).not.toBe(before[0]![3]);
    const after = (await scene()).clipPlanes;
    expect(after[0]![3]).toBeCloseTo(before[0]![3]! - 10, 6); // + cuts 10 mm deeper
    expect(after[1]).toEqual(before[1]); // the other plane did not move
    await expect
      .poll(
        () =>
          page.getByRole('button', { name: 'Plane 1', exact: true }).getAttribute('aria-pressed'),
        T,
      )
      .toBe('true');
    // The second plane's outline selects it.
    await page.locator('svg.clip-outlines polygon[data-plane="1"]').dispatchEvent('click');
    await expect
      .poll(
        () =>
          page.getByRole('button', { name: 'Plane 2', exact: true }).getAttribute('aria-pressed'),
        T,
      )
      .toBe('true');
    await expect
      .poll(() => page.locator('svg.clip-outlines polygon.selected').getAttribute('data-plane'), T)
      .toBe('1');
    await page.getByRole('button', { name: 'Remove plane 1' }).click();
    await expect.poll(async () => (await scene()).clipPlanes, T).toEqual([after[1]]);
    await page.getByRole('button', { name: 'Remove clip planes' }).click();
    await call('standardView', 'front');
  });
});

describe('slice views', () => {
  const check = (pane: ProbePane, masks = false) =>
    call<{
      width: number;
      height: number;
      gpu: number[];
      cpu: number[];
      outline: Record<string, number>;
    }>('sliceCheck', pane, masks);
  /** Do something, then wait until the panes have been drawn since. */
  const thenDrawn = async (action: () => Promise<unknown>) => {
    const n = (await slices()).drawn;
    await action();
    await expect.poll(async () => (await slices()).drawn, T).toBeGreaterThan(n);
  };

  it('open beside the 3D view: each pane matches the CPU twin of its samples', async () => {
    const canvas = page.locator('#viewport canvas');
    const wide = (await canvas.boundingBox())!.width;
    await page.getByRole('button', { name: 'Show slice views' }).click();
    await expect.poll(async () => (await slices()).drawn, T).toBeGreaterThan(0);
    expect((await canvas.boundingBox())!.width).toBeLessThan(wide * 0.75); // the 3D view made room
    // A window other than the default, so the test holds the windowing too.
    await page.getByLabel('Slice window').fill('0.6');
    await page.getByLabel('Slice level').fill('0.45');
    for (const pane of ['axial', 'coronal', 'sagittal', 'oblique'] as const) {
      const r = await check(pane);
      expect(r.width * r.height, pane).toBeGreaterThan(100 * 100);
      let worst = 0,
        over = 0,
        sum = 0;
      for (let i = 0; i < r.gpu.length; i++) {
        const e = Math.abs(r.gpu[i]! - r.cpu[i]!);
        worst = Math.max(worst, e);
        sum += e;
        if (e > 3) over++;
      }
      // SwiftShader filters with 8-bit weights; a box edge may fall between two samples.
      expect(sum / r.gpu.length, `${pane} mean error`).toBeLessThan(1);
      expect(over / r.gpu.length, `${pane} pixels off by more than 3/255`).toBeLessThan(0.005);
      // Not a blank pane: the heart is in it, with contrast.
      expect(Math.max(...r.cpu) - Math.min(...r.cpu), pane).toBeGreaterThan(150);
    }
    expect(log.errors).toEqual([]);
  });

  it('follow the beat with nothing uploaded', async () => {
    const a = await check('coronal');
    const before = (await slices()).drawn;
    const played = await call<{ frames: number; uploadBytes: number }>('playFor', 1500);
    expect(played.uploadBytes).toBe(0);
    // The panes are drawn with the 3D view's frames (one draw per frame the beat moves on).
    const drawn = (await slices()).drawn - before;
    expect(drawn).toBeGreaterThanOrEqual(2);
    expect(drawn).toBeGreaterThanOrEqual(played.frames / 2);
    await thenDrawn(() => call('configure', { position: 8 }));
    const b = await check('coronal');
    let changed = 0;
    for (let i = 0; i < a.gpu.length; i++) if (Math.abs(a.gpu[i]! - b.gpu[i]!) > 20) changed++;
    expect(changed / a.gpu.length).toBeGreaterThan(0.01); // the heart contracted
    const c = await check('coronal');
    expect(c.gpu).toEqual(b.gpu); // and stays put while paused
  });

  it('a click on a slice moves the crosshair; the other slices follow', async () => {
    const s0 = await slices();
    const r = s0.rects.axial;
    await page.mouse.click(r.x + r.width * 0.3, r.y + r.height * 0.6);
    await expect.poll(async () => (await slices()).crosshair, T).not.toEqual(s0.crosshair);
    const s1 = await slices();
    expect(s1.crosshair[2]).toBeCloseTo(s0.crosshair[2], 6); // in the axial plane
    const p = s0.planes.axial!;
    const sx = 0.3 * 2 - 1,
      sy = 1 - 0.6 * 2;
    const want = [0, 1].map((k) => p.origin[k]! + sx * p.right[k]! + sy * p.up[k]!);
    expect(s1.crosshair[0]).toBeCloseTo(want[0]!, 0);
    expect(s1.crosshair[1]).toBeCloseTo(want[1]!, 0);
    // The coronal slice moved to the crosshair's y, the sagittal to its x.
    expect(s1.planes.coronal!.origin[1]).toBeCloseTo(s1.crosshair[1], 6);
    expect(s1.planes.sagittal!.origin[0]).toBeCloseTo(s1.crosshair[0], 6);
    // The wheel steps a slice by a voxel.
    await page.mouse.move(r.x + r.width / 2, r.y + r.height / 2);
    await page.mouse.wheel(0, -100);
    await expect
      .poll(async () => (await slices()).crosshair[2], T)
      .toBeCloseTo(s1.crosshair[2] + 1.48, 3);
  });

  it('Shift + hover over the 3D view moves the crosshair to the anatomy under the pointer', async () => {
    const before = (await slices()).crosshair;
    const box = (await page.locator('#viewport canvas').boundingBox())!;
    await page.keyboard.down('Shift');
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.move(box.x + box.width / 2 + 3, box.y + box.height / 2 + 2);
    await expect.poll(async () => (await slices()).crosshair, T).not.toEqual(before);
    await page.keyboard.up('Shift');
    const p = (await slices()).crosshair;
    // A point on the anatomy: inside the MR volume's box, not the old crosshair.
    expect(p.every((x) => Number.isFinite(x))).toBe(true);
    expect(Math.hypot(...p.map((x, i) => x - before[i]!))).toBeGreaterThan(1);
  });

  it('outline the masks shown in 3D, and only those', async () => {
    // The oblique slice (no device: along the septal normal) crosses both atria.
    expect((await scene()).channels.laa!.visible).toBe(true);
    const a = await check('oblique', true);
    expect(a.outline.laa).toBeGreaterThan(50);
    expect(a.outline.rav).toBeGreaterThan(50);
    await thenDrawn(() => page.getByLabel('Show Left atrium + aorta').uncheck());
    const b = await check('oblique', true);
    expect(b.outline.laa).toBe(0);
    expect(b.outline.rav).toBeGreaterThan(50);
    await page.getByLabel('Show Left atrium + aorta').check();
  });

  it('show the device cross-section, and the caliper measures in a slice', async () => {
    await page.getByLabel('Show occluder').check();
    await thenDrawn(() => page.getByLabel('Oblique slice').selectOption('along the axis'));
    const devicePixels = () =>
      page.evaluate(() => {
        const c = document.querySelector('canvas[data-pane="oblique"]') as HTMLCanvasElement;
        const d = c.getContext('2d')!.getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 0; i < d.length; i += 4)
          if (d[i] === 0xcf && d[i + 1] === 0xe6 && d[i + 2] === 0xff) n++;
        return n;
      });
    expect(await devicePixels()).toBeGreaterThan(20);
    await thenDrawn(() => page.getByLabel('Show occluder').uncheck());
    expect(await devicePixels()).toBe(0);
    // Two clicks in the oblique slice: the caliper's points are those slice points.
    const s = await slices();
    const r = s.rects.oblique,
      p = s.planes.oblique!;
    await page.getByRole('button', { name: 'Measure defect' }).click();
    const at = [
      [0.42, 0.5],
      [0.58, 0.45],
    ];
    for (const [fx, fy] of at) await page.mouse.click(r.x + r.width * fx!, r.y + r.height * fy!);
    const cal = await call<{ points: V3[]; diameterMm: number }>('caliper');
    const world = at.map(([fx, fy]) =>
      [0, 1, 2].map((k) => p.origin[k]! + (fx! * 2 - 1) * p.right[k]! + (1 - fy! * 2) * p.up[k]!),
    );
    expect(cal.points).toHaveLength(2);
    for (let i = 0; i < 2; i++)
      for (let k = 0; k < 3; k++) expect(cal.points[i]![k]).toBeCloseTo(world[i]![k]!, 0);
    expect(cal.diameterMm).toBeCloseTo(
      Math.hypot(...world[0]!.map((x, k) => x - world[1]![k]!)),
      1,
    );
    await expect
      .poll(() => page.getByLabel('Defect diameter').innerText(), T)
      .toMatch(/^Defect diameter \d+\.\d mm/);
    expect(log.errors).toEqual([]);
  });
});
