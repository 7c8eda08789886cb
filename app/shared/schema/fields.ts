/**
 * One schema for the scene: a table per document map naming each field's type, range, default
 * and scope. The reader (validation and quarantine of remote values), the writers, the defaults
 * (the scene's and the render config's) and the UI controls' min/max/step all derive from these
 * tables, so a range is written once (tldraw's record types and validators are the model).
 * tests/unit/fields.test.ts walks every table: the reader rejects just outside each range, the
 * writer refuses it, and (tests/e2e/ui.test.ts) each control's bounds equal it.
 *
 * Pure, and part of the schema layer (app/shared/schema/): it imports only the schema's other
 * tables (channels, lookup-table presets, rims, value checks) and math/, so every other folder
 * of app/shared derives from it without a cycle.
 */
import type { V3 } from '../math/vec3.ts';
import { CHANNELS, type ChannelId } from './channels.ts';
import { DEFAULT_LUTS, lutFieldNames, type LutPoint } from './lutPresets.ts';
import type { RimLandmarks } from './rims.ts';
import {
  isClipPlanes,
  isLandmarks,
  isLutPoints,
  isPose,
  isV3,
  MAX_CLIP_PLANES,
  MAX_COORD_TEXT,
  MAX_LUT_POINTS,
  MAX_PHASE_INDEX,
  type ClipPlane,
  type CropBox,
} from './valueChecks.ts';

/** Who owns a field (DESIGN.md "State: one owner per scope"). */
export type Scope = 'document' | 'presence' | 'session';

interface Base<T> {
  readonly scope: Scope;
  readonly default: T;
}
export interface BoolField extends Base<boolean> {
  readonly kind: 'bool';
}
export interface NumberField extends Base<number> {
  readonly kind: 'number';
  readonly min: number;
  readonly max: number;
  /** The control's step (a slider's or a number field's). */
  readonly step: number;
}
export interface EnumField<T extends string = string> extends Base<T> {
  readonly kind: 'enum';
  readonly values: readonly T[];
}
/** A structured value (stored as JSON where `json` is set), with its own check. */
export interface ValueField<T> extends Base<T> {
  readonly kind: 'value';
  readonly check: (v: unknown) => v is T;
  /** Stored as a JSON string of at most `json` characters (a list edits as one value). */
  readonly json?: number;
  /** What the check demands, for messages. */
  readonly what: string;
}
export type Field = BoolField | NumberField | EnumField | ValueField<unknown>;
export type FieldValue<F> = F extends Base<infer T> ? T : never;
/** A table's values as a record: what `defaultsOf` returns, and the state types derive from it. */
export type FieldValues<T> = { -readonly [K in keyof T]: FieldValue<T[K]> };

const bool = (d: boolean, scope: Scope = 'document'): BoolField => ({
  kind: 'bool',
  default: d,
  scope,
});
const number = (
  min: number,
  max: number,
  step: number,
  d: number,
  scope: Scope = 'document',
): NumberField => ({ kind: 'number', min, max, step, default: d, scope });
const oneOf = <T extends string>(values: readonly T[], d: T): EnumField<T> => ({
  kind: 'enum',
  values,
  default: d,
  scope: 'document',
});

/** Does v satisfy the field? The one check behind the reader, the writers and the config. */
export function isValid<F extends Field>(f: F, v: unknown): v is FieldValue<F> {
  switch (f.kind) {
    case 'bool':
      return typeof v === 'boolean';
    case 'number':
      return typeof v === 'number' && Number.isFinite(v) && v >= f.min && v <= f.max;
    case 'enum':
      return typeof v === 'string' && (f.values as readonly string[]).includes(v);
    case 'value':
      return f.check(v);
  }
}

/** What a field accepts, in words (writers' errors, the panel's refusals). */
export function describeField(f: Field): string {
  switch (f.kind) {
    case 'bool':
      return 'true or false';
    case 'number':
      return `a number in [${f.min}, ${f.max}]`;
    case 'enum':
      return `one of ${f.values.join(', ')}`;
    case 'value':
      return f.what;
  }
}

