/** Small volume operations the phantom needs: separable Gaussian smoothing of float volumes. */

export type Dims = readonly [number, number, number];

function kernel(sigma: number): Float32Array {
  const r = Math.max(1, Math.ceil(3 * sigma));
  const k = new Float32Array(2 * r + 1);
  let sum = 0;
  for (let i = -r; i <= r; i++) sum += k[i + r] = Math.exp((-i * i) / (2 * sigma * sigma));
  for (let i = 0; i < k.length; i++) k[i]! /= sum;
  return k;
}

/**
 * In-place separable Gaussian blur with per-axis sigma in voxels (0 skips that axis).
 * Edges clamp (replicate), which keeps a uniform volume exactly uniform.
 */
export function gaussianBlur(
  vol: Float32Array,
  dims: Dims,
  sigma: readonly [number, number, number],
): void {
  const [nx, ny, nz] = dims;
  const strides = [1, nx, nx * ny] as const;
  const sizes = [nx, ny, nz] as const;
  const line = new Float32Array(Math.max(nx, ny, nz));
  for (let axis = 0; axis < 3; axis++) {
    const s = sigma[axis]!;
    if (!(s > 0)) continue;
    const k = kernel(s);
    const r = (k.length - 1) >> 1;
    const n = sizes[axis]!;
    const stride = strides[axis]!;
    const o1 = axis === 0 ? 1 : 0,
      o2 = axis === 2 ? 1 : 2; // the two other axes
    const [m1, m2] = [sizes[o1]!, sizes[o2]!];
    const [s1, s2] = [strides[o1]!, strides[o2]!];
    for (let b = 0; b < m2; b++)
      for (let a = 0; a < m1; a++) {
        const base = a * s1 + b * s2;
        for (let i = 0; i < n; i++) line[i] = vol[base + i * stride]!;
        for (let i = 0; i < n; i++) {
          let acc = 0;
          for (let j = -r; j <= r; j++) {
            const q = i + j < 0 ? 0 : i + j >= n ? n - 1 : i + j;
            acc += k[j + r]! * line[q]!;
          }
          vol[base + i * stride] = acc;
        }
      }
  }
}

/** Round a [0, 1] float volume to uint8. */
export function toUint8(vol: Float32Array): Uint8Array {
  const out = new Uint8Array(vol.length);
  for (let i = 0; i < vol.length; i++) {
    const v = vol[i]! * 255;
    out[i] = v <= 0 ? 0 : v >= 255 ? 255 : Math.round(v);
  }
  return out;
}
