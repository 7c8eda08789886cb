/**
 * The rims' defaults and thresholds: the deficient-rim threshold, each rim's default direction,
 * the rims' landmarks a study package carries. Their names and ids, and a placed landmark's
 * shape (what the document stores), are schema/rims.ts's. Pure.
 */
import type { V3 } from '../math/vec3.ts';
import { rimOfLandmark, type RimId } from '../schema/rims.ts';

/** A rim under this is deficient (the usual threshold for device closure). */
export const DEFICIENT_RIM_MM = 5;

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
