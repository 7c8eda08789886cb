/**
 * The relay on Redis when something fails (tests/support/relayCluster.ts: a real redis-server and
 * three real relay processes): a relay process SIGKILLed mid-session sends its members to
 * another, which catch up with nothing lost; Redis stopped: the relay refuses new joins by name
 * and keeps its rooms working, and after Redis restarts (append-only file) the stream is whole.
 * (Redis is stopped here, in a cluster of this file's own.)
 */
import { once } from 'node:events';
import { beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { Redis } from 'ioredis';
import { inviteKeys, newInvite, viewerInvite } from '../../app/shared/scene/invite.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';
import type { RedisProcess } from '../support/redis.ts';
import { eventually, until } from '../support/relayClient.ts';
import { at, comment, comments, health, useRelayCluster } from '../support/relayCluster.ts';

const cluster = useRelayCluster();
const { join, relayArgs } = cluster;
let A: SignalingProcess, B: SignalingProcess, C: SignalingProcess;
let db: Redis;
let redis: RedisProcess;
beforeAll(() => void ({ A, B, C, db, redis } = cluster));

describe('relay rooms on Redis, when something fails', () => {
  it('a relay process killed mid-session: its members reconnect to another and catch up, nothing lost', async () => {
    const D = await startSignalingProcess(relayArgs());
    const invite = await newInvite(D.url);
    const a = await join(at(invite, D, B, C));
    const b = await join(at(invite, B));
    await until(() => a.members() === 2 && b.members() === 2, 15_000, 'both in');
    comment(a.doc, 'before the crash');
    await until(() => comments(b.doc).length === 1);
    const killed = Date.now();
    D.proc.kill('SIGKILL');
    await once(D.proc, 'exit');
    // While a is away, b writes; a must get all of it once it is back (on B or C).
    for (let i = 0; i < 10; i++) comment(b.doc, `during the outage ${i}`);
    await until(() => a.p.wsconnected, 10_000, 'a reconnected');
    const reconnectMs = Date.now() - killed;
    await until(() => comments(a.doc).length === 11, 15_000, 'a caught up');
    comment(a.doc, 'after');
    await until(() => comments(b.doc).length === 12, 15_000, 'b has a’s new comment');
    expect(reconnectMs).toBeLessThan(10_000);
    expect([a, b].flatMap((m) => m.refused)).toEqual([]);
  });

  it('Redis stopped: new joins are refused by name, the rooms held keep working; restarted: the stream is whole', async () => {
    const invite = await newInvite(A.url);
    const a = await join(at(invite, A));
    const b = await join(at(invite, A));
    await until(() => a.members() === 2 && b.members() === 2);
    comment(a.doc, 'before Redis stopped');
    await until(() => comments(b.doc).length === 1);
    const room = (await inviteKeys(invite)).relayRoom;
    await eventually(async () => (await db.xlen(`atrium:log:${room}`)) >= 1, 15_000, 'logged');
    await redis.stop();
    await eventually(
      async () => (await health(A)).relay.redis?.connected === false,
      15_000,
      'A sees Redis gone',
    );
    // Members of one process still reach each other.
    comment(b.doc, 'while Redis was away');
    await until(() => comments(a.doc).length === 2, 15_000, 'local delivery');
    // A newcomer is refused with the reason.
    const ws = new WebSocket(`${A.url}/relay/${room}`);
    ws.on('error', () => undefined);
    const [code, reason] = (await once(ws, 'close')) as [number, Buffer];
    expect(code).toBe(1013);
    expect(reason.toString()).toMatch(/cannot reach its Redis/);
    await redis.restart();
    await eventually(
      async () => (await health(A)).relay.redis?.connected === true,
      20_000,
      'A back on Redis',
    );
    await eventually(
      async () => (await health(C)).relay.redis?.connected === true,
      20_000,
      'C back on Redis',
    );
    // What was acknowledged before the stop survives the restart (append-only file).
    const c = await join(at(viewerInvite(invite), C));
    await until(
      () => comments(c.doc).includes('before Redis stopped'),
      15_000,
      'the stream after restart',
    );
    await until(() => comments(c.doc).length === 2, 15_000, 'and the rest from the members online');
  });
});
