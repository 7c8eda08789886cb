/**
 * Study transfer impersonation (issue 33, item 6: a forged nack or piece in an honest provider's
 * tag on the relay dropped it, and the transfer stuck at 0 of 19). On a broadcast link, as the
 * relay is, a member that reads every message speaks in the honest provider's tag — a nack, a
 * piece of the right size with wrong bytes, a `have` that declines — and in the fetcher's (a
 * `get` for another file under a request in flight), and replays both sides' own signed
 * messages: every forgery is refused and counted, the honest provider is not dropped and serves
 * each file once, and the study arrives whole. A member speaking in its own tag with wrong bytes
 * is dropped.
 */
import { beforeAll, describe, expect, it } from 'vitest';
import { centeredGrid } from '../../app/shared/phantom/phantom.ts';
import { openStudy, type Study } from '../../app/shared/study/reader.ts';
import { MANIFEST_FILE } from '../../app/shared/study/schema.ts';
import {
  createTransferKey,
  decodeTransfer,
  encodeTransfer,
  type TransferKey,
  type TransferMessage,
  type TransferStatus,
} from '../../app/shared/study/peerTransfer.ts';
import { PIECE_BYTES } from '../../app/shared/study/transferProtocol.ts';
import { concat } from '../../app/shared/trust/bytes.ts';
import { memoryPhantom, usGridAt } from '../support/smallPhantom.ts';
import { fetchInto, hub, keptWhole, type Hub } from '../support/transferPeers.ts';

let study: Study;
let manifestBytes: number;

beforeAll(async () => {
  const { source } = await memoryPhantom({
    seed: 5,
    mrPhases: 2,
    usPhases: 1,
    // MR chunks of several pieces each (about 290 KB), so that pieces are forged and replayed mid-file.
    mrGrid: centeredGrid([80, 72, 60], [2, 2, 2.5], [5, 8, 10]),
    usGrid: usGridAt([20, 22, 18], [8, 8, 8], [-70, 80, -30]),
  });
  study = await openStudy(source);
  manifestBytes = (await study.readFile(MANIFEST_FILE)).length;
});

/** A stall is not what these tests are about: long enough for a loaded CI machine. */
const STALL_MS = 5000;

/** The transfer done, or a failure that says where it stood. */
async function settled(done: Promise<void>, status: () => TransferStatus, ms = 30_000) {
  let timer: ReturnType<typeof setTimeout> | undefined;
  const late = new Promise<never>((_, fail) => {
    timer = setTimeout(() => fail(new Error(`not done: ${JSON.stringify(status())}`)), ms);
  });
  try {
    await Promise.race([done, late]);
  } finally {
    clearTimeout(timer);
  }
}

/**
 * A member of the hub that speaks in others' tags (signing with its own key, the only one it
 * has) and replays what they sign; counts what it forged, by addressee.
 */
function impersonator(h: Hub, key: TransferKey, honest: string, fetcher: string) {
  const forged = { toFetcher: 0, toHonest: 0, replayed: 0 };
  const send = h.join({ hear });
  function forge(m: TransferMessage) {
    const body = encodeTransfer(m);
    if (m.op !== 'who' && m.to === fetcher) forged.toFetcher++;
    else forged.toHonest++;
    void key.sign(body).then((sig) => send(concat(body, sig)));
  }
  function hear(wire: Uint8Array) {
    const { m } = decodeTransfer(wire);
    if (m.from === fetcher && m.op === 'who')
      forge({ op: 'have', from: honest, to: fetcher, study: m.study, serving: false });
    if (m.from === fetcher && m.op === 'get' && m.to === honest) {
      const total = m.file === -1 ? manifestBytes : study.manifest.chunks[m.file]!.bytes;
      const wrong = new Uint8Array(Math.min(total, PIECE_BYTES)).fill(7);
      // (b) the first piece, of the right size, with wrong bytes, ahead of the provider's own.
      forge({ op: 'piece', from: honest, to: fetcher, req: m.req, offset: 0, total, bytes: wrong });
      // (a) a refusal, in the honest provider's tag.
      forge({ op: 'nack', from: honest, to: fetcher, req: m.req, why: 'gone' });
      // Another file under the same request, in the fetcher's tag.
      const other = m.file === 0 ? 1 : 0;
      forge({ op: 'get', from: fetcher, to: honest, study: m.study, req: m.req, file: other });
      // The fetcher's own signed request, again.
      send(wire);
      forged.replayed++;
    }
    if (m.from === honest && m.op === 'piece') {
      send(wire); // the provider's own signed piece, again
      forged.replayed++;
      // The next piece, with wrong bytes, ahead of the provider's own.
      const offset = m.offset + m.bytes.length;
      if (offset < m.total) {
        const bytes = new Uint8Array(Math.min(m.total - offset, PIECE_BYTES)).fill(9);
        forge({ ...m, offset, bytes });
      }
    }
  }
  return forged;
}

