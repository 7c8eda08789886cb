/**
 * npm run bench:render — what accuracy costs in time, measured in real Chromium (SwiftShader
 * WebGL2 here), one run, one view set. Writes docs/bench/render.json, render.md and render.svg.
 * Errors are against a reference render (GPU at 1/16 voxel, no jitter; the GPU itself is held to
 * the float64 CPU reference by the end-to-end tests), in 8-bit units: per pixel the largest
 * channel difference.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { writeFileSync } from 'node:fs';
import { ensureDemoStudy } from '../../scripts/demoStudy.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import {
  launchChromium,
  waitForApp,
  waitForResident,
  callProbe,
  zUpCamera,
} from '../support/browser.ts';
import { compareImages } from '../support/imageCompare.ts';
import { QUALITY_PRESETS } from '../../app/shared/render/volumeParams.ts';
import { createHeart } from '../../app/shared/phantom/anatomy.ts';
import { axisToQuaternion } from '../../app/shared/occluder/pose.ts';
import {
  environment,
  interleaved,
  linePlot,
  median,
  publishReport,
  showSpread,
  table,
  writeBenchJson,
  type Spread,
} from './benchSupport.ts';
import { fullSizeFigures, loadFigures } from './renderLoad.ts';
import { ensureWebBuild } from '../../scripts/webBuild.ts';

const MIN_SPACING = 1.48; // mm, the demo MR grid's finest axis
const FRAMES = Number(process.env.BENCH_FRAMES ?? 5);
/** Interleaved rounds per table: each row's time is the median of these, with its range. */
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 5);

await ensureWebBuild((s) => process.stderr.write(`${s}\n`));
const server = await startStaticServer({
  webRoot: 'dist/web',
  studyDir: await ensureDemoStudy((s) => process.stderr.write(`${s}\n`)),
});
const browser = await launchChromium();
const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
await page.goto(`${server.url}?probe=1&dpr=1`);
if (!(await waitForApp(page)).ready) throw new Error('app did not start');
await waitForResident(page, 300_000);

const call = <T>(fn: string, ...args: unknown[]): Promise<T> => callProbe<T>(page, fn, ...args);
const log = (s: string) => process.stderr.write(`${s}\n`);

type Snap = { width: number; height: number; pixelsBase64: string; renderer: string };
async function image(): Promise<{ px: Uint8Array; renderer: string; w: number; h: number }> {
  const s = await call<Snap>('snapshot');
  return {
    px: new Uint8Array(Buffer.from(s.pixelsBase64, 'base64')),
    renderer: s.renderer,
    w: s.width,
    h: s.height,
  };
}
async function msPerFrame(
  mode: 'static' | 'dynamic' | 'each-phase' = 'static',
  n = FRAMES,
): Promise<number> {
  await call('timeFrames', 2, mode); // warm-up: compile and first use
  return median(await call<number[]>('timeFrames', n, mode));
}
/** 3D-texture reads and LUT reads per sample taken, and samples taken over samples in the box. */
async function counts(): Promise<{ fetches: number; lutReads: number; sampleRatio: number }> {
  await call('configure', { countFetches: true });
  const sums = await page.evaluate(() => {
    const f = (window as unknown as ProbeWindow).__atrium.renderFloat();
    const s = [0, 0, 0, 0];
    for (let i = 0; i < f.length; i++) s[i % 4]! += f[i]!;
    return s;
  });
  await call('configure', { countFetches: false });
  const [fetches, lut, taken, inBox] = sums as [number, number, number, number];
  return { fetches: fetches / taken, lutReads: lut / taken, sampleRatio: taken / inBox };
}
async function setConfig(patch: Record<string, unknown>) {
  await call('configure', patch);
}
/**
 * The shading economies every reset takes: the exact ones (central gradient, every visible
 * sample shaded, early stop at 0.99) until the economies table is measured, then the standard
 * preset's as shipped.
 */
const EXACT = { gradient: 'central', shadeMinAlpha: 1 / 255, earlyStopAlpha: 0.99 };
let resetEconomy: Record<string, unknown> = EXACT;
async function reset() {
  await setConfig({
    ...resetEconomy,
    stepMm: null,
    quality: 'standard',
    jitter: false,
    temporalInterpolation: false,
    shading: true,
    skipping: true,
    clipPlanes: [],
    position: 3,
  });
}

