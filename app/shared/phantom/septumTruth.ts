/**
 * The phantom's defect and rims, known analytically: per time of the cycle, the defect's centre,
 * normal, diameters and area from the septum's closed form, and each rim measured on the label
 * function itself (no grid), by the same definition the planner measures on the masks:
 *
 * - a rim's direction is where its landmark lies in the en-face septal plane at end-diastole,
 *   as an angle in the septum's (superior, anterior) axes; the angle moves with the septum;
 * - its length runs from the defect's edge to where the septum stops being septum: the point in
 *   the mid-plane is wall, with left-atrial blood SIDE_PROBE_MM on one side and right-atrial
 *   blood on the other.
 *
 * Pure: the heart's functions in, numbers out.
 */
import {
  createHeart,
  DEFAULT_HEART,
  Label,
  RIM_LANDMARKS,
  septumAt,
  type HeartOptions,
  type Septum,
} from './anatomy.ts';
import { RIM_IDS, type RimId } from '../schema/rims.ts';
import { directionAt, marchOut } from '../plan/septalFrame.ts';
import { addScaled, dot, type Vec3 } from '../math/vec3.ts';
import { SIDE_PROBE_MM } from '../plan/septalFrame.ts';

export interface SeptumTruthPhase {
  t: number;
  center: Vec3;
  normal: Vec3;
  maxDiameterMm: number;
  minDiameterMm: number;
  areaMm2: number;
  rimsMm: Record<RimId, number>;
  /** The septum's length through the defect's centre, supero-inferior, mm. */
  septalLengthMm: number;
}

/** Each rim's direction as an angle in the septal axes, from the landmarks at end-diastole. */
export function rimAngles(
  landmarks: Record<RimId, Vec3>,
  ed: Pick<Septum, 'center' | 'superior' | 'anterior'>,
): Record<RimId, number> {
  const out = {} as Record<RimId, number>;
  for (const id of RIM_IDS) {
    const L = landmarks[id];
    const d: Vec3 = [L[0] - ed.center[0], L[1] - ed.center[1], L[2] - ed.center[2]];
    out[id] = Math.atan2(dot(d, ed.anterior), dot(d, ed.superior));
  }
  return out;
}

export function septumTruth(t: number, opts: HeartOptions = DEFAULT_HEART): SeptumTruthPhase {
  const heart = createHeart(t, opts);
  const sep = heart.septum;
  const ed = septumAt(0, opts);
  const angles = rimAngles(RIM_LANDMARKS, ed);
  const n = sep.normal;
  const a = sep.asdMajorMm / 2,
    b = sep.asdMinorMm / 2;
  const isSeptum = (p: Vec3) =>
    heart.label(...p) === Label.wall &&
    heart.label(...addScaled(p, n, SIDE_PROBE_MM)) === Label.laBlood &&
    heart.label(...addScaled(p, n, -SIDE_PROBE_MM)) === Label.raBlood;
  const edgeAt = (theta: number) =>
    1 / Math.hypot(Math.cos(theta) / Math.max(a, 1e-9), Math.sin(theta) / Math.max(b, 1e-9));
  const end = (theta: number) => {
    const d = directionAt(sep, theta);
    const edge = a > 0 ? edgeAt(theta) : 0;
    return { edge, end: marchOut(isSeptum, sep.center, d, edge + 0.02, 120, 0.1) ?? edge };
  };
  const rimsMm = {} as Record<RimId, number>;
  for (const id of RIM_IDS) {
    const r = end(angles[id]);
    rimsMm[id] = r.end - r.edge;
  }
  const up = end(0),
    down = end(Math.PI);
  return {
    t,
    center: sep.center,
    normal: n,
    maxDiameterMm: 2 * a,
    minDiameterMm: 2 * b,
    areaMm2: Math.PI * a * b,
    rimsMm,
    septalLengthMm: up.end + down.end,
  };
}
