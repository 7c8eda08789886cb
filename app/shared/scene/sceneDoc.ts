/**
 * The shared scene as a Yjs document: typed writers (each one transaction with the caller's
 * origin) and a validating reader. Remote values are untrusted: the reader checks every field
 * (type, finiteness, physical range, known keys, size caps), falls back to the default for what
 * fails, and reports what it quarantined — the renderer never sees an invalid value.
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
import { CHANNEL_IDS, MAX_CLIP_PLANES, type ChannelId } from '../render/volumeParams.ts';
import type { PlaybackMode } from '../render/playback.ts';
import { lutPresetNames, type LutPoint } from '../render/lut.ts';

export const MAX_COMMENT_CHARS = 4000;
export const MAX_COMMENTS = 5000;
export const MAX_NAME_CHARS = 80;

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
}

export interface CameraPose {
  position: [number, number, number];
  target: [number, number, number];
  up: [number, number, number];
  fov: number;
}

export const MAX_LUT_POINTS = 32;

export function defaultScene(): SceneState {
  const ch = (visible: boolean, blend: number, lut: string) => ({
    visible,
    blend,
    brightness: 1,
    lut,
    points: null,
  });
  return {
    playback: { playing: false, bpm: 70, phaseAtAnchor: 0, anchorTime: 0, mode: 'cyclic' },
    occluder: {
      visible: false,
      position: [0, 0, 0],
      rotation: [0, 0, 0, 1],
      scale: 1,
      waistMm: 20,
      cableAttached: true,
      opacity: 1,
    },
    channels: {
      mr: ch(true, 1, 'blood pool'),
      us: ch(false, 0.6, 'echoes'),
      laa: ch(true, 0.8, 'left atrium red'),
      myo: ch(true, 0.8, 'myocardium gold'),
      rav: ch(true, 0.8, 'right heart blue'),
    },
    render: {
      shading: true,
      jitter: false,
      skipping: true,
      interpolation: false,
    },
    clipPlanes: [],
    crop: { min: [0, 0, 0], max: [1, 1, 1] },
    comments: {},
  };
}

// ---- validation of untrusted values ----
type Check<T> = (v: unknown) => v is T;
const isBool: Check<boolean> = (v): v is boolean => typeof v === 'boolean';
const num =
  (lo: number, hi: number): Check<number> =>
  (v): v is number =>
    typeof v === 'number' && Number.isFinite(v) && v >= lo && v <= hi;
const str =
  (max: number, re?: RegExp): Check<string> =>
  (v): v is string =>
    typeof v === 'string' && v.length <= max && (!re || re.test(v));
const oneOf =
  <T extends string>(...xs: T[]): Check<T> =>
  (v): v is T =>
    typeof v === 'string' && (xs as string[]).includes(v);

/** A lookup-table preset name known for the channel. */
const isPreset =
  (id: ChannelId): Check<string> =>
  (v): v is string =>
    typeof v === 'string' && lutPresetNames(id).includes(v);

export interface ReadResult {
  state: SceneState;
  /** Paths of values that failed validation and were replaced by defaults. */
  quarantined: string[];
}

/**
 * The validated scene. Never throws; whatever is invalid is reported and replaced. Fields the
 * document does not hold yet come from `base` (the study's heart rate, the device's home pose).
 */