// ---- accuracy versus time ----
await reset();
const views = [
  {
    name: 'anterior',
    pose: zUpCamera([5, -640, 10], [5, 8, 10], { fov: 30, near: 0.5, far: 3000 }),
  },
  {
    name: 'left oblique',
    pose: zUpCamera([420, -460, 160], [5, 8, 10], { fov: 30, near: 0.5, far: 3000 }),
  },
];
const spacings = [2, 1.5, 1, 0.75, 0.5, 0.35, 0.25, 0.125];
type Row = {
  spacing: number;
  spacingMm: number;
  jitter: boolean;
  interpolation: boolean;
  meanError: number;
  p99Error: number;
  /** Median over the interleaved rounds (mean of the views per round). */
  msPerFrame: number;
  ms: Spread;
};
/** Errors against `refs` (one per view) of the current settings, and the settings' ms/frame. */
async function errorsAgainst(refs: Uint8Array[]) {
  let mean = 0,
    p99 = 0;
  for (let i = 0; i < views.length; i++) {
    await call('setCamera', views[i]!.pose);
    const st = compareImages((await image()).px, refs[i]!);
    mean += st.meanError / views.length;
    p99 = Math.max(p99, st.p99Error);
  }
  return { mean, p99 };
}
async function msOverViews(frames: number) {
  let ms = 0;
  for (const v of views) {
    await call('setCamera', v.pose);
    ms += (await msPerFrame('static', frames)) / views.length;
  }
  return ms;
}
const accuracy: Row[] = [];
let renderer = '';
const refsFor: Record<string, Uint8Array[]> = {};
for (const interpolation of [false, true]) {
  const refs: Uint8Array[] = [];
  const phase = { temporalInterpolation: interpolation, position: interpolation ? 3.5 : 3 };
  await setConfig({ ...phase, jitter: false });
  for (const v of views) {
    await call('setCamera', v.pose);
    await setConfig({ stepMm: MIN_SPACING / 16 });
    const img = await image();
    renderer = img.renderer;
    refs.push(img.px);
  }
  refsFor[String(interpolation)] = refs;
  const rows = interpolation
    ? [1, 0.5, 0.25].map((s) => [s, false] as const)
    : [...spacings.map((s) => [s, false] as const), [1, true] as const, [0.5, true] as const];
  const errors: { mean: number; p99: number }[] = [];
  for (const [spacing, jitter] of rows) {
    await setConfig({ stepMm: spacing * MIN_SPACING, jitter });
    errors.push(await errorsAgainst(refs));
  }
  // The time column: every row once per round, interleaved, so it cannot be reordered by drift.
  const times = await interleaved(rows, ROUNDS, async ([spacing, jitter]) => {
    await setConfig({ ...phase, stepMm: spacing * MIN_SPACING, jitter });
    return msOverViews(spacing <= 0.25 ? 2 : FRAMES);
  });
  rows.forEach(([spacing, jitter], i) => {
    const ms = times[i]!;
    accuracy.push({
      spacing,
      spacingMm: spacing * MIN_SPACING,
      jitter,
      interpolation,
      meanError: errors[i]!.mean,
      p99Error: errors[i]!.p99,
      msPerFrame: ms.median,
      ms,
    });
    log(
      `accuracy: ${spacing} voxel${jitter ? ' jitter' : ''}${interpolation ? ' interp' : ''}: mean ${errors[i]!.mean.toFixed(3)}, p99 ${errors[i]!.p99}, ${showSpread(ms)} ms`,
    );
  });
  await setConfig({ jitter: false });
}
const plain = accuracy.filter((r) => !r.jitter && !r.interpolation);
const standard = plain.find((r) => r.spacing === QUALITY_PRESETS.standard.stepVoxels)!;
const referencePresetSteps = QUALITY_PRESETS.reference.stepVoxels;
const referencePreset = plain.find((r) => r.spacing === referencePresetSteps)!;

