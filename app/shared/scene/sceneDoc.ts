/**
 * The shared scene as a Yjs document: typed writers (each one transaction with the caller's
 * origin) and a validating reader. Remote values are untrusted: the reader checks every field
 * (type, finiteness, physical range, known keys, size caps), falls back to the default for what
 * fails, and reports what it quarantined — the renderer never sees an invalid value.
 *
 * Layout (one top-level Y.Map per concern, flat fields so concurrent edits of different fields
 * merge field by field):
 *   playback  { playing, bpm, phaseAtAnchor, anchorTime, mode }
 *   occluder  { visible, px, py, pz, qx, qy, qz, qw, scale, waistMm, cableAttached, opacity }
 *   channels  { <id>.visible, <id>.blend, <id>.brightness, <id>.lut }
 *   render    { shading, jitter, skipping, interpolation, quality }
 *   clip      { planes: JSON of up to six [nx, ny, nz, d] }
 *   comments  { <id>: { author, text, time, phase, anchor, parent } }   (a map: ids never collide)
 */
import * as Y from 'yjs';
import {
  CHANNEL_IDS,
  MAX_CLIP_PLANES,
  QUALITY_PRESETS,
  type ChannelId,
  type QualityPreset,
} from '../render/volumeParams.ts';
import type { PlaybackMode } from '../render/playback.ts';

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
  channels: Record<ChannelId, { visible: boolean; blend: number; brightness: number; lut: string }>;
  render: {
    shading: boolean;
    jitter: boolean;
    skipping: boolean;
    interpolation: boolean;
    quality: QualityPreset;
  };
  clipPlanes: [number, number, number, number][];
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
  /** Thread parent comment id, or null. */
  parent: string | null;
}

export function defaultScene(): SceneState {
  const ch = (visible: boolean, blend: number, lut: string) => ({
    visible,
    blend,
    brightness: 1,
    lut,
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
      quality: 'standard',
    },
    clipPlanes: [],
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

export interface ReadResult {
  state: SceneState;
  /** Paths of values that failed validation and were replaced by defaults. */
  quarantined: string[];
}

/** The validated scene. Never throws; whatever is invalid is reported and replaced. */
export function readScene(doc: Y.Doc): ReadResult {
  const d = defaultScene();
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
  const rotation: [number, number, number, number] = [
    field(oc, 'qx', unit, 0, 'occluder.qx'),
    field(oc, 'qy', unit, 0, 'occluder.qy'),
    field(oc, 'qz', unit, 0, 'occluder.qz'),
    field(oc, 'qw', unit, 1, 'occluder.qw'),
  ];
  if (Math.hypot(...rotation) < 1e-6) {
    q.push('occluder.rotation');
    rotation.splice(0, 4, 0, 0, 0, 1);
  }
  const occluder = {
    visible: field(oc, 'visible', isBool, d.occluder.visible, 'occluder.visible'),
    position: [
      field(oc, 'px', coord, 0, 'occluder.px'),
      field(oc, 'py', coord, 0, 'occluder.py'),
      field(oc, 'pz', coord, 0, 'occluder.pz'),
    ] as [number, number, number],
    rotation,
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
        lut: field(
          cm,
          `${id}.lut`,
          str(64, /^[a-z0-9 +-]+$/),
          d.channels[id].lut,
          `channels.${id}.lut`,
        ),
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
    quality: field(
      rm,
      'quality',
      oneOf(...(Object.keys(QUALITY_PRESETS) as QualityPreset[])),
      d.render.quality,
      'render.quality',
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
      !(c.parent === null || str(64, /^[A-Za-z0-9_-]+$/)(c.parent))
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
      parent: c.parent as string | null,
    };
  });
  return { state: { playback, occluder, channels, render, clipPlanes, comments }, quarantined: q };
}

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
    if (patch.position) ['px', 'py', 'pz'].forEach((k, i) => m.set(k, patch.position![i]));
    if (patch.rotation) {
      const l = Math.hypot(...patch.rotation);
      ['qx', 'qy', 'qz', 'qw'].forEach((k, i) => m.set(k, patch.rotation![i]! / l));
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
  if (patch.lut !== undefined) assert(str(64, /^[a-z0-9 +-]+$/)(patch.lut), 'lut');
  doc.transact(() => {
    const m = doc.getMap('channels');
    for (const [k, v] of Object.entries(patch)) m.set(`${id}.${k}`, v);
  }, origin);
}

export function setRender(doc: Y.Doc, patch: Partial<SceneState['render']>, origin: unknown): void {
  for (const k of ['shading', 'jitter', 'skipping', 'interpolation'] as const)
    if (patch[k] !== undefined) assert(isBool(patch[k]), k);
  if (patch.quality !== undefined) assert(patch.quality in QUALITY_PRESETS, 'quality');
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
