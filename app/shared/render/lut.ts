/**
 * Lookup tables: 256 RGBA8 entries built from control points (value ∈ [0, 1] → colour, opacity).
 * The MR presets follow cine bSSFP contrast: blood bright, myocardium mid-grey, so a ramp that
 * starts above myocardium shows the blood pool and one that starts lower shows the muscle too.
 */
import { CHANNELS, LUT_ROWS } from '../study/channels.ts';

export interface LutPoint {
  x: number;
  r: number;
  g: number;
  b: number;
  a: number;
}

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

export const MR_LUT_PRESETS = {
  'blood pool': [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 0.62, r: 0.55, g: 0.1, b: 0.08, a: 0 },
    { x: 0.8, r: 0.95, g: 0.45, b: 0.35, a: 0.08 },
    { x: 1, r: 1, g: 0.9, b: 0.85, a: 0.3 },
  ],
  'blood and muscle': [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 0.25, r: 0.3, g: 0.1, b: 0.1, a: 0 },
    { x: 0.36, r: 0.7, g: 0.35, b: 0.3, a: 0.04 },
    { x: 0.45, r: 0.5, g: 0.2, b: 0.2, a: 0.0 },
    { x: 0.75, r: 0.9, g: 0.5, b: 0.4, a: 0.05 },
    { x: 1, r: 1, g: 0.95, b: 0.9, a: 0.25 },
  ],
  greyscale: [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 1, r: 1, g: 1, b: 1, a: 0.12 },
  ],
} as const satisfies Record<string, readonly LutPoint[]>;
export type MrLutPreset = keyof typeof MR_LUT_PRESETS;

/** Ultrasound: anechoic blood transparent, echoes bronze. */
export const US_LUT_PRESETS = {
  echoes: [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 0.45, r: 0.5, g: 0.4, b: 0.25, a: 0 },
    { x: 0.8, r: 0.9, g: 0.8, b: 0.6, a: 0.12 },
    { x: 1, r: 1, g: 0.95, b: 0.85, a: 0.3 },
  ],
  greyscale: [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 1, r: 1, g: 1, b: 1, a: 0.15 },
  ],
} as const satisfies Record<string, readonly LutPoint[]>;

/** Chamber enhancement: a soft mask ramps from transparent to the structure's colour. */
function maskRamp(r: number, g: number, b: number, a: number): readonly LutPoint[] {
  return [
    { x: 0, r, g, b, a: 0 },
    { x: 0.35, r, g, b, a: 0 },
    { x: 1, r, g, b, a },
  ];
}

export const MASK_LUT_PRESETS = {
  laa: { 'left atrium red': maskRamp(0.95, 0.25, 0.2, 0.35), outline: maskRamp(1, 0.6, 0.5, 0.08) },
  myo: { 'myocardium gold': maskRamp(0.95, 0.75, 0.3, 0.35), outline: maskRamp(1, 0.9, 0.6, 0.08) },
  rav: {
    'right heart blue': maskRamp(0.25, 0.45, 0.95, 0.35),
    outline: maskRamp(0.6, 0.7, 1, 0.08),
  },
} as const;

export type LutChoice = {
  mr: keyof typeof MR_LUT_PRESETS;
  us: keyof typeof US_LUT_PRESETS;
  laa: keyof typeof MASK_LUT_PRESETS.laa;
  myo: keyof typeof MASK_LUT_PRESETS.myo;
  rav: keyof typeof MASK_LUT_PRESETS.rav;
};

export const DEFAULT_LUTS: LutChoice = {
  mr: 'blood pool',
  us: 'echoes',
  laa: 'left atrium red',
  myo: 'myocardium gold',
  rav: 'right heart blue',
};

export function lutPresetNames(channel: keyof LutChoice): string[] {
  if (channel === 'mr') return Object.keys(MR_LUT_PRESETS);
  if (channel === 'us') return Object.keys(US_LUT_PRESETS);
  return Object.keys(MASK_LUT_PRESETS[channel]);
}

export function presetPoints(channel: keyof LutChoice, name: string): readonly LutPoint[] {
  const table = (
    channel === 'mr'
      ? MR_LUT_PRESETS
      : channel === 'us'
        ? US_LUT_PRESETS
        : MASK_LUT_PRESETS[channel]
  ) as Record<string, readonly LutPoint[]>;
  const pts = table[name];
  if (!pts) throw new RangeError(`no ${channel} lookup table named "${name}"`);
  return pts;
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
