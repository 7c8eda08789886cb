/**
 * What every image reader's header check gives back, before any voxel is read: the grid, the
 * voxel bytes, a 4D file's time step (the MR's heart rate comes from it, heartRate.ts).
 */
import type { ImportFile } from './io.ts';

export const MAX_HEADER = 64 * 1024;
export const MAX_FRAMES = 256;

export interface Header {
  format: 'nifti' | 'nrrd' | 'meta';
  /** i, j, k and frames (the 4th dimension; 1 for a 3D file). */
  size: [number, number, number, number];
  spacing: [number, number, number];
  /** Row-major 3×3 (direction cosines, or the scaled matrix where a format stores one). */
  direction: number[];
  bytesPerVoxel: number;
  /** Raw bytes the header promises, and the bytes the file (or its gzip stream) has. */
  declaredBytes: number;
  availableBytes: number;
  /** A detached header's data file, and the header's lines (to attach it where needed). */
  detached?: { data: ImportFile; lines: string[] };
  /** What the import log says about the file without refusing it (no orientation…). */
  warnings: string[];
  /** The geometry a user chose over the reader's (--geometry), voxel → LPS world, row-major 4×4. */
  voxelToWorld?: number[];
  /** NIfTI float data: how many voxels are NaN, and the first one's index. */
  nanVoxels?: number;
  firstNan?: number;
  /** A 4D file's step between frames, where its header has one (heartRate.ts reads the rate). */
  frameStep?: FrameStep;
}

/**
 * The 4th axis' spacing as the header stores it, and its unit: one the header names ('s', 'ms',
 * 'us'); 'either' where the format has none (MetaImage, a NRRD without `units`: seconds or
 * milliseconds, told apart by the rate they give); null where the header says it is unknown
 * (NIfTI xyzt_units 0). `field` names it for messages.
 */
export interface FrameStep {
  value: number;
  unit: 's' | 'ms' | 'us' | 'either' | null;
  field: string;
}

export const latin1 = (b: Uint8Array) => new TextDecoder('latin1').decode(b);
