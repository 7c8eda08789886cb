/**
 * The CPU twin of the precomputed gradient (shaders/gradient.frag.glsl), which the standard
 * preset's still frames shade from. Pure.
 */
type Dims = readonly [number, number, number];

/**
 * Central differences of 8-bit values are whole numbers in [−255, 255]; an RGBA8 texel holds one
 * in [−127, 127] exactly, as the code m + 128, and filters linearly as the number does. A phase
 * whose differences fit (but for a share of voxels of at most GRADIENT_UNORM8_CLAMP_SHARE, whose
 * components beyond ±127 are clamped) keeps its gradient in RGBA8, four bytes a voxel that fetch
 * at a fraction of a half-float texel's cost; any other stays in RGBA16F.
 */
export const GRADIENT_UNORM8_MAX = 127;
export const GRADIENT_UNORM8_CLAMP_SHARE = 1e-4;
export type GradientEncoding = 'unorm8' | 'half';

const voxelAt = (texels: Uint8Array, dims: Dims, stride: number, comp: number) => {
  const [nx, ny, nz] = dims;
  return (i: number, j: number, k: number) =>
    texels[
      ((Math.min(Math.max(k, 0), nz - 1) * ny + Math.min(Math.max(j, 0), ny - 1)) * nx +
        Math.min(Math.max(i, 0), nx - 1)) *
        stride +
        comp
    ]!;
};

type OfComponent<T> = (texels: Uint8Array, dims: Dims, stride: number, comp: number) => T;

/**
 * `make` for component `comp` of `texels`, made once per texel array (a phase's) and component,
 * kept while the array lives.
 */
function perComponent<T>(make: OfComponent<T>): OfComponent<T> {
  const cache = new WeakMap<Uint8Array, Map<string, T>>();
  return (texels, dims, stride, comp) => {
    let byKey = cache.get(texels);
    if (!byKey) cache.set(texels, (byKey = new Map()));
    const key = `${stride}/${comp}`;
    let v = byKey.get(key);
    if (v === undefined) byKey.set(key, (v = make(texels, dims, stride, comp)));
    return v;
  };
}

/** How the GPU keeps the gradient of component `comp` of `texels` (see above). */
export const gradientEncoding = perComponent(encodingOf);

function encodingOf(
  texels: Uint8Array,
  dims: Dims,
  stride: number,
  comp: number,
): GradientEncoding {
  const [nx, ny, nz] = dims;
  const limit = Math.floor(nx * ny * nz * GRADIENT_UNORM8_CLAMP_SHARE);
  const M = GRADIENT_UNORM8_MAX;
  let over = 0;
  // Interior voxels by direct index (the hot loop); the faces' clamped neighbours below.
  const sx = stride,
    sy = nx * stride,
    sz = nx * ny * stride;
  for (let k = 1; k < nz - 1 && over <= limit; k++)
    for (let j = 1; j < ny - 1; j++) {
      let o = ((k * ny + j) * nx + 1) * stride + comp;
      for (let i = 1; i < nx - 1; i++, o += stride) {
        const dx = texels[o + sx]! - texels[o - sx]!,
          dy = texels[o + sy]! - texels[o - sy]!,
          dz = texels[o + sz]! - texels[o - sz]!;
        if (dx > M || dx < -M || dy > M || dy < -M || dz > M || dz < -M) over++;
      }
    }
  const v = voxelAt(texels, dims, stride, comp);
  const face = (i: number, j: number, k: number) => {
    const d = [
      v(i + 1, j, k) - v(i - 1, j, k),
      v(i, j + 1, k) - v(i, j - 1, k),
      v(i, j, k + 1) - v(i, j, k - 1),
    ];
    if (d.some((x) => x > M || x < -M)) over++;
  };
  for (let k = 0; k < nz && over <= limit; k++)
    for (let j = 0; j < ny; j++) {
      const wholeRow = k === 0 || j === 0 || k === nz - 1 || j === ny - 1;
      if (wholeRow) for (let i = 0; i < nx; i++) face(i, j, k);
      else for (const i of nx > 1 ? [0, nx - 1] : [0]) face(i, j, k);
    }
  return over <= limit ? 'unorm8' : 'half';
}

/**
 * The GPU's precomputed gradient (shaders/gradient.frag.glsl): per voxel, central differences of
 * component `comp` (values in 0–1) with clamped neighbours, three floats a voxel, clamped as the
 * phase's encoding clamps them. Kept per texel array (a phase's is computed once).
 */
export const gradientVolume = perComponent(gradientOf);

function gradientOf(texels: Uint8Array, dims: Dims, stride: number, comp: number): Float64Array {
  const [nx, ny, nz] = dims;
  const out = new Float64Array(nx * ny * nz * 3);
  const v = voxelAt(texels, dims, stride, comp);
  // As the GPU keeps it: in RGBA8 a component beyond ±127 is clamped.
  const M = gradientEncoding(texels, dims, stride, comp) === 'unorm8' ? GRADIENT_UNORM8_MAX : 255;
  const c = (m: number) => Math.min(M, Math.max(-M, m)) / 255;
  for (let k = 0; k < nz; k++)
    for (let j = 0; j < ny; j++)
      for (let i = 0; i < nx; i++) {
        const o = ((k * ny + j) * nx + i) * 3;
        out[o] = c(v(i + 1, j, k) - v(i - 1, j, k));
        out[o + 1] = c(v(i, j + 1, k) - v(i, j - 1, k));
        out[o + 2] = c(v(i, j, k + 1) - v(i, j, k - 1));
      }
  return out;
}
