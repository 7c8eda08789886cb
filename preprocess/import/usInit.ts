/**
 * A starting alignment for an ultrasound stored in its own frame (issue 34): an echo system
 * writes its volume in the probe's coordinates, which need not overlap the MR's at all, and
 * a registration started from the identity either finds no overlap or settles on a wrong one.
 *
 * Candidates, each scored by the same kind of metric the registration uses (mutual
 * information of the ultrasound's voxels against the MR at their mapped points, on a coarse
 * sample), computed here in a few milliseconds each:
 *   - the given start (the identity: files already in one frame, as the scanner wrote them);
 *   - the centres aligned — the ultrasound's intensity centroid (the cone's tissue) onto the
 *     MR's bright centroid (the blood pool of a cine) — under each rotation of a coarse search:
 *     about each of the ultrasound's axes in 45° steps (the probe's axis is one of them).
 * The best few, with the identity kept among them when it overlaps, are refined by elastix in
 * register.ts; the one whose result scores best is kept, and a result that is implausible
 * (its metric no better than where it started, or the ultrasound's centre outside the MR) is
 * refused there with what to do.
 */
import {
  identity,
  invertAffine,
  multiply,
  rigid,
  transformPoint,
} from '../../app/shared/math/mat4.ts';
import type { Volume } from './volume.ts';

const BINS = 32;
const MAX_SAMPLES = 20_000;
/** Of the samples, at least this share must land inside the MR for a score. */
export const MIN_SCORED_OVERLAP = 0.5;

type V3 = [number, number, number];

/** The intensity-weighted centroid of a volume's voxels at or above `floor`, in world mm. */
export function centroid(v: Volume, floor = 0): V3 | null {
  const [X, Y, Z] = v.dims;
  let w = 0,
    sx = 0,
    sy = 0,
    sz = 0;
  for (let z = 0, i = 0; z < Z; z++)
    for (let y = 0; y < Y; y++)
      for (let x = 0; x < X; x++, i++) {
        const val = v.data[i]!;
        if (!(val > floor)) continue;
        w += val;
        sx += val * x;
        sy += val * y;
        sz += val * z;
      }
  return w > 0 ? transformPoint(v.voxelToWorld, [sx / w, sy / w, sz / w]) : null;
}

/** The value below which `share` of a volume's voxels lie (a coarse histogram of 256 bins). */
function percentile(v: Volume, share: number): number {
  let lo = Infinity,
    hi = -Infinity;
  for (const x of v.data) {
    if (x < lo) lo = x;
    if (x > hi) hi = x;
  }
  if (!(hi > lo)) return lo;
  const h = new Uint32Array(256);
  for (const x of v.data) h[Math.min(255, Math.floor(((x - lo) / (hi - lo)) * 256))]!++;
  const want = share * v.data.length;
  let n = 0;
  for (let b = 0; b < 256; b++) if ((n += h[b]!) >= want) return lo + ((b + 1) / 256) * (hi - lo);
  return hi;
}

/** The ultrasound's sampled voxels (index, intensity), at most MAX_SAMPLES, on a regular stride. */
function samples(us: Volume): { p: V3[]; val: Float32Array; lo: number; hi: number } {
  const [X, Y, Z] = us.dims;
  const stride = Math.max(1, Math.ceil(Math.cbrt((X * Y * Z) / MAX_SAMPLES)));
  const p: V3[] = [];
  const vals: number[] = [];
  let lo = Infinity,
    hi = -Infinity;
  for (let z = 0; z < Z; z += stride)
    for (let y = 0; y < Y; y += stride)
      for (let x = 0; x < X; x += stride) {
        const val = us.data[(z * Y + y) * X + x]!;
        p.push([x, y, z]);
        vals.push(val);
        if (val < lo) lo = val;
        if (val > hi) hi = val;
      }
  return { p, val: Float32Array.from(vals), lo, hi };
}

/**
 * The mutual information (nats) of the ultrasound's samples against the MR at the points
 * `usToMr` maps them to (nearest voxel), and the share of samples that landed inside the MR.
 */
export function alignmentScore(
  us: Volume,
  mr: Volume,
  usToMr: readonly number[],
  s = samples(us),
): { mi: number; overlap: number } {
  const toMr = multiply(invertAffine(mr.voxelToWorld), multiply(usToMr, us.voxelToWorld));
  const [X, Y, Z] = mr.dims;
  let mlo = Infinity,
    mhi = -Infinity;
  for (const x of mr.data) {
    if (x < mlo) mlo = x;
    if (x > mhi) mhi = x;
  }
  const joint = new Float64Array(BINS * BINS);
  let n = 0;
  const bin = (x: number, lo: number, hi: number) =>
    hi > lo ? Math.min(BINS - 1, Math.floor(((x - lo) / (hi - lo)) * BINS)) : 0;
  for (let i = 0; i < s.p.length; i++) {
    const q = transformPoint(toMr, s.p[i]!);
    const x = Math.round(q[0]),
      y = Math.round(q[1]),
      z = Math.round(q[2]);
    if (x < 0 || y < 0 || z < 0 || x >= X || y >= Y || z >= Z) continue;
    const m = mr.data[(z * Y + y) * X + x]!;
    joint[bin(s.val[i]!, s.lo, s.hi) * BINS + bin(m, mlo, mhi)]!++;
    n++;
  }
  const overlap = s.p.length ? n / s.p.length : 0;
  if (!n) return { mi: 0, overlap };
  const pu = new Float64Array(BINS),
    pm = new Float64Array(BINS);
  for (let a = 0; a < BINS; a++)
    for (let b = 0; b < BINS; b++) {
      const j = joint[a * BINS + b]! / n;
      pu[a]! += j;
      pm[b]! += j;
    }
  let mi = 0;
  for (let a = 0; a < BINS; a++)
    for (let b = 0; b < BINS; b++) {
      const j = joint[a * BINS + b]! / n;
      if (j > 0) mi += j * Math.log(j / (pu[a]! * pm[b]!));
    }
  return { mi, overlap };
}

