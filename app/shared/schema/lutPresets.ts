/**
 * The lookup tables' presets by channel, their names and each channel's default: the values the
 * scene's `channels.<id>.lut` field ranges over (schema/fields.ts), so they are schema. Building
 * a table from control points is render/lut.ts's.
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
