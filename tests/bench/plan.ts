/**
 * npm run bench:plan: the closure plan's accuracy against the phantom's analytic truth, and what
 * each measurement costs per phase, in one run on this machine. Writes docs/bench/plan.json,
 * docs/bench/plan.md, docs/bench/plan.svg and the README block.
 *
 * - defectDiameterErrorMm: max over phases of |measured − true| largest diameter (target ≤ 1.0);
 *   rimErrorMm: max over the five rims and the phases (target ≤ 1.5); each for four defects
 *   (central 10, 18 and 26 mm; an 18 mm defect with a deficient aortic rim), all 20 phases.
 * - deviceFollowResidualMm: a device placed in the defect and following the septum, its centre
 *   from the true (continuous) defect centre at 400 times over the cycle, the frame interpolated
 *   between phases as the renderer does with "Interpolate phases" on (the same track code the
 *   page runs: the e2e test finds the drawn disc on the defect); beside it, the same device
 *   pinned at its end-diastolic place.
 * - per phase: the septal plane fit, the defect's outline and diameters, the rims, ms.
 * - the shared Sunnybrook patient, imported: what the planner measures there (no truth).
 */
import { existsSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createPhantom, MR_GRID } from '../../app/shared/phantom/phantom.ts';
import { septumTruth } from '../../app/shared/phantom/septumTruth.ts';
import type { AsdPosition } from '../../app/shared/phantom/anatomy.ts';
import { packMrGrid } from '../../app/shared/render/cpuRaycast.ts';
import { septalPlane } from '../../app/shared/render/anatomyAxes.ts';
import { measureDefect, measureRims } from '../../app/shared/plan/defect.ts';
import { anglesOf, planCycle, rimDirections, type CyclePlan } from '../../app/shared/plan/cycle.ts';
import { RIM_IDS, RIMS } from '../../app/shared/schema/rims.ts';
import { studyRimLandmarks } from '../../app/shared/plan/rims.ts';
import { frameAt } from '../../app/shared/plan/track.ts';
import { checkFit } from '../../app/shared/plan/fit.ts';
import { mrPhases, cycleTime } from '../../app/shared/render/playback.ts';
import { openStudy } from '../../app/shared/study/reader.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { runImport } from '../../preprocess/import/nodeImport.ts';
import {
  environment,
  linePlot,
  median,
  publishReport,
  table,
  writeBenchJson,
} from './benchSupport.ts';

const CASES: { position: AsdPosition; diameterMm: number }[] = [
  { position: 'central', diameterMm: 18 },
  { position: 'central', diameterMm: 10 },
  { position: 'central', diameterMm: 26 },
  { position: 'aortic', diameterMm: 18 },
];
const dist = (a: readonly number[], b: readonly number[]) =>
  Math.hypot(a[0]! - b[0]!, a[1]! - b[1]!, a[2]! - b[2]!);
const log = (s: string) => process.stderr.write(`${s}\n`);

interface CaseResult {
  case: string;
  defectDiameterErrorMm: number;
  minDiameterErrorMm: number;
  rimErrorMm: number;
  centreErrorMm: number;
  deviceFollowResidualMm: number;
  pinnedResidualMm: number;
  largest: { measuredMm: number; trueMm: number; phase: number; truePhase: number };
  trueMotion: { translationMm: number; rockingDeg: number; diameterChangeMm: number };
  warnings: string[];
  perPhase: { phase: number; maxMm: number; trueMaxMm: number; minMm: number; trueMinMm: number }[];
}
const costs = { planeMs: [] as number[], shapeMs: [] as number[], rimsMs: [] as number[] };