export function readScene(doc: Y.Doc, base: SceneState = defaultScene()): ReadResult {
  const d = base;
  const q: string[] = [];
  const field = <T>(
    map: Y.Map<unknown>,
    key: string,
    ok: Check<T>,
    fallback: T,
    path: string,
  ): T => {
    if (!map.has(key)) return fallback;
    const v = map.get(key);
    if (ok(v)) return v;
    q.push(path);
    return fallback;
  };
  const pb = doc.getMap('playback');
  const playback = {
    playing: field(pb, 'playing', isBool, d.playback.playing, 'playback.playing'),
    bpm: field(pb, 'bpm', num(20, 250), d.playback.bpm, 'playback.bpm'),
    phaseAtAnchor: field(
      pb,
      'phaseAtAnchor',
      num(0, 256),
      d.playback.phaseAtAnchor,
      'playback.phaseAtAnchor',
    ),
    anchorTime: field(
      pb,
      'anchorTime',
      num(-1e15, 1e15),
      d.playback.anchorTime,
      'playback.anchorTime',
    ),
    mode: field(
      pb,
      'mode',
      oneOf<PlaybackMode>('cyclic', 'pingpong'),
      d.playback.mode,
      'playback.mode',
    ),
  };
  const oc = doc.getMap('occluder');
  const coord = num(-1e5, 1e5),
    unit = num(-1, 1);
  const isPose = (v: unknown): v is number[] =>
    Array.isArray(v) &&
    v.length === 7 &&
    v.slice(0, 3).every(coord) &&
    v.slice(3).every(unit) &&
    Math.hypot(...(v.slice(3) as number[])) > 1e-6;
  const pose = field(
    oc,
    'pose',
    isPose,
    [...d.occluder.position, ...d.occluder.rotation],
    'occluder.pose',
  );
  const occluder = {
    visible: field(oc, 'visible', isBool, d.occluder.visible, 'occluder.visible'),
    position: pose.slice(0, 3) as [number, number, number],
    rotation: pose.slice(3) as [number, number, number, number],
    scale: field(oc, 'scale', num(0, 1.5), d.occluder.scale, 'occluder.scale'),
    waistMm: field(oc, 'waistMm', num(4, 38), d.occluder.waistMm, 'occluder.waistMm'),
    cableAttached: field(
      oc,
      'cableAttached',
      isBool,
      d.occluder.cableAttached,
      'occluder.cableAttached',
    ),
    opacity: field(oc, 'opacity', num(0, 1), d.occluder.opacity, 'occluder.opacity'),
  };
  const cm = doc.getMap('channels');
  const channels = Object.fromEntries(
    CHANNEL_IDS.map((id) => [
      id,
      {
        visible: field(
          cm,
          `${id}.visible`,
          isBool,
          d.channels[id].visible,
          `channels.${id}.visible`,
        ),
        blend: field(cm, `${id}.blend`, num(0, 1), d.channels[id].blend, `channels.${id}.blend`),
        brightness: field(
          cm,
          `${id}.brightness`,
          num(0, 4),
          d.channels[id].brightness,
          `channels.${id}.brightness`,
        ),
        lut: field(cm, `${id}.lut`, isPreset(id), d.channels[id].lut, `channels.${id}.lut`),
        points: jsonField(cm, `${id}.points`, isLutPoints, null, `channels.${id}.points`),
      },
    ]),
  ) as SceneState['channels'];
  const rm = doc.getMap('render');
  const render = {
    shading: field(rm, 'shading', isBool, d.render.shading, 'render.shading'),
    jitter: field(rm, 'jitter', isBool, d.render.jitter, 'render.jitter'),
    skipping: field(rm, 'skipping', isBool, d.render.skipping, 'render.skipping'),
    interpolation: field(
      rm,
      'interpolation',
      isBool,
      d.render.interpolation,
      'render.interpolation',
    ),
  };
  let clipPlanes: SceneState['clipPlanes'] = [];
  const rawPlanes = doc.getMap('clip').get('planes');
  if (rawPlanes !== undefined) {
    const parsed =
      typeof rawPlanes === 'string' && rawPlanes.length <= 2000 ? safeJson(rawPlanes) : undefined;
    const ok =
      Array.isArray(parsed) &&
      parsed.length <= MAX_CLIP_PLANES &&
      parsed.every(
        (p: unknown) =>
          Array.isArray(p) &&
          p.length === 4 &&
          p.every(num(-1e6, 1e6)) &&
          Math.hypot(p[0] as number, p[1] as number, p[2] as number) > 1e-9,
      );
    if (ok) clipPlanes = parsed as SceneState['clipPlanes'];
    else q.push('clip.planes');
  }
  const crop = jsonField(doc.getMap('clip'), 'crop', isCrop, d.crop, 'clip.crop');
  const comments: Record<string, Comment> = {};
  const cs = doc.getMap<unknown>('comments');
  let n = 0;
  // Sorted ids: map iteration order is local, the state must not depend on it.
  [...cs.keys()].sort().forEach((id) => {
    const v = cs.get(id);
    if (++n > MAX_COMMENTS) return void q.push(`comments.${id.slice(0, 40)}`);
    const c = v instanceof Y.Map ? (v.toJSON() as Record<string, unknown>) : undefined;
    const anchorOk =
      c &&
      (c.anchor === null ||
        (Array.isArray(c.anchor) && c.anchor.length === 3 && c.anchor.every(coord)));
    if (
      !c ||
      !/^[A-Za-z0-9_-]{1,64}$/.test(id) ||
      !str(MAX_NAME_CHARS)(c.author) ||
      !str(MAX_COMMENT_CHARS)(c.text) ||
      !num(0, 1e15)(c.time) ||
      !num(0, 256)(c.phase) ||
      !anchorOk ||
      !(c.parent === null || str(64, /^[A-Za-z0-9_-]+$/)(c.parent)) ||
      !(c.camera === undefined || c.camera === null || isCamera(c.camera))
    ) {
      q.push(`comments.${id.slice(0, 40)}`);
      return;
    }
    comments[id] = {
      author: c.author as string,
      text: c.text as string,
      time: c.time as number,
      phase: c.phase as number,
      anchor: c.anchor as Comment['anchor'],
      camera: (c.camera as CameraPose | undefined) ?? null,
      parent: c.parent as string | null,
    };
  });
  return {
    state: { playback, occluder, channels, render, clipPlanes, crop, comments },
    quarantined: q,
  };

  function jsonField<T>(
    map: Y.Map<unknown>,
    key: string,
    ok: (v: unknown) => v is T,
    fallback: T,
    path: string,
  ): T {
    if (!map.has(key)) return fallback;
    const raw = map.get(key);
    if (raw === null) return fallback;
    const v = typeof raw === 'string' && raw.length <= 8000 ? safeJson(raw) : undefined;
    if (ok(v)) return v;
    q.push(path);
    return fallback;
  }
}

