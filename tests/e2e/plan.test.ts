/**
 * The closure plan in the app: the defect measured per phase in the page's worker against the
 * demo phantom's truth file; the device placed in the defect following the beating septum — its
 * drawn disc's centre, found in the GPU's pixels, on the true defect centre's projection at
 * every phase tried, and a pinned one staying put; a landmark placed by a click and carried to
 * the rims; the report's HTML parsed for every section, its images non-blank, and its PDF.
 * Real Chromium, WebGL2 on SwiftShader, the demo phantom.
 */
import { readFileSync } from 'node:fs';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import type { ProbePlan, ProbeSnapshot, ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import type { PhantomTruth } from '../../app/shared/phantom/phantom.ts';
import { reportHtml, type ReportInput } from '../../app/shared/plan/report.ts';
import { truthPathFor } from '../../preprocess/writePhantom.ts';
import { openApp } from '../support/e2e.ts';
import { callProbe, type PageLog } from '../support/browser.ts';

type V3 = [number, number, number];
let browser: Browser, page: Page, log: PageLog;
let truth: PhantomTruth;
const call = <T>(fn: string, ...args: unknown[]): Promise<T> => callProbe<T>(page, fn, ...args);
const dist = (a: readonly number[], b: readonly number[]) =>
  Math.hypot(a[0]! - b[0]!, a[1]! - b[1]!, a[2]! - b[2]!);
const T = { timeout: 60_000 };
type Device = {
  shown: { position: V3; visible: boolean };
  stored: { position: V3; frame: string };
};

beforeAll(async () => {
  const dir = inject('studyDir');
  truth = JSON.parse(readFileSync(truthPathFor(dir), 'utf8')) as PhantomTruth;
  ({ browser, page, log } = await openApp({
    viewport: { width: 1100, height: 700 },
    resident: true,
  }));
  // The plan is measured once its section is on screen (or a device is shown).
  expect((await call<ProbePlan>('plan')).total).toBe(0);
  await page.locator('#plan').scrollIntoViewIfNeeded();
  // The planner's explicit signal: the plan with its rims' directions.
  await page.waitForFunction(
    () => (window as unknown as ProbeWindow).__atrium.plan().rimSources !== null,
    null,
    { timeout: 120_000 },
  );
}, 240_000);
afterAll(async () => {
  await browser?.close();
});

/** The centre of what differs from the background (the device alone is drawn), canvas CSS px. */
async function drawnCentre(): Promise<[number, number] | null> {
  const s = await call<ProbeSnapshot>('snapshot');
  const px = new Uint8Array(Buffer.from(s.pixelsBase64, 'base64'));
  const bg = s.background.map((v) => Math.round(v * 255));
  let n = 0,
    sx = 0,
    sy = 0;
  for (let row = 0; row < s.height; row++)
    for (let x = 0; x < s.width; x++) {
      const i = 4 * (row * s.width + x);
      if (
        Math.abs(px[i]! - bg[0]!) + Math.abs(px[i + 1]! - bg[1]!) + Math.abs(px[i + 2]! - bg[2]!) <
        24
      )
        continue;
      n++;
      sx += x + 0.5;
      sy += s.height - row - 0.5; // readPixels: bottom row first
    }
  return n > 50 ? [sx / n, sy / n] : null;
}

describe('the defect through the cycle', () => {
  it('every phase is measured in the page and matches the phantom (diameter ≤ 1 mm, centre ≤ 1 mm, rims ≤ 1.5 mm)', async () => {
    const plan = await call<ProbePlan>('plan');
    expect(plan.error).toBeNull();
    expect(plan.phases).toHaveLength(truth.septum.length);
    plan.phases!.forEach((m, k) => {
      const t = truth.septum[k]!;
      expect(m.ok, `phase ${k + 1}: ${m.reason}`).toBe(true);
      expect(Math.abs(m.maxDiameterMm! - t.maxDiameterMm), `phase ${k + 1}`).toBeLessThanOrEqual(1);
      expect(dist(m.center!, t.center), `phase ${k + 1}`).toBeLessThanOrEqual(1);
      for (const [id, r] of Object.entries(m.rimsMm!))
        expect(
          Math.abs(r! - t.rimsMm[id as keyof typeof t.rimsMm]),
          `${id} at ${k + 1}`,
        ).toBeLessThanOrEqual(1.5);
    });
    // The largest is named where the truth has it (ventricular systole, the atria full).
    const trueLargest = truth.septum.reduce(
      (b, t, k) => (t.maxDiameterMm > truth.septum[b]!.maxDiameterMm ? k : b),
      0,
    );
    expect(Math.abs(plan.largest!.phase - trueLargest)).toBeLessThanOrEqual(1);
    await expect
      .poll(() => page.getByRole('status', { name: 'Plan status' }).innerText(), T)
      .toMatch(new RegExp(`^Largest defect .* at phase ${plan.largest!.phase + 1} `));
    expect(await page.locator('#plan .plan-plot svg path.max').count()).toBe(1);
    expect(await page.locator('#plan .plan-diagram svg line.rim').count()).toBe(5);
  });
});

describe('a device that stays in the defect', () => {
  it('placed in the defect it follows the septum: its drawn centre is on the true defect centre at each phase', async () => {
    await page.getByRole('button', { name: 'Place the device in the defect' }).click();
    await expect.poll(async () => (await call<Device>('device')).stored.frame, T).toBe('septum');
    expect((await call<Device>('device')).stored.position).toEqual([0, 0, 0]);
    // Only the device drawn, seen from the right atrium along the end-diastolic normal.
    await call('configure', {
      channels: Object.fromEntries(
        ['mr', 'us', 'laa', 'myo', 'rav'].map((id) => [id, { visible: false }]),
      ),
    });
    const n0 = truth.septum[0]!.normal,
      c0 = truth.septum[0]!.center;
    await call('setCamera', {
      position: c0.map((x, i) => x - 220 * n0[i]!),
      target: c0,
      up: [0, 0, 1],
      fov: 30,
      near: 1,
      far: 3000,
    });
    const box = (await page.locator('#viewport canvas').boundingBox())!;
    const moved: number[] = [];
    for (const k of [0, 4, 7, 12]) {
      await call('configure', { position: k });
      const t = truth.septum[k]!.center;
      await expect
        .poll(async () => dist((await call<Device>('device')).shown.position, t), T)
        .toBeLessThan(1);
      const seen = (await drawnCentre())!;
      expect(seen).not.toBeNull();
      const [px, py] = await call<[number, number]>('project', t);
      const off = Math.hypot(seen[0] - (px - box.x), seen[1] - (py - box.y));
      expect(off, `phase ${k + 1}: drawn centre ${off.toFixed(1)} px from the defect`).toBeLessThan(
        4,
      );
      moved.push(dist(t, c0));
    }
    expect(Math.max(...moved)).toBeGreaterThan(4); // the septum did move under it
  });

  it('pinned, it stays where it was while the septum moves on', async () => {
    await call('configure', { position: 0 });
    await expect
      .poll(
        async () => dist((await call<Device>('device')).shown.position, truth.septum[0]!.center),
        T,
      )
      .toBeLessThan(1);
    const before = (await call<Device>('device')).shown.position;
    await page.getByLabel('Device follows the septum').uncheck();
    await expect.poll(async () => (await call<Device>('device')).stored.frame, T).toBe('world');
    expect(dist((await call<Device>('device')).stored.position, before)).toBeLessThan(1e-6);
    await call('configure', { position: 7 });
    // Phase 8 is on screen (the septum has moved on): the pinned device has not.
    await page.waitForFunction(() => (window as unknown as ProbeWindow).__atrium.mr.k0 === 7);
    expect(dist((await call<Device>('device')).shown.position, before)).toBeLessThan(1e-6);
    await page.getByLabel('Device follows the septum').check();
    await expect.poll(async () => (await call<Device>('device')).stored.frame, T).toBe('septum');
    // Following again from here: the same place now, carried with the septum from phase 8.
    expect(dist((await call<Device>('device')).shown.position, before)).toBeLessThan(1e-6);
  });
});

describe('landmarks and the report', () => {
  it('a landmark placed by a click on the anatomy gives its rim a direction of its own, shared in the document', async () => {
    await call('configure', {
      position: 0,
      occluder: { visible: false }, // a click on the device would select it instead
      channels: Object.fromEntries(
        ['mr', 'laa', 'myo', 'rav'].map((id) => [id, { visible: true }]),
      ),
    });
    await page.getByRole('button', { name: 'Front' }).click();
    await page.getByLabel('Landmark').selectOption('Aortic');
    await page.getByRole('button', { name: 'Place at the next click' }).click();
    const [x, y] = await call<[number, number]>('project', [-2.6, -3.2, 32]);
    await page.mouse.click(x, y);
    await expect
      .poll(async () => (await call<ProbePlan>('plan')).rimSources?.aorta, T)
      .toBe('placed');
    const landmarks = await page.evaluate(
      () =>
        (
          window as unknown as {
            __atrium: {
              collab(): { scene: { plan: { landmarks: Record<string, { phase: number }> } } };
            };
          }
        ).__atrium.collab().scene.plan.landmarks,
    );
    expect(landmarks.aorta?.phase).toBe(0);
    await page.getByRole('button', { name: 'Clear placed landmarks' }).click();
    await expect
      .poll(async () => (await call<ProbePlan>('plan')).rimSources?.aorta, T)
      .toBe('study');
  });

  it('the report has every section, non-blank device views, the comments, and prints to PDF', async () => {
    await page.getByLabel('Comment', { exact: true }).fill('Aortic rim adequate; ASO 24 planned.');
    await page.getByRole('button', { name: 'Add comment' }).click();
    await expect.poll(() => page.locator('#comment-list li').count(), T).toBeGreaterThan(0);
    const html = reportHtml(await call<ReportInput>('reportInput'));
    const doc = await browser.newPage();
    await doc.setContent(html);
    for (const id of [
      'summary',
      'participants',
      'device',
      'warnings',
      'cycle',
      'rims',
      'views',
      'comments',
    ])
      expect(await doc.locator(`#${id}`).count(), id).toBe(1);
    expect(await doc.locator('#summary').innerText()).toMatch(
      /Largest defect \d+\.\d × \d+\.\d mm at phase \d+/,
    );
    expect(await doc.locator('#cycle table tr').count()).toBe(truth.septum.length + 1);
    expect(await doc.locator('#comments').innerText()).toContain(
      'Aortic rim adequate; ASO 24 planned.',
    );
    expect(await doc.locator('#participants').innerText()).toMatch(
      /[0-9a-f]{4} [0-9a-f]{4} [0-9a-f]{4} [0-9a-f]{4}/,
    );
    const images = doc.locator('#views img');
    expect(await images.count()).toBe(6);
    const spread = await doc.evaluate(async () => {
      const out: number[] = [];
      for (const img of [...document.querySelectorAll<HTMLImageElement>('#views img')]) {
        await img.decode();
        const c = document.createElement('canvas');
        c.width = img.naturalWidth;
        c.height = img.naturalHeight;
        const g = c.getContext('2d')!;
        g.drawImage(img, 0, 0);
        const d = g.getImageData(0, 0, c.width, c.height).data;
        let lit = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i]! + d[i + 1]! + d[i + 2]! > 60) lit++;
        out.push(lit / (d.length / 4));
      }
      return out;
    });
    for (const f of spread) expect(f).toBeGreaterThan(0.05);
    const pdf = await doc.pdf({ format: 'A4' });
    expect(pdf.subarray(0, 5).toString()).toBe('%PDF-');
    expect(pdf.length).toBeGreaterThan(50_000);
    await doc.close();
    expect(log.errors).toEqual([]);
  });
});
