/**
 * Discrete rendering options become #defines (a change recompiles; what is off costs nothing);
 * continuous ones become uniforms. volumeMaterialParams is pure and is the one place that
 * decides both, for the GPU material and the CPU reference alike.
 */
import {
  DEFAULT_SHAPE_PARAMS,
  DIMENSION_ORDER,
  occluderBoundRadius,
  occluderDimensions,
  type OccluderPose,
  type OccluderShape,
} from '../occluder/sdf.ts';
import { sizeForWaist } from '../occluder/catalogue.ts';
import {
  CHANNELS,
  CHANNELS_BY_ROW,
  channelMacro,
  FULL_MR_GRID,
  type ChannelId,
  type MrGridLayout,
} from '../schema/channels.ts';

import { variantDefines, type ShaderSwitch } from './shaderSwitches.ts';
import {
  channelFields,
  CLIP_FIELDS,
  defaultsOf,
  describeField,
  isValid,
  MAX_CLIP_PLANES,
  OCCLUDER_FIELDS,
  RENDER_FIELDS,
  type FieldValues,
} from '../schema/fields.ts';

export { CHANNEL_IDS, LUT_ROW, type ChannelId } from '../schema/channels.ts';
export { MAX_CLIP_PLANES } from '../schema/fields.ts';

/** A channel's part of the render config: its document fields' values (schema/fields.ts). */
export type ChannelSettings = Pick<
  FieldValues<ReturnType<typeof channelFields>>,
  'visible' | 'blend' | 'brightness'
>;
type RenderValues = FieldValues<typeof RENDER_FIELDS>;
type ClipValues = FieldValues<typeof CLIP_FIELDS>;

/**
 * The render config. What the document holds (the channels', the render map's switches, the
 * clip planes and the crop box) takes its types from the field tables; the rest — step, steps,
 * early stop, shading's gradient and Phong terms, the jitter seed, the device's tracing
 * settings — is session scope, in no table, so it is written here.
 */
export interface VolumeConfig extends Pick<RenderValues, 'shading' | 'jitter' | 'skipping'> {
  channels: Record<ChannelId, ChannelSettings>;
  /** The render map's `interpolation`. */
  temporalInterpolation: RenderValues['interpolation'];
  /** World-space planes [nx, ny, nz, d]; a point p is kept where n·p + d ≥ 0. */
  clipPlanes: ClipValues['planes'];
  /** Box crop in MR texture coordinates. */
  crop: ClipValues['crop'];
  stepMm: number;
  maxSteps: number;
  /** Early ray termination: a ray stops once its opacity reaches this (0.5–1). */
  earlyStopAlpha: number;
  /** Samples below this opacity are not shaded, so fetch no gradient (0–0.5). */
  shadeMinAlpha: number;
  /**
   * Shading's gradient: central differences (6 fetches), forward (3, half a voxel off), or the
   * phase's precomputed central differences at the voxel centres, half float, interpolated (1 fetch;
   * a GPU pass when the phase changes, so for still frames).
   */
  gradient: 'central' | 'forward' | 'texture';
  phong: { ambient: number; diffuse: number; specular: number; shininess: number };
  jitterSeed: number;
  /** Bench instrumentation: output counts of texture reads instead of colour. */
  countFetches?: boolean;
  occluder: OccluderConfig;
}

/**
 * The device as it is traced: `visible` and `opacity` are the document's (the occluder table's
 * values); the pose is the SDF's (the document's position and rotation with the size factor),
 * the shape the catalogue's size for the waist, the rest tracing settings in no table.
 */
export interface OccluderConfig extends Pick<
  FieldValues<typeof OCCLUDER_FIELDS>,
  'visible' | 'opacity'
> {
  pose: OccluderPose;
  shape: OccluderShape;
  /** Sphere-tracing cap per ray. */
  maxSteps: number;
  /** Hit threshold near the camera, mm (far away, half the pixel footprint takes over). */
  epsilonMm: number;
  color: [number, number, number];
  /** Surface brightness factor (the seed's brSur). */
  brightness: number;
}

