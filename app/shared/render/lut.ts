/**
 * Lookup tables: 256 RGBA8 entries built from control points (value ∈ [0, 1] → colour, opacity).
 * The presets, their names and each channel's default are schema/lutPresets.ts's.
 */
import { CHANNELS, LUT_ROWS } from '../schema/channels.ts';
import type { LutChoice, LutPoint } from '../schema/lutPresets.ts';

export const LUT_SIZE = 256;

export function buildLut(points: readonly LutPoint[]): Uint8Array {
  const pts = [...points].sort((p, q) => p.x - q.x);
  if (pts.length === 0) throw new Error('a lookup table needs at least one control point');
  const out = new Uint8Array(LUT_SIZE * 4);
  const q = (v: number) => Math.round(255 * Math.min(1, Math.max(0, v)));
  for (let i = 0; i < LUT_SIZE; i++) {
    const x = i / (LUT_SIZE - 1);
    let k = 0;
    while (k < pts.length - 1 && pts[k + 1]!.x < x) k++;
    const p = pts[k]!,
      n = pts[Math.min(k + 1, pts.length - 1)]!;
    const f = x <= p.x ? 0 : n.x === p.x ? 1 : Math.min(1, (x - p.x) / (n.x - p.x));
    out[i * 4] = q(p.r + (n.r - p.r) * f);
    out[i * 4 + 1] = q(p.g + (n.g - p.g) * f);
    out[i * 4 + 2] = q(p.b + (n.b - p.b) * f);
    out[i * 4 + 3] = q(p.a + (n.a - p.a) * f);
  }
  return out;
}

/** The LUT texture (one row per channel, at the channel table's row) from control points. */
export function buildLutRows(rows: Record<keyof LutChoice, readonly LutPoint[]>): Uint8Array {
  const out = new Uint8Array(LUT_ROWS * LUT_SIZE * 4);
  for (const c of CHANNELS) out.set(buildLut(rows[c.id]), c.lutRow * LUT_SIZE * 4);
  return out;
}

/**
 * The MR table for a cine study without masks, from its histogram (256 bins of the 8-bit MR at
 * phase 0): in bSSFP cine the blood pool is the brightest tissue in the field of view and a
 * small part of it, so the ramp opens at the intensity above which BLOOD_FRACTION of the
 * non-background voxels lie (background: the darkest BACKGROUND_FRACTION), and is half opaque
 * at the brightest — the blood pool shows as a cast of the chambers on first open, the
 * myocardium and the rest stay clear. Null when the histogram has no spread.
 */
export const BLOOD_FRACTION = 0.12;
const BACKGROUND_FRACTION = 0.3;
export function autoMrTable(histogram: Uint32Array): LutPoint[] | null {
  const total = histogram.reduce((a, b) => a + b, 0);
  if (!total) return null;
  const at = (fraction: number, from = 0) => {
    let n = 0;
    const want = from + fraction * (total - from);
    for (let i = 0; i < histogram.length; i++) {
      n += histogram[i]!;
      if (n >= want) return i / (histogram.length - 1);
    }
    return 1;
  };
  const background = at(BACKGROUND_FRACTION) * (histogram.length - 1);
  let below = 0;
  for (let i = 0; i <= background; i++) below += histogram[i]!;
  const open = at(1 - BLOOD_FRACTION, below);
  const full = at(1 - BLOOD_FRACTION / 4, below);
  if (!(open < 1) || !(full > open - 1e-6)) return null;
  const mid = Math.min(0.995, Math.max(open + 0.01, full));
  return [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: open, r: 0.55, g: 0.1, b: 0.08, a: 0 },
    { x: mid, r: 0.95, g: 0.45, b: 0.35, a: 0.12 },
    { x: 1, r: 1, g: 0.9, b: 0.85, a: 0.5 },
  ];
}
