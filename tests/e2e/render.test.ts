/**
 * The served app loads the phantom and renders a frame in real Chromium (SwiftShader WebGL2)
 * that matches the float64 CPU reference of the same ray integral.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { renderPixel } from '../../app/shared/render/cpuRaycast.ts';
import { expectMatchesReference, type Snapshot } from '../support/reference.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { appUrl, sharedBrowser } from '../support/e2e.ts';
import {
  waitForApp,
  watchConsole,
  type PageLog,
  waitForResident,
  callProbe,
} from '../support/browser.ts';
import { compareImages } from '../support/imageCompare.ts';

let browser: Browser, page: Page, log: PageLog, study: Study;

// The first test waits for the app's first load itself.
beforeAll(async () => {
  study = await openStudy(dirSource(inject('studyDir')));
  browser = await sharedBrowser();
  page = await browser.newPage({ viewport: { width: 640, height: 420 } });
  log = watchConsole(page);
  await page.goto(appUrl());
});

afterAll(async () => {
  await browser?.close();
});

const call = <T>(fn: string, ...args: unknown[]): Promise<T> => callProbe<T>(page, fn, ...args);

async function snapshot(): Promise<Snapshot> {
  return page.evaluate(() => (window as unknown as ProbeWindow).__atrium.snapshot());
}

async function expectPhaseMatches(name: string, p99 = 3) {
  // Stated tolerance: SwiftShader samples in float32 with fixed-point filter weights; the
  // reference is float64. Mean under 0.5/255, 99 % of pixels within 3/255.
  const { snap, gpu, scene, stats } = await expectMatchesReference(study, await snapshot(), name, {
    mean: 0.5,
    p99,
    drawn: 0.05,
  });

  // Probe pixels along the middle row: each within 6/255 of the reference's exact pixel.
  const y = Math.floor(snap.height / 2);
  for (const fx of [0.3, 0.4, 0.5, 0.6]) {
    const x = Math.floor(snap.width * fx);
    const want = renderPixel(scene, x, y)
      .slice(0, 3)
      .map((v) => v * 255);
    const got = Array.from(gpu.subarray((y * snap.width + x) * 4, (y * snap.width + x) * 4 + 3));
    got.forEach((g, c) =>
      expect(Math.abs(g - want[c]!), `probe (${x}, ${y}) channel ${c}`).toBeLessThanOrEqual(
        p99 + 3,
      ),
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
    const { snap, stats } = await expectPhaseMatches('phase0');
    expect(snap.renderer).toMatch(/SwiftShader/);
    console.log(
      `phase 0 vs reference: mean ${stats.meanError.toFixed(3)}, p99 ${stats.p99Error}, max ${stats.maxError} (8-bit), renderer ${snap.renderer}`,
    );
  });

  it('empty-space skipping never changes the image, for random narrow tables', async () => {
    // A narrow table shows a thin shell of values: only a few blocks are occupied, and a block
    // that is skipped wrongly shows as a black hole. Seeded, so a failure repeats.
    expect((await waitForApp(page)).ready).toBe(true);
    await waitForResident(page); // every phase's ranges are in the grid
    let seed = 7;
    const rnd = () => (seed = (seed * 1103515245 + 12345) % 2 ** 31) / 2 ** 31;
    const narrow = (c: number, w: number, a: number) => [
      { x: 0, r: 0, g: 0, b: 0, a: 0 },
      { x: c - w, r: 1, g: 0.5, b: 0.4, a: 0 },
      { x: c, r: 1, g: 0.6, b: 0.5, a },
      { x: c + w, r: 1, g: 0.5, b: 0.4, a: 0 },
      { x: 1, r: 0, g: 0, b: 0, a: 0 },
    ];
    const shot = async (skipping: boolean) => {
      await page.evaluate(
        (s) => (window as unknown as ProbeWindow).__atrium.configure({ skipping: s }),
        skipping,
      );
      const s = await snapshot();
      return new Uint8Array(Buffer.from(s.pixelsBase64, 'base64'));
    };
    for (let t = 0; t < 6; t++) {
      const lutPoints = {
        mr: narrow(0.25 + 0.65 * rnd(), 0.01 + 0.03 * rnd(), 0.2 + 0.3 * rnd()),
        laa: narrow(0.2 + 0.6 * rnd(), 0.01 + 0.03 * rnd(), 0.3),
      };
      await page.evaluate(
        (p) => (window as unknown as ProbeWindow).__atrium.configure({ lutPoints: p }),
        lutPoints,
      );
      const [on, off] = [await shot(true), await shot(false)];
      const st = compareImages(on, off, [0, 0, 0]);
      // Stated tolerance: the same samples are taken either way, so the images are the same.
      expect(st.maxError, `table ${t}: ${JSON.stringify(lutPoints)}`).toBeLessThanOrEqual(1);
    }
    await page.evaluate(() =>
      (window as unknown as ProbeWindow).__atrium.configure({
        lutPoints: { mr: null, laa: null },
        skipping: true,
      }),
    );
  });

  it('no wood grain: the standard step jitters its ray start by default, turning rings into noise at no cost in error', async () => {
    // Wood-grain rings are the standard step's error, coherent from pixel to pixel along the
    // sampling shells; a jittered start makes the same error incoherent. Measured as the error
    // image's autocorrelation one pixel over, against the reference step.
    expect(
      await page.evaluate(
        () => (window as unknown as ProbeWindow).__atrium.collab().scene.render.jitter,
      ),
    ).toBe(true); // the default
    const grey = async () => {
      const s = await snapshot();
      const px = Buffer.from(s.pixelsBase64, 'base64');
      const g = new Float64Array(s.width * s.height);
      for (let i = 0; i < g.length; i++) g[i] = px[4 * i]! + px[4 * i + 1]! + px[4 * i + 2]!;
      return { g, w: s.width, h: s.height };
    };
    await call('configure', { quality: 'reference', jitter: false });
    const ref = await grey();
    const stats = async (jitter: boolean) => {
      await call('configure', { quality: 'standard', jitter });
      const { g, w, h } = await grey();
      let e2 = 0,
        lag = 0,
        abs = 0;
      for (let y = 0; y < h; y++)
        for (let x = 0; x + 1 < w; x++) {
          const i = y * w + x;
          const e = g[i]! - ref.g[i]!,
            f = g[i + 1]! - ref.g[i + 1]!;
          e2 += e * e;
          lag += e * f;
          abs += Math.abs(e);
        }
      return { corr: lag / e2, meanAbs: abs / (w * h) };
    };
    const rings = await stats(false);
    const noise = await stats(true);
    console.log(
      `standard vs reference: error autocorrelation at 1 px ${rings.corr.toFixed(2)} without jitter, ${noise.corr.toFixed(2)} with; mean |error| ${rings.meanAbs.toFixed(2)} vs ${noise.meanAbs.toFixed(2)} (sum of RGB, 8-bit)`,
    );
    expect(rings.corr, 'the fixed start leaves structure in the error').toBeGreaterThan(0.05);
    expect(noise.corr).toBeLessThan(rings.corr * 0.6);
    expect(noise.meanAbs).toBeLessThan(rings.meanAbs * 1.25);
    await call('configure', { quality: 'standard', jitter: true });
  });

  it('the shading economies (forward or precomputed gradient, shading threshold, early stop) match the CPU twin', async () => {
    // Each option the standard preset may take is the same ray integral on the CPU: a GPU that
    // drops the wrong samples or fetches the wrong neighbours differs here.
    try {
      for (const economy of [
        { gradient: 'forward' },
        { gradient: 'texture' },
        { shadeMinAlpha: 0.05 },
        { earlyStopAlpha: 0.9 },
      ]) {
        const exact = { gradient: 'central', shadeMinAlpha: 1 / 255, earlyStopAlpha: 0.99 };
        await call('configure', { jitter: false, ...exact, ...economy });
        await expectPhaseMatches(`economy-${Object.values(economy).join('-')}`);
      }
    } finally {
      await call('configure', {
        jitter: true,
        gradient: 'central',
        shadeMinAlpha: 1 / 255,
        earlyStopAlpha: 0.99,
      });
    }
  });

  it('while the heart beats on a slow renderer the frame is drawn smaller, and whole when still', async () => {
    // A 1 ms target: no software renderer meets it at full size, so the scale drops while
    // playing; the first still frame is full size again.
    const tiny = await browser.newPage({ viewport: { width: 480, height: 320 } });
    await tiny.goto(appUrl('demo', '&targetFrameMs=1'));
    expect((await waitForApp(tiny)).ready).toBe(true);
    await waitForResident(tiny); // loading's uploads are done before playback counts them
    const res = () => tiny.evaluate(() => (window as unknown as ProbeWindow).__atrium.resolution());
    const canvas = () =>
      tiny.evaluate(() => {
        const c = document.querySelector<HTMLCanvasElement>('#viewport canvas')!;
        return [c.width, c.height];
      });
    const full = await canvas();
    expect((await res()).scale).toBe(1);
    const played = tiny.evaluate(() => (window as unknown as ProbeWindow).__atrium.playFor(4000));
    await tiny.waitForFunction(
      () => (window as unknown as ProbeWindow).__atrium.resolution().scale < 1,
      null,
      { timeout: 30_000 },
    );
    const moving = await canvas();
    expect(moving[0]).toBeLessThan(full[0]!);
    expect((await played).uploadBytes).toBe(0); // a smaller frame uploads nothing either
    expect((await res()).scale).toBe(1);
    expect(await canvas()).toEqual(full);
    expect((await res()).fullFrameMs).toBeGreaterThan(1);
    await tiny.close();
  });

  it('changes phase and lookup table through accessible controls and still matches', async () => {
    const before = await snapshot();
    await page.getByLabel('Phase', { exact: true }).fill('7');
    await page.waitForFunction(() => (window as unknown as ProbeWindow).__atrium.mr.k0 === 7);
    await page.getByLabel('MR lookup table').selectOption('blood and muscle');
    const { snap } = await expectPhaseMatches('phase7');
    expect(snap.mr.k0).toBe(7);
    expect(snap.pixelsBase64).not.toBe(before.pixelsBase64);
    expect(log.errors).toEqual([]);
  });
});
