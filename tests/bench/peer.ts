/**
 * npm run bench:peer — Atrium beside NiiVue 0.69 (@niivue/niivue, the best-known open WebGL2
 * medical volume renderer) in one Chromium (SwiftShader WebGL2 here), the same voxels (the demo's
 * 20 MR phases: an MR-only Atrium package, and the same bytes as one 4D NIfTI for NiiVue), the
 * same table (Atrium's "blood pool" as a NiiVue colormap), the same canvas, interleaved rounds.
 * Writes docs/bench/peer.{json,md} and the README block; ratio = Atrium time ÷ NiiVue time.
 */
import { mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';
import type { Browser, Page } from 'playwright-core';
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { ensureDemoStudy } from '../../scripts/demoStudy.ts';
import { dirSink, dirSource } from '../../preprocess/studyFs.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { writeStudy } from '../../app/shared/study/writer.ts';
import { presetPoints } from '../../app/shared/schema/lutPresets.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { callProbe, launchChromium, waitForApp, waitForResident } from '../support/browser.ts';
import {
  environment,
  interleaved,
  median,
  publishReport,
  showSpread,
  spread,
  table,
  writeBenchJson,
  type Spread,
} from './benchSupport.ts';
import { nifti4d } from './peer/nifti.ts';
import { encodePng } from '../support/png.ts';
import { TEXTURE_COUNTER } from './peer/textureCounter.ts';
import { ensureWebBuild } from '../../scripts/webBuild.ts';

const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 5);
const FRAMES = Number(process.env.BENCH_FRAMES ?? 5);
const SIZES: [number, number][] = [
  [400, 400],
  [1920, 1080],
];
const log = (s: string) => process.stderr.write(`${s}\n`);

// ---- the same voxels for both ----
await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const demoDir = await ensureDemoStudy(log);
const demo = await openStudy(dirSource(demoDir));
const root = '.cache/bench-peer';
rmSync(root, { recursive: true, force: true });
mkdirSync(join(root, 'niivue'), { recursive: true });
const m = demo.manifest;
const { format: _f, version: _v, chunks: _c, registration: _r, ...rest } = m;
await writeStudy(
  dirSink(join(root, 'mr-only')),
  {
    ...rest,
    channels: m.channels.filter((c) => c.id === 'mr'),
    modalities: { mr: m.modalities.mr! },
  },
  (ch, p) => demo.loadChunk(ch, p),
);
const grid = m.grids[m.modalities.mr!.grid]!;
const phases = m.modalities.mr!.phaseTimes.length;
const frames = await Promise.all(Array.from({ length: phases }, (_, p) => demo.loadChunk('mr', p)));
const nii = gzipSync(nifti4d(grid.dims, grid.spacing, grid.voxelToWorld, frames), { level: 6 });
writeFileSync(join(root, 'niivue', 'mr4d.nii.gz'), nii);
execFileSync(
  process.execPath,
  [
    'node_modules/esbuild/bin/esbuild',
    'tests/bench/peer/niivuePage.ts',
    '--bundle',
    '--format=esm',
    '--platform=browser',
    '--log-level=warning',
    `--outfile=${join(root, 'niivue', 'niivue.js')}`,
  ],
  { stdio: 'inherit' },
);
writeFileSync(
  join(root, 'niivue', 'index.html'),
  '<!doctype html><html><head><meta charset="utf-8"><title>NiiVue peer</title></head><body style="margin:0;background:#000"><div style="width:100vw;height:100vh"><canvas id="gl"></canvas></div><script type="module" src="./niivue.js"></script></body></html>',
);
// Atrium's blood-pool table as NiiVue's colormap: the same control points, 0–255.
const points = presetPoints('mr', 'blood pool');
const cmap = {
  I: points.map((p) => Math.round(p.x * 255)),
  R: points.map((p) => Math.round(p.r * 255)),
  G: points.map((p) => Math.round(p.g * 255)),
  B: points.map((p) => Math.round(p.b * 255)),
  A: points.map((p) => Math.round(p.a * 255)),
};
const server = await startStaticServer({
  webRoot: 'dist/web',
  studyDir: demoDir,
  studiesRoot: root,
});
const atriumUrl = `${server.url}?probe=1&dpr=1&study=./studies/mr-only/`;
const niivueUrl = `${server.url}studies/niivue/`;
const SHADED = 0.6; // NiiVue's gradient illumination ("matcap" amount); 0 = plain
const browser: Browser = await launchChromium();

