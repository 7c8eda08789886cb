/**
 * A real redis-server (Debian's, installed by .ci/run) on a free loopback port with its own
 * temporary directory, for the relay-on-Redis tests and bench:scale. Append-only file on
 * (`appendfsync everysec`), so a restart on the same directory keeps what was acknowledged.
 */
import { spawn, type ChildProcess } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { freePort } from '../../scripts/freePort.ts';

export { freePort };

export interface RedisProcess {
  url: string;
  port: number;
  dir: string;
  proc: ChildProcess;
  /** Stop it (SIGTERM: Redis flushes its append-only file) and wait for it to exit. */
  stop(): Promise<void>;
  /** Start it again on the same port and directory. */
  restart(): Promise<void>;
  /** Stop it and remove its directory. */
  remove(): Promise<void>;
}

function launch(port: number, dir: string): Promise<ChildProcess> {
  const proc = spawn(
    'redis-server',
    [
      '--port',
      String(port),
      '--bind',
      '127.0.0.1',
      '--dir',
      dir,
      '--save',
      '',
      '--appendonly',
      'yes',
      '--appendfsync',
      'everysec',
      '--protected-mode',
      'yes',
    ],
    { stdio: ['ignore', 'pipe', 'pipe'] },
  );
  return new Promise((ok, fail) => {
    let out = '';
    const onData = (d: Buffer) => {
      out += d.toString();
      if (/Ready to accept connections/.test(out)) {
        proc.stdout!.off('data', onData);
        proc.stdout!.resume(); // drained from here on
        ok(proc);
      }
    };
    proc.stdout!.on('data', onData);
    proc.stderr!.resume();
    proc.once('error', fail);
    proc.once('exit', (code) => fail(new Error(`redis-server exited ${code}: ${out.slice(-300)}`)));
  });
}

export async function startRedis(): Promise<RedisProcess> {
  const port = await freePort();
  const dir = mkdtempSync(join(tmpdir(), 'atrium-redis-'));
  const r: RedisProcess = {
    url: `redis://127.0.0.1:${port}`,
    port,
    dir,
    proc: await launch(port, dir),
    async stop() {
      if (r.proc.exitCode !== null) return;
      const exited = new Promise((ok) => r.proc.once('exit', ok));
      r.proc.kill('SIGTERM');
      await exited;
    },
    async restart() {
      r.proc = await launch(port, dir);
    },
    async remove() {
      await r.stop();
      rmSync(dir, { recursive: true, force: true });
    },
  };
  return r;
}
