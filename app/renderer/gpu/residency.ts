/**
 * GPU residency: every phase of every channel is uploaded once and stays resident; playback only
 * rebinds textures, so no byte is uploaded while the heart beats.
 *
 * Loading is a pipeline: the stored chunks of several volumes are read ahead, checked (sha256),
 * inflated, packed and folded into per-block ranges in a pool of workers (phaseDecode.ts), and
 * uploaded on the page strictly in order — MR phase 0, US phase 0, MR phase 1, … — so the first
 * frame comes as soon as phase 0 is resident while later phases are still being decoded.
 *
 * Texels are packed to what the study has (channels.ts `mrGridLayout`): MR alone is one byte a
 * voxel (R8), MR and one mask two (RG8), else four (RGBA8); the ultrasound keeps its own grid,
 * one byte (R8). A study whose textures exceed the GPU budget (or a 3D texture's largest size)
 * is made resident at a coarser level (levels.ts), said in `level`.
 */
import * as THREE from 'three';
import { createVolumeTexture } from './volumeMaterial.ts';
import type { Study } from '../../shared/study/reader.ts';
import { blockDims, emptyRanges } from '../../shared/render/occupancy.ts';
import { texToVoxel, worldToTex as gridWorldToTex } from '../../shared/render/volumeGeometry.ts';
import { invertAffine, multiply } from '../../shared/math/mat4.ts';
import type { Grid } from '../../shared/study/schema.ts';
import { MR_GRID_CHANNELS, mrGridLayout, type MrGridLayout } from '../../shared/schema/channels.ts';
import { chooseLevel, gridAtLevel, type Dims3 } from '../../shared/render/levels.ts';
import { mergeRanges, type PhaseJob, type PhaseResult } from '../../shared/render/phaseDecode.ts';
import { createPhasePool, type PhasePool } from '../load/phasePool.ts';

export interface Residency {
  /** The MR grid as resident (the manifest's, or a coarser level of it: same world box). */
  readonly mrGrid: Grid;
  readonly usGrid: Grid | null;
  readonly mrPhases: number;
  readonly usPhases: number;
  /** How the MR grid's channels share a texel (1, 2 or 4 bytes a voxel). */
  readonly mrLayout: MrGridLayout;
  /** 0 = full resolution; L = every axis halved L times to fit the GPU budget. */
  readonly level: number;
  readonly mr: (THREE.Data3DTexture | undefined)[];
  readonly us: (THREE.Data3DTexture | undefined)[];
  /** MR world → US texture, per US phase (the registration may differ by phase). */
  worldToUsTex(phase: number): number[];
  readonly blocks: [number, number, number];
  readonly mrRanges: Uint8Array;
  readonly usRanges: Uint8Array | null;
  /** CPU copies (for the reference renderer, histograms and tests), in `mrLayout`. */
  readonly mrData: (Uint8Array | undefined)[];
  readonly usData: (Uint8Array | undefined)[];
  readonly loaded: number;
  readonly total: number;
  /** Bytes of volume textures uploaded so far (what stays resident on the GPU). */
  readonly residentBytes: number;
  /** ms from the start of loading: phase 0 (MR and US) resident, every phase resident. */
  readonly timing: { firstMs: number | null; allMs: number | null; workers: number };
}

export interface LoadEvents {
  onPhase(kind: 'mr' | 'us', phase: number, loaded: number, total: number): void;
}

export interface ResidencyOptions {
  /** Texture bytes the study may take on the GPU (default 1.5 GiB). */
  budgetBytes?: number;
  /** Decoding workers (default: the cores but one, 1–4). */
  workers?: number;
}

export const DEFAULT_GPU_BUDGET_BYTES = 1.5 * 2 ** 30;

/** `?gpuBudgetMB=` (tests: the texture bytes a study may take), `?loadWorkers=` (the bench). */
export const residencyOptions = (params: URLSearchParams): ResidencyOptions => ({
  budgetBytes: Number(params.get('gpuBudgetMB')) * 2 ** 20 || undefined,
  workers: params.has('loadWorkers') ? Number(params.get('loadWorkers')) : undefined,
});

/** What the header says of the resident bytes. */
export const onGpu = (bytes: number) =>
  `${(bytes / 1e6).toFixed(bytes < 1e7 ? 1 : 0)} MB on the GPU`;

interface Job {
  kind: 'mr' | 'us';
  phase: number;
}