const canvasSize = (page: Page, selector: string) =>
  page.evaluate((sel) => {
    const c = document.querySelector<HTMLCanvasElement>(sel)!;
    return [c.width, c.height] as [number, number];
  }, selector);
/**
 * Atrium's canvas shares the window with its panels: grow the window until the canvas itself is
 * w×h (the layout's panels are fixed in size), so both viewers draw the same pixels.
 */
const fitted = new Map<string, { width: number; height: number }>();
async function fitCanvas(page: Page, w: number, h: number) {
  for (let i = 0; i < 4; i++) {
    const [cw, ch] = await canvasSize(page, '#viewport canvas');
    if (cw === w && ch === h) return void fitted.set(`${w}×${h}`, page.viewportSize()!);
    const vp = page.viewportSize()!;
    await page.setViewportSize({ width: vp.width + w - cw, height: vp.height + h - ch });
    await page
      .waitForFunction(
        ([a, b]) => {
          const c = document.querySelector<HTMLCanvasElement>('#viewport canvas')!;
          return c.width !== a || c.height !== b;
        },
        [cw, ch] as const,
        { timeout: 10_000 },
      )
      .catch(() => undefined);
  }
  const got = await canvasSize(page, '#viewport canvas');
  if (got[0] !== w || got[1] !== h)
    throw new Error(`Atrium's canvas is ${got.join('×')}, not ${w}×${h}`);
}

/** A page of either viewer in its own context, textures counted from the first WebGL call. */
async function open(kind: 'atrium' | 'niivue', w: number, h: number, shaded = true) {
  // Atrium's window as last fitted to a w×h canvas (its first frame is then drawn at that size).
  const viewport = (kind === 'atrium' && fitted.get(`${w}×${h}`)) || { width: w, height: h };
  const context = await browser.newContext({ viewport });
  await context.addInitScript(TEXTURE_COUNTER);
  const page = await context.newPage();
  if (kind === 'atrium') {
    await page.goto(atriumUrl);
    if (!(await waitForApp(page)).ready) throw new Error('Atrium did not start');
    await waitForResident(page, 600_000);
    await callProbe(page, 'configure', {
      luts: { mr: 'blood pool' },
      shading: shaded,
      position: 0,
    });
    await fitCanvas(page, w, h);
    await aimAtrium(page);
  } else {
    await page.goto(niivueUrl);
    await page.waitForFunction(() => 'peer' in window);
    await page.evaluate(
      ([cm, s]) =>
        (
          window as unknown as {
            peer: { load(u: string, c: unknown, s: number): Promise<unknown> };
          }
        ).peer.load('./mr4d.nii.gz', cm, s),
      [cmap, shaded ? SHADED : 0] as const,
    );
  }
  return { page, close: () => context.close() };
}
type Opened = Awaited<ReturnType<typeof open>>;

const atriumTimes = (p: Page, mode: 'static' | 'dynamic', n: number) =>
  callProbe<number[]>(p, 'timeFrames', n, mode);
const niivueTimes = (p: Page, mode: 'still' | 'fourD', n: number) =>
  p.evaluate(
    ([m, k]) =>
      (window as unknown as { peer: Record<string, (n: number) => number[]> }).peer[m]!(k),
    [mode, n] as const,
  );
const setShaded = async (kind: 'atrium' | 'niivue', p: Page, on: boolean) =>
  kind === 'atrium'
    ? callProbe(p, 'configure', { shading: on })
    : p.evaluate(
        (s) => (window as unknown as { peer: { shade(s: number): Promise<void> } }).peer.shade(s),
        on ? SHADED : 0,
      );
const residentBytes = (p: Page) =>
  p.evaluate(() =>
    (window as unknown as { __textures: () => { total: number; tex3d: number } }).__textures(),
  );

// ---- frames: still shaded, still unshaded, 4D shaded and unshaded, per size ----
/**
 * Atrium's camera: anterior, 30° vertical field, at a distance fitted once (below) so that the
 * heart covers as much of its canvas as of NiiVue's, which frames the volume itself.
 */