// ---- shared value checks (./valueChecks.ts), and the crop box's, which is a field ----
export {
  isLutPoints,
  isV3,
  MAX_CLIP_PLANES,
  MAX_LUT_POINTS,
  type ClipPlane,
  type CropBox,
  type Quat,
} from './valueChecks.ts';

/** One component of the crop box, in MR texture coordinates (also the crop sliders' bounds). */
export const CROP_COMPONENT = number(0, 1, 0.01, 0);
export const isCrop = (v: unknown): v is CropBox => {
  const c = v as CropBox;
  const lo = CROP_COMPONENT.min,
    hi = CROP_COMPONENT.max;
  return (
    !!c &&
    typeof c === 'object' &&
    Object.keys(c).length === 2 &&
    isV3(c.min, lo, hi) &&
    isV3(c.max, lo, hi) &&
    c.min.every((x, i) => x <= c.max[i]!)
  );
};
// ---- the tables, one per document map ----

/** Heart rate, bpm: the playback rate, and the range a study's or an import's rate must be in. */
export const HEART_RATE_BPM = number(20, 250, 1, 70);
/** MR phase position (a phase index plus a fraction; far above any study's phase count). */
export const PHASE_POSITION = number(0, 256, 1, 0);
/** One MR phase by its index: a placed landmark's phase, the importer's end-diastolic phase. */
export const PHASE_INDEX = number(0, MAX_PHASE_INDEX, 1, 0);
/** Epoch milliseconds, either clock. */
const EPOCH_MS = number(-1e15, 1e15, 1, 0);

/** Map `playback`: the heart as a clock (DESIGN.md), never a stream of writes. */
export const PLAYBACK_FIELDS = {
  playing: bool(false),
  bpm: HEART_RATE_BPM,
  phaseAtAnchor: PHASE_POSITION,
  anchorTime: EPOCH_MS,
  mode: oneOf(['cyclic', 'pingpong'] as const, 'cyclic'),
} as const;

/** Map `occluder`. The pose is one stored value; position and rotation are its two halves. */
export const OCCLUDER_FIELDS = {
  visible: bool(false),
  pose: {
    kind: 'value',
    check: isPose,
    default: [0, 0, 0, 0, 0, 0, 1],
    scope: 'document',
    what: `[px, py, pz] in ±${MAX_COORD_TEXT} mm and a non-zero unit quaternion`,
  } as ValueField<number[]>,
  /** The seed's size factor φ. */
  scale: number(0, 1.5, 0.01, 1),
  /** The device catalogue's waist range (occluder/catalogue.ts's MIN_WAIST_MM, MAX_WAIST_MM). */
  waistMm: number(4, 38, 0.5, 20),
  cableAttached: bool(true),
  /** Surface opacity, 1 − the seed's TransSurf: below 1 the volume behind shows through. */
  opacity: number(0, 1, 0.05, 1),
  /**
   * What the pose is relative to: 'world' (pinned in space) or 'septum' (an offset from the
   * septum's frame at the defect, phase by phase: the device follows the beating septum).
   */
  frame: oneOf(['world', 'septum'] as const, 'world'),
} as const;

/** Map `plan`: what the closure plan is measured from beyond the study (the rims' landmarks). */
export const PLAN_FIELDS = {
  landmarks: {
    kind: 'value',
    check: isLandmarks,
    default: {},
    scope: 'document',
    json: 1000,
    what: 'landmarks {<rim>: {phase, world: [x, y, z]}} for the rims aorta, svc, ivc, avValves, posterior',
  } as ValueField<RimLandmarks>,
} as const;

/** Map `channels`, keys `<id>.<field>`: the same fields for every channel, defaults by channel. */
export function channelFields(id: ChannelId) {
  return CHANNEL_TABLES[id];
}
function channelTable(id: ChannelId) {
  const c = CHANNELS.find((x) => x.id === id)!;
  return {
    visible: bool(c.grid === 'mr'),
    /** Opacity weight in the fusion. */
    blend: number(0, 1, 0.05, c.kind === 'mask' ? 0.8 : c.grid === 'us' ? 0.6 : 1),
    /** Colour gain. */
    brightness: number(0, 4, 0.05, 1),
    lut: oneOf(lutFieldNames(id), DEFAULT_LUTS[id]),
    /** An edited table's control points; null: the preset named by lut. */
    points: {
      kind: 'value',
      check: (v: unknown): v is LutPoint[] | null => v === null || isLutPoints(v),
      default: null,
      scope: 'document',
      json: 8000,
      what: `null or 1–${MAX_LUT_POINTS} control points {x, r, g, b, a} in [0, 1]`,
    } as ValueField<LutPoint[] | null>,
  } as const;
}

