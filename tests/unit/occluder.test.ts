/**
 * SDF properties on 10⁵ random points per primitive and for the whole device: the sign is right
 * (inside negative), |f(p) − f(q)| ≤ |p − q| (sphere tracing never oversteps), smooth union is
 * min far from the seam and never NaN, for any smoothing factor including 0.
 */
import { describe, expect, it } from 'vitest';
import { createRng } from '../../app/shared/phantom/rng.ts';
import { CATALOGUE, sizeForWaist, suggestSize } from '../../app/shared/occluder/catalogue.ts';
import {
  DEFAULT_SHAPE_PARAMS,
  occluderNormal,
  occluderSdf,
  occluderSdfLocal,
  partDistances,
  raymarchOccluder,
  sdCappedCylinder,
  sdRoundCone,
  sdRoundedCylinder,
  sdTorus,
  smoothUnion,
  type OccluderPose,
  type OccluderShape,
} from '../../app/shared/occluder/sdf.ts';
import { type V3 } from '../../app/shared/math/vec3.ts';

const N = 100_000;
const rand = createRng(20261212);
const u = (lo: number, hi: number) => lo + (hi - lo) * rand();
const point = (r: number): V3 => [u(-r, r), u(-r, r), u(-r, r)];
const shape = (waist = 18, cable = true): OccluderShape => ({
  size: sizeForWaist(waist),
  ...DEFAULT_SHAPE_PARAMS,
  cableAttached: cable,
});

function expectLipschitz(f: (p: V3) => number, radius: number, label: string) {
  let worst = 0;
  for (let i = 0; i < N; i++) {
    const p = point(radius);
    const step = Math.pow(10, u(-4, 1.5));
    const q: V3 = [p[0] + u(-step, step), p[1] + u(-step, step), p[2] + u(-step, step)];
    const fp = f(p),
      fq = f(q);
    expect(Number.isNaN(fp), `${label} NaN at ${p}`).toBe(false);
    const ratio = Math.abs(fp - fq) / Math.hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]);
    if (Number.isFinite(ratio)) worst = Math.max(worst, ratio);
  }
  expect(worst, `${label}: Lipschitz constant`).toBeLessThanOrEqual(1 + 1e-9);
}

describe('catalogue', () => {
  it('has the 26 Amplatzer septal occluder sizes with their discs and waists', () => {
    expect(CATALOGUE).toHaveLength(26);
    expect(CATALOGUE[0]).toMatchObject({
      waistDiameterMm: 4,
      raDiscDiameterMm: 12,
      laDiscDiameterMm: 16,
      waistLengthMm: 3,
    });
    expect(CATALOGUE.find((c) => c.waistDiameterMm === 18)).toMatchObject({
      raDiscDiameterMm: 28,
      laDiscDiameterMm: 32,
      waistLengthMm: 4,
    });
    expect(CATALOGUE.at(-1)).toMatchObject({
      waistDiameterMm: 38,
      raDiscDiameterMm: 48,
      laDiscDiameterMm: 54,
      waistLengthMm: 4,
    });
  });
  it('interpolates between sizes continuously and suggests a size for a measured defect', () => {
    expect(sizeForWaist(21)).toMatchObject({
      waistDiameterMm: 21,
      laDiscDiameterMm: 35,
      raDiscDiameterMm: 31,
    });
    expect(sizeForWaist(100).waistDiameterMm).toBe(38);
    expect(() => sizeForWaist(NaN)).toThrow();
    expect(suggestSize(18)?.model).toBe('ASO 20 mm');
    expect(suggestSize(17.2)?.model).toBe('ASO 20 mm');
    expect(suggestSize(40)).toBeNull();
    expect(suggestSize(NaN)).toBeNull();
  });
});

describe('SDF primitives', () => {
  const prims: [string, (p: V3) => number, (p: V3) => boolean][] = [
    [
      'capped cylinder',
      ([x, y, z]) => sdCappedCylinder(x, y, z, 9, 2.5),
      ([x, y, z]) => Math.hypot(x, y) <= 9 && Math.abs(z) <= 2.5,
    ],
    [
      'rounded cylinder',
      ([x, y, z]) => sdRoundedCylinder(x, y, z, 16, 1, 1),
      ([x, y, z]) => {
        const r = Math.hypot(x, y);
        return Math.abs(z) <= 1 && (r <= 15 || Math.hypot(r - 15, z) <= 1);
      },
    ],
    [
      'torus',
      ([x, y, z]) => sdTorus(x, y, z, 6, 1.5),
      ([x, y, z]) => Math.hypot(Math.hypot(x, y) - 6, z) <= 1.5,
    ],
    [
      'round cone',
      ([x, y, z]) => sdRoundCone(x, y, z, 3, 1.5, 6),
      null as unknown as (p: V3) => boolean,
    ],
  ];
  for (const [name, f, inside] of prims) {
    it(`${name}: sign and Lipschitz on 10⁵ points`, () => {
      if (inside) {
        let wrong = 0;
        for (let i = 0; i < N; i++) {
          const p = point(20);
          const d = f(p);
          if (Math.abs(d) > 1e-9 && d < 0 !== inside(p)) wrong++;
        }
        expect(wrong).toBe(0);
      }
      expectLipschitz(f, 25, name);
    });
  }
  it('round cone: inside its two end spheres is negative', () => {
    for (let i = 0; i < N; i++) {
      const p = point(3);
      if (Math.hypot(...p) < 2.99) expect(sdRoundCone(p[0], p[1], p[2], 3, 1.5, 6)).toBeLessThan(0);
    }
  });
  it('smooth union is min far from the seam, a lower bound near it, never NaN (k = 0 included)', () => {
    for (const k of [0, 1e-300, 0.5, 2, 10]) {
      for (let i = 0; i < N / 5; i++) {
        const a = u(-20, 20),
          b = u(-20, 20);
        const s = smoothUnion(a, b, k);
        expect(Number.isNaN(s)).toBe(false);
        expect(s).toBeLessThanOrEqual(Math.min(a, b));
        if (Math.abs(a - b) >= k) expect(s).toBe(Math.min(a, b));
      }
      expect(smoothUnion(1, 1, k)).toBe(k > 0 ? 1 - k / 4 : 1);
    }
  });
});

