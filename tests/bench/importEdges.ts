/**
 * npm run bench:importEdges: the importer at its edges (issue 34), beside bench:import's
 * accuracy-versus-time sweep.
 *
 * 1. Thin walls through the cycle, on real data: Sunnybrook SCD0000101 imported with the
 *    myocardium between its experts' end-diastolic contours as the label map
 *    (sunnybrookRings.ts). The product's propagation (truncated signed distances, distance.ts)
 *    against the end-systolic endocardium the experts drew: rings closed, the cavity's Dice,
 *    and the same for the end-diastolic mask left where it is (`propagatedOverUnmovedDice`);
 *    every phase's rings checked closed. Beside it, from one more registration of the same two
 *    phases, the method it replaced (the label map's masks linearly interpolated, then blurred)
 *    and untruncated distances.
 * 2. An echo in its own frame: the default phantom's ultrasound written with its frame rotated
 *    40° and shifted 60 mm (about z, and about x) or shifted 250 mm, imported with no start:
 *    TRE on the truth's landmarks (mean over the ultrasound phases, and the worst) and seconds.
 *
 * Writes docs/bench/importEdges.{json,md,svg} and the README block. `--echo-only`: part 2 alone.
 */
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { identity, multiply } from '../../app/shared/math/mat4.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { resampleThrough } from '../../preprocess/import/bspline.ts';
import { readDicomCine } from '../../preprocess/import/dicom.ts';
import {
  signedDistance,
  softFromDistance,
  truncationMm,
} from '../../preprocess/import/distance.ts';
import { exportPhantomInputs, tre } from '../../preprocess/import/exportPhantom.ts';
import { gaussian, percentiles, quantize } from '../../preprocess/import/filters.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import { folderFiles, nodeBackend } from '../../preprocess/import/nodeIo.ts';
import { MASK_SIGMA_MM } from '../../preprocess/import/pipeline.ts';
import { propagateMasks } from '../../preprocess/import/register.ts';
import { writeMeta } from '../../preprocess/import/writeFormats.ts';
import { ImportError } from '../../preprocess/import/volume.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { frameMove, movedUltrasound } from '../support/usFrame.ts';
import {
  environment,
  linePlot,
  publishReport,
  table,
  targetsLine,
  writeBenchJson,
} from './benchSupport.ts';
import { contouredCine, edLabels, ringChecks, type RingCheck } from './sunnybrookRings.ts';

const log = (s: string) => process.stderr.write(`${s}\n`);
const work = '.cache/bench-import-edges';
rmSync(work, { recursive: true, force: true });
mkdirSync(work, { recursive: true });
const SUNNYBROOK = process.env.SUNNYBROOK_DIR ?? '../shared/data/sunnybrook/SCD0000101';
const MYO = MASK_CHANNELS.find((c) => c.id === 'myo')!;
const mean = (xs: number[]) => xs.reduce((a, b) => a + b, 0) / (xs.length || 1);

// ---- 1. thin walls on Sunnybrook ----
interface MethodRow {
  method: string;
  /** Rings open through the cycle (slice@phase), of `ringsThroughCycle`. */
  openThroughCycle?: string[];
  ringsThroughCycle?: number;
  closed: number;
  of: number;
  cavityDiceMean: number;
  cavityDiceMin: number;
  slices: RingCheck[];
}
let walls: {
  patient: string;
  edPhase: number;
  esPhase: number;
  slicesContoured: number;
  slicesOpenInTheExpertsEd: number[];
  rows: MethodRow[];
  propagatedOverUnmovedDice: number;
  everyRingClosed: boolean;
  phasesWithAnOpenRing: number[];
  truncationMm: number;
  importSeconds: number;
  propagationSecondsPerPhase: number;
} | null = null;
let wallsNote = '';
/**
 * `--echo-only`: part 2 alone, part 1's rows kept from the last full run's JSON (said in the
 * report, with that run's date), for a change to the registration alone.
 */
