/**
 * Float64 4×4 affine matrices, row-major (m[r * 4 + c]), as written in study manifests.
 * Pure functions; no allocation in the hot helpers except where a result is returned.
 * 3-vectors and their helpers are ./vec3.ts's.
 */
import type { Vec3 } from './vec3.ts';

export type Mat4 = readonly number[];

export function identity(): number[] {
  return [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}

export function multiply(a: Mat4, b: Mat4): number[] {
  const out = new Array<number>(16).fill(0);
  for (let r = 0; r < 4; r++)
    for (let c = 0; c < 4; c++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[r * 4 + k]! * b[k * 4 + c]!;
      out[r * 4 + c] = s;
    }
  return out;
}

export function transformPoint(m: Mat4, p: Vec3): [number, number, number] {
  const [x, y, z] = p;
  return [
    m[0]! * x + m[1]! * y + m[2]! * z + m[3]!,
    m[4]! * x + m[5]! * y + m[6]! * z + m[7]!,
    m[8]! * x + m[9]! * y + m[10]! * z + m[11]!,
  ];
}

export function transformDirection(m: Mat4, d: Vec3): [number, number, number] {
  const [x, y, z] = d;
  return [
    m[0]! * x + m[1]! * y + m[2]! * z,
    m[4]! * x + m[5]! * y + m[6]! * z,
    m[8]! * x + m[9]! * y + m[10]! * z,
  ];
}

/** The upper-left 3×3 block (the affine part), row by row. */
function block3(m: Mat4): [number, number, number, number, number, number, number, number, number] {
  return [m[0]!, m[1]!, m[2]!, m[4]!, m[5]!, m[6]!, m[8]!, m[9]!, m[10]!];
}

/** Determinant of the upper-left 3×3 block (the affine part). */
export function det3(m: Mat4): number {
  const [a, b, c, d, e, f, g, h, i] = block3(m);
  return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
}

/** Inverse of an affine matrix (last row 0 0 0 1). Throws on a singular or non-affine matrix. */
export function invertAffine(m: Mat4): number[] {
  const det = det3(m);
  const scale = Math.max(
    Math.abs(m[0]!) + Math.abs(m[1]!) + Math.abs(m[2]!),
    Math.abs(m[4]!) + Math.abs(m[5]!) + Math.abs(m[6]!),
    Math.abs(m[8]!) + Math.abs(m[9]!) + Math.abs(m[10]!),
  );
  if (!Number.isFinite(det) || Math.abs(det) <= 1e-12 * scale * scale * scale || scale === 0) {
    throw new Error('matrix is singular');
  }
  if (m[12] !== 0 || m[13] !== 0 || m[14] !== 0 || m[15] !== 1) {
    throw new Error('matrix is not affine (last row must be 0 0 0 1)');
  }
  const [a, b, c, d, e, f, g, h, i] = block3(m);
  const inv = [
    (e * i - f * h) / det,
    (c * h - b * i) / det,
    (b * f - c * e) / det,
    (f * g - d * i) / det,
    (a * i - c * g) / det,
    (c * d - a * f) / det,
    (d * h - e * g) / det,
    (b * g - a * h) / det,
    (a * e - b * d) / det,
  ];
  const tx = m[3]!,
    ty = m[7]!,
    tz = m[11]!;
  // Row r of the inverse: the inverted block's row, then minus that row applied to the translation.
  const row = (r: number): number[] => {
    const [p, q, s] = [inv[r * 3]!, inv[r * 3 + 1]!, inv[r * 3 + 2]!];
    return [p, q, s, -(p * tx + q * ty + s * tz)];
  };
  return [...row(0), ...row(1), ...row(2), 0, 0, 0, 1];
}

/** Column lengths of the affine block: the voxel spacing a voxel→world matrix implies. */
export function columnNorms(m: Mat4): [number, number, number] {
  const n = (c: number) => Math.hypot(m[c]!, m[4 + c]!, m[8 + c]!);
  return [n(0), n(1), n(2)];
}

/** Rigid transform from Euler angles (radians, applied X then Y then Z) and a translation. */
export function rigid(rx: number, ry: number, rz: number, t: Vec3): number[] {
  const [cx, sx, cy, sy, cz, sz] = [
    Math.cos(rx),
    Math.sin(rx),
    Math.cos(ry),
    Math.sin(ry),
    Math.cos(rz),
    Math.sin(rz),
  ];
  // R = Rz · Ry · Rx
  return [
    cz * cy,
    cz * sy * sx - sz * cx,
    cz * sy * cx + sz * sx,
    t[0],
    sz * cy,
    sz * sy * sx + cz * cx,
    sz * sy * cx - cz * sx,
    t[1],
    -sy,
    cy * sx,
    cy * cx,
    t[2],
    0,
    0,
    0,
    1,
  ];
}
