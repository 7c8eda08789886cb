/**
 * Signed distance model of an Amplatzer-type septal occluder, in float64 — the twin of
 * shaders/chunks/occluder_pars_fragment.glsl, used by the CPU reference, picking and tests.
 * Local frame: +z is the device axis from the right atrium into the left atrium, the origin the
 * waist centre, millimetres. Negative inside. Primitives are exact SDFs (Quílez,
 * "distance functions"); smooth union uses the quadratic polynomial smin, a convex blend of the
 * two distances, so the result stays 1-Lipschitz and sphere tracing never oversteps.
 */
import type { V3 } from '../math/vec3.ts';
import type { OccluderSize } from './catalogue.ts';

export function sdCappedCylinder(
  x: number,
  y: number,
  z: number,
  radius: number,
  halfHeight: number,
): number {
  const dx = Math.hypot(x, y) - radius,
    dz = Math.abs(z) - halfHeight;
  return Math.min(Math.max(dx, dz), 0) + Math.hypot(Math.max(dx, 0), Math.max(dz, 0));
}

/** A disc with rounded rim: radius to the rim's outside, half thickness h, rim rounding r ≤ h. */
export function sdRoundedCylinder(
  x: number,
  y: number,
  z: number,
  radius: number,
  halfHeight: number,
  rounding: number,
): number {
  const r = Math.max(0, Math.min(rounding, halfHeight, radius));
  const dx = Math.hypot(x, y) - radius + r,
    dz = Math.abs(z) - halfHeight + r;
  return Math.min(Math.max(dx, dz), 0) + Math.hypot(Math.max(dx, 0), Math.max(dz, 0)) - r;
}

export function sdTorus(x: number, y: number, z: number, major: number, minor: number): number {
  return Math.hypot(Math.hypot(x, y) - major, z) - minor;
}

/** Round cone along +z from a sphere of radius r1 at z = 0 to one of radius r2 at z = h. */
export function sdRoundCone(
  x: number,
  y: number,
  z: number,
  r1: number,
  r2: number,
  h: number,
): number {
  const b = (r1 - r2) / h;
  const a = Math.sqrt(Math.max(0, 1 - b * b));
  const qx = Math.hypot(x, y),
    qy = z;
  const k = -qx * b + qy * a; // dot(q, vec2(-b, a))
  if (k < 0) return Math.hypot(qx, qy) - r1;
  if (k > a * h) return Math.hypot(qx, qy - h) - r2;
  return qx * a + qy * b - r1;
}

/** Quadratic smooth minimum with blend width k mm; k ≤ 0 is the plain minimum (no 0/0). */
export function smoothUnion(a: number, b: number, k: number): number {
  if (!(k > 0)) return Math.min(a, b);
  const h = Math.max(k - Math.abs(a - b), 0) / k;
  return Math.min(a, b) - h * h * k * 0.25;
}
export const subtract = (a: number, b: number): number => Math.max(a, -b);
export const intersect = (a: number, b: number): number => Math.max(a, b);

export interface OccluderShape {
  size: OccluderSize;
  /** Disc thickness, mm (wire mesh discs: about 2 mm). */
  discThicknessMm: number;
  /** Blend width of the waist into the discs, mm. */
  smoothingMm: number;
  cableAttached: boolean;
  /** Length of delivery cable drawn, mm. */
  cableLengthMm: number;
}

export const DEFAULT_SHAPE_PARAMS = {
  discThicknessMm: 2,
  smoothingMm: 1.5,
  cableLengthMm: 70,
} as const;

