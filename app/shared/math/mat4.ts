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

/** Determinant of the upper-left 3×3 block (the affine part). */
export function det3(m: Mat4): number {
  const a = m[0]!,
    b = m[1]!,
    c = m[2]!;
  const d = m[4]!,
    e = m[5]!,
    f = m[6]!;
  const g = m[8]!,
    h = m[9]!,
    i = m[10]!;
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
  const a = m[0]!,
    b = m[1]!,
    c = m[2]!;
  const d = m[4]!,
    e = m[5]!,
    f = m[6]!;
  const g = m[8]!,
    h = m[9]!,
    i = m[10]!;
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
  return [
    inv[0]!,
    inv[1]!,
    inv[2]!,
    -(inv[0]! * tx + inv[1]! * ty + inv[2]! * tz),
    inv[3]!,
    inv[4]!,
    inv[5]!,
    -(inv[3]! * tx + inv[4]! * ty + inv[5]! * tz),
    inv[6]!,
    inv[7]!,
    inv[8]!,
    -(inv[6]! * tx + inv[7]! * ty + inv[8]! * tz),
    0,
    0,
    0,
    1,
  ];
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
