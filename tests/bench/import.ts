/**
 * npm run bench:import: what registration accuracy costs in time, on the default phantom
 * exported as scanner files (its truth holds the real US → MR transform and five landmarks).
 * For each rigid setting (levels, iterations, samples, histogram bins): TRE mean and max over the
 * landmarks and seconds per ultrasound phase, over three phases registered from the raw
 * (misregistered) frames. Then the whole import with the default setting: Dice of the
 * propagated masks against the phantom's true masks, per phase and structure.
 * Writes docs/bench/import.{json,md,svg} and the README block.
 */
import { rmSync, writeFileSync } from 'node:fs';
import { identity, transformPoint } from '../../app/shared/math/mat4.ts';
import {
  diceOfPhase,
  exportPhantomInputs,
  importInputsOf,
  tre,
} from '../../preprocess/import/exportPhantom.ts';
import {
  median3,
  percentiles,
  quantize,
  thresholdAndCrop,
} from '../../preprocess/import/filters.ts';
import { US_THRESHOLD } from '../../preprocess/import/pipeline.ts';
import { readImagePath, runImport } from '../../preprocess/import/nodeImport.ts';
import { nodeBackend } from '../../preprocess/import/nodeIo.ts';
import type { ItkBackend } from '../../preprocess/import/io.ts';
import {
  DEFAULT_BSPLINE,
  DEFAULT_RIGID,
  registerRigid,
  RIGID_SETTINGS,
  type RigidSetting,
} from '../../preprocess/import/register.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { environment, publishReport, table, writeBenchJson } from './benchSupport.ts';
import { importPlot } from './importPlot.ts';
import { execFileSync } from 'node:child_process';
import { cpus } from 'node:os';
import { nativeBackend, nativeElastixVersion } from './nativeElastix.ts';
import { SMALL_PHANTOM } from '../../preprocess/import/exportPhantom.ts';
import { ensureDemoStudy } from '../../scripts/demoStudy.ts';
import { startStaticServer } from '../../scripts/staticServer.ts';
import { launchChromium, waitForApp } from '../support/browser.ts';

const log = (s: string) => process.stderr.write(`${s}\n`);
const inDir = '.cache/bench-import-in';
const outDir = '.cache/bench-import-out';
rmSync(inDir, { recursive: true, force: true });
log('exporting the default phantom as scanner files…');
const inputs = await exportPhantomInputs(inDir);

// ---- rigid settings: accuracy versus time ----
const mr = await readImagePath(inputs.mr[0]!);
const us = (await Promise.all(inputs.us.map(readImagePath))).map((v) => v[0]!);
const [mlo, mhi] = percentiles(mr, 0.5, 99.5);
const [ulo, uhi] = percentiles(us, 0.5, 99.8);
const as8 = (v: (typeof mr)[0], lo: number, hi: number) => ({
  ...v,
  data: Float32Array.from(quantize(v, lo, hi)),
});
const PHASES = [0, 5, 10];
const nearest = (j: number) => Math.round(inputs.usTimes[j]! * mr.length) % mr.length;
const prepared = PHASES.map((j) => thresholdAndCrop(median3(as8(us[j]!, ulo, uhi)), US_THRESHOLD)!);
interface RigidRow {
  setting: string;
  levels: number;
  iterations: number;
  samples: number;
  bins: number;
  pyramid: string;
  meanTreMm: number;
  maxTreMm: number;
  secondsPerPhase: number;
}
const transformsOf = new Map<RigidRow, number[][]>();
/** The largest distance between where two rows' transforms put the truth landmarks (mm). */
function disagreement(a: RigidRow, b: RigidRow): number {
  const ta = transformsOf.get(a)!,
    tb = transformsOf.get(b)!;
  let worst = 0;
  ta.forEach((m, i) => {
    for (const l of inputs.truth.landmarks) {
      const p = transformPoint(m, l.usWorld),
        q = transformPoint(tb[i]!, l.usWorld);
      worst = Math.max(worst, Math.hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]));
    }
  });
  return worst;
}
async function rigidRow(itk: ItkBackend, s: RigidSetting, label: string): Promise<RigidRow> {
  const errs: number[] = [],
    maxes: number[] = [],
    secs: number[] = [],
    transforms: number[][] = [];
  for (const [i, j] of PHASES.entries()) {
    const r = await registerRigid(itk, prepared[i]!, as8(mr[nearest(j)]!, mlo, mhi), identity(), s);
    const e = tre(r.usToMr, inputs.truth);
    transforms.push(r.usToMr);
    errs.push(e.mean);
    maxes.push(e.max);
    secs.push(r.seconds);
  }
  const row = {
    setting: s.name,
    levels: s.resolutions,
    iterations: s.iterations,
    samples: s.samples,
    bins: s.bins,
    pyramid: s.pyramid ?? 'smoothing',
    meanTreMm: errs.reduce((a, b) => a + b, 0) / errs.length,
    maxTreMm: Math.max(...maxes),
    secondsPerPhase: secs.reduce((a, b) => a + b, 0) / secs.length,
  };
  transformsOf.set(row, transforms);
  log(
    `${label} ${s.name}: TRE ${row.meanTreMm.toFixed(2)} mm (max ${row.maxTreMm.toFixed(2)}), ${row.secondsPerPhase.toFixed(2)} s per phase`,
  );
  return row;
}
const registration: RigidRow[] = [];
for (const s of RIGID_SETTINGS) registration.push(await rigidRow(nodeBackend, s, 'wasm'));