/** Rotation matrix (row-major, local → world) of a unit quaternion [x, y, z, w]. */
export function quaternionToMatrix(q: readonly number[]): number[] {
  const [x, y, z, w] = q as [number, number, number, number];
  return [
    1 - 2 * (y * y + z * z),
    2 * (x * y - z * w),
    2 * (x * z + y * w),
    2 * (x * y + z * w),
    1 - 2 * (x * x + z * z),
    2 * (y * z - x * w),
    2 * (x * z - y * w),
    2 * (y * z + x * w),
    1 - 2 * (x * x + y * y),
  ];
}

export interface VolumeParams {
  defines: Record<string, string>;
  /** How the study packs its MR grid (the texel components the defines name). */
  mrLayout: MrGridLayout;
  uniforms: {
    uBlend: number[];
    uBrightness: number[];
    uStepMm: number;
    uMaxSteps: number;
    uEarlyStop: number;
    uShadeMinAlpha: number;
    uPhong: [number, number, number, number];
    uClipPlanes: [number, number, number, number][];
    uCropMin: [number, number, number];
    uCropMax: [number, number, number];
    uJitterSeed: number;
    occluder: {
      uOccInvRot: number[]; // row-major 3×3, world → local
      uOccPos: [number, number, number];
      uOccScale: number;
      uOccDims: number[];
      uOccCable: number;
      uOccBound: number;
      uOccMaxSteps: number;
      uOccEpsilon: number;
      uOccColor: [number, number, number];
      uOccBrightness: number;
      uOccOpacity: number;
    };
  };
}

/**
 * The config every default makes: the document-scope fields from the scene's field tables
 * (../schema/fields.ts), the session-scope tracing settings from here.
 */
export function defaultVolumeConfig(): VolumeConfig {
  const render = defaultsOf(RENDER_FIELDS);
  const occ = defaultsOf(OCCLUDER_FIELDS);
  return {
    channels: Object.fromEntries(
      CHANNELS.map(({ id }) => {
        const { visible, blend, brightness } = defaultsOf(channelFields(id));
        return [id, { visible, blend, brightness }];
      }),
    ) as Record<ChannelId, ChannelSettings>,
    shading: render.shading,
    temporalInterpolation: render.interpolation,
    jitter: render.jitter,
    skipping: render.skipping,
    clipPlanes: [],
    crop: { min: [0, 0, 0], max: [1, 1, 1] },
    stepMm: 0.75,
    maxSteps: 2048,
    earlyStopAlpha: 0.99,
    shadeMinAlpha: 1 / 255,
    gradient: 'central',
    phong: { ambient: 0.35, diffuse: 0.75, specular: 0.25, shininess: 24 },
    jitterSeed: 1,
    occluder: {
      visible: occ.visible,
      pose: {
        position: occ.pose.slice(0, 3) as [number, number, number],
        rotation: occ.pose.slice(3) as [number, number, number, number],
        scale: occ.scale,
      },
      shape: {
        size: sizeForWaist(occ.waistMm),
        ...DEFAULT_SHAPE_PARAMS,
        cableAttached: occ.cableAttached,
      },
      maxSteps: 96,
      epsilonMm: 0.02,
      color: [0.78, 0.8, 0.84],
      brightness: 1,
      opacity: occ.opacity,
    },
  };
}

function check(ok: boolean, what: string): void {
  if (!ok) throw new RangeError(`invalid render setting: ${what}`);
}
const finite = (v: number) => typeof v === 'number' && Number.isFinite(v);

