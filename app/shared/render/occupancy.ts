/**
 * Empty-space skipping: a coarse grid of blocks over the MR texture space, each holding the value
 * range of every channel that can reach it (over all phases, so playback never re-uploads it).
 * When a lookup table changes, a block is occupied if any visible channel's LUT has non-zero
 * opacity anywhere in that block's range. Conservative by construction: skipping never changes
 * the image. What the shader gets from the grid: the box around the occupied blocks (rays march
 * only inside it, `occupiedBox`) and each block's distance to the nearest occupied one (a ray
 * leaps out of the cube of empty blocks around it, `skipDistances`).
 */
import type { Mat4 } from '../math/mat4.ts';
import type { ChannelSettings } from './volumeParams.ts';
import {
  FULL_MR_GRID,
  LUT_ROW,
  MR_GRID_CHANNELS,
  TEXEL,
  type ChannelId,
  type MrGridLayout,
} from '../schema/channels.ts';

export const BLOCK_SIZE = 8;
export type Dims = readonly [number, number, number];

export function blockDims(dims: Dims, block = BLOCK_SIZE): [number, number, number] {
  return [Math.ceil(dims[0] / block), Math.ceil(dims[1] / block), Math.ceil(dims[2] / block)];
}

/** Empty ranges (min 255, max 0) for `channels` value ranges per block. */
export function emptyRanges(blocks: Dims, channels: number): Uint8Array {
  const r = new Uint8Array(blocks[0] * blocks[1] * blocks[2] * channels * 2);
  for (let i = 0; i < r.length; i += 2) r[i] = 255;
  return r;
}

/**
 * Fold one phase of interleaved MR-grid texels (in `layout`) into per-block ranges, four per
 * block at the channels' table components (a channel the layout lacks stays empty). Each block
 * covers its voxels plus a one-voxel border, the footprint of trilinear samples inside it.
 */
export function foldMrGridRanges(
  ranges: Uint8Array,
  texels: Uint8Array,
  dims: Dims,
  layout: MrGridLayout = FULL_MR_GRID,
  block = BLOCK_SIZE,
): void {
  const stride = layout.components;
  const comps = MR_GRID_CHANNELS.filter((id) => layout.texel[id] !== undefined).map(
    (id) => [layout.texel[id]!, 2 * TEXEL[id]] as const,
  );
  const [nx, ny, nz] = dims;
  const [bx, by, bz] = blockDims(dims, block);
  const nc = comps.length;
  const from = Int32Array.from(comps, (c) => c[0]);
  const slots = Int32Array.from(comps, (c) => c[1]);
  const lo = new Uint8Array(nc),
    hi = new Uint8Array(nc);
  // Block by block over its voxels and the one-voxel border: voxel v is in block b when
  // b·B − 1 ≤ v ≤ (b + 1)·B (clamped), the same footprint as trilinear samples inside b.
  for (let kb = 0; kb < bz; kb++) {
    const k0 = Math.max(0, kb * block - 1),
      k1 = Math.min(nz - 1, (kb + 1) * block);
    for (let jb = 0; jb < by; jb++) {
      const j0 = Math.max(0, jb * block - 1),
        j1 = Math.min(ny - 1, (jb + 1) * block);
      for (let ib = 0; ib < bx; ib++) {
        const i0 = Math.max(0, ib * block - 1),
          i1 = Math.min(nx - 1, (ib + 1) * block);
        lo.fill(255);
        hi.fill(0);
        if (nc === 4 && stride === 4) foldRgba(texels, nx, ny, i0, i1, j0, j1, k0, k1, lo, hi);
        else if (nc === 1 && stride === 1) foldR8(texels, nx, ny, i0, i1, j0, j1, k0, k1, lo, hi);
        else
          for (let k = k0; k <= k1; k++)
            for (let j = j0; j <= j1; j++) {
              let v = ((k * ny + j) * nx + i0) * stride;
              for (let i = i0; i <= i1; i++, v += stride)
                for (let q = 0; q < nc; q++) {
                  const x = texels[v + from[q]!]!;
                  if (x < lo[q]!) lo[q] = x;
                  if (x > hi[q]!) hi[q] = x;
                }
            }
        const r = ((kb * by + jb) * bx + ib) * 8;
        for (let q = 0; q < nc; q++) {
          const sl = r + slots[q]!;
          if (lo[q]! < ranges[sl]!) ranges[sl] = lo[q]!;
          if (hi[q]! > ranges[sl + 1]!) ranges[sl + 1] = hi[q]!;
        }
      }
    }
  }
}