async function runCase(
  c: (typeof CASES)[number],
): Promise<{ result: CaseResult; plan: CyclePlan }> {
  const heart = { asdDiameterMm: c.diameterMm, edvMl: 130, esvMl: 52, asdPosition: c.position };
  const phantom = createPhantom({ heart });
  const n = phantom.description.modalities.mr!.phaseTimes.length;
  const times = phantom.description.modalities.mr!.phaseTimes;
  const texels: Uint8Array[] = [];
  const shapes = [];
  for (let k = 0; k < n; k++) {
    const chunks = Object.fromEntries(
      await Promise.all(
        (['mr', 'laa', 'myo', 'rav'] as const).map(async (id) => [
          id,
          await phantom.produce(id, k),
        ]),
      ),
    );
    const tex = packMrGrid(chunks);
    texels.push(tex);
    let t0 = performance.now();
    const plane = septalPlane(tex, MR_GRID);
    costs.planeMs.push(performance.now() - t0);
    t0 = performance.now();
    const shape = measureDefect(tex, MR_GRID, plane);
    costs.shapeMs.push(performance.now() - t0);
    shapes.push({ ...shape, ms: 0 });
  }
  const landmarks = studyRimLandmarks(phantom.description.landmarks);
  const angles = anglesOf(rimDirections(shapes, landmarks, {}));
  for (const [k, s] of shapes.entries()) {
    if (!s.ok) continue;
    const t0 = performance.now();
    measureRims(texels[k]!, MR_GRID, s, angles);
    costs.rimsMs.push(performance.now() - t0);
  }
  const plan = planCycle((k) => texels[k]!, MR_GRID, { shapes }, landmarks, {});
  let dMax = 0,
    dMin = 0,
    rim = 0,
    centre = 0;
  const perPhase: CaseResult['perPhase'] = [];
  plan.phases.forEach((p, k) => {
    const t = phantom.truth.septum[k]!;
    if (!p.ok)
      throw new Error(`${c.position} ${c.diameterMm}: phase ${k + 1} not measured: ${p.reason}`);
    dMax = Math.max(dMax, Math.abs(p.maxDiameterMm - t.maxDiameterMm));
    dMin = Math.max(dMin, Math.abs(p.minDiameterMm - t.minDiameterMm));
    centre = Math.max(centre, dist(p.center, t.center));
    for (const id of RIM_IDS) rim = Math.max(rim, Math.abs(p.rimsMm[id]! - t.rimsMm[id]));
    perPhase.push({
      phase: k + 1,
      maxMm: p.maxDiameterMm,
      trueMaxMm: t.maxDiameterMm,
      minMm: p.minDiameterMm,
      trueMinMm: t.minDiameterMm,
    });
  });
  // The device following (interpolated between phases) and pinned, against the continuous truth.
  let follow = 0,
    pinned = 0;
  const ed = phantom.truth.septum[0]!.center;
  for (let i = 0; i < 400; i++) {
    const pos = (i / 400) * n;
    const pair = mrPhases(pos, n, 'cyclic', true);
    const t = cycleTime(pair, times);
    const truthAt = septumTruth(t, heart).center;
    follow = Math.max(follow, dist(frameAt(plan.track!, pair).center, truthAt));
    pinned = Math.max(pinned, dist(ed, truthAt));
  }
  const tr = phantom.truth.septum;
  const es = tr.reduce((b, x, k) => (x.maxDiameterMm > tr[b]!.maxDiameterMm ? k : b), 0);
  const cos = tr[0]!.normal.reduce((a, v, i) => a + v * tr[es]!.normal[i]!, 0);
  const fit = checkFit(
    plan,
    checkFit(plan, 20, () => [0, 0, 0]).suggestion?.waistDiameterMm ?? 20,
    () => [0, 0, 0],
  );
  return {
    plan,
    result: {
      case: `${c.position} ${c.diameterMm} mm`,
      defectDiameterErrorMm: dMax,
      minDiameterErrorMm: dMin,
      rimErrorMm: rim,
      centreErrorMm: centre,
      deviceFollowResidualMm: follow,
      pinnedResidualMm: pinned,
      largest: {
        measuredMm: plan.largest!.maxDiameterMm,
        trueMm: tr[es]!.maxDiameterMm,
        phase: plan.largest!.phase + 1,
        truePhase: es + 1,
      },
      trueMotion: {
        translationMm: Math.max(...tr.map((x) => dist(x.center, tr[0]!.center))),
        rockingDeg: (Math.acos(Math.min(1, cos)) * 180) / Math.PI,
        diameterChangeMm: tr[es]!.maxDiameterMm - tr[0]!.maxDiameterMm,
      },
      warnings: fit.warnings.map((w) => `${w.severity}: ${w.text}`),
      perPhase,
    },
  };
}

