/**
 * The closure plan against the phantom's analytic truth: the defect's diameters and centre, the
 * rims, the septal length, at several defect sizes and positions (a deficient aortic rim among
 * them) and phases; the fit warnings each case should raise; the septal frame's pose algebra.
 */
import { beforeAll, describe, expect, it } from 'vitest';
import { createPhantom, MR_GRID, type Phantom } from '../../app/shared/phantom/phantom.ts';
import { packMrGrid } from '../../app/shared/render/cpuRaycast.ts';
import { measureShapes, planCycle, type CyclePlan } from '../../app/shared/plan/cycle.ts';
import { checkFit } from '../../app/shared/plan/fit.ts';
import { measureDefect } from '../../app/shared/plan/defect.ts';
import { RIM_IDS } from '../../app/shared/schema/rims.ts';
import { studyRimLandmarks } from '../../app/shared/plan/rims.ts';
import {
  frameAt,
  qrotate,
  quaternionFromBasis,
  toFrame,
  toWorld,
} from '../../app/shared/plan/track.ts';
import { septalAxes } from '../../app/shared/plan/septalFrame.ts';
import type { AsdPosition } from '../../app/shared/phantom/anatomy.ts';
import type { V3 } from '../../app/shared/math/vec3.ts';

const dist = (a: readonly number[], b: readonly number[]) =>
  Math.hypot(a[0]! - b[0]!, a[1]! - b[1]!, a[2]! - b[2]!);

interface Case {
  position: AsdPosition;
  diameterMm: number;
  phases: number[];
}
const CASES: Case[] = [
  { position: 'central', diameterMm: 18, phases: [0, 7, 12] },
  { position: 'central', diameterMm: 10, phases: [0, 7] },
  { position: 'central', diameterMm: 26, phases: [0, 7] },
  { position: 'aortic', diameterMm: 18, phases: [0, 7, 12] },
];

/** The plan over a case's phases (the phases in order; the study's rim landmarks, as the app reads them). */
async function planFor(c: Case): Promise<{ phantom: Phantom; plan: CyclePlan }> {
  const phantom = createPhantom({
    heart: { asdDiameterMm: c.diameterMm, edvMl: 130, esvMl: 52, asdPosition: c.position },
  });
  const texels: Uint8Array[] = [];
  for (const k of c.phases) {
    const chunks = Object.fromEntries(
      await Promise.all(
        (['mr', 'laa', 'myo', 'rav'] as const).map(async (id) => [
          id,
          await phantom.produce(id, k),
        ]),
      ),
    );
    texels.push(packMrGrid(chunks));
  }
  const cache = measureShapes((i) => texels[i]!, MR_GRID, c.phases.length);
  const landmarks = studyRimLandmarks(phantom.description.landmarks);
  return { phantom, plan: planCycle((i) => texels[i]!, MR_GRID, cache, landmarks, {}) };
}

describe('the closure plan against the phantom', () => {
  const plans = new Map<Case, { phantom: Phantom; plan: CyclePlan }>();
  beforeAll(async () => {
    for (const c of CASES) plans.set(c, await planFor(c));
  }, 240_000);

  for (const c of CASES)
    it(`${c.position} defect of ${c.diameterMm} mm: diameters, centre, rims and septal length`, () => {
      const { phantom, plan } = plans.get(c)!;
      let worst = { diameter: 0, centre: 0, rim: 0 };
      c.phases.forEach((k, i) => {
        const m = plan.phases[i]!;
        const t = phantom.truth.septum[k]!;
        expect(m.ok, `phase ${k + 1}`).toBe(true);
        if (!m.ok) return;
        const dMax = Math.abs(m.maxDiameterMm - t.maxDiameterMm);
        const dMin = Math.abs(m.minDiameterMm - t.minDiameterMm);
        expect(dMax).toBeLessThanOrEqual(1.0);
        expect(dMin).toBeLessThanOrEqual(1.0);
        expect(Math.abs(m.areaMm2 / t.areaMm2 - 1)).toBeLessThan(0.1);
        expect(dist(m.center, t.center)).toBeLessThanOrEqual(1.0);
        expect(Math.abs(m.septalLengthMm - t.septalLengthMm)).toBeLessThanOrEqual(2.0);
        for (const id of RIM_IDS) {
          const r = m.rimsMm[id];
          expect(r, `${id} rim at phase ${k + 1}`).not.toBeNull();
          expect(Math.abs(r! - t.rimsMm[id]), `${id} rim at phase ${k + 1}`).toBeLessThanOrEqual(
            1.5,
          );
          worst.rim = Math.max(worst.rim, Math.abs(r! - t.rimsMm[id]));
        }
        worst = {
          ...worst,
          diameter: Math.max(worst.diameter, dMax, dMin),
          centre: Math.max(worst.centre, dist(m.center, t.center)),
        };
      });
      expect(Object.values(plan.rims).every((r) => r.source === 'study')).toBe(true);
      console.log(
        `${c.position} ${c.diameterMm} mm: worst diameter error ${worst.diameter.toFixed(2)} mm, centre ${worst.centre.toFixed(2)} mm, rim ${worst.rim.toFixed(2)} mm`,
      );
    });

  it('the septum moves through the cycle: translation, rocking, a defect that grows', () => {
    const { phantom } = plans.get(CASES[0]!)!;
    const ed = phantom.truth.septum[0]!,
      es = phantom.truth.septum[7]!;
    expect(dist(ed.center, es.center)).toBeGreaterThan(4);
    const cos = ed.normal.reduce((a, v, i) => a + v * es.normal[i]!, 0);
    expect((Math.acos(Math.min(1, cos)) * 180) / Math.PI).toBeGreaterThan(5);
    expect(es.maxDiameterMm - ed.maxDiameterMm).toBeGreaterThan(3);
  });

  it('a deficient aortic rim with a device that reaches the aorta raises the erosion warning', () => {
    const { plan } = plans.get(CASES[3]!)!;
    const fit = checkFit(plan, 24, () => [0, 0, 0]);
    const ids = fit.warnings.map((w) => w.id);
    expect(ids).toContain('aortic-erosion');
    expect(fit.warnings.find((w) => w.id === 'aortic-erosion')!.severity).toBe('danger');
    expect(fit.warnings.some((w) => w.id === 'deficient-rim' && /Aortic/.test(w.text))).toBe(true);
  });

  it('a central defect with the suggested size raises no danger; wrong sizes and places do', () => {
    const { plan } = plans.get(CASES[0]!)!;
    const largest = plan.largest!.maxDiameterMm;
    const good = checkFit(plan, 24, () => [0, 0, 0]);
    expect(good.suggestion!.waistDiameterMm).toBeGreaterThanOrEqual(largest + 2);
    expect(good.suggestion!.waistDiameterMm).toBeLessThan(largest + 4.5);
    expect(good.warnings.filter((w) => w.severity === 'danger')).toEqual([]);
    const small = checkFit(plan, 16, () => [0, 0, 0]);
    expect(small.warnings.map((w) => w.id)).toContain('undersized');
    const big = checkFit(plan, 38, () => [0, 0, 0]);
    expect(big.warnings.map((w) => w.id)).toEqual(
      expect.arrayContaining(['oversized', 'septal-length']),
    );
    const off = checkFit(plan, 24, () => [5, 0, 0]);
    expect(off.warnings.map((w) => w.id)).toContain('off-centre');
  });
});

