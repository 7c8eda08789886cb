/**
 * npm run bench:render — what accuracy costs in time, measured in real Chromium (SwiftShader
 * WebGL2 here), one run, one view set. Writes docs/bench/render.json, render.md and render.svg.
 * Errors are against a reference render (GPU at 1/16 voxel, no jitter; the GPU itself is held to
 * the float64 CPU reference by the end-to-end tests), in 8-bit units: per pixel the largest
 * channel difference.
 */
import type { ProbeWindow } from '../../app/renderer/probeTypes.ts';
import { mkdirSync, writeFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { ensureDemoStudy } from '../../preprocess/demoStudy.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp, waitForResident, callProbe } from '../support/browser.ts';
import { compareImages } from '../support/imageCompare.ts';
import { QUALITY_PRESETS } from '../../app/shared/render/volumeParams.ts';
import { createHeart } from '../../app/shared/phantom/anatomy.ts';
import { axisToQuaternion } from '../../app/shared/occluder/pose.ts';
import { environment, linePlot, median, table, writeReadmeSummary } from './benchSupport.ts';

const MIN_SPACING = 1.48; // mm, the demo MR grid's finest axis
const FRAMES = Number(process.env.BENCH_FRAMES ?? 7);

execFileSync(process.execPath, ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn'], {
  stdio: 'inherit',
});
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
async function reset() {
  await setConfig({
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
    pose: {
      position: [5, -640, 10],
      target: [5, 8, 10],
      up: [0, 0, 1],
      fov: 30,
      near: 0.5,
      far: 3000,
    },
  },
  {
    name: 'left oblique',
    pose: {
      position: [420, -460, 160],
      target: [5, 8, 10],
      up: [0, 0, 1],
      fov: 30,
      near: 0.5,
      far: 3000,
    },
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
  msPerFrame: number;
};
const accuracy: Row[] = [];
let renderer = '';
for (const interpolation of [false, true]) {
  const refs: Uint8Array[] = [];
  await setConfig({
    temporalInterpolation: interpolation,
    position: interpolation ? 3.5 : 3,
    jitter: false,
  });
  for (const v of views) {
    await call('setCamera', v.pose);
    await setConfig({ stepMm: MIN_SPACING / 16 });
    const img = await image();
    renderer = img.renderer;
    refs.push(img.px);
  }
  const rows = interpolation
    ? [1, 0.5, 0.25].map((s) => [s, false] as const)
    : [...spacings.map((s) => [s, false] as const), [1, true] as const, [0.5, true] as const];
  for (const [spacing, jitter] of rows) {
    await setConfig({ stepMm: spacing * MIN_SPACING, jitter });
    let mean = 0,
      p99 = 0,
      ms = 0;
    for (let i = 0; i < views.length; i++) {
      await call('setCamera', views[i]!.pose);
      const st = compareImages((await image()).px, refs[i]!);
      mean += st.meanError / views.length;
      p99 = Math.max(p99, st.p99Error);
      ms += (await msPerFrame('static', spacing <= 0.25 ? 3 : FRAMES)) / views.length;
    }
    accuracy.push({
      spacing,
      spacingMm: spacing * MIN_SPACING,
      jitter,
      interpolation,
      meanError: mean,
      p99Error: p99,
      msPerFrame: ms,
    });
    log(
      `accuracy: ${spacing} voxel${jitter ? ' jitter' : ''}${interpolation ? ' interp' : ''}: mean ${mean.toFixed(3)}, p99 ${p99}, ${ms.toFixed(1)} ms`,
    );
  }
  await setConfig({ jitter: false });
}
const plain = accuracy.filter((r) => !r.jitter && !r.interpolation);
const standard = plain.find((r) => r.spacing === QUALITY_PRESETS.standard.stepVoxels)!;
const referencePresetSteps = QUALITY_PRESETS.reference.stepVoxels;
const referencePreset = plain.find((r) => r.spacing === referencePresetSteps)!;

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
for (const [effect, patch] of variants) {
  await reset();
  if (effect === 'ultrasound on') await page.getByLabel('Show Ultrasound').check();
  if (effect === 'masks off (MR only)')
    for (const n of ['Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'])
      await page.getByLabel(`Show ${n}`, { exact: true }).uncheck();
  await setConfig(patch);
  const c = await counts();
  const ms = await msPerFrame();
  effects.push({
    effect,
    patch,
    msPerFrame: ms,
    fetchesPerSample: c.fetches,
    lutReadsPerSample: c.lutReads,
    sampleRatio: c.sampleRatio,
  });
  log(
    `effect: ${effect}: ${ms.toFixed(1)} ms, ${c.fetches.toFixed(2)} fetches/sample, ${c.lutReads.toFixed(2)} LUT reads/sample, sample ratio ${c.sampleRatio.toFixed(3)}`,
  );
  if (effect === 'ultrasound on') await page.getByLabel('Show Ultrasound').uncheck();
  if (effect === 'masks off (MR only)')
    for (const n of ['Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'])
      await page.getByLabel(`Show ${n}`, { exact: true }).check();
}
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
const deviceView = {
  position: [asd[0] - nrm[0] * 160 + 40, asd[1] - nrm[1] * 160 - 90, asd[2] - nrm[2] * 160 + 30],
  target: asd,
  up: [0, 0, 1],
  fov: 30,
  near: 0.5,
  far: 3000,
};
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
const occluderAccuracy: {
  maxSteps: number;
  epsilon: number;
  meanError: number;
  p99Error: number;
  msPerFrame: number;
}[] = [];
for (const maxSteps of [16, 32, 64, 128, 256]) {
  for (const epsilon of [0.5, 0.1, 0.02, 0.005]) {
    await setConfig({ occluder: { maxSteps, epsilonMm: epsilon } });
    const st = compareImages((await image()).px, deviceRef);
    const ms = await msPerFrame('static', 5);
    occluderAccuracy.push({
      maxSteps,
      epsilon,
      meanError: st.meanError,
      p99Error: st.p99Error,
      msPerFrame: ms,
    });
    log(
      `occluder accuracy: ${maxSteps} steps, ε ${epsilon} mm: mean ${st.meanError.toFixed(3)}, p99 ${st.p99Error}, ${ms.toFixed(1)} ms`,
    );
  }
}
await setConfig({ occluder: { visible: false, maxSteps: 96, epsilonMm: 0.02 } });
for (const id of ['MR', 'Left atrium + aorta', 'LV myocardium', 'Right atrium + ventricle'])
  await page.getByLabel(`Show ${id}`, { exact: true }).check();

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
  effects: effects.map(({ patch: _p, ...e }) => e),
  classification:
    'post-classified only (interpolate, then look up); pre-classification is not offered, so it is not measured',
};
mkdirSync('docs/bench', { recursive: true });
writeFileSync('docs/bench/render.json', JSON.stringify(result, null, 2) + '\n');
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
      r.msPerFrame,
    ]),
  ),
  '',
  '![accuracy versus time](render.svg)',
  '',
  `Standard preset (${standard.spacing} voxel): mean error ${standard.meanError.toFixed(3)}/255, ${result.standardPreset.speedupOverReference.toFixed(2)}× faster than the reference preset (${referencePreset.spacing} voxel).`,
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
    effects.map((e) => [
      e.effect,
      e.msPerFrame,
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
    occluderAccuracy.map((r) => [r.maxSteps, r.epsilon, r.meanError, r.p99Error, r.msPerFrame]),
  ),
  '',
].join('\n');
writeFileSync('docs/bench/render.md', md);

// The README's summary is rewritten from this run, so its numbers are always ones a bench printed.
const summary = [
  '<!-- bench:render (written by npm run bench:render) -->',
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
  '<!-- /bench:render -->',
].join('\n');
writeReadmeSummary('render', summary, ['docs/bench/render.md']);
process.stdout.write(md + '\n');
await browser.close();
await server.close();
