/**
 * The blind relay past one process (issue: relay rooms on Redis): a real redis-server and three
 * real relay processes (`npm run signaling -- --redis …`, tests/support/relayCluster.ts), members
 * in Node through the app's own relay provider and sealing. Members on different processes sync;
 * a late joiner with nobody online catches up from the room's stream, where a read-key holder's
 * junk never lands; an editor compacts a long stream and a later joiner still gets everything.
 * What Redis holds is ciphertext under derived room names. The failures (a relay process killed,
 * Redis stopped) are relayRedisFailover.test.ts.
 */
import { once } from 'node:events';
import { beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { Redis } from 'ioredis';
import * as Y from 'yjs';
import { readScene, setOccluder, setPlayback } from '../../app/shared/scene/sceneDoc.ts';
import {
  inviteFragment,
  inviteKeys,
  MAX_RELAYS,
  newInvite,
  parseInvite,
  viewerInvite,
} from '../../app/shared/scene/invite.ts';
import { createFrameCodec } from '../../app/shared/trust/frames.ts';
import {
  RELAY_PROTOCOLS,
  signedSnapshotFrame,
  snapshotFrame,
  snapshotSignedBytes,
} from '../../app/shared/trust/relayControl.ts';
import type { SignalingProcess } from '../support/signaling.ts';
import { eventually, until, type RelayMember } from '../support/relayClient.ts';
import {
  at,
  comment,
  comments,
  health,
  syncUpdate,
  useRelayCluster,
} from '../support/relayCluster.ts';

const cluster = useRelayCluster();
const { join } = cluster;
let A: SignalingProcess, B: SignalingProcess, C: SignalingProcess;
let db: Redis;
beforeAll(() => void ({ A, B, C, db } = cluster));

describe('invites name the relays to fail over to', () => {
  it('round-trip the list, check each URL, and cap it', async () => {
    const i = await newInvite('ws://127.0.0.1:1', null, ['ws://127.0.0.1:2', 'ws://localhost:3']);
    const back = parseInvite(inviteFragment(i))!;
    expect(back.relays).toEqual(['ws://127.0.0.1:2', 'ws://localhost:3']);
    expect(parseInvite(inviteFragment({ ...i, relays: [] }))!.relays).toBeUndefined();
    expect(() => parseInvite(inviteFragment(i) + '&relay=ws://example.org:9')).toThrow(
      /a remote server must be wss:\/\//,
    );
    const many = inviteFragment(i) + '&relay=wss://a.example'.repeat(MAX_RELAYS);
    expect(() => parseInvite(many)).toThrow(/relays, at most 8/);
  });
});

describe('relay rooms on Redis', () => {
  it('members on different relay processes sync, and each sees the room’s member count', async () => {
    const invite = await newInvite(A.url);
    const a = await join(at(invite, A));
    const b = await join(at(invite, B));
    await until(() => a.members() === 2 && b.members() === 2, 15_000, 'counts of 2');
    setOccluder(a.doc, { visible: true, position: [3, 4, 5] }, 'a');
    await until(() => readScene(b.doc).state.occluder.visible, 15_000, 'occluder on B');
    setPlayback(b.doc, { bpm: 97 }, 'b');
    await until(() => readScene(a.doc).state.playback.bpm === 97, 15_000, 'bpm on A');
    const c = await join(at(viewerInvite(invite), C));
    await until(() => [a, b, c].every((m) => m.members() === 3), 15_000, 'counts of 3');
    await until(() => readScene(c.doc).state.playback.bpm === 97);
    // A snapshot that is not a sealed document frame closes its sender only.
    const room = (await inviteKeys(invite)).relayRoom;
    const bad = new WebSocket(`${B.url}/relay/${room}`);
    bad.on('error', () => undefined);
    await once(bad, 'open');
    bad.send(Buffer.from([0, 3, 1, 2, 3, 4]));
    const [code] = (await once(bad, 'close')) as [number];
    expect(code).toBe(1008);
    setPlayback(a.doc, { bpm: 98 }, 'a');
    await until(() => readScene(c.doc).state.playback.bpm === 98, 15_000, 'still working');
    expect([a, b, c].flatMap((m) => m.refused)).toEqual([]);
  });

  it('in a large room a viewer’s presence reaches the editors only; viewers drop each other’s unopened', async () => {
    const invite = await newInvite(A.url);
    const editor = await join(at(invite, A));
    const viewers: RelayMember[] = [];
    for (let i = 0; i < 10; i++)
      viewers.push(await join(at(viewerInvite(invite), [A, B, C][i % 3]!)));
    await until(
      () => [editor, ...viewers].every((m) => m.members() === 11),
      20_000,
      'counts of 11',
    );
    // A presence change after the room is large: sealed as audience presence.
    viewers[0]!.awareness.setLocalStateField('user', { name: 'Resident 0' });
    const named = (m: RelayMember) =>
      [...m.awareness.getStates().values()].some(
        (s) => (s as { user?: { name: string } }).user?.name === 'Resident 0',
      );
    await until(() => named(editor), 15_000, 'the editor sees the resident');
    // The editor's own change reaches every viewer (its presence is not audience presence)…
    editor.awareness.setLocalStateField('user', { name: 'Presenter' });
    await until(
      () =>
        viewers.every((v) =>
          [...v.awareness.getStates().values()].some(
            (s) => (s as { user?: { name: string } }).user?.name === 'Presenter',
          ),
        ),
      15_000,
      'every viewer sees the presenter',
    );
    // …and by then no other viewer has opened the resident's (same relay, same order).
    expect(viewers.slice(1).filter(named)).toEqual([]);
    // The viewers told their relays they take no audience presence: the relays kept the
    // others' renewals from them (here and from the other processes, over Redis).
    const skipped = await Promise.all(
      [A, B, C].map(async (s) => (await health(s)).relay.audienceSkipped),
    );
    expect(skipped.every((n) => n > 0)).toBe(true);
    expect([editor, ...viewers].flatMap((m) => m.refused)).toEqual([]);
    for (const v of viewers) v.leave();
  });

  it('an editor of an older build in a large room: viewers fall back to the presence it opens', async () => {
    const invite = await newInvite(A.url);
    const editor = await join(at(invite, A));
    const viewers: RelayMember[] = [];
    for (let i = 0; i < 9; i++)
      viewers.push(await join(at(viewerInvite(invite), [A, B, C][i % 3]!)));
    await until(() => editor.members() === 10, 20_000, 'a large room');
    // The older build, as the others see it: its presence lacks the protocol field, and it
    // refuses audience presence unopened as a kind it does not know (what that build did).
    const old = await join(at(invite, B), { olderBuild: true });
    await until(() => viewers.every((v) => v.members() === 11), 20_000, 'counts of 11');
    old.awareness.setLocalStateField('user', { name: 'Older presenter' });
    const sees = (m: RelayMember, name: string) =>
      [...m.awareness.getStates().values()].some(
        (s) => (s as { user?: { name: string } }).user?.name === name,
      );
    await until(() => viewers.every((v) => sees(v, 'Older presenter')), 15_000, 'viewers see it');
    // A viewer's presence now reaches the older editor, opened, and the new one too.
    viewers[4]!.awareness.setLocalStateField('user', { name: 'Resident 4' });
    await until(
      () => sees(old, 'Resident 4') && sees(editor, 'Resident 4'),
      15_000,
      'both editors',
    );
    expect(old.refused.filter((r) => /unknown frame kind/.test(r)).length).toBeLessThan(10);
    for (const v of viewers) v.leave();
  });

  it('only the session’s writer compacts: a viewer’s snapshot is refused, an older one replayed is ignored', async () => {
    const invite = await newInvite(A.url);
    const keys = await inviteKeys(invite);
    const room = keys.relayRoom;
    const a = await join(at(invite, A));
    // Past its catch-up (an editor with content then would post its state as a snapshot).
    await until(() => a.logs() > 0, 15_000, 'a caught up');
    for (let i = 0; i < 40; i++) comment(a.doc, `note ${i}`);
    const xlen = () => db.xlen(`atrium:log:${room}`);
    await eventually(async () => (await xlen()) >= 40, 15_000, 'the stream');
    const before = await xlen();
    /** A raw member socket; `logged()` resolves at the next stream-length frame the relay sends. */
    const socket = async (on: SignalingProcess) => {
      const ws = new WebSocket(`${on.url}/relay/${room}`);
      ws.on('error', () => undefined);
      const waiting: (() => void)[] = [];
      ws.on('message', (d: Buffer) => {
        if (d[0] === 0 && d[1] === 2) for (const ok of waiting.splice(0)) ok();
      });
      const logged = () => new Promise<void>((ok) => waiting.push(ok));
      const caughtUp = logged();
      await once(ws, 'open');
      await caughtUp; // the catch-up's end: what this socket sends next is taken after it
      return Object.assign(ws, { logged });
    };
    const editorCodec = createFrameCodec(keys);
    const sealed = (await editorCodec.seal(syncUpdate(a.doc)))!;
    // 1. A viewer (the read key, no write key) signs a snapshot with a key of its own: closed.
    const stranger = createFrameCodec(await inviteKeys(await newInvite(A.url)));
    const forged = snapshotSignedBytes(room, Date.now(), sealed);
    const v1 = await socket(B);
    v1.send(signedSnapshotFrame(forged.time, (await stranger.signForRelay(forged.bytes))!, sealed));
    const [code, reason] = (await once(v1, 'close')) as [number, Buffer];
    expect(code).toBe(1008);
    expect(reason.toString()).toBe('snapshot not signed by the session’s writer');
    // 2. An unsigned snapshot (an older build's kind) in a writer's room: closed, not kept. In an
    //    older build's room (its name carries no writer) nothing is kept: anyone can name one.
    const v2 = await socket(C);
    v2.send(snapshotFrame(sealed));
    const [code2, reason2] = (await once(v2, 'close')) as [number, Buffer];
    expect(`${code2} ${reason2.toString()}`).toBe('1008 snapshot not signed by the writer');
    expect(await xlen()).toBe(before);
    const olderRoom = room.slice(0, 22);
    const v2old = new WebSocket(`${C.url}/relay/${olderRoom}`);
    await once(v2old, 'open');
    v2old.send(snapshotFrame(sealed));
    // A sealed frame after it, on the same connection: once it is through, the snapshot was too.
    const probe = new WebSocket(`${C.url}/relay/${olderRoom}`);
    await once(probe, 'open');
    const through = new Promise<void>((ok) =>
      probe.on('message', (d: Buffer) => Buffer.from(d).equals(Buffer.from(sealed)) && ok()),
    );
    v2old.send(sealed);
    await through;
    expect(await db.exists(`atrium:log:${olderRoom}`, `atrium:snap:${olderRoom}`)).toBe(0);
    expect(v2old.readyState).toBe(WebSocket.OPEN);
    probe.close();
    v2old.close();
    // 3. The editor's own snapshot compacts.
    const b = await join(at(invite, B), { compact: { afterFrames: 20, connectedMs: 0 } });
    await until(() => comments(b.doc).length === 40, 15_000, 'b caught up');
    await eventually(async () => (await xlen()) < 20, 15_000, 'the stream trimmed');
    const held = await db.hget(`atrium:snap:${room}`, 't');
    // 4. An older snapshot of the writer's, replayed on a process that kept none: ignored.
    const old = snapshotSignedBytes(room, Number(held) - 60_000, sealed);
    const v3 = await socket(C);
    v3.send(signedSnapshotFrame(old.time, (await editorCodec.signForRelay(old.bytes))!, sealed));
    // The next keepalive's length query follows the replay's script on C's Redis connection.
    await v3.logged();
    expect(v3.readyState).toBe(WebSocket.OPEN);
    expect(await db.hget(`atrium:snap:${room}`, 't')).toBe(held);
    v3.close();
    a.leave();
    b.leave();
    const d = await join(at(viewerInvite(invite), A));
    await until(() => comments(d.doc).length === 40, 15_000, 'everything from the snapshot');
    expect([a, b, d].flatMap((m) => m.refused)).toEqual([]);
  });

  it('a late joiner catches up from the stream with nobody online; Redis holds only ciphertext', async () => {
    const invite = await newInvite(A.url);
    const room = (await inviteKeys(invite)).relayRoom;
    // One comment written offline (reaches the stream as the editor's state when it joins), five
    // while connected (each an update in the stream).
    const offline = new Y.Doc();
    comment(offline, 'written on the train');
    const a = await join(at(invite, A), { doc: offline });
    await until(() => a.p.wsconnected, 15_000, 'a connected');
    for (let i = 0; i < 5; i++) comment(a.doc, `written before the others came ${i}`);
    await eventually(async () => (await db.xlen(`atrium:log:${room}`)) >= 5, 15_000, 'the stream');
    // Junk document frames from a read-key holder, as an older build sends them (bare: the relay
    // cannot check them): passed on to a, which refuses them, and never kept in the stream.
    const junk = new WebSocket(`${A.url}/relay/${room}`, RELAY_PROTOCOLS[1]);
    await once(junk, 'open');
    const reader = await inviteKeys(viewerInvite(invite));
    const own = (await inviteKeys(await newInvite(A.url))).sign;
    const forger = createFrameCodec({ ...reader, sign: own, canWrite: true });
    const forged = (await forger.seal(syncUpdate(offline)))!;
    for (let i = 0; i < 20; i++) junk.send(forged);
    await until(() => a.refused.length === 20, 15_000, 'a refused the junk');
    expect(new Set(a.refused)).toEqual(new Set(['document update with a wrong signature']));
    junk.close();
    await eventually(
      async () => (await db.exists(`atrium:snap:${room}`)) === 1,
      15_000,
      'a’s state',
    );
    a.leave();
    const c = await join(at(viewerInvite(invite), C));
    await until(() => comments(c.doc).length === 6, 15_000, 'six comments from the stream');
    await until(() => c.members() === 1, 15_000, 'c alone: it was the stream, not a member');
    // Its whole catch-up opened (the stream's length follows it, in order): nothing refused.
    await until(() => c.logs() > 0, 15_000, 'c’s catch-up');
    expect(c.refused).toEqual([]);
    // Redis: the derived relay room names, never the invite's room id; no plaintext anywhere.
    const names = await db.keys('atrium:*');
    expect(names.some((k) => k.includes(invite.room))).toBe(false);
    expect(names).toContain(`atrium:log:${room}`);
    const raw = await db.xrangeBuffer(`atrium:log:${room}`, '-', '+');
    const bytes = Buffer.concat(raw.map(([, f]) => f[1]!));
    expect(bytes.includes(Buffer.from('written before'))).toBe(false);
    expect(bytes.includes(Buffer.from('Dr A'))).toBe(false);
  });

  it('an editor compacts a long stream into a sealed snapshot; a later joiner still gets everything', async () => {
    const invite = await newInvite(A.url);
    const room = (await inviteKeys(invite)).relayRoom;
    const a = await join(at(invite, A)); // default thresholds: never compacts within the test
    await until(() => a.p.wsconnected, 15_000, 'a connected');
    for (let i = 0; i < 60; i++) comment(a.doc, `note ${i}`);
    await eventually(async () => (await db.xlen(`atrium:log:${room}`)) >= 60, 15_000, 'the stream');
    // An editor told the stream is long (on join and at the keepalive) posts the snapshot.
    const b = await join(at(invite, B), { compact: { afterFrames: 20, connectedMs: 0 } });
    await until(() => comments(b.doc).length === 60, 15_000, 'b caught up');
    await eventually(
      async () => (await db.exists(`atrium:snap:${room}`)) === 1,
      15_000,
      'a snapshot',
    );
    await eventually(
      async () => (await db.xlen(`atrium:log:${room}`)) < 20,
      15_000,
      'the stream trimmed',
    );
    a.leave();
    b.leave();
    const d = await join(at(viewerInvite(invite), C));
    await until(
      () => comments(d.doc).length === 60,
      15_000,
      'the snapshot and the stream after it',
    );
    await until(() => d.members() === 1, 15_000, 'd alone: it was the stream, not a member');
    expect([a, b, d].flatMap((m) => m.refused)).toEqual([]);
  });
});
