/**
 * bench:render's full-size canvas and load figures, each in fresh pages of the same Chromium:
 * - 1920×1080: a still frame (shaded, unshaded), a new phase every frame, and playback with the
 *   reduced resolution on (the scale it settles at and the frame time it holds) and off;
 * - loading: navigation → first frame and → every phase resident, on loopback and at 100 Mbit/s
 *   (DevTools network throttling), with the bytes on the wire; and on loopback with the decode on
 *   the page (`?loadWorkers=0`) beside the worker pool.
 */
import type { Browser, Page } from 'playwright-core';
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { callProbe, waitForApp, waitForResident } from '../support/browser.ts';
import { interleaved, median, spread, type Spread } from './benchSupport.ts';

const log = (s: string) => process.stderr.write(`${s}\n`);

export interface FullSize {
  canvas: [number, number];
  stillShadedMs: number;
  stillUnshadedMs: number;
  beatingMs: number;
  /** Playback for 6 s: ms per frame drawn, with the reduced resolution on and off. */
  playback: {
    adaptiveMsPerFrame: number;
    adaptiveScale: number;
    fullFrameMs: number | null;
    targetMs: number;
    fullSizeMsPerFrame: number;
  };
}

async function openApp(browser: Browser, url: string, w: number, h: number): Promise<Page> {
  const page = await browser.newPage({ viewport: { width: w, height: h } });
  await page.goto(url);
  if (!(await waitForApp(page)).ready) throw new Error('app did not start');
  await waitForResident(page, 300_000);
  return page;
}

/** Frames drawn while playing for `ms`, and the viewer's resolution a second before the end. */
const playWatch = (page: Page, ms: number) =>
  page.evaluate(async (ms) => {
    const a = (window as unknown as ProbeWindow).__atrium;
    const played = a.playFor(ms);
    await new Promise((r) => setTimeout(r, ms - 1000));
    const res = a.resolution();
    return { ...(await played), ...res };
  }, ms);

export async function fullSizeFigures(browser: Browser, url: string): Promise<FullSize> {
  const [W, H] = [1920, 1080];
  const page = await openApp(browser, `${url}?probe=1&dpr=1`, W, H);
  const call = <T>(fn: string, ...args: unknown[]) => callProbe<T>(page, fn, ...args);
  const ms = async (mode: 'static' | 'dynamic') => {
    await call('timeFrames', 1, mode);
    return median(await call<number[]>('timeFrames', 3, mode));
  };
  await call('configure', { position: 3, shading: true });
  const stillShadedMs = await ms('static');
  const beatingMs = await ms('dynamic');
  await call('configure', { shading: false });
  const stillUnshadedMs = await ms('static');
  await call('configure', { shading: true, position: 3 });
  // Each measured after a first play of its own: the beating variant's compile and the first
  // whole frame (seconds at this size on a software renderer) are not a frame time it holds.
  await playWatch(page, 4000);
  const adaptive = await playWatch(page, 6000);
  await page.close();
  const fixed = await openApp(browser, `${url}?probe=1&dpr=1&adaptive=0`, W, H);
  await playWatch(fixed, 4000);
  const full = await playWatch(fixed, 6000);
  await fixed.close();
  const r: FullSize = {
    canvas: [W, H],
    stillShadedMs,
    stillUnshadedMs,
    beatingMs,
    playback: {
      adaptiveMsPerFrame: 6000 / Math.max(1, adaptive.frames),
      adaptiveScale: adaptive.scale,
      fullFrameMs: adaptive.fullFrameMs,
      targetMs: adaptive.targetMs,
      fullSizeMsPerFrame: 6000 / Math.max(1, full.frames),
    },
  };
  log(`1920×1080: ${JSON.stringify(r)}`);
  return r;
}

export interface LoadCase {
  name: string;
  throttleMbit: number | null;
  workers: 'pool' | 'page';
  firstFrameMs: Spread;
  allResidentMs: Spread;
  wireBytes: number;
}

/** One cold load (a fresh context: nothing cached): navigation → first frame, → all resident. */
async function coldLoad(browser: Browser, url: string, throttleMbit: number | null) {
  const context = await browser.newContext({ viewport: { width: 640, height: 480 } });
  try {
    const page = await context.newPage();
    const cdp = await context.newCDPSession(page);
    await cdp.send('Network.enable');
    await cdp.send('Network.setCacheDisabled', { cacheDisabled: true });
    if (throttleMbit !== null)
      await cdp.send('Network.emulateNetworkConditions', {
        offline: false,
        latency: 1,
        downloadThroughput: (throttleMbit * 1e6) / 8,
        uploadThroughput: (throttleMbit * 1e6) / 8,
      });
    let wireBytes = 0;
    cdp.on('Network.loadingFinished', (e: { encodedDataLength: number }) => {
      wireBytes += e.encodedDataLength;
    });
    await page.goto(url);
    await waitForResident(page, 600_000);
    const t = await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.loadTimes);
    return { first: t.firstFrameMs!, all: t.allResidentMs!, wireBytes };
  } finally {
    await context.close();
  }
}

export async function loadFigures(browser: Browser, url: string): Promise<LoadCase[]> {
  const cases = [
    { name: 'loopback, worker pool', throttleMbit: null, workers: 'pool' as const },
    { name: 'loopback, decoded on the page', throttleMbit: null, workers: 'page' as const },
    { name: '100 Mbit/s, worker pool', throttleMbit: 100, workers: 'pool' as const },
  ];
  const runs = cases.map(() => [] as Awaited<ReturnType<typeof coldLoad>>[]);
  await interleaved(cases, 3, async (c) => {
    const r = await coldLoad(
      browser,
      `${url}?probe=1&dpr=1${c.workers === 'page' ? '&loadWorkers=0' : ''}`,
      c.throttleMbit,
    );
    runs[cases.indexOf(c)]!.push(r);
    return r.all;
  });
  return cases.map((c, i) => {
    const out: LoadCase = {
      ...c,
      firstFrameMs: spread(runs[i]!.map((r) => r.first)),
      allResidentMs: spread(runs[i]!.map((r) => r.all)),
      wireBytes: median(runs[i]!.map((r) => r.wireBytes)),
    };
    log(
      `load: ${c.name}: first frame ${out.firstFrameMs.median.toFixed(0)} ms, all resident ${out.allResidentMs.median.toFixed(0)} ms, ${(out.wireBytes / 1e6).toFixed(1)} MB on the wire`,
    );
    return out;
  });
}
