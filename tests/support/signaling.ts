/** The real signaling server as a separate process on an ephemeral loopback port. */
import { spawn, type ChildProcess } from 'node:child_process';
import { createInterface } from 'node:readline';

export interface SignalingProcess {
  proc: ChildProcess;
  url: string;
  port: number;
  /** Its stderr so far (the server logs counts and reasons only). */
  log: string[];
  stop(): void;
}

export async function startSignalingProcess(args: string[] = []): Promise<SignalingProcess> {
  const proc = spawn(
    process.execPath,
    ['--import', 'tsx', 'signaling/cli.ts', '--port', '0', ...args],
    { stdio: ['ignore', 'pipe', 'pipe'] },
  );
  const log: string[] = [];
  proc.stderr!.on('data', (d: Buffer) => log.push(d.toString())); // drained: never blocks
  const line = await new Promise<string>((ok, fail) => {
    createInterface({ input: proc.stdout! }).once('line', ok);
    proc.once('exit', (code) => fail(new Error(`signaling exited ${code}`)));
  });
  const { url, port } = JSON.parse(line) as { url: string; port: number };
  return { proc, url, port, log, stop: () => void proc.kill('SIGTERM') };
}