const isV3 = (v: unknown, lo = -1e5, hi = 1e5): v is [number, number, number] =>
  Array.isArray(v) && v.length === 3 && v.every(num(lo, hi));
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
    num(0.1, 179)(c.fov)
  );
};
export const isLutPoints = (v: unknown): v is LutPoint[] =>
  Array.isArray(v) &&
  v.length >= 1 &&
  v.length <= MAX_LUT_POINTS &&
  v.every(
    (p) =>
      !!p &&
      typeof p === 'object' &&
      Object.keys(p as object).length === 5 &&
      ['x', 'r', 'g', 'b', 'a'].every((k) => num(0, 1)((p as Record<string, unknown>)[k])),
  );
const isCrop = (v: unknown): v is SceneState['crop'] => {
  const c = v as SceneState['crop'];
  return (
    !!c &&
    typeof c === 'object' &&
    Object.keys(c).length === 2 &&
    isV3(c.min, 0, 1) &&
    isV3(c.max, 0, 1) &&
    c.min.every((x, i) => x <= c.max[i]!)
  );
};

function safeJson(s: string): unknown {
  try {
    return JSON.parse(s);
  } catch {
    return undefined;
  }
}

// ---- writers: validated local input, one transaction each, tagged with the writer's origin ----
function assert(ok: boolean, what: string): void {
  if (!ok) throw new RangeError(`invalid scene value: ${what}`);
}

export function setPlayback(
  doc: Y.Doc,
  patch: Partial<SceneState['playback']>,
  origin: unknown,
): void {
  const checks: Record<keyof SceneState['playback'], Check<unknown>> = {
    playing: isBool,
    bpm: num(20, 250),
    phaseAtAnchor: num(0, 256),
    anchorTime: num(-1e15, 1e15),
    mode: oneOf('cyclic', 'pingpong'),
  };
  for (const [k, v] of Object.entries(patch))
    assert(k in checks && checks[k as keyof typeof checks](v), `playback.${k}`);
  doc.transact(() => {
    const m = doc.getMap('playback');
    for (const [k, v] of Object.entries(patch)) m.set(k, v);
  }, origin);
}

export function setOccluder(
  doc: Y.Doc,
  patch: Partial<SceneState['occluder']>,
  origin: unknown,
): void {
  const coord = num(-1e5, 1e5);
  if (patch.position)
    assert(patch.position.length === 3 && patch.position.every(coord), 'occluder.position');
  if (patch.rotation)
    assert(
      patch.rotation.length === 4 &&
        patch.rotation.every(num(-1e3, 1e3)) &&
        Math.hypot(...patch.rotation) > 1e-6,
      'occluder.rotation',
    );
  if (patch.scale !== undefined) assert(num(0, 1.5)(patch.scale), 'occluder.scale');
  if (patch.waistMm !== undefined) assert(num(4, 38)(patch.waistMm), 'occluder.waistMm');
  if (patch.opacity !== undefined) assert(num(0, 1)(patch.opacity), 'occluder.opacity');
  for (const k of ['visible', 'cableAttached'] as const)
    if (patch[k] !== undefined) assert(isBool(patch[k]), `occluder.${k}`);
  doc.transact(() => {
    const m = doc.getMap('occluder');
    if (patch.position || patch.rotation) {
      // A partial pose keeps the other half as the document has it.
      const now = patch.position && patch.rotation ? null : readScene(doc).state.occluder;
      const r = patch.rotation ?? now!.rotation;
      const l = Math.hypot(...r);
      m.set('pose', [...(patch.position ?? now!.position), ...r.map((x) => x / l)]);
    }
    for (const k of ['visible', 'scale', 'waistMm', 'cableAttached', 'opacity'] as const)
      if (patch[k] !== undefined) m.set(k, patch[k]);
  }, origin);
}

