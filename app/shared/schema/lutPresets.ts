/**
 * The lookup tables' presets by channel, their names and each channel's default: the values the
 * scene's `channels.<id>.lut` field ranges over (schema/fields.ts), so they are schema. Building
 * a table from control points is render/lut.ts's.
 */

export interface LutPoint {
  x: number;
  r: number;
  g: number;
  b: number;
  a: number;
}

/** Greyscale: black and transparent to white at opacity `a`. */
function greyRamp(a: number): readonly LutPoint[] {
  return [
    { x: 0, r: 0, g: 0, b: 0, a: 0 },
    { x: 1, r: 1, g: 1, b: 1, a },
  ];
}

/** Chamber enhancement: a soft mask ramps from transparent to the structure's colour. */
function maskRamp(r: number, g: number, b: number, a: number): readonly LutPoint[] {
  return [
    { x: 0, r, g, b, a: 0 },
    { x: 0.35, r, g, b, a: 0 },
    { x: 1, r, g, b, a },
  ];
}

/** Every channel's presets by name, in the order the panel lists them. */
export const LUT_PRESETS = {
  /**
   * Cine bSSFP contrast: blood bright, myocardium mid-grey, so a ramp that starts above
   * myocardium shows the blood pool and one that starts lower shows the muscle too.
   */
  mr: {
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
    greyscale: greyRamp(0.12),
  },
  /** Ultrasound: anechoic blood transparent, echoes bronze. */
  us: {
    echoes: [
      { x: 0, r: 0, g: 0, b: 0, a: 0 },
      { x: 0.45, r: 0.5, g: 0.4, b: 0.25, a: 0 },
      { x: 0.8, r: 0.9, g: 0.8, b: 0.6, a: 0.12 },
      { x: 1, r: 1, g: 0.95, b: 0.85, a: 0.3 },
    ],
    greyscale: greyRamp(0.15),
  },
  laa: { 'left atrium red': maskRamp(0.95, 0.25, 0.2, 0.35), outline: maskRamp(1, 0.6, 0.5, 0.08) },
  myo: { 'myocardium gold': maskRamp(0.95, 0.75, 0.3, 0.35), outline: maskRamp(1, 0.9, 0.6, 0.08) },
  rav: {
    'right heart blue': maskRamp(0.25, 0.45, 0.95, 0.35),
    outline: maskRamp(0.6, 0.7, 1, 0.08),
  },
} as const satisfies Record<string, Record<string, readonly LutPoint[]>>;

/** One preset name per channel. */
export type LutChoice = { [C in keyof typeof LUT_PRESETS]: keyof (typeof LUT_PRESETS)[C] };

export const DEFAULT_LUTS: LutChoice = {
  mr: 'blood pool',
  us: 'echoes',
  laa: 'left atrium red',
  myo: 'myocardium gold',
  rav: 'right heart blue',
};

export function lutPresetNames(channel: keyof LutChoice): string[] {
  return Object.keys(LUT_PRESETS[channel]);
}

export function presetPoints(channel: keyof LutChoice, name: string): readonly LutPoint[] {
  const pts = (LUT_PRESETS[channel] as Record<string, readonly LutPoint[]>)[name];
  if (!pts) throw new RangeError(`no ${channel} lookup table named "${name}"`);
  return pts;
}