export function volumeMaterialParams(
  c: VolumeConfig,
  opts: { hasUltrasound: boolean; mrLayout?: MrGridLayout },
): VolumeParams {
  const layout = opts.mrLayout ?? FULL_MR_GRID;
  const on: ShaderSwitch[] = [];
  for (const { id } of CHANNELS) {
    const s = c.channels[id];
    const f = channelFields(id);
    check(isValid(f.blend, s.blend), `${id}.blend must be ${describeField(f.blend)}`);
    check(
      isValid(f.brightness, s.brightness),
      `${id}.brightness must be ${describeField(f.brightness)}`,
    );
    const present = id === 'us' ? opts.hasUltrasound : layout.texel[id] !== undefined;
    if (s.visible && s.blend > 0 && present) on.push(channelMacro('CH', id) as ShaderSwitch);
  }
  check(finite(c.stepMm) && c.stepMm >= 0.01 && c.stepMm <= 50, 'stepMm must be in [0.01, 50] mm');
  check(
    Number.isInteger(c.maxSteps) && c.maxSteps >= 1 && c.maxSteps <= 16384,
    'maxSteps must be an integer in [1, 16384]',
  );
  check(
    finite(c.earlyStopAlpha) && c.earlyStopAlpha >= 0.5 && c.earlyStopAlpha <= 1,
    'earlyStopAlpha must be in [0.5, 1]',
  );
  check(
    finite(c.shadeMinAlpha) && c.shadeMinAlpha >= 0 && c.shadeMinAlpha <= 0.5,
    'shadeMinAlpha must be in [0, 0.5]',
  );
  check(
    c.gradient === 'central' || c.gradient === 'forward' || c.gradient === 'texture',
    "gradient must be 'central', 'forward' or 'texture'",
  );
  check(c.clipPlanes.length <= MAX_CLIP_PLANES, `at most ${MAX_CLIP_PLANES} clipping planes`);
  const planes = c.clipPlanes.map((p, i) => {
    check(p.length === 4 && p.every(finite), `clip plane ${i} must be 4 finite numbers`);
    const len = Math.hypot(p[0], p[1], p[2]);
    check(len > 1e-9, `clip plane ${i} needs a non-zero normal`);
    return [p[0] / len, p[1] / len, p[2] / len, p[3] / len] as [number, number, number, number];
  });
  const lo = c.crop.min.map((v) => Math.min(1, Math.max(0, v))) as [number, number, number];
  const hi = c.crop.max.map((v) => Math.min(1, Math.max(0, v))) as [number, number, number];
  check([...c.crop.min, ...c.crop.max].every(finite), 'crop box must be finite');
  const { ambient, diffuse, specular, shininess } = c.phong;
  check(
    [ambient, diffuse, specular].every((v) => finite(v) && v >= 0 && v <= 2) &&
      finite(shininess) &&
      shininess >= 1 &&
      shininess <= 256,
    'Phong factors out of range',
  );
  check(
    Number.isInteger(c.jitterSeed) && c.jitterSeed >= 0 && c.jitterSeed < 2 ** 32,
    'jitterSeed must be a 32-bit unsigned integer',
  );

  const o = c.occluder;
  check(o.pose.position.every(finite), 'occluder position must be finite');
  const qn = Math.hypot(...o.pose.rotation);
  check(
    o.pose.rotation.every(finite) && qn > 1e-9,
    'occluder rotation must be a non-zero finite quaternion',
  );
  check(
    isValid(OCCLUDER_FIELDS.scale, o.pose.scale),
    `occluder scale φ must be ${describeField(OCCLUDER_FIELDS.scale)}`,
  );
  check(
    Number.isInteger(o.maxSteps) && o.maxSteps >= 1 && o.maxSteps <= 1024,
    'occluder maxSteps must be an integer in [1, 1024]',
  );
  check(
    finite(o.epsilonMm) && o.epsilonMm >= 1e-4 && o.epsilonMm <= 5,
    'occluder epsilon must be in [1e-4, 5] mm',
  );
  check(
    finite(o.brightness) &&
      o.brightness >= 0 &&
      o.brightness <= 4 &&
      o.color.every((v) => finite(v) && v >= 0 && v <= 1),
    'occluder colour/brightness out of range',
  );
  check(
    isValid(OCCLUDER_FIELDS.opacity, o.opacity),
    `occluder opacity must be ${describeField(OCCLUDER_FIELDS.opacity)}`,
  );
  const dims = occluderDimensions(o.shape);
  const q = o.pose.rotation.map((v) => v / qn);
  const r = quaternionToMatrix(q);
  if (o.visible) on.push('USE_OCCLUDER');
  if (c.shading) on.push('USE_SHADING');
  if (c.temporalInterpolation) on.push('USE_TEMPORAL_INTERP');
  if (c.jitter) on.push('USE_JITTER');
  if (c.skipping) on.push('USE_SKIPPING');
  if (c.shading && c.gradient === 'forward') on.push('USE_FORWARD_GRADIENT');
  if (c.shading && c.gradient === 'texture') on.push('USE_GRADIENT_TEXTURE');
  if (c.countFetches) on.push('COUNT_FETCHES');
  const defines = variantDefines(on, planes.length, layout);

  return {
    defines,
    mrLayout: layout,
    uniforms: {
      uBlend: CHANNELS_BY_ROW.map((id) => c.channels[id].blend),
      uBrightness: CHANNELS_BY_ROW.map((id) => c.channels[id].brightness),
      uStepMm: c.stepMm,
      uMaxSteps: c.maxSteps,
      uEarlyStop: c.earlyStopAlpha,
      uShadeMinAlpha: c.shadeMinAlpha,
      uPhong: [ambient, diffuse, specular, shininess],
      uClipPlanes: planes,
      uCropMin: lo,
      uCropMax: hi,
      uJitterSeed: c.jitterSeed >>> 0,
      occluder: {
        uOccInvRot: [r[0]!, r[3]!, r[6]!, r[1]!, r[4]!, r[7]!, r[2]!, r[5]!, r[8]!], // transpose
        uOccPos: [...o.pose.position],
        uOccScale: o.pose.scale,
        uOccDims: DIMENSION_ORDER.map((k) => dims[k]),
        uOccCable: o.shape.cableAttached ? 1 : 0,
        uOccBound: occluderBoundRadius(o.shape) * Math.max(o.pose.scale, 1e-3),
        uOccMaxSteps: o.maxSteps,
        uOccEpsilon: o.epsilonMm,
        uOccColor: [...o.color],
        uOccBrightness: o.brightness,
        uOccOpacity: o.opacity,
      },
    },
  };
}