/** Derived dimensions shared by the GLSL and CPU versions (so both read the same numbers). */
export function occluderDimensions(s: OccluderShape) {
  const half = s.size.waistLengthMm / 2;
  const t = s.discThicknessMm;
  return {
    waistRadius: s.size.waistDiameterMm / 2,
    waistHalf: half + t / 2, // the waist runs into both discs
    laRadius: s.size.laDiscDiameterMm / 2,
    raRadius: s.size.raDiscDiameterMm / 2,
    discHalf: t / 2,
    laCenter: half + t / 2,
    raCenter: -half - t / 2,
    hubRadius: 1.6,
    hubHalf: 1.2,
    hubCenter: -half - t - 1.2, // the RA hub, where the cable screws in
    laHubCenter: half + t + 0.6,
    screwRadius: 0.8,
    screwHalf: 1.5,
    screwCenter: -half - t - 2.4 - 1.5,
    cableRadius: 0.65,
    cableHalf: s.cableLengthMm / 2,
    cableCenter: -half - t - 2.4 - 3 - s.cableLengthMm / 2,
    smoothing: s.smoothingMm,
  };
}

/** Radius of a sphere about the waist centre (local, before scale) that holds the whole device. */
export function occluderBoundRadius(s: OccluderShape): number {
  const d = occluderDimensions(s);
  const zMax = d.laHubCenter - 0.6 + 1.2 + 0.9;
  const zMin = s.cableAttached ? d.cableCenter - d.cableHalf : d.screwCenter - d.screwHalf;
  return Math.hypot(Math.max(d.laRadius, d.raRadius), Math.max(zMax, -zMin)) + d.smoothing + 1;
}

export type Part = 'laDisc' | 'raDisc' | 'waist' | 'hub' | 'screw' | 'cable';

export type OccluderDimensions = ReturnType<typeof occluderDimensions>;

/** The order of occluderDimensions() in the shader's uOccDims[18]. */
export const DIMENSION_ORDER = [
  'waistRadius',
  'waistHalf',
  'laRadius',
  'raRadius',
  'discHalf',
  'laCenter',
  'raCenter',
  'hubRadius',
  'hubHalf',
  'hubCenter',
  'laHubCenter',
  'screwRadius',
  'screwHalf',
  'screwCenter',
  'cableRadius',
  'cableHalf',
  'cableCenter',
  'smoothing',
] as const satisfies readonly (keyof OccluderDimensions)[];

export function dimensionsFromArray(a: readonly number[]): OccluderDimensions {
  return Object.fromEntries(DIMENSION_ORDER.map((k, i) => [k, a[i]!])) as OccluderDimensions;
}

/** Distances to each part in the local frame (for tests and picking). */
export function partDistances(p: V3, s: OccluderShape): Record<Part, number> {
  return partDistancesFromDims(p, occluderDimensions(s), s.cableAttached);
}

export function partDistancesFromDims(
  p: V3,
  d: OccluderDimensions,
  cableAttached: boolean,
): Record<Part, number> {
  const [x, y, z] = p;
  // The screw: a threaded stub, a cylinder with two thread rings, less a socket bore.
  const screwCore = sdCappedCylinder(x, y, z - d.screwCenter, d.screwRadius, d.screwHalf);
  const threads = Math.min(
    sdTorus(x, y, z - d.screwCenter - 0.6, d.screwRadius, 0.25),
    sdTorus(x, y, z - d.screwCenter + 0.6, d.screwRadius, 0.25),
  );
  const screw = subtract(
    Math.min(screwCore, threads),
    sdCappedCylinder(x, y, z - d.screwCenter + d.screwHalf, 0.35, 0.8),
  );
  return {
    laDisc: sdRoundedCylinder(x, y, z - d.laCenter, d.laRadius, d.discHalf, d.discHalf),
    raDisc: sdRoundedCylinder(x, y, z - d.raCenter, d.raRadius, d.discHalf, d.discHalf),
    waist: sdCappedCylinder(x, y, z, d.waistRadius, d.waistHalf),
    // Hubs: round cones tapering away from the discs.
    hub: Math.min(
      sdRoundCone(
        x,
        y,
        -(z - d.hubCenter - d.hubHalf),
        d.hubRadius,
        d.hubRadius * 0.8,
        2 * d.hubHalf,
      ),
      sdRoundCone(x, y, z - d.laHubCenter + 0.6, 1.2, 0.9, 1.2),
    ),
    screw,
    cable: cableAttached
      ? sdCappedCylinder(x, y, z - d.cableCenter, d.cableRadius, d.cableHalf)
      : Infinity,
  };
}