let distanceMm = 648;
const aimAtrium = (page: Page) =>
  callProbe(page, 'setCamera', {
    position: [5, 8 - distanceMm, 10],
    target: [5, 8, 10],
    up: [0, 0, 1],
    fov: 30,
    near: 0.5,
    far: 3000,
  });

/** Fraction of pixels brighter than the background (RGB sum > 30). */
const covered = (px: Uint8Array) => {
  let n = 0;
  for (let i = 0; i < px.length; i += 4) if (px[i]! + px[i + 1]! + px[i + 2]! > 30) n++;
  return n / (px.length / 4);
};
let coverage = { atrium: 0, niivue: 0 };
type FrameRow = { measure: string; size: string; atrium: Spread; niivue: Spread; ratio: Spread };
const frameRows: FrameRow[] = [];
let renderer = '';
for (const [w, h] of SIZES) {
  const a = await open('atrium', w, h);
  const n = await open('niivue', w, h);
  renderer = await a.page.evaluate(
    () => (window as unknown as ProbeWindow).__atrium.snapshot().renderer,
  );
  const canvases = {
    atrium: await canvasSize(a.page, '#viewport canvas'),
    niivue: await canvasSize(n.page, '#gl'),
  };
  log(`${w}×${h}: canvases ${JSON.stringify(canvases)}`);
  if (w === 400) {
    // What each draws: the fraction of the canvas the heart covers, and both frames side by side.
    const atriumFrame = async () => {
      const ap = await a.page.evaluate(() =>
        (window as unknown as ProbeWindow).__atrium.snapshot(),
      );
      return new Uint8Array(Buffer.from(ap.pixelsBase64, 'base64'));
    };
    let atriumPx = await atriumFrame();
    const niivuePx = new Uint8Array(
      await n.page.evaluate(() =>
        (window as unknown as { peer: { pixels(): number[] } }).peer.pixels(),
      ),
    );
    // Coverage scales with the inverse square of the distance: two fitting passes.
    for (let pass = 0; pass < 2; pass++) {
      distanceMm *= Math.sqrt(covered(atriumPx) / covered(niivuePx));
      await aimAtrium(a.page);
      atriumPx = await atriumFrame();
    }
    coverage = { atrium: covered(atriumPx), niivue: covered(niivuePx) };
    log(`camera ${distanceMm.toFixed(0)} mm: coverage ${JSON.stringify(coverage)}`);
    const both = new Uint8Array(2 * w * h * 4);
    for (let y = 0; y < h; y++) {
      // Bottom-up rows (readPixels) to a top-down image, Atrium left, NiiVue right.
      both.set(atriumPx.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * 2 * w * 4);
      both.set(niivuePx.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), (y * 2 + 1) * w * 4);
    }
    writeFileSync('docs/bench/peer.png', encodePng(2 * w, h, both));
  }
  if (canvases.niivue.join() !== [w, h].join())
    throw new Error(`NiiVue's canvas is ${canvases.niivue.join('×')}`);
  const measures = [
    { measure: 'stillShaded', shaded: true, a: 'static', n: 'still' },
    { measure: 'stillUnshaded', shaded: false, a: 'static', n: 'still' },
    { measure: 'fourD', shaded: true, a: 'dynamic', n: 'fourD' },
    { measure: 'fourDUnshaded', shaded: false, a: 'dynamic', n: 'fourD' },
  ] as const;
  const k = w > 1000 ? Math.max(2, FRAMES - 2) : FRAMES;
  const per = measures.map(() => ({ a: [] as number[], n: [] as number[], r: [] as number[] }));
  await interleaved(measures, ROUNDS, async (mm) => {
    const i = measures.indexOf(mm);
    await setShaded('atrium', a.page, mm.shaded);
    await setShaded('niivue', n.page, mm.shaded);
    await atriumTimes(a.page, mm.a, 1); // warm: compile and first use
    await niivueTimes(n.page, mm.n, 1);
    const ta = median(await atriumTimes(a.page, mm.a, k));
    const tn = median(await niivueTimes(n.page, mm.n, k));
    per[i]!.a.push(ta);
    per[i]!.n.push(tn);
    per[i]!.r.push(ta / tn);
    return ta / tn;
  });
  measures.forEach((mm, i) => {
    const row = {
      measure: mm.measure,
      size: `${w}×${h}`,
      atrium: spread(per[i]!.a),
      niivue: spread(per[i]!.n),
      ratio: spread(per[i]!.r),
    };
    frameRows.push(row);
    log(
      `${row.size} ${row.measure}: Atrium ${showSpread(row.atrium)} ms, NiiVue ${showSpread(row.niivue)} ms, ratio ${showSpread(row.ratio, 2)}`,
    );
  });
  await a.close();
  await n.close();
}

