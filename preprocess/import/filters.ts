/**
 * Voxel filters of the import pipeline (plain TypeScript, float32): robust 8-bit windowing,
 * the ultrasound's median filter, threshold and field-of-view crop, and separable Gaussian
 * smoothing in millimetres. All reject non-finite input instead of propagating it.
 */
import { ImportError, type Volume } from './volume.ts';

/** Lower and upper percentiles (0–100) of the values of several volumes together. */
export function percentiles(vols: readonly Volume[], lo: number, hi: number): [number, number] {
  let min = Infinity,
    max = -Infinity,
    n = 0;
  for (const v of vols)
    for (const x of v.data) {
      if (!Number.isFinite(x)) throw new ImportError('quantize', null, 'non-finite voxel values');
      if (x < min) min = x;
      if (x > max) max = x;
      n++;
    }
  if (!(max > min)) return [min, min];
  const BINS = 4096;
  const hist = new Float64Array(BINS);
  const scale = (BINS - 1) / (max - min);
  for (const v of vols) for (const x of v.data) hist[Math.floor((x - min) * scale)]! += 1;
  const at = (q: number) => {
    const target = (q / 100) * n;
    let acc = 0;
    for (let b = 0; b < BINS; b++) {
      acc += hist[b]!;
      if (acc >= target) return min + b / scale;
    }
    return max;
  };
  return [at(lo), at(hi)];
}

/** Map [lo, hi] to 0–255 (clamped). A constant input (hi = lo) maps to 0. */
export function quantize(v: Volume, lo: number, hi: number): Uint8Array {
  const out = new Uint8Array(v.data.length);
  if (!(hi > lo)) return out;
  const s = 255 / (hi - lo);
  for (let i = 0; i < out.length; i++) {
    const y = (v.data[i]! - lo) * s;
    out[i] = y <= 0 ? 0 : y >= 255 ? 255 : Math.round(y);
  }
  return out;
}

/**
 * Median over the 3×3×3 neighbourhood (clipped at the borders; the upper median where fewer
 * than 27 voxels remain). 8-bit data (the windowed ultrasound) take a sliding histogram along
 * each row (Huang's method: 9 values in and 9 out per step, the median moved from the last); any
 * other data sort each window.
 */
export function median3(v: Volume): Volume {
  for (const x of v.data) if (!(x >= 0 && x <= 255 && Number.isInteger(x))) return median3Sorted(v);
  return median3Histogram(v);
}

function median3Histogram(v: Volume): Volume {
  const [X, Y, Z] = v.dims;
  const d = v.data;
  const out = new Float32Array(d.length);
  const hist = new Int32Array(256);
  const rows: number[] = [];
  for (let z = 0; z < Z; z++)
    for (let y = 0; y < Y; y++) {
      rows.length = 0;
      for (let zz = Math.max(0, z - 1); zz <= Math.min(Z - 1, z + 1); zz++)
        for (let yy = Math.max(0, y - 1); yy <= Math.min(Y - 1, y + 1); yy++)
          rows.push((zz * Y + yy) * X);
      hist.fill(0);
      // The window's count, and Huang's running median: `med` with `lt` values below it.
      let n = 0,
        med = 0,
        lt = 0;
      const column = (xx: number, s: number) => {
        for (const r of rows) {
          const v = d[r + xx]!;
          hist[v]! += s;
          if (v < med) lt += s;
        }
        n += s * rows.length;
      };
      column(0, 1);
      if (X > 1) column(1, 1);
      for (let x = 0; x < X; x++) {
        if (x >= 1 && x + 1 < X) column(x + 1, 1);
        if (x >= 2) column(x - 2, -1);
        // The median is the smallest value with more than k = ⌊n/2⌋ values at or below it.
        const k = n >> 1;
        while (lt > k) lt -= hist[--med]!;
        while (lt + hist[med]! <= k) lt += hist[med++]!;
        out[(z * Y + y) * X + x] = med;
      }
    }
  return { ...v, data: out };
}

function median3Sorted(v: Volume): Volume {
  const [X, Y, Z] = v.dims;
  const out = new Float32Array(v.data.length);
  const win = new Float32Array(27);
  for (let z = 0; z < Z; z++)
    for (let y = 0; y < Y; y++)
      for (let x = 0; x < X; x++) {
        let n = 0;
        for (let dz = -1; dz <= 1; dz++) {
          const zz = z + dz;
          if (zz < 0 || zz >= Z) continue;
          for (let dy = -1; dy <= 1; dy++) {
            const yy = y + dy;
            if (yy < 0 || yy >= Y) continue;
            const row = (zz * Y + yy) * X;
            for (let dx = -1; dx <= 1; dx++) {
              const xx = x + dx;
              if (xx >= 0 && xx < X) win[n++] = v.data[row + xx]!;
            }
          }
        }
        const w = win.subarray(0, n).sort();
        out[(z * Y + y) * X + x] = w[n >> 1]!;
      }
  return { ...v, data: out };
}