/** The whole device in its local frame. */
export function occluderSdfLocal(p: V3, s: OccluderShape): number {
  return occluderSdfFromDims(p, occluderDimensions(s), s.cableAttached);
}

export function occluderSdfFromDims(p: V3, d: OccluderDimensions, cableAttached: boolean): number {
  const q = partDistancesFromDims(p, d, cableAttached);
  const body = smoothUnion(smoothUnion(q.waist, q.laDisc, d.smoothing), q.raDisc, d.smoothing);
  return Math.min(body, q.hub, q.screw, q.cable);
}

export interface OccluderPose {
  /** Waist centre, world mm. */
  position: V3;
  /** Unit quaternion [x, y, z, w] rotating the local frame into the world. */
  rotation: [number, number, number, number];
  /** The seed's continuous size control φ ∈ [0, 1.5]: uniform scale about the waist centre. */
  scale: number;
}

/** Rotate v by the inverse of unit quaternion q. */
export function rotateInverse(q: readonly number[], v: V3): V3 {
  const [qx, qy, qz, qw] = [-q[0]!, -q[1]!, -q[2]!, q[3]!];
  // t = 2 · cross(q.xyz, v); v' = v + w·t + cross(q.xyz, t)
  const tx = 2 * (qy * v[2] - qz * v[1]),
    ty = 2 * (qz * v[0] - qx * v[2]),
    tz = 2 * (qx * v[1] - qy * v[0]);
  return [
    v[0] + qw * tx + (qy * tz - qz * ty),
    v[1] + qw * ty + (qz * tx - qx * tz),
    v[2] + qw * tz + (qx * ty - qy * tx),
  ];
}

/** World-space SDF: φ · f(R⁻¹(p − c) / φ) stays 1-Lipschitz for any φ > 0. */
export function occluderSdf(p: V3, pose: OccluderPose, s: OccluderShape): number {
  const phi = Math.max(pose.scale, 1e-3);
  const l = rotateInverse(pose.rotation, [
    p[0] - pose.position[0],
    p[1] - pose.position[1],
    p[2] - pose.position[2],
  ]);
  return phi * occluderSdfLocal([l[0] / phi, l[1] / phi, l[2] / phi], s);
}

/** Surface normal by central differences, with a guard where the gradient vanishes. */
export function occluderNormal(p: V3, pose: OccluderPose, s: OccluderShape, h = 1e-3): V3 {
  const f = (x: number, y: number, z: number) => occluderSdf([x, y, z], pose, s);
  const g: V3 = [
    f(p[0] + h, p[1], p[2]) - f(p[0] - h, p[1], p[2]),
    f(p[0], p[1] + h, p[2]) - f(p[0], p[1] - h, p[2]),
    f(p[0], p[1], p[2] + h) - f(p[0], p[1], p[2] - h),
  ];
  const l = Math.hypot(...g);
  return l > 1e-12 ? [g[0] / l, g[1] / l, g[2] / l] : [0, 0, 1];
}

export interface Hit {
  t: number;
  point: V3;
  steps: number;
}

/**
 * Sphere tracing along o + t·d (d unit) within [t0, t1], at most maxSteps, stopping when the
 * distance falls under eps(t) = max(epsilon, ½ · t · pixelAngle): half the pixel's footprint at
 * that depth, so far surfaces converge in as few steps as near ones look sharp.
 */
export function raymarchOccluder(
  o: V3,
  d: V3,
  t0: number,
  t1: number,
  pose: OccluderPose,
  s: OccluderShape,
  maxSteps: number,
  epsilon: number,
  pixelAngle: number,
): Hit | null {
  let t = Math.max(t0, 0);
  for (let i = 0; i < maxSteps && t <= t1; i++) {
    const p: V3 = [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
    const dist = occluderSdf(p, pose, s);
    if (!Number.isFinite(dist)) return null;
    if (dist < Math.max(epsilon, 0.5 * t * pixelAngle)) return { t, point: p, steps: i + 1 };
    t += dist;
  }
  return null;
}
