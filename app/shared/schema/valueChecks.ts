/**
 * The scene's shared value checks: the shapes a field's value must have beyond its type (a
 * pose, clip planes, a lookup table's points, the rims' landmarks), finite and in range. Pure.
 */
import type { V3 } from '../math/vec3.ts';
import { MAX_PHASES } from './limits.ts';
import type { LutPoint } from './lutPresets.ts';
import { RIM_IDS, type PlacedLandmark, type RimLandmarks } from './rims.ts';

export type Quat = [number, number, number, number];
export type ClipPlane = [number, number, number, number];
export interface CropBox {
  min: V3;
  max: V3;
}
/**
 * World coordinates of anything in the scene, mm: a device position, a comment's anchor, a
 * landmark, a pointer, a camera. A coordinate is valid when |x| ≤ this.
 */
export const MAX_COORD_MM = 1e5;
/** MAX_COORD_MM as the messages write it ("1e5"). */
export const MAX_COORD_TEXT = MAX_COORD_MM.toExponential().replace('+', '');
/** The largest MR phase index: a placed landmark's phase, the importer's end-diastolic phase. */
export const MAX_PHASE_INDEX = MAX_PHASES - 1;
export const finiteIn = (v: unknown, lo: number, hi: number): v is number =>
  typeof v === 'number' && Number.isFinite(v) && v >= lo && v <= hi;
export const isV3 = (v: unknown, lo = -MAX_COORD_MM, hi = MAX_COORD_MM): v is V3 =>
  Array.isArray(v) && v.length === 3 && v.every((x) => finiteIn(x, lo, hi));

export const MAX_CLIP_PLANES = 6;
export const MAX_LUT_POINTS = 32;

/**
 * How large a pose's rotation components may be, by where the pose comes from. Each is a
 * quaternion that normalises to a unit one (its norm is checked to be non-zero); the bound only
 * says how far from unit length it may arrive.
 */
export const POSE_ROTATION_BOUND = {
  /** In the document: the writer stores it normalised, so each component is within ±1. */
  stored: 1,
  /** A peer's pose mid-drag (presence): its sender's, normalised there; a loose bound. */
  presence: 2,
  /** Handed to the writer (or the panel's edit that goes to it), which normalises it. */
  written: 1e3,
} as const;

/**
 * The one device-pose check, which every path a pose comes in by calls — the document's reader
 * (through `isPose`) and writer, a peer's presence, the occluder panel's edits: the position
 * three finite numbers with |x| ≤ MAX_COORD_MM, the rotation four finite numbers with
 * |x| ≤ `rotationBound` and a non-zero norm. Returns the half that fails first (position, then
 * rotation), or null when the pose is valid.
 */
export function poseProblem(
  position: unknown,
  rotation: unknown,
  rotationBound: number = POSE_ROTATION_BOUND.stored,
): 'position' | 'rotation' | null {
  if (!isV3(position)) return 'position';
  const rotationOk =
    Array.isArray(rotation) &&
    rotation.length === 4 &&
    rotation.every((x) => finiteIn(x, -rotationBound, rotationBound)) &&
    Math.hypot(...(rotation as number[])) > 1e-6;
  return rotationOk ? null : 'rotation';
}

/** The device pose as the document stores it, one value [px, py, pz, qx, qy, qz, qw]: a drag commits one item. */
export const isPose = (v: unknown): v is number[] =>
  Array.isArray(v) && v.length === 7 && poseProblem(v.slice(0, 3), v.slice(3)) === null;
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
      finiteIn((l as PlacedLandmark).phase, 0, MAX_PHASE_INDEX) &&
      isV3((l as PlacedLandmark).world),
  );
