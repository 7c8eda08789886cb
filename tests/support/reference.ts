/** Build the CPU reference scene for a page snapshot from the study on disk (same bytes the GPU got). */
import type { ProbeSnapshot } from '../../app/renderer/probeTypes.ts';
import { MR_GRID_CHANNELS } from '../../app/shared/study/channels.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import {
  packMrGrid,
  renderReference,
  type ReferenceScene,
} from '../../app/shared/render/cpuRaycast.ts';

/** What the page's probe hands over: the GPU's pixels and the numbers to redraw them. */
export type Snapshot = ProbeSnapshot;

const cache = new Map<string, Promise<Uint8Array>>();
function cached(key: string, f: () => Promise<Uint8Array>) {
  if (!cache.has(key)) cache.set(key, f());
  return cache.get(key)!;
}

export async function mrTexels(study: Study, phase: number): Promise<Uint8Array> {
  return cached(`${study.location}/mr/${phase}`, async () => {
    const data = await Promise.all(MR_GRID_CHANNELS.map((id) => study.loadChunk(id, phase)));
    return packMrGrid(Object.fromEntries(MR_GRID_CHANNELS.map((id, i) => [id, data[i]!])));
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
    mrDims: mrGrid.dims,
    mr0: await mrTexels(study, snap.mr.k0),
    mr1: await mrTexels(study, snap.mr.k1),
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
      usDims: usGrid.dims,
      us0: await cached(`${study.location}/us/${snap.us.k0}`, () =>
        study.loadChunk('us', snap.us!.k0),
      ),
      us1: await cached(`${study.location}/us/${snap.us.k1}`, () =>
        study.loadChunk('us', snap.us!.k1),
      ),
      usFrac: snap.us.frac,
    });
  }
  return scene;
}

export async function referenceImage(study: Study, snap: Snapshot): Promise<Uint8Array> {
  return renderReference(await referenceScene(study, snap));
}
