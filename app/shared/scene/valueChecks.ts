/**
 * The scene's shared value checks: the shapes a field's value must have beyond its type (a
 * pose, clip planes, a lookup table's points, the rims' landmarks), finite and in range. Pure.
 */
import type { LutPoint } from '../render/lut.ts';
import { RIM_IDS, type PlacedLandmark, type RimLandmarks } from '../plan/rims.ts';

export type V3 = [number, number, number];
export type Quat = [number, number, number, number];
export type ClipPlane = [number, number, number, number];
export interface CropBox {
  min: V3;
  max: V3;
}
/** World coordinates of anything in the scene, mm. */
const COORD_MM = 1e5;
export const finiteIn = (v: unknown, lo: number, hi: number): v is number =>
  typeof v === 'number' && Number.isFinite(v) && v >= lo && v <= hi;
export const isV3 = (v: unknown, lo = -COORD_MM, hi = COORD_MM): v is V3 =>
  Array.isArray(v) && v.length === 3 && v.every((x) => finiteIn(x, lo, hi));

export const MAX_CLIP_PLANES = 6;
export const MAX_LUT_POINTS = 32;

/** The device pose as one value [px, py, pz, qx, qy, qz, qw]: a drag commits one item. */
export const isPose = (v: unknown): v is number[] =>
  Array.isArray(v) &&
  v.length === 7 &&
  v.slice(0, 3).every((x) => finiteIn(x, -COORD_MM, COORD_MM)) &&
  v.slice(3).every((x) => finiteIn(x, -1, 1)) &&
  Math.hypot(...(v.slice(3) as number[])) > 1e-6;
export const isClipPlanes = (v: unknown): v is ClipPlane[] =>
  Array.isArray(v) &&
  v.length <= MAX_CLIP_PLANES &&
  v.every(
    (p: unknown) =>
      Array.isArray(p) &&
      p.length === 4 &&
      p.every((x) => finiteIn(x, -1e6, 1e6)) &&
      Math.hypot(p[0] as number, p[1] as number, p[2] as number) > 1e-9,
  );
export const isLutPoints = (v: unknown): v is LutPoint[] =>
  Array.isArray(v) &&
  v.length >= 1 &&
  v.length <= MAX_LUT_POINTS &&
  v.every(
    (p) =>
      !!p &&
      typeof p === 'object' &&
      Object.keys(p as object).length === 5 &&
      ['x', 'r', 'g', 'b', 'a'].every((k) => finiteIn((p as Record<string, unknown>)[k], 0, 1)),
  );

export const isLandmarks = (v: unknown): v is RimLandmarks =>
  !!v &&
  typeof v === 'object' &&
  !Array.isArray(v) &&
  Object.entries(v as object).every(
    ([k, l]) =>
      (RIM_IDS as readonly string[]).includes(k) &&
      !!l &&
      typeof l === 'object' &&
      Object.keys(l as object).length === 2 &&
      Number.isInteger((l as PlacedLandmark).phase) &&
      finiteIn((l as PlacedLandmark).phase, 0, 255) &&
      Array.isArray((l as PlacedLandmark).world) &&
      (l as PlacedLandmark).world.length === 3 &&
      (l as PlacedLandmark).world.every((x) => finiteIn(x, -1e5, 1e5)),
  );