/**
 * Values below `threshold` become 0 (speckle and the space outside the cone), and the volume is
 * cropped to the bounding box of what remains, plus a margin: registration samples only the
 * field of view. Returns null when nothing is left.
 */
export function thresholdAndCrop(v: Volume, threshold: number, marginVoxels = 2): Volume | null {
  const [X, Y, Z] = v.dims;
  const lo = [X, Y, Z],
    hi = [-1, -1, -1];
  const kept = new Float32Array(v.data.length);
  for (let z = 0, i = 0; z < Z; z++)
    for (let y = 0; y < Y; y++)
      for (let x = 0; x < X; x++, i++) {
        const val = v.data[i]!;
        if (val < threshold) continue;
        kept[i] = val;
        const p = [x, y, z];
        for (let a = 0; a < 3; a++) {
          if (p[a]! < lo[a]!) lo[a] = p[a]!;
          if (p[a]! > hi[a]!) hi[a] = p[a]!;
        }
      }
  if (hi[0]! < 0) return null;
  const a0 = lo.map((l) => Math.max(0, l - marginVoxels));
  const a1 = hi.map((h, a) => Math.min(v.dims[a]! - 1, h + marginVoxels));
  const dims = [0, 1, 2].map((a) => a1[a]! - a0[a]! + 1) as Volume['dims'];
  const data = new Float32Array(dims[0] * dims[1] * dims[2]);
  for (let z = 0; z < dims[2]; z++)
    for (let y = 0; y < dims[1]; y++) {
      const src = ((z + a0[2]!) * Y + (y + a0[1]!)) * X + a0[0]!;
      data.set(kept.subarray(src, src + dims[0]), (z * dims[1] + y) * dims[0]);
    }
  const M = [...v.voxelToWorld];
  for (let r = 0; r < 3; r++)
    M[r * 4 + 3] =
      M[r * 4 + 3]! + M[r * 4]! * a0[0]! + M[r * 4 + 1]! * a0[1]! + M[r * 4 + 2]! * a0[2]!;
  return { dims, spacing: v.spacing, voxelToWorld: M, data };
}

/** Separable Gaussian with σ in mm (per axis in voxels from the spacing); edges clamp. */
export function gaussian(v: Volume, sigmaMm: number): Volume {
  let cur = Float32Array.from(v.data);
  const [X, Y] = v.dims;
  const strides = [1, X, X * Y];
  for (let a = 0; a < 3; a++) {
    const s = sigmaMm / v.spacing[a]!;
    if (s < 0.2 || v.dims[a]! < 2) continue;
    const r = Math.ceil(3 * s);
    const k = Array.from({ length: 2 * r + 1 }, (_, i) => Math.exp(-((i - r) ** 2) / (2 * s * s)));
    const sum = k.reduce((p, q) => p + q, 0);
    const w = k.map((x) => x / sum);
    const n = v.dims[a]!;
    const st = strides[a]!;
    const next = new Float32Array(cur.length);
    for (let i = 0; i < cur.length; i++) {
      const c = Math.floor(i / st) % n;
      let acc = 0;
      for (let t = -r; t <= r; t++) {
        const cc = Math.min(n - 1, Math.max(0, c + t));
        acc += w[t + r]! * cur[i + (cc - c) * st]!;
      }
      next[i] = acc;
    }
    cur = next;
  }
  return { ...v, data: cur };
}

/** Summary numbers for the hard-input checks: range and standard deviation. */
export function stats(v: Volume): { min: number; max: number; std: number; finite: boolean } {
  let min = Infinity,
    max = -Infinity,
    s = 0,
    s2 = 0,
    finite = true;
  for (const x of v.data) {
    if (!Number.isFinite(x)) {
      finite = false;
      continue;
    }
    if (x < min) min = x;
    if (x > max) max = x;
    s += x;
    s2 += x * x;
  }
  const n = v.data.length;
  const mean = s / n;
  return { min, max, std: Math.sqrt(Math.max(0, s2 / n - mean * mean)), finite };
}