const echoOnly = process.argv.includes('--echo-only');
const earlier = echoOnly
  ? (JSON.parse(readFileSync('docs/bench/importEdges.json', 'utf8')) as {
      walls: typeof walls;
      wallsMeasuredAt?: string;
      environment: { date: string };
    })
  : null;
const wallsMeasuredAt = earlier
  ? (earlier.wallsMeasuredAt ?? earlier.environment.date)
  : new Date().toISOString();
if (earlier) {
  walls = earlier.walls;
  wallsNote = `Kept from the full run of ${wallsMeasuredAt} (this run: \`--echo-only\`).`;
} else if (existsSync(join(SUNNYBROOK, 'dicom'))) {
  log('Sunnybrook: reading the cine and the experts’ contours…');
  const files = await folderFiles(join(SUNNYBROOK, 'dicom'));
  const cine = await readDicomCine('dicom', files, nodeBackend);
  const grid = cine.phases[0]!;
  const c = await contouredCine(SUNNYBROOK, grid);
  const labels = edLabels(c, grid, MYO.label!);
  const labelFile = join(work, 'sunnybrook-ed-myo.mha');
  writeMeta(labelFile, labels);
  log(`importing Sunnybrook with its end-diastolic myocardium (phase ${c.ed})…`);
  const out = join(work, 'sunnybrook');
  const t0 = performance.now();
  const report = await runImport({
    mr: [join(SUNNYBROOK, 'dicom')],
    labels: labelFile,
    edPhase: c.ed,
    label: 'Sunnybrook SCD0000101',
    out,
  });
  const importSeconds = (performance.now() - t0) / 1000;
  const study = await openStudy(dirSource(out));
  const myoAt = (k: number) => study.loadChunk(MYO.id, k);
  const edRings = ringChecks(c, await myoAt(c.ed), grid, true);
  // Rings the experts' own end-diastolic contours leave open (touching contours) are not counted.
  const openAtEd = edRings.filter((r) => !r.closed).map((r) => r.slice);
  const counted = (rows: RingCheck[]) => rows.filter((r) => !openAtEd.includes(r.slice));
  const row = (method: string, rows: RingCheck[]): MethodRow => {
    const kept = counted(rows);
    return {
      method,
      closed: kept.filter((r) => r.closed).length,
      of: kept.length,
      cavityDiceMean: mean(kept.map((r) => r.cavityDice)),
      cavityDiceMin: Math.min(...kept.map((r) => r.cavityDice)),
      slices: rows,
    };
  };
  const product = row(
    'propagated (truncated signed distances: the importer)',
    ringChecks(c, await myoAt(c.es), grid),
  );
  const unmoved = row('unmoved (the end-diastolic mask)', ringChecks(c, await myoAt(c.ed), grid));
  /** Rings (slice@phase) left open through the cycle, of those closed at end diastole. */
  const openThroughCycle = (rings: RingCheck[][]) =>
    rings.flatMap((rs, k) =>
      counted(rs)
        .filter((r) => !r.closed)
        .map((r) => `${r.slice}@${k}`),
    );
  const productCycle: RingCheck[][] = [];
  for (let k = 0; k < report.mrPhases; k++)
    productCycle.push(ringChecks(c, await myoAt(k), grid, true));
  const phasesWithAnOpenRing = [
    ...new Set(openThroughCycle(productCycle).map((x) => Number(x.split('@')[1]))),
  ];

  log('every phase once more, for the methods beside it (one registration each)…');
  const [lo, hi] = percentiles(cine.phases, 0.5, 99.5);
  const q = (k: number) => ({
    ...cine.phases[k]!,
    data: Float32Array.from(quantize(cine.phases[k]!, lo, hi)),
  });
  const band = truncationMm(labels.spacing);
  const inside = (i: number) => labels.data[i] === MYO.label;
  const full = signedDistance(labels.dims, labels.spacing, inside);
  const truncated = signedDistance(labels.dims, labels.spacing, inside, band);
  const methods = [
    'truncated signed distances (the importer), these registrations',
    'untruncated signed distances, these registrations',
    'linear masks then blurred (before this change), these registrations',
  ];
  const cycles: RingCheck[][][] = methods.map(() => []);
  const atEs: Uint8Array[] = [];
  for (let k = 0; k < report.mrPhases; k++) {
    let soft: Uint8Array[];
    if (k === c.ed) {
      const binary = Float32Array.from(labels.data, (x) => +(x === MYO.label));
      soft = [
        softFromDistance(truncated, MASK_SIGMA_MM),
        softFromDistance(full, MASK_SIGMA_MM),
        quantize(gaussian({ ...grid, data: binary }, MASK_SIGMA_MM), 0, 1),
      ];
    } else {
      const r = await propagateMasks(nodeBackend, q(c.ed), q(k), {
        grid: labels,
        fields: [truncated, full],
      });
      const linear = resampleThrough(r.transform, labels, q(k), MASK_CHANNELS.length);
      soft = [
        softFromDistance(r.distances[0]!, MASK_SIGMA_MM),
        softFromDistance(r.distances[1]!, MASK_SIGMA_MM),
        quantize(gaussian({ ...grid, data: linear[MYO.label! - 1]! }, MASK_SIGMA_MM), 0, 1),
      ];
    }
    for (const [m, mask] of soft.entries()) cycles[m]!.push(ringChecks(c, mask, grid, true));
    if (k === c.es) atEs.push(...soft);
  }
  const withCycle = (m: MethodRow, rings: RingCheck[][]): MethodRow => ({
    ...m,
    openThroughCycle: openThroughCycle(rings),
    ringsThroughCycle: rings.reduce((n, rs) => n + counted(rs).length, 0),
  });
  const rows = [
    withCycle(product, productCycle),
    ...methods.map((name, m) => withCycle(row(name, ringChecks(c, atEs[m]!, grid)), cycles[m]!)),
    unmoved,
  ];
  walls = {
    patient: 'Sunnybrook SCD0000101',
    edPhase: c.ed,
    esPhase: c.es,
    slicesContoured: product.slices.length,
    slicesOpenInTheExpertsEd: openAtEd,
    rows,
    propagatedOverUnmovedDice: product.cavityDiceMean / unmoved.cavityDiceMean,
    everyRingClosed: product.closed === product.of && phasesWithAnOpenRing.length === 0,
    phasesWithAnOpenRing,
    truncationMm: band,
    importSeconds,
    propagationSecondsPerPhase:
      report.seconds['propagate segmentation']! / Math.max(1, report.mrPhases - 1),
  };
} else
  wallsNote = `Sunnybrook: not measured (${SUNNYBROOK} is not there; SUNNYBROOK_DIR to point elsewhere).`;

