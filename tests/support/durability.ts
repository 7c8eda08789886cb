/**
 * The kill -9 harness: a writer process appends comments to a real SQLite store and acknowledges
 * each after its transaction returned; the parent kills it with SIGKILL at a random moment, then
 * opens the store and checks that every acknowledged comment is there (in the log and in the
 * comments table) and that `PRAGMA integrity_check` is ok. The store accumulates over cycles.
 */
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync } from 'node:fs';
import { join } from 'node:path';
import * as Y from 'yjs';
import { openStore } from '../../app/main/store.ts';
import { readScene } from '../../app/shared/scene/sceneDoc.ts';

export interface DurabilityResult {
  cycles: number;
  acknowledged: number;
  lost: number;
  integrityFailures: number;
  tableMismatches: number;
  msBeforeKill: { min: number; max: number };
}

/** The worker bundled once (plain Node starts in ~50 ms; tsx would take ~500 ms a cycle). */
async function workerBundle(): Promise<string> {
  const out = join('.cache', 'durability-worker.mjs');
  mkdirSync('.cache', { recursive: true });
  const { build } = await import('esbuild');
  await build({
    entryPoints: ['tests/support/durabilityWorker.ts'],
    bundle: true,
    platform: 'node',
    format: 'esm',
    target: 'node20',
    external: ['better-sqlite3', 'better-sqlite3-multiple-ciphers'],
    outfile: out,
    logLevel: 'warning',
    banner: {
      js: "import { createRequire } from 'node:module'; const require = createRequire(import.meta.url);",
    },
  });
  return out;
}

export async function runDurability(
  cycles: number,
  dir: string,
  seed = 1,
): Promise<DurabilityResult> {
  const worker = await workerBundle();
  mkdirSync(dir, { recursive: true });
  const path = join(dir, 'store.sqlite');
  const room = 'durabilityRoom';
  let s = seed >>> 0 || 1;
  const rand = () => (s = (s * 1664525 + 1013904223) >>> 0) / 2 ** 32;
  const acked = new Set<string>();
  let integrityFailures = 0;
  let tableMismatches = 0;
  let lost = 0;
  const delays: number[] = [];
  for (let cycle = 0; cycle < cycles; cycle++) {
    const child = spawn(process.execPath, [worker, path, room, String(cycle)], {
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    let stderr = '';
    child.stderr!.on('data', (d: Buffer) => (stderr += d.toString()));
    let buf = '';
    let ready: () => void;
    const isReady = new Promise<void>((ok) => (ready = ok));
    child.stdout!.on('data', (d: Buffer) => {
      buf += d.toString();
      let nl: number;
      while ((nl = buf.indexOf('\n')) >= 0) {
        const line = buf.slice(0, nl);
        buf = buf.slice(nl + 1);
        if (line === 'ready') ready();
        else if (line.startsWith('ack ')) acked.add(line.split(' ')[2]!);
      }
    });
    const exited = new Promise<void>((ok) => child.once('exit', () => ok()));
    await Promise.race([isReady, exited]);
    const delay = 1 + rand() * 120; // a random moment inside the write loop
    delays.push(delay);
    await new Promise((r) => setTimeout(r, delay));
    child.kill('SIGKILL');
    await exited;
    if (child.exitCode !== null && child.exitCode !== 0)
      throw new Error(`writer failed: ${stderr.slice(0, 500)}`);
    // Everything acknowledged so far must be there.
    if (!existsSync(path)) continue;
    const store = openStore(path);
    try {
      if (store.integrity() !== 'ok') integrityFailures++;
      const doc = new Y.Doc();
      Y.applyUpdate(doc, store.load(room));
      const inDoc = readScene(doc).state.comments;
      const inTable = new Set(store.comments(room).map((c) => c.id));
      for (const id of acked) {
        if (!inDoc[id]) lost++;
        if (!inTable.has(id)) tableMismatches++;
      }
      if (inTable.size !== Object.keys(inDoc).length) tableMismatches++;
      doc.destroy();
    } finally {
      store.close();
    }
    if (lost) break;
  }
  return {
    cycles,
    acknowledged: acked.size,
    lost,
    integrityFailures,
    tableMismatches,
    msBeforeKill: { min: Math.min(...delays), max: Math.max(...delays) },
  };
}