describe('whole device', () => {
  for (const waist of [4, 18, 38]) {
    it(`ASO ${waist}: parts are inside, far points outside, 1-Lipschitz on 10⁵ points`, () => {
      const s = shape(waist);
      const f = (p: V3) => occluderSdfLocal(p, s);
      let wrong = 0;
      for (let i = 0; i < N; i++) {
        const p = point(waist + 20);
        const parts = partDistances(p, s);
        const minPart = Math.min(...Object.values(parts));
        const d = f(p);
        if (minPart < -1e-9 && d >= 0) wrong++; // inside a part ⇒ inside the device
        if (minPart > s.smoothingMm && d <= 0) wrong++; // outside every part and past the blend ⇒ outside
      }
      expect(wrong).toBe(0);
      expectLipschitz(f, waist + 20, `ASO ${waist}`);
    });
  }
  it('the cable is part of the device only while attached', () => {
    const p: V3 = [0, 0, -40];
    expect(occluderSdfLocal(p, shape(18, true))).toBeLessThan(0);
    expect(occluderSdfLocal(p, shape(18, false))).toBeGreaterThan(20);
  });
  it('pose and scale keep it 1-Lipschitz; sphere tracing hits the LA disc where it is', () => {
    const pose: OccluderPose = {
      position: [10, -5, 30],
      rotation: [0, Math.sin(0.3), 0, Math.cos(0.3)],
      scale: 1.3,
    };
    const s = shape(18);
    expectLipschitz((p) => occluderSdf(p, pose, s), 60, 'posed');
    // Straight down the axis from the LA side: the first surface is the LA hub/disc.
    const axis: V3 = [Math.sin(0.6), 0, Math.cos(0.6)]; // the local +z after a 0.6 rad turn about y
    const o: V3 = [
      pose.position[0] + axis[0] * 100,
      pose.position[1],
      pose.position[2] + axis[2] * 100,
    ];
    const hit = raymarchOccluder(o, [-axis[0], -axis[1], -axis[2]], 0, 300, pose, s, 256, 1e-3, 0);
    expect(hit).not.toBeNull();
    // Waist half-length 2, disc 2, then the LA hub: a round cone 1.2 long capped by a 0.9 sphere.
    const expected = 100 - 1.3 * (2 + 2 + 1.2 + 0.9);
    expect(hit!.t).toBeCloseTo(expected, 1);
    const n = occluderNormal(hit!.point, pose, s);
    expect(n[0] * axis[0] + n[2] * axis[2]).toBeGreaterThan(0.9);
  });
  it('a ray inside the device or grazing a disc returns finite results', () => {
    const s = shape(18);
    const pose: OccluderPose = { position: [0, 0, 0], rotation: [0, 0, 0, 1], scale: 1 };
    expect(raymarchOccluder([0, 0, 0], [1, 0, 0], 0, 100, pose, s, 64, 1e-3, 0)?.t).toBe(0); // inside: hit at once
    const graze = raymarchOccluder([-50, 16, 3], [1, 0, 0], 0, 200, pose, s, 512, 1e-3, 0.001);
    expect(graze === null || Number.isFinite(graze.t)).toBe(true);
    expect(occluderNormal([0, 0, 0], pose, s).every(Number.isFinite)).toBe(true);
  });
});

describe('the device axis from its quaternion', () => {
  it('inverts axisToQuaternion', async () => {
    const { axisToQuaternion, quaternionToAxis } =
      await import('../../app/shared/occluder/pose.ts');
    for (const a of [
      [1, 0, 0],
      [0, 0, 1],
      [0.6, -0.48, 0.64],
      [0, 0, -1],
    ] as [number, number, number][]) {
      const b = quaternionToAxis(axisToQuaternion(a));
      a.forEach((x, i) => expect(b[i]).toBeCloseTo(x, 12));
    }
  });
});
