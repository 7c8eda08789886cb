/**
 * The deterministic synthetic study: 20 MR phases with three soft masks each, 14 ultrasound
 * volumes on their own grid with a known rigid misregistration, an ECG trace, and a truth record
 * (true US→MR transform, landmarks, volumes) kept out of the manifest so registration can be
 * scored by target registration error.
 */
import {
  createHeart,
  DEFAULT_HEART,
  Label,
  RIM_LANDMARKS,
  type AsdPosition,
  type Heart,
  type HeartOptions,
} from './anatomy.ts';
import { septumTruth, type SeptumTruthPhase } from './septumTruth.ts';
import { RIM_IDS, rimLandmarkName } from '../schema/rims.ts';
import { syntheticEcg } from './ecg.ts';
import { createRng, fillNormal, hashSeed } from './rng.ts';
import { gaussianBlur, toUint8, type Dims } from './volumeOps.ts';
import { identity, invertAffine, multiply, rigid, transformPoint } from '../math/mat4.ts';
import { type Vec3 } from '../math/vec3.ts';
import type { Grid } from '../study/schema.ts';
import { GRID_ORDER } from '../schema/channels.ts';
import type { ChunkProducer, StudyDescription } from '../study/writer.ts';

export interface PhantomOptions {
  seed: number;
  heartRateBpm: number;
  heart: HeartOptions;
  mrPhases: number;
  usPhases: number;
  /** Override grids (tests use coarser ones); defaults follow the seed paper. */
  mrGrid?: Grid;
  usGrid?: Grid;
  /** Rician noise σ for MR, as a fraction of full scale. */
  mrNoise: number;
}

export const DEFAULT_PHANTOM: PhantomOptions = {
  seed: 1,
  heartRateBpm: 70,
  heart: DEFAULT_HEART,
  mrPhases: 20,
  usPhases: 14,
  mrNoise: 0.025,
};

/** Axis-aligned grid centred on `center` (mm). */
export function centeredGrid(dims: Dims, spacing: Vec3, center: Vec3): Grid {
  const o = [0, 1, 2].map((i) => center[i]! - ((dims[i]! - 1) / 2) * spacing[i]!);
  return {
    dims: [dims[0], dims[1], dims[2]],
    spacing: [spacing[0], spacing[1], spacing[2]],
    voxelToWorld: [
      spacing[0],
      0,
      0,
      o[0]!,
      0,
      spacing[1],
      0,
      o[1]!,
      0,
      0,
      spacing[2],
      o[2]!,
      0,
      0,
      0,
      1,
    ],
  };
}

/** MR grid of the seed paper: 115 rows × 170 columns at 1.48 mm, 1.5 mm slices. */
export const MR_GRID = centeredGrid([170, 115, 100], [1.48, 1.48, 1.5], [5, 8, 10]);

/** True US-world → MR-world transform: 3°, −4°, 5° and (6, −4.5, 3) mm. */
export const TRUE_US_TO_MR = rigid(
  (3 * Math.PI) / 180,
  (-4 * Math.PI) / 180,
  (5 * Math.PI) / 180,
  [6, -4.5, 3],
);

const US_DIMS: Dims = [160, 208, 144];
const US_SPACING: Vec3 = [1.24, 1.26, 0.8];
/** Transoesophageal probe: behind the left atrium, beam anterior and 25° inferior. */
const PROBE_APEX: Vec3 = [-8, 62, 36];
const TILT = (25 * Math.PI) / 180;
const CONE_HALF_ANGLE = (38 * Math.PI) / 180;
const MAX_DEPTH_MM = 165;

/** Ultrasound voxel → MR world (where the US voxels truly are). */
function usVoxelToMrWorld(): number[] {
  const [si, sj, sk] = US_SPACING;
  const d: Vec3 = [0, -Math.cos(TILT), -Math.sin(TILT)]; // depth
  const e: Vec3 = [0, Math.sin(TILT), -Math.cos(TILT)]; // elevation = x × d
  const ci = (US_DIMS[0] - 1) / 2,
    ck = (US_DIMS[2] - 1) / 2;
  const o = [0, 1, 2].map((r) => PROBE_APEX[r]! - ci * si * (r === 0 ? 1 : 0) - ck * sk * e[r]!);
  return [
    si,
    d[0] * sj,
    e[0] * sk,
    o[0]!,
    0,
    d[1] * sj,
    e[1] * sk,
    o[1]!,
    0,
    d[2] * sj,
    e[2] * sk,
    o[2]!,
    0,
    0,
    0,
    1,
  ];
}

/** The US grid as the scanner reports it: misregistered by TRUE_US_TO_MR⁻¹. */
export function usGrid(): Grid {
  return {
    dims: [...US_DIMS],
    spacing: [...US_SPACING],
    voxelToWorld: multiply(invertAffine(TRUE_US_TO_MR), usVoxelToMrWorld()),
  };
}

/**
 * Per tissue label: the MR value, then the ultrasound echogenicity (blood anechoic, walls and
 * septum bright).
 */