// ---- 2. an echo in its own frame ----
log('exporting the default phantom as scanner files…');
const inputs = await exportPhantomInputs(join(work, 'phantom'));
const starts = [
  ['as exported (the phantom’s misregistration)', null],
  ['rotated 40° about z, shifted 60 mm', await frameMove(inputs, 0, 40, [60, 0, 0])],
  ['rotated 40° about x, shifted 60 mm', await frameMove(inputs, 40, 0, [0, 60, 0])],
  ['shifted 250 mm (no overlap)', await frameMove(inputs, 0, 0, [250, 0, 0])],
] as const;
const echo = [];
for (const [i, [name, T0]] of starts.entries()) {
  log(`registering the echo: ${name}…`);
  const us = T0 ? await movedUltrasound(inputs, work, `moved-${i}`, T0) : inputs.us;
  const t0 = performance.now();
  try {
    const r = await runImport({
      mr: inputs.mr,
      us,
      usTimes: inputs.usTimes,
      heartRateBpm: inputs.heartRateBpm,
      out: join(work, `echo-${i}`),
    });
    const errs = r.usToMr.map((m) => tre(T0 ? multiply(m, T0) : m, inputs.truth));
    echo.push({
      start: name,
      startTreMm: tre(T0 ?? identity(), inputs.truth).mean,
      outcome: 'registered' as const,
      meanTreMm: mean(errs.map((e) => e.mean)),
      maxTreMm: Math.max(...errs.map((e) => e.max)),
      registerSeconds: r.seconds['register ultrasound']!,
      secondsPerPhase: r.seconds['register ultrasound']! / r.usPhases,
      importSeconds: (performance.now() - t0) / 1000,
      warned: r.warnings.some((w) => /own frame did not place it/.test(w)),
      why: '',
    });
  } catch (e) {
    if (!(e instanceof ImportError)) throw e;
    echo.push({
      start: name,
      startTreMm: tre(T0 ?? identity(), inputs.truth).mean,
      outcome: 'refused' as const,
      meanTreMm: NaN,
      maxTreMm: NaN,
      registerSeconds: NaN,
      secondsPerPhase: NaN,
      importSeconds: (performance.now() - t0) / 1000,
      warned: true,
      why: e.problem,
    });
  }
}

