/**
 * The lookup tables' presets by channel, their names and each channel's default: the values the
 * scene's `channels.<id>.lut` field ranges over (schema/fields.ts), so they are schema. Building
 * a table from control points is render/lut.ts's.
 *
 * The primary channel has a second set for a CT study (ctValues.ts), defined in Hounsfield units
 * and placed on the byte axis through the study's own `values`, so another scale is still right.
 * The document holds one name for every peer; a study shows the name where its scanner has it,
 * else its scanner's default (`effectivePreset`) — nothing is written for that, so an MR study
 * reads exactly as before.
 */
import { huToAxis, MR_IMAGE, type HuValues, type PrimaryImage, type Scanner } from './ctValues.ts';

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

/** A CT preset's control point: at a value in HU instead of on the byte axis. */
export interface HuPoint {
  hu: number;
  r: number;
  g: number;
  b: number;
  a: number;
}

/**
 * The primary channel's presets on a CT study, in HU (cardiac CTA: air ≈ −1000, fat ≈ −100,
 * myocardium 40–150, iodinated blood 250–600, calcium and bone above ≈ 400). Above the last
 * point and below the first a table holds that point's colour.
 */
export const CT_LUT_PRESETS = {
  /** The contrast-filled chambers and vessels opaque, red to white; muscle and fat clear. */
  'contrast blood pool': [
    { hu: 150, r: 0.55, g: 0.1, b: 0.08, a: 0 },
    { hu: 250, r: 0.85, g: 0.3, b: 0.25, a: 0.1 },
    { hu: 400, r: 1, g: 0.6, b: 0.5, a: 0.3 },
    { hu: 600, r: 1, g: 0.95, b: 0.9, a: 0.45 },
  ],
  /** The muscle (40–150 HU) as a shell, the blood pool inside it faint. */
  myocardium: [
    { hu: 0, r: 0.45, g: 0.15, b: 0.12, a: 0 },
    { hu: 60, r: 0.8, g: 0.35, b: 0.3, a: 0.12 },
    { hu: 150, r: 0.85, g: 0.45, b: 0.38, a: 0.12 },
    { hu: 220, r: 0.95, g: 0.7, b: 0.65, a: 0.015 },
    { hu: 600, r: 1, g: 0.9, b: 0.85, a: 0.03 },
  ],
  /** Calcium (and bone) bright white from ≈ 400 HU; everything else near transparent. */
  calcium: [
    { hu: 0, r: 0.6, g: 0.6, b: 0.6, a: 0 },
    { hu: 380, r: 0.8, g: 0.8, b: 0.8, a: 0.01 },
    { hu: 480, r: 1, g: 1, b: 1, a: 0.6 },
    { hu: 1000, r: 1, g: 1, b: 1, a: 0.8 },
  ],
  /** Greyscale over soft tissue to bone: air and fat clear. */
  greyscale: [
    { hu: -200, r: 0, g: 0, b: 0, a: 0 },
    { hu: 1000, r: 1, g: 1, b: 1, a: 0.12 },
  ],
} as const satisfies Record<string, readonly HuPoint[]>;

export type CtLutName = keyof typeof CT_LUT_PRESETS;
export const CT_DEFAULT_LUT: CtLutName = 'contrast blood pool';

/**
 * One preset name per channel: the primary channel's may be either scanner's (the document's
 * field takes both; a study shows its own, `effectivePreset`).
 */
export type LutChoice = {
  [C in keyof typeof LUT_PRESETS]:
    keyof (typeof LUT_PRESETS)[C] | (C extends 'mr' ? CtLutName : never);
};

export const DEFAULT_LUTS: LutChoice = {
  mr: 'blood pool',
  us: 'echoes',
  laa: 'left atrium red',
  myo: 'myocardium gold',
  rav: 'right heart blue',
};

/** Does the scanner give this channel its own presets (the primary channel on a CT)? */
const inHu = (channel: keyof LutChoice, scanner: Scanner) => channel === 'mr' && scanner === 'CT';

/** The presets a study lists for a channel, in order: its scanner's, for the primary channel. */
export function lutPresetNames(channel: keyof LutChoice, scanner: Scanner = 'MR'): string[] {
  return Object.keys(inHu(channel, scanner) ? CT_LUT_PRESETS : LUT_PRESETS[channel]);
}

/** Every name the document's field takes for a channel: any scanner's (each once). */
export function lutFieldNames(channel: keyof LutChoice): string[] {
  return [...new Set([...lutPresetNames(channel, 'MR'), ...lutPresetNames(channel, 'CT')])];
}

/** A channel's default preset on a study of `scanner`. */
export const defaultLut = (channel: keyof LutChoice, scanner: Scanner = 'MR'): string =>
  inHu(channel, scanner) ? CT_DEFAULT_LUT : DEFAULT_LUTS[channel];

/**
 * The preset a study shows for the document's `name`: that one where the study's scanner has
 * it, else the scanner's default — a CT opened on a document that holds an MR name (the
 * document's default is 'blood pool') shows 'contrast blood pool', without a write; a name
 * both have ('greyscale') carries over.
 */
export function effectivePreset(channel: keyof LutChoice, name: string, scanner: Scanner = 'MR') {
  return lutPresetNames(channel, scanner).includes(name) ? name : defaultLut(channel, scanner);
}

/** The control points of a study's preset `name` (a CT's placed through its HU scale). */
export function presetPoints(
  channel: keyof LutChoice,
  name: string,
  image: PrimaryImage = MR_IMAGE,
): readonly LutPoint[] {
  if (image.scanner === 'CT' && inHu(channel, image.scanner)) {
    const hu = (CT_LUT_PRESETS as Record<string, readonly HuPoint[]>)[name];
    if (!hu) throw new RangeError(`no CT lookup table named "${name}"`);
    return placeHu(hu, image.values);
  }
  const pts = (LUT_PRESETS[channel] as Record<string, readonly LutPoint[]>)[name];
  if (!pts) throw new RangeError(`no ${channel} lookup table named "${name}"`);
  return pts;
}

/**
 * HU control points on the 0–1 byte axis of a study's scale, cut to [0, 1] (a point beyond the
 * scale becomes the curve's value at its end): the result is a valid table for the document too,
 * so editing a placed preset writes points the reader accepts.
 */
export function placeHu(points: readonly HuPoint[], values: HuValues): LutPoint[] {
  const at = [...points]
    .map(({ hu, ...c }) => ({ x: huToAxis(hu, values), ...c }))
    .sort((p, q) => p.x - q.x);
  const valueAt = (x: number): LutPoint => {
    const k = at.findIndex((p) => p.x >= x);
    if (k <= 0) return { ...at[k === 0 ? 0 : at.length - 1]!, x };
    const p = at[k - 1]!,
      n = at[k]!;
    const f = (x - p.x) / (n.x - p.x);
    const mix = (u: number, v: number) => u + (v - u) * f;
    return { x, r: mix(p.r, n.r), g: mix(p.g, n.g), b: mix(p.b, n.b), a: mix(p.a, n.a) };
  };
  const inside = at.filter((p) => p.x > 0 && p.x < 1);
  return [valueAt(0), ...inside, valueAt(1)];
}
