/**
 * The trust layer (app/shared/trust) through Node's WebCrypto: invites with editor and viewer
 * keys, sealed frames that open only with the room's keys, in their room and kind, updates that
 * must carry the write key's signature, a viewer that cannot send updates, presence from a viewer
 * without what steers others (drag, presenting, editor role, clock authority), no frame speaking
 * for this window or for an editor's client id, a cap on the client ids unsigned presence adds.
 */
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import * as encoding from 'lib0/encoding';
import * as decoding from 'lib0/decoding';
import { applyAwarenessUpdate, Awareness, encodeAwarenessUpdate } from 'y-protocols/awareness';
import {
  checkSignalUrl,
  inviteFragment,
  inviteKeys,
  newInvite,
  parseInvite,
  roleOf,
  viewerInvite,
} from '../../app/shared/scene/invite.ts';
import {
  createFrameCodec,
  FRAME_OVERHEAD,
  kindOf,
  MAX_UNSIGNED_CLIENTS,
} from '../../app/shared/trust/frames.ts';
import { FRAME_KINDS } from '../../app/shared/trust/keys.ts';
import { utf8 } from '../../app/shared/trust/bytes.ts';
import {
  commentIdFor,
  newIdentity,
  signComment,
  verifyComment,
} from '../../app/shared/trust/authorship.ts';
import { cleanName } from '../../app/shared/schema/fields.ts';
import { nameHeldByAnother, nameHolders, nameKey } from '../../app/shared/trust/nameBinding.ts';
import { readPresence } from '../../app/shared/scene/presence.ts';
import { plainComment } from '../support/comments.ts';

const syncMsg = (step: number, payload: Uint8Array) => {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 0);
  encoding.writeVarUint(e, step);
  encoding.writeVarUint8Array(e, payload);
  return encoding.toUint8Array(e);
};
const update = () => {
  const d = new Y.Doc();
  d.getMap('occluder').set('waistMm', 38);
  return syncMsg(2, Y.encodeStateAsUpdate(d));
};
const awarenessMsg = (state: Record<string, unknown>) => {
  const a = new Awareness(new Y.Doc());
  a.setLocalState(state);
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 1);
  encoding.writeVarUint8Array(e, encodeAwarenessUpdate(a, [a.clientID]));
  return encoding.toUint8Array(e);
};
const contains = (hay: Uint8Array, needle: Uint8Array) =>
  Buffer.from(hay).indexOf(Buffer.from(needle)) >= 0;

describe('invites', () => {
  it('an editor link carries the write key, its viewer link only the public half', async () => {
    const editor = await newInvite('ws://127.0.0.1:4444');
    const viewer = viewerInvite(editor);
    expect(roleOf(editor)).toBe('editor');
    expect(roleOf(viewer)).toBe('viewer');
    expect(parseInvite(inviteFragment(editor))).toEqual(editor);
    expect(parseInvite(inviteFragment(viewer))).toEqual(viewer);
    expect(inviteFragment(viewer)).not.toContain('write=');
    expect(inviteFragment(viewer)).not.toContain(editor.write!);
    const ek = await inviteKeys(editor);
    const vk = await inviteKeys(viewer);
    expect(ek.canWrite).toBe(true);
    expect(vk.canWrite).toBe(false);
    // The relay room is derived from the read key: neither the room id nor guessable from it.
    expect(ek.relayRoom).toBe(vk.relayRoom);
    expect(ek.relayRoom).not.toBe(editor.room);
    const other = await inviteKeys({
      ...editor,
      secret: (await newInvite('ws://127.0.0.1:1')).secret,
    });
    expect(other.relayRoom).not.toBe(ek.relayRoom);
  });

  it('refuses links from older versions, stitched links and plain ws:// off loopback', async () => {
    const a = await newInvite('ws://127.0.0.1:4444');
    const b = await newInvite('ws://127.0.0.1:4444');
    expect(() => parseInvite(`room=${a.room}&key=${a.secret}&signal=ws://127.0.0.1:4444`)).toThrow(
      /write key is missing/,
    );
    await expect(inviteKeys({ ...a, write: b.write })).rejects.toThrow(/does not belong/);
    expect(() => checkSignalUrl('ws://signal.example.org')).toThrow(/must be wss/);
    expect(checkSignalUrl('wss://signal.example.org/')).toBe('wss://signal.example.org');
    expect(checkSignalUrl('ws://localhost:4444')).toBe('ws://localhost:4444');
  });
});