// ---- side by side: the native elastix program (Debian's package) with the same maps ----
const nativeVersion = nativeElastixVersion();
const threads = cpus().length;
const nativeRows: RigidRow[] = [];
let nativeOneThread: RigidRow | null = null;
if (nativeVersion) {
  const native = nativeBackend(nodeBackend, threads);
  for (const s of RIGID_SETTINGS) nativeRows.push(await rigidRow(native, s, 'native'));
  const def = RIGID_SETTINGS.find((s) => s.name === DEFAULT_RIGID)!;
  nativeOneThread = await rigidRow(nativeBackend(nodeBackend, 1), def, 'native, 1 thread,');
} else log('native elastix not installed (apt-get install elastix): no side-by-side');
const nativeSkipped = 'the elastix program is not installed (apt-get install elastix)';
const nativeDescription = `${nativeVersion} (Debian package, native, ${threads} threads)`;
/** The native rows, each with how far its landmarks land from the WebAssembly row's. */
const nativeCompared = nativeRows.map((r, i) => ({
  ...r,
  landmarkDisagreementMm: disagreement(registration[i]!, r),
}));

// ---- the whole import with the default setting: Dice of the propagated masks ----
async function wholeImport(itk: ItkBackend, out: string, label: string) {
  log(`full import (default settings), ${label}…`);
  const t0 = performance.now();
  const report = await runImport({ ...importInputsOf(inputs), out }, itk);
  const seconds = (performance.now() - t0) / 1000;
  const study = await openStudy(dirSource(out));
  const perPhase: { phase: number; laa: number; myo: number; rav: number }[] = [];
  for (let k = 0; k < mr.length; k++) {
    const d = await diceOfPhase(study, inputs, k);
    perPhase.push({ phase: k, laa: d[0]!, myo: d[1]!, rav: d[2]! });
  }
  const all = perPhase.flatMap((p) => [p.laa, p.myo, p.rav]);
  const importTre = report.usToMr.map((m) => tre(m, inputs.truth).mean);
  return {
    seconds,
    report,
    perPhase,
    diceMin: Math.min(...all),
    diceMean: all.reduce((a, b) => a + b, 0) / all.length,
    propagationSecondsPerPhase: report.seconds['propagate segmentation']! / (mr.length - 1),
    meanTre: importTre.reduce((a, b) => a + b, 0) / importTre.length,
    maxTre: Math.max(...importTre),
  };
}
const whole = await wholeImport(nodeBackend, outDir, 'wasm');
const { report, perPhase } = whole;
const importSeconds = whole.seconds;
const wholeNative = nativeVersion
  ? await wholeImport(nativeBackend(nodeBackend, threads), `${outDir}-native`, 'native')
  : null;

// ---- the same import where it runs: Node, and Chromium's Web Worker (the browser build) ----
log("small phantom: Node versus the browser build's import worker…");
const smallIn = '.cache/bench-import-small';
rmSync(smallIn, { recursive: true, force: true });
const small = await exportPhantomInputs(smallIn, SMALL_PHANTOM);
const n0 = performance.now();
await runImport({ ...importInputsOf(small), out: `${smallIn}-out` });
const nodeSeconds = (performance.now() - n0) / 1000;
execFileSync(process.execPath, ['node_modules/vite/bin/vite.js', 'build', '--logLevel', 'warn']);
const server = await startStaticServer({ webRoot: 'dist/web', studyDir: await ensureDemoStudy() });
const browser = await launchChromium();
const chromiumVersion = browser.version();
let workerSeconds: number;
try {
  const page = await browser.newPage();
  await page.goto(`${server.url}?probe=1&dpr=1`);
  if (!(await waitForApp(page)).ready) throw new Error('the app did not start');
  await page.getByLabel('MR image files').setInputFiles(small.mr);
  await page.getByLabel('Ultrasound files').setInputFiles(small.us);
  await page.getByLabel('End-diastolic labels').setInputFiles([small.labels]);
  // From the click to the page reloading onto the stored package: the worker's import and the
  // package written to IndexedDB (the panel's own "Imported in … s" shows too briefly to read).
  const w0 = performance.now();
  await page.getByRole('button', { name: 'Import', exact: true }).click();
  await page.waitForURL(/study=local%3A/, { timeout: 600_000 });
  workerSeconds = (performance.now() - w0) / 1000;
  log(`worker ${workerSeconds.toFixed(1)} s`);
} finally {
  await browser.close();
  await server.close();
}
const where = { nodeSeconds, workerSeconds, phantom: SMALL_PHANTOM };