describe('study transfer on a broadcast link: nobody speaks in another’s tag', () => {
  it('forged nacks, pieces, haves and gets in honest tags are refused; the honest provider serves it all', async () => {
    const h = hub(2, (i) => ({ served: i === 1 ? study : null, stallMs: STALL_MS }));
    const [fetcher, honest] = h.peers;
    const [fetcherTag, honestTag] = [(await fetcher!.ex.key).tag, (await honest!.ex.key).tag];
    const forged = impersonator(h, await createTransferKey(), honestTag, fetcherTag);
    const { f, kept } = fetchInto(fetcher!, study);
    await settled(f.done, () => fetcher!.ex.status());
    expect(await keptWhole(kept, study)).toBe(true);
    const st = fetcher!.ex.status();
    expect(st.dropped).toEqual([]);
    expect(st.refusedFiles).toBe(0);
    expect(st.peers).toBe(1);
    // Every file was asked for and attacked: a forged piece and nack each, and a have.
    expect(forged.toFetcher).toBeGreaterThanOrEqual(2 * (study.manifest.chunks.length + 1) + 1);
    expect(forged.replayed).toBeGreaterThan(study.manifest.chunks.length);
    expect(study.manifest.chunks.some((c) => c.bytes > 2 * PIECE_BYTES)).toBe(true);
    // Every forgery refused and counted where it was addressed, nothing else.
    await expect.poll(() => fetcher!.ex.status().forged).toBe(forged.toFetcher);
    await expect.poll(() => honest!.ex.status().forged).toBe(forged.toHonest);
    expect(st.malformed).toBe(0);
    // Each file served once: neither the forged gets nor the replayed ones were answered.
    expect(honest!.ex.status().servedBytes).toBe(study.identity.bytes);
    for (const p of h.peers) p.ex.dispose();
  });

  it('a member speaking in its own tag with wrong bytes is dropped; the honest one is not', async () => {
    const h = hub(3, (i) => ({
      served: i > 0 ? study : null,
      stallMs: STALL_MS,
      tamper:
        i === 2
          ? (p, b) => {
              if (p === MANIFEST_FILE) return b;
              const c = b.slice();
              c[c.length >> 1]! ^= 0xff;
              return c;
            }
          : undefined,
    }));
    const [fetcher, , bad] = h.peers;
    const badTag = (await bad!.ex.key).tag;
    const { f, kept } = fetchInto(fetcher!, study);
    await settled(f.done, () => fetcher!.ex.status());
    expect(await keptWhole(kept, study)).toBe(true);
    const st = fetcher!.ex.status();
    expect(st.dropped).toHaveLength(1);
    expect(st.dropped[0]!.peer).toBe(badTag.slice(0, 6));
    expect(st.dropped[0]!.why).toMatch(/do not match the manifest/);
    expect(st.refusedFiles).toBeGreaterThanOrEqual(1);
    expect(st.forged).toBe(0);
    expect(bad!.ex.status().servedBytes).toBeGreaterThan(0);
    for (const p of h.peers) p.ex.dispose();
  });
});
