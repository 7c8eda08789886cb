/**
 * The axes a cardiac review is oriented by, measured from the study's own masks at one phase:
 * the interatrial septal plane (where the left-atrial and right-atrial masks face each other) and
 * the left ventricle's long axis (the myocardium's principal axis). The standard views are built
 * from them: left-atrial and right-atrial en face (the septum seen square on, from either side,
 * the near atrium cut away), four-chamber and short axis. Where a device is placed its axis and
 * centre stand in for the septum's — the view then shows the device square on.
 *
 * Pure: the MR grid's packed RGBA8 texels (the residency's CPU copy) in, world-space (LPS, mm)
 * geometry out. No DOM, no three.js.
 */
import { addScaled, cross, dot, normalizeOrZero, sub, type V3 } from '../math/vec3.ts';
import type { Grid } from '../study/schema.ts';
import { TEXEL } from '../schema/channels.ts';

export interface Plane {
  /** Unit normal; for the septum it points from the right atrium to the left. */
  normal: V3;
  /** A point of the plane: the centroid of the interface it was fitted to. */
  center: V3;
  /** RMS distance of the fitted points from the plane, mm (how flat the interface is). */
  rmsMm: number;
  /** How many interface voxels the fit kept. */
  points: number;
}

export interface LongAxis {
  /** Unit vector from the base (atria) towards the apex. */
  axis: V3;
  /** Centroid of the myocardium: the middle of the ventricle. */
  center: V3;
}

export interface Anatomy {
  septum: Plane | null;
  lv: LongAxis | null;
}

/** Eigenvectors of a symmetric 3×3 matrix by Jacobi rotations, sorted by eigenvalue, ascending. */
export function symmetricEigen(m: number[][]): { values: number[]; vectors: V3[] } {
  const a = m.map((r) => [...r]);
  const v = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
  ];
  for (let sweep = 0; sweep < 50; sweep++) {
    const off = a[0]![1]! ** 2 + a[0]![2]! ** 2 + a[1]![2]! ** 2;
    if (off < 1e-20) break;
    for (const [p, q] of [
      [0, 1],
      [0, 2],
      [1, 2],
    ] as const) {
      if (Math.abs(a[p]![q]!) < 1e-30) continue;
      const theta = (a[q]![q]! - a[p]![p]!) / (2 * a[p]![q]!);
      const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
      const c = 1 / Math.sqrt(t * t + 1),
        s = t * c;
      for (let k = 0; k < 3; k++) {
        const akp = a[k]![p]!,
          akq = a[k]![q]!;
        a[k]![p] = c * akp - s * akq;
        a[k]![q] = s * akp + c * akq;
      }
      for (let k = 0; k < 3; k++) {
        const apk = a[p]![k]!,
          aqk = a[q]![k]!;
        a[p]![k] = c * apk - s * aqk;
        a[q]![k] = s * apk + c * aqk;
      }
      for (let k = 0; k < 3; k++) {
        const vkp = v[k]![p]!,
          vkq = v[k]![q]!;
        v[k]![p] = c * vkp - s * vkq;
        v[k]![q] = s * vkp + c * vkq;
      }
    }
  }
  const order = [0, 1, 2].sort((i, j) => a[i]![i]! - a[j]![j]!);
  return {
    values: order.map((i) => a[i]![i]!),
    vectors: order.map((i) => [v[0]![i]!, v[1]![i]!, v[2]![i]!] as V3),
  };
}

/** Centroid and covariance of points. */
function moments(pts: V3[]): { mean: V3; cov: number[][] } {
  const mean: V3 = [0, 0, 0];
  for (const p of pts) for (let a = 0; a < 3; a++) mean[a] = mean[a]! + p[a]! / pts.length;
  const cov = [0, 1, 2].map(() => [0, 0, 0]);
  for (const p of pts) {
    const d = sub(p, mean);
    for (let a = 0; a < 3; a++)
      for (let b = 0; b < 3; b++) cov[a]![b]! += (d[a]! * d[b]!) / pts.length;
  }
  return { mean, cov };
}

