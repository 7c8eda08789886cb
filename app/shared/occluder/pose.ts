/** The device's orientation: a unit quaternion from the axis its discs stand on. Pure. */
import type { V3 } from '../math/vec3.ts';

/** Quaternion [x, y, z, w] turning local +z onto the unit axis a. */
export function axisToQuaternion(a: V3): [number, number, number, number] {
  const dot = a[2];
  if (dot < -0.999999) return [1, 0, 0, 0];
  const q: [number, number, number, number] = [-a[1], a[0], 0, 1 + dot]; // cross(z, a), 1 + z·a
  const l = Math.hypot(...q);
  return [q[0] / l, q[1] / l, q[2] / l, q[3] / l];
}

/** The unit axis a quaternion [x, y, z, w] turns local +z onto (the inverse of the above). */
export function quaternionToAxis(q: readonly number[]): V3 {
  const [x, y, z, w] = q as [number, number, number, number];
  return [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)];
}
