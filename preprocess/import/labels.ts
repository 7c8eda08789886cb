/**
 * The study's labels, whichever file holds them (`--labels`): an end-diastolic label map on the
 * MR grid (NIfTI, NRRD, MetaImage: 1 LA + aorta, 2 LV myocardium, 3 RA + RV), propagated over
 * the phases by registration; or a DICOM SEG (segLabels.ts), which gives every phase's masks
 * itself where it holds every phase, and an end-diastolic label map where it holds one.
 * A file is taken for a SEG by its DICOM preamble or a .dcm name (so a damaged .dcm is refused
 * as DICOM, not as an unknown image format), and read before the MR is, so a file that is not
 * a SEG costs no MR read; where it lies is checked once the MR is read. Portable.
 */
import { MASK_CHANNELS } from '../../app/shared/schema/channels.ts';
import { isPart10 } from './dicomParse.ts';
import { readSegmentation, type Segmentation } from './dicomSeg.ts';
import { inspectImage, readImageFile, type GeometrySource } from './formats.ts';
import type { ImportFile, ItkBackend } from './io.ts';
import { segLabels, type MrTarget, type SegLabels } from './segLabels.ts';
import { ImportError, sameGrid } from './volume.ts';

export type { MrTarget, SegLabels } from './segLabels.ts';

const LEGEND = MASK_CHANNELS.map((s) => `${s.label} ${s.name}`).join(', ');

/** Whether a labels file is DICOM (read as a SEG). */
export async function isDicomLabels(file: ImportFile): Promise<boolean> {
  return /\.(dcm|dicom)$/i.test(file.name) || (await isPart10(file));
}

/**
 * A SEG's own checks (not DICOM, truncated, not a SEG, its format), before any MR voxel is read:
 * the SEG read to its pixels, or null for a label map (read with the MR, against its grid).
 */
export async function inspectLabels(file: ImportFile): Promise<Segmentation | null> {
  return (await isDicomLabels(file)) ? readSegmentation(file) : null;
}

/** How many label voxels the budget counts: the map's, or the SEG's frames'. */
export async function labelVoxels(
  file: ImportFile,
  seg: Segmentation | null,
  geometry?: GeometrySource,
): Promise<number> {
  if (seg) return seg.rows * seg.columns * seg.frames.length;
  const h = await inspectImage(file, 'labels', geometry);
  return h.size.slice(0, 3).reduce((a, b) => a * b, 1);
}

/**
 * An end-diastolic label map file, checked against the MR grid and the label legend; a NIfTI
 * header that contradicts itself is read with the MR's choice (`--geometry`): a label map is
 * saved with its image's header.
 */
async function labelMapFile(
  file: ImportFile,
  itk: ItkBackend,
  mr: MrTarget,
  warnings: string[],
  geometry?: GeometrySource,
): Promise<SegLabels> {
  const [l, ...rest] = await readImageFile(file, itk, { purpose: 'labels', warnings, geometry });
  if (rest.length || !l)
    throw new ImportError('read labels', file.name, 'a 3D label map is expected');
  if (!sameGrid(l, mr.grid, 0.01))
    throw new ImportError(
      'read labels',
      file.name,
      'the label map is not on the MR grid (dims and voxel→world must match)',
    );
  for (const x of l.data)
    if (!(Number.isInteger(x) && x >= 0 && x <= MASK_CHANNELS.length))
      throw new ImportError(
        'read labels',
        file.name,
        `label value ${x}: only 0–${MASK_CHANNELS.length} are defined (${LEGEND})`,
      );
  return { kind: 'ed', labels: l };
}

/** The labels of `file` on the MR: every phase's masks, or the end-diastolic label map. */
export async function readLabels(
  file: ImportFile,
  seg: Segmentation | null,
  itk: ItkBackend,
  mr: MrTarget,
  warnings: string[],
  geometry?: GeometrySource,
): Promise<SegLabels> {
  return seg ? segLabels(seg, mr, warnings) : labelMapFile(file, itk, mr, warnings, geometry);
}
