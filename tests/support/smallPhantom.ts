/**
 * Small phantoms for the tests that need a study but not the demo's size: coarse grids, a study
 * written into a memory store in milliseconds.
 */
import { createPhantom, type PhantomOptions } from '../../app/shared/phantom/phantom.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import { writeStudy } from '../../app/shared/study/writer.ts';
import { memoryStore } from './memoryStudy.ts';

type Triple = [number, number, number];

/**
 * An axis-aligned ultrasound grid with voxel (0, 0, 0) at `origin` and its j axis towards −y, as
 * the depth of the phantom's own probe runs (phantom.ts `usVoxelToMrWorld`): small studies keep
 * a flipped axis.
 */
export function usGridAt(dims: Triple, spacing: Triple, origin: Triple): Grid {
  const [si, sj, sk] = spacing;
  const [x, y, z] = origin;
  return {
    dims,
    spacing,
    voxelToWorld: [si, 0, 0, x, 0, -sj, 0, y, 0, 0, sk, z, 0, 0, 0, 1],
  };
}

/** A phantom written into a memory store: the store (files, sink, source), manifest and phantom. */
export async function memoryPhantom(options: Partial<PhantomOptions>) {
  const store = memoryStore();
  const phantom = createPhantom(options);
  const manifest = await writeStudy(store.sink, phantom.description, phantom.produce);
  return { ...store, manifest, phantom };
}
