/**
 * One volume of the residency's load, from its stored chunks to what the GPU and the CPU copies
 * take: checked against the manifest (sha256), inflated, brought to the resident level, packed to
 * the study's MR-grid layout, and folded into its per-block value ranges. Pure and self-contained
 * (structured-clone in, transferable out), so the page runs it in a pool of workers, several
 * phases at a time.
 */
import { decodeChunk } from '../study/reader.ts';
import type { ChunkEntry } from '../study/schema.ts';
import type { ChannelId, MrGridLayout } from '../schema/channels.ts';
import { packMrGrid } from './cpuRaycast.ts';
import { downsample, levelDims, type Dims3 } from './levels.ts';
import { blockDims, emptyRanges, foldMrGridRanges, foldUsRanges } from './occupancy.ts';

export interface PhaseJob {
  kind: 'mr' | 'us';
  /** One entry and its stored bytes per channel (the MR grid's channels, or the ultrasound). */
  entries: ChunkEntry[];
  packed: Uint8Array[];
  /** The grid's dims at full resolution. */
  dims: Dims3;
  level: number;
  mrLayout: MrGridLayout;
  /** MR-grid dims at the resident level (the occupancy blocks are over them). */
  mrDims: Dims3;
  /** Ultrasound: its voxel (at the resident level) → MR texture. */
  usVoxelToMrTex?: number[];
}

export interface PhaseResult {
  texels: Uint8Array;
  /** Per-block ranges of this volume alone (four per block for the MR grid, one for the US). */
  ranges: Uint8Array;
}

export async function decodePhase(job: PhaseJob): Promise<PhaseResult> {
  const voxels = await Promise.all(
    job.entries.map(async (e, i) =>
      downsample(await decodeChunk(e, job.packed[i]!), job.dims, job.level),
    ),
  );
  const blocks = blockDims(job.mrDims);
  if (job.kind === 'mr') {
    const byId = Object.fromEntries(
      job.entries.map((e, i) => [e.channel as ChannelId, voxels[i]!]),
    );
    const texels = packMrGrid(byId, job.mrLayout);
    const ranges = emptyRanges(blocks, 4);
    foldMrGridRanges(ranges, texels, job.mrDims, job.mrLayout);
    return { texels, ranges };
  }
  const texels = voxels[0]!;
  const ranges = emptyRanges(blocks, 1);
  foldUsRanges(ranges, texels, levelDims(job.dims, job.level), job.usVoxelToMrTex!, job.mrDims);
  return { texels, ranges };
}

/** Widen `into` by `from` (both min/max pairs per block and channel). */
export function mergeRanges(into: Uint8Array, from: Uint8Array): void {
  for (let i = 0; i < into.length; i += 2) {
    if (from[i]! < into[i]!) into[i] = from[i]!;
    if (from[i + 1]! > into[i + 1]!) into[i + 1] = from[i + 1]!;
  }
}
