/**
 * The standard views' geometry against the phantom's truth: the septal plane fitted to where the
 * atrial masks meet, and the LV long axis from the myocardium mask, at end-diastole and
 * end-systole (the masks are blurred and the aorta also meets the right atrium — the fit has to
 * ignore it).
 */
import { describe, expect, it } from 'vitest';
import { createPhantom, MR_GRID } from '../../app/shared/phantom/phantom.ts';
import { packMrGrid } from '../../app/shared/render/cpuRaycast.ts';
import {
  measureAnatomy,
  standardView,
  symmetricEigen,
  type StandardView,
} from '../../app/shared/render/anatomyAxes.ts';
import type { V3 } from '../../app/shared/math/vec3.ts';

const dot = (a: readonly number[], b: readonly number[]) =>
  a[0]! * b[0]! + a[1]! * b[1]! + a[2]! * b[2]!;
const deg = (a: readonly number[], b: readonly number[]) =>
  (Math.acos(Math.min(1, Math.abs(dot(a, b)))) * 180) / Math.PI;

describe('anatomy axes', () => {
  it('symmetric eigen decomposition recovers a rotated diagonal matrix', () => {
    const c = Math.cos(0.4),
      s = Math.sin(0.4);
    const R = [
      [c, -s, 0],
      [s, c, 0],
      [0, 0, 1],
    ];
    const D = [1, 5, 9];
    const M = [0, 1, 2].map((i) =>
      [0, 1, 2].map(
        (j) =>
          R[i]![0]! * D[0]! * R[j]![0]! +
          R[i]![1]! * D[1]! * R[j]![1]! +
          R[i]![2]! * D[2]! * R[j]![2]!,
      ),
    );
    const e = symmetricEigen(M);
    expect(e.values.map((v) => +v.toFixed(9))).toEqual([1, 5, 9]);
    expect(deg(e.vectors[0]!, [c, s, 0])).toBeLessThan(1e-6);
  });

  const phantom = createPhantom();
  for (const phase of [0, 8]) {
    it(`phase ${phase + 1}: the septal plane and the LV axis match the phantom's`, async () => {
      const chunks = Object.fromEntries(
        await Promise.all(
          (['mr', 'laa', 'myo', 'rav'] as const).map(async (id) => [
            id,
            await phantom.produce(id, phase),
          ]),
        ),
      );
      const a = measureAnatomy(packMrGrid(chunks), MR_GRID);
      const heart = phantom.heartAt(phase / 20);
      const truth = heart.septum;
      expect(a.septum).not.toBeNull();
      const s = a.septum!;
      expect(dot(s.normal, truth.normal)).toBeGreaterThan(0); // oriented right → left
      expect(deg(s.normal, truth.normal)).toBeLessThan(5);
      console.log(
        `phase ${phase + 1}: septal normal ${deg(s.normal, truth.normal).toFixed(2)}° from the phantom's (README quotes phase 1)`,
      );
      // The fitted plane passes through the septum's mid-plane (the ASD centre lies in it).
      expect(
        Math.abs(
          dot(
            truth.normal,
            s.center.map((x, i) => x - truth.center[i]!),
          ),
        ),
      ).toBeLessThan(1.5);
      const lv = a.lv!;
      const apex = heart.landmarks.lvApex,
        base = heart.landmarks.mitralCenter;
      const trueAxis = apex.map((x, i) => x - base[i]!) as V3;
      const l = Math.hypot(...trueAxis);
      expect(dot(lv.axis, trueAxis)).toBeGreaterThan(0); // towards the apex
      expect(deg(lv.axis, trueAxis.map((x) => x / l) as V3)).toBeLessThan(8);
      // The en face views look square onto the septum from either side and cut the near atrium.
      const la = standardView('la-en-face', { ...s, from: 'masks' }, lv, {
        distance: 300,
      }) as StandardView;
      const look = la.camera.target.map((x, i) => x - la.camera.position[i]!) as V3;
      expect(deg(look.map((x) => x / 300) as V3, truth.normal)).toBeLessThan(5);
      expect(dot(look, truth.normal)).toBeLessThan(0); // from the left atrium towards the right
      const [nx, ny, nz, d] = la.clipPlanes[0]!;
      expect(
        nx * la.camera.position[0] + ny * la.camera.position[1] + nz * la.camera.position[2] + d,
      ).toBeLessThan(0); // camera side cut
      expect(dot([nx, ny, nz], truth.center) + d).toBeGreaterThan(0); // the septum kept
    });
  }

  it('says what a study lacks for a view', () => {
    expect(standardView('la-en-face', null, null, { distance: 100 })).toMatch(/no atrial masks/);
    expect(standardView('short-axis', null, null, { distance: 100 })).toMatch(/no LV myocardium/);
  });
});
