/**
 * The rims an ASD closure is planned by, and the landmarks that give their directions. The
 * echocardiographers' names; a rim runs in the en-face septal plane from the defect's edge
 * towards its structure, to where the septum ends. Pure.
 */
import type { V3 } from '../occluder/sdf.ts';

export const RIMS = [
  { id: 'aorta', name: 'Aortic', landmark: 'the aortic root' },
  { id: 'svc', name: 'SVC', landmark: 'the superior vena cava’s orifice' },
  { id: 'ivc', name: 'IVC', landmark: 'the inferior vena cava’s orifice' },
  { id: 'avValves', name: 'AV valves', landmark: 'the atrioventricular valves (mitral annulus)' },
  { id: 'posterior', name: 'Posterior', landmark: 'the posterior atrial wall' },
] as const;
export type RimId = (typeof RIMS)[number]['id'];
export const RIM_IDS: readonly RimId[] = RIMS.map((r) => r.id);
/** A rim under this is deficient (the usual threshold for device closure). */
export const DEFICIENT_RIM_MM = 5;

/** The manifest's landmark name for a rim's direction (schema: lower case, digits, space, - _). */
export const rimLandmarkName = (id: RimId) =>
  `rim-${id.replace(/[A-Z]/g, (c) => '-' + c.toLowerCase())}`;
export function rimOfLandmark(name: string): RimId | null {
  return RIM_IDS.find((id) => rimLandmarkName(id) === name) ?? null;
}

/** A landmark placed at one MR phase (world mm). */
export interface PlacedLandmark {
  phase: number;
  world: V3;
}
export type RimLandmarks = Partial<Record<RimId, PlacedLandmark>>;

/**
 * The default direction of each rim where no landmark is placed: the patient's axes an
 * echocardiographer reads the rims by (LPS: −y anterior, +z superior), so a study with no
 * landmarks still gets every rim, said to be from these.
 */
export const DEFAULT_RIM_DIRECTIONS: Record<RimId, V3> = {
  aorta: [0, -1, 0.35],
  svc: [0, 0, 1],
  ivc: [0, 0, -1],
  avValves: [0, -0.7, -0.7],
  posterior: [0, 1, 0],
};

/** The rims' landmarks a study package carries (manifest `landmarks` named `rim-…`, at phase 0). */
export function studyRimLandmarks(
  landmarks: readonly { name: string; world: readonly number[] }[] | undefined,
): Partial<Record<RimId, V3>> {
  const out: Partial<Record<RimId, V3>> = {};
  for (const l of landmarks ?? []) {
    const id = rimOfLandmark(l.name);
    if (id) out[id] = [l.world[0]!, l.world[1]!, l.world[2]!];
  }
  return out;
}
