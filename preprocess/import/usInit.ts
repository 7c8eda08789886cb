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
 *     MR's bright centroid (the blood pool of a cine) — under each rotation of a coarse search
 *     (about each of the ultrasound's axes in 45° steps: the probe's axis is one of them), and
 *     shifted from there over a grid of ±64 mm in 16 mm steps: the cone covers part of the
 *     heart, so the two centres can be centimetres apart (on the default phantom 55–85 mm), and
 *     the metric's basin is some 10–20 mm wide;
 *   - the best 16 of those (one per basin) refined by a local pattern search on the fine score
 *     (shifts of 8, 4, 2 mm, turns of 10° and 5° about the cone's centre).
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

/**
 * The metric of the search: the mutual information (nats) of the ultrasound's voxels, sampled
 * on a regular stride (at most `maxSamples`), against the MR at the points a transform maps
 * them to (nearest voxel), and the share of samples that landed inside the MR. The samples,
 * the MR's range and the bins are set up once; a score is then one pass over the samples with
 * no allocation (the search scores some ten thousand poses).
 */
export function alignmentScorer(us: Volume, mr: Volume, maxSamples = MAX_SAMPLES, bins = BINS) {
  const [X, Y, Z] = us.dims;
  const stride = Math.max(1, Math.ceil(Math.cbrt((X * Y * Z) / maxSamples)));
  const idx: number[] = [];
  const vals: number[] = [];
  let lo = Infinity,
    hi = -Infinity;
  for (let z = 0; z < Z; z += stride)
    for (let y = 0; y < Y; y += stride)
      for (let x = 0; x < X; x += stride) {
        const val = us.data[(z * Y + y) * X + x]!;
        idx.push(x, y, z);
        vals.push(val);
        if (val < lo) lo = val;
        if (val > hi) hi = val;
      }
  const n = vals.length;
  const p = Float32Array.from(idx);
  const bin = (x: number, a: number, b: number) =>
    b > a ? Math.min(bins - 1, Math.floor(((x - a) / (b - a)) * bins)) : 0;
  const usBin = Uint8Array.from(vals, (v) => bin(v, lo, hi));
  let mlo = Infinity,
    mhi = -Infinity;
  for (const x of mr.data) {
    if (x < mlo) mlo = x;
    if (x > mhi) mhi = x;
  }
  const mrBin = Uint8Array.from(mr.data, (v) => bin(v, mlo, mhi));
  const [MX, MY, MZ] = mr.dims;
  const toMrVoxel = invertAffine(mr.voxelToWorld);
  const joint = new Float64Array(bins * bins);
  const pu = new Float64Array(bins),
    pm = new Float64Array(bins);
  return (usToMr: readonly number[]): { mi: number; overlap: number } => {
    const t = multiply(toMrVoxel, multiply(usToMr, us.voxelToWorld));
    joint.fill(0);
    let hits = 0;
    for (let i = 0; i < n; i++) {
      const x = p[3 * i]!,
        y = p[3 * i + 1]!,
        z = p[3 * i + 2]!;
      const qx = Math.round(t[0]! * x + t[1]! * y + t[2]! * z + t[3]!);
      const qy = Math.round(t[4]! * x + t[5]! * y + t[6]! * z + t[7]!);
      const qz = Math.round(t[8]! * x + t[9]! * y + t[10]! * z + t[11]!);
      if (qx < 0 || qy < 0 || qz < 0 || qx >= MX || qy >= MY || qz >= MZ) continue;
      joint[usBin[i]! * bins + mrBin[(qz * MY + qy) * MX + qx]!]!++;
      hits++;
    }
    const overlap = n ? hits / n : 0;
    if (!hits) return { mi: 0, overlap };
    pu.fill(0);
    pm.fill(0);
    for (let a = 0; a < bins; a++)
      for (let b = 0; b < bins; b++) {
        const j = joint[a * bins + b]!;
        pu[a]! += j;
        pm[b]! += j;
      }
    let mi = 0;
    for (let a = 0; a < bins; a++)
      for (let b = 0; b < bins; b++) {
        const j = joint[a * bins + b]!;
        if (j > 0) mi += (j / hits) * Math.log((j * hits) / (pu[a]! * pm[b]!));
      }
    return { mi, overlap };
  };
}

/**
 * What poses are ranked by: the metric times the share of the cone inside the MR. Mutual
 * information alone is computed over the overlap only, so a pose that leaves most of the cone
 * outside the MR can score above the true one (the default phantom: 0.33 with 38 % inside
 * against 0.29 with 90 %); the echo lies within the MR's field of view, so the overlap counts.
 */
export const rankOf = (s: { mi: number; overlap: number }) => s.mi * s.overlap;

/** One pose's score (a scorer made for it alone; the search keeps one). */
export const alignmentScore = (us: Volume, mr: Volume, usToMr: readonly number[]) =>
  alignmentScorer(us, mr)(usToMr);

export interface StartCandidate {
  usToMr: number[];
  mi: number;
  overlap: number;
  /** What the search ranks by (rankOf). */
  rank: number;
  /** How it was made, for messages and the bench. */
  label: string;
}

/**
 * The rotations of the coarse search, in the ultrasound's own axes: the identity and turns
 * about each of its axes in 45° steps (the probe's axis is one of them). Orientations spread
 * over all of SO(3) (72, some 25° apart) were tried on the default phantom and found nothing
 * these miss: the metric's basin there is narrower than any such grid (bench:importEdges).
 */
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

/** The coarse search's shifts about the centres' alignment: ±SHIFT_RANGE_MM in SHIFT_STEP_MM. */
const SHIFT_RANGE_MM = 64;
const SHIFT_STEP_MM = 16;
/** Samples of the coarse score (the refinement's are MAX_SAMPLES). */
const COARSE_SAMPLES = 6000;
/** Fewer bins for the coarse score: MI over few samples in many bins is biased by noise. */
const COARSE_BINS = 12;
/** Coarse poses refined by the local search. */
const REFINED = 16;
/** The local search's steps: shifts (mm) and rotations about the ultrasound's centre (°). */
const LOCAL_SHIFTS_MM = [8, 4, 2];
const LOCAL_TURNS_DEG = [10, 5];

const translation = (d: readonly number[]) => [
  1,
  0,
  0,
  d[0]!,
  0,
  1,
  0,
  d[1]!,
  0,
  0,
  1,
  d[2]!,
  0,
  0,
  0,
  1,
];

/** A rotation of `a` radians about world axis `axis` through the point c (world → world). */
const turnAbout = (axis: number, a: number, c: readonly number[]) =>
  multiply(
    translation(c),
    multiply(
      rigid(axis === 0 ? a : 0, axis === 1 ? a : 0, axis === 2 ? a : 0, [0, 0, 0]),
      translation([-c[0]!, -c[1]!, -c[2]!]),
    ),
  );

/**
 * Pattern search from `start` on the fine score: shifts along the MR's axes and turns about the
 * ultrasound's centre as mapped, each step taken while it raises the metric, then halved.
 */
function refineLocally(
  score: (m: readonly number[]) => { mi: number; overlap: number },
  start: readonly number[],
  usCentre: V3,
): { usToMr: number[]; mi: number; overlap: number } {
  let m = [...start];
  let best = score(m);
  for (const step of [
    ...LOCAL_SHIFTS_MM.map((d) => ['shift', d] as const),
    ...LOCAL_TURNS_DEG.map((d) => ['turn', d] as const),
  ]) {
    for (let improved = true, rounds = 0; improved && rounds < 12; rounds++) {
      improved = false;
      const c = transformPoint(m, usCentre);
      const tries: number[][] = [];
      for (let ax = 0; ax < 3; ax++)
        for (const sgn of [1, -1]) {
          if (step[0] === 'shift') {
            const v = [0, 0, 0];
            v[ax] = sgn * step[1];
            tries.push(translation(v));
          } else tries.push(turnAbout(ax, (sgn * step[1] * Math.PI) / 180, c));
        }
      for (const t of tries) {
        const cand = multiply(t, m);
        const sc = score(cand);
        if (sc.overlap >= MIN_SCORED_OVERLAP && rankOf(sc) > rankOf(best) + 1e-6) {
          best = sc;
          m = cand;
          improved = true;
        }
      }
    }
  }
  return { usToMr: m, ...best };
}

/**
 * Starting alignments of the prepared ultrasound `us` onto the MR phase `mr`, best first: the
 * given start (when it overlaps at all), then the search — the centres aligned under each
 * rotation, shifted over a coarse grid (the cone rarely covers the heart's whole blood pool, so
 * the centres alone can be centimetres apart), the best few refined by a local search on the
 * fine score — each with its score.
 */
export function startingAlignments(
  us: Volume,
  mr: Volume,
  given: readonly number[] = identity(),
): StartCandidate[] {
  const fine = alignmentScorer(us, mr);
  const coarse = alignmentScorer(us, mr, COARSE_SAMPLES, COARSE_BINS);
  const out: StartCandidate[] = [];
  const g = fine(given);
  if (g.overlap > 0)
    out.push({ usToMr: [...given], ...g, rank: rankOf(g), label: 'the given start' });
  const cu = centroid(us, 0);
  const cm = centroid(mr, percentile(mr, 0.75));
  if (!cu || !cm) return out;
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
  const coarseHits: (StartCandidate & { rotation: number })[] = [];
  const k = Math.round(SHIFT_RANGE_MM / SHIFT_STEP_MM);
  for (const [ri, { r, label }] of searchRotations().entries()) {
    // us world → about its centroid, in its own axes, rotated, → the MR's centroid.
    const rot = multiply(frame, multiply(r, invertAffine(frame)));
    const base = multiply(translation(cm), multiply(rot, translation([-cu[0], -cu[1], -cu[2]])));
    for (let a = -k; a <= k; a++)
      for (let b = -k; b <= k; b++)
        for (let c = -k; c <= k; c++) {
          const d = [a * SHIFT_STEP_MM, b * SHIFT_STEP_MM, c * SHIFT_STEP_MM];
          const m = multiply(translation(d), base);
          const sc = coarse(m);
          if (sc.overlap < MIN_SCORED_OVERLAP) continue;
          const moved = a || b || c ? `, moved (${d.join(', ')}) mm` : '';
          coarseHits.push({
            usToMr: m,
            ...sc,
            rank: rankOf(sc),
            label: `${label}${moved}`,
            rotation: ri,
          });
        }
  }
  coarseHits.sort((x, y) => y.rank - x.rank);
  // The best few, no two of one rotation closer than two coarse steps (one basin each),
  // refined by the local search on the fine score.
  const picked: typeof coarseHits = [];
  for (const h of coarseHits) {
    if (picked.length >= REFINED) break;
    const at = transformPoint(h.usToMr, cu);
    const near = picked.some(
      (q) =>
        q.rotation === h.rotation &&
        Math.hypot(...transformPoint(q.usToMr, cu).map((x, i) => x - at[i]!)) < 2 * SHIFT_STEP_MM,
    );
    if (!near) picked.push(h);
  }
  for (const h of picked) {
    const r = refineLocally(fine, h.usToMr, cu);
    out.push({ ...r, rank: rankOf(r), label: `${h.label}, refined` });
  }
  return out.sort((a, b) => b.rank - a.rank);
}