async function sunnybrook(): Promise<Record<string, unknown>> {
  const dicom = process.env.SUNNYBROOK_DICOM ?? '../shared/data/sunnybrook/SCD0000101/dicom';
  if (!existsSync(dicom)) return { measured: false, why: `${dicom} is not there` };
  const dir = mkdtempSync(join(tmpdir(), 'atrium-plan-sb-'));
  try {
    const out = join(dir, 'study');
    const t0 = performance.now();
    await runImport({ mr: [dicom], out, label: 'Sunnybrook short axis' });
    const importS = (performance.now() - t0) / 1000;
    const study = await openStudy(dirSource(out));
    const m = study.manifest;
    const grid = m.grids[m.modalities.mr!.grid]!;
    const masks = m.channels.filter((ch) => ch.kind === 'mask').map((ch) => ch.id);
    const results = [];
    const ids = ['mr', 'laa', 'myo', 'rav'] as const;
    for (let k = 0; k < m.modalities.mr!.phaseTimes.length; k += 5) {
      const chunks: Record<string, Uint8Array> = {};
      for (const id of ids)
        chunks[id] =
          masks.includes(id) || id === 'mr'
            ? await study.loadChunk(id, k)
            : new Uint8Array(grid.dims[0] * grid.dims[1] * grid.dims[2]);
      const t1 = performance.now();
      const r = measureDefect(packMrGrid(chunks as never), grid);
      results.push({
        phase: k + 1,
        ok: r.ok,
        reason: r.ok ? null : r.reason,
        ms: performance.now() - t1,
      });
    }
    return {
      measured: true,
      importSeconds: importS,
      dims: grid.dims,
      spacing: grid.spacing,
      masks,
      results,
    };
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

const runs: CaseResult[] = [];
for (const c of CASES) {
  log(`phantom: ${c.position} defect of ${c.diameterMm} mm, 20 phases…`);
  runs.push((await runCase(c)).result);
}
log('Sunnybrook: importing and measuring…');
const sb = await sunnybrook();
const worst = (k: keyof CaseResult) => Math.max(...runs.map((r) => r[k] as number));
const perPhaseMs = {
  septalPlane: { median: median(costs.planeMs), max: Math.max(...costs.planeMs) },
  defect: { median: median(costs.shapeMs), max: Math.max(...costs.shapeMs) },
  rims: { median: median(costs.rimsMs), max: Math.max(...costs.rimsMs) },
};
const result = {
  environment: environment('–', 'none (CPU, Node)'),
  targets: { defectDiameterErrorMm: 1.0, rimErrorMm: 1.5, deviceFollowResidualMm: 1.0 },
  defectDiameterErrorMm: worst('defectDiameterErrorMm'),
  rimErrorMm: worst('rimErrorMm'),
  deviceFollowResidualMm: worst('deviceFollowResidualMm'),
  pinnedResidualMm: worst('pinnedResidualMm'),
  perPhaseMs,
  cases: runs,
  sunnybrook: sb,
};
writeBenchJson('plan', result, 1);

const caseTable = table(
  [
    'defect',
    'max diameter error mm',
    'min diameter error mm',
    'rim error mm',
    'centre error mm',
    'following device mm',
    'pinned device mm',
    'largest (true) mm, phase',
  ],
  runs.map((r) => [
    r.case,
    r.defectDiameterErrorMm,
    r.minDiameterErrorMm,
    r.rimErrorMm,
    r.centreErrorMm,
    r.deviceFollowResidualMm,
    r.pinnedResidualMm,
    `${r.largest.measuredMm.toFixed(1)} (${r.largest.trueMm.toFixed(1)}), ${r.largest.phase} (${r.largest.truePhase})`,
  ]),
);
const costTable = table(
  ['step (per phase)', 'median ms', 'max ms'],
  [
    [
      'septal plane (RANSAC on the masks’ interface)',
      perPhaseMs.septalPlane.median,
      perPhaseMs.septalPlane.max,
    ],
    [
      'defect: outline, diameters, septum’s extent',
      perPhaseMs.defect.median,
      perPhaseMs.defect.max,
    ],
    [`rims (${RIMS.length} directions)`, perPhaseMs.rims.median, perPhaseMs.rims.max],
  ],
);
const m0 = runs[0]!.trueMotion;
const sbText = sb.measured
  ? `Sunnybrook SC-HF-I-1, imported (${(sb.importSeconds as number).toFixed(0)} s; grid ${(sb.dims as number[]).join('×')} at ${(sb.spacing as number[]).map((v) => v.toFixed(2)).join(' × ')} mm; mask channels: ${(sb.masks as string[]).join(', ') || 'none'}): ${(sb.results as { phase: number; ok: boolean; reason: string | null }[]).map((r) => `phase ${r.phase}: ${r.ok ? 'measured' : r.reason}`).join('; ')}. What this shows: a short-axis LV stack (12 slices of 10 mm) carries no atrial masks and does not cover the atrial septum, and this patient has no ASD — the planner says so instead of inventing a septum; the Closure plan section shows the same sentence.`
  : `Sunnybrook: not measured (${sb.why as string}).`;
const md = [
  '# Closure plan: accuracy against the phantom, cost per phase',
  '',
  `Measured by \`npm run bench:plan\` on ${result.environment.machine}, Node ${process.version}; CPU only (the page runs the same code in a Web Worker).`,
  '',
  `The phantom's septum moves through the cycle (truth, ${runs[0]!.case}): the defect's centre travels up to ${m0.translationMm.toFixed(1)} mm, its normal rocks ${m0.rockingDeg.toFixed(1)}°, its largest diameter grows ${m0.diameterChangeMm.toFixed(1)} mm from end-diastole to end-systole (amplitudes and sources in app/shared/phantom/anatomy.ts).`,
  '',
  caseTable,
  '',
  `Targets: max diameter error ≤ ${result.targets.defectDiameterErrorMm.toFixed(1)} mm (worst ${result.defectDiameterErrorMm.toFixed(2)}), rim error ≤ ${result.targets.rimErrorMm.toFixed(1)} mm (worst ${result.rimErrorMm.toFixed(2)}), following device ≤ ${result.targets.deviceFollowResidualMm.toFixed(1)} mm (worst ${result.deviceFollowResidualMm.toFixed(2)}; pinned ${result.pinnedResidualMm.toFixed(2)}). The following device is checked against the continuous truth at 400 times over the cycle with the frame interpolated between phases.`,
  '',
  costTable,
  '',
  sbText,
  '',
  'Fit warnings for the suggested size, per case:',
  '',
  ...runs.map((r) => `- ${r.case}: ${r.warnings.length ? r.warnings.join(' ') : 'none'}`),
  '',
  '![Largest diameter error per phase](plan.svg)',
  '',
].join('\n');
const colours = ['#d9480f', '#1971c2', '#2b8a3e', '#862e9c'];
writeFileSync(
  'docs/bench/plan.svg',
  linePlot(
    'Largest defect diameter: |measured − true| per phase (target ≤ 1 mm)',
    'MR phase',
    'mm',
    runs.map((r, i) => ({
      name: r.case,
      color: colours[i]!,
      points: r.perPhase.map((p) => ({ x: p.phase, y: Math.abs(p.maxMm - p.trueMaxMm) })),
    })),
    { xTicks: [1, 5, 10, 15, 20] },
  ),
);
publishReport('plan', md, [
  '',
  `Measured by \`npm run bench:plan\` on ${result.environment.machine}: over four phantom defects (central 10, 18, 26 mm; 18 mm with a deficient aortic rim) and all 20 phases, the largest diameter within ${result.defectDiameterErrorMm.toFixed(2)} mm of the truth (target ${result.targets.defectDiameterErrorMm.toFixed(1)}), every rim within ${result.rimErrorMm.toFixed(2)} mm (target ${result.targets.rimErrorMm.toFixed(1)}), a device following the septum within ${result.deviceFollowResidualMm.toFixed(2)} mm of the true defect centre over the cycle (target ${result.targets.deviceFollowResidualMm.toFixed(1)}; pinned: ${result.pinnedResidualMm.toFixed(2)} mm). Per phase: septal plane ${perPhaseMs.septalPlane.median.toFixed(0)} ms, defect ${perPhaseMs.defect.median.toFixed(0)} ms, rims ${perPhaseMs.rims.median.toFixed(2)} ms (medians). Details: [docs/bench/plan.md](docs/bench/plan.md).`,
  '',
  caseTable,
  '',
]);
