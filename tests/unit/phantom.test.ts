import { describe, expect, it } from 'vitest';
import {
  createPhantom,
  centeredGrid,
  MR_GRID,
  MASK_LABELS,
  TRUE_US_TO_MR,
} from '../../app/shared/phantom/phantom.ts';
import { ASD_MINOR_RATIO, createHeart, Label } from '../../app/shared/phantom/anatomy.ts';
import { END_SYSTOLE } from '../../app/shared/phantom/cardiacCycle.ts';
import { syntheticEcg } from '../../app/shared/phantom/ecg.ts';
import { sha256Hex } from '../../app/shared/study/sha256.ts';
import { multiply, transformPoint } from '../../app/shared/math/mat4.ts';
import { memoryPhantom, usGridAt } from '../support/smallPhantom.ts';

const small = (seed: number) => ({
  seed,
  mrPhases: 4,
  usPhases: 3,
  mrGrid: centeredGrid([34, 24, 20], [5, 5, 5], [5, 8, 10]),
  usGrid: usGridAt([20, 26, 18], [9.9, 10, 6.4], [-95, 60, -20]),
});

async function packageDigest(seed: number): Promise<string> {
  const { files } = await memoryPhantom(small(seed));
  const all = [...files.entries()].sort(([a], [b]) => a.localeCompare(b));
  const parts = await Promise.all(all.map(async ([k, v]) => `${k}:${await sha256Hex(v)}`));
  return sha256Hex(new TextEncoder().encode(parts.join('\n')));
}

const voxelMl = (MR_GRID.spacing[0] * MR_GRID.spacing[1] * MR_GRID.spacing[2]) / 1000;

describe('phantom determinism', () => {
  it('the same seed writes the same bytes; another seed does not', async () => {
    const a = await packageDigest(7);
    expect(await packageDigest(7)).toBe(a);
    expect(await packageDigest(8)).not.toBe(a);
  });

  it('a full-size MR phase is reproducible', async () => {
    const a = await sha256Hex(await createPhantom({ seed: 3 }).produce('mr', 5));
    const b = await sha256Hex(await createPhantom({ seed: 3 }).produce('mr', 5));
    expect(a).toBe(b);
  });
});

describe('phantom anatomy', () => {
  const phantom = createPhantom();
  const esPhase = Math.round(END_SYSTOLE * 20);
  const count = (labels: Uint8Array, l: number) =>
    labels.reduce((n, v) => n + (v === l ? 1 : 0), 0);

  it('LV blood-pool volume on the MR grid gives an ejection fraction of 55–65 %', () => {
    const edv = count(phantom.mrLabels(0), Label.lvBlood) * voxelMl;
    const esv = count(phantom.mrLabels(esPhase), Label.lvBlood) * voxelMl;
    const ef = (edv - esv) / edv;
    expect(ef).toBeGreaterThanOrEqual(0.55);
    expect(ef).toBeLessThanOrEqual(0.65);
    // The voxel count agrees with the analytic volume, and end-systole is the smallest volume.
    expect(Math.abs(edv - phantom.truth.lvVolumeMl[0]!) / edv).toBeLessThan(0.03);
    expect(Math.abs(esv - phantom.truth.lvVolumeMl[esPhase]!) / esv).toBeLessThan(0.05);
    expect(Math.min(...phantom.truth.lvVolumeMl)).toBe(phantom.truth.lvVolumeMl[esPhase]);
    expect(edv).toBeGreaterThan(100); // adult-sized
    expect(edv).toBeLessThan(180);
  });

  it('the myocardium thickens in systole at about constant volume', () => {
    const ed = count(phantom.mrLabels(0), Label.lvMyocardium) * voxelMl;
    const es = count(phantom.mrLabels(esPhase), Label.lvMyocardium) * voxelMl;
    expect(Math.abs(es - ed) / ed).toBeLessThan(0.1);
  });

  it.each([18, 10, 26])(
    'the septal hole has the stated diameters (%i mm major at end-diastole) and connects the atria',
    (d) => {
      const heart = createHeart(0, { asdDiameterMm: d, edvMl: 130, esvMl: 52 });
      const { normal: n, center: c } = heart.septum;
      // Two in-plane axes of the septum.
      const u = [n[1], -n[0], 0].map((v) => v / Math.hypot(n[0], n[1])) as [number, number, number];
      const w = [n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0]];
      const h = 0.1;
      let holeArea = 0;
      for (let a = -25; a <= 25; a += h)
        for (let b = -25; b <= 25; b += h) {
          const p = [0, 1, 2].map((i) => c[i]! + a * u[i]! + b * w[i]!) as [number, number, number];
          if (heart.label(p[0], p[1], p[2]) === Label.asdBlood) holeArea += h * h;
        }
      // An ellipse, minor/major ASD_MINOR_RATIO: its area is π·a·b.
      const area = (Math.PI * d * d * ASD_MINOR_RATIO) / 4;
      expect(Math.abs(holeArea / area - 1)).toBeLessThan(0.03);
      expect(heart.septum.asdMajorMm).toBe(d);
      const at = (s: number) => heart.label(c[0] + s * n[0], c[1] + s * n[1], c[2] + s * n[2]);
      expect(at(0)).toBe(Label.asdBlood);
      expect(at(4)).toBe(Label.laBlood);
      expect(at(-4)).toBe(Label.raBlood);
      // A rim of septum surrounds the hole.
      const rim = d / 2 + 2;
      expect(heart.label(c[0] + rim * u[0], c[1] + rim * u[1], c[2] + rim * u[2])).toBe(Label.wall);
    },
  );

  it('masks lie where the MR intensities say', async () => {
    const mr = await phantom.produce('mr', 0);
    const labels = phantom.mrLabels(0);
    const means: Record<string, number> = {};
    for (const id of Object.keys(MASK_LABELS) as (keyof typeof MASK_LABELS)[]) {
      const mask = await phantom.produce(id, 0);
      let sum = 0,
        n = 0,
        inter = 0,
        truthN = 0,
        maskN = 0;
      const want = MASK_LABELS[id] as readonly number[];
      for (let i = 0; i < mr.length; i++) {
        const inMask = mask[i]! >= 128,
          inTruth = want.includes(labels[i]!);
        if (mask[i]! >= 230) {
          sum += mr[i]!;
          n++;
        }
        if (inMask) maskN++;
        if (inTruth) truthN++;
        if (inMask && inTruth) inter++;
      }
      means[id] = sum / n;
      expect(
        (2 * inter) / (maskN + truthN),
        `Dice of ${id} against the true labels`,
      ).toBeGreaterThan(0.9);
    }
    expect(means.laa).toBeGreaterThan(180); // blood bright
    expect(means.rav).toBeGreaterThan(180);
    expect(means.myo).toBeGreaterThan(60); // myocardium mid-grey
    expect(means.myo).toBeLessThan(120);
  });

  it('MR noise is Rician: background air is not zero and not negative', async () => {
    const mr = await phantom.produce('mr', 0);
    // The grid's corner column (i, j < 4) lies outside the chest, in air, where the magnitude of
    // pure complex noise is Rayleigh: mean σ·√(π/2) ≈ 8 for σ = 0.025 · 255.
    const [nx, ny, nz] = MR_GRID.dims;
    let sum = 0,
      n = 0;
    for (let k = 0; k < nz; k++)
      for (let j = 0; j < 4; j++)
        for (let i = 0; i < 4; i++) {
          expect(phantom.mrLabels(0)[(k * ny + j) * nx + i]).toBe(Label.air);
          sum += mr[(k * ny + j) * nx + i]!;
          n++;
        }
    expect(sum / n).toBeGreaterThan(6.5);
    expect(sum / n).toBeLessThan(9.5);
  });
});