// ---- loading and resident bytes (400×400, fresh contexts, interleaved) ----
const loadRuns = {
  atrium: [] as { first: number; all: number; bytes: number }[],
  niivue: [] as { first: number; all: number; bytes: number }[],
};
await interleaved(['atrium', 'niivue'] as const, ROUNDS, async (kind) => {
  const o: Opened = await open(kind, 400, 400);
  const t =
    kind === 'atrium'
      ? await o.page.evaluate(() => {
          const l = (window as unknown as ProbeWindow).__atrium.loadTimes;
          return { first: l.firstFrameMs!, all: l.allResidentMs! };
        })
      : await o.page.evaluate(() => {
          const p = (
            window as unknown as { peer: { times: { loadedMs: number; firstFrameMs: number } } }
          ).peer.times;
          return { first: p.firstFrameMs, all: p.firstFrameMs };
        });
  const bytes = (await residentBytes(o.page)).tex3d;
  loadRuns[kind].push({ ...t, bytes });
  await o.close();
  return t.all;
});
const s = (xs: number[]) => spread(xs);
const loads = {
  firstFrameMs: {
    atrium: s(loadRuns.atrium.map((r) => r.first)),
    niivue: s(loadRuns.niivue.map((r) => r.first)),
  },
  allResidentMs: {
    atrium: s(loadRuns.atrium.map((r) => r.all)),
    niivue: s(loadRuns.niivue.map((r) => r.all)),
  },
};
const ratioOf = (k: 'first' | 'all') =>
  spread(loadRuns.atrium.map((r, i) => r[k] / loadRuns.niivue[i]![k]));
const residentBytesResult = {
  atrium: median(loadRuns.atrium.map((r) => r.bytes)),
  niivue: median(loadRuns.niivue.map((r) => r.bytes)),
};
const at = (measure: string, size: string) =>
  frameRows.find((r) => r.measure === measure && r.size === size)!.ratio;
