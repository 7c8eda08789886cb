/** Session clock over Awareness: NTP-style offset, stable reference, no jump on handover. */
import { afterEach, describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import {
  Awareness,
  applyAwarenessUpdate,
  encodeAwarenessUpdate,
  removeAwarenessStates,
} from 'y-protocols/awareness';
import { bestSample, createClockSync, type ClockSync } from '../../app/shared/scene/clock.ts';

interface Peer {
  aw: Awareness;
  clock: ClockSync;
  skew: number;
  doc: Y.Doc;
}
const peers: Peer[] = [];
afterEach(() => {
  for (const p of peers.splice(0)) {
    p.clock?.destroy();
    p.aw.destroy();
    p.doc.destroy();
  }
});

/** A peer whose local clock is the real one plus `skew` ms; links deliver after `delayMs`. */
function peer(skew: number): Peer {
  const doc = new Y.Doc();
  const aw = new Awareness(doc);
  const p: Peer = {
    aw,
    doc,
    skew,
    clock: undefined as unknown as ClockSync,
  };
  peers.push(p);
  return p;
}
function start(p: Peer, opts = {}) {
  p.clock = createClockSync(p.aw, () => performance.now() + p.skew, {
    aloneMs: 100,
    burstGapMs: 5,
    periodMs: 200,
    ...opts,
  });
}
/** Full-duplex link with a fixed one-way delay (setTimeout: asymmetric by scheduling noise). */
function link(a: Peer, b: Peer, delayMs: number): () => void {
  let open = true;
  const fwd = (from: Peer, to: Peer) => (ch: Record<string, number[]>, origin: unknown) => {
    if (origin === 'remote' || !open) return;
    const ids = [...ch.added!, ...ch.updated!, ...ch.removed!];
    const u = encodeAwarenessUpdate(from.aw, ids);
    setTimeout(() => open && applyAwarenessUpdate(to.aw, u, 'remote'), delayMs);
  };
  const ab = fwd(a, b),
    ba = fwd(b, a);
  a.aw.on('update', ab);
  b.aw.on('update', ba);
  // Exchange current states, as a provider does on connect.
  applyAwarenessUpdate(b.aw, encodeAwarenessUpdate(a.aw, [a.aw.clientID]), 'remote');
  applyAwarenessUpdate(a.aw, encodeAwarenessUpdate(b.aw, [b.aw.clientID]), 'remote');
  return () => {
    open = false;
    a.aw.off('update', ab);
    b.aw.off('update', ba);
    removeAwarenessStates(a.aw, [b.aw.clientID], 'remote');
    removeAwarenessStates(b.aw, [a.aw.clientID], 'remote');
  };
}
const until = async (ok: () => boolean, ms = 5000) => {
  const t0 = performance.now();
  while (!ok()) {
    if (performance.now() - t0 > ms) throw new Error('timed out');
    await new Promise((r) => setTimeout(r, 5));
  }
};
/** Session time disagreement between peers, ms, at one instant. */
const disagreement = (a: Peer, b: Peer) => a.clock.now() - b.clock.now();

describe('session clock', () => {
  it('best-of filter takes the sample with the smallest round trip', () => {
    expect(
      bestSample([
        { t0: 0, t1: 105, t3: 10 },
        { t0: 20, t1: 121, t3: 22 },
        { t0: 30, t1: Number.NaN, t3: 31 },
      ]),
    ).toEqual({ offsetMs: 100, rttMs: 2 });
    expect(bestSample([])).toBeNull();
  });

  it('peers that start together agree on one reference (never each other)', async () => {
    for (let round = 0; round < 5; round++) {
      const x = peer(round * 100),
        y = peer(-round * 70);
      start(x, { aloneMs: 2000 });
      start(y, { aloneMs: 2000 });
      const min = Math.min(x.aw.clientID, y.aw.clientID);
      // Every reference either peer ever holds: the smallest id only, no handover after start.
      const held = new Set<number>();
      for (const p of [x, y])
        p.clock.on(() => void (p.clock.reference !== null && held.add(p.clock.reference)));
      link(x, y, 1);
      await until(
        () =>
          (x.clock.status === 'reference' && y.clock.status === 'synced') ||
          (y.clock.status === 'reference' && x.clock.status === 'synced'),
      );
      expect(x.clock.reference).toBe(y.clock.reference);
      expect(x.clock.reference).toBe(min);
      // One sample is only good to half its round trip (the link's first exchange is one-sided):
      // agreement is the burst's best-of, as for a newcomer.
      const follower = x.aw.clientID === min ? y : x;
      await until(() => follower.clock.samples >= 4);
      expect(Math.abs(disagreement(x, y))).toBeLessThan(3);
      expect([x.clock.reference, y.clock.reference]).toEqual([min, min]);
      expect([...held]).toEqual([min]);
    }
  });

  it('a viewer never holds the session time, even with the smallest id; it follows the editor', async () => {
    for (let round = 0; round < 3; round++) {
      const x = peer(round * 100),
        y = peer(-round * 70 - 40);
      const [viewer, editor] = x.aw.clientID < y.aw.clientID ? [x, y] : [y, x];
      // The session's rule (session.ts): editors only, by the role signed presence keeps.
      editor.aw.setLocalStateField('role', 'editor');
      viewer.aw.setLocalStateField('role', 'viewer');
      const opts = {
        aloneMs: 300,
        eligible: (s: unknown) => (s as { role?: string })?.role === 'editor',
      };
      start(editor, opts);
      start(viewer, { ...opts, canLead: () => false });
      link(x, y, 1);
      await until(() => editor.clock.status === 'reference' && viewer.clock.status === 'synced');
      expect([editor.clock.reference, viewer.clock.reference]).toEqual([
        editor.aw.clientID,
        editor.aw.clientID,
      ]);
      await until(() => viewer.clock.samples >= 4);
      expect(Math.abs(disagreement(x, y))).toBeLessThan(3);
    }
  });

  it('a follower is never established before its reference, whatever its estimate', async () => {
    // The race of peers that start together, in set times: the smaller id (a bare Awareness
    // here, its clock field written by hand) answers the first ping while still alone and only
    // then stamps its establishment; the ping reached it at once, the answer took 10 ms, so the
    // follower's estimate is 5 ms early and would put it before its reference.
    const [s, l] = [peer(0), peer(0)].sort((p, q) => p.aw.clientID - q.aw.clientID) as [Peer, Peer];
    const field = (status: string, established: number | null, pongs = {}) =>
      s.aw.setLocalStateField('clock', { status, established, ping: null, pongs });
    const seen = (p: Peer, id: number) =>
      p.aw.getStates().get(id)?.clock as
        | { status: string; established: number | null; ping: { seq: number; t0: number } | null }
        | undefined;
    field('alone', null);
    let lt = 0;
    l.clock = createClockSync(l.aw, () => lt, { aloneMs: 2000, burstGapMs: 5, periodMs: 200 });
    link(s, l, 1);
    const ping = seen(s, l.aw.clientID)?.ping;
    expect(ping).toMatchObject({ t0: 0 });
    lt = 10;
    const pongs = { [l.aw.clientID]: { seq: ping!.seq, t0: 0, t1: 1000, t2: 1000 } };
    field('alone', null, pongs);
    await until(() => l.clock.samples === 1);
    expect(l.clock.offsetMs).toBe(995);
    // Its reference is not established yet: the follower is not either, and keeps it.
    expect(l.clock.status).toBe('syncing');
    expect(l.clock.reference).toBe(s.aw.clientID);
    lt = 12;
    field('reference', 1008, pongs);
    await until(() => seen(l, s.aw.clientID)?.status === 'reference');
    await until(() => seen(s, l.aw.clientID)?.status === 'synced');
    expect(l.clock.reference).toBe(s.aw.clientID);
    expect(seen(s, l.aw.clientID)!.established).toBeGreaterThan(1008);
  });

  it('a lone peer becomes the reference after its grace period', async () => {
    const a = peer(0);
    start(a);
    expect(a.clock.status).toBe('alone');
    await until(() => a.clock.status === 'reference');
    expect(a.clock.offsetMs).toBe(0);
  });

  it('a newcomer adopts the running session clock, whatever its own skew', async () => {
    const a = peer(0);
    start(a);
    await until(() => a.clock.status === 'reference');
    // The newcomer's clock is 5 s behind: it must not take the reference.
    const b = peer(-5000);
    start(b);
    link(a, b, 2);
    await until(() => b.clock.status === 'synced' && b.clock.samples >= 4);
    expect(b.clock.reference).toBe(a.aw.clientID);
    expect(a.clock.status).toBe('reference');
    expect(Math.abs(b.clock.offsetMs - 5000)).toBeLessThan(3);
    expect(Math.abs(disagreement(a, b))).toBeLessThan(3);
  });

  it('three peers agree; when the reference leaves the session time runs on without a jump', async () => {
    const a = peer(0);
    start(a);
    await until(() => a.clock.status === 'reference');
    const b = peer(1234.5),
      c = peer(-777);
    start(b);
    start(c);
    const cutAB = link(a, b, 1);
    const cutAC = link(a, c, 1);
    link(b, c, 1);
    await until(() => b.clock.status === 'synced' && c.clock.status === 'synced');
    await until(() => b.clock.samples >= 6 && c.clock.samples >= 6);
    expect(Math.abs(disagreement(b, c))).toBeLessThan(3);
    const before = { b: b.clock.now() - performance.now(), c: c.clock.now() - performance.now() };
    cutAB();
    cutAC();
    a.clock.destroy();
    // The longer-established of b and c takes over and keeps its offset: no jump.
    await until(() => b.clock.status === 'reference' || c.clock.status === 'reference');
    const [ref, other] = b.clock.status === 'reference' ? [b, c] : [c, b];
    const was = ref === b ? before.b : before.c;
    expect(Math.abs(ref.clock.now() - performance.now() - was)).toBeLessThan(0.5);
    await until(() => other.clock.reference === ref.aw.clientID && other.clock.status === 'synced');
    // Agreement after the new burst's best-of, not its first sample's (good to half its trip).
    await until(() => other.clock.samples >= 4);
    expect(other.clock.reference).toBe(ref.aw.clientID);
    expect(Math.abs(disagreement(b, c))).toBeLessThan(3);
  });

  it('hostile clock fields are ignored, not trusted', async () => {
    const a = peer(0);
    start(a);
    const b = peer(0);
    link(a, b, 1);
    // b never runs a clock; it publishes garbage.
    for (const junk of [
      { status: 'reference', established: Number.NEGATIVE_INFINITY },
      { status: 'reference', established: 'x' },
      { status: 'reference', established: null },
      { status: 'zzz', established: 0 },
      {
        status: 'synced',
        established: 1,
        pongs: { [a.aw.clientID]: { seq: 1, t0: 'a', t1: null } },
      },
      null,
    ])
      b.aw.setLocalStateField('clock', junk);
    await until(() => a.clock.status === 'reference');
    expect(Number.isFinite(a.clock.now())).toBe(true);
    expect(a.clock.offsetMs).toBe(0);
  });
});
