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

/**
 * Where a plane [nx, ny, nz, d] (n·p + d = 0) cuts a grid's box: the polygon's corners in world
 * mm, in order around it (empty when the plane misses the box). The clip planes are drawn so.
 */
export function planeBoxPolygon(grid: Grid, plane: readonly number[]): [number, number, number][] {
  const t = texToWorld(grid);
  const p = (u: number, v: number, w: number): [number, number, number] => [
    t[0]! * u + t[1]! * v + t[2]! * w + t[3]!,
    t[4]! * u + t[5]! * v + t[6]! * w + t[7]!,
    t[8]! * u + t[9]! * v + t[10]! * w + t[11]!,
  ];
  const [nx, ny, nz, d] = plane as [number, number, number, number];
  const f = (q: [number, number, number]) => nx * q[0] + ny * q[1] + nz * q[2] + d;
  const corners = [0, 1, 2, 3, 4, 5, 6, 7].map((c) => p(c & 1, (c >> 1) & 1, (c >> 2) & 1));
  const out: [number, number, number][] = [];
  for (let a = 0; a < 8; a++)
    for (const bit of [1, 2, 4]) {
      const b = a | bit;
      if (b === a) continue;
      const fa = f(corners[a]!),
        fb = f(corners[b]!);
      if (fa < 0 === fb < 0 || fa === fb) continue;
      const s = fa / (fa - fb);
      out.push(
        corners[a]!.map((x, i) => x + s * (corners[b]![i]! - x)) as [number, number, number],
      );
    }
  if (out.length < 3) return [];
  // Order by angle about the centroid, in the plane's own axes.
  const c = [0, 1, 2].map((i) => out.reduce((s, q) => s + q[i]!, 0) / out.length);
  const n = [nx, ny, nz];
  const e1 = Math.abs(nx) < 0.9 ? [0, -nz, ny] : [-ny, nx, 0];
  const l1 = Math.hypot(...e1);
  const u = e1.map((x) => x / l1);
  const v = [
    n[1]! * u[2]! - n[2]! * u[1]!,
    n[2]! * u[0]! - n[0]! * u[2]!,
    n[0]! * u[1]! - n[1]! * u[0]!,
  ];
  const ang = (q: number[]) => {
    const w = q.map((x, i) => x - c[i]!);
    return Math.atan2(
      w[0]! * v[0]! + w[1]! * v[1]! + w[2]! * v[2]!,
      w[0]! * u[0]! + w[1]! * u[1]! + w[2]! * u[2]!,
    );
  };
  return out.sort((a, b) => ang(a) - ang(b));
}
