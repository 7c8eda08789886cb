/**
 * The demo study registered as a user's would be: the importer's own ultrasound → MR
 * registration (registerUltrasound: the same cropping, settings and per-phase refinement, elastix
 * through itk-wasm) run on the phantom's MR and ultrasound, and scored against the phantom's
 * truth as target registration error at its landmarks. The phantom's chunks are already 8-bit,
 * as the importer's are once windowed.
 */
import { transformPoint } from '../app/shared/math/mat4.ts';
import type { Phantom } from '../app/shared/phantom/phantom.ts';
import type { Grid } from '../app/shared/study/schema.ts';
import type { StudyDescription } from '../app/shared/study/writer.ts';
import type { ItkBackend } from './import/io.ts';
import { registerUltrasound } from './import/registerSequence.ts';
import type { Volume } from './import/volume.ts';

export interface DemoRegistration {
  method: string;
  /** TRE over the truth's landmarks and every ultrasound phase, mm. */
  treMeanMm: number;
  treMaxMm: number;
  /** The misregistration the phantom was made with, at the same landmarks, mm (before). */
  unregisteredMeanMm: number;
  seconds: number;
}

const volumeOf = (grid: Grid, data: Uint8Array): Volume => ({
  dims: grid.dims,
  spacing: grid.spacing,
  voxelToWorld: grid.voxelToWorld,
  data: Float32Array.from(data),
});

/**
 * Register the phantom's ultrasound to its MR; returns the description to write (with the
 * registration), a producer that hands back the chunks already made, and the score.
 */
export async function registerPhantom(
  phantom: Phantom,
  itk: ItkBackend,
  log: (s: string) => void = () => undefined,
): Promise<{
  description: StudyDescription;
  produce: Phantom['produce'];
  score: DemoRegistration;
}> {
  const d = phantom.description;
  const made = new Map<string, Uint8Array>();
  const chunk = async (channel: string, phase: number) => {
    const key = `${channel}/${phase}`;
    let c = made.get(key);
    if (!c) made.set(key, (c = await phantom.produce(channel, phase)));
    return c;
  };
  const mrMod = d.modalities.mr!,
    usMod = d.modalities.us!;
  const mrGrid = d.grids[mrMod.grid]!,
    usGrid = d.grids[usMod.grid]!;
  const mr = await Promise.all(
    mrMod.phaseTimes.map(async (_, k) => volumeOf(mrGrid, await chunk('mr', k))),
  );
  const us = await Promise.all(
    usMod.phaseTimes.map(async (_, j) => volumeOf(usGrid, await chunk('us', j))),
  );
  log(`registering the demo's ultrasound to its MR (${us.length} phases, elastix)…`);
  const t0 = performance.now();
  const r = await registerUltrasound(itk, us, mr, {
    usTimes: usMod.phaseTimes,
    mrTimes: mrMod.phaseTimes,
  });
  const seconds = (performance.now() - t0) / 1000;
  const errors: number[] = [];
  const before: number[] = [];
  for (const m of r.usToMr)
    for (const l of phantom.truth.landmarks) {
      const p = transformPoint(m, l.usWorld);
      errors.push(Math.hypot(p[0] - l.mrWorld[0], p[1] - l.mrWorld[1], p[2] - l.mrWorld[2]));
      before.push(
        Math.hypot(
          l.usWorld[0] - l.mrWorld[0],
          l.usWorld[1] - l.mrWorld[1],
          l.usWorld[2] - l.mrWorld[2],
        ),
      );
    }
  const mean = (a: number[]) => a.reduce((s, x) => s + x, 0) / a.length;
  const method = 'elastix-mattes-mi-rigid';
  return {
    description: { ...d, registration: { method, usToMr: r.usToMr } },
    produce: chunk,
    score: {
      method,
      treMeanMm: mean(errors),
      treMaxMm: Math.max(...errors),
      unregisteredMeanMm: mean(before),
      seconds,
    },
  };
}
