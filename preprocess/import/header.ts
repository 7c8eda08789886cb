/** What every image reader's header check gives back, before any voxel is read. */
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
}

export const latin1 = (b: Uint8Array) => new TextDecoder('latin1').decode(b);
