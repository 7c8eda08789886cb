/**
 * The defect and its rims measured at one phase, from the study itself: the septal plane from
 * the atrial masks' interface (anatomyAxes.ts), then, in that plane,
 *
 * - the septum: the points with the left-atrial mask SIDE_PROBE_MM on one side and the
 *   right-atrial mask on the other (where the atria face each other across one wall);
 * - the defect: the blood-bright part of it — the MR intensity in the mid-plane above the
 *   midpoint between the atria's blood (sampled beside the septum) and the septum's tissue;
 *   the largest connected region, its outline traced along 360 rays from its centroid with each
 *   edge found to 0.01 mm by bisection on the trilinear image;
 * - diameters: the outline's largest and smallest caliper width (Feret), the area its polygon's;
 * - rims: from the edge, along the rim's direction (rims.ts), to where the septum ends.
 *
 * Pure: the MR grid's packed RGBA8 texels and its grid in, millimetres out. Deterministic, so
 * every peer that holds the study measures the same numbers.
 */
import { addScaled, dot, sub, type V3 } from '../math/vec3.ts';
import type { Grid } from '../study/schema.ts';
import { TEXEL } from '../schema/channels.ts';
import { invertAffine } from '../math/mat4.ts';
import { septalPlane, type Plane } from '../render/anatomyAxes.ts';
import { RIM_IDS, type RimId } from '../schema/rims.ts';
import {
  directionAt,
  marchOut,
  septalAxes,
  SIDE_PROBE_MM,
  type SeptalAxes,
} from './septalFrame.ts';

/** Rays the outline is traced along. */
const RAYS = 360;
/** A blood-bright region narrower than this is noise, not a defect (mm). */
const MIN_DEFECT_MM = 1.5;
/** Rays either side a defect's edge is averaged over. */
const SMOOTH_RAYS = 3;
/** How far from the septum's centre the defect is searched for, mm. */
const SEARCH_MM = 45;

export interface DefectMeasure extends SeptalAxes {
  /** The defect's centroid, in the septal plane (world mm). */
  center: V3;
  maxDiameterMm: number;
  minDiameterMm: number;
  /** Direction of the largest diameter, as an angle from superior towards anterior (rad). */
  maxAngle: number;
  areaMm2: number;
  /** The outline in the plane's (superior, anterior) coordinates about the centre, mm. */
  outline: [number, number][];
  /** The septum's extent along the same rays, from the centre (mm): its edge all round. */
  septumOutline: [number, number][];
  /** The septum's length through the defect's centre, supero-inferior, mm. */
  septalLengthMm: number;
  /** The intensity that separates blood from the septum's tissue (0–255). */
  thresholdU8: number;
  /** Blood-bright regions of the septum other than the one measured (fenestrations). */
  otherHoles: number;
}

export type DefectResult =
  ({ ok: true } & DefectMeasure) | { ok: false; reason: string; plane: Plane | null };

/** A trilinear sampler of one texel component, in world mm (0 outside the grid). */
export function texelSampler(texels: Uint8Array, grid: Grid, component: number) {
  const [nx, ny, nz] = grid.dims;
  const w = invertAffine(grid.voxelToWorld);
  return (p: V3): number => {
    const x = w[0]! * p[0] + w[1]! * p[1] + w[2]! * p[2] + w[3]!;
    const y = w[4]! * p[0] + w[5]! * p[1] + w[6]! * p[2] + w[7]!;
    const z = w[8]! * p[0] + w[9]! * p[1] + w[10]! * p[2] + w[11]!;
    if (!(x >= 0 && y >= 0 && z >= 0 && x <= nx - 1 && y <= ny - 1 && z <= nz - 1)) return 0;
    const i = Math.min(nx - 2, Math.floor(x)),
      j = Math.min(ny - 2, Math.floor(y)),
      k = Math.min(nz - 2, Math.floor(z));
    const fx = x - i,
      fy = y - j,
      fz = z - k;
    const v = (a: number, b: number, c: number) => texels[4 * (a + nx * (b + ny * c)) + component]!;
    const c00 = v(i, j, k) * (1 - fx) + v(i + 1, j, k) * fx;
    const c10 = v(i, j + 1, k) * (1 - fx) + v(i + 1, j + 1, k) * fx;
    const c01 = v(i, j, k + 1) * (1 - fx) + v(i + 1, j, k + 1) * fx;
    const c11 = v(i, j + 1, k + 1) * (1 - fx) + v(i + 1, j + 1, k + 1) * fx;
    return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz;
  };
}

