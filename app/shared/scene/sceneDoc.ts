/**
 * The shared scene as a Yjs document: typed writers (each one transaction with the caller's
 * origin) and a validating reader. Remote values are untrusted: the reader checks every field
 * (type, finiteness, physical range, known keys, size caps), falls back to the default for what
 * fails, and reports what it quarantined — the renderer never sees an invalid value. Every
 * field's type, range and default is in ./fields.ts; reader and writers are loops over it.
 *
 * Layout (one top-level Y.Map per concern, flat fields so concurrent edits of different fields
 * merge field by field):
 *   playback  { playing, bpm, phaseAtAnchor, anchorTime, mode }
 *   occluder  { visible, pose: [px, py, pz, qx, qy, qz, qw], scale, waistMm, cableAttached, opacity }
 *             (the pose is one value: a drag commits one item, not seven — the document grows
 *             by what is overwritten, and a pose is edited as a whole anyway)
 *   channels  { <id>.visible, <id>.blend, <id>.brightness, <id>.lut, <id>.points (JSON, edited table) }
 *   render    { shading, jitter, skipping, interpolation }   (the quality preset is session scope)
 *   clip      { planes: JSON of up to six [nx, ny, nz, d], crop: JSON {min, max} in [0, 1]³ }
 *   comments  { <id>: { author, text, time, phase, anchor, camera, parent } }   (a map: ids never collide)
 */
import * as Y from 'yjs';
import { CHANNEL_IDS, isChannelId, type ChannelId } from '../study/channels.ts';
import type { PlaybackMode } from '../render/playback.ts';
import type { LutPoint } from '../render/lut.ts';
import {
  channelFields,
  CLIP_FIELDS,
  cleanName,
  COMMENT_FIELDS,
  defaultsOf,
  describeField,
  ID_RE,
  isValid,
  MAX_COMMENTS,
  OCCLUDER_FIELDS,
  PLAYBACK_FIELDS,
  RENDER_FIELDS,
  type CameraPose,
  type Field,
  type ValueField,
} from './fields.ts';

export {
  isCamera,
  isLutPoints,
  MAX_COMMENT_CHARS,
  MAX_COMMENTS,
  MAX_LUT_POINTS,
  MAX_NAME_CHARS,
  type CameraPose,
} from './fields.ts';

export interface SceneState {
  playback: {
    playing: boolean;
    bpm: number;
    phaseAtAnchor: number;
    anchorTime: number;
    mode: PlaybackMode;
  };
  occluder: {
    visible: boolean;
    position: [number, number, number];
    rotation: [number, number, number, number];
    scale: number;
    waistMm: number;
    cableAttached: boolean;
    opacity: number;
  };
  channels: Record<
    ChannelId,
    {
      visible: boolean;
      blend: number;
      brightness: number;
      lut: string;
      /** An edited table's control points; null: the preset named by lut. */
      points: LutPoint[] | null;
    }
  >;
  render: {
    shading: boolean;
    jitter: boolean;
    skipping: boolean;
    interpolation: boolean;
  };
  clipPlanes: [number, number, number, number][];
  crop: { min: [number, number, number]; max: [number, number, number] };
  comments: Record<string, Comment>;
}

export interface Comment {
  author: string;
  text: string;
  /** ms since the epoch (author's clock). */
  time: number;
  /** MR phase position the comment refers to. */
  phase: number;
  /** 3D anchor on the anatomy, world mm, or null. */
  anchor: [number, number, number] | null;
  /** The view the author saw, restored when a reader opens the comment; or null. */
  camera: CameraPose | null;
  /** Thread parent comment id, or null. */
  parent: string | null;
  /** 'open'; 'resolved' (a reply resolving its thread); 'deleted' (its author's tombstone). */
  status: 'open' | 'resolved' | 'deleted';
  /** When its author last edited it (ms since the epoch), or null. */
  edited: number | null;
  /** The author's identity key and signature (see trust/authorship.ts), or null: unsigned. */
  authorKey: string | null;
  sig: string | null;
}
/** A comment as a writer gives it: unsigned when the key and signature are left out. */
export type NewComment = Omit<Comment, 'authorKey' | 'sig' | 'status' | 'edited'> &
  Partial<Pick<Comment, 'authorKey' | 'sig' | 'status' | 'edited'>>;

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
      // An edited table is not inherited from base: absent means the preset.
      readFields(
        cm,
        channelFields(id),
        { ...base.channels[id], points: null },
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
  return {
    state: {
      playback,
      occluder,
      channels,
      render,
      clipPlanes: clip.planes,
      crop: clip.crop,
      comments: readComments(doc, q),
    },
    quarantined: q,
  };
}

