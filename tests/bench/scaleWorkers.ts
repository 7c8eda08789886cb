/**
 * bench:scale's viewers: four child processes (scaleViewers.ts) that each hold a share of the
 * viewers, every one the app's own relay provider and sealing, spread over the relay processes
 * round robin; they report arrivals and state over IPC. And the CPU and memory figures the bench
 * reads (/proc, Redis INFO).
 */
import { fork, type ChildProcess } from 'node:child_process';
import { readFileSync } from 'node:fs';
import type { Redis } from 'ioredis';
import { inviteFragment, viewerInvite, type Invite } from '../../app/shared/scene/invite.ts';
import type { SignalingProcess } from '../support/signaling.ts';

/** CPU seconds of a process so far (utime + stime from /proc). */
export const cpuOf = (pid: number) => {
  const f = readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1]!.split(' ');
  return (Number(f[11]) + Number(f[12])) / 100;
};
/** Resident memory of a process (MiB, from /proc). */
export const rssOf = (pid: number) =>
  Number(readFileSync(`/proc/${pid}/status`, 'utf8').match(/VmRSS:\s+(\d+)/)![1]) / 1024;
/** Redis's CPU seconds so far (INFO cpu). */
export const redisCpuOf = async (db: Redis) => {
  const info = await db.info('cpu');
  const g = (k: string) => Number(info.match(new RegExp(`${k}:([\\d.]+)`))![1]);
  return g('used_cpu_sys') + g('used_cpu_user');
};

export interface Worker {
  proc: ChildProcess;
  arrivals: { viewer: number; seq: number; t: number }[];
  next(type: string): Promise<Record<string, unknown>>;
  /** Send `message` and wait for the worker's `reply`. */
  ask(message: Record<string, unknown>, reply: string): Promise<Record<string, unknown>>;
}

/** The viewer processes; `relays` is read at each join (a relay replaced after a kill counts). */
export async function startViewerWorkers(relays: SignalingProcess[]) {
  const WORKERS = 4;
  const workers: Worker[] = await Promise.all(
    Array.from({ length: WORKERS }, async () => {
      const proc = fork('tests/bench/scaleViewers.ts', [], {
        execArgv: ['--import', 'tsx'],
        stdio: ['ignore', 'ignore', 'inherit', 'ipc'],
      });
      const w: Worker = {
        proc,
        arrivals: [],
        next: (type) =>
          new Promise((ok) => {
            const on = (m: Record<string, unknown>) => {
              if (m.type === type) {
                proc.off('message', on);
                ok(m);
              }
            };
            proc.on('message', on);
          }),
        ask: (message, reply) => {
          const answered = w.next(reply);
          proc.send(message);
          return answered;
        },
      };
      proc.on('message', (m: { type: string; arrivals?: Worker['arrivals'] }) => {
        if (m.type === 'arrivals') for (const a of m.arrivals!) w.arrivals.push(a);
      });
      await w.next('ready');
      return w;
    }),
  );

  /** n viewers of `invite`, spread over the relays (round robin) and the worker processes. */
  async function joinViewers(invite: Invite, n: number, presence = true, on = relays) {
    const v = viewerInvite(invite);
    const per: string[][] = workers.map(() => []);
    for (let i = 0; i < n; i++) {
      const r = on[i % on.length]!;
      const others = relays.filter((x) => x !== r).map((x) => x.url);
      per[i % WORKERS]!.push(inviteFragment({ ...v, signal: r.url, relays: others }));
    }
    await Promise.all(
      workers.map((w, k) => {
        w.arrivals = [];
        return w.ask({ type: 'join', fragments: per[k], presence }, 'joined');
      }),
    );
  }
  const leaveViewers = () => Promise.all(workers.map((w) => w.ask({ type: 'leave' }, 'left')));
  const states = () =>
    Promise.all(
      workers.map(
        async (w) =>
          (await w.ask({ type: 'state' }, 'state')) as {
            seqs: number[];
            connected: number;
            refused: number;
          },
      ),
    );
  return { workers, joinViewers, leaveViewers, states };
}
