/**
 * The shared scene as a Yjs document: typed writers (each one transaction with the caller's
 * origin) and a validating reader. Remote values are untrusted: the reader checks every field
 * (type, finiteness, physical range, known keys, size caps), falls back to the default for what
 * fails, and reports what it quarantined — the renderer never sees an invalid value. Every
 * field's type, range and default is in schema/fields.ts; reader and writers are loops over it.
 *
 * Layout (one top-level Y.Map per concern, flat fields so concurrent edits of different fields
 * merge field by field):
 *   playback  { playing, bpm, phaseAtAnchor, anchorTime, mode }
 *   occluder  { visible, pose: [px, py, pz, qx, qy, qz, qw], scale, waistMm, cableAttached, opacity,
 *               frame: 'world' | 'septum' (what the pose is relative to) }
 *             (the pose is one value: a drag commits one item, not seven — the document grows
 *             by what is overwritten, and a pose is edited as a whole anyway)
 *   channels  { <id>.visible, <id>.blend, <id>.brightness, <id>.lut, <id>.points (JSON, edited table) }
 *   render    { shading, jitter, skipping, interpolation }   (the quality preset is session scope)
 *   clip      { planes: JSON of up to six [nx, ny, nz, d], crop: JSON {min, max} in [0, 1]³ }
 *   plan      { landmarks: JSON {<rim>: {phase, world}} — the points the rims are measured towards }
 *   comments  { <id>: { author, text, time, phase, anchor, camera, parent } }   (a map: ids never collide)
 */
import * as Y from 'yjs';
import { CHANNEL_IDS, isChannelId, type ChannelId } from '../schema/channels.ts';
import type { V3 } from '../math/vec3.ts';
import {
  channelFields,
  CLIP_FIELDS,
  defaultsOf,
  isValid,
  OCCLUDER_FIELDS,
  PLAN_FIELDS,
  PLAYBACK_FIELDS,
  RENDER_FIELDS,
  type Field,
  type FieldValues,
  type ValueField,
} from '../schema/fields.ts';
import { poseProblem, POSE_ROTATION_BOUND, type Quat } from '../schema/valueChecks.ts';
import { assertScene as assert, checkPatch } from './patch.ts';

import { readComments, type Comment } from './commentsDoc.ts';

export {
  addComment,
  deleteComment,
  readComment,
  restoreComment,
  type Comment,
  type NewComment,
} from './commentsDoc.ts';
export {
  isCamera,
  isLutPoints,
  MAX_COMMENT_CHARS,
  MAX_COMMENTS,
  MAX_LUT_POINTS,
  MAX_NAME_CHARS,
  type CameraPose,
} from '../schema/fields.ts';

/**
 * The scene as the reader gives it. Each map's part is its field table's values (FieldValues),
 * so a field's type is written once, in schema/fields.ts; the clip map's two values sit at the
 * top level as `clipPlanes` and `crop`, typed from its table. Not derived: the occluder's
 * `position` and `rotation`, the two halves of its stored 7-number `pose` (a mapped type over
 * the table cannot split one key into two named tuples without restating them).
 */
export interface SceneState {
  playback: FieldValues<typeof PLAYBACK_FIELDS>;
  occluder: Omit<FieldValues<typeof OCCLUDER_FIELDS>, 'pose'> & { position: V3; rotation: Quat };
  channels: Record<ChannelId, FieldValues<ReturnType<typeof channelFields>>>;
  render: FieldValues<typeof RENDER_FIELDS>;
  clipPlanes: FieldValues<typeof CLIP_FIELDS>['planes'];
  crop: FieldValues<typeof CLIP_FIELDS>['crop'];
  plan: FieldValues<typeof PLAN_FIELDS>;
  comments: Record<string, Comment>;
}

/** The scene every field's default makes (the study's heart rate and the home pose come later). */
export function defaultScene(): SceneState {
  const { pose, ...occluder } = defaultsOf(OCCLUDER_FIELDS);
  const clip = defaultsOf(CLIP_FIELDS);
  return {
    playback: defaultsOf(PLAYBACK_FIELDS),
    occluder: {
      ...occluder,
      position: pose.slice(0, 3) as [number, number, number],
      rotation: pose.slice(3) as [number, number, number, number],
    },
    channels: Object.fromEntries(
      CHANNEL_IDS.map((id) => [id, defaultsOf(channelFields(id))]),
    ) as SceneState['channels'],
    render: defaultsOf(RENDER_FIELDS),
    clipPlanes: clip.planes,
    crop: clip.crop,
    plan: defaultsOf(PLAN_FIELDS),
    comments: {},
  };
}