const worldOf = (m: number[], i: number, j: number, k: number): V3 => [
  m[0]! * i + m[1]! * j + m[2]! * k + m[3]!,
  m[4]! * i + m[5]! * j + m[6]! * k + m[7]!,
  m[8]! * i + m[9]! * j + m[10]! * k + m[11]!,
];

/** Voxels of a mask component at or above ½, as a bit set. */
function maskSet(texels: Uint8Array, n: number, component: number): Uint8Array {
  const out = new Uint8Array(n);
  for (let v = 0; v < n; v++) out[v] = texels[4 * v + component]! >= 128 ? 1 : 0;
  return out;
}

/** A box dilation of a bit set by r voxels (separable: one pass per axis). */
function dilate(set: Uint8Array, dims: Grid['dims'], r: number): Uint8Array {
  let src = set;
  const [nx, ny, nz] = dims;
  const strides = [1, nx, nx * ny];
  for (let axis = 0; axis < 3; axis++) {
    const dst = new Uint8Array(src.length);
    const len = dims[axis]!,
      st = strides[axis]!;
    for (let k = 0; k < nz; k++)
      for (let j = 0; j < ny; j++)
        for (let i = 0; i < nx; i++) {
          const v = i + nx * (j + ny * k);
          if (!src[v]) continue;
          const at = [i, j, k][axis]!;
          for (let d = Math.max(-r, -at); d <= Math.min(r, len - 1 - at); d++) dst[v + d * st] = 1;
        }
    src = dst;
  }
  return src;
}

/**
 * The interatrial septal plane at one phase. Each left-atrial mask voxel within `reachMm` of the
 * right-atrial mask is paired with its nearest right-atrial voxel: the pair's midpoint lies in
 * the wall between them and their direction is the wall's normal. The septum is the largest set
 * of midpoints that lie in one plane (within `keepMm`) with directions along its normal (RANSAC,
 * seeded: the same study gives the same plane), refitted by least squares. That leaves out the
 * other places the masks meet — the aorta, in the left-atrial mask, curves around the right
 * atrium. Null when the masks never meet.
 */