/**
 * Quality presets: the step as a fraction of the finest voxel spacing, the early-termination
 * opacity, the opacity below which a sample is not shaded, and the gradient.
 */
export interface QualityPresetDef {
  stepVoxels: number;
  earlyStopAlpha: number;
  shadeMinAlpha: number;
  gradient: VolumeConfig['gradient'];
}
export const QUALITY_PRESETS = {
  interactive: {
    stepVoxels: 1.5,
    earlyStopAlpha: 0.99,
    shadeMinAlpha: 1 / 255,
    gradient: 'central',
  },
  // Chosen from the render benchmark (docs/bench/render.md): the step within 1/255 mean error of
  // the reference preset, the largest that stays well inside it; the economies from its table —
  // the fastest row that costs at most 0.05/255 mean and 1/255 p99 (the precomputed gradient:
  // +0.02/255 mean, 18 % faster; early stops and forward differences cost more, a shading
  // threshold saves nothing here).
  standard: { stepVoxels: 0.75, earlyStopAlpha: 0.99, shadeMinAlpha: 1 / 255, gradient: 'texture' },
  reference: {
    stepVoxels: 0.125,
    earlyStopAlpha: 0.99,
    shadeMinAlpha: 1 / 255,
    gradient: 'central',
  },
} as const satisfies Record<string, QualityPresetDef>;
export type QualityPreset = keyof typeof QUALITY_PRESETS;
