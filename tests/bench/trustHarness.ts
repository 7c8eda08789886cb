/**
 * bench:trust's harness: the real signaling process (its blind relay) on loopback, members that
 * are real y-websocket providers over the page's own sealing socket (Node's WebCrypto and `ws`),
 * raw sockets for the attacker, the relay's RSS sampled while the attacks run, and the attack
 * list each attack writes its result into (held or not, and what it saw).
 */
import { once } from 'node:events';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { Awareness } from 'y-protocols/awareness';
import type { WebsocketProvider } from 'y-websocket';
import { openSealedRelay } from '../../app/renderer/collab/relayProvider.ts';
import { inviteKeys, type Invite } from '../../app/shared/scene/invite.ts';
import { createFrameCodec, type FrameCodec } from '../../app/shared/trust/frames.ts';
import type { SocketClass } from '../../app/shared/trust/sealedSocket.ts';
import { startSignalingProcess } from '../support/signaling.ts';

export interface Member {
  doc: Y.Doc;
  p: WebsocketProvider;
  refused: string[];
  members: () => number;
}
export type Attack = { name: string; held: boolean; detail: string };

export async function startTrustHarness() {
  const server = await startSignalingProcess();
  const health = async () =>
    (await (await fetch(`http://127.0.0.1:${server.port}/health`)).json()) as {
      rssBytes: number;
      relay: { connections: number; slowReaders: number; uncheckedUpdates: number };
    };
  let peakRss = 0;
  const sampler = setInterval(() => {
    void health()
      .then((h) => (peakRss = Math.max(peakRss, h.rssBytes)))
      .catch(() => undefined);
  }, 50);
  const until = async (ok: () => boolean, ms = 15_000) => {
    const t0 = Date.now();
    while (!ok()) {
      if (Date.now() - t0 > ms) throw new Error('timed out');
      await new Promise((r) => setTimeout(r, 2));
    }
  };

  const all: WebsocketProvider[] = [];
  /** A member; `relayRoom` overrides the room its keys name (an older build's room). */
  async function member(invite: Invite, codec?: FrameCodec, relayRoom?: string): Promise<Member> {
    const derived = await inviteKeys(invite);
    const keys = relayRoom ? { ...derived, relayRoom } : derived;
    const doc = new Y.Doc();
    const refused: string[] = [];
    let n = 0;
    const p = openSealedRelay({
      url: `${server.url}/relay`,
      keys,
      codec: codec ?? createFrameCodec(keys),
      doc,
      awareness: new Awareness(doc),
      reject: (w) => refused.push(w),
      members: (m) => (n = m),
      WebSocket: WebSocket as unknown as SocketClass,
    });
    all.push(p);
    return { doc, p, refused, members: () => n };
  }
  async function pair(invite: Invite, codec?: () => Promise<FrameCodec>, relayRoom?: string) {
    const a = await member(invite, await codec?.(), relayRoom);
    const b = await member(invite, await codec?.(), relayRoom);
    await until(() => a.members() === 2 && b.members() === 2);
    return [a, b] as const;
  }
  /** A raw socket in a relay room (with a relay subprotocol, if given), recording what it hears. */
  async function raw(room: string, o: { localAddress?: string; protocol?: string } = {}) {
    const ws = new WebSocket(`${server.url}/relay/${room}`, o.protocol ?? [], {
      localAddress: o.localAddress,
    });
    const seen: Buffer[] = [];
    ws.on('message', (d: Buffer) => seen.push(d));
    ws.on('error', () => undefined);
    await once(ws, 'open');
    return { ws, seen };
  }
  const closed = (ws: WebSocket) =>
    ws.readyState === WebSocket.CLOSED
      ? Promise.resolve()
      : new Promise<void>((ok) => ws.once('close', () => ok()));
  const honestStillWorks = async (a: Member, b: Member, bpm: number) => {
    a.doc.getMap('playback').set('bpm', bpm);
    await until(() => b.doc.getMap('playback').get('bpm') === bpm);
  };

  const attacks: Attack[] = [];
  async function attack(name: string, run: () => Promise<string>) {
    try {
      attacks.push({ name, held: true, detail: await run() });
    } catch (e) {
      attacks.push({ name, held: false, detail: (e as Error).message });
    }
    const last = attacks.at(-1)!;
    process.stdout.write(`${last.held ? 'held' : 'FAILED'}: ${name} — ${last.detail}\n`);
  }
  const hold = (ok: boolean, why: string) => {
    if (!ok) throw new Error(why);
  };

  return {
    server,
    health,
    until,
    member,
    pair,
    raw,
    closed,
    honestStillWorks,
    attacks,
    attack,
    hold,
    /** The relay's peak RSS so far; `stopSampling` ends the sampling. */
    peakRss: () => peakRss,
    stopSampling: () => clearInterval(sampler),
    stop() {
      for (const p of all) p.destroy();
      server.stop();
    },
  };
}

/** One y-protocols update message setting the occluder's waist (what a forger sends). */
export const update = (waist: number) => {
  const d = new Y.Doc();
  d.getMap('occluder').set('waistMm', waist);
  const u = Y.encodeStateAsUpdate(d);
  return Uint8Array.from([0, 2, ...varLen(u.length), ...u]);
};
export function varLen(n: number): number[] {
  const out: number[] = [];
  while (n > 127) {
    out.push((n & 127) | 128);
    n >>>= 7;
  }
  return [...out, n];
}
