/**
 * npm run bench:durability -- --cycles N (default 500): the kill -9 harness of
 * tests/support/durability.ts against a real SQLite file; writes docs/bench/durability.json.
 */
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { parseFlags, fail } from '../../preprocess/cli/args.ts';
import { runDurability } from '../support/durability.ts';
import { environment, writeBenchJson } from './benchSupport.ts';

const { flags } = parseFlags(process.argv.slice(2));
const cycles = Number(flags.get('cycles') ?? 500);
if (!Number.isInteger(cycles) || cycles < 1 || cycles > 100_000) fail('--cycles must be 1–100000');
const dir = mkdtempSync(join(tmpdir(), 'atrium-durability-'));
const t0 = performance.now();
try {
  const r = await runDurability(cycles, dir, Number(flags.get('seed') ?? 1));
  const { browser: _b, renderer: _r, ...env } = environment('', '');
  const out = {
    ...r,
    seconds: (performance.now() - t0) / 1000,
    store: 'better-sqlite3 12, WAL, synchronous=FULL, one transaction per update + comment rows',
    environment: { ...env, disk: dir },
  };
  writeBenchJson('durability', out);
  process.stdout.write(`${JSON.stringify(out, null, 2)}\n`);
  if (r.lost || r.integrityFailures || r.tableMismatches) process.exitCode = 1;
} finally {
  rmSync(dir, { recursive: true, force: true });
}