const TISSUE: Record<keyof typeof Label, readonly [mr: number, us: number]> = {
  air: [0, 0],
  lung: [0.05, 0.25],
  chestWall: [0.3, 0.5],
  mediastinum: [0.5, 0.42],
  lvBlood: [0.86, 0.04],
  lvMyocardium: [0.34, 0.6],
  rvBlood: [0.84, 0.04],
  laBlood: [0.85, 0.04],
  raBlood: [0.83, 0.04],
  aortaBlood: [0.88, 0.04],
  wall: [0.38, 0.75],
  asdBlood: [0.84, 0.04],
};
const tissueColumn = (c: 0 | 1): Float32Array => {
  const out = new Float32Array(12);
  for (const [name, values] of Object.entries(TISSUE))
    out[Label[name as keyof typeof Label]] = values[c];
  return out;
};
const MR_VALUE = tissueColumn(0);
const US_ECHO = tissueColumn(1);

export const MASK_LABELS = {
  laa: [Label.laBlood, Label.aortaBlood],
  myo: [Label.lvMyocardium],
  rav: [Label.raBlood, Label.rvBlood],
} as const;
export type MaskId = keyof typeof MASK_LABELS;

export interface PhantomTruth {
  seed: number;
  /** US world → MR world, row-major 4×4. */
  usToMr: number[];
  /** End-diastolic landmarks: MR world and the same point in US world (mm). */
  landmarks: { name: string; mrWorld: Vec3; usWorld: Vec3 }[];
  asdDiameterMm: number;
  asdPosition: AsdPosition;
  /** Per MR phase: the defect's centre, normal, diameters, area and rims (septumTruth.ts). */
  septum: SeptumTruthPhase[];
  lvVolumeMl: number[];
  ejectionFraction: number;
}

export interface Phantom {
  description: StudyDescription;
  produce: ChunkProducer;
  truth: PhantomTruth;
  /** Hard labels of MR phase k on the MR grid (cached for the phase last asked for). */
  mrLabels(phase: number): Uint8Array;
  heartAt(t: number): Heart;
}

export function rasterizeLabels(
  grid: Grid,
  heart: Heart,
  onlyWhere?: (i: number, j: number, k: number) => boolean,
): Uint8Array {
  const [nx, ny, nz] = grid.dims;
  const m = grid.voxelToWorld;
  const out = new Uint8Array(nx * ny * nz);
  let idx = 0;
  for (let k = 0; k < nz; k++)
    for (let j = 0; j < ny; j++) {
      // World position of (0, j, k) and the step per i.
      const x0 = m[1]! * j + m[2]! * k + m[3]!,
        y0 = m[5]! * j + m[6]! * k + m[7]!,
        z0 = m[9]! * j + m[10]! * k + m[11]!;
      for (let i = 0; i < nx; i++, idx++) {
        if (onlyWhere && !onlyWhere(i, j, k)) continue;
        out[idx] = heart.label(x0 + m[0]! * i, y0 + m[4]! * i, z0 + m[8]! * i);
      }
    }
  return out;
}