describe('ultrasound and truth', () => {
  const phantom = createPhantom();

  it('the ultrasound grid is misregistered by exactly the true transform', () => {
    const g = phantom.description.grids.us!;
    expect(g.dims).toEqual([160, 208, 144]);
    expect(g.spacing).toEqual([1.24, 1.26, 0.8]);
    for (const l of phantom.truth.landmarks) {
      const back = transformPoint(TRUE_US_TO_MR, l.usWorld);
      back.forEach((v, i) => expect(v).toBeCloseTo(l.mrWorld[i]!, 9));
    }
    // The misregistration is a few mm (the importer has something to recover).
    const shift = Math.hypot(
      ...phantom.truth.landmarks[2]!.usWorld.map(
        (v, i) => v - phantom.truth.landmarks[2]!.mrWorld[i]!,
      ),
    );
    expect(shift).toBeGreaterThan(3);
    expect(shift).toBeLessThan(20);
  });

  it('ultrasound shows blood dark and tissue bright inside a cone, nothing outside it', async () => {
    const us = await phantom.produce('us', 0);
    const g = phantom.description.grids.us!;
    const [nx, ny] = g.dims;
    const truePlacement = multiply(TRUE_US_TO_MR, g.voxelToWorld);
    const heart = phantom.heartAt(0);
    let blood = 0,
      nb = 0,
      tissue = 0,
      nt = 0,
      outside = 0;
    for (let k = 0; k < g.dims[2]; k += 3)
      for (let j = 0; j < ny; j += 3)
        for (let i = 0; i < nx; i += 3) {
          const v = us[(k * ny + j) * nx + i]!;
          if (v === 0) {
            outside++;
            continue;
          }
          const [x, y, z] = transformPoint(truePlacement, [i, j, k]);
          const l = heart.label(x, y, z);
          if (l === Label.laBlood || l === Label.lvBlood) {
            blood += v;
            nb++;
          }
          if (l === Label.lvMyocardium || l === Label.wall) {
            tissue += v;
            nt++;
          }
        }
    expect(outside).toBeGreaterThan(0);
    expect(nb).toBeGreaterThan(100);
    expect(tissue / nt).toBeGreaterThan(2 * (blood / nb));
  });

  it('the ECG covers one R-R interval with the R wave at the start', () => {
    const ecg = syntheticEcg(70, 500);
    expect(ecg.length).toBe(Math.round((60 / 70) * 500));
    const peak = ecg.indexOf(Math.max(...ecg));
    expect(peak).toBe(0);
    expect(Math.max(...ecg)).toBeGreaterThan(1);
  });
});