export function septalPlane(
  texels: Uint8Array,
  grid: Grid,
  { reachMm = 8, keepMm = 1.5 }: { reachMm?: number; keepMm?: number } = {},
): Plane | null {
  const [nx, ny, nz] = grid.dims;
  const n = nx * ny * nz;
  const la = maskSet(texels, n, TEXEL.laa);
  const ra = maskSet(texels, n, TEXEL.rav);
  const m = grid.voxelToWorld;
  const r = Math.max(1, Math.ceil(reachMm / Math.min(...grid.spacing)));
  const nearRa = dilate(ra, grid.dims, r);
  // The search cube's offsets, nearest first (in mm), within reach.
  const offsets: { d: number; di: number; dj: number; dk: number }[] = [];
  for (let dk = -r; dk <= r; dk++)
    for (let dj = -r; dj <= r; dj++)
      for (let di = -r; di <= r; di++) {
        const w = worldOf(m, di, dj, dk);
        const d = Math.hypot(w[0] - m[3]!, w[1] - m[7]!, w[2] - m[11]!);
        if (d <= reachMm) offsets.push({ d, di, dj, dk });
      }
  offsets.sort((x, y) => x.d - y.d);
  const mids: V3[] = [],
    dirs: V3[] = [];
  for (let k = 0, v = 0; k < nz; k++)
    for (let j = 0; j < ny; j++)
      for (let i = 0; i < nx; i++, v++) {
        if (!la[v] || !nearRa[v]) continue;
        for (const o of offsets) {
          const a = i + o.di,
            b = j + o.dj,
            c = k + o.dk;
          if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
          if (!ra[a + nx * (b + ny * c)]) continue;
          const p = worldOf(m, i, j, k),
            q = worldOf(m, a, b, c);
          mids.push(addScaled(q, sub(p, q), 0.5));
          dirs.push(normalizeOrZero(sub(p, q)));
          break;
        }
      }
  if (mids.length < 20) return null;
  let seed = 0x9e3779b9;
  const rand = () => {
    seed = (Math.imul(seed ^ (seed >>> 15), 0x2c1b3c6d) + 0x6d2b79f5) >>> 0;
    return seed / 2 ** 32;
  };
  const COS = Math.cos((35 * Math.PI) / 180);
  const inliers = (normal: V3, center: V3) => {
    const out: number[] = [];
    for (let t = 0; t < mids.length; t++)
      if (
        Math.abs(dot(sub(mids[t]!, center), normal)) <= keepMm &&
        Math.abs(dot(dirs[t]!, normal)) >= COS
      )
        out.push(t);
    return out;
  };
  let best: number[] = [];
  for (let t = 0; t < 300; t++) {
    const p = mids[Math.floor(rand() * mids.length)]!;
    const q = mids[Math.floor(rand() * mids.length)]!;
    const w = mids[Math.floor(rand() * mids.length)]!;
    const c = cross(sub(q, p), sub(w, p));
    if (Math.hypot(...c) < 1e-6) continue;
    const kept = inliers(normalizeOrZero(c), p);
    if (kept.length > best.length) best = kept;
  }
  if (best.length < 20) return null;
  let fit = fitPlane(best.map((t) => mids[t]!));
  for (let iter = 0; iter < 3; iter++) {
    const kept = inliers(fit.normal, fit.center);
    if (kept.length < 20) break;
    best = kept;
    fit = fitPlane(best.map((t) => mids[t]!));
  }
  // Orient right → left: the pairs' directions point from the right atrium to the left.
  let along = 0;
  for (const t of best) along += dot(dirs[t]!, fit.normal);
  const normal = along < 0 ? (fit.normal.map((x) => -x) as V3) : fit.normal;
  return { normal, center: fit.center, rmsMm: fit.rms, points: best.length };
}

function fitPlane(pts: V3[]): { normal: V3; center: V3; rms: number } {
  const { mean, cov } = moments(pts);
  const e = symmetricEigen(cov);
  return {
    normal: normalizeOrZero(e.vectors[0]!),
    center: mean,
    rms: Math.sqrt(Math.max(0, e.values[0]!)),
  };
}

/**
 * The left ventricle's long axis: the myocardium's largest principal axis through its centroid,
 * pointing away from the atria (towards the apex). Null without a myocardium mask.
 */
export function lvLongAxis(texels: Uint8Array, grid: Grid, atria: V3 | null): LongAxis | null {
  const [nx, ny, nz] = grid.dims;
  const pts: V3[] = [];
  for (let k = 0, v = 0; k < nz; k++)
    for (let j = 0; j < ny; j++)
      for (let i = 0; i < nx; i++, v++)
        if (texels[4 * v + TEXEL.myo]! >= 128) pts.push(worldOf(grid.voxelToWorld, i, j, k));
  if (pts.length < 50) return null;
  const { mean, cov } = moments(pts);
  let axis = normalizeOrZero(symmetricEigen(cov).vectors[2]!);
  if (atria && dot(sub(mean, atria), axis) < 0) axis = axis.map((x) => -x) as V3;
  return { axis, center: mean };
}

export function measureAnatomy(texels: Uint8Array, grid: Grid): Anatomy {
  const septum = septalPlane(texels, grid);
  return { septum, lv: lvLongAxis(texels, grid, septum?.center ?? null) };
}

export type StandardViewId = 'la-en-face' | 'ra-en-face' | 'four-chamber' | 'short-axis';

export const STANDARD_VIEWS: readonly { id: StandardViewId; name: string; needs: string }[] = [
  { id: 'la-en-face', name: 'Left atrium en face', needs: 'the septum' },
  { id: 'ra-en-face', name: 'Right atrium en face', needs: 'the septum' },
  { id: 'four-chamber', name: 'Four-chamber', needs: 'the LV myocardium and the septum' },
  { id: 'short-axis', name: 'Short axis', needs: 'the LV myocardium' },
];