const ratios = {
  stillShaded: at('stillShaded', '400×400').median,
  stillUnshaded: at('stillUnshaded', '400×400').median,
  fourD: at('fourD', '400×400').median,
  firstFrame: ratioOf('first').median,
  allResident: ratioOf('all').median,
};
const targets = {
  stillShaded: 0.8,
  stillUnshaded: 0.7,
  fourD: 0.25,
  firstFrame: 0.6,
  allResident: 1.0,
};
const env = environment(browser.version(), renderer);
const result = {
  environment: env,
  peer: 'NiiVue 0.69.0 (@niivue/niivue)',
  rounds: ROUNDS,
  ratios,
  targets,
  residentBytes: residentBytesResult,
  residentBytesTarget: 1.2,
  coverage400: coverage,
  frames: frameRows,
  loads: { ...loads, firstFrameRatio: ratioOf('first'), allResidentRatio: ratioOf('all') },
};
writeBenchJson('peer', result);
const mb = (b: number) => `${(b / 1e6).toFixed(1)} MB`;
const met = (v: number, t: number) => (v <= t ? 'met' : '**not met**');
const md = [
  '# Atrium beside NiiVue',
  '',
  `Written by \`npm run bench:peer\` on ${env.machine}; ${env.browser}; ${env.renderer}; ${env.date}. ${ROUNDS} interleaved rounds (each measure of both viewers once per round, the order reversed every other round); ratio = Atrium ÷ NiiVue, median (range) of the rounds' ratios.`,
  '',
  table(
    ['ratio (400×400 unless said)', 'result', 'target', ''],
    [
      ...(Object.keys(targets) as (keyof typeof targets)[]).map((k) => [
        k,
        ratios[k].toFixed(2),
        `≤ ${targets[k]}`,
        met(ratios[k], targets[k]),
      ]),
      [
        'resident texture bytes, MR only (Atrium ÷ NiiVue)',
        `${mb(residentBytesResult.atrium)} / ${mb(residentBytesResult.niivue)} = ${(residentBytesResult.atrium / residentBytesResult.niivue).toFixed(2)}`,
        '≤ 1.2',
        met(residentBytesResult.atrium / residentBytesResult.niivue, 1.2),
      ],
    ],
  ),
  '',
  '## Frames',
  '',
  table(
    ['size', 'measure', 'Atrium ms', 'NiiVue ms', 'ratio'],
    frameRows.map((r) => [
      r.size,
      r.measure,
      showSpread(r.atrium),
      showSpread(r.niivue),
      showSpread(r.ratio, 2),
    ]),
  ),
  '',
  '## Loading (400×400, from navigation, loopback)',
  '',
  table(
    ['', 'Atrium ms', 'NiiVue ms', 'ratio'],
    [
      [
        'first frame',
        showSpread(loads.firstFrameMs.atrium, 0),
        showSpread(loads.firstFrameMs.niivue, 0),
        showSpread(ratioOf('first'), 2),
      ],
      [
        'all 20 phases ready',
        showSpread(loads.allResidentMs.atrium, 0),
        showSpread(loads.allResidentMs.niivue, 0),
        showSpread(ratioOf('all'), 2),
      ],
    ],
  ),
  '',
  '## How it is made fair, and where it is not',
  '',
  `![Atrium (left) and NiiVue (right), 400×400, shaded](peer.png)`,
  '',
  `At 400×400 the heart covers ${(coverage.atrium * 100).toFixed(1)} % of Atrium’s canvas and ${(coverage.niivue * 100).toFixed(1)} % of NiiVue’s (pixels brighter than the background): Atrium’s camera was brought to that framing; the two draw about as many rays through the heart.`,
  '',
  '- Same voxels: the demo’s 20 MR phases (170×115×100, uint8), an MR-only Atrium package (gzip chunks) and one 4D NIfTI (.nii.gz) for NiiVue, from the same static server on loopback; same canvas size at device pixel ratio 1; same Chromium; each measure of both viewers in every round.',
  '- Same table: Atrium’s "blood pool" control points as a NiiVue colormap (cal 0–255). The opacity scale is each renderer’s own (Atrium’s per 1.48 mm reference step with opacity correction; NiiVue’s per its own step), so the images are alike, not identical.',
  '- Timing: draw, then read one pixel back (which waits for the frame), median of the frames per round; 4D: a new phase every draw (Atrium rebinds resident textures; NiiVue’s setFrame4D re-uploads the frame and recomputes its gradient texture when shaded).',
  `- Shaded: Atrium’s standard preset (step 0.75 voxel, Phong from central differences) against NiiVue’s gradient illumination ${SHADED}; unshaded: Atrium with shading off against NiiVue illumination 0. NiiVue’s step, early termination and projection are its own: it fits the volume to the canvas in its render view (azimuth 180, elevation 0); Atrium draws through a 30° perspective camera, its distance (${distanceMm.toFixed(0)} mm from the centre) fitted so that the heart covers as much of its canvas as of NiiVue’s (below). Perspective against NiiVue’s own projection: the rays per frame still differ a little.`,
  '- First frame and all ready: from navigation. NiiVue is “ready” when loadVolumes has read every frame into memory and drawn one (the other 19 are uploaded when shown); Atrium when every phase is a resident texture (no upload while playing).',
  '- Resident bytes: every texture allocation and deletion counted by wrapping WebGL2’s texImage3D/texStorage3D/deleteTexture before either viewer starts (3D textures only: volumes and gradients).',
  '',
].join('\n');
publishReport('peer', md, [
  `Measured by \`npm run bench:peer\` against NiiVue 0.69 in the same Chromium (${env.renderer}); Atrium ÷ NiiVue, median of ${ROUNDS} interleaved rounds, 400×400:`,
  '',
  table(
    ['ratio', 'result', 'target'],
    [
      ...(Object.keys(targets) as (keyof typeof targets)[]).map((k) => [
        k,
        ratios[k].toFixed(2),
        `≤ ${targets[k]}`,
      ]),
      [
        'resident bytes, MR only',
        (residentBytesResult.atrium / residentBytesResult.niivue).toFixed(2),
        '≤ 1.2',
      ],
    ],
  ),
  '',
  'Both sizes, ranges and how the comparison is made fair: [docs/bench/peer.md](docs/bench/peer.md).',
]);
await browser.close();
await server.close();