describe('sealed frames', () => {
  it('seal every kind; open only with the room’s keys; no plaintext on the wire', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const editor = createFrameCodec(await inviteKeys(inv));
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const stranger = createFrameCodec(await inviteKeys(await newInvite('ws://127.0.0.1:4444')));
    const secretText = utf8('Dr Secret: rim deficient');
    const awareness = awarenessMsg({
      user: { name: 'Dr Secret: rim deficient', color: '#ffffff' },
    });
    const messages = [
      syncMsg(0, Y.encodeStateVector(new Y.Doc())),
      update(),
      awareness,
      Uint8Array.of(3),
    ];
    for (const m of messages) {
      const f = (await editor.seal(m))!;
      expect(f.length).toBeGreaterThanOrEqual(m.length + FRAME_OVERHEAD);
      expect(contains(f, secretText)).toBe(false);
      const opened = await viewer.open(f);
      expect(opened.ok).toBe(true);
      if (opened.ok) expect(kindOf(opened.message)).toBe(kindOf(m));
      const refused = await stranger.open(f);
      expect(refused).toEqual({ ok: false, error: expect.stringMatching(/does not open/) });
    }
    // Two seals of one message differ (fresh nonces).
    const m = update();
    expect(Buffer.from((await editor.seal(m))!).equals(Buffer.from((await editor.seal(m))!))).toBe(
      false,
    );
  });

  it('a frame moved to another kind, flipped or truncated does not open', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const c = createFrameCodec(await inviteKeys(inv));
    const f = (await c.seal(update()))!;
    const relabeled = f.slice();
    relabeled[1] = FRAME_KINDS.awareness;
    expect((await c.open(relabeled)).ok).toBe(false);
    const flipped = f.slice();
    flipped[flipped.length - 1]! ^= 1;
    expect((await c.open(flipped)).ok).toBe(false);
    expect((await c.open(f.slice(0, 20))).ok).toBe(false);
    expect((await c.open(Uint8Array.of(9, 9, 9))).ok).toBe(false);
  });

  it('a viewer cannot send updates; an update without the write key’s signature is refused', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const editor = createFrameCodec(await inviteKeys(inv));
    expect(await viewer.seal(update())).toBeNull();
    expect(await viewer.seal(syncMsg(0, Y.encodeStateVector(new Y.Doc())))).not.toBeNull();
    // A forger who holds the read key but not the write key: a sealed, unsigned update, and
    // one signed by a key of its own.
    const forged = await inviteKeys({ ...viewerInvite(inv), write: null });
    const forger = createFrameCodec({
      ...forged,
      canWrite: true,
      sign: (await inviteKeys(await newInvite('ws://127.0.0.1:1'))).sign,
    });
    const unsigned = createFrameCodec({ ...forged, canWrite: true, sign: null });
    expect(await unsigned.seal(update())).toBeNull();
    const wrong = (await forger.seal(update()))!;
    expect(await editor.open(wrong)).toEqual({
      ok: false,
      error: 'document update with a wrong signature',
    });
    const good = (await editor.seal(update()))!;
    const opened = await viewer.open(good);
    expect(opened.ok && opened.signed).toBe(true);
  });

  it('a viewer’s presence arrives without its device drag; an editor’s keeps it', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const editor = createFrameCodec(await inviteKeys(inv));
    const state = {
      user: { name: 'V', color: '#123456' },
      drag: { position: [1, 2, 3], rotation: [0, 0, 0, 1] },
    };
    const fromViewer = await editor.open((await viewer.seal(awarenessMsg(state)))!);
    const fromEditor = await viewer.open((await editor.seal(awarenessMsg(state)))!);
    expect(fromViewer.ok && fromEditor.ok).toBe(true);
    const text = (o: typeof fromViewer) => (o.ok ? Buffer.from(o.message).toString('latin1') : '');
    expect(text(fromViewer)).toContain('"name":"V"');
    expect(text(fromViewer)).toContain('"drag":null');
    expect(text(fromEditor)).toContain('"position":[1,2,3]');
  });
});