export interface ReadResult {
  state: SceneState;
  /** Paths of values that failed validation and were replaced by defaults. */
  quarantined: string[];
}

function safeJson(s: string): unknown {
  try {
    return JSON.parse(s);
  } catch {
    return undefined;
  }
}

/** A stored value as the field holds it: JSON fields are parsed (within their size cap). */
function decode(f: Field, raw: unknown): unknown {
  const json = (f as ValueField<unknown>).json;
  if (!json || raw === null) return raw;
  return typeof raw === 'string' && raw.length <= json ? safeJson(raw) : undefined;
}
/** A value as the document stores it. */
function encode(f: Field, v: unknown): unknown {
  return (f as ValueField<unknown>).json && v !== null ? JSON.stringify(v) : v;
}

/**
 * Write a key only when its value changes: a panel that passes a whole record (all seven device
 * fields for one moved slider) writes just the field that moved, so two users' offline edits of
 * different fields both survive the merge (the CRDT merges per key), and an edit that changes
 * nothing makes no update and no undo step.
 */
function setIfChanged(m: Y.Map<unknown>, key: string, value: unknown): void {
  if (m.has(key) && JSON.stringify(m.get(key)) === JSON.stringify(value)) return;
  m.set(key, value);
}

/**
 * Read a table's fields from one Y.Map (keys `prefix + field`): a missing key keeps `base`'s
 * value, an invalid one keeps it too and is reported under `path + field`.
 */
function readFields<T extends Record<string, Field>>(
  map: Y.Map<unknown>,
  table: T,
  base: Record<keyof T, unknown>,
  path: string,
  quarantined: string[],
  prefix = '',
  last: Record<keyof T, unknown> = base,
): Record<keyof T, unknown> {
  const out = { ...base };
  for (const [k, f] of Object.entries(table) as [keyof T & string, Field][]) {
    const key = prefix + k;
    if (!map.has(key)) continue;
    const raw = map.get(key);
    // A JSON field cleared to null means its default (an edited table back to its preset).
    const v = raw === null && (f as ValueField<unknown>).json ? f.default : decode(f, raw);
    // Fresh already: primitives, freshly parsed JSON, or the pose (sliced by the caller).
    if (isValid(f, v)) out[k] = v;
    else {
      out[k] = last[k];
      quarantined.push(path + k);
    }
  }
  return out;
}

/**
 * The validated scene. Never throws; whatever is invalid is reported and replaced. Fields the
 * document does not hold (yet, or again after an undo removed them) come from `base` (the
 * defaults, the study's heart rate, the device's home pose); an invalid value keeps `last`'s
 * (what was shown before it arrived).
 */
export function readScene(
  doc: Y.Doc,
  base: SceneState = defaultScene(),
  last: SceneState = base,
): ReadResult {
  const q: string[] = [];
  const playback = readFields(
    doc.getMap('playback'),
    PLAYBACK_FIELDS,
    base.playback,
    'playback.',
    q,
    '',
    last.playback,
  ) as SceneState['playback'];
  const poseOf = (o: SceneState['occluder']) => ({ ...o, pose: [...o.position, ...o.rotation] });
  const { pose, ...oc } = readFields(
    doc.getMap('occluder'),
    OCCLUDER_FIELDS,
    poseOf(base.occluder),
    'occluder.',
    q,
    '',
    poseOf(last.occluder),
  ) as Omit<SceneState['occluder'], 'position' | 'rotation'> & { pose: number[] };
  const occluder = {
    ...oc,
    position: pose.slice(0, 3) as [number, number, number],
    rotation: pose.slice(3) as [number, number, number, number],
  };
  const cm = doc.getMap('channels');
  const channels = Object.fromEntries(
    CHANNEL_IDS.map((id) => [
      id,
      // The study's own table (base: an MR table from a mask-less study's histogram) holds
      // until the document picks a preset or edits the table; absent means the preset then.
      readFields(
        cm,
        channelFields(id),
        {
          ...base.channels[id],
          points: cm.has(`${id}.lut`) || cm.has(`${id}.points`) ? null : base.channels[id].points,
        },
        `channels.${id}.`,
        q,
        `${id}.`,
        last.channels[id],
      ),
    ]),
  ) as SceneState['channels'];
  const render = readFields(
    doc.getMap('render'),
    RENDER_FIELDS,
    base.render,
    'render.',
    q,
    '',
    last.render,
  ) as SceneState['render'];
  const clip = readFields(
    doc.getMap('clip'),
    CLIP_FIELDS,
    // Clip planes are not inherited from base either: absent means none.
    { planes: [], crop: base.crop },
    'clip.',
    q,
    '',
    { planes: last.clipPlanes, crop: last.crop },
  ) as { planes: SceneState['clipPlanes']; crop: SceneState['crop'] };
  const plan = readFields(
    doc.getMap('plan'),
    PLAN_FIELDS,
    base.plan,
    'plan.',
    q,
    '',
    last.plan,
  ) as SceneState['plan'];
  return {
    state: {
      playback,
      occluder,
      channels,
      render,
      clipPlanes: clip.planes,
      crop: clip.crop,
      plan,
      comments: readComments(doc, q),
    },
    quarantined: q,
  };
}