const CHANNEL_TABLES = Object.fromEntries(CHANNELS.map((c) => [c.id, channelTable(c.id)])) as {
  [K in ChannelId]: ReturnType<typeof channelTable>;
};

/** Map `render`: switches every peer sees alike (the quality preset is session scope). */
export const RENDER_FIELDS = {
  shading: bool(true),
  // On: a fixed ray start draws the sampling shells as wood-grain rings (tests/e2e/render.test.ts).
  jitter: bool(true),
  skipping: bool(true),
  interpolation: bool(false),
} as const;

/** Map `clip`: the planes and the crop box, each one JSON value. */
export const CLIP_FIELDS = {
  planes: {
    kind: 'value',
    check: isClipPlanes,
    default: [],
    scope: 'document',
    json: 2000,
    what: `at most ${MAX_CLIP_PLANES} planes [nx, ny, nz, d] with a non-zero normal`,
  } as ValueField<ClipPlane[]>,
  crop: {
    kind: 'value',
    check: isCrop,
    default: { min: [0, 0, 0], max: [1, 1, 1] },
    scope: 'document',
    json: 8000,
    what: 'a crop box {min, max} within [0, 1]³ with min ≤ max',
  } as ValueField<CropBox>,
} as const;

/** Every document map's table by map name (the field test walks this). */
export const DOCUMENT_MAPS = {
  playback: PLAYBACK_FIELDS,
  occluder: OCCLUDER_FIELDS,
  render: RENDER_FIELDS,
  clip: CLIP_FIELDS,
  plan: PLAN_FIELDS,
} as const;

/** Session-scope fields with a control: never synced, never persisted in the document. */
export const SESSION_FIELDS = {
  /** The clip offset slider: the last plane's distance from the orbit target, mm. */
  clipOffsetMm: number(-150, 150, 0.5, 0, 'session'),
} as const;

// ---- comments: a map of records, one table for each record's fields ----
export const MAX_COMMENT_CHARS = 4000;
export const MAX_COMMENTS = 10_000;
export const MAX_NAME_CHARS = 80;
export const ID_RE = /^[A-Za-z0-9_-]{1,64}$/;

export interface CameraPose {
  position: V3;
  target: V3;
  up: V3;
  fov: number;
}
const CAMERA_FOV = number(0.1, 179, 1, 30, 'presence');
export const isCamera = (v: unknown): v is CameraPose => {
  const c = v as CameraPose;
  return (
    !!c &&
    typeof c === 'object' &&
    Object.keys(c).every((k) => ['position', 'target', 'up', 'fov'].includes(k)) &&
    isV3(c.position) &&
    isV3(c.target) &&
    isV3(c.up, -1e3, 1e3) &&
    Math.hypot(...c.up) > 1e-6 &&
    Math.hypot(
      c.position[0] - c.target[0],
      c.position[1] - c.target[1],
      c.position[2] - c.target[2],
    ) > 1e-6 &&
    isValid(CAMERA_FOV, c.fov)
  );
};
const text = (max: number, what: string): ValueField<string> => ({
  kind: 'value',
  check: (v: unknown): v is string => typeof v === 'string' && v.length >= 1 && v.length <= max,
  default: '',
  scope: 'document',
  what,
});
const nullable = <T>(check: (v: unknown) => v is T, what: string): ValueField<T | null> => ({
  kind: 'value',
  check: (v: unknown): v is T | null => v === null || check(v),
  default: null,
  scope: 'document',
  what,
});

