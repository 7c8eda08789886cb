/**
 * `npm run test:all`: every tier, the browser tier beside the Node tiers — two vitest processes
 * at once, one a core. Vitest runs a project of one worker (the e2e tier: one Chromium page at
 * a time, SwiftShader uses both cores while it draws) only after every other project has
 * finished, so in one process the Node tiers' minutes would come before the browser's instead
 * of beside them. The run's seed is chosen here so both processes draw the same samples; each
 * line is printed with its tier; the last line is one summary in vitest's words, so .ci/run
 * reads the whole run's counts. ATRIUM_TEST_REPORT (tests/support/runReport.ts) gets both
 * processes' files merged.
 */
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createInterface } from 'node:readline';
import type { RunReport } from '../tests/support/runReport.ts';

// One worker each: the e2e tier's own (one page at a time), and the Node tiers' on the other core.
const RUNS = [
  { name: 'e2e', args: ['--project', 'e2e'] },
  { name: 'unit', args: ['--project', 'fast', '--project', 'node', '--maxWorkers', '1'] },
] as const;

const seed = process.env.ATRIUM_TEST_SEED ?? String(Math.floor(Math.random() * 2 ** 31));
const work = mkdtempSync(join(tmpdir(), 'atrium-tiers-'));
const extra = process.argv.slice(2);

const results = await Promise.all(
  RUNS.map(
    (run) =>
      new Promise<{ name: string; code: number; report: RunReport | null }>((done) => {
        const report = join(work, `${run.name}.json`);
        const child = spawn(
          process.execPath,
          ['node_modules/vitest/vitest.mjs', 'run', ...run.args, ...extra],
          {
            env: { ...process.env, ATRIUM_TEST_SEED: seed, ATRIUM_TEST_REPORT: report },
            stdio: ['ignore', 'pipe', 'pipe'],
          },
        );
        for (const stream of [child.stdout, child.stderr])
          createInterface({ input: stream }).on('line', (l) =>
            process.stdout.write(`[${run.name}] ${l}\n`),
          );
        child.on('close', (code) => {
          let r: RunReport | null = null;
          try {
            r = JSON.parse(readFileSync(report, 'utf8')) as RunReport;
          } catch {
            // It ended before its report (a crash, or a failure before any test): code says so.
          }
          done({ name: run.name, code: code ?? 1, report: r });
        });
      }),
  ),
);
rmSync(work, { recursive: true, force: true });

const merged: RunReport = {
  files: results.flatMap((r) => r.report?.files ?? []),
  tests: { passed: 0, failed: 0, skipped: 0 },
  skipped: results.flatMap((r) => r.report?.skipped ?? []),
};
for (const r of results)
  for (const k of ['passed', 'failed', 'skipped'] as const)
    merged.tests[k] += r.report?.tests[k] ?? 0;
if (process.env.ATRIUM_TEST_REPORT)
  writeFileSync(process.env.ATRIUM_TEST_REPORT, JSON.stringify(merged, null, 1) + '\n');

const broken = results.filter((r) => r.code !== 0);
const { passed, failed, skipped } = merged.tests;
// A process that failed without counting a failed test (it crashed, or timed out in set-up).
const uncounted = broken.length > 0 && failed === 0 ? 1 : 0;
if (merged.skipped.length)
  process.stdout.write(
    `\nSkipped tests (${merged.skipped.length}):\n${merged.skipped.map((x) => `  skipped: ${x.test} — ${x.reason}`).join('\n')}\n`,
  );
process.stdout.write(
  `\nAll tiers (${results.map((r) => `${r.name}: ${r.code === 0 ? 'ok' : `exit ${r.code}`}`).join(', ')}; seed ${seed})\n` +
    `      Tests  ${[failed + uncounted && `${failed + uncounted} failed`, `${passed} passed`, skipped && `${skipped} skipped`].filter(Boolean).join(' | ')} (${passed + failed + skipped})\n`,
);
process.exit(broken.length ? 1 : 0);
