/**
 * Amplatzer septal occluder sizes (public catalogue facts, as in SlicerHeart's 26 presets):
 * waist 4–38 mm; for waists 4–10 mm the right-atrial disc is 8 mm and the left-atrial disc
 * 12 mm wider than the waist, with a 3 mm waist; for 11–32 mm, 10 and 14 mm wider with a 4 mm
 * waist; for 34–38 mm, 10 and 16 mm wider with a 4 mm waist.
 */
import { OCCLUDER_FIELDS } from '../schema/fields.ts';

export interface OccluderSize {
  /** Catalogue label, e.g. "ASO 18 mm"; absent for a continuous size between catalogue steps. */
  model?: string;
  waistDiameterMm: number;
  raDiscDiameterMm: number;
  laDiscDiameterMm: number;
  waistLengthMm: number;
}

export const CATALOGUE_WAISTS = [
  4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38,
] as const;
/** The catalogue's waist range: the scene's `occluder.waistMm` field's bounds (schema/fields.ts). */
export const MIN_WAIST_MM = OCCLUDER_FIELDS.waistMm.min;
export const MAX_WAIST_MM = OCCLUDER_FIELDS.waistMm.max;

function discs(w: number): { ra: number; la: number; waistLength: number } {
  if (w <= 10) return { ra: w + 8, la: w + 12, waistLength: 3 };
  if (w <= 32) return { ra: w + 10, la: w + 14, waistLength: 4 };
  return { ra: w + 10, la: w + 16, waistLength: 4 };
}

export const CATALOGUE: readonly OccluderSize[] = CATALOGUE_WAISTS.map((w) => {
  const d = discs(w);
  return {
    model: `ASO ${w} mm`,
    waistDiameterMm: w,
    raDiscDiameterMm: d.ra,
    laDiscDiameterMm: d.la,
    waistLengthMm: d.waistLength,
  };
});

/**
 * A continuous size: disc diameters and waist length interpolated between the catalogue sizes
 * that bracket the waist, so the slider never jumps (and equals the catalogue at its steps).
 */
export function sizeForWaist(waistMm: number): OccluderSize {
  if (!Number.isFinite(waistMm)) throw new RangeError('waist diameter must be finite');
  const w = Math.min(MAX_WAIST_MM, Math.max(MIN_WAIST_MM, waistMm));
  const exact = CATALOGUE.find((c) => c.waistDiameterMm === w);
  if (exact) return exact;
  const hi = CATALOGUE.findIndex((c) => c.waistDiameterMm > w);
  const a = CATALOGUE[hi - 1]!,
    b = CATALOGUE[hi]!;
  const f = (w - a.waistDiameterMm) / (b.waistDiameterMm - a.waistDiameterMm);
  const lerp = (x: number, y: number) => x + (y - x) * f;
  return {
    waistDiameterMm: w,
    raDiscDiameterMm: lerp(a.raDiscDiameterMm, b.raDiscDiameterMm),
    laDiscDiameterMm: lerp(a.laDiscDiameterMm, b.laDiscDiameterMm),
    waistLengthMm: lerp(a.waistLengthMm, b.waistLengthMm),
  };
}

/**
 * Suggested catalogue size for a measured defect: the smallest waist at least the stretched
 * diameter, where the static diameter is stretched by a margin (common practice sizes the device
 * 0–4 mm over the defect; the default adds 2 mm). Null if beyond the largest device.
 */
export function suggestSize(defectDiameterMm: number, marginMm = 2): OccluderSize | null {
  if (!Number.isFinite(defectDiameterMm) || defectDiameterMm <= 0) return null;
  return CATALOGUE.find((c) => c.waistDiameterMm >= defectDiameterMm + marginMm) ?? null;
}