function readComments(doc: Y.Doc, q: string[]): Record<string, Comment> {
  const comments: Record<string, Comment> = {};
  // Sorted ids: map iteration order is local, the state must not depend on it. Every valid
  // comment is read: the cap is the writer's (new comments are refused past it), so comments
  // written first are never pushed out by others whose ids sort before them.
  for (const id of [...doc.getMap<unknown>('comments').keys()].sort()) {
    const c = readComment(doc, id);
    if (c) comments[id] = c;
    else q.push(`comments.${id.slice(0, 40)}`);
  }
  return comments;
}

/** One comment, validated; null when it is absent or invalid (what the store materializes). */
export function readComment(doc: Y.Doc, id: string): Comment | null {
  const v = doc.getMap<unknown>('comments').get(id);
  const c = v instanceof Y.Map ? (v.toJSON() as Record<string, unknown>) : undefined;
  // Comments written before views, signatures, edits or status were stored lack them.
  if (c)
    for (const k of ['camera', 'authorKey', 'sig', 'edited']) if (c[k] === undefined) c[k] = null;
  if (c && c.status === undefined) c.status = 'open';
  const ok =
    !!c &&
    ID_RE.test(id) &&
    Object.entries(COMMENT_FIELDS).every(([k, f]) => isValid(f as Field, c[k]));
  if (!ok) return null;
  return Object.fromEntries(
    Object.keys(COMMENT_FIELDS).map((k) => [k, c[k]]),
  ) as unknown as Comment;
}

// ---- writers: validated local input, one transaction each, tagged with the writer's origin ----
function assert(ok: boolean, what: string): void {
  if (!ok) throw new RangeError(`invalid scene value: ${what}`);
}

/** Check a patch against a table (unknown keys and invalid values throw, nothing is written). */
function checkPatch(table: Record<string, Field>, patch: object, path: string): void {
  for (const [k, v] of Object.entries(patch)) {
    const f = Object.hasOwn(table, k) ? table[k] : undefined;
    assert(
      !!f && isValid(f, v),
      `${path}${k}${f ? ` must be ${describeField(f)}` : ' is unknown'}`,
    );
  }
}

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
  if (position)
    assert(
      position.length === 3 && position.every((x) => Number.isFinite(x) && Math.abs(x) <= 1e5),
      'occluder.position',
    );
  if (rotation)
    assert(
      rotation.length === 4 &&
        rotation.every((x) => Number.isFinite(x) && Math.abs(x) <= 1e3) &&
        Math.hypot(...rotation) > 1e-6,
      'occluder.rotation',
    );
  doc.transact(() => {
    const m = doc.getMap('occluder');
    if (position || rotation) {
      // A partial pose keeps the other half as the document has it.
      const now = position && rotation ? null : readScene(doc).state.occluder;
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

/** Add a comment under a fresh random id (ids from different peers never collide). */
export function addComment(
  doc: Y.Doc,
  given: NewComment,
  origin: unknown,
  id = randomId(),
): string {
  const author = typeof given.author === 'string' ? cleanName(given.author) : given.author;
  const c: Comment = {
    authorKey: null,
    sig: null,
    status: 'open',
    edited: null,
    ...given,
    author,
  };
  checkPatch(COMMENT_FIELDS, c, 'comment.');
  for (const k of Object.keys(COMMENT_FIELDS)) assert(k in c, `comment.${k} is missing`);
  assert(
    doc.getMap('comments').size < MAX_COMMENTS,
    `this session holds ${MAX_COMMENTS} comments, the most it keeps: nothing was added (export and start a new session)`,
  );
  doc.transact(() => {
    const m = new Y.Map<unknown>();
    for (const [k, v] of Object.entries(c)) m.set(k, v);
    doc.getMap('comments').set(id, m);
  }, origin);
  return id;
}

/** Put a comment back exactly as it was signed (its author's version, after a forged change). */
export function restoreComment(doc: Y.Doc, id: string, c: Comment, origin: unknown): void {
  doc.transact(() => {
    const m = new Y.Map<unknown>();
    for (const [k, v] of Object.entries(c)) m.set(k, v);
    doc.getMap('comments').set(id, m);
  }, origin);
}

export function deleteComment(doc: Y.Doc, id: string, origin: unknown): void {
  doc.transact(() => doc.getMap('comments').delete(id), origin);
}

function randomId(): string {
  const b = new Uint8Array(12);
  globalThis.crypto.getRandomValues(b);
  return Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
}
