/**
 * Lookup tables: 256 RGBA8 entries built from control points (value ∈ [0, 1] → colour, opacity).
 * The MR presets follow cine bSSFP contrast: blood bright, myocardium mid-grey, so a ramp that
 * starts above myocardium shows the blood pool and one that starts lower shows the muscle too.
 */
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
