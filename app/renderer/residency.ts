/**
 * GPU residency: every phase of every channel is uploaded once, progressively (phase 0 first),
 * and stays resident; playback only rebinds textures, so no byte is uploaded while the heart
 * beats. MR intensity and the three soft masks share one RGBA8 texel per voxel (one fetch);
 * the ultrasound keeps its own grid. Per-block value ranges for empty-space skipping are folded
 * in as each phase arrives.
 */
import * as THREE from 'three';
import { createVolumeTexture } from './volumeMaterial.ts';
import type { Study } from '../shared/study/reader.ts';
import { packMrGrid } from '../shared/render/cpuRaycast.ts';
import {
  blockDims,
  emptyRanges,
  foldMrGridRanges,
  foldUsRanges,
} from '../shared/render/occupancy.ts';
import { texToVoxel, worldToTex as gridWorldToTex } from '../shared/render/volumeGeometry.ts';
import { invertAffine, multiply } from '../shared/math/mat4.ts';
import type { Grid } from '../shared/study/schema.ts';
import { MR_GRID_CHANNELS } from '../shared/study/channels.ts';

export interface Residency {
  readonly mrGrid: Grid;
  readonly usGrid: Grid | null;
  readonly mrPhases: number;
  readonly usPhases: number;
  readonly mr: (THREE.Data3DTexture | undefined)[];
  readonly us: (THREE.Data3DTexture | undefined)[];
  /** MR world → US texture, per US phase (the registration may differ by phase). */
  worldToUsTex(phase: number): number[];
  readonly blocks: [number, number, number];
  readonly mrRanges: Uint8Array;
  readonly usRanges: Uint8Array | null;
  /** CPU copies (for the reference renderer, histograms and tests). */
  readonly mrData: (Uint8Array | undefined)[];
  readonly usData: (Uint8Array | undefined)[];
  readonly loaded: number;
  readonly total: number;
}

export interface LoadEvents {
  onPhase(kind: 'mr' | 'us', phase: number, loaded: number, total: number): void;
}

export function startResidency(
  study: Study,
  renderer: THREE.WebGLRenderer,
  events: LoadEvents,
): { residency: Residency; done: Promise<void> } {
  const m = study.manifest;
  const mrGrid = m.grids[m.modalities.mr!.grid]!;
  const usMod =
    m.modalities.us && m.channels.some((c) => c.id === 'us') ? m.modalities.us : undefined;
  const usGrid = usMod ? m.grids[usMod.grid]! : null;
  const mrPhases = m.modalities.mr!.phaseTimes.length;
  const usPhases = usMod?.phaseTimes.length ?? 0;
  const blocks = blockDims(mrGrid.dims);
  // The MR grid's channels this study has (a study without masks packs them as zero).
  const mrGridIds = MR_GRID_CHANNELS.filter((id) => m.channels.some((c) => c.id === id));

  const mrWorldToTex = gridWorldToTex(mrGrid);
  const usToMr = (phase: number) => {
    const mats = m.registration?.usToMr ?? [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]];
    return mats.length === 1 ? mats[0]! : mats[phase]!;
  };
  const worldToUsTex = (phase: number) =>
    usGrid
      ? multiply(
          invertAffine(multiply(usGrid.voxelToWorld, texToVoxel(usGrid.dims))),
          invertAffine(usToMr(phase)),
        )
      : [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];

  const r = {
    mrGrid,
    usGrid,
    mrPhases,
    usPhases,
    mr: new Array<THREE.Data3DTexture | undefined>(mrPhases),
    us: new Array<THREE.Data3DTexture | undefined>(usPhases),
    worldToUsTex,
    blocks,
    mrRanges: emptyRanges(blocks, 4),
    usRanges: usGrid ? emptyRanges(blocks, 1) : null,
    mrData: new Array<Uint8Array | undefined>(mrPhases),
    usData: new Array<Uint8Array | undefined>(usPhases),
    loaded: 0,
    total: mrPhases + usPhases,
  };

  const yieldToUi = () => new Promise<void>((ok) => setTimeout(ok, 0));
  const load = async () => {
    for (let p = 0; p < Math.max(mrPhases, usPhases); p++) {
      if (p < mrPhases) {
        const data = await Promise.all(mrGridIds.map((id) => study.loadChunk(id, p)));
        const texels = packMrGrid(Object.fromEntries(mrGridIds.map((id, i) => [id, data[i]!])));
        const tex = createVolumeTexture(texels, mrGrid.dims, 4);
        renderer.initTexture(tex); // upload now, never during playback
        r.mr[p] = tex;
        r.mrData[p] = texels;
        foldMrGridRanges(r.mrRanges, texels, mrGrid.dims);
        r.loaded++;
        events.onPhase('mr', p, r.loaded, r.total);
        await yieldToUi();
      }
      if (usGrid && p < usPhases) {
        const data = await study.loadChunk('us', p);
        const tex = createVolumeTexture(data, usGrid.dims, 1);
        renderer.initTexture(tex);
        r.us[p] = tex;
        r.usData[p] = data;
        // US voxel → MR texture, for the per-block ranges.
        const usVoxelToMrTex = multiply(mrWorldToTex, multiply(usToMr(p), usGrid.voxelToWorld));
        foldUsRanges(r.usRanges!, data, usGrid.dims, usVoxelToMrTex, mrGrid.dims);
        r.loaded++;
        events.onPhase('us', p, r.loaded, r.total);
        await yieldToUi();
      }
    }
  };
  return { residency: r, done: load() };
}