// ---- the shading economies at the standard step: what each saves, what it costs ----
// Same views, same reference (1/16 voxel, central gradient, every sample shaded, early stop at
// 0.99), jitter off. A row is admissible when it adds at most 0.05/255 mean error and 1/255 at
// the 99th percentile to the standard step's own; the standard preset takes the fastest
// admissible row.
await reset();
await setConfig({ jitter: false, position: 3 });
type Economy = { name: string; patch: Record<string, unknown> };
const economyRows: Economy[] = [
  { name: 'as before (central, shade ≥ 1/255, stop at 0.99)', patch: {} },
  { name: 'early stop at 0.95', patch: { earlyStopAlpha: 0.95 } },
  { name: 'early stop at 0.9', patch: { earlyStopAlpha: 0.9 } },
  { name: 'shade samples ≥ 0.01', patch: { shadeMinAlpha: 0.01 } },
  { name: 'shade samples ≥ 0.02', patch: { shadeMinAlpha: 0.02 } },
  { name: 'shade samples ≥ 0.05', patch: { shadeMinAlpha: 0.05 } },
  { name: 'forward-difference gradient', patch: { gradient: 'forward' } },
  { name: 'precomputed gradient (the phase shown)', patch: { gradient: 'texture' } },
  {
    name: 'precomputed gradient, shade ≥ 0.02',
    patch: { gradient: 'texture', shadeMinAlpha: 0.02 },
  },
  {
    name: 'forward gradient, shade ≥ 0.02, stop at 0.95',
    patch: { gradient: 'forward', shadeMinAlpha: 0.02, earlyStopAlpha: 0.95 },
  },
  {
    name: 'shade ≥ 0.02, stop at 0.95',
    patch: { shadeMinAlpha: 0.02, earlyStopAlpha: 0.95 },
  },
];
const economyBase = EXACT;
const standardStep = { stepMm: QUALITY_PRESETS.standard.stepVoxels * MIN_SPACING };
const economyErrors: { mean: number; p99: number; fetches: number }[] = [];
for (const e of economyRows) {
  await setConfig({ ...economyBase, ...standardStep, ...e.patch });
  await call('setCamera', views[0]!.pose);
  const c = await counts();
  economyErrors.push({ ...(await errorsAgainst(refsFor.false!)), fetches: c.fetches });
}
const economyTimes = await interleaved(economyRows, ROUNDS, async (e) => {
  await setConfig({ ...economyBase, ...standardStep, ...e.patch });
  return msOverViews(FRAMES);
});
const economies = economyRows.map((e, i) => ({
  name: e.name,
  settings: { ...economyBase, ...e.patch },
  meanError: economyErrors[i]!.mean,
  p99Error: economyErrors[i]!.p99,
  fetchesPerSample: economyErrors[i]!.fetches,
  msPerFrame: economyTimes[i]!.median,
  ms: economyTimes[i]!,
  admissible:
    economyErrors[i]!.mean <= economyErrors[0]!.mean + 0.05 &&
    economyErrors[i]!.p99 <= economyErrors[0]!.p99 + 1,
}));
// A saving must be clear of the noise: at least 3 % under the exact row's median, else the
// exact row stays. Between rows that both are, the one that reads clearly less (3 %) wins; two
// that read about as much do the same work, so their times differ by noise: the one that changes
// fewer settings wins (then the faster). (A threshold that skips no read cannot win by a lucky
// round.)
const changed = (e: (typeof economies)[number]) =>
  Object.keys(economyRows[economies.indexOf(e)]!.patch).length;
const chosenEconomy =
  economies
    .filter((e) => e.admissible && e.msPerFrame <= 0.97 * economies[0]!.msPerFrame)
    .reduce<(typeof economies)[number] | null>((a, b) => {
      if (!a) return b;
      if (b.fetchesPerSample < 0.97 * a.fetchesPerSample) return b;
      if (a.fetchesPerSample < 0.97 * b.fetchesPerSample) return a;
      if (changed(a) !== changed(b)) return changed(a) < changed(b) ? a : b;
      return b.msPerFrame < a.msPerFrame ? b : a;
    }, null) ?? economies[0]!;
