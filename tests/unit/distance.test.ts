/**
 * Signed distances (preprocess/import/distance.ts) against brute force on an anisotropic grid,
 * and the reason they carry the masks: a ring one voxel thick stays closed at its soft mask's
 * 50 % level, where a Gaussian-blurred binary ring does not.
 */
import { describe, expect, it } from 'vitest';
import { signedDistance, softFromDistance } from '../../preprocess/import/distance.ts';
import {
  resampleFieldsThrough,
  resampleThrough,
  type BsplineTransform,
} from '../../preprocess/import/bspline.ts';
import { gaussian } from '../../preprocess/import/filters.ts';
import type { Dims } from '../../preprocess/import/volume.ts';

function lcg(seed: number) {
  let s = seed >>> 0;
  return () => (s = (Math.imul(s, 1664525) + 1013904223) >>> 0) / 2 ** 32;
}

describe('signedDistance', () => {
  it('equals the brute-force signed distance on an anisotropic grid', () => {
    const dims: Dims = [9, 7, 5];
    const spacing = [0.8, 1.3, 2.5];
    const rand = lcg(7);
    const n = 9 * 7 * 5;
    const inside = Array.from({ length: n }, () => rand() < 0.3);
    const phi = signedDistance(dims, spacing, (i) => inside[i]!);
    const at = (i: number) => [i % 9, Math.floor(i / 9) % 7, Math.floor(i / 63)];
    for (let i = 0; i < n; i++) {
      let best = Infinity;
      for (let j = 0; j < n; j++) {
        if (inside[j] === inside[i]) continue;
        const [a, b, c] = at(i),
          [d, e, f] = at(j);
        best = Math.min(best, Math.hypot((a! - d!) * 0.8, (b! - e!) * 1.3, (c! - f!) * 2.5));
      }
      expect(phi[i]).toBeCloseTo(inside[i] ? -best : best, 4);
    }
  });

  it('reads the cap for an empty structure and minus it for a full one', () => {
    const dims: Dims = [4, 4, 1];
    expect([...signedDistance(dims, [1, 1, 1], () => false, 50)].every((v) => v === 50)).toBe(true);
    expect([...signedDistance(dims, [1, 1, 1], () => true, 50)].every((v) => v === -50)).toBe(true);
  });

  it('keeps a one-voxel ring closed at the soft mask’s 50 % level, where a blurred binary opens', () => {
    const N = 40;
    const dims: Dims = [N, N, 1];
    const spacing = [1.4, 1.4, 10];
    const ring = (i: number) => {
      const r = Math.hypot((i % N) - 19.5, Math.floor(i / N) - 19.5);
      return r >= 10 && r < 11;
    };
    const soft = softFromDistance(signedDistance(dims, spacing, ring), 1.2);
    const binary = Float32Array.from({ length: N * N }, (_, i) => (ring(i) ? 1 : 0));
    const blurred = gaussian(
      { dims, spacing: spacing as [number, number, number], voxelToWorld: [], data: binary },
      1.2,
    ).data;
    // Walk a circle of radius 10.5 voxels: every sample on the ring's middle line.
    let softOpen = 0,
      blurOpen = 0;
    for (let a = 0; a < 360; a++) {
      const x = Math.round(19.5 + 10.5 * Math.cos((a * Math.PI) / 180));
      const y = Math.round(19.5 + 10.5 * Math.sin((a * Math.PI) / 180));
      const i = y * N + x;
      if (!ring(i)) continue;
      if (soft[i]! < 128) softOpen++;
      if (blurred[i]! < 0.5) blurOpen++;
    }
    expect(softOpen).toBe(0);
    expect(blurOpen).toBeGreaterThan(0);
  });
});

describe('resampleFieldsThrough', () => {
  it('samples each field as resampleThrough samples a volume, and reads `outside` off the grid', () => {
    const dims: Dims = [6, 5, 4];
    const grid = {
      dims,
      spacing: [1.5, 1, 2] as [number, number, number],
      voxelToWorld: [1.5, 0, 0, -3, 0, 0, -1, 2, 0, 2, 0, 1, 0, 0, 0, 1],
    };
    const rand = lcg(3);
    const a = Float32Array.from({ length: 120 }, () => rand() * 10 - 5);
    const b = Float32Array.from({ length: 120 }, () => rand());
    const shift: BsplineTransform = {
      apply(p) {
        p[0] = p[0]! + 0.7;
        p[1] = p[1]! - 1.9;
        p[2] = p[2]! + 0.3 * p[0]!;
      },
    };
    const [fa, fb] = resampleFieldsThrough(shift, grid, [a, b], grid, 99);
    const ra = resampleThrough(shift, { ...grid, data: a }, { ...grid, data: a })[0]!;
    let off = 0;
    for (let i = 0; i < 120; i++) {
      if (fa![i] === 99) {
        off++;
        expect(ra[i]).toBe(0);
        expect(fb![i]).toBe(99);
      } else expect(fa![i]).toBeCloseTo(ra[i]!, 5);
    }
    expect(off).toBeGreaterThan(0);
    expect(off).toBeLessThan(120);
  });
});