/**
 * A fold specialised to one layout: the components' ranges over one block's box (voxels i0–i1,
 * j0–j1, k0–k1 of an nx × ny × … grid of texels `t`) into `lo` and `hi`.
 */
type BlockFold = (
  t: Uint8Array,
  nx: number,
  ny: number,
  i0: number,
  i1: number,
  j0: number,
  j1: number,
  k0: number,
  k1: number,
  lo: Uint8Array,
  hi: Uint8Array,
) => void;

/** The R8 case of the fold (MR alone): one component's range over one block's box. */
const foldR8: BlockFold = (t, nx, ny, i0, i1, j0, j1, k0, k1, lo, hi) => {
  let l = 255,
    h = 0;
  for (let k = k0; k <= k1; k++)
    for (let j = j0; j <= j1; j++) {
      const end = (k * ny + j) * nx + i1;
      for (let v = (k * ny + j) * nx + i0; v <= end; v++) {
        const a = t[v]!;
        if (a < l) l = a;
        if (a > h) h = a;
      }
    }
  lo[0] = l;
  hi[0] = h;
};

/** The RGBA8 case of the fold, unrolled: the four components' ranges over one block's box. */
const foldRgba: BlockFold = (t, nx, ny, i0, i1, j0, j1, k0, k1, lo, hi) => {
  let l0 = 255,
    l1 = 255,
    l2 = 255,
    l3 = 255,
    h0 = 0,
    h1 = 0,
    h2 = 0,
    h3 = 0;
  for (let k = k0; k <= k1; k++)
    for (let j = j0; j <= j1; j++) {
      const end = ((k * ny + j) * nx + i1) * 4;
      for (let v = ((k * ny + j) * nx + i0) * 4; v <= end; v += 4) {
        const a = t[v]!,
          b = t[v + 1]!,
          c = t[v + 2]!,
          d = t[v + 3]!;
        if (a < l0) l0 = a;
        if (a > h0) h0 = a;
        if (b < l1) l1 = b;
        if (b > h1) h1 = b;
        if (c < l2) l2 = c;
        if (c > h2) h2 = c;
        if (d < l3) l3 = d;
        if (d > h3) h3 = d;
      }
    }
  lo[0] = l0;
  lo[1] = l1;
  lo[2] = l2;
  lo[3] = l3;
  hi[0] = h0;
  hi[1] = h1;
  hi[2] = h2;
  hi[3] = h3;
};

/**
 * Fold one ultrasound volume into per-MR-block ranges: each US voxel centre is mapped into MR
 * texture space and widens its block and the 26 neighbours (covering the US trilinear footprint,
 * which is smaller than a block). Blocks outside the US grid also hold 0 (no data there).
 */