describe('presence: a viewer steers no one (frames.ts presencePolicy)', () => {
  /** An awareness message of several states, as y-protocols encodes one (id, clock, JSON). */
  const statesMsg = (states: [number, number, unknown][]) => {
    const inner = encoding.createEncoder();
    encoding.writeVarUint(inner, states.length);
    for (const [id, clock, st] of states) {
      encoding.writeVarUint(inner, id);
      encoding.writeVarUint(inner, clock);
      encoding.writeVarString(inner, JSON.stringify(st));
    }
    const e = encoding.createEncoder();
    encoding.writeVarUint(e, 1);
    encoding.writeVarUint8Array(e, encoding.toUint8Array(inner));
    return encoding.toUint8Array(e);
  };
  /** The states an opened awareness message carries, applied as y-protocols applies them. */
  const empty = () => {
    const a = new Awareness(new Y.Doc());
    a.setLocalState(null); // only what the message carries
    return a;
  };
  const applied = (message: Uint8Array, into = empty()) => {
    const d = decoding.createDecoder(message);
    decoding.readVarUint(d);
    applyAwarenessUpdate(into, decoding.readVarUint8Array(d), 'test');
    return into;
  };
  const claim = {
    user: { name: 'Dr Mallory', color: '#123456' },
    role: 'editor',
    presenting: true,
    drag: { position: [1, 2, 3], rotation: [0, 0, 0, 1] },
    clock: {
      status: 'reference',
      established: -1e15,
      ping: { to: 7, seq: 1, t0: 5 },
      pongs: { '7': { seq: 1, t0: 5, t1: 9e12, t2: 9e12 } },
    },
  };

  it("a viewer's presence loses the drag, presenting, the editor role and the clock's authority; an editor's keeps them", async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const editor = createFrameCodec(await inviteKeys(inv));
    const other = createFrameCodec(await inviteKeys(inv));
    const fromViewer = await editor.open((await viewer.seal(statesMsg([[5, 3, claim]])))!);
    const fromEditor = await other.open((await editor.seal(statesMsg([[6, 3, claim]])))!);
    expect(fromViewer.ok && !fromViewer.signed && fromEditor.ok && fromEditor.signed).toBe(true);
    const v = applied((fromViewer as { message: Uint8Array }).message)
      .getStates()
      .get(5);
    expect(v).toEqual({
      user: claim.user,
      presenting: false,
      drag: null,
      // It may ping (its own view syncs); it is no reference and answers no one.
      clock: { status: 'syncing', established: null, ping: claim.clock.ping, pongs: {} },
    });
    expect(readPresence(v)!.editor).toBe(false);
    const e = applied((fromEditor as { message: Uint8Array }).message)
      .getStates()
      .get(6);
    expect(e).toEqual(claim);
    expect(readPresence(e)!.editor).toBe(true);
  });

  it("no frame speaks for this window, and an editor's client id is not a viewer's to claim", async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const me = new Awareness(new Y.Doc());
    me.setLocalState({ user: { name: 'Dr Able', color: '#00aa00' }, role: 'editor' });
    const mine = createFrameCodec(await inviteKeys(inv), { self: () => me.clientID });
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const editor = createFrameCodec(await inviteKeys(inv));
    // The editor Baker (client 41) is seen, signed; then a viewer claims 41 and this window's id.
    const baker = { user: { name: 'Dr Baker', color: '#0000aa' }, role: 'editor' };
    const seen = await mine.open((await editor.seal(statesMsg([[41, 2, baker]])))!);
    expect(seen.ok && seen.signed).toBe(true);
    for (const sender of [viewer, editor]) {
      const o = await mine.open(
        (await sender.seal(
          statesMsg([
            [me.clientID, 999, claim],
            [41, 999, claim],
          ]),
        ))!,
      );
      expect(o.ok).toBe(true);
      const states = applied((o as { message: Uint8Array }).message).getStates();
      expect(states.has(me.clientID)).toBe(false);
      // The viewer's claim on 41 is dropped; an editor's own signed word on it is an editor's.
      expect(states.has(41)).toBe(sender === editor);
    }
    // Applied to this window's awareness, nothing a frame says changes this window's state.
    const o = await mine.open((await viewer.seal(statesMsg([[me.clientID, 999, claim]])))!);
    applied((o as { message: Uint8Array }).message, me);
    expect(readPresence(me.getLocalState())!.user.name).toBe('Dr Able');
  });

  it('past MAX_UNSIGNED_CLIENTS, new client ids from unsigned presence are dropped', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444');
    const editor = createFrameCodec(await inviteKeys(inv));
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(inv)));
    const fakes = Array.from(
      { length: 2000 },
      (_, i) =>
        [1000 + i, 1, { user: { name: `Fake ${i}`, color: '#111111' } }] as [
          number,
          number,
          unknown,
        ],
    );
    const o = await editor.open((await viewer.seal(statesMsg(fakes)))!);
    const states = applied((o as { message: Uint8Array }).message).getStates();
    expect(states.size).toBe(MAX_UNSIGNED_CLIENTS);
    // The ids already taken stay updatable; no new one is taken.
    const again = await editor.open(
      (await viewer.seal(
        statesMsg([
          [1000, 2, { user: { name: 'Renamed', color: '#111111' } }],
          [9999, 1, {}],
        ]),
      ))!,
    );
    const later = applied((again as { message: Uint8Array }).message).getStates();
    expect([...later.keys()]).toEqual([1000]);
  });
});

