/**
 * The scene's field tables are the one source of every range: this walks every field of every
 * table and proves that the reader quarantines a value just outside it, the writer refuses it,
 * and both take the bounds themselves. (The controls' bounds are checked against the same
 * tables in the browser: tests/e2e/ui.test.ts.) Widen one place alone and a line here fails.
 */
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import {
  channelFields,
  CLIP_FIELDS,
  COMMENT_FIELDS,
  DOCUMENT_MAPS,
  fieldAt,
  HEART_RATE_BPM,
  isValid,
  MAX_COMMENT_CHARS,
  MAX_NAME_CHARS,
  type Field,
} from '../../app/shared/schema/fields.ts';
import {
  addComment,
  defaultScene,
  readScene,
  setChannel,
  setClipPlanes,
  setCrop,
  setOccluder,
  setPlan,
  setPlayback,
  setRender,
  type Comment,
} from '../../app/shared/scene/sceneDoc.ts';
import { CHANNEL_IDS, type ChannelId } from '../../app/shared/schema/channels.ts';
import { parseManifest, type Grid } from '../../app/shared/study/schema.ts';
import { writeStudy } from '../../app/shared/study/writer.ts';
import { createPhantom } from '../../app/shared/phantom/phantom.ts';
import { memoryStore } from '../support/memoryStudy.ts';

const TINY: Grid = {
  dims: [4, 4, 4],
  spacing: [10, 10, 10],
  voxelToWorld: [10, 0, 0, -20, 0, 10, 0, -20, 0, 0, 10, -20, 0, 0, 0, 1],
};
import { defaultVolumeConfig, volumeMaterialParams } from '../../app/shared/render/volumeParams.ts';

const ME = { user: 'me' };

/** Values just outside a field, and values on its edge, by kind. */
function probes(f: Field): { bad: unknown[]; good: unknown[] } {
  switch (f.kind) {
    case 'number': {
      const eps = (f.max - f.min) * 1e-6;
      return {
        bad: [f.min - eps, f.max + eps, NaN, Infinity, String(f.max)],
        good: [f.min, f.max],
      };
    }
    case 'bool':
      return { bad: [1, 'true', null], good: [true, false] };
    case 'enum':
      return { bad: ['not-a-' + f.values[0], 3], good: [...f.values] };
    case 'value':
      return { bad: [7, 'x', { a: 1 }], good: [f.default] };
  }
}

/** Every (map, stored key, reader path, field, writer) of the document. */
interface Row {
  map: string;
  key: string;
  path: string;
  field: Field;
  write: (doc: Y.Doc, v: unknown) => void;
  read: (doc: Y.Doc) => unknown;
}
const rows: Row[] = [];
const scene = (doc: Y.Doc) => readScene(doc).state;
/** The maps written a patch at a time, by their writers (the occluder's pose: its own test). */
const PATCH_WRITERS = {
  playback: setPlayback,
  occluder: setOccluder,
  render: setRender,
  plan: setPlan,
} as const;
for (const map of Object.keys(PATCH_WRITERS) as (keyof typeof PATCH_WRITERS)[])
  for (const [k, field] of Object.entries(DOCUMENT_MAPS[map]))
    if (!(map === 'occluder' && k === 'pose'))
      rows.push({
        map,
        key: k,
        path: `${map}.${k}`,
        field,
        write: (d, v) => PATCH_WRITERS[map](d, { [k]: v }, ME),
        read: (d) => (scene(d)[map] as Record<string, unknown>)[k],
      });
for (const id of CHANNEL_IDS)
  for (const [k, field] of Object.entries(channelFields(id)))
    if (field.kind !== 'value')
      rows.push({
        map: 'channels',
        key: `${id}.${k}`,
        path: `channels.${id}.${k}`,
        field,
        write: (d, v) => setChannel(d, id as ChannelId, { [k]: v }, ME),
        read: (d) => scene(d).channels[id][k as 'blend'],
      });