const presetNow = QUALITY_PRESETS.standard;
const presetMatchesTable =
  presetNow.gradient === chosenEconomy.settings.gradient &&
  Math.abs(presetNow.shadeMinAlpha - Number(chosenEconomy.settings.shadeMinAlpha)) < 1e-9 &&
  Math.abs(presetNow.earlyStopAlpha - Number(chosenEconomy.settings.earlyStopAlpha)) < 1e-9;
for (const e of economies)
  log(
    `economy: ${e.name}: mean ${e.meanError.toFixed(3)}, p99 ${e.p99Error}, ${e.fetchesPerSample.toFixed(2)} fetches/sample, ${showSpread(e.ms)} ms${e.admissible ? '' : ' (costs accuracy)'}`,
  );
log(
  `economy chosen: ${chosenEconomy.name}; the standard preset ${presetMatchesTable ? 'is' : 'is NOT'} that row`,
);
resetEconomy = {
  gradient: presetNow.gradient,
  shadeMinAlpha: presetNow.shadeMinAlpha,
  earlyStopAlpha: presetNow.earlyStopAlpha,
};

// ---- dynamic versus static, uploads during playback ----
await reset();
await call('setCamera', views[0]!.pose);
// Same phases in both: still frames of each phase, then a new phase every frame.
// Interleaved rounds, so drift of a shared machine hits both alike.
const stills: number[] = [];
const beats: number[] = [];
for (let round = 0; round < 4; round++) {
  stills.push(await msPerFrame('each-phase', 9));
  beats.push(await msPerFrame('dynamic', 9));
}
const staticMs = median(stills);
const dynamicMs = median(beats);
const play = await call<{ frames: number; uploadBytes: number; uploadCalls: number }>(
  'playFor',
  10_000,
);
log(
  `static ${staticMs.toFixed(1)} ms, dynamic ${dynamicMs.toFixed(1)} ms, 10 s playback: ${play.frames} frames, ${play.uploadBytes} bytes uploaded`,
);

// ---- cost of each effect ----
await reset(); // the same view and phase as every row below (playback left the phase elsewhere)
const base = await counts();
const effects: {
  effect: string;
  patch: Record<string, unknown>;
  msPerFrame: number;
  fetchesPerSample: number;
  lutReadsPerSample: number;
  sampleRatio: number;
}[] = [];
const clip6 = Array.from({ length: 6 }, (_, i) => [
  i % 3 === 0 ? 1 : 0,
  i % 3 === 1 ? 1 : 0,
  i % 3 === 2 ? 1 : 0,
  1e4,
]);
const variants: [string, Record<string, unknown>][] = [
  ['default (MR + 3 masks, shading, skipping)', {}],
  ['shading off', { shading: false }],
  ['skipping off', { skipping: false }],
  ['jitter on', { jitter: true }],
  ['temporal interpolation on', { temporalInterpolation: true, position: 3.5 }],
  ['ultrasound on', {}],
  ['masks off (MR only)', {}],
  ['6 clipping planes (clipping nothing)', { clipPlanes: clip6 }],
];
const MASK_NAMES = ['Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'];
/** Put one effect on (run) and take it off again. */
async function withEffect<T>(
  effect: string,
  patch: Record<string, unknown>,
  run: () => Promise<T>,
) {
  await reset();
  if (effect === 'ultrasound on') await page.getByLabel('Show Ultrasound').check();
  if (effect === 'masks off (MR only)')
    for (const n of MASK_NAMES) await page.getByLabel(`Show ${n}`, { exact: true }).uncheck();
  await setConfig(patch);
  try {
    return await run();
  } finally {
    if (effect === 'ultrasound on') await page.getByLabel('Show Ultrasound').uncheck();
    if (effect === 'masks off (MR only)')
      for (const n of MASK_NAMES) await page.getByLabel(`Show ${n}`, { exact: true }).check();
  }
}
const effectCounts: Awaited<ReturnType<typeof counts>>[] = [];
for (const [effect, patch] of variants) effectCounts.push(await withEffect(effect, patch, counts));
const effectTimes = await interleaved(variants, Math.max(3, ROUNDS - 2), ([effect, patch]) =>
  withEffect(effect, patch, () => msPerFrame()),
);
const effectSpreads: Spread[] = [];
variants.forEach(([effect, patch], i) => {
  const c = effectCounts[i]!;
  const ms = effectTimes[i]!;
  effectSpreads.push(ms);
  effects.push({
    effect,
    patch,
    msPerFrame: ms.median,
    fetchesPerSample: c.fetches,
    lutReadsPerSample: c.lutReads,
    sampleRatio: c.sampleRatio,
  });
  log(
    `effect: ${effect}: ${showSpread(ms)} ms, ${c.fetches.toFixed(2)} fetches/sample, ${c.lutReads.toFixed(2)} LUT reads/sample, sample ratio ${c.sampleRatio.toFixed(3)}`,
  );
});
const unshaded = effects.find((e) => e.effect === 'shading off')!;

