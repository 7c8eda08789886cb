/**
 * Empty-space skipping: a coarse grid of blocks over the MR texture space, each holding the value
 * range of every channel that can reach it (over all phases, so playback never re-uploads it).
 * When a lookup table changes, a block is occupied if any visible channel's LUT has non-zero
 * opacity anywhere in that block's range. Conservative by construction: skipping never changes
 * the image.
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
} from '../study/channels.ts';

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
  const [bx, by] = blockDims(dims, block);
  for (let k = 0; k < nz; k++) {
    const kb0 = Math.max(0, Math.floor((k - 1) / block)),
      kb1 = Math.min(Math.ceil(nz / block) - 1, Math.floor((k + 1) / block));
    for (let j = 0; j < ny; j++) {
      const jb0 = Math.max(0, Math.floor((j - 1) / block)),
        jb1 = Math.min(by - 1, Math.floor((j + 1) / block));
      for (let i = 0; i < nx; i++) {
        const ib0 = Math.max(0, Math.floor((i - 1) / block)),
          ib1 = Math.min(bx - 1, Math.floor((i + 1) / block));
        const v = ((k * ny + j) * nx + i) * stride;
        for (let kb = kb0; kb <= kb1; kb++)
          for (let jb = jb0; jb <= jb1; jb++)
            for (let ib = ib0; ib <= ib1; ib++) {
              const r = ((kb * by + jb) * bx + ib) * 8;
              for (const [c, slot] of comps) {
                const x = texels[v + c]!;
                if (x < ranges[r + slot]!) ranges[r + slot] = x;
                if (x > ranges[r + slot + 1]!) ranges[r + slot + 1] = x;
              }
            }
      }
    }
  }
}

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
  // Widen a block and its 26 neighbours by [lo, hi] (runs of voxels in one block are merged first).
  const flush = (ib: number, jb: number, kb: number, lo: number, hi: number) => {
    if (ib < -1 || jb < -1 || kb < -1 || ib > bx || jb > by || kb > bz) return;
    for (let dk = -1; dk <= 1; dk++)
      for (let dj = -1; dj <= 1; dj++)
        for (let di = -1; di <= 1; di++) {
          const a = ib + di,
            b = jb + dj,
            c = kb + dk;
          if (a < 0 || b < 0 || c < 0 || a >= bx || b >= by || c >= bz) continue;
          const r = ((c * by + b) * bx + a) * 2;
          if (lo < ranges[r]!) ranges[r] = lo;
          if (hi > ranges[r + 1]!) ranges[r + 1] = hi;
        }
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
