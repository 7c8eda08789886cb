/**
 * Which source MR image each SEG frame was derived from: the series' instances (their WADO-RS
 * metadata) placed on the package's MR grid — the slice by ImagePositionPatient through the
 * grid's inverse (the importer keeps the series' own geometry as the grid, so a slice lands on
 * an integer k within a hundredth of a voxel), the phase by TriggerTime order within its slice
 * (scanners spread trigger times across slices; the importer groups them the same way).
 * Refused with the reason — and the SEG then references the series without per-frame
 * derivation — for multi-frame instances, missing geometry, another pixel matrix or counts
 * that do not fit the grid. Where it holds, each SEG pixel is its source pixel (Spatial
 * Locations Preserved).
 * Pure.
 */
import { invertAffine, transformPoint } from '../../app/shared/math/mat4.ts';
import type { Grid } from '../../app/shared/study/schema.ts';
import type { SourceInstance } from './dicomDataset.ts';

/** How far from a voxel's centre a slice's position may lie, in voxels. */
const POSITION_TOLERANCE = 0.05;

export type FrameRefs = { refs: SourceInstance[][] } | { problem: string };

/** `refs[phase][k]`: the source instance of MR phase `phase`, slice `k`. */
export function sourceFrameRefs(
  instances: readonly SourceInstance[],
  grid: Grid,
  phases: number,
): FrameRefs {
  if (instances.some((i) => i.frames > 1))
    return { problem: 'the source series is multi-frame (referenced as a series only)' };
  const inverse = invertAffine(grid.voxelToWorld);
  const nz = grid.dims[2];
  const bySlice: SourceInstance[][] = Array.from({ length: nz }, () => []);
  for (const inst of instances) {
    if (inst.rows !== grid.dims[1] || inst.columns !== grid.dims[0])
      return {
        problem: `instance ${inst.instanceUid} is not ${grid.dims[0]}×${grid.dims[1]} pixels`,
      };
    if (!inst.position || inst.position.length !== 3 || inst.triggerTimeMs === null)
      return { problem: `instance ${inst.instanceUid} has no ImagePositionPatient or TriggerTime` };
    const [i, j, k] = transformPoint(inverse, inst.position as [number, number, number]);
    const slice = Math.round(k);
    if (
      Math.abs(i) > POSITION_TOLERANCE ||
      Math.abs(j) > POSITION_TOLERANCE ||
      Math.abs(k - slice) > POSITION_TOLERANCE ||
      slice < 0 ||
      slice >= nz
    )
      return { problem: `instance ${inst.instanceUid} does not lie on a slice of the MR grid` };
    bySlice[slice]!.push(inst);
  }
  const bad = bySlice.findIndex((s) => s.length !== phases);
  if (bad >= 0)
    return {
      problem: `slice ${bad + 1} has ${bySlice[bad]!.length} instances for ${phases} phases`,
    };
  const sorted = bySlice.map((s) => [...s].sort((a, b) => a.triggerTimeMs! - b.triggerTimeMs!));
  return {
    refs: Array.from({ length: phases }, (_, p) => sorted.map((s) => s[p]!)),
  };
}