// ---- step-size invariance ----
await reset();
await call('setCamera', views[0]!.pose);
const brightness = async (stepMm: number) => {
  await setConfig({ stepMm });
  const { px } = await image();
  let s = 0;
  for (let i = 0; i < px.length; i += 4) s += px[i]! + px[i + 1]! + px[i + 2]!;
  return s / (px.length / 4) / 3;
};
const b1 = await brightness(0.5 * MIN_SPACING);
const b2 = await brightness(1.0 * MIN_SPACING);
const stepDoublingBrightnessChange = Math.abs(b2 - b1) / b1;

// ---- the occluder: what the device costs, and what its accuracy costs ----
await reset();
const septum = createHeart(0).septum;
const asd = septum.center as [number, number, number];
const nrm = septum.normal as [number, number, number];
const devicePose = { position: asd, rotation: axisToQuaternion(nrm), scale: 1 };
const deviceView = zUpCamera(
  [asd[0] - nrm[0] * 160 + 40, asd[1] - nrm[1] * 160 - 90, asd[2] - nrm[2] * 160 + 30],
  asd,
  { fov: 30, near: 0.5, far: 3000 },
);
await call('setCamera', deviceView);
const volumeOnly = {
  static: await msPerFrame('each-phase', 9),
  dynamic: await msPerFrame('dynamic', 9),
};
await setConfig({ occluder: { visible: true, pose: devicePose, maxSteps: 96, epsilonMm: 0.02 } });
const withTool = {
  static: await msPerFrame('each-phase', 9),
  dynamic: await msPerFrame('dynamic', 9),
};
const toolOverVolume = {
  static: withTool.static / volumeOnly.static,
  dynamic: withTool.dynamic / volumeOnly.dynamic,
};
log(
  `occluder: static ${volumeOnly.static.toFixed(1)} → ${withTool.static.toFixed(1)} ms, dynamic ${volumeOnly.dynamic.toFixed(1)} → ${withTool.dynamic.toFixed(1)} ms`,
);
// Accuracy of the device alone (every channel hidden), so its error is not hidden by blood.
for (const id of ['MR', 'Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'])
  await page.getByLabel(`Show ${id}`, { exact: true }).uncheck();
await setConfig({ occluder: { maxSteps: 1024, epsilonMm: 0.001 } });
const deviceRef = (await image()).px;
const occluderRows = [16, 32, 64, 128, 256].flatMap((maxSteps) =>
  [0.5, 0.1, 0.02, 0.005].map((epsilon) => ({ maxSteps, epsilon })),
);
const occluderErrors: { meanError: number; p99Error: number }[] = [];
for (const { maxSteps, epsilon } of occluderRows) {
  await setConfig({ occluder: { maxSteps, epsilonMm: epsilon } });
  const st = compareImages((await image()).px, deviceRef);
  occluderErrors.push({ meanError: st.meanError, p99Error: st.p99Error });
}
const occluderTimes = await interleaved(occluderRows, 3, async ({ maxSteps, epsilon }) => {
  await setConfig({ occluder: { maxSteps, epsilonMm: epsilon } });
  return msPerFrame('static', 3);
});
const occluderAccuracy = occluderRows.map((r, i) => ({
  ...r,
  ...occluderErrors[i]!,
  msPerFrame: occluderTimes[i]!.median,
  ms: occluderTimes[i]!,
}));
for (const r of occluderAccuracy)
  log(
    `occluder accuracy: ${r.maxSteps} steps, ε ${r.epsilon} mm: mean ${r.meanError.toFixed(3)}, p99 ${r.p99Error}, ${showSpread(r.ms)} ms`,
  );