const result = {
  registration,
  defaultSetting: DEFAULT_RIGID,
  diceMin: whole.diceMin,
  diceMean: whole.diceMean,
  dicePerPhase: perPhase,
  propagation: {
    setting: DEFAULT_BSPLINE,
    secondsPerPhase: whole.propagationSecondsPerPhase,
  },
  fullImport: {
    seconds: importSeconds,
    steps: report.seconds,
    rigidSecondsPerPhase: report.rigidSecondsPerPhase,
    meanTreMmOverUsPhases: whole.meanTre,
    maxTreMmOverUsPhases: whole.maxTre,
  },
  native: wholeNative
    ? {
        elastix: nativeDescription,
        threads,
        registration: nativeCompared,
        defaultOneThread: nativeOneThread,
        fullImport: {
          seconds: wholeNative.seconds,
          steps: wholeNative.report.seconds,
          rigidSecondsPerPhase: wholeNative.report.rigidSecondsPerPhase,
          meanTreMmOverUsPhases: wholeNative.meanTre,
          maxTreMmOverUsPhases: wholeNative.maxTre,
          propagationSecondsPerPhase: wholeNative.propagationSecondsPerPhase,
          diceMin: wholeNative.diceMin,
          diceMean: wholeNative.diceMean,
        },
      }
    : { skipped: nativeSkipped },
  phantom: { mr: mr[0]!.dims, mrPhases: mr.length, us: us[0]!.dims, usPhases: us.length },
  whereItRuns: where,
  environment: {
    ...environment(chromiumVersion, 'n/a (CPU: elastix compiled to WebAssembly)'),
    elastix: '@itk-wasm/elastix 1.0.1',
  },
};
writeBenchJson('import', result, 1);
const regTable = table(
  [
    'setting',
    'levels',
    'iterations',
    'samples',
    'bins',
    'pyramid',
    'TRE mean (mm)',
    'TRE max (mm)',
    's per phase',
  ],
  registration.map((r) => [
    r.setting === DEFAULT_RIGID ? `${r.setting} (importer's)` : r.setting,
    r.levels,
    r.iterations,
    r.samples,
    r.bins,
    r.pyramid,
    r.meanTreMm,
    r.maxTreMm,
    r.secondsPerPhase,
  ]),
);
const def = registration.find((r) => r.setting === DEFAULT_RIGID)!;
function nativeSection(): string[] {
  if (!wholeNative || !nativeOneThread)
    return ['## Side by side: native elastix', '', `Not run: ${nativeSkipped}.`, ''];
  return [
    '## Side by side: native elastix',
    '',
    `The same parameter maps given to the native elastix program (${nativeDescription}; the importer's \`registerRigid\` and \`propagateMasks\` unchanged, behind the same backend interface: \`tests/bench/nativeElastix.ts\`). Its seconds include writing the two images as MetaImage, the parameter file and the process start. WebAssembly runs on one thread.`,
    '',
    table(
      [
        'setting',
        'TRE mean wasm (mm)',
        'TRE mean native (mm)',
        's per phase wasm',
        `s per phase native (${threads} threads)`,
        'wasm / native time',
        'wasm vs native, landmarks (mm, max)',
      ],
      registration.map((r, i) => {
        const n = nativeCompared[i]!;
        return [
          r.setting,
          r.meanTreMm,
          n.meanTreMm,
          r.secondsPerPhase,
          n.secondsPerPhase,
          r.secondsPerPhase / n.secondsPerPhase,
          n.landmarkDisagreementMm.toExponential(1),
        ];
      }),
    ),
    '',
    `Native on one thread, setting ${DEFAULT_RIGID}: TRE ${nativeOneThread.meanTreMm.toFixed(2)} mm in ${nativeOneThread.secondsPerPhase.toFixed(2)} s per phase (WebAssembly ${def.secondsPerPhase.toFixed(2)} s).`,
    '',
    table(
      ['whole import (default settings)', 'wasm', `native (${threads} threads)`],
      [
        ['TRE mean over the ultrasound phases (mm)', whole.meanTre, wholeNative.meanTre],
        ['TRE max (mm)', whole.maxTre, wholeNative.maxTre],
        [
          'rigid, s per ultrasound phase',
          report.rigidSecondsPerPhase,
          wholeNative.report.rigidSecondsPerPhase,
        ],
        ['Dice min', whole.diceMin, wholeNative.diceMin],
        ['Dice mean', whole.diceMean, wholeNative.diceMean],
        [
          'B-spline propagation, s per MR phase',
          whole.propagationSecondsPerPhase,
          wholeNative.propagationSecondsPerPhase,
        ],
        ['whole import (s)', whole.seconds, wholeNative.seconds],
      ],
    ),
    '',
  ];
}
const md = [
  '# Import benchmark',
  '',
  `Default phantom (MR ${mr[0]!.dims.join('×')} × ${mr.length} phases, ultrasound ${us[0]!.dims.join('×')} × ${us.length}), ${result.environment.machine}, Node ${process.version}, ${result.environment.elastix}.`,
  '',
  '## Rigid US → MR (Mattes MI), accuracy versus time',
  '',
  'Ultrasound phases 0, 5 and 10, each registered from the raw misregistered frame (identity start) after median 3³, threshold 100/255 and field-of-view crop. TRE over the five truth landmarks.',
  '',
  regTable,
  '',
  '## Whole import (default settings)',
  '',
  table(
    ['measure', 'result', 'target'],
    [
      [
        'rigid registration, s per ultrasound phase (ED from identity, others from ED)',
        report.rigidSecondsPerPhase,
        '≤ 2',
      ],
      [
        'TRE mean over the 14 ultrasound phases (mm)',
        result.fullImport.meanTreMmOverUsPhases,
        '≤ 2',
      ],
      ['Dice min over phases and structures', result.diceMin, '≥ 0.85'],
      ['Dice mean', result.diceMean, ''],
      ['B-spline propagation, s per MR phase', result.propagation.secondsPerPhase, ''],
      ['whole import (s)', importSeconds, ''],
    ],
  ),
  '',
  '## Where it runs',
  '',
  `The same pipeline on the small phantom (MR ${SMALL_PHANTOM.mrGrid!.dims.join('×')} × ${SMALL_PHANTOM.mrPhases}, ultrasound ${SMALL_PHANTOM.usGrid!.dims.join('×')} × ${SMALL_PHANTOM.usPhases}, with labels): in Node (\`npm run import\`, Electron's import thread) and in the browser build's Web Worker (${result.environment.browser}, itk-wasm's browser pipelines from our origin).`,
  '',
  table(
    ['where', 'whole import (s)', 'relative'],
    [
      ['Node', nodeSeconds, 1],
      ['Chromium Web Worker (click → package stored)', workerSeconds, workerSeconds / nodeSeconds],
    ],
  ),
  '',
  ...nativeSection(),
  '![TRE versus time](import.svg)',
  '',
].join('\n');
writeFileSync('docs/bench/import.svg', importPlot(registration, nativeRows, threads));
function nativeSummary(): string {
  if (!wholeNative || !nativeRows.length) return '';
  const nd = nativeRows.find((r) => r.setting === DEFAULT_RIGID)!;
  return ` Side by side, native elastix (${nativeVersion}, ${threads} threads) with the same maps: default setting TRE ${nd.meanTreMm.toFixed(2)} mm in ${nd.secondsPerPhase.toFixed(2)} s per phase, whole import ${wholeNative.seconds.toFixed(0)} s, Dice min ${wholeNative.diceMin.toFixed(3)}.`;
}
publishReport('import', md, [
  '',
  `Measured by \`npm run bench:import\` on ${result.environment.machine}, Node ${process.version}, ${result.environment.elastix} (WebAssembly). Default setting: TRE ${def.meanTreMm.toFixed(2)} mm mean in ${def.secondsPerPhase.toFixed(2)} s per phase; Dice min ${result.diceMin.toFixed(3)}, mean ${result.diceMean.toFixed(3)}; whole import ${importSeconds.toFixed(0)} s. The same import of a small phantom took ${nodeSeconds.toFixed(1)} s in Node and ${workerSeconds.toFixed(1)} s in the browser build's Web Worker.${nativeSummary()} Details: [docs/bench/import.md](docs/bench/import.md).`,
  '',
  regTable,
  '',
]);
