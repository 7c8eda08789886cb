import { describe, expect, it } from 'vitest';
import { occupiedBox, skipDistances } from '../../app/shared/render/occupancy.ts';

/** Chebyshev distance in blocks to the nearest occupied block, by brute force (capped at 255). */
function bruteDistances(grid: Uint8Array, [bx, by, bz]: [number, number, number]): number[] {
  const occ: [number, number, number][] = [];
  for (let k = 0; k < bz; k++)
    for (let j = 0; j < by; j++)
      for (let i = 0; i < bx; i++) if (grid[(k * by + j) * bx + i]) occ.push([i, j, k]);
  const out: number[] = [];
  for (let k = 0; k < bz; k++)
    for (let j = 0; j < by; j++)
      for (let i = 0; i < bx; i++) {
        let d = 255;
        for (const [a, b, c] of occ)
          d = Math.min(d, Math.max(Math.abs(i - a), Math.abs(j - b), Math.abs(k - c)));
        out.push(d);
      }
  return out;
}

describe('empty-space leaps', () => {
  it('each block holds its Chebyshev distance to the nearest occupied block', () => {
    let seed = 11;
    const rnd = () => (seed = (seed * 1103515245 + 12345) % 2 ** 31) / 2 ** 31;
    for (const [blocks, p] of [
      [[9, 7, 5], 0.04],
      [[22, 15, 13], 0.01],
      [[1, 1, 1], 1],
      [[6, 1, 1], 0.3],
    ] as const) {
      const n = blocks[0] * blocks[1] * blocks[2];
      const grid = Uint8Array.from({ length: n }, () => (rnd() < p ? 255 : 0));
      grid[Math.floor(rnd() * n)] = 255; // at least one
      expect(Array.from(skipDistances(grid, [...blocks]))).toEqual(
        bruteDistances(grid, [...blocks]),
      );
    }
  });
  it('an empty grid leaps over everything (255), and a full one over nothing', () => {
    expect(Array.from(skipDistances(new Uint8Array(24), [4, 3, 2]))).toEqual(Array(24).fill(255));
    expect(Array.from(skipDistances(new Uint8Array(24).fill(255), [4, 3, 2]))).toEqual(
      Array(24).fill(0),
    );
  });
  it('the occupied box bounds every occupied block in texture space, partial last blocks clamped', () => {
    // 30×20×20 voxels in blocks of 8: 4×3×3 blocks, the last of each axis partial.
    const blocks: [number, number, number] = [4, 3, 3];
    const grid = new Uint8Array(36);
    const at = (i: number, j: number, k: number) => (k * 3 + j) * 4 + i;
    grid[at(1, 0, 2)] = 255;
    grid[at(2, 1, 2)] = 255;
    const box = occupiedBox(grid, blocks, [30, 20, 20]);
    expect(box.min).toEqual([8 / 30, 0, 16 / 20]);
    expect(box.max).toEqual([24 / 30, 16 / 20, 1]);
    grid[at(3, 2, 0)] = 255;
    expect(occupiedBox(grid, blocks, [30, 20, 20])).toEqual({
      min: [8 / 30, 0, 0],
      max: [1, 1, 1],
    });
  });
  it('an empty grid has an empty box (min above max): no ray marches', () => {
    const box = occupiedBox(new Uint8Array(36), [4, 3, 3], [30, 20, 20]);
    expect(box.min.every((v, a) => v > box.max[a]!)).toBe(true);
  });
});
