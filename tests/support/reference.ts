/** Build the CPU reference scene for a page snapshot from the study on disk (same bytes the GPU got). */
import type { ProbeSnapshot } from '../../app/renderer/probe/probeTypes.ts';
import type { MrGridLayout } from '../../app/shared/schema/channels.ts';
import { downsample, levelDims } from '../../app/shared/render/levels.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import { rmSync } from 'node:fs';
import { availableParallelism, tmpdir } from 'node:os';
import { join } from 'node:path';
import { Worker } from 'node:worker_threads';
import { packMrGrid, type ReferenceScene } from '../../app/shared/render/cpuRaycast.ts';
import { expect } from 'vitest';
import { compareImages, saveComparison, type ImageStats } from './imageCompare.ts';

/** What the page's probe hands over: the GPU's pixels and the numbers to redraw them. */
export type Snapshot = ProbeSnapshot;

const cache = new Map<string, Promise<Uint8Array>>();
function cached(key: string, f: () => Promise<Uint8Array>) {
  if (!cache.has(key)) cache.set(key, f());
  return cache.get(key)!;
}

/** One MR phase as the page packs it: the layout's channels, at the resident level. */
export async function mrTexels(
  study: Study,
  phase: number,
  layout: MrGridLayout,
  level = 0,
): Promise<Uint8Array> {
  const ids = Object.keys(layout.texel).filter((id) =>
    study.manifest.chunks.some((c) => c.channel === id),
  );
  const dims = study.manifest.grids[study.manifest.modalities.mr!.grid]!.dims;
  return cached(`${study.location}/mr/${phase}/${layout.components}/${level}`, async () => {
    const data = await Promise.all(ids.map((id) => study.loadChunk(id, phase)));
    const at = data.map((d) => downsample(d, dims, level));
    return packMrGrid(Object.fromEntries(ids.map((id, i) => [id, at[i]!])), layout);
  });
}

export async function referenceScene(study: Study, snap: Snapshot): Promise<ReferenceScene> {
  const m = study.manifest;
  const mrGrid = m.grids[m.modalities.mr!.grid]!;
  const usGrid = m.modalities.us ? m.grids[m.modalities.us.grid]! : undefined;
  const scene: ReferenceScene = {
    width: snap.width,
    height: snap.height,
    invViewProj: snap.invViewProj,
    cameraPosition: snap.cameraPosition,
    worldToTex: snap.worldToTex,
    mrDims: levelDims(mrGrid.dims, snap.level),
    mr0: await mrTexels(study, snap.mr.k0, snap.params.mrLayout, snap.level),
    mr1: await mrTexels(study, snap.mr.k1, snap.params.mrLayout, snap.level),
    phaseFrac: snap.mr.frac,
    lut: Uint8Array.from(snap.lut),
    params: snap.params,
    refStepMm: snap.refStepMm,
    background: snap.background,
    pixelAngle: snap.pixelAngle,
  };
  if (snap.us && usGrid && snap.worldToUsTex) {
    Object.assign(scene, {
      worldToUsTex: snap.worldToUsTex,
      usDims: levelDims(usGrid.dims, snap.level),
      us0: await cached(`${study.location}/us/${snap.us.k0}/${snap.level}`, async () =>
        downsample(await study.loadChunk('us', snap.us!.k0), usGrid.dims, snap.level),
      ),
      us1: await cached(`${study.location}/us/${snap.us.k1}/${snap.level}`, async () =>
        downsample(await study.loadChunk('us', snap.us!.k1), usGrid.dims, snap.level),
      ),
      usFrac: snap.us.frac,
    });
  }
  return scene;
}

export async function referenceImage(study: Study, snap: Snapshot): Promise<Uint8Array> {
  return renderReferenceParallel(await referenceScene(study, snap));
}

