/**
 * Hard cases stay numerically stable: no NaN or Inf anywhere in a float render, and the image
 * still matches the CPU reference — rays along faces, edges and corners with zero direction
 * components, the camera inside the volume, extreme zoom, uniform volumes (zero gradient),
 * fully opaque and fully transparent tables, tiny and huge steps, an oblique grid with 10 mm
 * slices (true proportions), and a volume far from the world origin.
 */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { centeredGrid, MR_GRID } from '../../app/shared/phantom/phantom.ts';
import type { ChunkProducer } from '../../app/shared/study/writer.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { multiply, rigid } from '../../app/shared/math/mat4.ts';
import { gridBounds } from '../../app/shared/render/volumeGeometry.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { dirSource } from '../../preprocess/studyFs.ts';
import { writeMrVariant } from '../support/mrVariant.ts';
import { appUrl, ownStudies, sharedBrowser } from '../support/e2e.ts';
import { waitForApp, waitForResident, callProbe, zUpCamera } from '../support/browser.ts';
import { expectMatchesReference, type Snapshot } from '../support/reference.ts';
import type { AtriumProbe } from '../../app/renderer/probe/probeTypes.ts';
import { compareImages } from '../support/imageCompare.ts';

type Pose = Parameters<AtriumProbe['setCamera']>[0];
let browser: Browser, own: Awaited<ReturnType<typeof ownStudies>>;
const studies: Record<string, Study> = {};

/** A phantom variant with 2 MR phases (and no ultrasound) on the given MR grid. */
async function writeVariant(name: string, mrGrid: Grid, produce?: ChunkProducer) {
  studies[name] = await writeMrVariant(own.dir, name, { mrPhases: 2, mrGrid, produce });
}

const FAR = 1e5; // mm: a volume 100 m from the origin

beforeAll(async () => {
  own = await ownStudies('stability');
  studies.demo = await openStudy(dirSource(inject('studyDir')));
  // Oblique, anisotropic: rotated 25° and 15°, 10 mm slices (like a stack of cine slices).
  const oblique = centeredGrid([170, 115, 16], [1.48, 1.48, 10], [0, 0, 0]);
  const rot = rigid((25 * Math.PI) / 180, (15 * Math.PI) / 180, 0, [0, 0, 0]);
  const c = [5, 8, 10];
  oblique.voxelToWorld = multiply(
    [1, 0, 0, c[0]!, 0, 1, 0, c[1]!, 0, 0, 1, c[2]!, 0, 0, 0, 1],
    multiply(rot, oblique.voxelToWorld),
  );
  await writeVariant('oblique', oblique);
  await writeVariant('regular', MR_GRID);
  // The same voxels as 'regular', placed 100 m away.
  const far = {
    ...MR_GRID,
    voxelToWorld: MR_GRID.voxelToWorld.map((v, i) =>
      i === 3 || i === 7 || i === 11 ? v + FAR : v,
    ),
  };
  await writeVariant('far', far, (ch, p) => studies.regular!.loadChunk(ch, p));
  // Uniform volume: zero gradient everywhere.
  const small = centeredGrid([32, 32, 32], [2, 2, 2], [0, 0, 0]);
  await writeVariant('uniform', small, (ch) => new Uint8Array(32 ** 3).fill(ch === 'mr' ? 220 : 0));
  browser = await sharedBrowser();
}, 300_000);

afterAll(async () => {
  await browser?.close();
  await own?.remove();
});

async function open(study: string): Promise<Page> {
  const page = await browser.newPage({ viewport: { width: 480, height: 340 } });
  await page.goto(appUrl(study === 'demo' ? 'demo' : own.ref(study)));
  const s = await waitForApp(page);
  expect(s.error).toBeNull();
  await waitForResident(page, 120_000);
  return page;
}

const call = <T>(page: Page, fn: string, arg?: unknown): Promise<T> => callProbe<T>(page, fn, arg);

/** No NaN/Inf in the float render, and the 8-bit frame matches the CPU reference. */
async function expectStable(
  page: Page,
  study: string,
  name: string,
  tolerance = { mean: 1, p99: 4 },
) {
  const nf = await call<{ nan: number; inf: number; outOfRange: number; pixels: number }>(
    page,
    'nonFinite',
  );
  expect(nf, `${name}: non-finite pixels`).toMatchObject({ nan: 0, inf: 0, outOfRange: 0 });
  const snap = await call<Snapshot>(page, 'snapshot');
  return expectMatchesReference(studies[study]!, snap, `stability-${name}`, tolerance);
}

