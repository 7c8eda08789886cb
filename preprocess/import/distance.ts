/**
 * Signed distances for the segmentation's propagation: a structure is carried to another phase
 * as its signed distance map (mm, negative inside), warped and read back at 0, so a thin wall
 * keeps its two boundaries apart wherever the warp does — where a linearly interpolated, blurred
 * binary mask falls under its 50 % level in a wall two voxels thick and the ring opens.
 *
 * The distances are truncated to a band two voxels (of the finest axis) wide on each side: across
 * thick slices (cine MR's 8–10 mm) a wall's distances, no deeper than half its thickness, would
 * otherwise be interpolated against the neighbouring slice's tens of millimetres and the wall
 * thinned there; inside the band the boundary's position is exact (bench:import-edges measures
 * both on Sunnybrook's expert contours).
 *
 * Exact Euclidean distances on the grid's own (anisotropic) spacing, by the separable lower
 * envelope of parabolas (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled
 * Functions", 2012), one pass per axis, linear in the voxels.
 */
import type { Dims } from './volume.ts';

const FAR = 1e20;

/** Squared distance along one line of `n` samples `step` mm apart, in place (f: in, d: out). */
function envelope(
  f: Float64Array,
  n: number,
  step: number,
  d: Float64Array,
  v: Int32Array,
  z: Float64Array,
) {
  const s2 = step * step;
  let k = 0;
  v[0] = 0;
  z[0] = -Infinity;
  z[1] = Infinity;
  for (let q = 1; q < n; q++) {
    if (f[q]! >= FAR) continue;
    for (;;) {
      const p = v[k]!;
      if (f[p]! >= FAR) {
        // The envelope so far holds only "far" samples: this one replaces them.
        v[k] = q;
        z[k] = -Infinity;
        z[k + 1] = Infinity;
        break;
      }
      const s = (f[q]! + s2 * q * q - (f[p]! + s2 * p * p)) / (2 * s2 * (q - p));
      if (s <= z[k]! && k > 0) {
        k--;
        continue;
      }
      k++;
      v[k] = q;
      z[k] = s;
      z[k + 1] = Infinity;
      break;
    }
  }
  k = 0;
  for (let q = 0; q < n; q++) {
    while (z[k + 1]! < q) k++;
    const p = v[k]!;
    d[q] = f[p]! >= FAR ? FAR : s2 * (q - p) * (q - p) + f[p]!;
  }
}

/**
 * Squared distance (mm²) from each voxel to the nearest voxel where `inside(i)` holds (0 there;
 * FAR where no such voxel exists).
 */
function squaredDistance(dims: Dims, spacing: readonly number[], inside: (i: number) => boolean) {
  const [X, Y, Z] = dims;
  const n = X * Y * Z;
  const g = new Float64Array(n);
  for (let i = 0; i < n; i++) g[i] = inside(i) ? 0 : FAR;
  const m = Math.max(X, Y, Z);
  const f = new Float64Array(m),
    d = new Float64Array(m),
    v = new Int32Array(m),
    z = new Float64Array(m + 1);
  const strides = [1, X, X * Y];
  for (let a = 0; a < 3; a++) {
    const len = dims[a]!;
    if (len < 2) continue;
    const st = strides[a]!;
    for (let start = 0; start < n; start++) {
      if (Math.floor(start / st) % len !== 0) continue; // one line per start on this axis
      for (let q = 0; q < len; q++) f[q] = g[start + q * st]!;
      envelope(f, len, spacing[a]!, d, v, z);
      for (let q = 0; q < len; q++) g[start + q * st] = d[q]!;
    }
  }
  return g;
}

/**
 * The signed distance (mm) of each voxel to the boundary of {i : inside(i)}: distance to the
 * nearest inside voxel outside it, minus the distance to the nearest outside voxel inside it, so
 * two neighbours across the boundary read +h and −h and its zero lies half-way between them.
 * An empty structure reads `cap` everywhere, a full one −cap; every value is clamped to ±cap.
 */
export function signedDistance(
  dims: Dims,
  spacing: readonly number[],
  inside: (i: number) => boolean,
  cap = 1e4,
): Float32Array {
  const toIn = squaredDistance(dims, spacing, inside);
  const toOut = squaredDistance(dims, spacing, (i) => !inside(i));
  const out = new Float32Array(toIn.length);
  for (let i = 0; i < out.length; i++) {
    const s = toIn[i]! > 0 ? Math.sqrt(toIn[i]!) : -Math.sqrt(toOut[i]!);
    out[i] = s > cap ? cap : s < -cap ? -cap : s;
  }
  return out;
}

/** The band signed distances are truncated to (mm): two voxels of the grid's finest axis. */
export const truncationMm = (spacing: readonly number[]) => 2 * Math.min(...spacing);

/** Φ(x), the standard normal's distribution function (Abramowitz–Stegun 7.1.26, |ε| < 1.5e-7). */
function normalCdf(x: number) {
  const t = 1 / (1 + 0.3275911 * (Math.abs(x) / Math.SQRT2));
  const y =
    1 -
    ((((1.061405429 * t - 1.453152027) * t + 1.421413741) * t - 0.284496736) * t + 0.254829592) *
      t *
      Math.exp(-(x * x) / 2);
  return x >= 0 ? 0.5 * (1 + y) : 0.5 * (1 - y);
}

/**
 * A soft mask (0–255) from a signed distance map: Φ(−φ/σ), the profile a straight boundary
 * blurred by a Gaussian of σ mm has, with its 50 % level on the boundary itself (φ = 0) however
 * thin the structure is.
 */
export function softFromDistance(phi: Float32Array, sigmaMm: number): Uint8Array {
  const out = new Uint8Array(phi.length);
  for (let i = 0; i < phi.length; i++) out[i] = Math.round(255 * normalCdf(-phi[i]! / sigmaMm));
  return out;
}
