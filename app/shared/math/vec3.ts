/**
 * 3-vectors, written once: the tuple types and the small helpers every module used to redefine.
 * Float64, and each helper keeps the operation order its copies had (component by component,
 * left to right), because the CPU reference raycaster and the plan's measures are oracles
 * compared bit for bit and to GPU images: a reordered sum would move their results.
 */

/** A point or a direction, world mm unless said otherwise. */
export type V3 = [number, number, number];
/** A 3-vector only read (what the helpers take, so a literal or a frozen tuple passes). */
export type Vec3 = readonly [number, number, number];

export const add = (a: Vec3, b: Vec3): V3 => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
/** a + b·s: a point moved along a direction. */
export const addScaled = (a: Vec3, b: Vec3, s: number): V3 => [
  a[0] + b[0] * s,
  a[1] + b[1] * s,
  a[2] + b[2] * s,
];
export const sub = (a: Vec3, b: Vec3): V3 => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const scale = (a: Vec3, s: number): V3 => [a[0] * s, a[1] * s, a[2] * s];
export const dot = (a: Vec3, b: Vec3): number => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a: Vec3, b: Vec3): V3 => [
  a[1] * b[2] - a[2] * b[1],
  a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0],
];
/** Euclidean length. */
export const norm = (a: Vec3): number => Math.hypot(a[0], a[1], a[2]);
/** a / |a| (the zero vector gives NaNs: callers that may pass one use normalizeOrZero). */
export function normalize(a: Vec3): V3 {
  const l = norm(a);
  return [a[0] / l, a[1] / l, a[2] / l];
}
/** a / |a|, and the zero vector stays zero. */
export function normalizeOrZero(a: Vec3): V3 {
  const l = norm(a) || 1;
  return [a[0] / l, a[1] / l, a[2] / l];
}
