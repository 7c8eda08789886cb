/**
 * Study exchanges (app/shared/study/peerTransfer.ts) joined in-process for the transfer tests:
 * `mesh` joins them pairwise, as WebRTC data channels do; `hub` puts them on one broadcast link,
 * as the blind relay does — every message reaches every other member in one order, so a member
 * sees (and may answer, replay or forge) every other's messages. Real exchanges, real keys and
 * signatures; only the transport is in memory. Messages are delivered asynchronously, in order.
 */
import { MANIFEST_FILE } from '../../app/shared/study/schema.ts';
import type { Study } from '../../app/shared/study/reader.ts';
import {
  createStudyExchange,
  type ExchangeOptions,
  type StudyExchange,
  type TransferLink,
} from '../../app/shared/study/peerTransfer.ts';

export interface Peer {
  ex: StudyExchange;
  links: TransferLink[];
  served: Study | null;
  serving: boolean;
}
export type PeerOptions = (
  i: number,
) => Partial<Omit<ExchangeOptions, 'served'>> & { served?: Study | null };

function peer(opts: ReturnType<PeerOptions>): Peer {
  const { served = null, ...o } = opts;
  const node: Peer = { ex: null!, links: [], served, serving: true };
  node.ex = createStudyExchange({
    links: () => node.links,
    served: () =>
      node.served && {
        identity: node.served.identity,
        files: node.served.manifest.chunks.map((c) => c.file),
        read: (p) => node.served!.readFile(p),
      },
    serving: () => node.serving,
    stallMs: 400,
    askEveryMs: 100,
    ...o,
  });
  return node;
}

/** Exchanges joined pairwise by in-process links. */
export function mesh(n: number, opts: PeerOptions = () => ({})): Peer[] {
  const nodes = Array.from({ length: n }, (_, i) => peer(opts(i)));
  for (let i = 0; i < n; i++)
    for (let j = i + 1; j < n; j++) {
      const link = (from: number, to: number): TransferLink => {
        let chain = Promise.resolve();
        return {
          id: `mem:${from}-${to}`,
          broadcast: false,
          rate: Infinity,
          buffered: () => 0,
          send: (m) => {
            const copy = m.slice();
            chain = chain.then(() => new Promise((r) => setTimeout(r, 0)));
            return chain.then(() => nodes[to]!.ex.receive(back(to, from), copy));
          },
        };
      };
      const ij = link(i, j),
        ji = link(j, i);
      const back = (a: number, b: number) => (a === i && b === j ? ij : ji);
      nodes[i]!.links.push(ij);
      nodes[j]!.links.push(ji);
    }
  return nodes;
}

/** A member of a hub that is not an exchange: it sees every message and may send any bytes. */
export interface Listener {
  /** Every message another member sends. */
  hear(message: Uint8Array): void;
}

export interface Hub {
  peers: Peer[];
  /** Join a raw member; returns how it sends (to every other member, as the relay forwards). */
  join(l: Listener): (message: Uint8Array) => void;
}

/** Exchanges on one broadcast link (id `relay`), each message to every other member in order. */
export function hub(n: number, opts: PeerOptions = () => ({})): Hub {
  const peers = Array.from({ length: n }, (_, i) => peer(opts(i)));
  const members: { link: TransferLink; hear(m: Uint8Array): void }[] = [];
  let chain = Promise.resolve();
  const broadcast = (sender: number, m: Uint8Array) => {
    const copy = m.slice();
    chain = chain.then(() => new Promise((r) => setTimeout(r, 0)));
    return chain.then(() => {
      members.forEach((to, i) => i !== sender && to.hear(copy.slice()));
    });
  };
  const relayLink = (index: number): TransferLink => ({
    id: 'relay',
    broadcast: true,
    rate: Infinity,
    buffered: () => 0,
    send: (m) => broadcast(index, m),
  });
  for (const p of peers) {
    const link = relayLink(members.length);
    p.links.push(link);
    members.push({ link, hear: (m) => p.ex.receive(link, m) });
  }
  return {
    peers,
    join(l) {
      const index = members.length;
      members.push({ link: relayLink(index), hear: (m) => l.hear(m) });
      return (m) => void broadcast(index, m);
    },
  };
}

/** Fetch `study` into a peer, keeping the verified files in memory. */
export function fetchInto(node: Peer, study: Study, budget = 1e9) {
  const kept = new Map<string, Uint8Array>();
  const f = node.ex.fetch({
    want: study.identity,
    budgetBytes: budget,
    kept: async (p) => kept.get(p) ?? null,
    keep: async (p, b) => void kept.set(p, b),
  });
  return { f, kept };
}

/** Whether every file of `study` was kept with its own bytes (the manifest too). */
export async function keptWhole(kept: Map<string, Uint8Array>, study: Study): Promise<boolean> {
  if (!(kept.get(MANIFEST_FILE)?.length ?? 0)) return false;
  for (const c of study.manifest.chunks) {
    const k = kept.get(c.file);
    if (!k || !Buffer.from(k).equals(Buffer.from(await study.readFile(c.file)))) return false;
  }
  return true;
}
