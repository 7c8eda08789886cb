/**
 * Picking on the anatomy with the CPU twin of the ray integral: the point a user means when they
 * click the volume (the caliper, comment anchors, the pointer shared with colleagues). Pure.
 */
import type { Vec3 } from '../math/vec3.ts';
import { renderPixel, type ReferenceScene } from './cpuRaycast.ts';

/** Below this accumulated opacity a ray shows (almost) nothing: no surface to pick. */
export const MIN_PICK_ALPHA = 0.1;

/**
 * The anatomy surface under a pixel: where the ray's accumulated opacity first reaches `alpha`
 * (what the user sees as the surface), in world mm. A translucent view (a blood-pool table, the
 * views where the defect shows) may never reach it: then the point where the ray has half of
 * the opacity it ends with, if that is at least MIN_PICK_ALPHA; null where the ray stays
 * (almost) transparent.
 */
export function pickSurface(
  s: ReferenceScene,
  x: number,
  y: number,
  alpha = 0.5,
): { t: number; point: Vec3 } | null {
  const surface: { alpha: number; t: number; dir?: Vec3; final?: number } = { alpha, t: -1 };
  renderPixel(s, x, y, surface);
  if (surface.t < 0 && (surface.final ?? 0) >= MIN_PICK_ALPHA) {
    surface.alpha = surface.final! / 2;
    renderPixel(s, x, y, surface);
  }
  if (surface.t < 0 || !surface.dir) return null;
  const c = s.cameraPosition,
    d = surface.dir;
  return {
    t: surface.t,
    point: [c[0] + d[0] * surface.t, c[1] + d[1] * surface.t, c[2] + d[2] * surface.t],
  };
}
