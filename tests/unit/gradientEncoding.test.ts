import { describe, expect, it } from 'vitest';
import {
  GRADIENT_UNORM8_CLAMP_SHARE,
  gradientEncoding,
  gradientVolume,
} from '../../app/shared/render/gradientVolume.ts';

const dims = [80, 60, 40] as const; // 192,000 voxels: a share of 1e-4 is 19
const voxels = dims[0] * dims[1] * dims[2];
/** The extremes of a gradient volume, in whole 1/255 units. */
const extremes = (g: Float64Array) => {
  let lo = Infinity,
    hi = -Infinity;
  for (const x of g) {
    lo = Math.min(lo, Math.round(x * 255));
    hi = Math.max(hi, Math.round(x * 255));
  }
  return [lo, hi];
};
/** A smooth ramp along x (differences of 2 over two voxels) with `steep` voxels made into sharp steps. */
function volume(steep: number, stride = 1, comp = 0, step = 200): Uint8Array {
  const t = new Uint8Array(voxels * stride);
  for (let v = 0; v < voxels; v++) t[v * stride + comp] = v % dims[0];
  // A bright voxel beside a dark one: its neighbours' central differences reach ±step.
  for (let s = 0; s < steep; s++) {
    const v = 1000 + s * 7;
    t[v * stride + comp] = step;
    t[(v + 1) * stride + comp] = 0;
  }
  return t;
}

describe('the precomputed gradient’s encoding', () => {
  it('is RGBA8 while the differences fit ±127, and stays exact there', () => {
    const t = volume(0);
    expect(gradientEncoding(t, dims, 1, 0)).toBe('unorm8');
    const g = gradientVolume(t, dims, 1, 0);
    // Interior voxel (5, 5, 5): x difference (6 − 4)/255, none along y and z.
    const o = ((5 * dims[1] + 5) * dims[0] + 5) * 3;
    expect([g[o], g[o + 1], g[o + 2]]).toEqual([2 / 255, 0, 0]);
  });
  it('clamps a few steep voxels (their components to ±127), as the GPU’s RGBA8 codes do', () => {
    const t = volume(3); // three steps: a dozen voxels, under the share
    expect(gradientEncoding(t, dims, 1, 0)).toBe('unorm8');
    expect(extremes(gradientVolume(t, dims, 1, 0))).toEqual([-127, 127]);
  });
  it('stays half float when more voxels than the share would clamp, and then nothing is clamped', () => {
    const n = Math.ceil(voxels * GRADIENT_UNORM8_CLAMP_SHARE) + 5;
    const t = volume(n, 4, 2);
    expect(gradientEncoding(t, dims, 4, 2)).toBe('half');
    const [lo, hi] = extremes(gradientVolume(t, dims, 4, 2));
    expect(hi).toBe(200);
    expect(lo).toBeLessThan(-190);
  });
  it('counts a steep difference on the volume’s faces too', () => {
    // Slices alternate 0 and 200 along z: every interior voxel's z difference is 0 (its two
    // neighbours are alike), only the two end slices' (a clamped neighbour: itself) are ±200.
    const t = new Uint8Array(voxels);
    for (let k = 1; k < dims[2]; k += 2)
      t.fill(200, k * dims[0] * dims[1], (k + 1) * dims[0] * dims[1]);
    expect(gradientEncoding(t, dims, 1, 0)).toBe('half');
  });
});