export function createPhantom(options: Partial<PhantomOptions> = {}): Phantom {
  const o: PhantomOptions = {
    ...DEFAULT_PHANTOM,
    ...options,
    heart: { ...DEFAULT_HEART, ...options.heart },
  };
  const mrGrid = o.mrGrid ?? MR_GRID;
  const us = o.usGrid ?? usGrid();
  const mrTimes = Array.from({ length: o.mrPhases }, (_, k) => k / o.mrPhases);
  const usTimes = Array.from({ length: o.usPhases }, (_, k) => k / o.usPhases);
  const heartAt = (t: number) => createHeart(t, o.heart);
  const usToMrTrue = TRUE_US_TO_MR;
  const mrToUs = invertAffine(usToMrTrue);

  let cached: { phase: number; labels: Uint8Array } | undefined;
  const mrLabels = (phase: number) => {
    if (cached?.phase !== phase)
      cached = { phase, labels: rasterizeLabels(mrGrid, heartAt(mrTimes[phase]!)) };
    return cached.labels;
  };

  const mrIntensity = (phase: number): Uint8Array => {
    const labels = mrLabels(phase);
    const v = new Float32Array(labels.length);
    for (let i = 0; i < v.length; i++) v[i] = MR_VALUE[labels[i]!]!;
    gaussianBlur(v, mrGrid.dims, [0.6, 0.6, 0.6]);
    // Rician noise: magnitude of the signal plus complex Gaussian noise (Gudbjartsson & Patz 1995).
    const rand = createRng(hashSeed(o.seed, 1, phase));
    const n = new Float32Array(2 * 65536);
    for (let start = 0; start < v.length; start += 65536) {
      fillNormal(rand, n);
      const end = Math.min(v.length, start + 65536);
      for (let i = start; i < end; i++) {
        const re = v[i]! + o.mrNoise * n[2 * (i - start)]!;
        const im = o.mrNoise * n[2 * (i - start) + 1]!;
        v[i] = Math.sqrt(re * re + im * im);
      }
    }
    return toUint8(v);
  };

  const mask = (id: MaskId, phase: number): Uint8Array => {
    const labels = mrLabels(phase);
    const want = MASK_LABELS[id] as readonly number[];
    const v = new Float32Array(labels.length);
    for (let i = 0; i < v.length; i++) v[i] = want.includes(labels[i]!) ? 1 : 0;
    gaussianBlur(v, mrGrid.dims, [1, 1, 1]);
    return toUint8(v);
  };

  const ultrasound = (phase: number): Uint8Array => {
    const [nx, ny, nz] = us.dims;
    const [si, sj, sk] = us.spacing;
    const ci = (nx - 1) / 2,
      ck = (nz - 1) / 2;
    const tanMax = Math.tan(CONE_HALF_ANGLE);
    const inCone = (i: number, j: number, k: number) => {
      const depth = j * sj;
      if (depth < 3 || depth > MAX_DEPTH_MM) return false;
      const lat = (i - ci) * si,
        el = (k - ck) * sk;
      return lat * lat + el * el <= (tanMax * depth) ** 2;
    };
    // Where the US voxels truly are: MR world = TRUE · (scanner voxel→world).
    const truePlacement: Grid = { ...us, voxelToWorld: multiply(usToMrTrue, us.voxelToWorld) };
    const labels = rasterizeLabels(truePlacement, heartAt(usTimes[phase]!), inCone);
    // Speckle: a band-limited complex Gaussian field, magnitude normalised to mean 1.
    const rand = createRng(hashSeed(o.seed, 2, phase));
    const re = new Float32Array(labels.length),
      im = new Float32Array(labels.length);
    fillNormal(rand, re);
    fillNormal(rand, im);
    gaussianBlur(re, us.dims, [1.2, 0.5, 1]);
    gaussianBlur(im, us.dims, [1.2, 0.5, 1]);
    const mag = new Float32Array(labels.length);
    let sum = 0;
    for (let i = 0; i < mag.length; i++) sum += mag[i] = Math.hypot(re[i]!, im[i]!);
    const norm = mag.length / sum;
    const out = new Uint8Array(labels.length);
    let idx = 0;
    for (let k = 0; k < nz; k++)
      for (let j = 0; j < ny; j++) {
        const att = Math.exp(-(j * sj) / 140); // depth attenuation
        for (let i = 0; i < nx; i++, idx++) {
          if (!inCone(i, j, k)) continue;
          const I = US_ECHO[labels[idx]!]! * mag[idx]! * norm * att;
          // Log compression to 8 bits (the display mapping of a B-mode scanner).
          const v = Math.log1p(12 * I) / Math.log1p(12);
          out[idx] = Math.min(255, Math.max(1, Math.round(v * 255)));
        }
      }
    return out;
  };

  const produce: ChunkProducer = (channel, phase) => {
    if (channel === 'mr') return mrIntensity(phase);
    if (channel === 'us') return ultrasound(phase);
    if (channel in MASK_LABELS) return mask(channel as MaskId, phase);
    throw new Error(`phantom has no channel ${channel}`);
  };

  const ed = heartAt(0);
  const lvVolumeMl = mrTimes.map((t) => heartAt(t).lvVolumeMl);
  const lm = ed.landmarks;
  const truth: PhantomTruth = {
    seed: o.seed,
    usToMr: usToMrTrue,
    landmarks: (Object.keys(lm) as (keyof typeof lm)[]).map((name) => ({
      name,
      mrWorld: lm[name],
      usWorld: transformPoint(mrToUs, lm[name]),
    })),
    asdDiameterMm: o.heart.asdDiameterMm,
    asdPosition: o.heart.asdPosition ?? 'central',
    septum: mrTimes.map((t) => septumTruth(t, o.heart)),
    lvVolumeMl,
    ejectionFraction: (Math.max(...lvVolumeMl) - Math.min(...lvVolumeMl)) / Math.max(...lvVolumeMl),
  };

  const description: StudyDescription = {
    label: 'Synthetic phantom (ASD)',
    heartRateBpm: o.heartRateBpm,
    ecg: { sampleRateHz: 500, samplesMv: syntheticEcg(o.heartRateBpm, 500) },
    grids: { mr: mrGrid, us },
    modalities: {
      mr: { grid: 'mr', phaseTimes: mrTimes },
      us: { grid: 'us', phaseTimes: usTimes },
    },
    channels: GRID_ORDER.map((c) => ({
      id: c.id,
      kind: c.kind,
      modality: c.grid,
      ...(c.structure && { structure: c.structure }),
    })),
    // The points the rims are measured towards, placed at end-diastole (as a user places them).
    landmarks: RIM_IDS.map((id) => ({ name: rimLandmarkName(id), world: [...RIM_LANDMARKS[id]] })),
    // As acquired: the scanner frames are not yet registered (the importer registers them).
    registration: { method: 'none', usToMr: [identity()] },
  };
  return { description, produce, truth, mrLabels, heartAt };
}
