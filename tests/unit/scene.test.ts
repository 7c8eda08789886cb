/**
 * The scene document: typed writers, validated reads with quarantine, hostile updates rejected
 * whole, per-user undo, and a seeded convergence fuzz — 1,000 sessions of 3–5 replicas with
 * random operations, random delivery order, duplicates, drops and reconnects, all replicas
 * identical at the end. A failing seed is printed; regressions are pinned below by name.
 */
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import {
  addComment,
  deleteComment,
  readScene,
  setChannel,
  setClipPlanes,
  setOccluder,
  setPlayback,
  setRender,
  setCrop,
  type SceneState,
} from '../../app/shared/scene/sceneDoc.ts';
import { tryApplyUpdate } from '../../app/shared/scene/remote.ts';
import { createRng } from '../../app/shared/phantom/rng.ts';
import { CHANNEL_IDS } from '../../app/shared/render/volumeParams.ts';
import { budgeted, TEST_SEED } from '../support/budget.ts';
import { plainComment } from '../support/comments.ts';

const ME = { user: 'me' };

describe('scene document', () => {
  it('writers and the validated reader agree', () => {
    const doc = new Y.Doc();
    setPlayback(doc, { playing: true, bpm: 80, mode: 'pingpong' }, ME);
    setOccluder(
      doc,
      { visible: true, position: [1, 2, 3], rotation: [0, 0, 2, 0], waistMm: 18 },
      ME,
    );
    setChannel(doc, 'laa', { blend: 0.4, lut: 'outline' }, ME);
    setRender(doc, { interpolation: true, jitter: true }, ME);
    setChannel(doc, 'mr', { points: [{ x: 0.5, r: 1, g: 0, b: 0, a: 0.2 }] }, ME);
    setCrop(doc, { min: [0.1, 0, 0], max: [1, 0.9, 1] }, ME);
    setClipPlanes(doc, [[0, 0, 1, -5]], ME);
    const id = addComment(
      doc,
      {
        author: 'Dr A',
        text: 'rim deficient here',
        time: 1,
        phase: 7,
        anchor: [1, 2, 3],
        camera: { position: [0, 0, 300], target: [0, 0, 0], up: [0, 1, 0], fov: 35 },
        parent: null,
      },
      ME,
    );
    const { state, quarantined } = readScene(doc);
    expect(quarantined).toEqual([]);
    expect(state.playback).toMatchObject({ playing: true, bpm: 80, mode: 'pingpong' });
    expect(state.occluder.rotation).toEqual([0, 0, 1, 0]); // normalised on write
    expect(state.channels.laa).toMatchObject({ blend: 0.4, lut: 'outline' });
    expect(state.clipPlanes).toEqual([[0, 0, 1, -5]]);
    expect(state.crop).toEqual({ min: [0.1, 0, 0], max: [1, 0.9, 1] });
    expect(state.channels.mr.points).toEqual([{ x: 0.5, r: 1, g: 0, b: 0, a: 0.2 }]);
    expect(state.render).toMatchObject({ interpolation: true, jitter: true });
    expect(state.comments[id]?.camera?.fov).toBe(35);
    expect(state.comments[id]?.text).toBe('rim deficient here');
    deleteComment(doc, id, ME);
    expect(readScene(doc).state.comments).toEqual({});
  });

  it('refuses invalid local input before writing anything', () => {
    const doc = new Y.Doc();
    expect(() => setPlayback(doc, { bpm: NaN }, ME)).toThrow('playback.bpm');
    expect(() => setOccluder(doc, { position: [1e9, 0, 0] }, ME)).toThrow('occluder.position');
    expect(() => setOccluder(doc, { rotation: [0, 0, 0, 0] }, ME)).toThrow('occluder.rotation');
    expect(() => setChannel(doc, 'laa', { blend: 2 }, ME)).toThrow('blend');
    expect(() => setChannel(doc, 'mr', { points: [{ x: 2, r: 0, g: 0, b: 0, a: 0 }] }, ME)).toThrow(
      'channels.mr.points',
    );
    expect(() => setCrop(doc, { min: [0.5, 0, 0], max: [0.4, 1, 1] }, ME)).toThrow('crop');
    expect(() => addComment(doc, plainComment('x', 'y'.repeat(5000)), ME)).toThrow('comment text');
    expect(() =>
      setClipPlanes(
        doc,
        Array.from({ length: 7 }, () => [1, 0, 0, 0] as [number, number, number, number]),
        ME,
      ),
    ).toThrow('clip');
    expect(Y.encodeStateAsUpdate(doc).length).toBeLessThanOrEqual(2); // empty
  });

  it('quarantines remote values that fail validation and keeps the defaults', () => {
    const evil = new Y.Doc();
    evil.getMap('playback').set('bpm', NaN);
    evil.getMap('playback').set('mode', 'backwards');
    evil.getMap('occluder').set('pose', [1e12, 0, 0, 0, 0, 0, 1]);
    evil.getMap('channels').set('mr.blend', '1');
    evil.getMap('clip').set('planes', '[[0,0,0,1]]');
    evil.getMap('clip').set('crop', '{"min":[0,0,0],"max":[2,1,1]}');
    evil.getMap('channels').set('us.points', '[{"x":0,"r":0,"g":0,"b":0,"a":0,"__proto__":1}]');
    evil.getMap('channels').set('myo.points', '{"not":"json"');
    const c = new Y.Map<unknown>();
    c.set('author', 'x');
    c.set('text', 'z'.repeat(10_000));
    evil.getMap('comments').set('bad', c);
    const doc = new Y.Doc();
    const r = tryApplyUpdate(doc, Y.encodeStateAsUpdate(evil), 'remote');
    expect(r.ok).toBe(true);
    const { state, quarantined } = readScene(doc);
    expect(quarantined.sort()).toEqual([
      'channels.mr.blend',
      'channels.myo.points',
      'channels.us.points',
      'clip.crop',
      'clip.planes',
      'comments.bad',
      'occluder.pose',
      'playback.bpm',
      'playback.mode',
    ]);
    expect(state.playback.bpm).toBe(70);
    expect(state.occluder.position[0]).toBe(0);
    expect(state.comments).toEqual({});
  });

  it('rejects truncated, random and oversized updates whole; the live document is unchanged', () => {
    const doc = new Y.Doc();
    setPlayback(doc, { bpm: 90 }, ME);
    const other = new Y.Doc();
    setOccluder(other, { visible: true, position: [5, 5, 5] }, 'x');
    const good = Y.encodeStateAsUpdate(other);
    const before = Y.encodeStateAsUpdate(doc);
    const rand = createRng(7);
    const bad: Uint8Array[] = [
      good.subarray(0, good.length - 3),
      good.subarray(0, 5),
      new Uint8Array(2 * 1024 * 1024),
    ];
    for (let i = 0; i < 500; i++)
      bad.push(
        Uint8Array.from({ length: 1 + Math.floor(rand() * 200) }, () => Math.floor(rand() * 256)),
      );
    let rejected = 0;
    for (const u of bad) {
      const r = tryApplyUpdate(doc, u, 'remote');
      if (!r.ok) rejected++;
    }
    expect(rejected).toBeGreaterThan(400);
    // Whatever was not rejected did not corrupt the document: its state reads clean.
    expect(readScene(doc).state.playback.bpm).toBe(90);
    expect(readScene(doc).quarantined.filter((q) => !q.startsWith('comments'))).toEqual([]);
    expect(Y.encodeStateAsUpdate(doc).length).toBeGreaterThanOrEqual(before.length);
  });

  it('two offline edits of different device fields both survive, though panels pass whole records', () => {
    const a = new Y.Doc(),
      b = new Y.Doc();
    setOccluder(a, { visible: true, position: [1, 2, 3], opacity: 1, waistMm: 20 }, 'a');
    Y.applyUpdate(b, Y.encodeStateAsUpdate(a));
    // Apart: each panel writes the whole device record with one field changed.
    const now = readScene(a).state.occluder;
    setOccluder(a, { ...now, position: [9, 9, 9] }, 'a');
    setOccluder(b, { ...readScene(b).state.occluder, opacity: 0.4 }, 'b');
    Y.applyUpdate(a, Y.encodeStateAsUpdate(b));
    Y.applyUpdate(b, Y.encodeStateAsUpdate(a));
    for (const d of [a, b]) {
      const o = readScene(d).state.occluder;
      expect(o.position).toEqual([9, 9, 9]);
      expect(o.opacity).toBe(0.4);
    }
    // A write that changes nothing makes no update (and so no undo step).
    setPlayback(a, readScene(a).state.playback, 'a'); // its defaults, stored once
    let updates = 0;
    a.on('update', () => updates++);
    setOccluder(a, readScene(a).state.occluder, 'a');
    setPlayback(a, readScene(a).state.playback, 'a');
    expect(updates).toBe(0);
  });

  it('a field an undo removes reads as its default again; an invalid one keeps what was shown', () => {
    const doc = new Y.Doc();
    const me = { user: 1 };
    const undo = new Y.UndoManager(doc.getMap('channels'), { trackedOrigins: new Set([me]) });
    const base = readScene(doc).state;
    setChannel(doc, 'laa', { lut: 'outline' }, me);
    const shown = readScene(doc, base, base).state;
    expect(shown.channels.laa.lut).toBe('outline');
    undo.undo();
    expect(readScene(doc, base, shown).state.channels.laa.lut).toBe(base.channels.laa.lut);
    doc.getMap('channels').set('laa.lut', 'no such table');
    const r = readScene(doc, base, shown);
    expect(r.state.channels.laa.lut).toBe('outline');
    expect(r.quarantined).toEqual(['channels.laa.lut']);
  });

  it('undo is per user: my edit is undone, a peer edit stays', () => {
    const a = new Y.Doc(),
      b = new Y.Doc();
    a.on(
      'update',
      (u: Uint8Array, origin: unknown) => origin !== 'remote' && Y.applyUpdate(b, u, 'remote'),
    );
    b.on(
      'update',
      (u: Uint8Array, origin: unknown) => origin !== 'remote' && Y.applyUpdate(a, u, 'remote'),
    );
    const undo = new Y.UndoManager(
      ['playback', 'occluder', 'channels', 'render', 'clip', 'comments'].map((n) => a.getMap(n)),
      { trackedOrigins: new Set([ME]) },
    );
    setOccluder(a, { waistMm: 24 }, ME);
    setChannel(b, 'mr', { blend: 0.3 }, 'peer');
    undo.undo();
    expect(readScene(a).state.occluder.waistMm).toBe(20);
    expect(readScene(a).state.channels.mr.blend).toBe(0.3);
    expect(readScene(b).state.occluder.waistMm).toBe(20);
  });
});