describe('numerical stability', () => {
  it('demo phantom: faces, edges, corners, inside, zoom, LUT extremes, step extremes', async () => {
    const page = await open('demo');
    const g = studies.demo!.manifest.grids.mr!;
    const { center: c, radius } = gridBounds(g);
    const lo = [
      g.voxelToWorld[3]! - 0.5 * g.spacing[0],
      g.voxelToWorld[7]! - 0.5 * g.spacing[1],
      g.voxelToWorld[11]! - 0.5 * g.spacing[2],
    ];
    const poses: [string, Pose][] = [
      [
        'along a face (zero x direction on the face plane)',
        zUpCamera([lo[0]!, c[1] - 600, c[2]], [lo[0]!, c[1], c[2]], { fov: 30 }),
      ],
      [
        'along an edge',
        zUpCamera([lo[0]!, c[1] - 600, lo[2]!], [lo[0]!, c[1], lo[2]!], { fov: 30 }),
      ],
      [
        'from a corner along an axis',
        zUpCamera([lo[0]!, lo[1]!, lo[2]!], [lo[0]! + 100, lo[1]!, lo[2]!], { fov: 60 }),
      ],
      [
        'camera inside the volume',
        zUpCamera([c[0], c[1] + 5, c[2]], [c[0], c[1] + 50, c[2]], { fov: 60, near: 0.5 }),
      ],
      ['extreme zoom in', zUpCamera([c[0], c[1] - 800, c[2]], c, { fov: 0.2 })],
      [
        'extreme zoom out',
        zUpCamera([c[0], c[1] - 1e5, c[2]], c, { fov: 30, near: 1e4, far: 2e5 }),
      ],
      ['very wide angle', zUpCamera([c[0], c[1] - radius * 1.2, c[2]], c, { fov: 170 })],
    ];
    for (const [name, pose] of poses) {
      await call(page, 'setCamera', pose);
      await expectStable(page, 'demo', name);
    }
    await call(
      page,
      'setCamera',
      zUpCamera([c[0], c[1] - 700, c[2]], c, { fov: 30, near: 100, far: 2000 }),
    );
    // Fully opaque table: the first sample inside the box is the image.
    await call(page, 'configure', {
      lutPoints: {
        mr: [
          { x: 0, r: 1, g: 0.5, b: 0.25, a: 1 },
          { x: 1, r: 1, g: 1, b: 1, a: 1 },
        ],
      },
    });
    // The image is the box face itself: its normals come from Rician noise alone (|∇| near 0, the
    // direction ill-conditioned), so float32 and float64 shade single pixels differently.
    await expectStable(page, 'demo', 'opaque LUT', { mean: 2, p99: 32 });
    // Fully transparent tables: exactly the background.
    const clear = [{ x: 0, r: 1, g: 1, b: 1, a: 0 }];
    await call(page, 'configure', { lutPoints: { mr: clear, laa: clear, myo: clear, rav: clear } });
    const { gpu } = await expectStable(page, 'demo', 'transparent LUTs');
    const off = gpu.filter((v, i) => (i % 4 === 3 ? v !== 255 : v !== 0));
    expect(off.length, `non-background values: max ${Math.max(0, ...off)}`).toBe(0);
    await call(page, 'configure', { lutPoints: { mr: null, laa: null, myo: null, rav: null } });
    for (const stepMm of [0.01, 50]) {
      await call(page, 'configure', { stepMm });
      await expectStable(page, 'demo', `step ${stepMm} mm`);
    }
    await call(page, 'configure', {
      stepMm: null,
      jitter: true,
      temporalInterpolation: true,
      position: 0.5,
    });
    await expectStable(page, 'demo', 'jitter and interpolation');
    await page.close();
  }, 600_000);

  it('a uniform volume (zero gradient) shades without NaN', async () => {
    const page = await open('uniform');
    await call(page, 'configure', {
      shading: true,
      lutPoints: { mr: [{ x: 0, r: 1, g: 1, b: 1, a: 0.05 }] },
    });
    // Silhouette pixels (rays grazing the box, ~2 % of this frame) may take one sample more or
    // less in float32 than in float64: the p99 bound is looser here; the mean is not.
    await expectStable(page, 'uniform', 'uniform volume', { mean: 1, p99: 24 });
    await page.close();
  });

  it('an oblique grid with 10 mm slices renders the anatomy with its true proportions', async () => {
    const pose = zUpCamera([5, -650, 10], [5, 8, 10], { fov: 30, near: 100, far: 2000 });
    const silhouettes: Uint8Array[] = [];
    for (const name of ['regular', 'oblique']) {
      const page = await open(name);
      await call(page, 'configure', { shading: false, position: 0, luts: { mr: 'blood pool' } });
      await call(page, 'setCamera', pose);
      const { gpu } = await expectStable(page, name, `${name} grid`, { mean: 1, p99: 6 });
      silhouettes.push(
        Uint8Array.from({ length: gpu.length / 4 }, (_, i) =>
          gpu[i * 4]! + gpu[i * 4 + 1]! + gpu[i * 4 + 2]! > 30 ? 1 : 0,
        ),
      );
      await page.close();
    }
    // Same anatomy in millimetres: the silhouettes agree (the slices are 10 mm, so edges differ a little).
    let inter = 0,
      union = 0;
    for (let i = 0; i < silhouettes[0]!.length; i++) {
      inter += silhouettes[0]![i]! & silhouettes[1]![i]!;
      union += silhouettes[0]![i]! | silhouettes[1]![i]!;
    }
    expect(union).toBeGreaterThan(500);
    expect(inter / union).toBeGreaterThan(0.85);
  }, 300_000);

  it('a volume 100 m from the origin renders like the same volume at the origin', async () => {
    const images: Uint8Array[] = [];
    for (const [name, shift] of [
      ['regular', 0],
      ['far', FAR],
    ] as const) {
      const page = await open(name);
      await call(page, 'configure', { position: 0 });
      await call(
        page,
        'setCamera',
        zUpCamera([5 + shift, -650 + shift, 10 + shift], [5 + shift, 8 + shift, 10 + shift], {
          fov: 30,
          near: 100,
          far: 2000,
        }),
      );
      images.push((await expectStable(page, name, `${name} placement`, { mean: 1.5, p99: 8 })).gpu);
      await page.close();
    }
    const stats = compareImages(images[1]!, images[0]!);
    expect(stats.meanError).toBeLessThan(2);
  }, 300_000);
});
