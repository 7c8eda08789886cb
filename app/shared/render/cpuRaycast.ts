/**
 * Float64 CPU reference of the volume ray integral in shaders/volume.frag.glsl: same ray–box
 * intersection, sample positions, trilinear sampling (clamp to edge), LUT lookup with linear
 * filtering, opacity correction and front-to-back compositing with early termination.
 * It is the oracle for the GPU image tests and, later, the accuracy-versus-time tables.
 */
import { transformDirection, transformPoint, type Mat4, type Vec3 } from '../math/mat4.ts';

export interface ReferenceParams {
  width: number;
  height: number;
  /** Inverse of projection · view, row-major. */
  invViewProj: Mat4;
  cameraPosition: Vec3;
  worldToTex: Mat4;
  volume: Uint8Array;
  dims: readonly [number, number, number];
  /** 256 × 4 RGBA8 entries. */
  lut: Uint8Array;
  stepMm: number;
  refStepMm: number;
  maxSteps: number;
  brightness: number;
  background: Vec3;
}

/** Trilinear sample of a uint8 volume at texture coordinates p, as GL_LINEAR with CLAMP_TO_EDGE. */
export function sampleTrilinear(
  vol: Uint8Array,
  dims: readonly [number, number, number],
  p: Vec3,
): number {
  const [nx, ny, nz] = dims;
  const u = Math.min(Math.max(p[0] * nx - 0.5, 0), nx - 1);
  const v = Math.min(Math.max(p[1] * ny - 0.5, 0), ny - 1);
  const w = Math.min(Math.max(p[2] * nz - 0.5, 0), nz - 1);
  const i0 = Math.floor(u),
    j0 = Math.floor(v),
    k0 = Math.floor(w);
  const i1 = Math.min(i0 + 1, nx - 1),
    j1 = Math.min(j0 + 1, ny - 1),
    k1 = Math.min(k0 + 1, nz - 1);
  const fx = u - i0,
    fy = v - j0,
    fz = w - k0;
  const at = (i: number, j: number, k: number) => vol[(k * ny + j) * nx + i]!;
  const c00 = at(i0, j0, k0) * (1 - fx) + at(i1, j0, k0) * fx;
  const c10 = at(i0, j1, k0) * (1 - fx) + at(i1, j1, k0) * fx;
  const c01 = at(i0, j0, k1) * (1 - fx) + at(i1, j0, k1) * fx;
  const c11 = at(i0, j1, k1) * (1 - fx) + at(i1, j1, k1) * fx;
  const c0 = c00 * (1 - fy) + c10 * fy;
  const c1 = c01 * (1 - fy) + c11 * fy;
  return (c0 * (1 - fz) + c1 * fz) / 255;
}

/** LUT lookup with linear filtering between entries, as the GPU samples the LUT texture. */
export function classify(lut: Uint8Array, value: number, out: number[]): void {
  const x = Math.min(Math.max(value, 0), 1) * 255;
  const i0 = Math.floor(x),
    i1 = Math.min(i0 + 1, 255),
    f = x - i0;
  for (let c = 0; c < 4; c++) out[c] = (lut[i0 * 4 + c]! * (1 - f) + lut[i1 * 4 + c]! * f) / 255;
}

/** Entry/exit distances of a ray with the unit box (x > y when it misses), as intersectUnitBox. */
export function intersectUnitBox(o: Vec3, d: Vec3): [number, number] {
  let tMin = -Infinity,
    tMax = Infinity;
  for (let a = 0; a < 3; a++) {
    const dir = Math.abs(d[a]!) < 1e-30 ? 1e-30 : d[a]!;
    const t0 = (0 - o[a]!) / dir,
      t1 = (1 - o[a]!) / dir;
    tMin = Math.max(tMin, Math.min(t0, t1));
    tMax = Math.min(tMax, Math.max(t0, t1));
  }
  return [tMin, tMax];
}

/** Colour of one pixel (x, y from the bottom-left, GL convention), RGBA in [0, 1]. */
export function renderPixel(
  p: ReferenceParams,
  x: number,
  y: number,
): [number, number, number, number] {
  const ndcX = ((x + 0.5) / p.width) * 2 - 1;
  const ndcY = ((y + 0.5) / p.height) * 2 - 1;
  const far = unproject(p.invViewProj, ndcX, ndcY, 1);
  const c = p.cameraPosition;
  const dw = [far[0] - c[0], far[1] - c[1], far[2] - c[2]];
  const len = Math.hypot(dw[0]!, dw[1]!, dw[2]!);
  const dirWorld: Vec3 = [dw[0]! / len, dw[1]! / len, dw[2]! / len];
  const o = transformPoint(p.worldToTex, c);
  const d = transformDirection(p.worldToTex, dirWorld);
  const [t0, tFar] = intersectUnitBox(o, d);
  const tNear = Math.max(t0, 0);
  let r = 0,
    g = 0,
    b = 0,
    a = 0;
  const s = [0, 0, 0, 0];
  if (tNear < tFar) {
    const exponent = p.stepMm / p.refStepMm;
    for (let i = 0; i < p.maxSteps; i++) {
      const t = tNear + (i + 0.5) * p.stepMm;
      if (t >= tFar) break;
      const v = sampleTrilinear(p.volume, p.dims, [
        o[0] + d[0] * t,
        o[1] + d[1] * t,
        o[2] + d[2] * t,
      ]);
      classify(p.lut, v, s);
      const alpha = 1 - Math.pow(1 - Math.min(1, Math.max(0, s[3]!)), exponent);
      const w = (1 - a) * alpha;
      r += w * s[0]! * p.brightness;
      g += w * s[1]! * p.brightness;
      b += w * s[2]! * p.brightness;
      a += w;
      if (a >= 0.99) break;
    }
  }
  return [
    r + (1 - a) * p.background[0],
    g + (1 - a) * p.background[1],
    b + (1 - a) * p.background[2],
    1,
  ];
}

function unproject(inv: Mat4, x: number, y: number, z: number): [number, number, number] {
  const X = inv[0]! * x + inv[1]! * y + inv[2]! * z + inv[3]!;
  const Y = inv[4]! * x + inv[5]! * y + inv[6]! * z + inv[7]!;
  const Z = inv[8]! * x + inv[9]! * y + inv[10]! * z + inv[11]!;
  const W = inv[12]! * x + inv[13]! * y + inv[14]! * z + inv[15]!;
  return [X / W, Y / W, Z / W];
}

/** Whole image, rows from the bottom (as gl.readPixels returns them), RGBA8. */
export function renderReference(p: ReferenceParams): Uint8Array {
  const out = new Uint8Array(p.width * p.height * 4);
  for (let y = 0; y < p.height; y++)
    for (let x = 0; x < p.width; x++) {
      const px = renderPixel(p, x, y);
      for (let c = 0; c < 4; c++)
        out[(y * p.width + x) * 4 + c] = Math.round(Math.min(1, Math.max(0, px[c]!)) * 255);
    }
  return out;
}
