/**
 * What a study's primary (anatomical) grid measures: the scanner, and for CT the Hounsfield
 * scale its bytes stand on (the manifest's `modalities.mr.scanner` and `values`, issue 34 item
 * 6). A CT keeps the MR's channel, grid and texel (channels.ts): only its name, its lookup-table
 * presets (lutPresets.ts, defined in HU and placed through this scale) and the slice views'
 * window (in HU) differ. The importer writes CT with `CT_VALUES`.
 *
 * Pure, part of the schema layer: imports nothing (the study schema's `VoxelValues` has this
 * shape; study/ may import schema/, never the other way).
 */

/** The primary grid's scanner (a manifest without one is an MR). */
export type Scanner = 'MR' | 'CT';

/** The byte b of a voxel stands for offset + step · b HU. */
export interface HuValues {
  readonly unit: 'HU';
  readonly offset: number;
  readonly step: number;
}

/**
 * The importer's CT scale: byte 0 = −1024 HU (air and below), 255 = 2036 HU, 12 HU a step —
 * air, fat (≈ −100), muscle (40–150), iodinated blood (250–600), calcium and bone (≥ 400) all
 * apart, at the cost of 12 HU resolution (soft tissue contrast in a cardiac CTA is ≥ 50 HU).
 */
export const CT_VALUES: HuValues = { unit: 'HU', offset: -1024, step: 12 };

/** The largest byte a voxel holds. */
const TOP = 255;

/** The HU that byte `b` stands for. */
export const huOfByte = (v: HuValues, b: number): number => v.offset + v.step * b;

/** The byte nearest to `hu` (clamped to 0–255: what the importer stores). */
export const byteOfHu = (v: HuValues, hu: number): number =>
  Math.min(TOP, Math.max(0, Math.round((hu - v.offset) / v.step)));

/** Where `hu` falls on the 0–1 axis the lookup tables and the slice window use (unclamped). */
export const huToAxis = (hu: number, v: HuValues): number => (hu - v.offset) / v.step / TOP;

/** The HU that a position on the 0–1 axis stands for. */
export const axisToHu = (x: number, v: HuValues): number => v.offset + v.step * TOP * x;

/** The primary grid as the renderer needs it: an MR (bytes without a unit) or a CT in HU. */
export type PrimaryImage = { scanner: 'MR' } | { scanner: 'CT'; values: HuValues };

export const MR_IMAGE: PrimaryImage = { scanner: 'MR' };

/**
 * A manifest's primary modality as a PrimaryImage. The reader demands `values` of a CT; one
 * without (a package the reader did not check) reads at the importer's scale. `values` of an
 * MR mean nothing and are ignored.
 */
export function primaryImage(
  mr: { scanner?: Scanner; values?: HuValues } | undefined,
): PrimaryImage {
  if (mr?.scanner !== 'CT') return MR_IMAGE;
  return { scanner: 'CT', values: mr.values ?? CT_VALUES };
}