/** Each comment's fields (map `comments`, one Y.Map per comment under a random id). */
export const COMMENT_FIELDS = {
  author: text(MAX_NAME_CHARS, `author (1–${MAX_NAME_CHARS} characters)`),
  text: text(MAX_COMMENT_CHARS, `comment text (1–${MAX_COMMENT_CHARS} characters)`),
  /** ms since the epoch (author's clock). */
  time: number(0, 1e15, 1, 0),
  /** MR phase position the comment refers to. */
  phase: PHASE_POSITION,
  /** 3D anchor on the anatomy, world mm. */
  anchor: nullable((v): v is V3 => isV3(v), `null or a world point in ±${MAX_COORD_TEXT} mm`),
  /** The view the author saw, restored when a reader opens the comment. */
  camera: nullable(isCamera, 'null or a camera pose'),
  /** Thread parent comment id. */
  parent: nullable(
    (v): v is string => typeof v === 'string' && ID_RE.test(v),
    'null or a comment id',
  ),
  /**
   * 'open'; 'resolved' on a reply marks its thread resolved (a later open reply reopens it);
   * 'deleted' is its author's signed tombstone (peers put back an unsigned removal, so a removal
   * is a signed state, not a missing key).
   */
  status: oneOf(['open', 'resolved', 'deleted'] as const, 'open'),
  /** When its author last edited it (ms since the epoch), or null. */
  edited: nullable(
    (v): v is number => typeof v === 'number' && Number.isFinite(v) && v >= 0 && v <= 1e15,
    'null or ms since the epoch',
  ),
  /** The author's identity key (Ed25519, raw, base64url), or null (unsigned: shown as such). */
  authorKey: nullable(
    (v): v is string => typeof v === 'string' && /^[A-Za-z0-9_-]{43}$/.test(v),
    'null or a public key',
  ),
  /** The author's signature over the comment (app/shared/trust/authorship.ts), or null. */
  sig: nullable(
    (v): v is string => typeof v === 'string' && /^[A-Za-z0-9_-]{86}$/.test(v),
    'null or a signature',
  ),
} as const;

/** A comment as the document holds it: one value per field of COMMENT_FIELDS. */
export type Comment = FieldValues<typeof COMMENT_FIELDS>;

/**
 * A display name with the characters that reorder text removed (bidi embeddings, overrides and
 * isolates, the marks), and other control characters: "Dr \u202Eelbl" must not read as another.
 */
export const cleanName = (s: string): string =>
  // eslint-disable-next-line no-control-regex
  s.replace(/[\u0000-\u001f\u007f-\u009f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]/g, '').trim();

/** A table's defaults as a record. */
export function defaultsOf<T extends Record<string, Field>>(table: T): FieldValues<T> {
  return Object.fromEntries(
    Object.entries(table).map(([k, f]) => [k, structuredClone(f.default)]),
  ) as FieldValues<T>;
}

/** A number's control bounds, as HTML input attributes. */
export const controlBounds = (f: NumberField) => ({
  min: String(f.min),
  max: String(f.max),
  step: String(f.step),
});

/**
 * The field a control or a message names by path: `playback.bpm`, `channels.mr.blend`,
 * `occluder.waistMm`, `clip.crop` (one component), `session.clipOffsetMm`,
 * `import.heartRateBpm`, `import.edPhase`. Null for an unknown path.
 */
export function fieldAt(path: string): Field | null {
  const [map, a, b] = path.split('.');
  const own = <T extends object>(t: T, k: string | undefined) =>
    k !== undefined && Object.hasOwn(t, k) ? (t[k as keyof T] as Field) : null;
  if (map === 'channels') {
    const c = CHANNELS.find((x) => x.id === a);
    return c ? own(channelFields(c.id), b) : null;
  }
  if (b !== undefined) return null;
  if (path === 'clip.crop') return CROP_COMPONENT;
  if (path === 'import.heartRateBpm') return HEART_RATE_BPM;
  if (path === 'import.edPhase') return PHASE_INDEX;
  if (map === 'session') return own(SESSION_FIELDS, a);
  if (map === 'comment') return own(COMMENT_FIELDS, a);
  return map && Object.hasOwn(DOCUMENT_MAPS, map)
    ? own(DOCUMENT_MAPS[map as keyof typeof DOCUMENT_MAPS], a)
    : null;
}