export function foldUsRanges(
  ranges: Uint8Array,
  us: Uint8Array,
  usDims: Dims,
  usVoxelToMrTex: Mat4,
  mrDims: Dims,
  block = BLOCK_SIZE,
): void {
  const blocks = blockDims(mrDims, block);
  const [bx, by, bz] = blocks;
  const scale = [mrDims[0] / block, mrDims[1] / block, mrDims[2] / block];
  // Each voxel widens its own block's range first (runs of voxels in one block merged), over the
  // blocks and a ring of one outside; then every block takes its 3×3×3 neighbourhood's.
  const ex = bx + 2,
    ey = by + 2;
  const own = emptyRanges([ex, ey, bz + 2], 1);
  const flush = (ib: number, jb: number, kb: number, lo: number, hi: number) => {
    if (ib < -1 || jb < -1 || kb < -1 || ib > bx || jb > by || kb > bz) return;
    const r = (((kb + 1) * ey + (jb + 1)) * ex + (ib + 1)) * 2;
    if (lo < own[r]!) own[r] = lo;
    if (hi > own[r + 1]!) own[r + 1] = hi;
  };
  const [nx, ny, nz] = usDims;
  const m = usVoxelToMrTex;
  for (let k = 0; k < nz; k++)
    for (let j = 0; j < ny; j++) {
      // Affine stepping along i: p(i) = p(0) + i · column 0.
      const x0 = m[1]! * j + m[2]! * k + m[3]!,
        y0 = m[5]! * j + m[6]! * k + m[7]!,
        z0 = m[9]! * j + m[10]! * k + m[11]!;
      let lastKey = -1;
      let lastMin = 255,
        lastMax = 0,
        li = 0,
        lj = 0,
        lk = 0;
      for (let i = 0; i < nx; i++) {
        const ib = Math.floor((x0 + m[0]! * i) * scale[0]!),
          jb = Math.floor((y0 + m[4]! * i) * scale[1]!),
          kb = Math.floor((z0 + m[8]! * i) * scale[2]!);
        const x = us[(k * ny + j) * nx + i]!;
        const key = ((kb + 2) * (by + 4) + (jb + 2)) * (bx + 4) + (ib + 2);
        if (key === lastKey) {
          if (x < lastMin) lastMin = x;
          if (x > lastMax) lastMax = x;
          continue;
        }
        if (lastKey >= 0) flush(li, lj, lk, lastMin, lastMax);
        lastKey = key;
        lastMin = x;
        lastMax = x;
        li = ib;
        lj = jb;
        lk = kb;
      }
      if (lastKey >= 0) flush(li, lj, lk, lastMin, lastMax);
    }
  for (let c = 0; c < bz; c++)
    for (let b = 0; b < by; b++)
      for (let a = 0; a < bx; a++) {
        let lo = 255,
          hi = 0;
        for (let dk = 0; dk < 3; dk++)
          for (let dj = 0; dj < 3; dj++)
            for (let di = 0; di < 3; di++) {
              const q = (((c + dk) * ey + (b + dj)) * ex + (a + di)) * 2;
              if (own[q]! < lo) lo = own[q]!;
              if (own[q + 1]! > hi) hi = own[q + 1]!;
            }
        const r = ((c * by + b) * bx + a) * 2;
        if (lo < ranges[r]!) ranges[r] = lo;
        if (hi > ranges[r + 1]!) ranges[r + 1] = hi;
      }
  // Everywhere the US grid may not cover, the shader reads 0.
  for (let r = 0; r < ranges.length; r += 2) ranges[r] = 0;
}

/** Highest LUT opacity over entries [lo, hi] of a row. */
function maxAlpha(lut: Uint8Array, row: number, lo: number, hi: number): number {
  let m = 0;
  for (let i = lo; i <= hi; i++) m = Math.max(m, lut[(row * 256 + i) * 4 + 3]!);
  return m;
}

/** The occupancy texture (one byte per block, 255 = may contribute) for the current LUTs. */
export function occupancyGrid(
  mrRanges: Uint8Array,
  usRanges: Uint8Array | null,
  lut: Uint8Array,
  channels: Record<ChannelId, ChannelSettings>,
): Uint8Array {
  const n = mrRanges.length / 8;
  const out = new Uint8Array(n);
  const mrGrid = MR_GRID_CHANNELS.map((id) => [id, TEXEL[id]] as const);
  const on = (id: ChannelId) => channels[id].visible && channels[id].blend > 0;
  for (let b = 0; b < n; b++) {
    let occ = false;
    for (const [id, c] of mrGrid) {
      if (!on(id)) continue;
      const lo = mrRanges[b * 8 + 2 * c]!,
        hi = mrRanges[b * 8 + 2 * c + 1]!;
      if (lo <= hi && maxAlpha(lut, LUT_ROW[id], lo, hi) > 0) {
        occ = true;
        break;
      }
    }
    if (!occ && usRanges && on('us')) {
      const lo = usRanges[b * 2]!,
        hi = usRanges[b * 2 + 1]!;
      occ = lo <= hi && maxAlpha(lut, LUT_ROW.us, lo, hi) > 0;
    }
    out[b] = occ ? 255 : 0;
  }
  return out;
}