export function startResidency(
  study: Study,
  renderer: THREE.WebGLRenderer,
  events: LoadEvents,
  opts: ResidencyOptions = {},
): { residency: Residency; done: Promise<void> } {
  const t0 = performance.now();
  const m = study.manifest;
  const fullMrGrid = m.grids[m.modalities.mr!.grid]!;
  const usMod =
    m.modalities.us && m.channels.some((c) => c.id === 'us') ? m.modalities.us : undefined;
  const fullUsGrid = usMod ? m.grids[usMod.grid]! : null;
  const mrPhases = m.modalities.mr!.phaseTimes.length;
  const usPhases = usMod?.phaseTimes.length ?? 0;
  // The MR grid's channels this study has, and the texel that holds exactly those.
  const mrGridIds = MR_GRID_CHANNELS.filter((id) => m.channels.some((c) => c.id === id));
  const mrLayout = mrGridLayout(mrGridIds);
  const gl = renderer.getContext() as WebGL2RenderingContext;
  let level = 0;
  let refusal: Error | null = null;
  try {
    level = chooseLevel(
      [
        { dims: fullMrGrid.dims, phases: mrPhases, bytesPerVoxel: mrLayout.components },
        ...(fullUsGrid ? [{ dims: fullUsGrid.dims, phases: usPhases, bytesPerVoxel: 1 }] : []),
        // The still frames' precomputed gradient of the phase shown (RGBA16F, gradientTexture.ts).
        { dims: fullMrGrid.dims, phases: 1, bytesPerVoxel: 8 },
      ],
      opts.budgetBytes ?? DEFAULT_GPU_BUDGET_BYTES,
      gl.getParameter(gl.MAX_3D_TEXTURE_SIZE) as number,
    ).level;
  } catch (e) {
    refusal = e as Error; // nothing is loaded: `done` says why
  }
  const mrGrid = gridAtLevel(fullMrGrid, level);
  const usGrid = fullUsGrid ? gridAtLevel(fullUsGrid, level) : null;
  const blocks = blockDims(mrGrid.dims);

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
    mrLayout,
    level,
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
    residentBytes: 0,
    timing: { firstMs: null as number | null, allMs: null as number | null, workers: 0 },
  };

  // Upload order: MR phase 0, US phase 0, MR phase 1, …
  const jobs: Job[] = [];
  for (let p = 0; p < Math.max(mrPhases, usPhases); p++) {
    if (p < mrPhases) jobs.push({ kind: 'mr', phase: p });
    if (usGrid && p < usPhases) jobs.push({ kind: 'us', phase: p });
  }
  const jobOf = async (j: Job): Promise<PhaseJob> => {
    const ids = j.kind === 'mr' ? mrGridIds : ['us'];
    const read = await Promise.all(ids.map((id) => study.readChunk(id, j.phase)));
    return {
      kind: j.kind,
      entries: read.map((x) => x.entry),
      packed: read.map((x) => x.packed),
      dims: (j.kind === 'mr' ? fullMrGrid : fullUsGrid!).dims as Dims3,
      level,
      mrLayout,
      mrDims: mrGrid.dims,
      usVoxelToMrTex:
        j.kind === 'us'
          ? multiply(mrWorldToTex, multiply(usToMr(j.phase), usGrid!.voxelToWorld))
          : undefined,
    };
  };

  const cores = navigator.hardwareConcurrency || 2;
  const pool: PhasePool = createPhasePool(
    refusal ? 0 : (opts.workers ?? Math.min(4, Math.max(1, cores - 1))),
  );
  r.timing.workers = pool.size;
  // Read and decode ahead: two volumes per worker in flight, uploads strictly in order.
  const ahead = Math.max(2, 2 * pool.size);
  const started: Promise<PhaseResult>[] = [];
  const start = (i: number) => (started[i] ??= jobOf(jobs[i]!).then((job) => pool.run(job)));
  const yieldToUi = () => new Promise<void>((ok) => setTimeout(ok, 0));

  const upload = (j: Job, res: PhaseResult) => {
    const grid = j.kind === 'mr' ? mrGrid : usGrid!;
    const tex = createVolumeTexture(
      res.texels,
      grid.dims,
      j.kind === 'mr' ? mrLayout.components : 1,
    );
    renderer.initTexture(tex); // upload now, never during playback
    if (j.kind === 'mr') {
      r.mr[j.phase] = tex;
      r.mrData[j.phase] = res.texels;
      mergeRanges(r.mrRanges, res.ranges);
    } else {
      r.us[j.phase] = tex;
      r.usData[j.phase] = res.texels;
      mergeRanges(r.usRanges!, res.ranges);
    }
    r.residentBytes += res.texels.byteLength;
    r.loaded++;
    if (r.timing.firstMs === null && r.mr[0] && (!usGrid || r.us[0]))
      r.timing.firstMs = performance.now() - t0;
  };

  const load = async () => {
    if (refusal) throw refusal;
    try {
      for (let i = 0; i < jobs.length; i++) {
        for (let k = i; k < Math.min(jobs.length, i + ahead); k++) void start(k).catch(() => {});
        const j = jobs[i]!;
        upload(j, await started[i]!);
        events.onPhase(j.kind, j.phase, r.loaded, r.total);
        await yieldToUi();
      }
      r.timing.allMs = performance.now() - t0;
    } finally {
      pool.dispose();
    }
  };
  return { residency: r, done: load() };
}
