/**
 * CT as CT (issue 34): a CT study's voxels keep their Hounsfield units on the fixed scale of
 * app/shared/schema/ctValues.ts instead of a window of their own percentiles (which would put
 * contrast-filled blood at a different byte in every study and clip calcium away), and the
 * import says where the values do not look like what the scanner is said to be.
 */
import { CT_VALUES, huOfByte } from '../../app/shared/schema/ctValues.ts';
import type { Scanner } from '../../app/shared/study/schema.ts';
import { percentiles } from './filters.ts';
import { ImportError, type Volume } from './volume.ts';

/** Below this, a voxel is air or lung in HU; no MR magnitude image holds such values. */
const AIR_HU = -500;

/** The fixed HU window of a CT study, with the log's word where the values disagree with it. */
export function ctWindow(ct: readonly Volume[], warnings: string[]): [number, number] {
  const lo = huOfByte(CT_VALUES, 0),
    hi = huOfByte(CT_VALUES, 255);
  const [p05, p999] = percentiles(ct, 0.5, 99.9);
  if (p05 > AIR_HU)
    warnings.push(
      `the CT's values do not look like Hounsfield units (its 0.5 % percentile is ${p05.toFixed(0)}, no air below ${AIR_HU} HU): check the files' rescale (RescaleIntercept/Slope, scl_inter/scl_slope)`,
    );
  if (p999 > hi)
    warnings.push(
      `over 0.1 % of the CT's voxels are above ${hi} HU (metal or dense contrast): shown as ${hi} HU`,
    );
  return [lo, hi];
}

/** An MR whose values look like HU is probably a CT given without --modality ct: said. */
export function looksLikeHu(mrLow: number, warnings: string[]): void {
  if (mrLow < AIR_HU)
    warnings.push(
      `the MR's values look like Hounsfield units (its 0.5 % percentile is ${mrLow.toFixed(0)}): if this is CT, import it as CT (--modality ct; the app's "Modality" choice)`,
    );
}

/**
 * The primary image's scanner: a DICOM series' Modality where it has one (MR or CT; anything
 * else refused by name), the user's choice where the files say nothing; a choice that
 * contradicts the files is refused.
 */
export function scannerOf(
  fromFiles: string | null,
  given: Scanner | undefined,
  file: string | null,
): Scanner {
  const tag = fromFiles?.trim().toUpperCase() || null;
  if (tag !== null && tag !== 'MR' && tag !== 'CT')
    throw new ImportError(
      'read MR',
      file,
      `Modality (0008,0060) is ${tag}: the primary image must be an MR or CT cine`,
    );
  if (tag && given && tag !== given)
    throw new ImportError(
      'read MR',
      file,
      `the files say Modality ${tag}, the import was asked for ${given}: import them as ${tag}`,
    );
  return (tag as Scanner | null) ?? given ?? 'MR';
}