describe('what cannot be measured says why', () => {
  it('an intact septum has no defect; a study without atrial masks has no septum', async () => {
    const phantom = createPhantom({ heart: { asdDiameterMm: 0, edvMl: 130, esvMl: 52 } });
    const chunks = Object.fromEntries(
      await Promise.all(
        (['mr', 'laa', 'myo', 'rav'] as const).map(async (id) => [
          id,
          await phantom.produce(id, 0),
        ]),
      ),
    );
    const intact = measureDefect(packMrGrid(chunks), MR_GRID);
    expect(intact).toMatchObject({ ok: false, reason: 'no defect: the septum is intact' });
    const none = new Uint8Array(chunks.mr!.length);
    const bare = measureDefect(packMrGrid({ ...chunks, laa: none, rav: none }), MR_GRID);
    expect(bare).toMatchObject({ ok: false, reason: 'the atrial masks never meet' });
  }, 60_000);
});

describe('the septal frame', () => {
  const axes = septalAxes([0.95, 0.29, 0.11].map((v, _i, a) => v / Math.hypot(...a)) as V3);
  const q = quaternionFromBasis(axes.superior, axes.anterior, axes.normal);
  it('turns local x, y, z onto superior, anterior, normal', () => {
    for (const [local, want] of [
      [[1, 0, 0], axes.superior],
      [[0, 1, 0], axes.anterior],
      [[0, 0, 1], axes.normal],
    ] as const)
      expect(dist(qrotate(q, local), want)).toBeLessThan(1e-12);
  });
  it('a world pose survives the round trip through a frame', () => {
    const frame = { center: [3, -4, 20] as V3, rotation: q };
    const pose = {
      position: [10, 2, -7] as V3,
      rotation: [0.1, 0.2, 0.3, 0.927] as [number, number, number, number],
    };
    const l = Math.hypot(...pose.rotation);
    pose.rotation = pose.rotation.map((v) => v / l) as typeof pose.rotation;
    const back = toWorld(frame, toFrame(frame, pose));
    expect(dist(back.position, pose.position)).toBeLessThan(1e-9);
    const dotq = back.rotation.reduce((a, v, i) => a + v * pose.rotation[i]!, 0);
    expect(Math.abs(Math.abs(dotq) - 1)).toBeLessThan(1e-12);
  });
  it('between two phases the frame moves halfway', () => {
    const track = [
      { center: [0, 0, 0] as V3, normal: [1, 0, 0] as V3 },
      { center: [4, 0, 2] as V3, normal: [0, 1, 0] as V3 },
    ];
    const mid = frameAt(track, { k0: 0, k1: 1, frac: 0.5 });
    expect(dist(mid.center, [2, 0, 1])).toBeLessThan(1e-12);
    const n = qrotate(mid.rotation, [0, 0, 1]);
    expect(dist(n, [Math.SQRT1_2, Math.SQRT1_2, 0])).toBeLessThan(1e-9);
  });
});
