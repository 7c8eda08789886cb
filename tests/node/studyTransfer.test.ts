/**
 * The study transfer protocol (app/shared/study/peerTransfer.ts) between exchanges joined by
 * in-process links, and through the real blind relay process with the app's sealing: a study
 * arrives verified against the invite's identity, phase 0 first; a peer that sends wrong bytes,
 * stalls or claims a study it does not serve is dropped and its files fetched elsewhere; a study
 * over the budget is refused before anything is fetched; malformed messages are counted.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import WebSocket from 'ws';
import { Awareness } from 'y-protocols/awareness';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { MANIFEST_FILE } from '../../app/shared/study/schema.ts';
import {
  createStudyExchange,
  createTransferKey,
  decodeTransfer,
  encodeTransfer,
  signTransfer,
  type StudyExchange,
} from '../../app/shared/study/peerTransfer.ts';
import { concat } from '../../app/shared/trust/bytes.ts';
import { STUDY_MESSAGE, createFrameCodec } from '../../app/shared/trust/frames.ts';
import {
  inviteFragment,
  inviteKeys,
  newInvite,
  parseInvite,
} from '../../app/shared/scene/invite.ts';
import {
  bindStudy,
  readStudyBinding,
  refuseOtherStudy,
} from '../../app/shared/scene/studyBinding.ts';
import { openSealedRelay, relayLink } from '../../app/renderer/collab/relayProvider.ts';
import type { SocketClass } from '../../app/shared/trust/sealedSocket.ts';
import { RELAY_STUDY_BYTES_PER_SECOND } from '../../app/shared/schema/limits.ts';
import { memoryPhantom, usGridAt } from '../support/smallPhantom.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';
import {
  fetchInto as fetchIntoPeer,
  keptWhole,
  mesh,
  type Peer,
} from '../support/transferPeers.ts';

let study: Study;

beforeAll(async () => {
  const { source } = await memoryPhantom({
    seed: 3,
    mrPhases: 4,
    usPhases: 2,
    mrGrid: centeredGrid([40, 36, 30], [4, 4, 5], [5, 8, 10]),
    usGrid: usGridAt([20, 22, 18], [8, 8, 8], [-70, 80, -30]),
  });
  study = await openStudy(source);
});

const fetchInto = (node: Peer, budget?: number) => fetchIntoPeer(node, study, budget);
async function expectWhole(kept: Map<string, Uint8Array>) {
  expect(await keptWhole(kept, study)).toBe(true);
}

describe('study transfer between peers', () => {
  it('fetches every file from two peers, verified, phase 0 first; the reader opens it', async () => {
    const [x, y, z] = mesh(3, (i) => ({ served: i > 0 ? study : null }));
    const { f, kept } = fetchInto(x!);
    const order: string[] = [];
    const source = {
      location: 'peers',
      read: async (p: string) => {
        const b = await f.read(p);
        order.push(p);
        return b;
      },
    };
    const opened = await openStudy(source);
    expect(opened.identity).toEqual(study.identity);
    const first = await opened.loadChunk('mr', 0);
    expect(first.length).toBe(study.manifest.chunks[0]!.rawBytes);
    await f.done;
    await expectWhole(kept);
    const st = x!.ex.status();
    expect(st.state).toBe('done');
    expect(st.bytesDone).toBe(study.identity.bytes);
    expect(st.peers).toBe(2);
    // Both served a share.
    expect(y!.ex.status().servedBytes).toBeGreaterThan(0);
    expect(z!.ex.status().servedBytes).toBeGreaterThan(0);
    expect(order[0]).toBe(MANIFEST_FILE);
  });

  it('drops a peer that sends wrong bytes and fetches its files elsewhere', async () => {
    const [x, , bad] = mesh(3, (i) => ({
      served: i > 0 ? study : null,
      tamper:
        i === 2
          ? (p, b) => {
              if (p === MANIFEST_FILE) return b;
              const c = b.slice();
              c[0]! ^= 1;
              return c;
            }
          : undefined,
    }));
    const { f, kept } = fetchInto(x!);
    await f.done;
    await expectWhole(kept);
    const st = x!.ex.status();
    expect(st.refusedFiles).toBeGreaterThanOrEqual(1);
    expect(st.dropped.map((d) => d.why).join()).toMatch(/do not match the manifest/);
    expect(bad!.ex.status().servedBytes).toBeGreaterThan(0);
  });

  it('drops a peer that stalls, and one that claims the study and then does not serve it', async () => {
    const [x, stall, liar, good] = mesh(4, (i) => ({ served: i > 0 ? study : null }));
    // The staller answers `who`, takes requests and never sends a piece.
    const orig = stall!.ex.receive.bind(stall!.ex);
    stall!.ex.receive = (link, m) => {
      if (decodeTransfer(m).m.op === 'get') return; // takes the request, sends nothing
      orig(link, m);
    };
    // The liar says it has the study and then refuses every file.
    const liarReceive = liar!.ex.receive.bind(liar!.ex);
    liar!.ex.receive = (link, m) => {
      const { m: msg } = decodeTransfer(m);
      // Signed in the liar's own tag: its own refusal, which it is dropped for.
      if (msg.op === 'get')
        return void liar!.ex.key
          .then((k) => signTransfer(k, { op: 'nack', to: msg.from, req: msg.req, why: 'gone' }))
          .then((wire) => link.send(wire));
      liarReceive(link, m);
    };
    const { f, kept } = fetchInto(x!);
    await f.done;
    await expectWhole(kept);
    const why = x!.ex
      .status()
      .dropped.map((d) => d.why)
      .join(' | ');
    expect(why).toMatch(/stalled/);
    expect(why).toMatch(/claimed the study, then: gone/);
    expect(good!.ex.status().servedBytes).toBeGreaterThan(0);
  });

  it('a peer that declines is counted, not used', async () => {
    const [x, y, z] = mesh(3, (i) => ({ served: i > 0 ? study : null }));
    y!.serving = false;
    const { f } = fetchInto(x!);
    await f.done;
    expect(x!.ex.status().declined).toBe(1);
    expect(y!.ex.status().servedBytes).toBe(0);
    expect(z!.ex.status().servedBytes).toBeGreaterThan(0);
  });

  it('refuses a study over the budget before anything is fetched', async () => {
    const [x, y] = mesh(2, (i) => ({ served: i > 0 ? study : null }));
    const { f } = fetchInto(x!, study.identity.bytes - 1);
    await expect(f.manifest).rejects.toThrow(/over this window’s .* budget/);
    expect(x!.ex.status().state).toBe('refused');
    expect(y!.ex.status().servedBytes).toBe(0);
  });

  it('counts malformed and oversized messages and goes on', async () => {
    const [x] = mesh(2, (i) => ({ served: i > 0 ? study : null }));
    const link = x!.links[0]!;
    const k = await createTransferKey();
    const to = (await x!.ex.key).tag;
    const signed = async (body: Uint8Array) => concat(body, await k.sign(body));
    const who = encodeTransfer({ op: 'who', from: k.tag, study: 'a'.repeat(64) });
    for (const m of [
      new Uint8Array([STUDY_MESSAGE]),
      await signed(Uint8Array.of(STUDY_MESSAGE, 9, 1, 65)),
      await signed(concat(who, Uint8Array.of(0))),
      // A tag that is not a key's (too short).
      await signed(encodeTransfer({ op: 'who', from: 'x', study: 'a'.repeat(64) })),
      await signTransfer(k, {
        op: 'piece',
        to,
        req: 1,
        offset: 0,
        total: 10,
        bytes: new Uint8Array(11),
      }),
    ])
      x!.ex.receive(link, m);
    expect(x!.ex.status().malformed).toBe(5);
    const { f } = fetchInto(x!);
    await f.done;
    // The honest peer's own messages all verify.
    expect(x!.ex.status().forged).toBe(0);
  });
});

describe('study transfer through the blind relay', () => {
  let signaling: SignalingProcess;
  beforeAll(async () => {
    signaling = await startSignalingProcess();
  });
  afterAll(() => signaling?.stop());

  it('arrives sealed, paced under the relay’s rate, verified', async () => {
    const invite = await newInvite(signaling.url, study.identity);
    const keys = await inviteKeys(invite);
    const member = (served: Study | null) => {
      const doc = new Y.Doc();
      const awareness = new Awareness(doc);
      let ex: StudyExchange | null = null;
      const relay = openSealedRelay({
        url: `${signaling.url}/relay`,
        keys,
        codec: createFrameCodec(keys),
        doc,
        awareness,
        reject: () => undefined,
        members: () => ex?.linksChanged(),
        study: (m) => ex?.receive(link, m),
        WebSocket: WebSocket as unknown as SocketClass,
      });
      const link = relayLink(() => relay, RELAY_STUDY_BYTES_PER_SECOND);
      ex = createStudyExchange({
        links: () => (relay.wsconnected ? [link] : []),
        served: () =>
          served && {
            identity: served.identity,
            files: served.manifest.chunks.map((c) => c.file),
            read: (p) => served.readFile(p),
          },
        serving: () => true,
        askEveryMs: 200,
      });
      relay.on('status', () => ex?.linksChanged());
      return { ex, relay, doc };
    };
    const server = member(study);
    const client = member(null);
    const kept = new Map<string, Uint8Array>();
    const t0 = Date.now();
    const f = client.ex.fetch({
      want: study.identity,
      budgetBytes: 1e9,
      kept: async () => null,
      keep: async (p, b) => void kept.set(p, b),
    });
    await f.done;
    await expectWhole(kept);
    expect(client.ex.status().dropped).toEqual([]);
    expect(server.ex.status().servedBytes).toBe(study.identity.bytes);
    // Paced: no faster than the study's share of the relay's rate, after a half-second burst.
    const seconds = (Date.now() - t0) / 1000;
    expect(study.identity.bytes).toBeLessThan(RELAY_STUDY_BYTES_PER_SECOND * (seconds + 0.5) * 1.1);
    for (const m of [server, client]) {
      m.relay.destroy();
      m.ex.dispose();
    }
  }, 60_000);
});

describe('the session names its study', () => {
  it('an invite carries the study identity, and a malformed one is refused', async () => {
    const inv = await newInvite('ws://127.0.0.1:4444', study.identity);
    const back = parseInvite(inviteFragment(inv));
    expect(back?.study).toEqual(study.identity);
    expect(parseInvite(inviteFragment({ ...inv, study: null }))?.study).toBeNull();
    const bad = inviteFragment(inv).replace(/study=[0-9a-f]+/, 'study=abc');
    expect(() => parseInvite(bad)).toThrow(/study identity is malformed/);
  });

  it('a document bound to another study is refused whole; the same study merges', () => {
    const doc = new Y.Doc();
    bindStudy(doc, study.identity, null);
    doc.getMap('occluder').set('visible', true);
    const update = Y.encodeStateAsUpdate(doc);
    expect(readStudyBinding(doc)).toEqual(study.identity);
    expect(refuseOtherStudy(update, study.identity.id)).toBeNull();
    expect(refuseOtherStudy(update, 'f'.repeat(64))).toMatch(/update for another study/);
    // Binding is first-writer-wins: a second bind does not move the document to another study.
    bindStudy(doc, { id: 'e'.repeat(64), bytes: 1 }, null);
    expect(readStudyBinding(doc)?.id).toBe(study.identity.id);
  });
});