export interface StartCandidate {
  usToMr: number[];
  mi: number;
  overlap: number;
  /** How it was made, for messages and the bench. */
  label: string;
}

/** The rotations of the coarse search: about each ultrasound axis, in 45° steps. */
function searchRotations(): { r: number[]; label: string }[] {
  const out = [{ r: identity(), label: 'centres aligned' }];
  const steps = [45, 90, 135, 180, -135, -90, -45];
  for (const [axis, name] of [
    [0, 'x'],
    [1, 'y'],
    [2, 'z'],
  ] as const)
    for (const d of steps) {
      if (d === 180 && axis !== 0) continue; // 180° about y or z = 180° about x composed: near enough
      const a = (d * Math.PI) / 180;
      out.push({
        r: rigid(axis === 0 ? a : 0, axis === 1 ? a : 0, axis === 2 ? a : 0, [0, 0, 0]),
        label: `centres aligned, ${d}° about the ultrasound's ${name} axis`,
      });
    }
  return out;
}

/**
 * Starting alignments of the prepared ultrasound `us` onto the MR phase `mr`, best first: the
 * given start (when it overlaps at all) and the centres-aligned search, each with its score.
 */
export function startingAlignments(
  us: Volume,
  mr: Volume,
  given: readonly number[] = identity(),
): StartCandidate[] {
  const s = samples(us);
  const out: StartCandidate[] = [];
  const g = alignmentScore(us, mr, given, s);
  if (g.overlap > 0) out.push({ usToMr: [...given], ...g, label: 'the given start' });
  const cu = centroid(us, 0);
  const cm = centroid(mr, percentile(mr, 0.75));
  if (cu && cm) {
    // The rotation is about the ultrasound's own axes (the frame its voxels are written in).
    const axes = us.voxelToWorld;
    const frame = [
      axes[0]!,
      axes[1]!,
      axes[2]!,
      0,
      axes[4]!,
      axes[5]!,
      axes[6]!,
      0,
      axes[8]!,
      axes[9]!,
      axes[10]!,
      0,
      0,
      0,
      0,
      1,
    ];
    // Columns normalised: the voxel axes as unit directions.
    for (let c = 0; c < 3; c++) {
      const n = Math.hypot(frame[c]!, frame[4 + c]!, frame[8 + c]!) || 1;
      for (let r = 0; r < 3; r++) frame[4 * r + c]! /= n;
    }
    const toCentre = (p: V3, sign: number) => [
      1,
      0,
      0,
      sign * p[0],
      0,
      1,
      0,
      sign * p[1],
      0,
      0,
      1,
      sign * p[2],
      0,
      0,
      0,
      1,
    ];
    for (const { r, label } of searchRotations()) {
      // us world → about its centroid, in its own axes, rotated, → the MR's centroid.
      const rot = multiply(frame, multiply(r, invertAffine(frame)));
      const m = multiply(toCentre(cm, 1), multiply(rot, toCentre(cu, -1)));
      const sc = alignmentScore(us, mr, m, s);
      if (sc.overlap >= MIN_SCORED_OVERLAP) out.push({ usToMr: m, ...sc, label });
    }
  }
  return out.sort((a, b) => b.mi - a.mi);
}

/**
 * A starting alignment as a user gives one (`--us-init <file>`): the ultrasound → MR matrix,
 * 4×4 row-major, as 16 numbers (a JSON array, or separated by blanks or commas). Rigid only —
 * both volumes are in mm: the rotation's columns orthonormal and right-handed within 1e-3,
 * the last row 0 0 0 1. Throws with what is wrong.
 */
export function parseUsInit(text: string): number[] {
  const t = text.trim();
  let v: unknown;
  try {
    v = t.startsWith('[') ? JSON.parse(t) : t.split(/[\s,]+/).map(Number);
  } catch {
    throw new Error('not a JSON array of 16 numbers');
  }
  const m = (Array.isArray(v) ? v.flat() : []) as unknown[];
  if (m.length !== 16 || !m.every((x) => typeof x === 'number' && Number.isFinite(x)))
    throw new Error(`16 finite numbers are needed (the 4×4 matrix, row-major); found ${m.length}`);
  const a = m as number[];
  if (a[12] !== 0 || a[13] !== 0 || a[14] !== 0 || a[15] !== 1)
    throw new Error('the last row must be 0 0 0 1');
  const col = (c: number) => [a[c]!, a[4 + c]!, a[8 + c]!];
  const dot = (x: number[], y: number[]) => x[0]! * y[0]! + x[1]! * y[1]! + x[2]! * y[2]!;
  for (let i = 0; i < 3; i++)
    for (let j = 0; j < 3; j++)
      if (Math.abs(dot(col(i), col(j)) - (i === j ? 1 : 0)) > 1e-3)
        throw new Error('the rotation is not orthonormal: a rigid transform (mm to mm) is needed');
  const [x, y, z] = [col(0), col(1), col(2)];
  const det =
    x[0]! * (y[1]! * z[2]! - y[2]! * z[1]!) -
    y[0]! * (x[1]! * z[2]! - x[2]! * z[1]!) +
    z[0]! * (x[1]! * y[2]! - x[2]! * y[1]!);
  if (det < 0) throw new Error('the matrix mirrors (determinant −1): a rotation is needed');
  return a;
}