await setConfig({ occluder: { visible: false, maxSteps: 96, epsilonMm: 0.02 } });
for (const id of ['MR', 'Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'])
  await page.getByLabel(`Show ${id}`, { exact: true }).check();

// ---- full-size canvas, and loading (fresh pages) ----
const fullSize = await fullSizeFigures(browser, server.url);
const loads = await loadFigures(browser, server.url);

const env = environment(browser.version(), renderer);
const result = {
  environment: env,
  view: {
    canvas: await page.evaluate(() => {
      const c = document.querySelector<HTMLCanvasElement>('#viewport canvas')!;
      return [c.width, c.height];
    }),
    views: views.map((v) => v.name),
    study: 'demo phantom, MR + LAA + MYO + RAV, phase 3 (3.5 interpolated)',
  },
  accuracy,
  standardPreset: {
    spacing: standard.spacing,
    meanError: standard.meanError,
    msPerFrame: standard.msPerFrame,
    speedupOverReference: referencePreset.msPerFrame / standard.msPerFrame,
    referencePresetSpacing: referencePreset.spacing,
  },
  // As the seed's 7/117 fps: frame rate while beating over frame rate of a still phase.
  dynamicOverStatic: staticMs / dynamicMs,
  staticMsPerFrame: staticMs,
  dynamicMsPerFrame: dynamicMs,
  uploadBytesDuringPlayback: play.uploadBytes,
  playback: { seconds: 10, frames: play.frames, uploadCalls: play.uploadCalls },
  fetchesPerSample: { unshaded: unshaded.fetchesPerSample, shaded: base.fetches },
  lutReadsPerSample: { unshaded: unshaded.lutReadsPerSample, shaded: base.lutReads },
  sampleRatio: base.sampleRatio,
  stepDoublingBrightnessChange,
  toolOverVolume,
  occluderMsPerFrame: { volumeOnly, withTool },
  occluderAccuracy,
  effects: effects.map(({ patch: _p, ...e }, i) => ({ ...e, ms: effectSpreads[i] })),
  economies,
  chosenEconomy: chosenEconomy.name,
  presetMatchesTable,
  rounds: ROUNDS,
  fullSize,
  loads,
  classification:
    'post-classified only (interpolate, then look up); pre-classification is not offered, so it is not measured',
};
writeBenchJson('render', result);
const svg = linePlot(
  'Accuracy versus time (demo phantom, SwiftShader)',
  'ms per frame (log)',
  'mean error vs reference (8-bit units)',
  [
    {
      name: 'no jitter',
      color: '#c0392b',
      points: plain.map((r) => ({ x: r.msPerFrame, y: r.meanError, label: `${r.spacing}` })),
    },
    {
      name: 'jitter',
      color: '#2471a3',
      points: accuracy
        .filter((r) => r.jitter)
        .map((r) => ({ x: r.msPerFrame, y: r.meanError, label: `${r.spacing}` })),
    },
    {
      name: 'interpolated phase',
      color: '#229954',
      points: accuracy
        .filter((r) => r.interpolation)
        .map((r) => ({ x: r.msPerFrame, y: r.meanError, label: `${r.spacing}` })),
    },
  ],
  { logX: true },
);
writeFileSync('docs/bench/render.svg', svg);
const md = [
  '# Render benchmark',
  '',
  `Machine: ${env.machine}. Browser: ${env.browser}. Renderer: ${env.renderer}. Canvas ${result.view.canvas.join('×')}, views: ${result.view.views.join(', ')}. ${env.date}.`,
  '',
  '## Accuracy versus time',
  '',
  'Step in voxels of the finest MR spacing (1.48 mm); labels on the plot are the step.',
  '',
  table(
    [
      'step (voxels)',
      'step (mm)',
      'jitter',
      'interpolation',
      'mean error',
      'p99 error',
      'ms / frame',
    ],
    accuracy.map((r) => [
      r.spacing,
      r.spacingMm,
      r.jitter ? 'yes' : 'no',
      r.interpolation ? 'yes' : 'no',
      r.meanError,
      r.p99Error,
      showSpread(r.ms),
    ]),
  ),
  '',
  `ms / frame: median of ${ROUNDS} interleaved rounds (every row once per round, the order reversed every other round), with the range; each round the mean over the views.`,
  '',
  '![accuracy versus time](render.svg)',
  '',
  `Standard preset (${standard.spacing} voxel): mean error ${standard.meanError.toFixed(3)}/255, ${result.standardPreset.speedupOverReference.toFixed(2)}× faster than the reference preset (${referencePreset.spacing} voxel).`,
  '',
  '## Shading economies at the standard step',
  '',
  `Against the same reference (1/16 voxel, central gradient, every visible sample shaded, early stop at 0.99), jitter off, ${ROUNDS} interleaved rounds. Admissible: at most 0.05/255 more mean error and 1/255 more at the 99th percentile than the first row. The standard preset takes, of the admissible rows at least 3 % faster than the first, the one that reads clearly less (3 %), and between rows that read about as much the one that changes fewer settings (else the first): **${chosenEconomy.name}**${presetMatchesTable ? ' (as shipped)' : ' — the shipped preset differs, change QUALITY_PRESETS.standard'}.`,
  '',
  table(
    ['settings', 'mean error', 'p99 error', '3D reads / sample', 'ms / frame', 'admissible'],
    economies.map((e) => [
      e.name,
      e.meanError,
      e.p99Error,
      e.fetchesPerSample,
      showSpread(e.ms),
      e.admissible ? 'yes' : 'no',
    ]),
  ),
  '',
  '## Beating versus still',
  '',
  table(
    [
      'still ms / frame',
      'beating ms / frame',
      'beating fps / still fps',
      'frames in 10 s of playback',
      'bytes uploaded during playback',
    ],
    [[staticMs, dynamicMs, result.dynamicOverStatic, play.frames, play.uploadBytes]],
  ),
  '',
  '## Cost of each effect',
  '',
  'Counts come from a COUNT_FETCHES variant of the same shader (3D-texture reads, occupancy reads included; LUT reads separately), summed over all pixels.',
  '',
  table(
    [
      'effect',
      'ms / frame',
      '3D reads / sample',
      'LUT reads / sample',
      'samples taken / samples in box',
    ],
    effects.map((e, i) => [
      e.effect,
      showSpread(effectSpreads[i]!),
      e.fetchesPerSample,
      e.lutReadsPerSample,
      e.sampleRatio,
    ]),
  ),
  '',
  `Step doubling (0.5 → 1 voxel) changes mean brightness by ${(stepDoublingBrightnessChange * 100).toFixed(2)} %.`,
  '',
  '## The occluder',
  '',
  'Device in the defect, seen from the right-atrial side (device view), default 96 steps and ε = 0.02 mm.',
  '',
  table(
    ['', 'volume ms / frame', 'volume + device ms / frame', 'ratio'],
    [
      ['still', volumeOnly.static, withTool.static, toolOverVolume.static],
      ['beating', volumeOnly.dynamic, withTool.dynamic, toolOverVolume.dynamic],
    ],
  ),
  '',
  'Accuracy of the device alone (channels hidden) against 1024 steps at ε = 0.001 mm (8-bit units):',
  '',
  table(
    ['max steps', 'ε (mm)', 'mean error', 'p99 error', 'ms / frame'],
    occluderAccuracy.map((r) => [r.maxSteps, r.epsilon, r.meanError, r.p99Error, showSpread(r.ms)]),
  ),
  '',
  '## Full-size canvas (1920×1080)',
  '',
  table(
    [
      'still shaded',
      'still unshaded',
      'a new phase every frame',
      'playing, reduced resolution',
      'playing, full size',
    ],
    [
      [
        `${fullSize.stillShadedMs.toFixed(0)} ms`,
        `${fullSize.stillUnshadedMs.toFixed(0)} ms`,
        `${fullSize.beatingMs.toFixed(0)} ms`,
        `${fullSize.playback.adaptiveMsPerFrame.toFixed(0)} ms/frame at scale ${fullSize.playback.adaptiveScale}`,
        `${fullSize.playback.fullSizeMsPerFrame.toFixed(0)} ms/frame`,
      ],
    ],
  ),
  '',
  `While the heart beats (or the user drags) the viewer draws at the largest scale of ${'{1, 0.75, 0.5, 0.35, 0.25}'} whose predicted frame time meets ${fullSize.playback.targetMs} ms, from the measured cost of a full-size frame (${fullSize.playback.fullFrameMs?.toFixed(0) ?? '–'} ms here); the first still frame is whole. Where even the smallest scale misses the target (a software renderer at this size), the frame time it holds is the one in the table.`,
  '',
  '## Loading (demo as shipped, cold cache)',
  '',
  table(
    ['case', 'first frame (ms)', 'all phases resident (ms)', 'bytes on the wire'],
    loads.map((l) => [
      l.name,
      showSpread(l.firstFrameMs, 0),
      showSpread(l.allResidentMs, 0),
      `${(l.wireBytes / 1e6).toFixed(1)} MB`,
    ]),
  ),
  '',
  'From navigation; 3 interleaved rounds, each a fresh browser context with the cache disabled; 100 Mbit/s is DevTools network throttling of the page (down and up, 1 ms latency).',
  '',
].join('\n');
// The README's summary is rewritten from this run, so its numbers are always ones a bench printed.
publishReport('render', md, [
  `Measured by \`npm run bench:render\` on ${env.machine}, ${env.browser}, ${env.renderer}; canvas ${result.view.canvas.join('×')}.`,
  '',
  table(
    ['measure', 'result', 'target'],
    [
      [
        'standard preset: mean error vs reference',
        `${standard.meanError.toFixed(3)}/255`,
        '≤ 1/255',
      ],
      [
        'standard preset: speed-up over the reference preset',
        `${result.standardPreset.speedupOverReference.toFixed(2)}×`,
        '≥ 3×',
      ],
      ['beating fps / still fps', result.dynamicOverStatic.toFixed(2), '≥ 0.95'],
      ['standard preset’s shading economies (from the table)', chosenEconomy.name, '—'],
      [
        'load at 100 Mbit/s: first frame / all resident',
        `${(loads[2]!.firstFrameMs.median / 1000).toFixed(2)} s / ${(loads[2]!.allResidentMs.median / 1000).toFixed(2)} s (${(loads[2]!.wireBytes / 1e6).toFixed(0)} MB)`,
        '—',
      ],
      [
        '1920×1080 playback: ms per frame, reduced resolution / full size',
        `${fullSize.playback.adaptiveMsPerFrame.toFixed(0)} (scale ${fullSize.playback.adaptiveScale}) / ${fullSize.playback.fullSizeMsPerFrame.toFixed(0)}`,
        `${fullSize.playback.targetMs}`,
      ],
      ['bytes uploaded in 10 s of playback', String(play.uploadBytes), '0'],
      [
        '3D-texture reads per sample, unshaded / shaded',
        `${unshaded.fetchesPerSample.toFixed(2)} / ${base.fetches.toFixed(2)}`,
        '≤ 2 / ≤ 4',
      ],
      ['samples taken / samples in the box', base.sampleRatio.toFixed(3), '≤ 0.33'],
      [
        'device: ms per frame with / without, still and beating',
        `${toolOverVolume.static.toFixed(2)} / ${toolOverVolume.dynamic.toFixed(2)}`,
        '≤ 1.3',
      ],
      [
        'brightness change when the step doubles',
        `${(stepDoublingBrightnessChange * 100).toFixed(2)} %`,
        '< 1 %',
      ],
    ],
  ),
  '',
  '![accuracy versus time](docs/bench/render.svg)',
  '',
  'Full tables: [docs/bench/render.md](docs/bench/render.md); fields: [docs/bench/README.md](docs/bench/README.md).',
]);
await browser.close();
await server.close();
