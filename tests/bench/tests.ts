/**
 * What the test tiers cost on this machine (issue 36): the fast tier's wall time, and the
 * whole of `npm test` — each check before vitest, then vitest — with the files and tests it ran
 * and the ten slowest files (tests/support/runReport.ts writes them). Writes
 * docs/bench/tests.{json,md} and the README summary. Targets: fast ≤ 90 s, full ≤ 900 s.
 *   npm run bench:tests [-- --skip-fast]
 * The build cache (scripts/cache.ts) is as this machine has it: `cache` in the JSON says whether
 * the web build and the studies were already there (a fresh machine builds them first; run with
 * ATRIUM_CACHE=$(mktemp -d) to time that).
 */
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { RunReport } from '../support/runReport.ts';
import { cacheRoot } from '../../scripts/cache.ts';
import { CHROMIUM } from '../support/browser.ts';
import { environment, publishReport, table, writeBenchJson } from './benchSupport.ts';

const TARGETS = { fastSeconds: 90, fullSeconds: 900 };
const CHECKS = ['system', 'typecheck', 'lint', 'format:check', 'cycles'] as const;

/** One npm script, timed by wall clock; its output goes to this terminal. */
function timed(script: string, env: NodeJS.ProcessEnv = {}): { seconds: number; ok: boolean } {
  const t0 = performance.now();
  const r = spawnSync('npm', ['run', '--silent', script], {
    stdio: 'inherit',
    env: { ...process.env, ...env },
  });
  return { seconds: (performance.now() - t0) / 1000, ok: r.status === 0 };
}

/** The cached artefacts there are (scripts/cache.ts), to say which the run had to build. */
const cached = () =>
  new Set(
    existsSync(cacheRoot()) ? readdirSync(cacheRoot()).filter((d) => !d.includes('.tmp-')) : [],
  );
const cachedBefore = cached();

const work = mkdtempSync(join(tmpdir(), 'atrium-bench-tests-'));
const reportOf = (name: string) => join(work, `${name}.json`);
const read = (name: string) => JSON.parse(readFileSync(reportOf(name), 'utf8')) as RunReport;

const skipFast = process.argv.includes('--skip-fast');
const fast = skipFast ? null : timed('test:fast', { ATRIUM_TEST_REPORT: reportOf('fast') });
const fastReport = skipFast ? null : read('fast');

const checks = CHECKS.map((c) => ({ step: c, ...timed(c) }));
const vitest = timed('test:all', { ATRIUM_TEST_REPORT: reportOf('full') });
const full = read('full');
rmSync(work, { recursive: true, force: true });

const builtInRun = [...cached()].filter((d) => !cachedBefore.has(d));
const fullSeconds = checks.reduce((s, c) => s + c.seconds, 0) + vitest.seconds;
const slowest = [...full.files].sort((x, y) => y.seconds - x.seconds).slice(0, 10);
const result = {
  environment: environment(
    execFileSync(CHROMIUM, ['--version'], { encoding: 'utf8' }).replace(/^\D*/, '').trim(),
    'SwiftShader (WebGL2) in the e2e tier',
  ),
  budget: process.env.ATRIUM_TEST_BUDGET ?? '1',
  targets: TARGETS,
  fastSeconds: fast?.seconds ?? null,
  fastFiles: fastReport?.files.length ?? null,
  fastTests: fastReport ? fastReport.tests.passed + fastReport.tests.failed : null,
  fullSeconds,
  checks: checks.map((c) => ({ step: c.step, seconds: c.seconds, ok: c.ok })),
  vitestSeconds: vitest.seconds,
  // What the run built because the cache outside the work tree lacked it (a fresh machine
  // builds all of them: the web build, the demo and the small study).
  cache: { root: cacheRoot(), builtInRun },
  ok: checks.every((c) => c.ok) && vitest.ok && (fast?.ok ?? true),
  files: full.files.length,
  tests: full.tests,
  byProject: Object.fromEntries(
    [...new Set(full.files.map((f) => f.project))].map((p) => [
      p,
      {
        files: full.files.filter((f) => f.project === p).length,
        fileSeconds: full.files.filter((f) => f.project === p).reduce((s, f) => s + f.seconds, 0),
      },
    ]),
  ),
  slowest: slowest.map((f) => ({ file: f.file, project: f.project, seconds: f.seconds })),
  skipped: full.skipped,
};

const met = (v: number | null, t: number) => (v === null ? 'not run' : v <= t ? 'met' : 'not met');
const s1 = (v: number) => v.toFixed(1);
const md = [
  `# Test tiers (npm run bench:tests)`,
  '',
  `${result.environment.machine}; Node ${result.environment.node}; ${result.environment.date}; budget ${result.budget}; ${builtInRun.length ? `built during the run (not cached yet): ${builtInRun.join(', ')}` : 'the web build and the studies were cached (scripts/cache.ts)'}.`,
  '',
  table(
    ['tier', 'wall s', 'files', 'tests', 'target s', ''],
    [
      [
        'npm run test:fast',
        fast ? s1(fast.seconds) : '—',
        result.fastFiles ?? '—',
        result.fastTests ?? '—',
        TARGETS.fastSeconds,
        fast?.ok === false
          ? 'failed: not a measurement'
          : met(result.fastSeconds, TARGETS.fastSeconds),
      ],
      [
        'npm test (checks + vitest)',
        s1(fullSeconds),
        result.files,
        `${full.tests.passed} passed, ${full.tests.failed} failed, ${full.tests.skipped} skipped`,
        TARGETS.fullSeconds,
        // A run with a failure times less than the suite: no target is met by it.
        result.ok ? met(fullSeconds, TARGETS.fullSeconds) : 'failed: not a measurement',
      ],
    ],
  ),
  '',
  table(
    ['step of npm test', 'wall s'],
    [...checks.map((c) => [c.step, s1(c.seconds)]), ['vitest (all tiers)', s1(vitest.seconds)]],
  ),
  '',
  'The ten slowest files (set-up, import and tests; files of different tiers run side by side, two at a time):',
  '',
  table(
    ['file', 'tier', 's'],
    slowest.map((f) => [f.file, f.project, s1(f.seconds)]),
  ),
  '',
  full.skipped.length
    ? `Skipped: ${full.skipped.map((s) => `${s.test} (${s.reason})`).join('; ')}.`
    : 'Nothing skipped.',
].join('\n');

writeBenchJson('tests', result, 1);
// The README's block is the report less its title.
publishReport('tests', `${md}\n`, md.split('\n').slice(2));
if (!result.ok) process.exitCode = 1;
