/**
 * The device that stays in the defect: the septum's frame at the defect, phase by phase (origin
 * the defect's centre; axes superior, anterior, normal), interpolated between phases as the
 * image is, and the device's pose composed with it. The document stores the pose in the frame
 * its `frame` field names: 'septum' — an offset from this frame, so every peer (who measures
 * the same frames from the same study) sees the device at the same place in the beating septum;
 * 'world' — pinned in space. Pure.
 */
import type { V3 } from '../math/vec3.ts';
import type { PhasePair } from '../render/playback.ts';
import { septalAxes } from './septalFrame.ts';

export type Quat = [number, number, number, number];

/** The septum at the defect at one phase (null where that phase could not be measured). */
export interface TrackPoint {
  center: V3;
  normal: V3;
}

export interface SeptalFrame {
  center: V3;
  /** Rotation taking local x, y, z onto superior, anterior, normal. */
  rotation: Quat;
}

export interface Pose {
  position: V3;
  rotation: Quat;
}

export function qmul(a: readonly number[], b: readonly number[]): Quat {
  const [ax, ay, az, aw] = a as Quat,
    [bx, by, bz, bw] = b as Quat;
  return [
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
    aw * bw - ax * bx - ay * by - az * bz,
  ];
}
export const qconj = (q: readonly number[]): Quat => [-q[0]!, -q[1]!, -q[2]!, q[3]!];
export function qrotate(q: readonly number[], v: readonly number[]): V3 {
  const r = qmul(qmul(q, [v[0]!, v[1]!, v[2]!, 0]), qconj(q));
  return [r[0], r[1], r[2]];
}

/** The unit quaternion of the rotation whose columns are the orthonormal x, y, z (Shepperd). */
export function quaternionFromBasis(x: V3, y: V3, z: V3): Quat {
  const [m00, m10, m20] = x,
    [m01, m11, m21] = y,
    [m02, m12, m22] = z;
  const tr = m00 + m11 + m22;
  let q: Quat;
  if (tr > 0) {
    const s = 2 * Math.sqrt(tr + 1);
    q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4];
  } else if (m00 > m11 && m00 > m22) {
    const s = 2 * Math.sqrt(1 + m00 - m11 - m22);
    q = [s / 4, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s];
  } else if (m11 > m22) {
    const s = 2 * Math.sqrt(1 + m11 - m00 - m22);
    q = [(m01 + m10) / s, s / 4, (m12 + m21) / s, (m02 - m20) / s];
  } else {
    const s = 2 * Math.sqrt(1 + m22 - m00 - m11);
    q = [(m02 + m20) / s, (m12 + m21) / s, s / 4, (m10 - m01) / s];
  }
  const l = Math.hypot(...q);
  return q.map((c) => c / l) as Quat;
}

/** Fill phases that could not be measured from the nearest measured one (cyclically). */
export function completeTrack(points: readonly (TrackPoint | null)[]): TrackPoint[] | null {
  const n = points.length;
  if (!points.some(Boolean)) return null;
  return points.map((p, k) => {
    if (p) return p;
    for (let d = 1; d < n; d++) {
      const q = points[(k + d) % n] ?? points[(k - d + n) % n];
      if (q) return q;
    }
    return null as never;
  });
}

/** The septal frame for the phases on screen (interpolated as the image is). */
export function frameAt(track: readonly TrackPoint[], pair: PhasePair): SeptalFrame {
  const a = track[pair.k0]!,
    b = track[pair.k1]!;
  const f = pair.k0 === pair.k1 ? 0 : pair.frac;
  const center: V3 = [0, 1, 2].map((i) => a.center[i]! + (b.center[i]! - a.center[i]!) * f) as V3;
  const raw: V3 = [0, 1, 2].map((i) => a.normal[i]! + (b.normal[i]! - a.normal[i]!) * f) as V3;
  const axes = septalAxes(raw.map((x) => x / (Math.hypot(...raw) || 1)) as V3);
  return { center, rotation: quaternionFromBasis(axes.superior, axes.anterior, axes.normal) };
}

/** A pose given in the frame, in world space. */
export function toWorld(frame: SeptalFrame, p: Pose): Pose {
  const r = qrotate(frame.rotation, p.position);
  return {
    position: [frame.center[0] + r[0], frame.center[1] + r[1], frame.center[2] + r[2]],
    rotation: unit(qmul(frame.rotation, p.rotation)),
  };
}

/** A world pose as an offset in the frame (the inverse of toWorld). */
export function toFrame(frame: SeptalFrame, p: Pose): Pose {
  const inv = qconj(frame.rotation);
  const d: V3 = [
    p.position[0] - frame.center[0],
    p.position[1] - frame.center[1],
    p.position[2] - frame.center[2],
  ];
  return { position: qrotate(inv, d), rotation: unit(qmul(inv, p.rotation)) };
}

function unit(q: Quat): Quat {
  const l = Math.hypot(...q) || 1;
  // One sign for a rotation (q and −q are the same): w ≥ 0, so a round trip stores what it read.
  const s = q[3] < 0 ? -1 / l : 1 / l;
  return [q[0] * s, q[1] * s, q[2] * s, q[3] * s];
}
