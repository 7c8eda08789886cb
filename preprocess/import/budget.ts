/**
 * What the pipeline checks before it reads a voxel: the whole import's memory from the headers
 * (a budget, `--memory-gb`), and which of the ultrasound files are DICOM.
 */
import { isDicomFile } from './dicomUltrasound.ts';
import type { ImportFile } from './io.ts';
import { ImportError } from './volume.ts';

/**
 * The whole import's memory, estimated from the headers: every input voxel is held as float32
 * (4 bytes) and again as 8 bits (1), and while one file is read its reader holds its own copy
 * (4); with labels, each MR phase carries three masks through the B-spline as floats, then as
 * 8 bits (3 × 5). The default budget leaves room in a 4 GiB Node or Electron process.
 */
export const DEFAULT_MEMORY_BUDGET = 3 * 1024 ** 3;
const BYTES_PER_MR_VOXEL = 4 + 1;
export function estimateImportBytes(
  headers: readonly { size: readonly number[] }[],
  labelVoxels: number,
  mrFiles: number,
): number {
  const voxels = headers.map((h) => h.size.reduce((a, b) => a * b, 1));
  const all = voxels.reduce((a, b) => a + b, 0);
  const mrPhaseVoxels = voxels.slice(0, mrFiles).reduce((a, b) => a + b, 0);
  const biggest = Math.max(0, ...voxels);
  return all * BYTES_PER_MR_VOXEL + biggest * 4 + (labelVoxels ? mrPhaseVoxels * 3 * 5 : 0);
}
/** Bytes for a message: GiB from 0.1 GiB up, else MiB (a small budget does not read "0.0 GiB"). */
const size = (b: number) =>
  b >= 0.1 * 1024 ** 3 ? `${(b / 1024 ** 3).toFixed(1)} GiB` : `${(b / 1024 ** 2).toFixed(1)} MiB`;
export function checkBudget(bytes: number, budget: number): void {
  if (bytes > budget)
    throw new ImportError(
      'read',
      null,
      `the inputs need about ${size(bytes)} to import, over the ${size(budget)} budget: crop or subsample them first, or raise the budget (--memory-gb) on a machine that has the memory`,
    );
}

/**
 * The ultrasound files when they are DICOM (a folder's stray non-DICOM files skipped, said);
 * null when they are image files.
 */
export async function ultrasoundDicomFiles(
  files: readonly ImportFile[],
  warnings: string[],
): Promise<ImportFile[] | null> {
  const dicom = await Promise.all(files.map(isDicomFile));
  if (!dicom.some(Boolean)) return null;
  const skipped = files.filter((_, i) => !dicom[i]).map((f) => f.name);
  if (skipped.length)
    warnings.push(
      `${skipped.length} ultrasound file(s) skipped, not DICOM: ${skipped.slice(0, 5).join(', ')}${skipped.length > 5 ? ', …' : ''}`,
    );
  return files.filter((_, i) => dicom[i]);
}