export interface StandardView {
  camera: { position: V3; target: V3; up: V3 };
  /** Clip planes [nx, ny, nz, d] (keep n·p + d ≥ 0) that open the view: the near side cut away. */
  clipPlanes: [number, number, number, number][];
  /** What the view was built from, for the panel's line. */
  from: string;
}

/** The septum as a view uses it: the device's axis where one is placed, else the masks' plane. */
export interface SeptalFrame {
  normal: V3;
  center: V3;
  from: 'device' | 'masks';
}

/** `up` made perpendicular to the view direction (or any perpendicular if they are parallel). */
function upAcross(view: V3, up: V3): V3 {
  let u = sub(up, addScaled([0, 0, 0], view, dot(up, view)));
  if (Math.hypot(...u) < 1e-3) u = cross(view, Math.abs(view[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0]);
  return normalizeOrZero(u);
}

/** A plane through `p` keeping the half-space `n` points into (n·x + d ≥ 0). */
const planeKeeping = (n: V3, p: V3): [number, number, number, number] => [
  n[0],
  n[1],
  n[2],
  -dot(n, p),
];

const SUPERIOR: V3 = [0, 0, 1];
const ANTERIOR: V3 = [0, -1, 0];

/**
 * One standard view, or a sentence naming what the study lacks for it. `distance` is the
 * camera's distance from the target (mm); `cutMm` how far from the septum, into the near atrium,
 * the en face views cut (the near atrium is removed up to there).
 */
export function standardView(
  id: StandardViewId,
  septum: SeptalFrame | null,
  lv: LongAxis | null,
  { distance, cutMm = 3 }: { distance: number; cutMm?: number },
): StandardView | string {
  if (id === 'la-en-face' || id === 'ra-en-face') {
    if (!septum) return 'This study has no atrial masks that meet, and no device is placed.';
    const toward = id === 'la-en-face' ? 1 : -1; // the camera's side: +1 the left atrium
    const n = septum.normal.map((x) => x * toward) as V3; // septum → camera
    const view = n.map((x) => -x) as V3;
    return {
      camera: {
        position: addScaled(septum.center, n, distance),
        target: septum.center,
        up: upAcross(view, SUPERIOR),
      },
      clipPlanes: [planeKeeping(view, addScaled(septum.center, n, cutMm))],
      from: septum.from === 'device' ? 'the device axis' : 'the atrial masks’ interface',
    };
  }
  if (!lv) return 'This study has no LV myocardium mask.';
  if (id === 'short-axis') {
    // Seen from the apex towards the base, anterior up; the apical half cut away at mid-cavity.
    const view = lv.axis.map((x) => -x) as V3;
    return {
      camera: {
        position: addScaled(lv.center, lv.axis, distance),
        target: lv.center,
        up: upAcross(view, ANTERIOR),
      },
      clipPlanes: [planeKeeping(view, lv.center)],
      from: 'the LV myocardium’s long axis',
    };
  }
  if (!septum) return 'This study has no atrial masks that meet, and no device is placed.';
  // Four-chamber: the plane holding the long axis and the septum's centre, seen from anterior,
  // apex up (the echocardiographer's apical view), the anterior half cut away.
  let n = normalizeOrZero(cross(lv.axis, sub(septum.center, lv.center)));
  if (dot(n, ANTERIOR) < 0) n = n.map((x) => -x) as V3; // n: towards anterior, the camera's side
  const view = n.map((x) => -x) as V3;
  const mid = addScaled(lv.center, sub(septum.center, lv.center), 0.5);
  return {
    camera: {
      position: addScaled(mid, n, distance),
      target: mid,
      up: upAcross(view, lv.axis),
    },
    clipPlanes: [planeKeeping(view, mid)],
    from: 'the LV long axis and the septum',
  };
}