/**
 * The box, in MR texture coordinates, around every occupied block of `grid` (its blocks
 * `blocks`, each BLOCK_SIZE voxels of `dims`, the last of an axis partial) — where a ray can meet
 * anything. A ray's samples outside it would all be skipped, so the shader marches only inside
 * it; an empty grid gives an empty box (min > max).
 */
export function occupiedBox(
  grid: Uint8Array,
  blocks: Dims,
  dims: Dims,
  block = BLOCK_SIZE,
): { min: [number, number, number]; max: [number, number, number] } {
  const [bx, by, bz] = blocks;
  const lo = [bx, by, bz],
    hi = [-1, -1, -1];
  for (let k = 0, b = 0; k < bz; k++)
    for (let j = 0; j < by; j++)
      for (let i = 0; i < bx; i++, b++) {
        if (!grid[b]) continue;
        if (i < lo[0]!) lo[0] = i;
        if (i > hi[0]!) hi[0] = i;
        if (j < lo[1]!) lo[1] = j;
        if (j > hi[1]!) hi[1] = j;
        if (k < lo[2]!) lo[2] = k;
        if (k > hi[2]!) hi[2] = k;
      }
  if (hi[0]! < 0) return { min: [1, 1, 1], max: [0, 0, 0] };
  const at = (b: number, a: number) => Math.min(1, (b * block) / dims[a]!);
  return {
    min: [at(lo[0]!, 0), at(lo[1]!, 1), at(lo[2]!, 2)],
    max: [at(hi[0]! + 1, 0), at(hi[1]! + 1, 1), at(hi[2]! + 1, 2)],
  };
}

/**
 * Empty-space leaps: for each block of an occupancy grid (non-zero = occupied), the Chebyshev
 * distance in blocks to the nearest occupied one (0 for an occupied block; 255 at most, and for
 * every block when none is occupied). A block at distance d ≥ 1 is the centre of a cube of
 * (2d − 1)³ empty blocks, so a ray in it can leap to that cube's exit with one lookup instead of
 * one a block. Separable: the 1D distance along x, then the max-norm along y and z.
 */
export function skipDistances(grid: Uint8Array, blocks: Dims): Uint8Array {
  const [bx, by, bz] = blocks;
  const FAR = 255;
  const d = new Uint8Array(grid.length);
  const at = (i: number, j: number, k: number) => (k * by + j) * bx + i;
  for (let k = 0; k < bz; k++)
    for (let j = 0; j < by; j++) {
      // Two sweeps along the row: distance to the nearest occupied block on either side.
      let last = -1;
      for (let i = 0; i < bx; i++) {
        if (grid[at(i, j, k)]) last = i;
        d[at(i, j, k)] = last < 0 ? FAR : Math.min(FAR, i - last);
      }
      last = -1;
      for (let i = bx - 1; i >= 0; i--) {
        if (grid[at(i, j, k)]) last = i;
        if (last >= 0) d[at(i, j, k)] = Math.min(d[at(i, j, k)]!, last - i);
      }
    }
  // Along y, then z: d(p) = min over q on the line of max(|p − q|, d(q)).
  const line = new Uint8Array(Math.max(by, bz));
  const pass = (
    n: number,
    index: (a: number, b: number, c: number) => number,
    o1: number,
    o2: number,
  ) => {
    for (let a = 0; a < o1; a++)
      for (let b = 0; b < o2; b++) {
        for (let c = 0; c < n; c++) line[c] = d[index(a, b, c)]!;
        for (let c = 0; c < n; c++) {
          let m = line[c]!;
          for (let q = 0; q < n; q++) m = Math.min(m, Math.max(Math.abs(c - q), line[q]!));
          d[index(a, b, c)] = m;
        }
      }
  };
  pass(by, (i, k, j) => at(i, j, k), bx, bz);
  pass(bz, (i, j, k) => at(i, j, k), bx, by);
  return d;
}