// ---- report ----
const targets = [
  ...(walls
    ? [
        { what: 'every propagated ring closed', met: walls.everyRingClosed },
        { what: 'propagatedOverUnmovedDice ≥ 1.1', met: walls.propagatedOverUnmovedDice >= 1.1 },
      ]
    : []),
  ...echo.map((e) => ({ what: `TRE ≤ 2 mm from ${e.start}`, met: e.maxTreMm <= 2 })),
  ...echo.map((e) => ({
    what: `never kept far from the truth from ${e.start} (within 2 mm, or refused with what to do)`,
    met: e.outcome === 'refused' ? /starting alignment/.test(e.why) : e.maxTreMm <= 2,
  })),
];
const result = {
  walls,
  wallsMeasuredAt,
  echo,
  targets,
  environment: {
    ...environment('n/a', 'n/a (CPU: elastix compiled to WebAssembly)'),
    browser: 'n/a',
  },
};
writeBenchJson('importEdges', result);
const fmt = (x: number, d = 3) => x.toFixed(d);
if (walls) {
  const svg = linePlot(
    `Sunnybrook SCD0000101: end-systolic cavity Dice per slice`,
    'slice (grid k)',
    'Dice of the enclosed cavity',
    walls.rows
      .filter((m) => !/these registrations/.test(m.method) || /before/.test(m.method))
      .map((m, i) => ({
        name: m.method,
        color: ['#1b6ac9', '#c0392b', '#7f8c8d'][i] ?? '#333',
        points: m.slices.map((s) => ({ x: s.slice, y: s.cavityDice })),
      })),
  );
  writeFileSync('docs/bench/importEdges.svg', svg);
}
const md = [
  '# The importer at its edges (`npm run bench:importEdges`)',
  '',
  `Measured on ${result.environment.machine}, Node ${process.version}, @itk-wasm/elastix (WebAssembly, one thread). ${targetsLine(targets)}`,
  '',
  '## Thin walls through the cycle: Sunnybrook SCD0000101',
  '',
  walls
    ? [
        ...(earlier ? [wallsNote, ''] : []),
        `The myocardium between the experts' end-diastolic contours (phase ${walls.edPhase}) imported as the label map and propagated over the 20 phases; checked at end systole (phase ${walls.esPhase}) against the experts' endocardium on the ${walls.slicesContoured} slices they drew (Sunnybrook draws no end-systolic epicardium: the cavity the ring encloses stands for the wall's inner boundary). A ring is closed where, at the mask's 50 % level, the slice's background filled from its edges leaves a cavity inside the experts' one. ${walls.slicesOpenInTheExpertsEd.length ? `Slice${walls.slicesOpenInTheExpertsEd.length > 1 ? 's' : ''} ${walls.slicesOpenInTheExpertsEd.join(', ')}: open in the experts' own end-diastolic contours (they touch), not counted.` : ''} Signed distances truncated at ±${fmt(walls.truncationMm, 2)} mm.`,
        '',
        table(
          [
            'method',
            'rings closed at ES',
            'cavity Dice mean',
            'min',
            'rings open through the cycle',
          ],
          walls.rows.map((m) => [
            m.method,
            `${m.closed} of ${m.of}`,
            fmt(m.cavityDiceMean),
            fmt(m.cavityDiceMin),
            m.openThroughCycle
              ? `${m.openThroughCycle.length} of ${m.ringsThroughCycle}${m.openThroughCycle.length ? ` (${m.openThroughCycle.join(', ')})` : ''}`
              : '–',
          ]),
        ),
        '',
        `propagatedOverUnmovedDice (cavity) **${fmt(walls.propagatedOverUnmovedDice)}** (target ≥ 1.1, set for the myocardium's Dice, which this data set cannot give at end systole); every phase's rings closed: **${walls.everyRingClosed ? 'yes' : `no (phases ${walls.phasesWithAnOpenRing.join(', ')}; slice@phase in the table)`}**. Import ${fmt(walls.importSeconds, 0)} s, propagation ${fmt(walls.propagationSecondsPerPhase, 1)} s per phase. Per slice: ![cavity Dice per slice](importEdges.svg)`,
      ].join('\n')
    : wallsNote,
  '',
  '## An echo in its own frame (default phantom, 14 ultrasound phases)',
  '',
  table(
    [
      'start',
      'TRE of the start, mm',
      'outcome',
      'TRE mean, mm',
      'TRE max, mm',
      'register s',
      's per phase',
      'import s',
    ],
    echo.map((e) => [
      e.start,
      fmt(e.startTreMm, 1),
      e.outcome === 'refused'
        ? `refused: “${e.why}”`
        : e.warned
          ? 'registered, warned'
          : 'registered',
      e.outcome === 'refused' ? '–' : fmt(e.meanTreMm, 2),
      e.outcome === 'refused' ? '–' : fmt(e.maxTreMm, 2),
      e.outcome === 'refused' ? '–' : fmt(e.registerSeconds, 1),
      e.outcome === 'refused' ? '–' : fmt(e.secondsPerPhase, 2),
      fmt(e.importSeconds, 1),
    ]),
  ),
  '',
].join('\n');
const before = walls?.rows.find((m) => /before this change/.test(m.method));
const cycleLine = (m: MethodRow | undefined) =>
  m?.openThroughCycle ? `${m.openThroughCycle.length} of ${m.ringsThroughCycle}` : '–';
const sum = walls
  ? `Sunnybrook's end-systolic rings closed ${walls.rows[0]!.closed} of ${walls.rows[0]!.of}, cavity Dice ${fmt(walls.rows[0]!.cavityDiceMean)} propagated against ${fmt(walls.rows[walls.rows.length - 1]!.cavityDiceMean)} unmoved (×${fmt(walls.propagatedOverUnmovedDice, 2)}), rings open through the cycle ${cycleLine(walls.rows[0])} (the blurred linear masks before: ${cycleLine(before)})${earlier ? `, as of ${wallsMeasuredAt}` : ''}; `
  : `${wallsNote} `;
const moved = echo.slice(1);
const echoLine = moved
  .map((e) =>
    e.outcome === 'refused'
      ? `${e.start}: refused, asking for a starting alignment`
      : `${e.start}: registered within ${fmt(e.maxTreMm, 2)} mm (worst landmark, worst phase)`,
  )
  .join('; ');
publishReport('importEdges', md, [
  `Measured by \`npm run bench:importEdges\` on ${result.environment.machine}: ${sum}the default phantom's echo in its own frame — ${echoLine}. ${targetsLine(targets)} Details: [docs/bench/importEdges.md](docs/bench/importEdges.md).`,
]);
