/**
 * The septum's own axes and the march every rim and edge is found by, shared by the planner
 * (defect.ts, on the study's voxels) and the phantom's truth (on its closed form), so the two
 * measure by one definition. Pure.
 */
import { addScaled, normalizeOrZero, type V3, type Vec3 } from '../math/vec3.ts';

/** How far either side of the mid-plane the septum's sides are probed, mm (the phantom's
 * septum is 4 mm thick: 2 mm into the blood either side, where a mask blurred by a voxel is
 * still whole beside a corner). */
export const SIDE_PROBE_MM = 4;

export interface SeptalAxes {
  /** Unit normal, right atrium → left atrium. */
  normal: V3;
  /** In-plane: towards the head (the projection of +z), and normal × superior (anterior). */
  superior: V3;
  anterior: V3;
}

/** In-plane axes for a septal normal: superior (the projection of +z), anterior (n × superior). */
export function septalAxes(normal: Vec3): SeptalAxes {
  const n = normal;
  const superior = normalizeOrZero([-n[2] * n[0], -n[2] * n[1], 1 - n[2] * n[2]]);
  const anterior: V3 = [
    n[1] * superior[2] - n[2] * superior[1],
    n[2] * superior[0] - n[0] * superior[2],
    n[0] * superior[1] - n[1] * superior[0],
  ];
  return { normal: [n[0], n[1], n[2]], superior, anterior };
}

export const directionAt = (f: { superior: Vec3; anterior: Vec3 }, theta: number): V3 => {
  const c = Math.cos(theta),
    s = Math.sin(theta);
  return [
    c * f.superior[0] + s * f.anterior[0],
    c * f.superior[1] + s * f.anterior[1],
    c * f.superior[2] + s * f.anterior[2],
  ];
};

/**
 * The distance along d from `from` at which `inside` turns false, past `startMm`, to 0.01 mm;
 * null if it stays true to `maxMm`.
 */
export function marchOut(
  inside: (p: V3) => boolean,
  from: Vec3,
  d: Vec3,
  startMm: number,
  maxMm: number,
  stepMm = 0.25,
): number | null {
  for (let s = startMm; s <= maxMm; s += stepMm) {
    if (inside(addScaled(from, d, s + stepMm))) continue;
    let lo = s,
      hi = s + stepMm;
    while (hi - lo > 0.01) {
      const m = (lo + hi) / 2;
      if (inside(addScaled(from, d, m))) lo = m;
      else hi = m;
    }
    return (lo + hi) / 2;
  }
  return null;
}