/** How close a GPU image must come to the CPU reference, in 8-bit units. */
export interface ReferenceTolerance {
  /** The mean error stays under this. */
  mean: number;
  /** 99 % of pixels are within this. */
  p99: number;
  /** Where given: more than this share of the frame is off the background (the heart is drawn). */
  drawn?: number;
}

/** A snapshot held to the reference: its pixels, the reference scene and image, the errors. */
export interface ReferenceMatch {
  snap: Snapshot;
  gpu: Uint8Array;
  scene: ReferenceScene;
  cpu: Uint8Array;
  stats: ImageStats;
}

/**
 * Hold a page's snapshot to the float64 CPU reference drawn from `study` (the bytes the GPU got),
 * within `tolerance`; on a miss both images and their diff are kept under test-results/`name`.
 */
export async function expectMatchesReference(
  study: Study,
  snap: Snapshot,
  name: string,
  tolerance: ReferenceTolerance,
): Promise<ReferenceMatch> {
  const gpu = new Uint8Array(Buffer.from(snap.pixelsBase64, 'base64'));
  const scene = await referenceScene(study, snap);
  const cpu = await renderReferenceParallel(scene);
  const stats = compareImages(gpu, cpu, snap.background);
  const where =
    stats.meanError >= tolerance.mean || stats.p99Error > tolerance.p99
      ? saveComparison(name, snap.width, snap.height, gpu, cpu)
      : '';
  if (tolerance.drawn !== undefined)
    expect(stats.nonBackgroundFraction, `${name}: the heart is drawn`).toBeGreaterThan(
      tolerance.drawn,
    );
  expect(stats.meanError, `${name}: mean error vs CPU (diff images in ${where})`).toBeLessThan(
    tolerance.mean,
  );
  expect(stats.p99Error, `${name}: p99 error vs CPU (diff images in ${where})`).toBeLessThanOrEqual(
    tolerance.p99,
  );
  return { snap, gpu, scene, cpu, stats };
}

/**
 * renderReference's image, drawn by one thread a core (rows interleaved between them): the
 * float64 reference costs most of an image test, and the GPU is idle while it draws. Every
 * pixel is computed by the same renderPixel, so the bytes are the same.
 */
export async function renderReferenceParallel(scene: ReferenceScene): Promise<Uint8Array> {
  const threads = await pool();
  const id = ++lastId;
  const shares = await Promise.all(
    threads.map(
      (w, first) =>
        new Promise<Uint8Array>((ok, fail) => {
          const onMessage = (m: { id: number; rows: Uint8Array }) => {
            if (m.id !== id) return;
            w.off('message', onMessage);
            w.off('error', fail);
            ok(m.rows);
          };
          w.on('message', onMessage);
          w.once('error', fail);
          w.postMessage({ id, scene, first, step: threads.length });
        }),
    ),
  );
  const out = new Uint8Array(scene.width * scene.height * 4);
  const rowBytes = scene.width * 4;
  shares.forEach((rows, first) => {
    for (let i = 0, y = first; y < scene.height; i++, y += shares.length)
      out.set(rows.subarray(i * rowBytes, (i + 1) * rowBytes), y * rowBytes);
  });
  return out;
}

let lastId = 0;
let threads: Promise<Worker[]> | undefined;
/** The threads, started once per test process (the worker bundled by esbuild: plain Node loads it). */
function pool(): Promise<Worker[]> {
  threads ??= (async () => {
    const file = join(tmpdir(), `atrium-reference-worker-${process.pid}.mjs`);
    const { build } = await import('esbuild');
    await build({
      entryPoints: ['tests/support/referenceWorker.ts'],
      bundle: true,
      platform: 'node',
      format: 'esm',
      target: 'node20',
      outfile: file,
      logLevel: 'warning',
    });
    process.once('exit', () => rmSync(file, { force: true }));
    return Array.from({ length: Math.max(1, availableParallelism()) }, () => {
      const w = new Worker(file);
      w.unref(); // the test process exits without waiting for them
      return w;
    });
  })();
  return threads;
}