describe('names bound to keys (nameBinding.ts)', () => {
  const c = (id: string, author: string, authorKey: string, time: number) => ({
    id,
    author,
    authorKey,
    time,
  });
  it('the earliest key under a name holds it; another key under it, in any spelling, is named', () => {
    const comments = [
      c('b1', 'Dr Able', 'KEY-MALLORY', 2000),
      c('a1', 'Dr Able', 'KEY-ABLE', 1000),
      c('a2', 'Dr Able', 'KEY-ABLE', 3000),
      c('m1', ' DR  ABLE\u202e', 'KEY-MALLORY', 4000), // case, blanks, a bidi override
      c('m2', 'Ｄｒ Able', 'KEY-MALLORY', 5000), // full-width letters (NFKC)
      c('z1', 'Dr Zed', 'KEY-MALLORY', 6000),
    ];
    const holders = nameHolders(comments);
    expect(holders.get(nameKey('Dr Able'))).toBe('KEY-ABLE');
    for (const x of comments)
      expect(nameHeldByAnother(x, holders), x.id).toBe(
        x.authorKey === 'KEY-MALLORY' && x.id !== 'z1' ? 'KEY-ABLE' : null,
      );
    // The same time: the smaller id holds it, on every peer alike.
    const tie = nameHolders([c('y', 'Dr Tie', 'K2', 7), c('x', 'Dr Tie', 'K1', 7)]);
    expect(tie.get(nameKey('Dr Tie'))).toBe('K1');
  });
});

describe('signed authorship', () => {
  const base = {
    author: 'Dr Able',
    text: 'Aortic rim 4 mm',
    time: 1,
    phase: 3,
    anchor: [1, 2, 3] as [number, number, number],
    camera: null,
    parent: null,
  };
  it('a comment verifies under its author’s key; edits, key swaps and strays do not', async () => {
    const me = await newIdentity();
    const other = await newIdentity();
    const id = await commentIdFor(me.publicKey);
    const c = await signComment(me, id, base);
    expect(await verifyComment(id, c)).toBe('verified');
    expect(await verifyComment(id, { ...c, text: 'Aortic rim 9 mm' })).toBe('forged');
    expect(await verifyComment(id, { ...c, phase: 4 })).toBe('forged');
    // Re-signed by someone else under the same id: the id's key tag no longer matches.
    const stolen = await signComment(other, id, { ...base, text: 'Aortic rim 9 mm' });
    expect(await verifyComment(id, stolen)).toBe('forged');
    // Moved to another id.
    expect(await verifyComment(await commentIdFor(me.publicKey), c)).toBe('forged');
    expect(await verifyComment(id, { ...c, sig: null })).toBe('forged');
    expect(
      await verifyComment(id, {
        ...base,
        status: 'open',
        edited: null,
        authorKey: null,
        sig: null,
      }),
    ).toBe('unsigned');
    // An edit, a resolution and a deletion are new versions only the author's key can sign.
    const edited = await signComment(me, id, { ...base, text: 'Rim 4 mm', edited: 5 });
    expect(await verifyComment(id, edited)).toBe('verified');
    expect(await verifyComment(id, { ...edited, status: 'deleted' })).toBe('forged');
    const gone = await signComment(me, id, { ...base, text: '(deleted)', status: 'deleted' });
    expect(await verifyComment(id, gone)).toBe('verified');
    expect(
      await verifyComment(id, await signComment(other, id, { ...base, status: 'deleted' })),
    ).toBe('forged');
  });

  it('a comment signed before edits existed (v1) still verifies, and only as it was', async () => {
    const me = await newIdentity();
    const id = await commentIdFor(me.publicKey);
    const c = { ...plainComment('Dr A', 'Rim'), authorKey: me.publicKey };
    const v1 = new TextEncoder().encode(
      JSON.stringify([
        'atrium/v1 comment',
        id,
        c.author,
        c.text,
        c.time,
        c.phase,
        c.anchor,
        c.camera,
        c.parent,
        c.authorKey,
      ]),
    );
    const sig = new Uint8Array(await crypto.subtle.sign('Ed25519', me.sign, v1));
    const b64 = Buffer.from(sig).toString('base64url');
    const old = { ...c, status: 'open' as const, edited: null, sig: b64 };
    expect(await verifyComment(id, old)).toBe('verified');
    expect(await verifyComment(id, { ...old, status: 'deleted' })).toBe('forged');
  });

  it('names lose the characters that reorder or hide text', () => {
    expect(cleanName('Dr \u202Eelba\u202C')).toBe('Dr elba');
    expect(cleanName('\u2066Dr Able\u2069\u200f')).toBe('Dr Able');
    expect(cleanName('Dr\u0000 Baker\u0007')).toBe('Dr Baker');
    expect(readPresence({ user: { name: '\u202E\u202D', color: '#123456' } })).toBeNull();
  });
});