/** Largest and smallest caliper width of a closed outline, and the largest's direction. */
export function feret(pts: readonly [number, number][]): {
  max: number;
  min: number;
  maxAngle: number;
} {
  let max = 0,
    maxAngle = 0;
  for (let a = 0; a < pts.length; a++)
    for (let b = a + 1; b < pts.length; b++) {
      const d = Math.hypot(pts[a]![0] - pts[b]![0], pts[a]![1] - pts[b]![1]);
      if (d > max) {
        max = d;
        maxAngle = Math.atan2(pts[a]![1] - pts[b]![1], pts[a]![0] - pts[b]![0]);
      }
    }
  let min = Infinity;
  for (let k = 0; k < 360; k++) {
    const c = Math.cos((k * Math.PI) / 360),
      s = Math.sin((k * Math.PI) / 360);
    let lo = Infinity,
      hi = -Infinity;
    for (const p of pts) {
      const v = p[0] * c + p[1] * s;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
    min = Math.min(min, hi - lo);
  }
  if (maxAngle < 0) maxAngle += Math.PI;
  return { max, min, maxAngle: maxAngle % Math.PI };
}

function polygon(pts: readonly [number, number][]): { area: number; cx: number; cy: number } {
  let a2 = 0,
    cx = 0,
    cy = 0;
  for (let i = 0; i < pts.length; i++) {
    const [x0, y0] = pts[i]!,
      [x1, y1] = pts[(i + 1) % pts.length]!;
    const c = x0 * y1 - x1 * y0;
    a2 += c;
    cx += (x0 + x1) * c;
    cy += (y0 + y1) * c;
  }
  return { area: Math.abs(a2) / 2, cx: cx / (3 * a2), cy: cy / (3 * a2) };
}

/**
 * The fitted plane moved along its normal onto the wall's middle: at points every 2 mm where
 * the atria face each other, the midpoint of the two masks' ½-crossings along the normal; their
 * median. (The fit's points are midpoints of voxel pairs, up to half a voxel off.)
 */
function midWall(plane: Plane, axes: SeptalAxes, la: (p: V3) => number, ra: (p: V3) => number): V3 {
  const n = axes.normal;
  const offsets: number[] = [];
  for (let i = -30; i <= 30; i += 2)
    for (let j = -30; j <= 30; j += 2) {
      const p = addScaled(addScaled(plane.center, axes.superior, i), axes.anterior, j);
      if (la(addScaled(p, n, 6)) < 128 || ra(addScaled(p, n, -6)) < 128) continue;
      const sLa = marchOut((q) => la(q) >= 128, p, n.map((x) => -x) as V3, -6, 6, 0.25);
      const sRa = marchOut((q) => ra(q) >= 128, p, n, -6, 6, 0.25);
      if (sLa === null || sRa === null) continue;
      offsets.push((sRa - sLa) / 2);
    }
  if (offsets.length < 10) return plane.center;
  offsets.sort((a, b) => a - b);
  return addScaled(plane.center, n, offsets[offsets.length >> 1]!);
}

/** Rim directions as angles in the septal axes of the phase they were given at. */
export type RimAngles = Partial<Record<RimId, number>>;

/** The septum's tests at one phase: blood-bright, and where the atria face each other. */
function probes(texels: Uint8Array, grid: Grid, n: V3, thresholdU8: number) {
  const mr = texelSampler(texels, grid, TEXEL.mr);
  const la = texelSampler(texels, grid, TEXEL.laa);
  const ra = texelSampler(texels, grid, TEXEL.rav);
  const sides = (p: V3) =>
    la(addScaled(p, n, SIDE_PROBE_MM)) >= 128 && ra(addScaled(p, n, -SIDE_PROBE_MM)) >= 128;
  const isBlood = (p: V3) => mr(p) >= thresholdU8;
  return { mr, la, ra, sides, isBlood, isSeptum: (p: V3) => sides(p) && !isBlood(p) };
}

/** The septum's end along θ from the defect's centre, past its edge (mm from the centre). */
function edgeAndEnd(
  t: ReturnType<typeof probes>,
  m: Pick<DefectMeasure, 'center' | 'superior' | 'anterior'>,
  th: number,
): { edge: number; end: number | null } {
  const d = directionAt(m, th);
  const edge = marchOut(t.isBlood, m.center, d, 0, SEARCH_MM) ?? 0;
  return { edge, end: marchOut(t.isSeptum, m.center, d, edge + 0.05, edge + 60) };
}

/** Each rim at one phase: its length (null where the septum does not end within reach) and
 * the defect's edge along its direction, both mm (the edge from the defect's centre). */
export function measureRims(
  texels: Uint8Array,
  grid: Grid,
  m: DefectMeasure,
  angles: RimAngles,
): { rimsMm: Record<RimId, number | null>; edgesMm: Record<RimId, number | null> } {
  const t = probes(texels, grid, m.normal, m.thresholdU8);
  const rimsMm = {} as Record<RimId, number | null>,
    edgesMm = {} as Record<RimId, number | null>;
  for (const id of RIM_IDS) {
    const th = angles[id];
    const r = th === undefined ? null : edgeAndEnd(t, m, th);
    edgesMm[id] = r ? r.edge : null;
    rimsMm[id] = r && r.end !== null ? r.end - r.edge : null;
  }
  return { rimsMm, edgesMm };
}

/** The defect's shape at one phase (rims come from measureRims, once their directions are known). */
export function measureDefect(
  texels: Uint8Array,
  grid: Grid,
  plane: Plane | null = septalPlane(texels, grid),
): DefectResult {
  if (!plane) return { ok: false, reason: 'the atrial masks never meet', plane };
  const axes = septalAxes(plane.normal);
  const n = axes.normal;
  const { mr, la, ra, sides } = probes(texels, grid, n, 0);
  const origin = midWall(plane, axes, la, ra);
  // The plane's neighbourhood on a 1 mm lattice: which points are septum, their intensities.
  const R = SEARCH_MM,
    W = 2 * R + 1;
  const lattice = (i: number, j: number) =>
    addScaled(addScaled(origin, axes.superior, i - R), axes.anterior, j - R);
  const inSeptum = new Uint8Array(W * W);
  const mid: number[] = [],
    blood: number[] = [];
  for (let j = 0; j < W; j++)
    for (let i = 0; i < W; i++) {
      const p = lattice(i, j);
      if (!sides(p)) continue;
      inSeptum[i + W * j] = 1;
      mid.push(mr(p));
      blood.push(mr(addScaled(p, n, SIDE_PROBE_MM + 1)), mr(addScaled(p, n, -SIDE_PROBE_MM - 1)));
    }
  if (mid.length < 50) return { ok: false, reason: 'the atria face each other too little', plane };
  const median = (v: number[]) => [...v].sort((a, b) => a - b)[v.length >> 1]!;
  const tissue = [...mid].sort((a, b) => a - b)[Math.floor(mid.length * 0.2)]!;
  const thresholdU8 = (median(blood) + tissue) / 2;
  if (median(blood) - tissue < 20)
    return { ok: false, reason: 'the septum does not stand out from the blood', plane };
  const isBlood = (p: V3) => mr(p) >= thresholdU8;
  // Blood-bright septum points, in connected regions (4-neighbour flood fill).
  const region = new Int32Array(W * W).fill(-1);
  const sizes: number[] = [],
    sums: [number, number][] = [];
  for (let s = 0; s < W * W; s++) {
    if (!inSeptum[s] || region[s] !== -1 || !isBlood(lattice(s % W, Math.floor(s / W)))) continue;
    const id = sizes.length;
    sizes.push(0);
    sums.push([0, 0]);
    const stack = [s];
    region[s] = id;
    while (stack.length) {
      const q = stack.pop()!;
      const qi = q % W,
        qj = Math.floor(q / W);
      sizes[id]!++;
      sums[id]![0] += qi - R;
      sums[id]![1] += qj - R;
      for (const [di, dj] of [
        [1, 0],
        [-1, 0],
        [0, 1],
        [0, -1],
      ] as const) {
        const a = qi + di,
          b = qj + dj;
        if (a < 0 || b < 0 || a >= W || b >= W) continue;
        const t = a + W * b;
        if (!inSeptum[t] || region[t] !== -1 || !isBlood(lattice(a, b))) continue;
        region[t] = id;
        stack.push(t);
      }
    }
  }
  const holes = sizes.map((size, id) => ({ size, id })).filter((h) => h.size >= 3);
  if (!holes.length) return { ok: false, reason: 'no defect: the septum is intact', plane };
  const big = holes.reduce((a, b) => (b.size > a.size ? b : a));
  let cu = sums[big.id]![0] / big.size,
    cv = sums[big.id]![1] / big.size;
  let center = addScaled(addScaled(origin, axes.superior, cu), axes.anterior, cv);
  let outline: [number, number][] = [];
  // Trace, re-centre on the outline's centroid, trace again.
  for (let pass = 0; pass < 3; pass++) {
    const radii: number[] = [];
    for (let r = 0; r < RAYS; r++)
      radii.push(
        marchOut(
          isBlood,
          center,
          directionAt(axes, (2 * Math.PI * r) / RAYS),
          0,
          SEARCH_MM,
          0.25,
        ) ?? 0,
      );
    // The image's noise makes each edge a little rough, and a caliper takes the extremes: the
    // radii are averaged over SMOOTH_RAYS neighbouring rays (±3°) first.
    outline = radii.map((_, r) => {
      let sum = 0;
      for (let d = -SMOOTH_RAYS; d <= SMOOTH_RAYS; d++) sum += radii[(r + d + RAYS) % RAYS]!;
      const e = sum / (2 * SMOOTH_RAYS + 1),
        th = (2 * Math.PI * r) / RAYS;
      return [e * Math.cos(th), e * Math.sin(th)];
    });
    const g = polygon(outline);
    if (!Number.isFinite(g.cx)) break;
    cu = g.cx;
    cv = g.cy;
    center = addScaled(addScaled(center, axes.superior, cu), axes.anterior, cv);
  }
  outline = outline.map(([u, v]) => [u - cu, v - cv]);
  const f = feret(outline);
  if (!(f.max >= MIN_DEFECT_MM))
    return { ok: false, reason: 'no defect: the septum is intact', plane };
  const t = probes(texels, grid, n, thresholdU8);
  const frame = { center, superior: axes.superior, anterior: axes.anterior };
  const septumOutline: [number, number][] = [];
  for (let r = 0; r < 120; r++) {
    const th = (2 * Math.PI * r) / 120;
    const e = edgeAndEnd(t, frame, th);
    const d = e.end ?? e.edge;
    septumOutline.push([d * Math.cos(th), d * Math.sin(th)]);
  }
  const up = edgeAndEnd(t, frame, 0).end,
    down = edgeAndEnd(t, frame, Math.PI).end;
  return {
    ok: true,
    ...axes,
    center,
    maxDiameterMm: f.max,
    minDiameterMm: f.min,
    maxAngle: f.maxAngle,
    areaMm2: polygon(outline).area,
    outline,
    septumOutline,
    septalLengthMm: (up ?? 0) + (down ?? 0),
    thresholdU8,
    otherHoles: holes.length - 1,
  };
}

/** Each rim's angle from landmarks at the phase they were placed, in that phase's measure. */
export function rimAnglesFrom(
  landmarks: Partial<Record<RimId, readonly number[]>>,
  at: Pick<DefectMeasure, 'center' | 'superior' | 'anterior'>,
): RimAngles {
  const out: RimAngles = {};
  for (const id of RIM_IDS) {
    const L = landmarks[id];
    if (!L) continue;
    const d = sub([L[0]!, L[1]!, L[2]!], at.center);
    out[id] = Math.atan2(dot(d, at.anterior), dot(d, at.superior));
  }
  return out;
}
