/**
 * A relay cluster for the relay-on-Redis tests: a real redis-server and three real relay
 * processes on it (`npm run signaling -- --redis …`), started before a file's tests and stopped
 * after them, with the members they join (the app's own relay provider, tests/support/
 * relayClient.ts) and the helpers those files share. Snapshots trim entries older than 2 s (the
 * default is 30 s) and the keepalive that tells the stream's length comes every 0.5 s, so
 * compaction happens within a test's time.
 */
import { afterAll, beforeAll } from 'vitest';
import { Redis } from 'ioredis';
import * as encoding from 'lib0/encoding';
import * as syncProtocol from 'y-protocols/sync';
import * as Y from 'yjs';
import { addComment } from '../../app/shared/scene/commentsDoc.ts';
import { readScene } from '../../app/shared/scene/sceneDoc.ts';
import type { Invite } from '../../app/shared/scene/invite.ts';
import { startSignalingProcess, type SignalingProcess } from './signaling.ts';
import { startRedis, type RedisProcess } from './redis.ts';
import { joinRelay, type RelayMember } from './relayClient.ts';
import { plainComment } from './comments.ts';

export interface RelayCluster {
  redis: RedisProcess;
  A: SignalingProcess;
  B: SignalingProcess;
  C: SignalingProcess;
  /** A client of the cluster's Redis (to look at the streams and snapshots). */
  db: Redis;
  /** The arguments a further relay process of the cluster starts with. */
  relayArgs(): string[];
}

/** Starts the cluster around this file's tests; its parts are there once `beforeAll` ran. */
export function useRelayCluster(): RelayCluster & {
  join: (invite: Invite, o?: Parameters<typeof joinRelay>[1]) => Promise<RelayMember>;
} {
  const c = {} as RelayCluster;
  const members: RelayMember[] = [];
  c.relayArgs = () => ['--redis', c.redis.url, '--trim-margin-ms', '2000', '--keepalive-ms', '500'];
  beforeAll(async () => {
    c.redis = await startRedis();
    [c.A, c.B, c.C] = (await Promise.all(
      [0, 1, 2].map(() => startSignalingProcess(c.relayArgs())),
    )) as [SignalingProcess, SignalingProcess, SignalingProcess];
    c.db = new Redis(c.redis.url, { lazyConnect: true, maxRetriesPerRequest: 1 });
    c.db.on('error', () => undefined);
    await c.db.connect();
  }, 60_000);
  afterAll(async () => {
    for (const m of members) m.leave();
    for (const s of [c.A, c.B, c.C]) s?.stop();
    c.db?.disconnect();
    await c.redis?.remove();
  });
  return Object.assign(c, {
    join: async (invite: Invite, o: Parameters<typeof joinRelay>[1] = {}) => {
      const m = await joinRelay(invite, o);
      members.push(m);
      return m;
    },
  });
}

/** An invite whose signal is `on`, with the other processes as fallbacks. */
export const at = (
  invite: Invite,
  on: SignalingProcess,
  ...fallbacks: SignalingProcess[]
): Invite => ({
  ...invite,
  signal: on.url,
  relays: fallbacks.map((f) => f.url),
});
export const comment = (doc: Y.Doc, text: string) =>
  addComment(doc, plainComment('Dr A', text), 'a');
/** The document as one sync message (what an editor's snapshot seals). */
export const syncUpdate = (doc: Y.Doc) => {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 0);
  syncProtocol.writeUpdate(e, Y.encodeStateAsUpdate(doc));
  return encoding.toUint8Array(e);
};
export const comments = (doc: Y.Doc) =>
  Object.values(readScene(doc).state.comments)
    .map((c) => c.text)
    .sort();
export const health = async (s: SignalingProcess) =>
  (await (await fetch(`http://127.0.0.1:${s.port}/health`)).json()) as {
    relay: {
      rooms: number;
      connections: number;
      audienceSkipped: number;
      uncheckedUpdates: number;
      redis?: { connected: boolean };
    };
  };
