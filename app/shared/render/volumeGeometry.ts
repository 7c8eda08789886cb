/**
 * Texture space of a grid: [0, 1]³ with texel centres at (i + 0.5) / n, as WebGL samples a 3D
 * texture. texToWorld places the unit proxy box in the world; worldToTex turns rays around.
 */
import { invertAffine, multiply, type Mat4 } from '../math/mat4.ts';
import type { Grid } from '../study/schema.ts';

export function texToVoxel(dims: readonly number[]): number[] {
  const [nx, ny, nz] = dims as [number, number, number];
  return [nx, 0, 0, -0.5, 0, ny, 0, -0.5, 0, 0, nz, -0.5, 0, 0, 0, 1];
}

export function texToWorld(grid: Grid, worldFromGrid?: Mat4): number[] {
  const m = multiply(grid.voxelToWorld, texToVoxel(grid.dims));
  return worldFromGrid ? multiply(worldFromGrid, m) : m;
}

export function worldToTex(grid: Grid, worldFromGrid?: Mat4): number[] {
  return invertAffine(texToWorld(grid, worldFromGrid));
}

/** Centre and bounding-sphere radius of a grid in world mm. */
export function gridBounds(grid: Grid): { center: [number, number, number]; radius: number } {
  const t = texToWorld(grid);
  const p = (u: number, v: number, w: number) => [
    t[0]! * u + t[1]! * v + t[2]! * w + t[3]!,
    t[4]! * u + t[5]! * v + t[6]! * w + t[7]!,
    t[8]! * u + t[9]! * v + t[10]! * w + t[11]!,
  ];
  const a = p(0, 0, 0),
    b = p(1, 1, 1);
  const center: [number, number, number] = [
    (a[0]! + b[0]!) / 2,
    (a[1]! + b[1]!) / 2,
    (a[2]! + b[2]!) / 2,
  ];
  let radius = 0;
  for (const u of [0, 1])
    for (const v of [0, 1])
      for (const w of [0, 1]) {
        const q = p(u, v, w);
        radius = Math.max(
          radius,
          Math.hypot(q[0]! - center[0], q[1]! - center[1], q[2]! - center[2]),
        );
      }
  return { center, radius };
}
