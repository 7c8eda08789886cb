/**
 * The CPU twin of the precomputed gradient (shaders/gradient.frag.glsl), which the standard
 * preset's still frames shade from. Pure.
 */
type Dims = readonly [number, number, number];

/**
 * The GPU's precomputed gradient (shaders/gradient.frag.glsl): per voxel, central differences of
 * component `comp` (values in 0–1) with clamped neighbours, three floats a voxel. Kept per texel
 * array (a phase's is computed once).
 */
const gradientCache = new WeakMap<Uint8Array, Map<string, Float64Array>>();
export function gradientVolume(
  texels: Uint8Array,
  dims: Dims,
  stride: number,
  comp: number,
): Float64Array {
  const key = `${stride}/${comp}`;
  const hit = gradientCache.get(texels)?.get(key);
  if (hit) return hit;
  const [nx, ny, nz] = dims;
  const out = new Float64Array(nx * ny * nz * 3);
  const v = (i: number, j: number, k: number) =>
    texels[
      ((Math.min(Math.max(k, 0), nz - 1) * ny + Math.min(Math.max(j, 0), ny - 1)) * nx +
        Math.min(Math.max(i, 0), nx - 1)) *
        stride +
        comp
    ]!;
  for (let k = 0; k < nz; k++)
    for (let j = 0; j < ny; j++)
      for (let i = 0; i < nx; i++) {
        const o = ((k * ny + j) * nx + i) * 3;
        out[o] = (v(i + 1, j, k) - v(i - 1, j, k)) / 255;
        out[o + 1] = (v(i, j + 1, k) - v(i, j - 1, k)) / 255;
        out[o + 2] = (v(i, j, k + 1) - v(i, j, k - 1)) / 255;
      }
  if (!gradientCache.has(texels)) gradientCache.set(texels, new Map());
  gradientCache.get(texels)!.set(key, out);
  return out;
}
