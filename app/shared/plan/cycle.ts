/**
 * The closure plan through the cycle: the defect measured at every MR phase, each rim's
 * direction from its landmark (placed by a user at one phase, else the study's, else the
 * patient's axes) carried with the septum to every phase, the rims measured along them, the
 * septal track the device follows, and the cycle's largest and smallest defect. Pure; the
 * texels are asked for phase by phase, so a worker holds only what it was given.
 */
import type { Grid } from '../study/schema.ts';
import {
  measureDefect,
  measureRims,
  rimAnglesFrom,
  type DefectMeasure,
  type DefectResult,
  type RimAngles,
} from './defect.ts';
import { DEFAULT_RIM_DIRECTIONS } from './rims.ts';
import { RIM_IDS, type RimId, type RimLandmarks } from '../schema/rims.ts';
import { completeTrack, type TrackPoint } from './track.ts';

export type RimSource = 'placed' | 'study' | 'patient axes';

export type PhasePlan =
  | ({
      ok: true;
      rimsMm: Record<RimId, number | null>;
      /** The defect's edge along each rim's direction, from its centre, mm. */
      edgesMm: Record<RimId, number | null>;
      ms: number;
    } & DefectMeasure)
  | { ok: false; reason: string; ms: number };

export interface CyclePlan {
  phases: PhasePlan[];
  /** Each rim's direction (angle in the septal axes) and where it came from. */
  rims: Record<RimId, { angle: number; source: RimSource; phase: number }>;
  largest: { phase: number; maxDiameterMm: number; minDiameterMm: number } | null;
  smallest: { phase: number; maxDiameterMm: number } | null;
  /** The septum at the defect, every phase (unmeasured phases from their nearest): the device's track. */
  track: TrackPoint[] | null;
}

/** What a planner keeps between runs: each phase's shape (landmarks change, shapes do not). */
export interface PlanCache {
  shapes: (DefectResult & { ms: number })[];
}

export function measureShapes(
  texels: (phase: number) => Uint8Array,
  grid: Grid,
  phases: number,
): PlanCache {
  const shapes: PlanCache['shapes'] = [];
  for (let k = 0; k < phases; k++) {
    const t0 = performance.now();
    const tex = texels(k);
    shapes.push({ ...measureDefect(tex, grid), ms: performance.now() - t0 });
  }
  return { shapes };
}

/** Each rim's angle: a placed landmark (at its phase), the study's (at phase 0), the axes. */
export function rimDirections(
  shapes: PlanCache['shapes'],
  studyLandmarks: Partial<Record<RimId, readonly number[]>>,
  placed: RimLandmarks,
): CyclePlan['rims'] {
  const measured = (k: number) => {
    const s = shapes[k];
    return s?.ok ? s : null;
  };
  const first = shapes.findIndex((s) => s.ok);
  const out = {} as CyclePlan['rims'];
  for (const id of RIM_IDS) {
    const p = placed[id];
    const atPlaced = p && measured(p.phase);
    if (p && atPlaced) {
      out[id] = {
        angle: rimAnglesFrom({ [id]: p.world }, atPlaced)[id]!,
        source: 'placed',
        phase: p.phase,
      };
      continue;
    }
    const s = studyLandmarks[id];
    const at0 = measured(0);
    if (s && at0) {
      out[id] = { angle: rimAnglesFrom({ [id]: s }, at0)[id]!, source: 'study', phase: 0 };
      continue;
    }
    const f = measured(Math.max(0, first));
    const d = DEFAULT_RIM_DIRECTIONS[id];
    const angle = f
      ? Math.atan2(
          d[0] * f.anterior[0] + d[1] * f.anterior[1] + d[2] * f.anterior[2],
          d[0] * f.superior[0] + d[1] * f.superior[1] + d[2] * f.superior[2],
        )
      : 0;
    out[id] = { angle, source: 'patient axes', phase: Math.max(0, first) };
  }
  return out;
}

export type PhaseRims = ReturnType<typeof measureRims>;

/** The rims' angles by id, as measureRims takes them. */
export const anglesOf = (rims: CyclePlan['rims']): RimAngles =>
  Object.fromEntries(RIM_IDS.map((id) => [id, rims[id].angle]));

/** The plan from each phase's shape and rims (however they were measured: here or in a worker). */
export function assemblePlan(
  shapes: PlanCache['shapes'],
  rims: CyclePlan['rims'],
  phaseRims: (PhaseRims | null)[],
  rimMs: number[] = [],
): CyclePlan {
  const phases: PhasePlan[] = shapes.map((s, k) => {
    if (!s.ok) return { ok: false, reason: s.reason, ms: s.ms };
    const r = phaseRims[k] ?? {
      rimsMm: Object.fromEntries(RIM_IDS.map((id) => [id, null])) as PhaseRims['rimsMm'],
      edgesMm: Object.fromEntries(RIM_IDS.map((id) => [id, null])) as PhaseRims['edgesMm'],
    };
    return { ...s, ...r, ms: s.ms + (rimMs[k] ?? 0) };
  });
  let largest: CyclePlan['largest'] = null,
    smallest: CyclePlan['smallest'] = null;
  phases.forEach((p, phase) => {
    if (!p.ok) return;
    if (!largest || p.maxDiameterMm > largest.maxDiameterMm)
      largest = { phase, maxDiameterMm: p.maxDiameterMm, minDiameterMm: p.minDiameterMm };
    if (!smallest || p.maxDiameterMm < smallest.maxDiameterMm)
      smallest = { phase, maxDiameterMm: p.maxDiameterMm };
  });
  const track = completeTrack(
    phases.map((p) => (p.ok ? { center: p.center, normal: p.normal } : null)),
  );
  return { phases, rims, largest, smallest, track };
}

/** The whole plan in one call (tests, the bench, the report CLI). */
export function planCycle(
  texels: (phase: number) => Uint8Array,
  grid: Grid,
  cache: PlanCache,
  studyLandmarks: Partial<Record<RimId, readonly number[]>>,
  placed: RimLandmarks,
): CyclePlan {
  const rims = rimDirections(cache.shapes, studyLandmarks, placed);
  const angles = anglesOf(rims);
  const ms: number[] = [];
  const phaseRims = cache.shapes.map((s, k) => {
    if (!s.ok) return null;
    const t0 = performance.now();
    const r = measureRims(texels(k), grid, s, angles);
    ms[k] = performance.now() - t0;
    return r;
  });
  return assemblePlan(cache.shapes, rims, phaseRims, ms);
}