export function setChannel(
  doc: Y.Doc,
  id: ChannelId,
  patch: Partial<SceneState['channels'][ChannelId]>,
  origin: unknown,
): void {
  assert((CHANNEL_IDS as readonly string[]).includes(id), 'channel id');
  if (patch.visible !== undefined) assert(isBool(patch.visible), 'visible');
  if (patch.blend !== undefined) assert(num(0, 1)(patch.blend), 'blend');
  if (patch.brightness !== undefined) assert(num(0, 4)(patch.brightness), 'brightness');
  if (patch.lut !== undefined) assert(isPreset(id)(patch.lut), 'lut');
  if (patch.points !== undefined)
    assert(patch.points === null || isLutPoints(patch.points), 'lookup table points');
  doc.transact(() => {
    const m = doc.getMap('channels');
    for (const [k, v] of Object.entries(patch))
      m.set(`${id}.${k}`, k === 'points' ? (v === null ? null : JSON.stringify(v)) : v);
  }, origin);
}

export function setRender(doc: Y.Doc, patch: Partial<SceneState['render']>, origin: unknown): void {
  for (const k of ['shading', 'jitter', 'skipping', 'interpolation'] as const)
    if (patch[k] !== undefined) assert(isBool(patch[k]), k);

  doc.transact(() => {
    const m = doc.getMap('render');
    for (const [k, v] of Object.entries(patch)) m.set(k, v);
  }, origin);
}

export function setClipPlanes(doc: Y.Doc, planes: SceneState['clipPlanes'], origin: unknown): void {
  assert(
    planes.length <= MAX_CLIP_PLANES &&
      planes.every(
        (p) => p.length === 4 && p.every(num(-1e6, 1e6)) && Math.hypot(p[0], p[1], p[2]) > 1e-9,
      ),
    'clip planes',
  );
  doc.transact(() => doc.getMap('clip').set('planes', JSON.stringify(planes)), origin);
}

export function setCrop(doc: Y.Doc, crop: SceneState['crop'], origin: unknown): void {
  assert(isCrop(crop), 'crop box (min ≤ max within [0, 1])');
  doc.transact(() => doc.getMap('clip').set('crop', JSON.stringify(crop)), origin);
}

/** Add a comment under a fresh random id (ids from different peers never collide). */
export function addComment(doc: Y.Doc, c: Comment, origin: unknown, id = randomId()): string {
  assert(str(MAX_NAME_CHARS)(c.author) && c.author.length > 0, 'author');
  assert(
    str(MAX_COMMENT_CHARS)(c.text) && c.text.length > 0,
    `comment text (1–${MAX_COMMENT_CHARS} characters)`,
  );
  assert(num(0, 1e15)(c.time) && num(0, 256)(c.phase), 'comment time/phase');
  assert(
    c.anchor === null || (c.anchor.length === 3 && c.anchor.every(num(-1e5, 1e5))),
    'comment anchor',
  );
  assert(c.parent === null || /^[A-Za-z0-9_-]{1,64}$/.test(c.parent), 'comment parent');
  assert(c.camera === null || isCamera(c.camera), 'comment camera');
  doc.transact(() => {
    const m = new Y.Map<unknown>();
    for (const [k, v] of Object.entries(c)) m.set(k, v);
    doc.getMap('comments').set(id, m);
  }, origin);
  return id;
}

export function deleteComment(doc: Y.Doc, id: string, origin: unknown): void {
  doc.transact(() => doc.getMap('comments').delete(id), origin);
}

function randomId(): string {
  const b = new Uint8Array(12);
  globalThis.crypto.getRandomValues(b);
  return Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
}
