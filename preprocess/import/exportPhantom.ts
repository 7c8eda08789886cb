/**
 * The phantom as a scanner would hand it over: a 4D MR NIfTI (its time step one R-R over its
 * phases, so the file carries its heart rate), the ultrasound as one MetaImage per phase (in its
 * own, misregistered frame), the end-diastolic label map (1 LA + aorta, 2 LV myocardium, 3 RA +
 * RV) and, for scoring only, the true soft masks and the truth record. Used by the importer's
 * tests, `npm run bench:import` and `npm run phantom -- --export-inputs`.
 */
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import {
  centeredGrid,
  createPhantom,
  MASK_LABELS,
  type PhantomOptions,
  type PhantomTruth,
} from '../../app/shared/phantom/phantom.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { writeMeta, writeNifti } from './writeFormats.ts';
import type { Volume } from './volume.ts';

export interface PhantomInputs {
  mr: string[];
  us: string[];
  usTimes: number[];
  labels: string;
  heartRateBpm: number;
  truth: PhantomTruth;
  /** True soft masks [phase][laa, myo, rav] (u8), for Dice. */
  trueMasks(phase: number): Uint8Array[];
}

const vol = (g: Grid, d: Uint8Array): Volume => ({
  dims: [...g.dims],
  spacing: [...g.spacing],
  voxelToWorld: [...g.voxelToWorld],
  data: Float32Array.from(d),
});

export async function exportPhantomInputs(
  dir: string,
  options: Partial<PhantomOptions> = {},
): Promise<PhantomInputs> {
  const p = createPhantom(options);
  const d = p.description;
  const mrGrid = d.grids.mr!,
    usGrid = d.grids.us!;
  mkdirSync(join(dir, 'us'), { recursive: true });
  const mrTimes = d.modalities.mr!.phaseTimes;
  const frames: Volume[] = [];
  for (let k = 0; k < mrTimes.length; k++) frames.push(vol(mrGrid, await p.produce('mr', k)));
  // Its own time step, as a scanner's cine carries it: one R-R over the phases.
  writeNifti(join(dir, 'mr.nii.gz'), frames, 'uint8', 60 / d.heartRateBpm / mrTimes.length);
  const usTimes = d.modalities.us!.phaseTimes;
  const us: string[] = [];
  for (let j = 0; j < usTimes.length; j++) {
    const f = join(dir, 'us', `us-${String(j).padStart(2, '0')}.mha`);
    writeMeta(f, vol(usGrid, await p.produce('us', j)));
    us.push(f);
  }
  const hard = p.mrLabels(0);
  const labels = new Uint8Array(hard.length);
  for (const s of MASK_CHANNELS) {
    const set = new Set<number>(MASK_LABELS[s.id]);
    for (let i = 0; i < hard.length; i++) if (set.has(hard[i]!)) labels[i] = s.label;
  }
  writeNifti(join(dir, 'labels.nii.gz'), [vol(mrGrid, labels)], 'uint8');
  writeFileSync(join(dir, 'truth.json'), JSON.stringify(p.truth, null, 1));
  return {
    mr: [join(dir, 'mr.nii.gz')],
    us,
    usTimes,
    labels: join(dir, 'labels.nii.gz'),
    heartRateBpm: d.heartRateBpm,
    truth: p.truth,
    trueMasks: (k) => MASK_CHANNELS.map((s) => p.produce(s.id, k) as Uint8Array),
  };
}

/** What the importer is given for the exported phantom (paths, phase times, heart rate). */
export const importInputsOf = (i: PhantomInputs) => ({
  mr: i.mr,
  us: i.us,
  usTimes: i.usTimes,
  labels: i.labels,
  heartRateBpm: i.heartRateBpm,
});

/** Target registration error of a US → MR transform over the truth's landmarks (mm). */
export function tre(usToMr: readonly number[], truth: PhantomTruth): { mean: number; max: number } {
  const errs = truth.landmarks.map((l) => {
    const q = [0, 1, 2].map(
      (r) =>
        usToMr[r * 4]! * l.usWorld[0] +
        usToMr[r * 4 + 1]! * l.usWorld[1] +
        usToMr[r * 4 + 2]! * l.usWorld[2] +
        usToMr[r * 4 + 3]!,
    );
    return Math.hypot(q[0]! - l.mrWorld[0], q[1]! - l.mrWorld[1], q[2]! - l.mrWorld[2]);
  });
  return { mean: errs.reduce((a, b) => a + b, 0) / errs.length, max: Math.max(...errs) };
}

/** Dice of two soft masks, each thresholded at one half. */
export function dice(a: Uint8Array, b: Uint8Array): number {
  let x = 0,
    y = 0,
    xy = 0;
  for (let i = 0; i < a.length; i++) {
    const p = a[i]! >= 128,
      q = b[i]! >= 128;
    x += +p;
    y += +q;
    xy += +(p && q);
  }
  return x + y ? (2 * xy) / (x + y) : 1;
}

/** A small phantom (4 MR and 3 ultrasound phases on coarse grids): imports in tens of seconds. */
export const SMALL_PHANTOM: Partial<PhantomOptions> = {
  mrPhases: 4,
  usPhases: 3,
  mrGrid: centeredGrid([85, 58, 50], [2.96, 2.96, 3], [5, 8, 10]),
  usGrid: centeredGrid([80, 104, 72], [2.48, 2.52, 1.6], [5, 8, 10]),
};

/** Dice of an imported package's masks (laa, myo, rav) at MR phase k against the true masks. */
export async function diceOfPhase(
  study: { loadChunk(channel: string, phase: number): Promise<Uint8Array> },
  inputs: PhantomInputs,
  k: number,
): Promise<number[]> {
  const truth = inputs.trueMasks(k);
  return Promise.all(
    MASK_CHANNELS.map(async (c, s) => dice(await study.loadChunk(c.id, k), truth[s]!)),
  );
}