describe('scene field tables', () => {
  it('cover every document map the reader knows', () => {
    expect(Object.keys(DOCUMENT_MAPS).sort()).toEqual([
      'clip',
      'occluder',
      'plan',
      'playback',
      'render',
    ]);
    expect(rows.length).toBeGreaterThan(30);
  });

  for (const r of rows)
    it(`${r.path}: the reader quarantines just outside, the writer refuses, the edges pass`, () => {
      const { bad, good } = probes(r.field);
      const fallback = r.read(new Y.Doc());
      for (const v of bad) {
        const remote = new Y.Doc();
        remote.getMap(r.map).set(r.key, v); // as a peer's update would carry it
        const res = readScene(remote);
        expect(res.quarantined, `reader must refuse ${String(v)}`).toContain(r.path);
        expect(r.read(remote)).toEqual(fallback);
        const local = new Y.Doc();
        expect(() => r.write(local, v), `writer must refuse ${String(v)}`).toThrow(r.path);
        expect(local.getMap(r.map).has(r.key)).toBe(false);
      }
      for (const v of good) {
        const doc = new Y.Doc();
        r.write(doc, v);
        expect(readScene(doc).quarantined).toEqual([]);
        expect(r.read(doc)).toEqual(v);
      }
      expect(fieldAt(r.path)).toBe(r.field);
    });

  it('value fields: the clip planes, the crop box and edited tables', () => {
    const doc = new Y.Doc();
    expect(() => setClipPlanes(doc, Array(7).fill([1, 0, 0, 0]), ME)).toThrow('clip.planes');
    expect(() => setCrop(doc, { min: [0, 0, 0], max: [1.01, 1, 1] }, ME)).toThrow('clip.crop');
    expect(() =>
      setChannel(doc, 'mr', { points: Array(33).fill({ x: 0, r: 0, g: 0, b: 0, a: 0 }) }, ME),
    ).toThrow('channels.mr.points');
    const remote = new Y.Doc();
    remote.getMap('clip').set('crop', JSON.stringify({ min: [0, 0, -0.01], max: [1, 1, 1] }));
    remote.getMap('clip').set('planes', 'x'.repeat(CLIP_FIELDS.planes.json! + 1));
    expect(readScene(remote).quarantined.sort()).toEqual(['clip.crop', 'clip.planes']);
  });

  it('comments: every record field has its range in the table', () => {
    const ok: Comment = {
      author: 'A',
      text: 'rim',
      time: 1,
      phase: 0,
      anchor: null,
      camera: null,
      parent: null,
      status: 'open',
      edited: null,
      authorKey: null,
      sig: null,
    };
    // Structured fields' just-outside values; numbers come from their ranges.
    const outside: Record<string, unknown[]> = {
      author: ['', 'a'.repeat(MAX_NAME_CHARS + 1), 7],
      text: ['', 'y'.repeat(MAX_COMMENT_CHARS + 1)],
      anchor: [
        [0, 0],
        [NaN, 0, 0],
        [0, 0, 1e5 + 1],
      ],
      camera: [{}, 7],
      parent: ['not an id!', 7],
      edited: [-1, NaN, 'yesterday', 1e15 + 1],
      authorKey: ['short', 7, 'x'.repeat(44)],
      sig: ['short', 7, 'x'.repeat(87)],
    };
    for (const [k, field] of Object.entries(COMMENT_FIELDS)) {
      for (const v of outside[k] ?? probes(field).bad) {
        expect(() => addComment(new Y.Doc(), { ...ok, [k]: v }, ME), `${k}=${String(v)}`).toThrow(
          `comment.${k}`,
        );
        const remote = new Y.Doc();
        const m = new Y.Map<unknown>();
        for (const [kk, vv] of Object.entries({ ...ok, [k]: v })) m.set(kk, vv);
        remote.getMap('comments').set('c1', m);
        expect(readScene(remote).quarantined).toEqual(['comments.c1']);
      }
    }
  });

  it('defaults: the scene, the render config and each table agree', () => {
    const s = defaultScene();
    const c = defaultVolumeConfig();
    for (const id of CHANNEL_IDS) {
      const f = channelFields(id);
      expect(s.channels[id]).toMatchObject({
        visible: f.visible.default,
        blend: f.blend.default,
        brightness: f.brightness.default,
        lut: f.lut.default,
      });
      expect(c.channels[id]).toEqual({
        visible: f.visible.default,
        blend: f.blend.default,
        brightness: f.brightness.default,
      });
    }
    expect(s.playback.bpm).toBe(HEART_RATE_BPM.default);
    expect(c.shading).toBe(DOCUMENT_MAPS.render.shading.default);
    expect(c.occluder.shape.size.waistDiameterMm).toBe(DOCUMENT_MAPS.occluder.waistMm.default);
    expect(readScene(new Y.Doc()).state).toEqual(s);
  });

  it('the render config refuses what the tables refuse', () => {
    for (const id of CHANNEL_IDS)
      for (const k of ['blend', 'brightness'] as const) {
        const f = channelFields(id)[k];
        const c = defaultVolumeConfig();
        c.channels[id][k] = f.max;
        expect(() => volumeMaterialParams(c, { hasUltrasound: true })).not.toThrow();
        c.channels[id][k] = f.max + (f.max - f.min) * 1e-6;
        expect(() => volumeMaterialParams(c, { hasUltrasound: true })).toThrow(`${id}.${k}`);
      }
    for (const k of ['scale', 'opacity'] as const) {
      const f = DOCUMENT_MAPS.occluder[k];
      const c = defaultVolumeConfig();
      if (k === 'scale') c.occluder.pose.scale = f.max + 1e-6;
      else c.occluder.opacity = f.max + 1e-6;
      expect(() => volumeMaterialParams(c, { hasUltrasound: true })).toThrow(`occluder`);
    }
  });

  it("a study's heart rate is held to the playback field's range", async () => {
    const store = memoryStore();
    const p = createPhantom({ mrPhases: 2, usPhases: 1, mrGrid: TINY, usGrid: TINY });
    const m = await writeStudy(store.sink, p.description, p.produce);
    const at = (bpm: number) => () => parseManifest({ ...m, heartRateBpm: bpm });
    expect(at(HEART_RATE_BPM.max)).not.toThrow();
    expect(at(HEART_RATE_BPM.min)).not.toThrow();
    expect(at(HEART_RATE_BPM.max + 1e-3)).toThrow('heartRateBpm');
    expect(at(HEART_RATE_BPM.min - 1e-3)).toThrow('heartRateBpm');
    expect(isValid(HEART_RATE_BPM, HEART_RATE_BPM.max + 1e-3)).toBe(false);
  });
});