// ---- writers: validated local input, one transaction each, tagged with the writer's origin ----
/** Write a checked patch into one map (keys `prefix + field`). */
function writeFields(
  doc: Y.Doc,
  name: string,
  table: Record<string, Field>,
  patch: object,
  origin: unknown,
  prefix = '',
): void {
  checkPatch(table, patch, `${name}.${prefix}`);
  doc.transact(() => {
    const m = doc.getMap(name);
    for (const [k, v] of Object.entries(patch)) setIfChanged(m, prefix + k, encode(table[k]!, v));
  }, origin);
}

export function setPlayback(
  doc: Y.Doc,
  patch: Partial<SceneState['playback']>,
  origin: unknown,
): void {
  writeFields(doc, 'playback', PLAYBACK_FIELDS, patch, origin);
}

export function setOccluder(
  doc: Y.Doc,
  patch: Partial<SceneState['occluder']>,
  origin: unknown,
): void {
  const { position, rotation, ...rest } = patch;
  const { pose: _pose, ...fields } = OCCLUDER_FIELDS;
  checkPatch(fields, rest, 'occluder.');
  // A partial pose keeps the other half as the document has it (read, so already valid).
  const now = !position === !rotation ? null : readScene(doc).state.occluder;
  if (position || rotation) {
    const bad = poseProblem(
      position ?? now!.position,
      rotation ?? now!.rotation,
      POSE_ROTATION_BOUND.written,
    );
    assert(bad === null, `occluder.${bad}`);
  }
  doc.transact(() => {
    const m = doc.getMap('occluder');
    if (position || rotation) {
      const r = rotation ?? now!.rotation;
      const l = Math.hypot(...r);
      // Already unit length (as read back): kept bit for bit, so an unchanged pose stays unwritten.
      const unit = Math.abs(l - 1) < 1e-12 ? r : r.map((x) => x / l);
      setIfChanged(m, 'pose', [...(position ?? now!.position), ...unit]);
    }
    for (const [k, v] of Object.entries(rest)) setIfChanged(m, k, v);
  }, origin);
}

export function setChannel(
  doc: Y.Doc,
  id: ChannelId,
  patch: Partial<SceneState['channels'][ChannelId]>,
  origin: unknown,
): void {
  assert(isChannelId(id), 'channel id');
  writeFields(doc, 'channels', channelFields(id), patch, origin, `${id}.`);
}

export function setRender(doc: Y.Doc, patch: Partial<SceneState['render']>, origin: unknown): void {
  writeFields(doc, 'render', RENDER_FIELDS, patch, origin);
}

export function setClipPlanes(doc: Y.Doc, planes: SceneState['clipPlanes'], origin: unknown): void {
  writeFields(doc, 'clip', CLIP_FIELDS, { planes }, origin);
}

export function setCrop(doc: Y.Doc, crop: SceneState['crop'], origin: unknown): void {
  writeFields(doc, 'clip', CLIP_FIELDS, { crop }, origin);
}

export function setPlan(doc: Y.Doc, patch: Partial<SceneState['plan']>, origin: unknown): void {
  writeFields(doc, 'plan', PLAN_FIELDS, patch, origin);
}