/** One fuzz session; returns the replicas' final states (JSON) for comparison. */
function session(seed: number): string[] {
  const rand = createRng(seed);
  const n = 3 + Math.floor(rand() * 3);
  const docs = Array.from({ length: n }, () => new Y.Doc());
  const queues: Uint8Array[][] = docs.map(() => []);
  docs.forEach((d, i) =>
    d.on('update', (u: Uint8Array, origin: unknown) => {
      if (origin === 'remote') return;
      docs.forEach((_, j) => j !== i && queues[j]!.push(u));
    }),
  );
  const pick = <T>(xs: readonly T[]) => xs[Math.floor(rand() * xs.length)]!;
  const ops: ((d: Y.Doc, who: string) => void)[] = [
    (d, w) =>
      setPlayback(
        d,
        {
          playing: rand() < 0.5,
          bpm: 40 + Math.floor(rand() * 120),
          phaseAtAnchor: rand() * 20,
          anchorTime: Math.floor(rand() * 1e6),
        },
        w,
      ),
    (d, w) =>
      setOccluder(
        d,
        {
          position: [rand() * 100 - 50, rand() * 100 - 50, rand() * 100 - 50],
          scale: rand() * 1.5,
        },
        w,
      ),
    (d, w) =>
      setOccluder(
        d,
        {
          rotation: [rand() - 0.5, rand() - 0.5, rand() - 0.5, rand() + 0.1],
          cableAttached: rand() < 0.5,
        },
        w,
      ),
    (d, w) =>
      setChannel(
        d,
        pick(CHANNEL_IDS),
        { visible: rand() < 0.5, blend: rand(), brightness: rand() * 4 },
        w,
      ),
    (d, w) => setRender(d, { shading: rand() < 0.5, interpolation: rand() < 0.5 }, w),
    (d, w) =>
      setClipPlanes(d, rand() < 0.3 ? [] : [[rand() - 0.5, rand() - 0.5, 1, rand() * 10]], w),
    (d, w) =>
      void addComment(
        d,
        {
          author: w,
          text: `note ${Math.floor(rand() * 1e6)}`,
          time: Math.floor(rand() * 1e12),
          phase: rand() * 20,
          anchor: rand() < 0.5 ? null : [rand(), rand(), rand()],
          camera: null,
          parent: null,
        },
        w,
        `c${Math.floor(rand() * 40)}`,
      ),
    (d, w) => {
      const ids = [...d.getMap('comments').keys()];
      if (ids.length) deleteComment(d, pick(ids), w);
    },
  ];
  const deliver = (j: number) => {
    const q = queues[j]!;
    if (!q.length) return;
    const k = Math.floor(rand() * q.length); // out of order
    const u = q[k]!;
    if (rand() < 0.15)
      q.splice(k, 1); // dropped (recovered by a later reconnect)
    else if (rand() < 0.2)
      Y.applyUpdate(docs[j]!, u, 'remote'); // duplicate: delivered, kept
    else {
      q.splice(k, 1);
      Y.applyUpdate(docs[j]!, u, 'remote');
    }
  };
  const steps = 15 + Math.floor(rand() * 20);
  for (let s = 0; s < steps; s++) {
    const i = Math.floor(rand() * n);
    pick(ops)(docs[i]!, `u${i}`);
    for (let r = 0; r < 3; r++) deliver(Math.floor(rand() * n));
    if (rand() < 0.1) {
      // Reconnect a pair: exchange what each lacks by state vector.
      const a = Math.floor(rand() * n),
        b = (a + 1) % n;
      Y.applyUpdate(
        docs[b]!,
        Y.encodeStateAsUpdate(docs[a]!, Y.encodeStateVector(docs[b]!)),
        'remote',
      );
      Y.applyUpdate(
        docs[a]!,
        Y.encodeStateAsUpdate(docs[b]!, Y.encodeStateVector(docs[a]!)),
        'remote',
      );
    }
  }
  // Everyone back online: deliver what is queued, then full sync rounds.
  docs.forEach((_, j) => {
    while (queues[j]!.length) deliver(j);
  });
  for (let round = 0; round < 2; round++)
    for (const a of docs)
      for (const b of docs)
        if (a !== b) Y.applyUpdate(b, Y.encodeStateAsUpdate(a, Y.encodeStateVector(b)), 'remote');
  return docs.map((d) => JSON.stringify(readScene(d).state satisfies SceneState));
}

describe('convergence fuzz', () => {
  // 100 sessions at budget 1 from a window that moves with the run's seed, 1,000 at budget 10
  // (npm run test:extensive); a failure names its seed.
  const sessions = budgeted(100, 10_000);
  const first = 1 + (TEST_SEED % 100_000);
  it(`${sessions} seeded sessions of 3–5 replicas converge to identical state (seeds ${first}…${first + sessions - 1})`, () => {
    for (let seed = first; seed < first + sessions; seed++) {
      const states = session(seed);
      if (!states.every((s) => s === states[0]))
        throw new Error(`replicas diverged for seed ${seed} (rerun session(${seed}))`);
    }
  }, 120_000);

  it.each([[17], [404], [999]])('pinned seed %i converges', (seed) => {
    const states = session(seed);
    expect(new Set(states).size).toBe(1);
  });
});
