/**
 * Resolution levels: a study that does not fit the GPU's memory budget (or a grid past the
 * largest 3D texture) is made resident at a coarser level instead of failing. Level L halves
 * every axis L times (rounding up). The coarser grid spans exactly the same world box, so texture
 * coordinates, crops, clip planes, slices and registration are unchanged; each coarse voxel is
 * the average of the fine voxels its footprint covers (separable area weights), so a soft mask
 * stays a soft mask and no intensity is invented.
 *
 * Pure: no DOM, WebGL or Node.
 */
import { invertAffine, multiply } from '../math/mat4.ts';
import type { Grid } from '../study/schema.ts';
import { texToVoxel } from './volumeGeometry.ts';

export type Dims3 = [number, number, number];

/** The most halvings tried before a study is refused as too large. */
export const MAX_LEVEL = 3;

/** Dims after `level` halvings (each axis rounded up, never below 1). */
export function levelDims(dims: readonly number[], level: number): Dims3 {
  const f = 2 ** level;
  return dims.map((n) => Math.max(1, Math.ceil(n / f))) as Dims3;
}

/** The grid at `level`: same world box, `levelDims` voxels. */
export function gridAtLevel(grid: Grid, level: number): Grid {
  if (level === 0) return grid;
  const dims = levelDims(grid.dims, level);
  // texToWorld must not change: V' · T(dims') = V · T(dims).
  const v = multiply(
    multiply(grid.voxelToWorld, texToVoxel(grid.dims)),
    invertAffine(texToVoxel(dims)),
  );
  const spacing = [0, 1, 2].map((c) => Math.hypot(v[c]!, v[4 + c]!, v[8 + c]!)) as Dims3;
  return { dims, spacing, voxelToWorld: v };
}

/** Area weights of fine cells [i, i + 1) over coarse cells [u·s, (u + 1)·s), s = n / m. */
function axisWeights(
  n: number,
  m: number,
): { from: Int32Array; w: Float32Array; count: Int32Array } {
  const s = n / m;
  const from = new Int32Array(m);
  const count = new Int32Array(m);
  const ws: number[] = [];
  for (let u = 0; u < m; u++) {
    const a = u * s,
      b = (u + 1) * s;
    const i0 = Math.floor(a),
      i1 = Math.min(n, Math.ceil(b));
    from[u] = i0;
    count[u] = i1 - i0;
    for (let i = i0; i < i1; i++) ws.push((Math.min(b, i + 1) - Math.max(a, i)) / s);
  }
  return { from, w: Float32Array.from(ws), count };
}

/** Resample one axis of a float volume (x fastest) from n to m cells. */
function resampleAxis(src: Float32Array, dims: Dims3, axis: 0 | 1 | 2, m: number): Float32Array {
  const n = dims[axis];
  const out = dims.slice() as Dims3;
  out[axis] = m;
  const dst = new Float32Array(out[0] * out[1] * out[2]);
  const { from, w, count } = axisWeights(n, m);
  const stride = axis === 0 ? 1 : axis === 1 ? dims[0] : dims[0] * dims[1];
  const outStride = axis === 0 ? 1 : axis === 1 ? out[0] : out[0] * out[1];
  // Every line along `axis`: its start in src and dst.
  const lines: [number, number][] = [];
  for (let k = 0; k < (axis === 2 ? 1 : dims[2]); k++)
    for (let j = 0; j < (axis === 1 ? 1 : dims[1]); j++)
      for (let i = 0; i < (axis === 0 ? 1 : dims[0]); i++) {
        const s0 =
          axis === 0
            ? (k * dims[1] + j) * dims[0]
            : axis === 1
              ? k * dims[0] * dims[1] + i
              : j * dims[0] + i;
        const d0 =
          axis === 0
            ? (k * out[1] + j) * out[0]
            : axis === 1
              ? k * out[0] * out[1] + i
              : j * out[0] + i;
        lines.push([s0, d0]);
      }
  for (const [s0, d0] of lines) {
    let wi = 0;
    for (let u = 0; u < m; u++) {
      let acc = 0;
      for (let c = 0; c < count[u]!; c++) acc += w[wi++]! * src[s0 + (from[u]! + c) * stride]!;
      dst[d0 + u * outStride] = acc;
    }
  }
  return dst;
}

/** One channel's uint8 voxels at `level` (area-averaged, rounded). */
export function downsample(data: Uint8Array, dims: readonly number[], level: number): Uint8Array {
  if (level === 0) return data;
  const target = levelDims(dims, level);
  let cur: Float32Array = Float32Array.from(data);
  const d = [...dims] as Dims3;
  for (const axis of [0, 1, 2] as const) {
    cur = resampleAxis(cur, d, axis, target[axis]);
    d[axis] = target[axis];
  }
  const out = new Uint8Array(cur.length);
  for (let i = 0; i < cur.length; i++) out[i] = Math.round(cur[i]!);
  return out;
}

export interface LevelChoice {
  level: number;
  /** GPU bytes of every phase of both grids at that level. */
  bytes: number;
  /** Bytes at full resolution, for the message. */
  fullBytes: number;
}

/**
 * The finest level whose textures fit `budgetBytes` and whose every axis fits `max3d`; a
 * RangeError saying why when even MAX_LEVEL does not.
 */
export function chooseLevel(
  grids: { dims: readonly number[]; phases: number; bytesPerVoxel: number }[],
  budgetBytes: number,
  max3d: number,
): LevelChoice {
  const bytesAt = (level: number) =>
    grids.reduce(
      (n, g) =>
        n + levelDims(g.dims, level).reduce((a, b) => a * b, 1) * g.phases * g.bytesPerVoxel,
      0,
    );
  const fits = (level: number) =>
    bytesAt(level) <= budgetBytes &&
    grids.every((g) => levelDims(g.dims, level).every((n) => n <= max3d));
  for (let level = 0; level <= MAX_LEVEL; level++)
    if (fits(level)) return { level, bytes: bytesAt(level), fullBytes: bytesAt(0) };
  const mb = (b: number) => `${Math.round(b / 2 ** 20)} MB`;
  throw new RangeError(
    `the study needs ${mb(bytesAt(0))} of textures (${mb(bytesAt(MAX_LEVEL))} at 1/${2 ** MAX_LEVEL} resolution), more than the ${mb(budgetBytes)} GPU budget or the ${max3d}-texel 3D texture limit`,
  );
}
